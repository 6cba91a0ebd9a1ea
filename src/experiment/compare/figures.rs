//! The two figures of an optimiser comparison as [`FigureSpec`]s (drawn by `report`,
//! like every figure): the runtime ECDF, the fraction of (run, target) pairs reached
//! against simulations (COCO's empirical cumulative distribution of runtimes; Hansen et
//! al., Optim. Methods Softw. 36, 2021), and the median best-so-far error with its
//! interquartile band against simulations. Both over the seeded instances, log x.
//!
//! A method has one style in every figure (`method_style`).

use crate::experiment::compare::Comparison;
use crate::experiment::model::figures::{Drawing, FigureSpec, LineChart, Series, SeriesStyle};
use crate::experiment::model::format::error_m;
use crate::solve::stats::{self, quantile};

/// Points of the evaluation grid (log-spaced over 1 ..= budget).
pub(crate) const GRID: usize = 120;
/// Errors below this (m) are drawn at it in the error-against-budget figure: a decade
/// below the lowest target of the ECDF and the ERT table (1e-8 m), so that an error
/// that reaches every target is not drawn down to round-off (1e-16 m).
pub(crate) const ERROR_FLOOR_M: f64 = 1e-9;
/// Figure size (px).
pub(crate) const SIZE: (u32, u32) = (1000, 640);

/// What a comparison's error is, as its figures name it: the slider crank's paper
/// eq. 7 in m ([`EQ7`]), or another problem's cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ErrorWords {
    /// The quantity, lower case (`error`, `cost`).
    pub noun: &'static str,
    /// The same, capitalised.
    pub noun_capital: &'static str,
    /// What it is, in brackets after the noun (`eq. 7`).
    pub definition: &'static str,
    /// Its unit after a number (` m`; empty: dimensionless).
    pub unit: &'static str,
    /// Its unit in an axis label (`m`, `-`).
    pub axis_unit: &'static str,
}

/// The slider crank's error, paper eq. 7 (m).
pub(crate) const EQ7: ErrorWords = ErrorWords {
    noun: "error",
    noun_capital: "Error",
    definition: "eq. 7",
    unit: " m",
    axis_unit: "m",
};

/// Colour and line of each method, the same in every figure: the paper's GA black, the
/// baseline (random search) grey and dashed, the others one Okabe-Ito colour each.
pub(crate) fn method_style(method: &str) -> SeriesStyle {
    let color = match method {
        "ga-paper" => 6,
        "ga-modern" => 0,
        "de" => 2,
        "pso" => 3,
        "cma-es" => 5,
        "nelder-mead" => 4,
        "levenberg-marquardt" => 1,
        "random" => return SeriesStyle::dashed(8),
        _ => 7,
    };
    SeriesStyle::solid(color)
}

/// Log-spaced evaluation counts 1 ..= budget (distinct, increasing).
fn grid(budget: u64) -> Vec<u64> {
    let mut g: Vec<u64> = (0..GRID)
        .map(|i| (budget as f64).powf(i as f64 / (GRID - 1) as f64).round() as u64)
        .collect();
    g.dedup();
    g
}

fn chart(title: String, y_label: &str, y_log: bool) -> LineChart {
    LineChart {
        title,
        x_label: "Simulations".into(),
        y_label: y_label.into(),
        y_log,
        x_log: true,
        width: SIZE.0,
        height: SIZE.1,
        ..LineChart::default()
    }
}

fn title(c: &Comparison, what: &str) -> String {
    let m = &c.manifest;
    format!(
        "{what}, {}: {} instances, budget {}",
        m.experiment, m.seeds, m.budget
    )
}

/// The runtime ECDF of every method, as the file `name`.
pub(crate) fn ecdf_figure(c: &Comparison, name: &str) -> FigureSpec {
    ecdf_figure_of(c, name, &EQ7)
}

