//! The identification section of REPORT.md: the studies of [`crate::experiment::studies::identification`], as the
//! study file declares them ([`crate::experiment::file::study_file`]), collected into one serialisable
//! value with the sentences the template prints (generated from the numbers, not typed).
//! (a) model-form error: (l1, l2) from the ANCF peer curves with each engine model; (b)
//! noise: the paper problem at each SNR over its own noise seeds; (c) three parameters,
//! (l1, l2, p3), from the noise-free and the noisy target, multi-start least squares
//! checked at the optimum.

use crate::experiment::file::study_file::{Lengths, More, StudyFile};
use crate::experiment::model::format::{error_m, fixed, num};
use crate::experiment::model::identification_figures::{self, ProfileStudy, ValleyMap};
use crate::experiment::studies::identification::{self, ModelFormRow, NoiseRow};
use crate::identify::{
    assess_identification, invalid, uncertainty, AssessOptions, Design, Identification,
    IdentifyError,
};
use crate::problem::Problem;
use crate::rig::Rig;
use crate::solve::ga::GaOptions;
use crate::solve::lm::LmRun;
use crate::solve::restart::run_recorded;
use crate::solve::{Setup, Silent};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One three-parameter fit: least squares with restarts (`least_squares`, as `synth` runs it) from the
/// lengths' start and 8 box corners (then uniform points) within the study's budget,
/// its best design checked
/// ([`crate::identify::assess_identification`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MoreRow {
    pub key: String,
    /// `None`: noise-free.
    pub snr_db: Option<f64>,
    /// Cost (eq. 7, m) at the polished best design.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub cost: f64,
    /// Whether the best design is a verified local optimum, and why not.
    pub at_optimum: bool,
    pub warnings: Vec<String>,
    /// Keys of the parameters on a bound there.
    pub on_bound: Vec<String>,
    /// Local descents run (the last possibly cut by the budget), and how many of them
    /// ended at the best design.
    pub starts: usize,
    pub reached: usize,
    pub evaluations: usize,
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub value: [f64; 3],
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub std_error: [f64; 3],
    /// Relative standard error of the third parameter.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub relative_se: f64,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub condition_number: f64,
    /// corr(l1, l2), corr(l1, p3), corr(l2, p3).
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub correlation: [f64; 3],
    pub identifiable: bool,
}

/// The section's data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationStudy {
    /// The lengths every fit identifies: bounds, truth, start, success tolerance (m).
    pub lengths: Lengths,
    /// The (l1, l2) the peer curves of (a) were computed at (m).
    pub peer_design: [f64; 2],
    pub noise_seeds: u64,
    pub more_seed: u64,
    /// Seed of the uniform restarts of (c).
    pub more_restart_seed: u64,
    pub more_snr_db: f64,
    pub more_budget: usize,
    /// Where the start corners of (c) lie, as fractions of each bound's width.
    pub more_corner_fractions: [f64; 2],
    /// The identifiability rule of (c): every |correlation| and the condition number
    /// below these.
    pub more_max_abs_correlation: f64,
    pub more_max_condition_number: f64,
    /// A start of (c) reached the best design within this fraction of each bound's width.
    pub more_same_optimum: f64,
    pub model_form: Vec<ModelFormRow>,
    pub noise: Vec<NoiseRow>,
    pub more: Vec<MoreRow>,
    /// Cost slices of one scenario (figure `identification_figures::PROFILE_FIGURE`).
    pub profile: ProfileStudy,
    /// The (l2, p3) valleys of the three-parameter problems, one figure each.
    pub valleys: Vec<ValleyMap>,
    /// File names of the section's figures (profile, then the valleys).
    pub figure_files: Vec<String>,
    /// Generated sentences: (a), (b), (c), (c) valleys.
    pub sentences: Vec<String>,
}

/// The section's figures, in the order of [`IdentificationStudy::figure_files`].
pub fn figures(s: &IdentificationStudy) -> Vec<crate::experiment::model::figures::FigureSpec> {
    let mut out = vec![identification_figures::profile_figure(&s.profile)];
    out.extend(s.valleys.iter().map(identification_figures::valley_figure));
    out
}

