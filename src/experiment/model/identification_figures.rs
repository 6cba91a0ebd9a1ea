//! The figures of the identification section, as data computed once in
//! [`crate::experiment::studies::identification_report::study`] and as [`FigureSpec`]s drawn by `report::plot`:
//!
//! - [`ProfileStudy`]: cost slices along each parameter, the others at the optimum
//!   (`crate::identify::uncertainty::profiles`), for the paper problem at 30 dB (the scenario of
//!   `experiments/identify/lengths-30db.toml`), on the normalised axis (p - p*) / (hi - lo);
//! - [`ValleyMap`]: the noise-free cost over (l2, p3) with l1 at the truth, for p3 = the
//!   rod's Young modulus and the slider mass ratio, on a grid fine enough to show the
//!   valley as a line, drawn with the floor of the same slice (the p3 of least cost at
//!   each l2); and the profile floor (for the study file's `figures.floor_points` values of l2, (l1, p3)
//!   re-fitted: the profile of Raue et al., Bioinformatics 25, 2009,
//!   "Structural and practical identifiability analysis ... exploiting the profile
//!   likelihood"). A floor below the 95 % threshold of a 30 dB measurement,
//!   sigma sqrt(chi2_{0.95,1} / n) (the RSS increase n cost^2 / sigma^2 of a design that
//!   the noise cannot reject), means that l2 cannot be told apart there.

use crate::experiment::file::study_file::{Figures, Lengths};
use crate::experiment::model::figures::{
    Drawing, FigureSpec, Heatmap, LineChart, Marker, MarkerShape, Series, SeriesStyle,
};
use crate::experiment::model::format::{error_m, fixed, mm_pair, short};
use crate::experiment::studies::identification::noisy;
use crate::identify::lsq::{levenberg_marquardt, LmOptions};
use crate::identify::uncertainty::{self, Profile};
use crate::identify::{invalid, Design, Identification, IdentifyError, Target};
use crate::problem::CostError;
use crate::rig::Rig;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// File of the profile figure (stable: REPORT.md links it).
pub(crate) const PROFILE_FIGURE: &str = "fig_identify_profiles.png";
/// chi2 95 % quantile with 1 degree of freedom, 1.959964^2 (Abramowitz and Stegun,
/// Table 26.8).
pub(crate) const CHI2_95_1: f64 = 3.841_458_820_694_124;

/// Cost slices of one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileStudy {
    pub scenario: String,
    pub designs: Vec<Design>,
    /// The optimum and its cost (m).
    #[serde(deserialize_with = "crate::io::nan::vec")]
    pub x: Vec<f64>,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub cost: f64,
    pub profiles: Vec<Profile>,
    /// Points per profile across the bounds, as the study file asked (each profile
    /// also holds the optimum).
    pub points: usize,
}

/// Noise-free cost over (l2, p3), l1 at the truth, with its valley floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValleyMap {
    /// The third design variable.
    pub design: Design,
    /// The true (l1, l2) (m): l1 is held there, the truth marker sits at l2.
    pub truth: [f64; 2],
    /// The SNR (dB) of the measurement whose 95 % threshold is `threshold`.
    pub snr_db: f64,
    /// Grid centres: l2 (m) and p3 (SI).
    pub l2: Vec<f64>,
    pub p3: Vec<f64>,
    /// Row-major cost (m), `cost[iy * l2.len() + ix]`; NaN where a design fails.
    #[serde(deserialize_with = "crate::io::nan::vec")]
    pub cost: Vec<f64>,
    /// The floor of the slice: for every l2 of the grid, the p3 of least cost (a
    /// parabola through cost^2 of the three lowest cells) and that cost's cell value:
    /// [l2, p3, cost].
    #[serde(deserialize_with = "crate::io::nan::rows")]
    pub slice_floor: Vec<[f64; 3]>,
    /// For each of the study file's `figures.floor_points` values of l2: (l1, p3) re-fitted and the cost there (m),
    /// [l2, l1, p3, cost].
    #[serde(deserialize_with = "crate::io::nan::rows")]
    pub floor: Vec<[f64; 4]>,
    /// The 95 % threshold of a measurement at the study file's `figures.snr_db` (m).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub threshold: f64,
    /// The l2 values of the grid whose floor is below the threshold: lowest, highest (m).
    pub span: Option<[f64; 2]>,
    /// Slope k of ln p3 against ln l2 along the floor within the span (least squares,
    /// at least 3 points): the valley follows p3 ~ l2^k.
    pub exponent: Option<f64>,
}

