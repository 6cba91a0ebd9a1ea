//! The four-bar study (`experiments/studies/four-bar.toml`): the second mechanism's
//! rig, its validation numbers ([`crate::mechanism::four_bar::checks`]: rigid limit and
//! energy balance), its synthesis over seeds (every experiment of the file through the
//! one synthesis pipeline with its own method, each best design described as
//! `summary.json` describes it) and the optimiser comparison at equal budgets on one
//! experiment ([`crate::experiment::compare::run`]); for the figures, the preset's
//! response (with the FE peer's curves at the preset) and the synthesis cost over the
//! study file's 2-D slices of design spaces. Results go to `four-bar/` of the results
//! folder; the report's section and its figures are drawn from them
//! ([`crate::experiment::model::four_bar_figures`]).

use crate::experiment::compare::{self, Comparison, Plan};
use crate::experiment::file::four_bar_study::{
    FourBarLandscape, FourBarStudy, FourBarValidation, PeerCase,
};
use crate::experiment::results::file_error;
use crate::experiment::studies::{describe, synth};
use crate::experiment::{invalid, ExperimentError, LoadedExperiment};
use crate::io::csv_bytes;
use crate::mechanism::four_bar::{checks, FourBarRig};
use crate::solve::ga::NoopObserver;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the study computed (written as `four-bar/summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FourBarResults {
    pub rig: String,
    /// (quantity, value) rows of the rig.
    pub rig_rows: Vec<[String; 2]>,
    pub validation: Validation,
    /// The engine against the FE peer's curves.
    pub peer: Vec<PeerGap>,
    pub seeds: u64,
    /// "Recovered": every design variable within this relative error of the truth.
    pub recovered_relative: f64,
    /// The preset is validated within this relative RMS gap of the peer's deflection.
    pub peer_goal: f64,
    pub synthesis: Vec<SynthRow>,
    /// The coupler models the synthesis and the comparison simulate, each at the preset
    /// against the preset's peer curve over its own samples (empty without a peer case
    /// at the preset, or in folders of older versions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub synthesis_models: Vec<ModelGap>,
    pub comparison: ComparisonSummary,
    /// The number of cost slices the study computed (`four-bar/landscape.csv` holds
    /// them; 0: the study file has no `[landscape]`), so that a missing or extra file
    /// is noticed when the folder is read; absent in folders of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub landscape_slices: Option<usize>,
    /// The comparison's runs (`four-bar/compare/`); none when read back from
    /// `summary.json`.
    #[serde(skip)]
    pub compared: Option<Comparison>,
    /// The preset's response and the FE peer's curves at the preset
    /// (`four-bar/response.csv`).
    #[serde(skip)]
    pub response: Vec<ResponseCurve>,
    /// The cost over the study file's slices (`four-bar/landscape.csv`); empty without
    /// `[landscape]`.
    #[serde(skip)]
    pub landscape: Vec<CostSlice>,
}

/// One curve of the response: the coupler's midpoint deflection and the rocker angle
/// over time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseCurve {
    /// `engine` or the peer case's name.
    pub name: String,
    /// Time (s).
    pub t: Vec<f64>,
    /// Coupler midpoint deflection (m).
    pub w_mid: Vec<f64>,
    /// Rocker angle (rad).
    pub theta3: Vec<f64>,
}

/// The synthesis cost of one experiment over two of its design variables, the others
/// at their references.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CostSlice {
    pub experiment: String,
    /// The design variables along x and y.
    pub keys: [String; 2],
    /// Grid points along x and y (SI), from the lower to the upper bound.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Row-major cost, `cost[iy * x.len() + ix]`; NaN where the simulation fails.
    pub cost: Vec<f64>,
    /// The reference (x, y) and the cost there.
    pub reference: [f64; 3],
}

/// The validation numbers of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Largest angle gap to the closed-form analysis, coupler 1e6 x stiffer (rad).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub rigid_limit_error_rad: f64,
    /// Largest |W - (E - E0)| / max |E - E0| undamped, `energy_samples` samples over
    /// [0, `energy_span_s`] (the study file's `[validation]`).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub energy_residual: f64,
    pub energy_samples: usize,
    pub energy_span_s: f64,
}

/// The engine against one FE peer curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerGap {
    pub name: String,
    /// The peer curve's file name.
    pub curve: String,
    pub set: Vec<String>,
    /// RMS of the peer's w_mid (m).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub peer_rms_w_mid: f64,
    /// RMS(w_engine - w_peer) / RMS(w_peer) over every sample.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub w_mid_gap: f64,
    /// max |theta3_engine - theta3_peer| (rad).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub theta3_gap_rad: f64,
}

/// One model of the synthesis (the study's rig with an experiment's `rig_set`) at the
/// preset, against the preset's peer curve on the model's samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelGap {
    /// The experiments that simulate with this model (`comparison` for the comparison's).
    pub used_by: Vec<String>,
    pub rig_set: Vec<String>,
    /// The peer case compared with.
    pub peer: String,
    pub samples: usize,
    pub t_end_s: f64,
    /// RMS(w_engine - w_peer) / RMS(w_peer) over the model's samples.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub w_mid_gap: f64,
    /// max |theta3_engine - theta3_peer| (rad).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub theta3_gap_rad: f64,
}

/// One synthesis run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthRow {
    pub experiment: String,
    pub seed: u64,
    pub method: String,
    pub keys: Vec<String>,
    #[serde(deserialize_with = "crate::io::nan::vec")]
    pub reference: Vec<f64>,
    #[serde(deserialize_with = "crate::io::nan::vec")]
    pub best: Vec<f64>,
    /// max_i |best_i - reference_i| / |reference_i|.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub max_relative_error: f64,
    pub recovered: bool,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub cost: f64,
    pub evaluations: u64,
    pub at_optimum: bool,
    pub warnings: usize,
    pub condition_number: Option<f64>,
    /// Largest |correlation| between two design variables at the optimum.
    pub max_correlation: Option<f64>,
}

/// The optimiser comparison, per method over the seeded instances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonSummary {
    pub experiment: String,
    pub set: Vec<String>,
    pub seeds: u64,
    pub budget: u64,
    /// The success tolerance of each design variable, in its display unit, e.g.
    /// "crank.length 0.1 mm" (a run succeeds when every variable is within its own).
    pub tolerances: Vec<String>,
    pub methods: Vec<MethodRow>,
}

/// One method's runs on the seeded instances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodRow {
    pub method: String,
    pub runs: usize,
    /// Runs whose design is within the comparison's success tolerance.
    pub successes: usize,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub median_error: f64,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub best_error: f64,
}

/// The four-bar rig of the study file: a regular file (a FIFO or a device would block
/// the read; see [`crate::io::open_input`]), then the rig's loader.
fn load_rig(path: &Path, set: &[String]) -> Result<FourBarRig, ExperimentError> {
    crate::io::open_input("rig", path, crate::io::MAX_TOML_BYTES)
        .map_err(|e| file_error(path, e.rule))?;
    Ok(FourBarRig::load(path, set)?)
}

/// Run the study of the file at `path`.
pub fn run(path: &Path) -> Result<FourBarResults, ExperimentError> {
    let study = FourBarStudy::load(path)?;
    let rig = load_rig(&study.rig, &[])?;
    // the validated coupler model costs seconds per run: the checks, the peer cases and
    // the preset's response run side by side (each result kept in the study's order)
    let (validation, (compared_to_peer, engine)) = rayon::join(
        || validate(&rig, &study.validation),
        || {
            rayon::join(
                || {
                    study
                        .peer
                        .par_iter()
                        .map(|c| against_curve(&load_rig(&study.rig, &c.set)?, c, false))
                        .collect::<Vec<_>>()
                },
                || engine_curve(&rig),
            )
        },
    );
    let validation = validation?;
    let (peer, curves): (Vec<PeerGap>, Vec<ResponseCurve>) = (compared_to_peer
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?)
    .into_iter()
    .unzip();
    // the engine's response, then the peer's at the preset (the cases without `set`)
    let preset = (peer.iter().zip(curves)).filter(|(g, _)| g.set.is_empty());
    let response = std::iter::once(engine?)
        .chain(preset.map(|(_, c)| c))
        .collect();
    let jobs: Vec<(usize, u64)> = (0..study.experiments.len())
        .flat_map(|i| (0..study.seeds).map(move |s| (i, s)))
        .collect();
    // each experiment's problem (its target simulated) once, for all its seeds
    let loaded: Vec<super::runs::Loaded> = study
        .experiments
        .iter()
        .map(|p| super::runs::load(LoadedExperiment::load(p, &[])?))
        .collect::<Result<_, _>>()?;
    let synthesis = jobs
        .par_iter()
        .map(|&(i, seed)| synthesis_row(&loaded[i], seed, study.recovered_relative))
        .collect::<Result<Vec<_>, _>>()?;
    let landscape = match &study.landscape {
        Some(l) => cost_slices(l, &study, &loaded)?,
        None => Vec::new(),
    };
    let c = &study.comparison;
    let exp = LoadedExperiment::load(&c.experiment, &c.set)?;
    let synthesis_models = model_gaps(&study, &loaded, &exp)?;
    let (compared, _) = compare::run(&exp, &Plan::reproduce(c.budget, c.seeds)?)?;
    Ok(FourBarResults {
        rig: rig.name.clone(),
        rig_rows: rig_rows(&rig),
        validation,
        peer,
        seeds: study.seeds,
        recovered_relative: study.recovered_relative,
        peer_goal: study.validation.peer_goal,
        synthesis,
        synthesis_models,
        comparison: ComparisonSummary {
            experiment: exp.experiment.name.clone(),
            set: c.set.clone(),
            seeds: c.seeds,
            budget: c.budget,
            tolerances: tolerance_words(&exp.experiment),
            methods: method_rows(&compared),
        },
        compared: Some(compared),
        response,
        landscape_slices: Some(landscape.len()),
        landscape,
    })
}

/// The preset's response as the engine simulates it on the rig's own samples.
fn engine_curve(rig: &FourBarRig) -> Result<ResponseCurve, ExperimentError> {
    let traj = crate::mechanism::four_bar::simulate(rig).map_err(|e| {
        invalid(
            "four-bar: rig",
            &rig.name,
            &format!("the preset's simulation failed: {e}"),
        )
    })?;
    let s = &traj.samples;
    Ok(ResponseCurve {
        name: "engine".into(),
        t: s.iter().map(|s| s.t).collect(),
        w_mid: s.iter().map(|s| s.w_mid).collect(),
        theta3: s.iter().map(|s| s.p[2]).collect(),
    })
}

/// The cost over every slice of `l`: each experiment's problem (the synthesis's own,
/// reused when the experiment is one of the synthesis's) evaluated on the grid, all
/// cells of a slice in one batch over the worker threads.
fn cost_slices(
    l: &FourBarLandscape,
    study: &FourBarStudy,
    loaded: &[super::runs::Loaded],
) -> Result<Vec<CostSlice>, ExperimentError> {
    let mut out = Vec::with_capacity(l.slice.len());
    for c in &l.slice {
        let own;
        let (exp, _, problem) = match study.experiments.iter().position(|p| *p == c.experiment) {
            Some(i) => &loaded[i],
            None => {
                own = super::runs::load(LoadedExperiment::load(&c.experiment, &[])?)?;
                &own
            }
        };
        let keys = exp.experiment.keys();
        let at = |k: &str| keys.iter().position(|x| *x == k);
        let (Some(ix), Some(iy)) = (at(&c.axes[0]), at(&c.axes[1])) else {
            return Err(invalid(
                "four-bar: landscape.slice.axes",
                format!("{:?}", c.axes),
                &format!("must name design variables of {}", exp.experiment.name),
            ));
        };
        let reference = references(&exp.experiment);
        let designs = problem.designs();
        let (x, y) = (
            designs[ix].bound.grid(l.points),
            designs[iy].bound.grid(l.points),
        );
        let cells: Vec<Vec<f64>> = (y.iter().flat_map(|&b| x.iter().map(move |&a| (a, b))))
            .map(|(a, b)| {
                let mut d = reference.clone();
                (d[ix], d[iy]) = (a, b);
                d
            })
            .chain([reference.clone()])
            .collect();
        let mut cost = super::study::costs(problem, &cells, f64::NAN);
        let at_reference = cost.pop().unwrap_or(f64::NAN);
        out.push(CostSlice {
            experiment: exp.experiment.name.clone(),
            keys: [c.axes[0].clone(), c.axes[1].clone()],
            x,
            y,
            cost,
            reference: [reference[ix], reference[iy], at_reference],
        });
    }
    Ok(out)
}

fn validate(rig: &FourBarRig, v: &FourBarValidation) -> Result<Validation, ExperimentError> {
    let named = |what: &str, e: crate::mechanism::four_bar::FourBarError| {
        invalid("four-bar: rig", &rig.name, &format!("{what} failed: {e}"))
    };
    Ok(Validation {
        rigid_limit_error_rad: checks::rigid_limit_error(rig)
            .map_err(|e| named("the rigid-limit check", e))?,
        energy_residual: checks::energy_balance(rig, v.energy_span_s, v.energy_samples)
            .map_err(|e| {
                let what = format!(
                    "the energy check of the study file's [validation] (energy_span_s = {}, energy_samples = {})",
                    crate::rig::fmt_num(v.energy_span_s),
                    v.energy_samples
                );
                named(&what, e)
            })?,
        energy_samples: v.energy_samples,
        energy_span_s: v.energy_span_s,
    })
}

/// `rig` simulated on its own samples against the peer case's curve (its times must be
/// the rig's, row for row; with `leading`, its first rows, the curve may run longer):
/// the gaps, and the peer's curve on the rig's times.
fn against_curve(
    rig: &FourBarRig,
    case: &PeerCase,
    leading: bool,
) -> Result<(PeerGap, ResponseCurve), ExperimentError> {
    use crate::identify::target::{rms, Target};
    let read = if leading {
        Target::from_csv_leading
    } else {
        Target::from_csv
    };
    let shown = case.curve.display().to_string();
    let bad = |rule: String| invalid("four-bar: peer.curve", &shown, &rule);
    let traj = crate::mechanism::four_bar::simulate(rig)
        .map_err(|e| bad(format!("the engine's run failed: {e}")))?;
    let t: Vec<f64> = traj.samples.iter().map(|s| s.t).collect();
    let columns = ["w_mid".to_string(), "theta3".to_string()];
    let peer = read(&case.curve, "t", &columns, &t).map_err(|e| bad(e.to_string()))?;
    let [w_mid, theta3]: [Vec<f64>; 2] = peer
        .values
        .try_into()
        .map_err(|_| bad("two columns expected".into()))?;
    let diff: Vec<f64> = (traj.samples.iter().zip(&w_mid))
        .map(|(s, p)| s.w_mid - p)
        .collect();
    let gap = PeerGap {
        name: case.name.clone(),
        curve: (case.curve.file_name()).map_or(shown.clone(), |n| n.to_string_lossy().into()),
        set: case.set.clone(),
        peer_rms_w_mid: rms(&w_mid),
        w_mid_gap: rms(&diff) / rms(&w_mid),
        theta3_gap_rad: (traj.samples.iter().zip(&theta3))
            .map(|(s, p)| (s.p[2] - p).abs())
            .fold(0.0, f64::max),
    };
    let name = format!("FE peer ({})", case.name);
    Ok((
        gap,
        ResponseCurve {
            name,
            t,
            w_mid,
            theta3,
        },
    ))
}

/// Each distinct model of the synthesis and of the comparison (`compared`) on the
/// study's rig, at the preset against the preset's peer curve (the `[[peer]]` case
/// without `set`); an experiment on another rig file has no peer here and is left out.
fn model_gaps(
    study: &FourBarStudy,
    loaded: &[super::runs::Loaded],
    compared: &LoadedExperiment,
) -> Result<Vec<ModelGap>, ExperimentError> {
    let Some(case) = study.peer.iter().find(|c| c.set.is_empty()) else {
        return Ok(Vec::new());
    };
    let same_file = |p: &Path| match (p.canonicalize(), study.rig.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => p == study.rig,
    };
    let users = loaded
        .iter()
        .map(|(e, _, _)| (e, e.experiment.name.clone()))
        .chain(std::iter::once((compared, "comparison".to_string())));
    let mut out: Vec<ModelGap> = Vec::new();
    for (exp, name) in users {
        if !same_file(&exp.rig_path()) {
            continue;
        }
        let set = &exp.experiment.rig_set;
        if let Some(m) = out.iter_mut().find(|m| m.rig_set == *set) {
            m.used_by.push(name);
            continue;
        }
        let rig = load_rig(&study.rig, set)?;
        let (g, _) = against_curve(&rig, case, true)?;
        out.push(ModelGap {
            used_by: vec![name],
            rig_set: set.clone(),
            peer: case.name.clone(),
            samples: rig.simulation.samples,
            t_end_s: rig.simulation.t_end,
            w_mid_gap: g.w_mid_gap,
            theta3_gap_rad: g.theta3_gap_rad,
        });
    }
    Ok(out)
}

/// Each design variable's success tolerance in its display unit ("crank.length 0.1 mm").
fn tolerance_words(e: &crate::experiment::Experiment) -> Vec<String> {
    e.design
        .iter()
        .zip(e.tolerances())
        .map(|(d, t)| {
            let scale = d.display_scale.unwrap_or(1.0);
            let unit = d
                .display_unit
                .as_deref()
                .map_or(String::new(), |u| format!(" {u}"));
            format!(
                "{} {}{unit}",
                d.key,
                crate::experiment::model::format::short(t * scale)
            )
        })
        .collect()
}

/// Each design variable's reference (NaN where it has none).
fn references(e: &crate::experiment::Experiment) -> Vec<f64> {
    e.design
        .iter()
        .map(|d| d.reference.unwrap_or(f64::NAN))
        .collect()
}

/// max_i |best_i - reference_i| / |reference_i|.
fn max_relative_error(best: &[f64], reference: &[f64]) -> f64 {
    best.iter()
        .zip(reference)
        .map(|(b, t)| ((b - t) / t).abs())
        .fold(0.0, f64::max)
}

/// The experiment's method at `seed` (the seed draws the initial designs), its best
/// design described.
fn synthesis_row(
    (exp, rig, problem): &super::runs::Loaded,
    seed: u64,
    recovered_relative: f64,
) -> Result<SynthRow, ExperimentError> {
    let r = synth::run_with(exp, rig, problem, seed, &mut NoopObserver)?;
    let d = describe::describe(problem, r.best(), r.solution.cost);
    let reference = references(&exp.experiment);
    let max_relative_error = max_relative_error(r.best(), &reference);
    let c = &d.uncertainty.correlation;
    let max_correlation = (d.at_optimum && !c.is_empty()).then(|| {
        (c.iter().enumerate())
            .flat_map(|(i, row)| &row[..i])
            .fold(0.0, |m: f64, r| m.max(r.abs()))
    });
    Ok(SynthRow {
        experiment: exp.experiment.name.clone(),
        seed,
        method: r.solution.method.clone(),
        keys: exp
            .experiment
            .keys()
            .iter()
            .map(|k| k.to_string())
            .collect(),
        recovered: max_relative_error < recovered_relative,
        reference,
        best: r.best().to_vec(),
        max_relative_error,
        cost: r.solution.cost,
        evaluations: r.solution.evaluations,
        at_optimum: d.at_optimum,
        warnings: d.warnings.len(),
        condition_number: d.uncertainty.condition_number.filter(|_| d.at_optimum),
        max_correlation,
    })
}

/// `four-bar/summary.json` (at `path`) as read back for a report, against what can be
/// derived from it and from the checked comparison of `compare_dir`: the optimiser
/// table is the comparison's own runs' (per method as the study makes it), each synthesis row's error and
/// verdict follow from its best design and reference, gaps and statistics are numbers
/// of their kind. A folder edited by hand (or by another version) is refused, naming the
/// field, rather than shown with numbers no run produced.
pub fn check_read(
    path: &Path,
    r: FourBarResults,
    compare_dir: &Path,
) -> Result<FourBarResults, ExperimentError> {
    let ensure = |ok: bool, field: String, rule: String| match ok {
        true => Ok(()),
        false => Err(file_error(path, format!("{field}: {rule}"))),
    };
    let compared = crate::experiment::compare::read(compare_dir)?;
    let (m, c) = (&compared.manifest, &r.comparison);
    ensure(
        c.experiment == m.experiment && c.seeds == m.seeds && c.budget == m.budget,
        "comparison".into(),
        format!(
            "experiment {:?}, {} seeds, budget {} must be the comparison's own ({:?}, {}, {} in {})",
            c.experiment,
            c.seeds,
            c.budget,
            m.experiment,
            m.seeds,
            m.budget,
            compare_dir.join("manifest.json").display()
        ),
    )?;
    let json = |rows: &[MethodRow]| serde_json::to_value(rows).ok();
    ensure(
        json(&c.methods) == json(&method_rows(&compared)),
        "comparison.methods".into(),
        format!(
            "must be what {} gives (runs, runs within tolerance, median and best cost per method)",
            compare_dir.join("runs.csv").display()
        ),
    )?;
    for (i, row) in r.synthesis.iter().enumerate() {
        let field = |name: &str| format!("synthesis[{i}].{name}");
        let error = max_relative_error(&row.best, &row.reference);
        let n = row.keys.len();
        ensure(
            row.best.len() == n && row.reference.len() == n,
            field("best"),
            "one value per design variable, as its reference".into(),
        )?;
        ensure(
            error.to_bits() == row.max_relative_error.to_bits(),
            field("max_relative_error"),
            format!(
                "{} must be max |best - reference| / |reference| = {error}",
                row.max_relative_error
            ),
        )?;
        ensure(
            row.recovered == (error < r.recovered_relative),
            field("recovered"),
            format!(
                "{} must say whether that error {error} is below recovered_relative = {}",
                row.recovered, r.recovered_relative
            ),
        )?;
        let statistic = row
            .condition_number
            .is_none_or(|k| k.is_finite() && k >= 1.0)
            && row.max_correlation.is_none_or(|c| (0.0..=1.0).contains(&c))
            && (row.at_optimum
                || (row.condition_number.is_none() && row.max_correlation.is_none()))
            && row.cost.is_finite()
            && row.cost >= 0.0;
        ensure(
            statistic,
            field("condition_number"),
            "a condition number >= 1, a largest |correlation| in [0, 1] (both only at a verified optimum) and a finite cost >= 0".into(),
        )?;
    }
    let gap = |g: f64| g.is_finite() && g >= 0.0;
    for (i, p) in r.peer.iter().enumerate() {
        ensure(
            gap(p.w_mid_gap) && gap(p.theta3_gap_rad) && p.peer_rms_w_mid > 0.0,
            format!("peer[{i}]"),
            "gaps finite and >= 0, the peer's RMS > 0".into(),
        )?;
    }
    for (i, g) in r.synthesis_models.iter().enumerate() {
        let stated = |key: &str| {
            g.rig_set
                .iter()
                .filter_map(|e| e.split_once('='))
                .filter(|(k, _)| k.trim() == key)
                .filter_map(|(_, v)| v.trim().parse::<f64>().ok())
                .next_back()
        };
        let consistent = stated("simulation.t_end").is_none_or(|t| t == g.t_end_s)
            && stated("simulation.samples").is_none_or(|n| n == g.samples as f64);
        ensure(
            gap(g.w_mid_gap)
                && gap(g.theta3_gap_rad)
                && g.samples >= 2
                && g.t_end_s > 0.0
                && consistent
                && !g.used_by.is_empty(),
            format!("synthesis_models[{i}]"),
            "gaps finite and >= 0, samples and t_end_s those of its rig_set, used by an experiment"
                .into(),
        )?;
    }
    Ok(r)
}

/// Per method of the comparison (in its order), its seeded runs.
fn method_rows(c: &Comparison) -> Vec<MethodRow> {
    (c.manifest.methods.iter())
        .map(|m| {
            let runs = c.records(m);
            let errors: Vec<f64> = runs.iter().map(|r| r.best_error).collect();
            MethodRow {
                method: m.clone(),
                runs: runs.len(),
                successes: runs.iter().filter(|r| r.success).count(),
                median_error: super::stats::median(&errors),
                best_error: errors.iter().copied().reduce(f64::min).unwrap_or(f64::NAN),
            }
        })
        .collect()
}

fn rig_rows(rig: &FourBarRig) -> Vec<[String; 2]> {
    use crate::rig::fmt_num;
    let mm = |v: f64| format!("{} mm", fmt_num(v * 1e3));
    let c = &rig.coupler;
    vec![
        ["ground l0".into(), mm(rig.ground.length)],
        ["crank l1 (rigid)".into(), mm(rig.crank.length)],
        ["coupler l2 (flexible)".into(), mm(c.length)],
        ["rocker l3 (rigid)".into(), mm(rig.rocker.length)],
        [
            "coupler section, E, density".into(),
            format!(
                "{} x {} mm, {} GPa, {} kg/m^3",
                fmt_num(c.width * 1e3),
                fmt_num(c.height * 1e3),
                fmt_num(c.youngs_modulus * 1e-9),
                fmt_num(c.density)
            ),
        ],
        ["coupler lateral modes".into(), c.lateral_modes.to_string()],
        [
            "crank speed".into(),
            format!(
                "{} rad/s ({} rpm)",
                fmt_num((rig.drive.omega * 1e3).round() / 1e3),
                fmt_num((rig.drive.omega * 30.0 / std::f64::consts::PI).round())
            ),
        ],
        [
            "simulated".into(),
            format!(
                "{} s, {} samples",
                fmt_num(rig.simulation.t_end),
                rig.simulation.samples
            ),
        ],
    ]
}

/// `four-bar/summary.json`, `four-bar/synthesis.csv`, `four-bar/response.csv`,
/// `four-bar/landscape.csv` (with `[landscape]`) and the comparison's files under
/// `four-bar/compare/`.
pub fn write(dir: &Path, r: &FourBarResults) -> std::io::Result<()> {
    let sub = dir.join("four-bar");
    std::fs::create_dir_all(&sub)?;
    let write = |name: &str, bytes: &[u8]| crate::io::write_replacing(&sub.join(name), bytes);
    write(
        "summary.json",
        &serde_json::to_vec_pretty(r).expect("serialises"),
    )?;
    write("synthesis.csv", &synthesis_csv(&r.synthesis))?;
    write(RESPONSE_CSV, &response_csv(&r.response))?;
    if !r.landscape.is_empty() {
        write(LANDSCAPE_CSV, &landscape_csv(&r.landscape))?;
    }
    let cmp = sub.join("compare");
    std::fs::create_dir_all(&cmp)?;
    match &r.compared {
        Some(c) => c
            .write(&cmp, None)
            .map_err(|e| std::io::Error::other(e.to_string())),
        None => Ok(()),
    }
}

/// The response's file under `four-bar/`: `curve,t_s,w_mid_m,theta3_rad`, one row per
/// sample of each curve (SI).
pub(crate) const RESPONSE_CSV: &str = "response.csv";
/// The landscape's file under `four-bar/`:
/// `experiment,x_key,y_key,layer,x_si,y_si,cost`, layer `cell` for each grid cell
/// (row-major: x fastest) and `reference` for the reference; cost `NaN` where the
/// simulation fails.
pub(crate) const LANDSCAPE_CSV: &str = "landscape.csv";
/// The columns of [`RESPONSE_CSV`].
pub(crate) const RESPONSE_HEADER: [&str; 4] = ["curve", "t_s", "w_mid_m", "theta3_rad"];
/// The columns of [`LANDSCAPE_CSV`].
pub(crate) const LANDSCAPE_HEADER: [&str; 7] = [
    "experiment",
    "x_key",
    "y_key",
    "layer",
    "x_si",
    "y_si",
    "cost",
];

fn strings<const N: usize>(v: [&dyn std::fmt::Display; N]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// `four-bar/response.csv` (see [`RESPONSE_CSV`]).
pub(crate) fn response_csv(curves: &[ResponseCurve]) -> Vec<u8> {
    let rows = curves.iter().flat_map(|c| {
        (c.t.iter().zip(&c.w_mid).zip(&c.theta3)).map(|((t, w), th)| strings([&c.name, t, w, th]))
    });
    csv_bytes(&RESPONSE_HEADER, rows)
}

/// `four-bar/landscape.csv` (see [`LANDSCAPE_CSV`]).
pub(crate) fn landscape_csv(slices: &[CostSlice]) -> Vec<u8> {
    let rows = slices.iter().flat_map(|s| {
        let nx = s.x.len();
        let [k0, k1] = &s.keys;
        let [x, y, c] = s.reference;
        let cells =
            (s.cost.iter().enumerate()).map(move |(i, c)| ("cell", s.x[i % nx], s.y[i / nx], *c));
        cells
            .chain([("reference", x, y, c)])
            .map(move |(layer, x, y, c)| strings([&s.experiment, k0, k1, &layer, &x, &y, &c]))
    });
    csv_bytes(&LANDSCAPE_HEADER, rows)
}

/// `four-bar/synthesis.csv`: one row per design variable of each synthesis run.
fn synthesis_csv(rows: &[SynthRow]) -> Vec<u8> {
    const HEADER: &str = "experiment,seed,method,key,reference_si,best_si,max_relative_error,recovered,cost,evaluations,at_optimum,warnings";
    let lines = rows.iter().flat_map(|r| {
        let (e, c) = (
            format!("{:e}", r.max_relative_error),
            format!("{:e}", r.cost),
        );
        (r.keys.iter().zip(r.reference.iter().zip(&r.best))).map(move |(k, (t, b))| {
            strings([
                &r.experiment,
                &r.seed,
                &r.method,
                k,
                t,
                b,
                &e,
                &r.recovered,
                &c,
                &r.evaluations,
                &r.at_optimum,
                &r.warnings,
            ])
        })
    });
    csv_bytes(&HEADER.split(',').collect::<Vec<_>>(), lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tolerances_are_the_experiments_in_its_units() {
        let path = Path::new("experiments/four-bar/lengths-reduced.toml");
        let mut exp = LoadedExperiment::load(path, &[]).unwrap().experiment;
        let words = tolerance_words(&exp);
        assert_eq!(
            words,
            [
                "crank.length 0.1 mm",
                "coupler.length 0.1 mm",
                "rocker.length 0.1 mm"
            ]
        );
        exp.design[1].tolerance = Some(0.002);
        assert_eq!(tolerance_words(&exp)[1], "coupler.length 2 mm");
    }
}