/// Run the three studies of the study file `f` (rig `rig`, peer curves in `peer_dir`).
pub fn study(
    rig: &Rig,
    f: &StudyFile,
    peer_dir: &Path,
) -> Result<IdentificationStudy, IdentifyError> {
    let mut model_form = Vec::new();
    for &omega in &f.model_form.omegas {
        for m in &f.model_form.models {
            let mut r = rig.clone();
            r.drive.omega = f64::from(omega);
            r.rod.stiffening = m.stiffening;
            r.rod.lateral_modes = m.modes;
            let csv = peer_dir.join(format!("w_mid_omega{omega}.csv"));
            model_form.push(identification::model_form_row(
                &r,
                &f.lengths,
                f.model_form.peer_design,
                &csv,
            )?);
        }
    }
    // Level i draws its own noise: seeds i n .. i n + n - 1.
    let n = f.noise.seeds_per_level;
    let noise = f
        .noise
        .snr_db
        .iter()
        .zip(0u64..)
        .map(|(&s, i)| identification::noise_row(rig, &f.lengths, s, i * n, n))
        .collect::<Result<Vec<_>, _>>()?;
    let mut more = Vec::new();
    let mut valleys = Vec::new();
    for p in &f.more.parameter {
        let design = p.design();
        for snr in [None, Some(f.more.snr_db)] {
            more.push(more_row(rig, &f.lengths, &design, p.start, snr, &f.more)?);
        }
        valleys.push(identification_figures::valley_map(
            rig, &f.lengths, design, &f.figures,
        )?);
    }
    let profile = identification_figures::profile_study(rig, &f.lengths, &f.figures)?;
    let sentences = vec![
        model_form_sentence(&model_form),
        noise_sentence(&noise, f.lengths.tolerance),
        more_sentence(&more),
        valley_sentence(&valleys),
    ];
    let mut study = IdentificationStudy {
        lengths: f.lengths,
        peer_design: f.model_form.peer_design,
        noise_seeds: n,
        more_seed: f.more.noise_seed,
        more_restart_seed: f.more.restart_seed,
        more_snr_db: f.more.snr_db,
        more_budget: f.more.budget,
        more_corner_fractions: f.more.corner_fractions,
        more_max_abs_correlation: f.more.max_abs_correlation,
        more_max_condition_number: f.more.max_condition_number,
        more_same_optimum: f.more.same_optimum,
        model_form,
        noise,
        more,
        profile,
        valleys,
        figure_files: Vec::new(),
        sentences,
    };
    study.figure_files = figures(&study).into_iter().map(|f| f.name).collect();
    Ok(study)
}

fn valley_sentence(valleys: &[ValleyMap]) -> String {
    let words: Vec<String> = valleys
        .iter()
        .map(|v| {
            let step = fixed((v.floor[1][0] - v.floor[0][0]) * 1e3, 2);
            let along = match (v.span, v.exponent) {
                (Some([a, b]), Some(k)) if b > a => format!(
                    "over {} mm of the {} mm l2 interval, along {} ~ l2^{}",
                    fixed((b - a) * 1e3, 2),
                    fixed((v.floor[v.floor.len() - 1][0] - v.floor[0][0]) * 1e3, 1),
                    v.design.key,
                    fixed(k, 2)
                ),
                (Some([a, _]), _) => format!(
                    "only at l2 = {} mm (grid step {step} mm)",
                    fixed(a * 1e3, 2)
                ),
                (None, _) => format!("at no l2 of the grid (step {step} mm)"),
            };
            format!(
                "with {} free, the floor stays below it {along}",
                v.design.key
            )
        })
        .collect();
    format!(
        "The valleys of the noise-free cost (figures below; threshold of a {} dB measurement {} m): {}.",
        valleys.first().map_or_else(String::new, |v| v.snr_db.to_string()),
        valleys.first().map_or_else(String::new, |v| error_m(v.threshold)),
        words.join("; ")
    )
}

