//! The figures of the four-bar section, made from the study's data files in the results
//! folder (written by [`crate::experiment::studies::four_bar::write`]), not from the run
//! in memory: the preset's response from `four-bar/response.csv`, the cost over each
//! 2-D slice of a design space from `four-bar/landscape.csv` and the optimiser
//! comparison's runtime ECDF and best-so-far cost from `four-bar/compare/`. Drawn by
//! `report::plot` like every figure.
//!
//! Units in the figures: lengths and deflections in mm, angles in rad, time in s; the
//! cost is the identification's (RMS of the residuals, each scaled by 1 / RMS of its
//! target column: dimensionless).

use crate::experiment::compare::figures::{ecdf_figure_of, error_figure_of, ErrorWords};
use crate::experiment::model::figures::{
    chart, mm_series, Drawing, FigureSpec, Heatmap, Marker, Series, SeriesStyle, MAP_SIZE,
    TIME_LABEL,
};
use crate::experiment::model::format::error_m;
use crate::experiment::model::identification_figures::slice_floor;
use crate::experiment::results::file_error;
use crate::experiment::results::table::Table;
use crate::experiment::studies::four_bar::{
    ResponseCurve, LANDSCAPE_CSV, LANDSCAPE_HEADER, RESPONSE_CSV, RESPONSE_HEADER,
};
use crate::experiment::ExperimentError;
use std::path::Path;

/// The response figures: the coupler's midpoint deflection and the rocker angle.
pub(crate) const RESPONSE_W_MID_FIGURE: &str = "fig_four_bar_response_w_mid.png";
pub(crate) const RESPONSE_THETA3_FIGURE: &str = "fig_four_bar_response_theta3.png";
/// The optimiser comparison's figures.
pub(crate) const ECDF_FIGURE: &str = "fig_four_bar_ecdf.png";
pub(crate) const ERROR_FIGURE: &str = "fig_four_bar_cost_vs_budget.png";
/// Cells of a landscape below this fraction of the slice's largest cost get the lowest
/// colour (the slice passes through the reference, where the cost of a noise-free
/// target is zero, and a log scale would otherwise span the round-off).
pub(crate) const LANDSCAPE_FLOOR_FRACTION: f64 = 1e-4;

/// The four-bar's cost, as the comparison figures name it.
const COST: ErrorWords = ErrorWords {
    noun: "cost",
    noun_capital: "Cost",
    definition: "RMS of the scaled residuals",
    unit: "",
    axis_unit: "-",
};

/// Every figure of the four-bar section from the files under `results/four-bar/`:
/// response, landscape slices, ECDF and best-so-far cost. `slices` is the number of
/// landscape slices `summary.json` records: `landscape.csv` must then hold exactly
/// these (0: no file); `None` (a folder of an older version): the file's, if any.
pub fn figures(results: &Path, slices: Option<usize>) -> Result<Vec<FigureSpec>, ExperimentError> {
    let dir = results.join("four-bar");
    let mut out = response_figures(&Table::with_header(
        &dir.join(RESPONSE_CSV),
        &RESPONSE_HEADER,
    )?)?;
    let landscape = dir.join(LANDSCAPE_CSV);
    let present = landscape.exists();
    match slices {
        Some(0) if present => {
            return Err(file_error(
                &landscape,
                "is here, but four-bar/summary.json records no landscape (the study file had no [landscape])",
            ))
        }
        Some(n) if n > 0 && !present => {
            return Err(file_error(
                &landscape,
                format!("is missing: four-bar/summary.json records {n} landscape slices"),
            ))
        }
        _ => {}
    }
    if present {
        let slices_read = self::slices(&Table::with_header(&landscape, &LANDSCAPE_HEADER)?)?;
        if let Some(n) = slices.filter(|&n| n != slices_read.len()) {
            return Err(file_error(
                &landscape,
                format!(
                    "holds {} slices: four-bar/summary.json records {n}",
                    slices_read.len()
                ),
            ));
        }
        out.extend(
            slices_read
                .iter()
                .enumerate()
                .map(|(k, s)| landscape_figure(k, s)),
        );
    }
    let c = crate::experiment::compare::read(&dir.join("compare"))?;
    out.push(ecdf_figure_of(&c, ECDF_FIGURE, &COST));
    out.push(error_figure_of(&c, ERROR_FIGURE, &COST));
    Ok(out)
}