/// The profile scenario: the paper problem at `f.snr_db`, noise seed `f.profile_seed`.
pub fn profile_study(
    rig: &Rig,
    lengths: &Lengths,
    f: &Figures,
) -> Result<ProfileStudy, IdentifyError> {
    let clean = crate::experiment::studies::identification::clean_lengths(rig, lengths)?;
    let target = noisy(clean.target(), f.snr_db, f.profile_seed);
    let p = Identification::new(rig, lengths.designs(), target, None)?;
    let fit = levenberg_marquardt(&p, &lengths.start, &LmOptions::default()).map_err(failed)?;
    let profiles = uncertainty::profiles(&p, p.designs(), &fit.x, f.profile_points);
    Ok(ProfileStudy {
        scenario: format!(
            "paper problem (l1, l2), simulated target at {} mm with {} dB noise (seed {})",
            mm_pair([lengths.reference[0] * 1e3, lengths.reference[1] * 1e3]),
            f.snr_db,
            f.profile_seed
        ),
        designs: p.designs().to_vec(),
        x: fit.x,
        cost: fit.cost,
        profiles,
        points: f.profile_points,
    })
}

fn failed(e: CostError) -> IdentifyError {
    invalid("identification figure", "fit", &e.to_string())
}

/// The valley map of (l1, l2, `third`) with the truth (`lengths.reference`, the third's
/// reference).
pub fn valley_map(
    rig: &Rig,
    lengths: &Lengths,
    third: Design,
    f: &Figures,
) -> Result<ValleyMap, IdentifyError> {
    let p3_ref = third.reference.unwrap_or(third.bound.lower);
    let mut designs = lengths.designs();
    designs.push(third.clone());
    let truth = [lengths.reference[0], lengths.reference[1], p3_ref];
    let clean = Identification::simulated(rig, designs.clone(), &truth, &["w_mid".into()])?;
    let (l2, p3) = (
        designs[1].bound.grid(f.map_cells[0]),
        third.bound.grid(f.map_cells[1]),
    );
    let cells: Vec<[f64; 3]> = p3
        .iter()
        .flat_map(|&e| l2.iter().map(move |&l| [truth[0], l, e]))
        .collect();
    let cost = crate::experiment::studies::study::costs(&clean, &cells, f64::NAN);
    let target = clean.target();
    let slice_floor = slice_floor(&l2, &p3, &cost);
    let floor = designs[1]
        .bound
        .grid(f.floor_points)
        .par_iter()
        .map(|&l| floor_point(rig, target, &designs, l, [truth[0], p3_ref]))
        .collect::<Result<Vec<_>, _>>()?;
    let probe = noisy(target, f.snr_db, 0);
    let threshold = probe.noise_sigma[0] * (CHI2_95_1 / target.len() as f64).sqrt();
    let inside: Vec<&[f64; 4]> = floor.iter().filter(|f| f[3] <= threshold).collect();
    let span = inside.first().zip(inside.last()).map(|(a, b)| [a[0], b[0]]);
    let along: Vec<(f64, f64)> = inside.iter().map(|f| (f[0].ln(), f[2].ln())).collect();
    Ok(ValleyMap {
        exponent: slope(&along),
        design: third,
        truth: lengths.reference,
        snr_db: f.snr_db,
        l2,
        p3,
        cost,
        slice_floor,
        floor,
        threshold,
        span,
    })
}