fn more_row(
    rig: &Rig,
    lengths: &Lengths,
    third: &Design,
    start: f64,
    snr: Option<f64>,
    spec: &More,
) -> Result<MoreRow, IdentifyError> {
    let (key, reference) = (third.key.as_str(), third.reference.unwrap_or(f64::NAN));
    let mut designs = lengths.designs();
    designs.push(third.clone());
    let truth = [lengths.reference[0], lengths.reference[1], reference];
    let clean = Identification::simulated(rig, designs.clone(), &truth, &["w_mid".into()])?;
    let target = match snr {
        Some(db) => identification::noisy(clean.target(), db, spec.noise_seed),
        None => clean.target().clone(),
    };
    let p = Identification::new(rig, designs, target, None)?;
    let failed =
        |e: crate::problem::CostError| invalid("identification study", key, &e.to_string());
    let fit = least_squares(
        &p,
        more_starts(&p, lengths.start, start, spec.corner_fractions),
        spec,
    )
    .ok_or_else(|| invalid("identification study", key, "no start could be simulated"))?;
    let a = assess_identification(&p, &fit.x, fit.cost, &AssessOptions::default())?;
    let x = &a.polished_x;
    let u = uncertainty::at_optimum(&p, p.designs(), x).map_err(failed)?;
    let se = |k: usize| u.parameters[k].std_error.unwrap_or(f64::NAN);
    let c = |i: usize, j: usize| u.correlation.get(i).map_or(f64::NAN, |r| r[j]);
    let correlation = [c(0, 1), c(0, 2), c(1, 2)];
    let condition_number = u.condition_number.unwrap_or(f64::INFINITY);
    let on_bound: Vec<String> = a.active_bounds.iter().map(|b| b.key.clone()).collect();
    Ok(MoreRow {
        key: key.into(),
        snr_db: snr,
        cost: a.polished_cost,
        at_optimum: a.at_optimum,
        warnings: a.warnings.clone(),
        identifiable: a.at_optimum
            && on_bound.is_empty()
            && correlation
                .iter()
                .all(|r| r.abs() < spec.max_abs_correlation)
            && condition_number < spec.max_condition_number,
        on_bound,
        starts: fit.starts,
        reached: fit.reached,
        evaluations: fit.evaluations,
        value: [x[0], x[1], x[2]],
        std_error: [se(0), se(1), se(2)],
        relative_se: se(2) / reference,
        condition_number,
        correlation,
    })
}

/// A multi-start fit: its best design and cost, its local runs, how many of them
/// reached the best design, and its simulations.
struct Fit {
    x: Vec<f64>,
    cost: f64,
    starts: usize,
    reached: usize,
    evaluations: usize,
}

/// Least squares with restarts as `synth` runs it (the registry's Levenberg-Marquardt:
/// the given starts evaluated first, a descent from each in order of their cost, then
/// from uniform points drawn from `spec.restart_seed`) with the whole budget; a local
/// run reached the best design when its own best lies within `spec.same_optimum` of
/// each bound's width of it. `None` if no design could be simulated.
fn least_squares(p: &Identification, starts: Vec<Vec<f64>>, spec: &More) -> Option<Fit> {
    let setup = Setup::new(p.bounds(), starts, spec.restart_seed, GaOptions::default());
    let (out, runs) = run_recorded::<LmRun, _>(p, &setup, spec.budget as u64, &mut Silent);
    let (x, cost) = out.best?;
    let near = |y: &[f64]| {
        y.iter()
            .zip(&x)
            .zip(&setup.bounds)
            .all(|((a, b), bd)| (a - b).abs() <= spec.same_optimum * bd.width())
    };
    let reached = runs
        .iter()
        .filter(|r| r.best.as_ref().is_some_and(|(y, _)| near(y)))
        .count();
    Some(Fit {
        starts: runs.len(),
        reached,
        evaluations: out.totals.evaluations as usize,
        x,
        cost,
    })
}