fn response_figures(t: &Table) -> Result<Vec<FigureSpec>, ExperimentError> {
    let mut curves: Vec<ResponseCurve> = Vec::new();
    for row in t.rows() {
        let name = &row.f[0];
        if curves.last().is_none_or(|c| &c.name != name) {
            curves.push(ResponseCurve {
                name: name.to_string(),
                t: Vec::new(),
                w_mid: Vec::new(),
                theta3: Vec::new(),
            });
        }
        let c = curves.last_mut().expect("pushed");
        c.t.push(row.get(1)?);
        c.w_mid.push(row.get(2)?);
        c.theta3.push(row.get(3)?);
    }
    if curves.is_empty() {
        return Err(file_error(Path::new(t.path()), "no samples"));
    }
    // the engine dashed over each peer curve (solid), as a response over its target
    let style = |k: usize| {
        if k == 0 {
            SeriesStyle::dashed(0)
        } else {
            SeriesStyle::solid(if k == 1 { 6 } else { k })
        }
    };
    let mut w = chart(
        "Four-bar at the preset: coupler midpoint deflection".into(),
        TIME_LABEL,
        "Coupler midpoint deflection w_mid (mm)",
        false,
    );
    let mut th = chart(
        "Four-bar at the preset: rocker angle".into(),
        TIME_LABEL,
        "Rocker angle theta3 (rad)",
        false,
    );
    for (k, c) in curves.iter().enumerate().rev() {
        w.series
            .push(Series::new(&*c.name, mm_series(&c.t, &c.w_mid), style(k)));
        let rad: Vec<(f64, f64)> = c.t.iter().copied().zip(c.theta3.iter().copied()).collect();
        th.series.push(Series::new(&*c.name, rad, style(k)));
    }
    let over = if curves.len() > 1 {
        ", the engine (dashed) over the converged nonlinear FE peer at the same design and speed (solid)"
    } else {
        ""
    };
    let caption = |what: &str| {
        format!("Four-bar at the preset's design and crank speed: {what} over time{over}.")
    };
    Ok(vec![
        FigureSpec {
            name: RESPONSE_W_MID_FIGURE.into(),
            caption: caption("the coupler's midpoint deflection w_mid (mm)"),
            drawing: Drawing::Line(w),
        },
        FigureSpec {
            name: RESPONSE_THETA3_FIGURE.into(),
            caption: caption("the rocker angle theta3 (rad)"),
            drawing: Drawing::Line(th),
        },
    ])
}

/// One slice of `landscape.csv`.
struct Slice {
    experiment: String,
    keys: [String; 2],
    x: Vec<f64>,
    y: Vec<f64>,
    cost: Vec<f64>,
    reference: Option<[f64; 3]>,
}

/// The slices of `landscape.csv`, each a full grid (x fastest, as written).
fn slices(t: &Table) -> Result<Vec<Slice>, ExperimentError> {
    let path = Path::new(t.path());
    let mut out: Vec<Slice> = Vec::new();
    let mut cells: Vec<Vec<[f64; 3]>> = Vec::new();
    for row in t.rows() {
        let field = |i: usize| row.f[i].clone();
        let (experiment, keys) = (field(0), [field(1), field(2)]);
        if out
            .last()
            .is_none_or(|s| s.experiment != experiment || s.keys != keys)
        {
            out.push(Slice {
                experiment,
                keys,
                x: Vec::new(),
                y: Vec::new(),
                cost: Vec::new(),
                reference: None,
            });
            cells.push(Vec::new());
        }
        let v = [row.get(4)?, row.get(5)?, row.get(6)?];
        match row.f[3].as_str() {
            "cell" => cells.last_mut().expect("pushed").push(v),
            "reference" => out.last_mut().expect("pushed").reference = Some(v),
            other => return Err(row.bad(3, other, "must be \"cell\" or \"reference\"")),
        }
    }
    for (s, c) in out.iter_mut().zip(&cells) {
        let nx = c.iter().take_while(|v| v[1] == c[0][1]).count();
        if nx < 2 || c.len() % nx != 0 || c.len() / nx < 2 {
            return Err(file_error(
                path,
                format!(
                    "slice {} ({}, {}): {} cells are not a grid of at least 2 x 2",
                    s.experiment,
                    s.keys[0],
                    s.keys[1],
                    c.len()
                ),
            ));
        }
        s.x = c[..nx].iter().map(|v| v[0]).collect();
        s.y = c.iter().step_by(nx).map(|v| v[1]).collect();
        s.cost = c.iter().map(|v| v[2]).collect();
        // a cost is an RMS: finite and >= 0, or NaN where the simulation failed; the
        // reference lies on the grid's span
        let cost_ok = |v: f64| v.is_nan() || (v.is_finite() && v >= 0.0);
        let within = |v: f64, axis: &[f64]| {
            let (a, b) = (axis[0], axis[axis.len() - 1]);
            v >= a.min(b) && v <= a.max(b)
        };
        let reference_ok = s
            .reference
            .is_none_or(|[x, y, c]| within(x, &s.x) && within(y, &s.y) && cost_ok(c));
        if !(s.cost.iter().all(|&v| cost_ok(v)) && reference_ok) {
            return Err(file_error(
                path,
                format!(
                    "slice {} ({}, {}): every cost must be finite and >= 0 (NaN where the simulation failed), and the reference inside the grid",
                    s.experiment, s.keys[0], s.keys[1]
                ),
            ));
        }
    }
    Ok(out)
}

