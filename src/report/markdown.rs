//! `REPORT.md`, rendered from the template `templates/REPORT.md.j2` with a
//! [`ReportModel`] as its context (minijinja). The number formats are the filters of
//! `crate::experiment::model::format`, the same functions the figure captions use. Every line
//! is a pure function of the model: no wall times, dates or paths outside the results
//! folder (wall times are in `timing.json`).

use super::figures::FigureFile;
use crate::experiment::model::format;
use crate::experiment::model::ReportModel;
use crate::experiment::verdicts::claims::Verdict;
use minijinja::{AutoEscape, Environment};
use serde::Serialize;

/// The heading of the last section (a pointer to `timing.json`).
pub const TIMING_HEADING: &str = "## 10. Files and timing";

/// The template, compiled into the binary so that `flexcrank` runs from any folder.
pub(crate) const TEMPLATE: &str = include_str!("../../templates/REPORT.md.j2");

/// A figure as the template lists it.
#[derive(Debug, Clone, Serialize)]
struct FigureEntry<'a> {
    name: &'a str,
    stem: &'a str,
    caption: &'a str,
    width: u32,
    height: u32,
    /// Its data file (`<stem>.csv`).
    data: &'a str,
    /// The section that shows it (see [`section_of`]).
    section: &'static str,
}

/// The section of REPORT.md that discusses a figure, from its file name: the paper's
/// figures (Figs. 2, 5-15) with the scenarios, the landscape (Fig. 16, 16b) with the
/// origin of the paper's designs, the robustness figures with the robustness table, the
/// rig-variant matrix with the claims, the identification and comparison figures in
/// their sections, the four-bar's response, landscape and comparison figures in its
/// section; anything else in a section of its own, so that no figure is lost.
pub(crate) fn section_of(name: &str) -> &'static str {
    if (2..=15).any(|n| name.starts_with(&format!("fig{n:02}"))) {
        return "paper";
    }
    const BY_PREFIX: [(&str, &str); 10] = [
        ("fig16", "origins"),
        ("fig17", "robustness"),
        ("fig18", "robustness"),
        ("fig_variants", "claims"),
        ("fig_identify", "identification"),
        ("ecdf_", "optimisers"),
        ("error_vs_budget_", "optimisers"),
        ("fig_four_bar_response", "four-bar-response"),
        ("fig_four_bar_landscape", "four-bar-landscape"),
        ("fig_four_bar_", "four-bar-optimisers"),
    ];
    BY_PREFIX
        .iter()
        .find(|(prefix, _)| name.starts_with(prefix))
        .map_or("other", |(_, section)| section)
}

/// A formatter as a template filter: nothing for none/undefined.
fn filter(f: fn(f64) -> String) -> impl Fn(Option<f64>) -> String + Send + Sync + 'static {
    move |x: Option<f64>| x.map(f).unwrap_or_default()
}

/// The label of a verdict from its serde name ("does-not-hold" -> "does not hold").
fn verdict_label(name: String) -> String {
    serde_json::from_value(serde_json::Value::String(name.clone()))
        .map_or(name, |v: Verdict| v.label().to_string())
}

fn environment() -> Result<Environment<'static>, minijinja::Error> {
    let mut env = Environment::new();
    env.set_syntax(
        minijinja::syntax::SyntaxConfig::builder()
            .trim_blocks(true)
            .lstrip_blocks(true)
            .keep_trailing_newline(true)
            .build()?,
    );
    env.set_auto_escape_callback(|_| AutoEscape::None);
    env.set_undefined_behavior(minijinja::UndefinedBehavior::Lenient);
    env.add_filter("mm", filter(format::mm));
    env.add_filter("error_m", filter(format::error_m));
    env.add_filter("ratio", filter(format::ratio));
    env.add_filter("p_value", filter(format::p_value));
    env.add_filter("fraction", filter(format::fraction));
    env.add_filter("num", filter(format::num));
    env.add_filter("short", filter(format::short));
    env.add_filter("paper_error", filter(format::paper_error));
    env.add_filter("fixed", |x: Option<f64>, d: usize| {
        x.map(|x| format::fixed(x, d)).unwrap_or_default()
    });
    env.add_filter("verdict", verdict_label);
    env.add_template("REPORT.md", TEMPLATE)?;
    Ok(env)
}

/// The whole REPORT.md of `model`, each of `figures` (as drawn) in its section.
pub fn render(model: &ReportModel, figures: &[FigureFile]) -> Result<String, minijinja::Error> {
    let env = environment()?;
    let entries: Vec<FigureEntry> = figures
        .iter()
        .map(|f| FigureEntry {
            name: &f.name,
            stem: f.name.trim_end_matches(".png"),
            caption: &f.caption,
            width: f.width,
            height: f.height,
            data: &f.data,
            section: section_of(&f.name),
        })
        .collect();
    env.get_template("REPORT.md")?.render(minijinja::context! {
        model => minijinja::Value::from(minijinja::value::Serde(model)),
        figures => minijinja::Value::from(minijinja::value::Serde(&entries)),
        tables => minijinja::Value::from(minijinja::value::Serde(super::tables::names(model))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_of_a_reproduction_has_its_section() {
        for (name, section) in [
            ("fig02_target.png", "paper"),
            ("fig15_enlarged-250_responses.png", "paper"),
            ("fig16_landscape.png", "origins"),
            ("fig16b_landscape_zoom.png", "origins"),
            ("fig17_robustness.png", "robustness"),
            ("fig18_robustness_deviation.png", "robustness"),
            ("fig_variants_verdicts.png", "claims"),
            ("fig_identify_valley_mass_ratio.png", "identification"),
            ("ecdf_reduced-10x50.png", "optimisers"),
            ("error_vs_budget_reduced-10x50.png", "optimisers"),
            ("fig_four_bar_response_w_mid.png", "four-bar-response"),
            (
                "fig_four_bar_landscape_1_crank_coupler.png",
                "four-bar-landscape",
            ),
            ("fig_four_bar_ecdf.png", "four-bar-optimisers"),
            ("fig_four_bar_cost_vs_budget.png", "four-bar-optimisers"),
            ("something.png", "other"),
        ] {
            assert_eq!(section_of(name), section, "{name}");
        }
    }
}