/// The starts of a three-parameter fit: the lengths' start with the third parameter at
/// `third`, then the 8 corners of the box at the fractions `corners` of each bound.
fn more_starts(
    p: &Identification,
    lengths: [f64; 2],
    third: f64,
    corners: [f64; 2],
) -> Vec<Vec<f64>> {
    let b = p.bounds();
    let at = |j: usize, f: f64| b[j].lower + f * (b[j].upper - b[j].lower);
    let mut v = vec![vec![lengths[0], lengths[1], third]];
    for k in 0..8 {
        let f = |bit: usize| corners[k >> bit & 1];
        v.push(vec![at(0, f(0)), at(1, f(1)), at(2, f(2))]);
    }
    v
}

fn model_form_sentence(rows: &[ModelFormRow]) -> String {
    let max_bias = rows
        .iter()
        .flat_map(|r| r.bias)
        .fold(0.0_f64, |m, b| m.max(b.abs()));
    let covered = rows.iter().filter(|r| r.covers[0] && r.covers[1]).count();
    let best = rows
        .iter()
        .filter(|r| r.stiffening == "nonlinear" && r.modes == 4)
        .flat_map(|r| r.bias)
        .fold(0.0_f64, |m, b| m.max(b.abs()));
    format!(
        "Over {} peer fits the largest bias is {:.3} mm (nonlinear stiffening with 4 modes: at most {:.1} um); the white-noise 95 % interval covers both lengths in {covered} of {} fits: the residual is systematic model-form error, not noise, so these intervals are too narrow.",
        rows.len(),
        max_bias * 1e3,
        best * 1e6,
        rows.len()
    )
}

fn noise_sentence(rows: &[NoiseRow], tolerance: f64) -> String {
    let n = rows.first().map_or(0, |r| r.seeds);
    let cov: Vec<String> = rows
        .iter()
        .map(|r| {
            format!(
                "{} dB: {} % / {} %",
                r.snr_db,
                100 * r.coverage[0] / r.seeds,
                100 * r.coverage[1] / r.seeds
            )
        })
        .collect();
    let worst = rows.iter().map(|r| r.within).min().unwrap_or(0);
    format!(
        "Coverage of the 95 % intervals for l1 / l2 over {} seeds per SNR, new draws at each SNR: {} (binomial sd of a 95 % coverage over {} fits: {:.1} %); at least {worst} of {} fits lie within {} mm at every SNR.",
        n,
        cov.join(", "),
        n,
        (0.95 * 0.05 / n as f64).sqrt() * 100.0,
        n,
        num(tolerance * 1e3)
    )
}

fn more_sentence(rows: &[MoreRow]) -> String {
    let judge = |key: &str| {
        let r: Vec<&MoreRow> = rows.iter().filter(|r| r.key == key).collect();
        let yes = r.iter().all(|r| r.identifiable);
        let noisy = r.iter().find(|r| r.snr_db.is_some());
        let (cond, corr, rse) = noisy.map_or((f64::NAN, f64::NAN, f64::NAN), |r| {
            let c = r.correlation.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
            (r.condition_number, c, r.relative_se)
        });
        let mut why: Vec<String> = Vec::new();
        if r.iter().any(|r| !r.at_optimum) {
            why.push("a fit ends away from a verified optimum".into());
        }
        let mut bound: Vec<&str> = r
            .iter()
            .flat_map(|r| r.on_bound.iter().map(String::as_str))
            .collect();
        bound.sort_unstable();
        bound.dedup();
        if !bound.is_empty() {
            why.push(format!("a fit ends on the bound of {}", bound.join(", ")));
        }
        why.push(format!(
            "condition number {cond:.3e}, largest |correlation| {corr:.5}, relative standard error of the third parameter at {} dB {:.2} %",
            noisy.and_then(|r| r.snr_db).unwrap_or(f64::NAN),
            rse * 100.0
        ));
        format!(
            "({key}) is {} ({})",
            if yes {
                "identifiable"
            } else {
                "not identifiable"
            },
            why.join("; ")
        )
    };
    let mut keys: Vec<&str> = Vec::new();
    for r in rows {
        if !keys.contains(&r.key.as_str()) {
            keys.push(&r.key);
        }
    }
    let judged: Vec<String> = keys.iter().map(|k| judge(k)).collect();
    format!("With l1 and l2, {}.", judged.join("; "))
}
