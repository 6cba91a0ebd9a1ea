//! The report's tables as CSV under `tables/` (one row per table row, SI or the unit in
//! the column name, numbers in Rust's shortest round-trip form): what a reader re-plots
//! or re-checks without parsing REPORT.md. Pure functions of the [`ReportModel`].

use super::data::{field, number};
use crate::experiment::model::ReportModel;
use serde::Serialize;

/// A table file as REPORT.md names it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableFile {
    /// File name under `tables/`.
    pub name: String,
    /// What it holds (one phrase).
    pub what: String,
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), number)
}

/// A CSV column: its name and the cell of one item.
type Column<T> = (&'static str, fn(&T) -> String);

/// CSV of `items`, one row each, with a column per `(name, cell)` of `columns`.
fn csv_of<T>(items: &[T], columns: &[Column<T>]) -> String {
    let header: Vec<&str> = columns.iter().map(|(name, _)| *name).collect();
    let mut out = header.join(",");
    out.push('\n');
    for item in items {
        let row: Vec<String> = columns.iter().map(|(_, cell)| field(&cell(item))).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// Every table of `model`: (file, what, CSV text), in the report's order.
pub(crate) fn tables(model: &ReportModel) -> Vec<(TableFile, String)> {
    let mut out = Vec::new();
    let mut add = |name: &str, what: &str, text: String| {
        out.push((
            TableFile {
                name: name.into(),
                what: what.into(),
            },
            text,
        ))
    };
    add(
        "scenarios.csv",
        "each scenario's seeded run beside the paper's numbers",
        csv_of(
            &model.scenarios,
            &[
                ("scenario", |s| s.name.clone()),
                ("paper_l1_mm", |s| opt(s.paper.as_ref().map(|p| p.l1_mm))),
                ("paper_l2_mm", |s| opt(s.paper.as_ref().map(|p| p.l2_mm))),
                ("paper_error_m", |s| {
                    opt(s.paper.as_ref().and_then(|p| p.error))
                }),
                ("paper_cpu_s", |s| {
                    opt(s.paper.as_ref().and_then(|p| p.cpu_s))
                }),
                ("paper_convergence_generation", |s| {
                    s.paper
                        .as_ref()
                        .and_then(|p| p.convergence_generation)
                        .map_or(String::new(), |g| g.to_string())
                }),
                ("l1_mm", |s| number(s.best_mm[0])),
                ("l2_mm", |s| number(s.best_mm[1])),
                ("error_m", |s| number(s.best_error_m)),
                ("success", |s| s.success.to_string()),
                ("convergence_generation", |s| {
                    s.convergence_generation.to_string()
                }),
                ("simulations", |s| s.evaluations.to_string()),
            ],
        ),
    );
    add(
        "robustness.csv",
        "the robustness of each scenario over the seeds",
        csv_of(
            &model.scenarios,
            &[
                ("scenario", |s| s.name.clone()),
                ("seeds", |s| s.robustness.seeds.to_string()),
                ("median_error_m", |s| number(s.robustness.median_error_m)),
                ("q1_error_m", |s| number(s.robustness.q1_error_m)),
                ("q3_error_m", |s| number(s.robustness.q3_error_m)),
                ("success_fraction", |s| {
                    number(s.robustness.success_fraction)
                }),
                ("median_convergence_generation", |s| {
                    number(s.robustness.median_convergence_generation)
                }),
                ("median_simulations", |s| {
                    number(s.robustness.median_evaluations)
                }),
            ],
        ),
    );
    if let Some(v) = &model.variants {
        let cells: Vec<_> = v
            .rows
            .iter()
            .flat_map(|r| r.cells.iter().zip(&v.variants).map(move |c| (r, c.0, c.1)))
            .collect();
        add(
            "variants_verdicts.csv",
            "the verdict of each claim under each rig variant, with its key statistic",
            csv_of(
                &cells,
                &[
                    ("claim", |(r, _, _)| r.id.clone()),
                    ("scenarios", |(r, _, _)| r.family.clone()),
                    ("rig_variant", |(_, _, v)| v.name.clone()),
                    ("verdict", |(_, c, _)| c.verdict.label().to_string()),
                    ("statistic", |(_, c, _)| c.statistic.clone()),
                ],
            ),
        );
    }
    if let Some(id) = &model.identification {
        add(
            "identification_model_form.csv",
            "(a) the lengths fitted to the peer curves by each model",
            csv_of(
                &id.model_form,
                &[
                    ("omega_rad_s", |r| number(r.omega)),
                    ("stiffening", |r| r.stiffening.clone()),
                    ("modes", |r| r.modes.to_string()),
                    ("l1_m", |r| number(r.x[0])),
                    ("l2_m", |r| number(r.x[1])),
                    ("bias_l1_m", |r| number(r.bias[0])),
                    ("bias_l2_m", |r| number(r.bias[1])),
                    ("cost_m", |r| number(r.cost)),
                    ("relative_cost", |r| number(r.relative_cost)),
                    ("std_error_l1_m", |r| number(r.std_error[0])),
                    ("std_error_l2_m", |r| number(r.std_error[1])),
                    ("covers_l1", |r| r.covers[0].to_string()),
                    ("covers_l2", |r| r.covers[1].to_string()),
                ],
            ),
        );
        add(
            "identification_noise.csv",
            "(b) the lengths fitted to noisy targets, per SNR",
            csv_of(
                &id.noise,
                &[
                    ("snr_db", |r| number(r.snr_db)),
                    ("first_seed", |r| r.first_seed.to_string()),
                    ("seeds", |r| r.seeds.to_string()),
                    ("sigma_m", |r| number(r.sigma)),
                    ("bias_l1_m", |r| number(r.bias[0])),
                    ("bias_l2_m", |r| number(r.bias[1])),
                    ("sd_l1_m", |r| number(r.spread[0])),
                    ("sd_l2_m", |r| number(r.spread[1])),
                    ("mean_se_l1_m", |r| number(r.mean_std_error[0])),
                    ("mean_se_l2_m", |r| number(r.mean_std_error[1])),
                    ("success", |r| r.within.to_string()),
                    ("coverage_l1", |r| r.coverage[0].to_string()),
                    ("coverage_l2", |r| r.coverage[1].to_string()),
                ],
            ),
        );
        add(
            "identification_more.csv",
            "(c) the three-parameter fits (SI units; p3 in its own unit)",
            csv_of(
                &id.more,
                &[
                    ("p3", |r| r.key.clone()),
                    ("snr_db", |r| opt(r.snr_db)),
                    ("cost_m", |r| number(r.cost)),
                    ("at_optimum", |r| r.at_optimum.to_string()),
                    ("on_bound", |r| r.on_bound.join(" ")),
                    ("starts", |r| r.starts.to_string()),
                    ("starts_at_best", |r| r.reached.to_string()),
                    ("l1_m", |r| number(r.value[0])),
                    ("l2_m", |r| number(r.value[1])),
                    ("p3_value", |r| number(r.value[2])),
                    ("se_l1_m", |r| number(r.std_error[0])),
                    ("se_l2_m", |r| number(r.std_error[1])),
                    ("se_p3", |r| number(r.std_error[2])),
                    ("relative_se_p3", |r| number(r.relative_se)),
                    ("condition_number", |r| number(r.condition_number)),
                    ("corr_l1_l2", |r| number(r.correlation[0])),
                    ("corr_l1_p3", |r| number(r.correlation[1])),
                    ("corr_l2_p3", |r| number(r.correlation[2])),
                    ("identifiable", |r| r.identifiable.to_string()),
                ],
            ),
        );
    }
    if let Some(o) = &model.optimisers {
        let cells: Vec<_> = o
            .problems
            .iter()
            .flat_map(|p| p.rows.iter().map(move |r| (p, r)))
            .flat_map(|(p, r)| r.cells.iter().map(move |c| (p, r, c)))
            .collect();
        add(
            "optimisers.csv",
            "the optimiser comparison: success, median error and ERT per target, per problem and method",
            csv_of(
                &cells,
                &[
                    ("problem", |(p, _, _)| p.scenario.clone()),
                    ("method", |(_, r, _)| r.method.clone()),
                    ("success_fraction", |(_, r, _)| number(r.success_fraction)),
                    ("median_error_m", |(_, r, _)| number(r.median_error_m)),
                    ("target_m", |(_, _, c)| number(c.target_m)),
                    ("ert_simulations", |(_, _, c)| opt(c.ert)),
                    ("ert_ci95_low_simulations", |(_, _, c)| opt(c.ci95[0])),
                    ("ert_ci95_high_simulations", |(_, _, c)| opt(c.ci95[1])),
                    ("reached_fraction", |(_, _, c)| number(c.reached_fraction)),
                ],
            ),
        );
    }
    out
}

/// The table files of `model` (what REPORT.md lists).
pub fn names(model: &ReportModel) -> Vec<TableFile> {
    tables(model).into_iter().map(|(f, _)| f).collect()
}
