//! The report as data: [`ReportModel`] holds every number, series and label
//! that `REPORT.md` and the figures show, computed here from a [`Results`]. The
//! report layer renders it (template `templates/REPORT.md.j2`, figures drawn from
//! [`FigureSpec`]s) and computes nothing about the mechanism.
//!
//! Adding a report section is one field here (an `Option<...>` that is `None` when the
//! section does not apply) plus one `{% if model.field %}` block in the template.

pub(crate) mod diag;
pub mod figures;
pub(crate) mod format;
pub mod four_bar_figures;
pub mod identification_figures;

use crate::experiment::file::meta::{Family, Meta};
use crate::experiment::results::{Results, ScenarioRecord};
use crate::experiment::studies::study::RobustnessSummary;
use crate::experiment::verdicts::claims::ClaimsFile;
use crate::experiment::PaperResult;
use crate::rig::{IntegratorKind, Rig};
use crate::solve::ga::options::FitnessTransform;
use figures::FigureSpec;
use format::{num, seconds};
use serde::Serialize;

/// Designs closer than this (mm) to an initial chromosome are called "that chromosome".
pub(crate) const COINCIDENT_MM: f64 = 0.1 + 1e-9;

/// Step (mm) from the reference on the landscape grid for the l1/l2 sensitivity words.
pub(crate) const SENSITIVITY_STEP_MM: f64 = 5.0;

/// Lower l1 bound (mm) of the enlarged interval as sec. V and V.A give it, used when no
/// [30, 80] mm variant is present.
pub(crate) const SEC_V_L1_MIN_MM: f64 = 30.0;

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportModel {
    pub version: String,
    pub budget: BudgetView,
    pub success_mm: f64,
    /// The first scenario's reference design as "(l1, l2)" in mm (all paper scenarios share it).
    pub reference_mm: String,
    pub coincident_mm: f64,
    pub discordance_factor: f64,
    pub scenarios: Vec<ScenarioView>,
    pub n_paper: usize,
    pub rig: Option<SettingsTable>,
    pub ga: Option<SettingsTable>,
    /// The remarks on how the paper's numbers were read, numbered \[1\], \[2\], ...
    pub remarks: Vec<String>,
    /// `claims.json`: verdicts, thresholds, calibration, robustness statistics.
    pub claims: ClaimsFile,
    /// Crank speed of the first scenario's rig (rad/s), the calibrated assumption.
    pub omega: Option<f64>,
    pub discordance: Vec<DiscordantPair>,
    pub diagnostics: crate::experiment::model::diag::Diagnostics,
    pub inconsistencies: crate::experiment::model::diag::Inconsistencies,
    pub figures: Vec<FigureSpec>,
    /// Verdicts across rig assumptions; `None` when the study was not run.
    pub variants: Option<crate::experiment::verdicts::variants::VariantStudy>,
    /// The identification studies (REPORT.md "Identification beyond the paper").
    pub identification:
        Option<crate::experiment::studies::identification_report::IdentificationStudy>,
    /// "Which optimiser?"; `None` without a comparison.
    pub optimisers: Option<crate::experiment::compare::section::OptimiserSection>,
    /// The second mechanism's section (none without a four-bar study).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub four_bar: Option<crate::experiment::studies::four_bar::FourBarResults>,
}

/// The budget as the report states it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetView {
    pub seeds: u64,
    pub last_seed: u64,
    pub max_generations: Option<usize>,
    pub landscape: (usize, usize),
}

/// A table of settings: (quantity, value) rows and whether every scenario shares them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettingsTable {
    pub same_for_all: bool,
    /// The rig's name (rig table) or empty.
    pub name: String,
    /// The scenario whose settings are shown.
    pub scenario: String,
    pub rows: Vec<[String; 2]>,
}