/// The floor of a slice `cost[iy * l2.len() + ix]`: in every column (l2) the row of
/// least finite cost, refined by the vertex of the parabola through cost^2 (quadratic
/// in p3 near a minimum) at it and its two neighbours; [l2, p3, least cell cost].
pub(crate) fn slice_floor(l2: &[f64], p3: &[f64], cost: &[f64]) -> Vec<[f64; 3]> {
    let nx = l2.len();
    let mut out = Vec::new();
    for (ix, &l) in l2.iter().enumerate() {
        let col: Vec<f64> = (0..p3.len()).map(|iy| cost[iy * nx + ix]).collect();
        let Some(iy) = (0..col.len())
            .filter(|&i| col[i].is_finite())
            .min_by(|&a, &b| col[a].total_cmp(&col[b]))
        else {
            continue;
        };
        let mut at = p3[iy];
        if iy > 0 && iy + 1 < col.len() && col[iy - 1].is_finite() && col[iy + 1].is_finite() {
            let (a, b, c) = (col[iy - 1].powi(2), col[iy].powi(2), col[iy + 1].powi(2));
            let h = p3[iy + 1] - p3[iy];
            let curvature = a - 2.0 * b + c;
            if curvature > 0.0 {
                at += (0.5 * h * (a - c) / curvature).clamp(-h, h);
            }
        }
        out.push([l, at, col[iy]]);
    }
    out
}

/// Least-squares slope of y on x; None below 3 points.
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    Some(sxy / sxx)
}

/// (l1, p3) fitted to `target` with l2 held at `l2`: [l2, l1, p3, cost].
fn floor_point(
    rig: &Rig,
    target: &Target,
    designs: &[Design],
    l2: f64,
    start: [f64; 2],
) -> Result<[f64; 4], IdentifyError> {
    let mut r = rig.clone();
    r.rod.length = l2;
    let free = vec![designs[0].clone(), designs[2].clone()];
    let p = Identification::new(&r, free, target.clone(), None)?;
    let fit = levenberg_marquardt(&p, &start, &LmOptions::default()).map_err(failed)?;
    Ok([l2, fit.x[0], fit.x[1], fit.cost])
}

fn display(d: &Design, v: f64) -> f64 {
    v * d.display_scale
}

fn unit(d: &Design) -> String {
    d.display_unit.clone().unwrap_or_else(|| "-".into())
}

/// The profile figure.
pub(crate) fn profile_figure(s: &ProfileStudy) -> FigureSpec {
    let mut c = LineChart {
        title: "Cost along each parameter, the others at the optimum".into(),
        x_label: "Normalised deviation (p - p*) / (hi - lo)".into(),
        y_label: "Cost, eq. 7 (m)".into(),
        y_log: true,
        ..LineChart::default()
    };
    let mut words = Vec::new();
    for (k, (p, d)) in s.profiles.iter().zip(&s.designs).enumerate() {
        let pts: Vec<(f64, f64)> = p
            .values
            .iter()
            .zip(&p.cost)
            .filter_map(|(v, c)| c.map(|c| ((v - s.x[k]) / d.bound.width(), c)))
            .collect();
        let at = |i: usize| p.cost.get(i).copied().flatten().map_or(f64::NAN, |c| c);
        words.push(format!(
            "{} (optimum {} {}, bounds [{}, {}] {}): {} m at the lower bound, {} m at the upper",
            d.key,
            fixed(display(d, s.x[k]), 4),
            unit(d),
            fixed(display(d, d.bound.lower), 1),
            fixed(display(d, d.bound.upper), 1),
            unit(d),
            error_m(at(0)),
            error_m(at(p.cost.len().saturating_sub(1)))
        ));
        let style = SeriesStyle::solid(k).with_marker(MarkerShape::Circle);
        c.series.push(Series::new(d.key.as_str(), pts, style));
    }
    FigureSpec {
        name: PROFILE_FIGURE.into(),
        caption: format!(
            "New: cost (eq. 7, m, log scale) along each parameter with the other at the optimum, {}; {} points per parameter across its bounds. Cost at the optimum {} m (the noise level). {}.",
            s.scenario,
            s.points,
            error_m(s.cost),
            words.join("; ")
        ),
        drawing: Drawing::Line(c),
    }
}