/// How a design variable of the four-bar is named on an axis, and the factor from SI
/// to the axis's unit: lengths in mm, anything else in SI.
fn axis(key: &str) -> (String, f64) {
    let link = |name: &str, symbol: &str| (format!("{name} length {symbol} (mm)"), 1e3);
    match key {
        "ground.length" => link("Ground", "l0"),
        "crank.length" => link("Crank", "l1"),
        "coupler.length" => link("Coupler", "l2"),
        "rocker.length" => link("Rocker", "l3"),
        k if k.ends_with(".length") => (format!("{k} (mm)"), 1e3),
        k => (format!("{k} (SI)"), 1.0),
    }
}

/// File of the `k`-th slice (0-based): `fig_four_bar_landscape_<k+1>_<x>_<y>.png`, x and
/// y the first part of each key.
pub(crate) fn landscape_figure_name(k: usize, keys: &[String; 2]) -> String {
    let part = |key: &str| key.split('.').next().unwrap_or(key).to_string();
    format!(
        "fig_four_bar_landscape_{}_{}_{}.png",
        k + 1,
        part(&keys[0]),
        part(&keys[1])
    )
}

fn landscape_figure(k: usize, s: &Slice) -> FigureSpec {
    let ((x_label, sx), (y_label, sy)) = (axis(&s.keys[0]), axis(&s.keys[1]));
    let finite_max = s
        .cost
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NAN, f64::max);
    let top = if finite_max > 0.0 { finite_max } else { 1.0 };
    let floor = top * LANDSCAPE_FLOOR_FRACTION;
    let failed = s.cost.iter().filter(|v| !v.is_finite()).count();
    let values: Vec<f64> = s
        .cost
        .iter()
        .map(|&v| if v.is_finite() { v } else { top }.max(floor))
        .collect();
    let valley: Vec<(f64, f64)> = slice_floor(&s.x, &s.y, &s.cost)
        .iter()
        .map(|f| (f[0] * sx, f[1] * sy))
        .collect();
    let markers = s
        .reference
        .iter()
        .map(|r| Marker {
            x: r[0] * sx,
            y: r[1] * sy,
            label: "reference".into(),
        })
        .collect();
    let failed_words = if failed == 0 {
        String::new()
    } else {
        format!(" {failed} failed simulations are drawn at the largest cost.")
    };
    let map = Heatmap {
        title: format!(
            "Synthesis cost of {} over ({}, {})",
            s.experiment, s.keys[0], s.keys[1]
        ),
        x_label,
        y_label,
        x: s.x.iter().map(|v| v * sx).collect(),
        y: s.y.iter().map(|v| v * sy).collect(),
        values,
        log_color: true,
        color_label: "Cost, RMS of the scaled residuals (-)".into(),
        paths: vec![Series::new(
            "floor of this slice",
            valley,
            SeriesStyle::dashed(0),
        )],
        markers,
        width: MAP_SIZE.0,
        height: MAP_SIZE.1,
        ..Heatmap::default()
    };
    FigureSpec {
        name: landscape_figure_name(k, &s.keys),
        caption: format!(
            "Synthesis cost of {} (log colour; cells below {} of the largest get the lowest colour) over {} and {} on a {} x {} grid over the bounds, every other design variable at its reference; dashed: the floor of the slice (the {} of least cost at each {}).{failed_words}",
            s.experiment,
            error_m(LANDSCAPE_FLOOR_FRACTION),
            s.keys[0],
            s.keys[1],
            s.x.len(),
            s.y.len(),
            s.keys[1],
            s.keys[0]
        ),
        drawing: Drawing::Map(map),
    }
}