/// One scenario: its metadata, settings, the paper's numbers and ours.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioView {
    pub name: String,
    pub meta: Option<Meta>,
    pub is_paper: bool,
    pub bounds_mm: [[f64; 2]; 2],
    pub chromosomes: usize,
    pub table: String,
    pub generations: usize,
    pub seed: u64,
    pub paper: Option<PaperResult>,
    /// Index (1-based) into [`ReportModel::remarks`].
    pub remark: Option<usize>,
    pub best_mm: [f64; 2],
    pub best_error_m: f64,
    pub success: bool,
    pub convergence_generation: usize,
    pub evaluations: u64,
    pub robustness: RobustnessSummary,
}

/// A pair of paper results that breaks "much farther from the reference, larger error".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiscordantPair {
    pub a: String,
    pub a_distance_mm: f64,
    pub a_error: f64,
    pub b: String,
    pub b_distance_mm: f64,
    pub b_error: f64,
}

/// Scenarios of family `fam` (paper scenarios and variants alike).
pub(super) fn of_family(rep: &Results, fam: Family) -> Vec<&ScenarioRecord> {
    rep.scenarios
        .iter()
        .filter(|s| s.meta().is_some_and(|m| m.family == fam))
        .collect()
}

fn remark_index(remarks: &mut Vec<String>, p: Option<&PaperResult>) -> Option<usize> {
    let p = p.filter(|p| !p.remark.is_empty())?;
    let k = match remarks.iter().position(|n| *n == p.remark) {
        Some(k) => k,
        None => {
            remarks.push(p.remark.clone());
            remarks.len() - 1
        }
    };
    Some(k + 1)
}

fn scenario_view(s: &ScenarioRecord, remarks: &mut Vec<String>) -> ScenarioView {
    let e = &s.experiment;
    let g = &s.ga;
    let best_mm = [g.best_chromosome[0] * 1e3, g.best_chromosome[1] * 1e3];
    ScenarioView {
        name: e.name.clone(),
        meta: e.meta.clone(),
        is_paper: s.is_paper(),
        bounds_mm: e.bounds_mm(),
        chromosomes: e.population_size(),
        table: s.table(),
        generations: e.ga.generations,
        seed: e.seed,
        remark: remark_index(remarks, e.paper.as_ref()),
        paper: e.paper.clone(),
        best_mm,
        best_error_m: g.best_cost,
        success: e.is_success(&g.best_chromosome),
        convergence_generation: g.convergence_generation,
        evaluations: g.totals.evaluations,
        robustness: RobustnessSummary::new(&s.robustness),
    }
}

/// The serde name of a unit-like enum value ("driven", "rk4", ...).
fn ser<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".into(),
    }
}

/// "no", or the stiffening model: "yes (nonlinear)".
fn stiffening_words(r: &crate::rig::Rod) -> String {
    if r.geometric_stiffening {
        format!("yes ({})", ser(&r.stiffening))
    } else {
        "no".into()
    }
}