/// File of a valley map, from the last part of its key (`fig_identify_valley_<name>.png`).
pub(crate) fn valley_figure_name(key: &str) -> String {
    format!(
        "fig_identify_valley_{}.png",
        key.rsplit('.').next().unwrap_or(key)
    )
}

/// A valley map's figure.
pub fn valley_figure(v: &ValleyMap) -> FigureSpec {
    let d = &v.design;
    let mm = |l: f64| l * 1e3;
    let floor_path: Vec<(f64, f64)> = v
        .slice_floor
        .iter()
        .map(|f| (mm(f[0]), display(d, f[1])))
        .collect();
    let map = Heatmap {
        title: format!(
            "Noise-free cost over (l2, {}), l1 = {} mm",
            d.key,
            short(mm(v.truth[0]))
        ),
        x_label: "Rod length l2 (mm)".into(),
        y_label: format!("{} ({})", d.key, unit(d)),
        x: v.l2.iter().map(|&l| mm(l)).collect(),
        y: v.p3.iter().map(|&p| display(d, p)).collect(),
        values: v.cost.iter().map(|c| c.max(v.threshold)).collect(),
        log_color: true,
        color_label: "Cost, eq. 7 (m)".into(),
        paths: vec![Series::new(
            "floor of this slice",
            floor_path,
            SeriesStyle::dashed(0),
        )],
        markers: vec![Marker {
            x: mm(v.truth[1]),
            y: display(d, d.reference.unwrap_or(f64::NAN)),
            label: "truth".into(),
        }],
        ..Heatmap::default()
    };
    let span = match v.span {
        Some([a, b]) => format!(
            "l2 from {} to {} mm (at {} values of l2, step {} mm)",
            fixed(mm(a), 2),
            fixed(mm(b), 2),
            v.floor.len(),
            fixed(mm(v.floor[1][0] - v.floor[0][0]), 2)
        ),
        None => format!("no l2 of the {} tried", v.floor.len()),
    };
    let (nx, ny) = (v.l2.len(), v.p3.len());
    FigureSpec {
        name: valley_figure_name(&d.key),
        caption: format!(
            "New: noise-free cost (eq. 7, m, log colour) over l2 and {} with l1 fixed at {} mm, one simulation per cell on a {nx} x {ny} grid over the bounds ({} simulations); cells below {} m, the 95 % threshold of a {} dB measurement (sigma sqrt(chi2_0.95,1 / n)), get the lowest colour. Dashed: the floor of this slice, the {} of least cost at each l2. The span quoted in the text is of the profile, where l1 is re-fitted too: its cost stays below the threshold for {span} (identification/summary.json, `floor`).",
            d.key,
            short(mm(v.truth[0])),
            nx * ny,
            error_m(v.threshold),
            v.snr_db,
            d.key
        ),
        drawing: Drawing::Map(map),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slice_floor_finds_the_valley_between_cells() {
        // cost = |p - (0.3 + 0.1 l)| (a valley along p = 0.3 + 0.1 l): the floor's p
        // is exact (cost^2 is a parabola), not the nearest grid row.
        let l2 = [0.0, 1.0, 2.0];
        let p3: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        let cost: Vec<f64> = p3
            .iter()
            .flat_map(|p| l2.iter().map(move |l| (p - (0.33 + 0.1 * l)).abs()))
            .collect();
        let f = slice_floor(&l2, &p3, &cost);
        for (k, row) in f.iter().enumerate() {
            let want = 0.33 + 0.1 * k as f64;
            assert!((row[1] - want).abs() < 1e-9, "{row:?} vs {want}");
        }
    }
}
