//! The data of every figure as CSV, `<stem>.csv` beside `<stem>.png`: what the figure
//! plots, in long format (one row per plotted point), in the units of its axes.
//!
//! - Line chart: `series,<x>,<y>` (and `<y>_lower,<y>_upper` when a series has a band),
//!   one row per point of each series in drawing order; an unnamed series is called
//!   `series <k>` (1-based).
//! - Heat map: `layer,name,<x>,<y>,<value>`: layer `cell` for each grid cell (its value
//!   as coloured, its category's name on a categorical map), `path` for each point of a
//!   drawn path (name: the path's legend entry), `point` for each labelled point (name:
//!   its label).
//!
//! Column names come from the axis labels: the words in snake case, then the unit in
//! brackets (`Time t (s)` -> `time_t_s`, `Error, eq. 7 (m)` -> `error_eq_7_m`, `%` ->
//! `pct`). Numbers are Rust's shortest round-trip form, `-0` written as `0`.

use crate::experiment::model::figures::{Drawing, FigureSpec, Heatmap, LineChart};

/// A column name from an axis label (see the module doc).
pub(crate) fn column_name(label: &str) -> String {
    let (words, unit) = match (label.rfind('('), label.ends_with(')')) {
        (Some(i), true) => (&label[..i], &label[i + 1..label.len() - 1]),
        _ => (label, ""),
    };
    let unit = match unit.trim() {
        "%" => "pct".to_string(),
        "-" | "" => String::new(),
        u => u.to_string(),
    };
    let mut out = String::new();
    for part in [words, unit.as_str()] {
        for c in part.chars() {
            if c.is_ascii_alphanumeric() {
                out.push(c.to_ascii_lowercase());
            } else if !out.is_empty() && !out.ends_with('_') {
                out.push('_');
            }
        }
        if !out.is_empty() && !out.ends_with('_') {
            out.push('_');
        }
    }
    let out = out.trim_end_matches('_').to_string();
    if out.is_empty() {
        "value".into()
    } else {
        out
    }
}

/// A number as written in the CSV: shortest round trip, no negative zero.
pub(crate) fn number(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        v.to_string()
    }
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
pub(crate) fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The name a series has in the CSV.
pub fn series_name(name: &str, index: usize) -> String {
    if name.is_empty() {
        format!("series {}", index + 1)
    } else {
        name.to_string()
    }
}

fn line_csv(c: &LineChart) -> String {
    let (x, y) = (column_name(&c.x_label), column_name(&c.y_label));
    let banded = c.series.iter().any(|s| !s.band.is_empty());
    let mut out = format!("series,{x},{y}");
    if banded {
        out.push_str(&format!(",{y}_lower,{y}_upper"));
    }
    out.push('\n');
    for (k, s) in c.series.iter().enumerate() {
        let name = field(&series_name(&s.name, k));
        for (i, (px, py)) in s.points.iter().enumerate() {
            out.push_str(&format!("{name},{},{}", number(*px), number(*py)));
            if banded {
                match s.band.get(i) {
                    Some((lo, hi)) => out.push_str(&format!(",{},{}", number(*lo), number(*hi))),
                    None => out.push_str(",,"),
                }
            }
            out.push('\n');
        }
    }
    out
}

fn map_csv(m: &Heatmap) -> String {
    let (x, y, v) = (
        column_name(&m.x_label),
        column_name(&m.y_label),
        column_name(&m.color_label),
    );
    let v = if m.categories.is_empty() {
        v
    } else {
        "category_value".into()
    };
    let mut out = format!("layer,name,{x},{y},{v}\n");
    let nx = m.x.len();
    for (i, value) in m.values.iter().enumerate() {
        let (ix, iy) = (i % nx, i / nx);
        let name = m
            .categories
            .iter()
            .find(|c| c.value == *value)
            .map_or(String::new(), |c| field(&c.label));
        let coord = |g: &[f64], names: &[String], j: usize| match names.get(j) {
            Some(n) => field(n),
            None => number(g[j]),
        };
        out.push_str(&format!(
            "cell,{name},{},{},{}\n",
            coord(&m.x, &m.x_names, ix),
            coord(&m.y, &m.y_names, iy),
            number(*value)
        ));
    }
    for (k, p) in m.paths.iter().enumerate() {
        let name = field(&series_name(&p.name, k));
        for (px, py) in &p.points {
            out.push_str(&format!("path,{name},{},{},\n", number(*px), number(*py)));
        }
    }
    for mk in &m.markers {
        out.push_str(&format!(
            "point,{},{},{},\n",
            field(&mk.label),
            number(mk.x),
            number(mk.y)
        ));
    }
    out
}

/// The CSV of a figure.
pub(crate) fn figure_csv(spec: &FigureSpec) -> String {
    match &spec.drawing {
        Drawing::Line(c) => line_csv(c),
        Drawing::Map(m) => map_csv(m),
    }
}

/// `<stem>.csv` for the figure file `<stem>.png`.
pub(crate) fn csv_name(png: &str) -> String {
    format!("{}.csv", png.strip_suffix(".png").unwrap_or(png))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::model::figures::{Series, SeriesStyle};

    #[test]
    fn column_names_carry_the_unit() {
        assert_eq!(column_name("Time t (s)"), "time_t_s");
        assert_eq!(column_name("Error, eq. 7 (m)"), "error_eq_7_m");
        assert_eq!(
            column_name("Seeds, sorted by final error (%)"),
            "seeds_sorted_by_final_error_pct"
        );
        assert_eq!(column_name("slider.mass_ratio (-)"), "slider_mass_ratio");
        assert_eq!(column_name("Generation"), "generation");
        assert_eq!(column_name(""), "value");
    }

    #[test]
    fn numbers_have_no_negative_zero_and_fields_are_quoted() {
        assert_eq!(number(-0.0), "0");
        assert_eq!(number(-1.5e-7), "-0.00000015");
        assert_eq!(field("paper 10x50, 10x250"), "\"paper 10x50, 10x250\"");
        assert_eq!(field("plain"), "plain");
    }

    #[test]
    fn a_line_chart_in_long_format() {
        let mut s = Series::new(
            "median",
            vec![(1.0, 2.0), (2.0, -0.0)],
            SeriesStyle::solid(0),
        );
        s.band = vec![(1.5, 2.5), (0.0, 1.0)];
        let c = LineChart {
            x_label: "Simulations".into(),
            y_label: "Error (m)".into(),
            series: vec![s, Series::new("", vec![(0.0, 1.0)], SeriesStyle::solid(1))],
            ..LineChart::default()
        };
        assert_eq!(
            line_csv(&c),
            "series,simulations,error_m,error_m_lower,error_m_upper\n\
             median,1,2,1.5,2.5\nmedian,2,0,0,1\nseries 2,0,1,,\n"
        );
    }
}