/// The integrator and what controls its accuracy: substeps and step for the fixed-step
/// integrators, tolerances for the adaptive one (the tolerances were shown for
/// Numerov, which ignores them).
fn integrator_words(rig: &Rig) -> String {
    let sim = &rig.simulation;
    let kind = ser(&sim.integrator);
    match sim.integrator {
        IntegratorKind::Rk4 | IntegratorKind::Numerov => {
            let intervals = sim.samples.saturating_sub(1).max(1) as f64;
            let h = sim.t_end / intervals / sim.substeps.max(1) as f64;
            let per = if sim.substeps == 1 { "step" } else { "steps" };
            format!(
                "{kind} ({} {per} per sample, step {} s)",
                sim.substeps,
                seconds(h)
            )
        }
        IntegratorKind::Dopri5 => format!("{kind} (rtol {:e}, atol {:e})", sim.rtol, sim.atol),
    }
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// A (quantity, value) row of a settings table.
fn row(quantity: &str, value: String) -> [String; 2] {
    [quantity.to_string(), value]
}

fn rig_rows(rig: &Rig, reference_mm: [f64; 2]) -> Vec<[String; 2]> {
    let r = &rig.rod;
    vec![
        row(
            "Crank speed",
            format!("{} rad/s ({})", num(rig.drive.omega), ser(&rig.drive.mode)),
        ),
        row(
            "Reference lengths l1, l2",
            format!("{}, {} mm", num(reference_mm[0]), num(reference_mm[1])),
        ),
        row(
            "Rod section",
            format!("{} x {} mm", num(r.width * 1e3), num(r.height * 1e3)),
        ),
        row(
            "Rod material",
            format!(
                "density {} kg/m^3, Young's modulus {:e} Pa",
                num(r.density),
                r.youngs_modulus
            ),
        ),
        row(
            "Crank",
            format!("{} kg/m (mass follows l1)", num(rig.crank.mass_per_length)),
        ),
        row(
            "Slider mass",
            format!("{} x rod mass", num(rig.slider.mass_ratio)),
        ),
        row(
            "Rod flexibility",
            format!(
                "{} lateral mode(s), axial coordinates: {}, geometric stiffening: {}, damping ratio {}",
                r.lateral_modes,
                yes_no(r.axial),
                stiffening_words(r),
                num(r.damping_ratio)
            ),
        ),
        row("Gravity", format!("{} m/s^2", num(rig.gravity))),
        row("Initial state", ser(&rig.initial.kind)),
        row(
            "Simulation",
            format!(
                "0 to {} s, {} samples, formulation {}, integrator {}",
                num(rig.simulation.t_end),
                rig.simulation.samples,
                ser(&rig.simulation.formulation),
                integrator_words(rig)
            ),
        ),
    ]
}

fn rig_table(rep: &Results) -> Option<SettingsTable> {
    let first = rep.scenarios.first()?;
    let rig = first.rig.slider_crank()?;
    Some(SettingsTable {
        same_for_all: rep.scenarios.iter().all(|s| s.rig == first.rig),
        name: rig.name.clone(),
        scenario: first.experiment.name.clone(),
        rows: rig_rows(rig, first.experiment.reference_mm()),
    })
}

fn fitness_words(f: &FitnessTransform) -> String {
    match f {
        FitnessTransform::Inverse { epsilon } => {
            format!("inverse: f = 1 / (error + {epsilon:e})")
        }
        FitnessTransform::Linear => "linear: f = worst - error (+ tiny)".into(),
        FitnessTransform::Rank => "linear ranking (best of n gets n, worst 1)".into(),
    }
}

fn ga_table(rep: &Results) -> Option<SettingsTable> {
    let first = rep.scenarios.first()?;
    let ga = &first.experiment.ga;
    let same = rep.scenarios.iter().all(|s| {
        let g = &s.experiment.ga;
        g.crossover_probability == ga.crossover_probability
            && g.mutation_probability == ga.mutation_probability
            && g.elitism == ga.elitism
            && g.fitness == ga.fitness
            && g.penalty_cost == ga.penalty_cost
            && g.crossover == ga.crossover
            && g.mutation == ga.mutation
            && g.selection == ga.selection
    });
    let rows = vec![
        row(
            "Selection (III.C)",
            format!("{} wheel on fitness", ser(&ga.selection)),
        ),
        row("Fitness transform", fitness_words(&ga.fitness)),
        row(
            "Crossover (III.D)",
            format!(
                "{}, probability {}",
                ser(&ga.crossover),
                num(ga.crossover_probability)
            ),
        ),
        row(
            "Mutation (III.E)",
            format!(
                "{} of one allele, probability {}",
                ser(&ga.mutation),
                num(ga.mutation_probability)
            ),
        ),
        row(
            "Elitism",
            format!(
                "{} best chromosome(s) kept unchanged (best error never increases)",
                ga.elitism
            ),
        ),
        row(
            "Failed simulation",
            format!("cost {} m", num(ga.penalty_cost)),
        ),
        row(
            "Convergence generation",
            "first generation whose best error is within 1 % of the run's final best".into(),
        ),
    ];
    Some(SettingsTable {
        same_for_all: same,
        name: String::new(),
        scenario: first.experiment.name.clone(),
        rows,
    })
}

fn discordance(claims: &ClaimsFile) -> Vec<DiscordantPair> {
    let cal = &claims.calibration;
    let row = |n: &str| cal.rows.iter().find(|r| r.scenario == n);
    cal.paper_discordant_pairs
        .iter()
        .filter_map(|[a, b]| {
            let (ra, rb) = (row(a)?, row(b)?);
            Some(DiscordantPair {
                a: a.clone(),
                a_distance_mm: ra.distance_from_reference_mm,
                a_error: ra.paper_error?,
                b: b.clone(),
                b_distance_mm: rb.distance_from_reference_mm,
                b_error: rb.paper_error?,
            })
        })
        .collect()
}

impl ReportModel {
    /// Everything the report shows, from the results of a reproduction.
    pub(crate) fn new(rep: &Results) -> Self {
        let b = &rep.budget;
        let mut remarks = Vec::new();
        let scenarios: Vec<ScenarioView> = rep
            .scenarios
            .iter()
            .map(|s| scenario_view(s, &mut remarks))
            .collect();
        let mut claims = ClaimsFile::new(rep);
        let optimisers = crate::experiment::compare::section::section(rep);
        claims.beyond = crate::experiment::verdicts::claims::Beyond::of(
            optimisers.as_ref(),
            rep.identification.as_ref(),
        );
        let mut model = Self {
            version: env!("CARGO_PKG_VERSION").to_string(),
            budget: BudgetView {
                seeds: b.seeds,
                last_seed: b.seeds.saturating_sub(1),
                max_generations: b.max_generations,
                landscape: b.landscape,
            },
            success_mm: rep.success_mm(),
            reference_mm: rep.scenarios.first().map_or_else(String::new, |s| {
                crate::experiment::model::format::mm_pair(s.experiment.reference_mm())
            }),
            coincident_mm: COINCIDENT_MM.min(0.1),
            discordance_factor: rep.rules.claims.discordance_distance_factor,
            n_paper: scenarios.iter().filter(|s| s.is_paper).count(),
            scenarios,
            rig: rig_table(rep),
            ga: ga_table(rep),
            remarks,
            omega: rep
                .scenarios
                .first()
                .and_then(|s| s.rig.slider_crank())
                .map(|r| r.drive.omega),
            discordance: discordance(&claims),
            diagnostics: crate::experiment::model::diag::diagnostics(rep),
            inconsistencies: crate::experiment::model::diag::inconsistencies(rep, &claims),
            claims,
            figures: figures::figures(rep)
                .into_iter()
                .chain(
                    rep.identification
                        .iter()
                        .flat_map(crate::experiment::studies::identification_report::figures),
                )
                .chain(rep.comparisons.iter().flat_map(|c| {
                    let name = &c.comparison.manifest.experiment;
                    [
                        crate::experiment::compare::figures::ecdf_figure(
                            &c.comparison,
                            &crate::experiment::compare::section::ecdf_file(name),
                        ),
                        crate::experiment::compare::figures::error_figure(
                            &c.comparison,
                            &crate::experiment::compare::section::error_file(name),
                        ),
                    ]
                }))
                .collect(),
            variants: None,
            identification: rep.identification.clone(),
            optimisers,
            four_bar: rep.four_bar.clone(),
        };
        if let Some(v) = &rep.variants {
            model = model.with_variants(v.clone());
        }
        model
    }

    /// The model of the results folder `dir`, from its files only ([`Results::load`];
    /// the four-bar's figures from its data files under `four-bar/`).
    pub fn load(dir: &std::path::Path) -> Result<Self, crate::experiment::ExperimentError> {
        let results = Results::load(dir)?;
        let mut model = Self::new(&results);
        if let Some(f) = &results.four_bar {
            model
                .figures
                .extend(four_bar_figures::figures(dir, f.landscape_slices)?);
        }
        Ok(model)
    }

    /// The model with the rig-variant study: its section and its figure.
    pub(crate) fn with_variants(
        mut self,
        study: crate::experiment::verdicts::variants::VariantStudy,
    ) -> Self {
        self.figures
            .push(crate::experiment::verdicts::variants::figure(&study));
        self.claims.variants = Some(study.clone());
        self.variants = Some(study);
        self
    }
}