/// [`ecdf_figure`] of a comparison whose error is `e`.
pub(crate) fn ecdf_figure_of(c: &Comparison, name: &str, e: &ErrorWords) -> FigureSpec {
    let m = &c.manifest;
    let mut ch = chart(
        title(c, "Runtime ECDF"),
        "Fraction of (run, target) pairs reached (-)",
        false,
    );
    for method in &m.methods {
        let runs = c.records(method);
        let pts = grid(m.budget)
            .into_iter()
            .map(|g| (g as f64, stats::ecdf(&runs, g)))
            .collect();
        ch.series
            .push(Series::new(method.as_str(), pts, method_style(method)));
    }
    let t = stats::targets();
    FigureSpec {
        name: name.into(),
        caption: format!(
            "Runtime ECDF of the optimiser comparison on {} ({} instances, budget {} simulations per run): for each method the fraction of (run, target) pairs whose best-so-far {} ({}) has fallen below the target after the given number of simulations (log scale), over {} targets log-spaced from {} to {}{}.",
            m.experiment,
            m.seeds,
            m.budget,
            e.noun,
            e.definition,
            t.len(),
            error_m(t[0]),
            error_m(t[t.len() - 1]),
            e.unit
        ),
        drawing: Drawing::Line(ch),
    }
}

/// The median best-so-far error of every method with its interquartile band, as the
/// file `name`.
pub(crate) fn error_figure(c: &Comparison, name: &str) -> FigureSpec {
    error_figure_of(c, name, &EQ7)
}

/// [`error_figure`] of a comparison whose error is `e`.
pub(crate) fn error_figure_of(c: &Comparison, name: &str, e: &ErrorWords) -> FigureSpec {
    let m = &c.manifest;
    let mut ch = chart(
        title(c, &format!("Best-so-far {}", e.noun)),
        &format!("Best-so-far {}, {} ({})", e.noun, e.definition, e.axis_unit),
        true,
    );
    let floor = |v: f64| v.max(ERROR_FLOOR_M);
    let mut floored = false;
    for method in &m.methods {
        let runs = c.records(method);
        let mut pts = Vec::new();
        let mut band = Vec::new();
        for g in grid(m.budget) {
            let v: Vec<f64> = runs.iter().map(|r| r.best_after(g)).collect();
            let (q1, q2, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
            if !(q1.is_finite() && q2.is_finite() && q3.is_finite()) {
                continue;
            }
            floored |= q1 < ERROR_FLOOR_M;
            pts.push((g as f64, floor(q2)));
            band.push((floor(q1), floor(q3)));
        }
        if pts.is_empty() {
            continue;
        }
        let mut s = Series::new(method.as_str(), pts, method_style(method));
        s.band = band;
        ch.series.push(s);
    }
    let floor_words = if floored {
        format!(
            " {}s below {}{u} are drawn at {}{u} (a decade below the lowest target, {}{u}).",
            e.noun_capital,
            error_m(ERROR_FLOOR_M),
            error_m(ERROR_FLOOR_M),
            error_m(ERROR_FLOOR_M * 10.0),
            u = e.unit
        )
    } else {
        String::new()
    };
    FigureSpec {
        name: name.into(),
        caption: format!(
            "Best-so-far {} ({}, {}log scale) against simulations (log scale) of the optimiser comparison on {} ({} instances, budget {}): median over the instances (line) and first to third quartile (band) of each method.{floor_words}",
            e.noun,
            e.definition,
            if e.unit.is_empty() { String::new() } else { format!("{}, ", e.unit.trim()) },
            m.experiment,
            m.seeds,
            m.budget
        ),
        drawing: Drawing::Line(ch),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_is_a_decade_below_the_lowest_target() {
        let t = stats::targets();
        assert!((t[t.len() - 1] / ERROR_FLOOR_M / 10.0 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn every_method_has_its_own_style() {
        let styles: Vec<SeriesStyle> = crate::solve::METHODS
            .iter()
            .map(|m| method_style(m.name))
            .collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a.color, b.color, "two methods share a colour");
            }
        }
    }
}
