//! The paper's claims C1-C5 as data: `claims` declares each claim
//! (statement, paper section, scenarios, statistic, rule text, and its threshold from the
//! scenarios study's `[claims]`, [`ClaimRules`]) and one function
//! per kind of statistic evaluates it ([`Stat`]). The rule text shown in the report is
//! filled in from the same declaration, so text and test cannot drift. Scenarios are
//! chosen by their `[meta]` (family, population size, generations), never by name.
//!
//! Also here: the calibration check (our errors at the paper's designs against the
//! paper's errors) and `claims.json` ([`ClaimsFile`]).

use crate::experiment::file::meta::{Family, Kind, Meta};
pub(crate) use crate::experiment::file::plan::ClaimRules;
use crate::experiment::model::format::{error_m, factor, fraction, mm_pair, num, p_value, short};
use crate::experiment::results::{Results, ScenarioRecord};
use crate::experiment::studies::stats::{geometric_mean, mann_whitney, median, spearman};
use crate::experiment::studies::study::{
    success_fraction, success_mm, Budget, RobustnessSummary, SeedOutcome,
};
use crate::experiment::Experiment;
use serde::{Deserialize, Serialize};

/// How a claim is tested: one evaluation function per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stat {
    /// Every scenario's success fraction is >= the threshold.
    SuccessAtLeast,
    /// Every scenario's success fraction is < the threshold (partially: only the first).
    SuccessBelow,
    /// For each consecutive pair (fewer, more generations): median final error ratio
    /// more / fewer below the threshold (partially: some pairs).
    MedianRatio,
    /// Two-sided Mann-Whitney U test of the first against the second scenario's final
    /// errors gives p >= the threshold.
    RankTest,
}

/// One claim of the paper, declared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct ClaimSpec {
    pub id: &'static str,
    pub statement: &'static str,
    /// Where the paper makes the claim.
    pub section: &'static str,
    /// The claim is evaluated once per family (later families only when present), or
    /// once over all of them together when `joint_label` is set.
    pub families: &'static [Family],
    pub joint_label: Option<&'static str>,
    /// The scenarios, as (population size, generations), per family.
    pub sizes: &'static [(usize, usize)],
    pub stat: Stat,
    pub threshold: f64,
    /// The rule; `{names}` (joined by "and"), `{first}`, `{threshold}`, `{success}` (the
    /// success test, e.g. "1 mm of (50, 350) mm"), `{reference}` (the scenarios' target
    /// design, e.g. "(50, 350)"),
    /// `{short}`/`{long}` (generations) and `{pairs}` are filled in.
    pub rule: &'static str,
}

/// The claims C1-C5, in the report's order, with the thresholds of `rules`.
pub(crate) fn claims(rules: &ClaimRules) -> [ClaimSpec; 5] {
    [
    ClaimSpec {
        id: "C1",
        statement: "reduced interval converges even at 50 generations",
        section: "sec. IV.A",
        families: &[Family::Reduced],
        joint_label: None,
        sizes: &[(10, 50), (20, 50)],
        stat: Stat::SuccessAtLeast,
        threshold: rules.c1_success_min,
        rule: "holds if the success fraction (both lengths within {success}) of {names} is >= {threshold}",
    },
    ClaimSpec {
        id: "C2",
        statement: "more generations lower the error",
        section: "sec. IV.A, V.A",
        families: &[Family::Reduced, Family::Enlarged],
        joint_label: Some("reduced and enlarged [20, 80] mm"),
        sizes: &[(10, 50), (10, 250), (20, 50), (20, 250)],
        stat: Stat::MedianRatio,
        threshold: 1.0,
        rule: "holds if the median final error at {long} generations is below that at {short} generations for all {pairs} (interval, population size) pairs",
    },
    ClaimSpec {
        id: "C3",
        statement: "enlarged interval with 10 chromosomes fails",
        section: "sec. V.A",
        families: &[Family::Enlarged, Family::Enlarged30],
        joint_label: None,
        sizes: &[(10, 50), (10, 250)],
        stat: Stat::SuccessBelow,
        threshold: rules.c3_success_max,
        rule: "holds if the success fraction of {names} is < {threshold}; partially if only that of {first} is",
    },
    ClaimSpec {
        id: "C4",
        statement: "enlarged interval with 20 chromosomes and 250 generations succeeds",
        section: "sec. V.B",
        families: &[Family::Enlarged, Family::Enlarged30],
        joint_label: None,
        sizes: &[(20, 250)],
        stat: Stat::SuccessAtLeast,
        threshold: rules.c4_success_min,
        rule: "holds if the success fraction of {names} is >= {threshold}",
    },
    ClaimSpec {
        id: "C5",
        statement: "at 50 generations the population size does not matter on the enlarged interval",
        section: "sec. V.B",
        families: &[Family::Enlarged, Family::Enlarged30],
        joint_label: None,
        sizes: &[(10, 50), (20, 50)],
        stat: Stat::RankTest,
        threshold: rules.c5_alpha,
        rule: "holds if a two-sided Mann-Whitney U test (normal approximation, tie and continuity corrections) of the final errors of {names_against} gives p >= {threshold}",
    },
]
}

/// Outcome of a claim under our model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    Holds,
    Partially,
    DoesNotHold,
    /// A scenario the claim needs is missing (or has no runs).
    NotTested,
}

impl Verdict {
    pub(crate) fn label(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Partially => "holds partially",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotTested => "not tested",
        }
    }
}

/// One named number behind a verdict (machine-readable, `claims.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Statistic {
    pub name: String,
    pub value: f64,
}

fn stat(name: impl Into<String>, value: f64) -> Statistic {
    Statistic {
        name: name.into(),
        value,
    }
}

/// A claim evaluated on one family of scenarios.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClaimResult {
    /// "C1" ... "C5".
    pub id: String,
    /// The paper's claim in words.
    pub claim: String,
    /// Which scenarios: e.g. "enlarged [20, 80] x [300, 400] mm".
    pub family: String,
    /// When the claim holds (thresholds spelled out).
    pub rule: String,
    pub verdict: Verdict,
    /// The statistic in words, e.g. "Success fraction 0.95 of 100 seeds (reduced-10x50)".
    pub summary: String,
    pub statistics: Vec<Statistic>,
    /// Where the paper makes the claim.
    pub section: String,
    /// How the claim is tested (not in `claims.json`).
    #[serde(skip)]
    pub stat: Stat,
}

impl ClaimResult {
    /// The key statistic in words, by the kind of statistic: the success fractions, the
    /// pairs whose median error dropped, or the p value.
    pub(crate) fn key_statistic(&self) -> String {
        let named = |prefix: &'static str| {
            self.statistics
                .iter()
                .filter(move |s| s.name.starts_with(prefix))
        };
        match self.stat {
            Stat::SuccessAtLeast | Stat::SuccessBelow => {
                let f: Vec<String> = named("success_fraction")
                    .map(|s| fraction(s.value))
                    .collect();
                format!("success {}", f.join(" / "))
            }
            Stat::MedianRatio => {
                let pairs = named("factor_").count();
                let drops = named("pairs_with_lower_median")
                    .next()
                    .map_or(0.0, |s| s.value);
                format!("{} of {pairs} pairs lower", num(drops))
            }
            Stat::RankTest => named("mann_whitney_p")
                .next()
                .map_or_else(String::new, |s| format!("p = {}", p_value(s.value))),
        }
    }
}

/// One scenario's robustness runs with what the claims need to know about it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ScenarioRuns {
    pub name: String,
    pub meta: Meta,
    pub bounds_mm: [[f64; 2]; 2],
    /// The target design (l1, l2) in mm: the success test's reference.
    pub reference_mm: [f64; 2],
    /// The success test's limit (mm): the tolerance of both lengths (the scenarios share
    /// one, checked when the scenario files are read).
    pub success_mm: f64,
    pub runs: Vec<SeedOutcome>,
}

impl ScenarioRuns {
    /// The scenarios of a reproduction that have `[meta]`.
    pub(crate) fn of(rep: &Results) -> Vec<ScenarioRuns> {
        let runs = |s: &ScenarioRecord| {
            let success = success_mm([&s.experiment]).unwrap_or(f64::NAN);
            Self::new(&s.experiment, success, s.robustness.clone())
        };
        rep.scenarios.iter().filter_map(runs).collect()
    }

    /// The runs of experiment `e` with its success limit (none without `[meta]`).
    pub(crate) fn new(e: &Experiment, success_mm: f64, runs: Vec<SeedOutcome>) -> Option<Self> {
        Some(ScenarioRuns {
            name: e.name.clone(),
            meta: e.meta.clone()?,
            bounds_mm: e.bounds_mm(),
            reference_mm: e.reference_mm(),
            success_mm,
            runs,
        })
    }
}

fn find(all: &[ScenarioRuns], fam: Family, size: (usize, usize)) -> Option<&ScenarioRuns> {
    all.iter().find(|s| {
        s.meta.family == fam
            && (s.meta.population_size, s.meta.generations) == size
            && !s.runs.is_empty()
    })
}

/// "enlarged [20, 80] x [300, 400] mm" (plus " variants" for a variant family).
pub(crate) fn family_label(all: &[ScenarioRuns], fam: Family) -> String {
    let Some(s) = all.iter().find(|s| s.meta.family == fam) else {
        return fam.name().to_string();
    };
    let [l1, l2] = s.bounds_mm;
    format!(
        "{} [{}, {}] x [{}, {}] mm{}",
        fam.name(),
        l1[0],
        l1[1],
        l2[0],
        l2[1],
        if s.meta.kind == Kind::Variant {
            " variants"
        } else {
            ""
        }
    )
}

/// The scenarios one evaluation of a claim looks at.
struct Target<'a> {
    family: String,
    /// Names (found or not) in declaration order, with the runs where found.
    picked: Vec<(String, Option<&'a ScenarioRuns>)>,
}

fn rule_text(spec: &ClaimSpec, names: &[String], reference: &str, success: &str) -> String {
    let gens: Vec<usize> = spec.sizes.iter().map(|s| s.1).collect();
    let (short, long) = (
        gens.iter().min().copied().unwrap_or(0),
        gens.iter().max().copied().unwrap_or(0),
    );
    let pairs = ["no", "one", "two", "three", "four", "five", "six"]
        .get(names.len() / 2)
        .map_or((names.len() / 2).to_string(), |w| w.to_string());
    spec.rule
        .replace("{names_against}", &names.join(" against "))
        .replace("{names}", &names.join(" and "))
        .replace("{first}", names.first().map_or("", String::as_str))
        .replace("{threshold}", &spec.threshold.to_string())
        .replace("{success}", success)
        .replace("{reference}", reference)
        .replace("{short}", &short.to_string())
        .replace("{long}", &long.to_string())
        .replace("{pairs}", &pairs)
}

fn result(
    spec: &ClaimSpec,
    t: &Target,
    verdict: Verdict,
    summary: String,
    statistics: Vec<Statistic>,
) -> ClaimResult {
    let names: Vec<String> = t.picked.iter().map(|p| p.0.clone()).collect();
    let found = t.picked.iter().find_map(|p| p.1);
    // without a scenario the rule names no number: "within their tolerance of the reference"
    let success = found.map_or_else(
        || "their tolerance".into(),
        |s| {
            format!(
                "{} mm of {} mm",
                short(s.success_mm),
                mm_pair(s.reference_mm)
            )
        },
    );
    let reference = found.map_or_else(|| "the reference".into(), |s| mm_pair(s.reference_mm));
    ClaimResult {
        id: spec.id.into(),
        claim: spec.statement.into(),
        family: t.family.clone(),
        rule: rule_text(spec, &names, &reference, &success),
        verdict,
        summary,
        statistics,
        section: spec.section.into(),
        stat: spec.stat,
    }
}

/// The success fractions of the target's scenarios against the threshold.
fn eval_success(spec: &ClaimSpec, t: &Target, runs: &[&ScenarioRuns]) -> ClaimResult {
    debug_assert_eq!(runs.len(), t.picked.len());
    let fr: Vec<f64> = runs.iter().map(|s| success_fraction(&s.runs)).collect();
    let statistics = runs
        .iter()
        .zip(&fr)
        .map(|(s, f)| stat(format!("success_fraction {}", s.name), *f))
        .collect();
    let words = runs
        .iter()
        .zip(&fr)
        .map(|(s, f)| format!("{} of {} seeds ({})", fraction(*f), s.runs.len(), s.name))
        .collect::<Vec<_>>()
        .join(", ");
    let below: Vec<bool> = fr.iter().map(|f| *f < spec.threshold).collect();
    let verdict = match spec.stat {
        Stat::SuccessAtLeast if below.iter().all(|b| !b) => Verdict::Holds,
        Stat::SuccessBelow if below.iter().all(|b| *b) => Verdict::Holds,
        Stat::SuccessBelow if below[0] => Verdict::Partially,
        _ => Verdict::DoesNotHold,
    };
    let summary = format!("Success fraction {words}");
    result(spec, t, verdict, summary, statistics)
}

fn final_errors(s: &ScenarioRuns) -> Vec<f64> {
    s.runs.iter().map(|r| r.best_error_m).collect()
}

fn eval_median_ratio(spec: &ClaimSpec, t: &Target, runs: &[&ScenarioRuns]) -> ClaimResult {
    let mut statistics = Vec::new();
    let mut words = Vec::new();
    let mut drops = 0;
    for pair in runs.chunks(2) {
        let [short, long] = pair else { continue };
        let (m_short, m_long) = (median(&final_errors(short)), median(&final_errors(long)));
        let f = m_long / m_short;
        if f < spec.threshold {
            drops += 1;
        }
        let label = format!(
            "{}-{}",
            short.meta.family.name(),
            short.meta.population_size
        );
        statistics.push(stat(format!("median_error_m {}", short.name), m_short));
        statistics.push(stat(format!("median_error_m {}", long.name), m_long));
        statistics.push(stat(format!("factor_250_over_50 {label}"), f));
        words.push(format!(
            "{label}: {} -> {} m (x {})",
            error_m(m_short),
            error_m(m_long),
            factor(f)
        ));
    }
    let n = runs.len() / 2;
    statistics.push(stat("pairs_with_lower_median", drops as f64));
    let verdict = match drops {
        d if d == n => Verdict::Holds,
        0 => Verdict::DoesNotHold,
        _ => Verdict::Partially,
    };
    let summary = format!(
        "Median final error 50 -> 250 generations: {}; lower in {drops} of {n} pairs",
        words.join("; ")
    );
    result(spec, t, verdict, summary, statistics)
}

fn eval_rank_test(spec: &ClaimSpec, t: &Target, runs: &[&ScenarioRuns]) -> ClaimResult {
    let (a, b) = (runs[0], runs[1]);
    let (ea, eb) = (final_errors(a), final_errors(b));
    let test = mann_whitney(&ea, &eb);
    let (ma, mb) = (median(&ea), median(&eb));
    let ratio = mb / ma;
    let verdict = if test.p >= spec.threshold {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    let summary = format!(
        "Median final error {} m ({}) vs {} m ({}), ratio 20/10 = {}; Mann-Whitney U = {}, z = {}, p = {} (n = {}, {}); success fractions {} and {}",
        error_m(ma),
        a.name,
        error_m(mb),
        b.name,
        factor(ratio),
        test.u,
        fraction(test.z),
        p_value(test.p),
        ea.len(),
        eb.len(),
        fraction(success_fraction(&a.runs)),
        fraction(success_fraction(&b.runs))
    );
    let statistics = vec![
        stat(format!("median_error_m {}", a.name), ma),
        stat(format!("median_error_m {}", b.name), mb),
        stat("median_ratio_20_over_10", ratio),
        stat("mann_whitney_u", test.u),
        stat("mann_whitney_z", test.z),
        stat("mann_whitney_p", test.p),
    ];
    result(spec, t, verdict, summary, statistics)
}

/// Evaluate one claim on one target (NotTested when a scenario is missing).
fn evaluate_one(spec: &ClaimSpec, t: &Target) -> ClaimResult {
    let absent: Vec<&str> = t
        .picked
        .iter()
        .filter(|p| p.1.is_none())
        .map(|p| p.0.as_str())
        .collect();
    if !absent.is_empty() {
        let summary = format!("no runs for {}", absent.join(", "));
        return result(spec, t, Verdict::NotTested, summary, Vec::new());
    }
    let runs: Vec<&ScenarioRuns> = t.picked.iter().filter_map(|p| p.1).collect();
    match spec.stat {
        Stat::SuccessAtLeast | Stat::SuccessBelow => eval_success(spec, t, &runs),
        Stat::MedianRatio => eval_median_ratio(spec, t, &runs),
        Stat::RankTest => eval_rank_test(spec, t, &runs),
    }
}

fn target<'a>(
    spec: &ClaimSpec,
    all: &'a [ScenarioRuns],
    families: &[Family],
    label: String,
) -> Target<'a> {
    let picked = families
        .iter()
        .flat_map(|&fam| {
            spec.sizes.iter().map(move |&size| {
                let name = find(all, fam, size).map_or_else(
                    || format!("{}-{}x{}", fam.name(), size.0, size.1),
                    |s| s.name.clone(),
                );
                (name, find(all, fam, size))
            })
        })
        .collect();
    Target {
        family: label,
        picked,
    }
}

/// Every claim of [`claims`] under `rules` on `all`: once per family (the first always,
/// the others when the reproduction has scenarios of that family), or once jointly.
pub(crate) fn evaluate(all: &[ScenarioRuns], rules: &ClaimRules) -> Vec<ClaimResult> {
    let mut out = Vec::new();
    for spec in &claims(rules) {
        if let Some(label) = spec.joint_label {
            out.push(evaluate_one(
                spec,
                &target(spec, all, spec.families, label.into()),
            ));
            continue;
        }
        for (i, &fam) in spec.families.iter().enumerate() {
            if i > 0 && !all.iter().any(|s| s.meta.family == fam) {
                continue;
            }
            let t = target(spec, all, &[fam], family_label(all, fam));
            out.push(evaluate_one(spec, &t));
        }
    }
    // Report order: C1, C2, then C3-C5 each for every family in turn.
    out
}

/// The thresholds behind the verdicts (printed in the report, stored in `claims.json`):
/// the scenarios' success limit (mm) and the study file's [`ClaimRules`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    pub success_mm: f64,
    #[serde(flatten)]
    pub rules: ClaimRules,
}

/// One paper scenario in the calibration check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationRow {
    pub scenario: String,
    pub paper_l1_mm: f64,
    pub paper_l2_mm: f64,
    /// Distance of the paper's design from the reference (mm).
    pub distance_from_reference_mm: f64,
    /// The paper's reported error (None where the paper gives none).
    pub paper_error: Option<f64>,
    /// Our eq. 7 error at the paper's design (m).
    pub our_error_m: f64,
    /// our_error_m / paper_error.
    pub ratio: Option<f64>,
    /// The earlier row whose paper design and error this row repeats (numbers copied or
    /// inferred from it, not reported for this run): shown, not counted.
    pub copy_of: Option<String>,
}

/// Our errors at the paper's reported designs against the paper's errors (the check of
/// the rig's assumed speed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    pub rows: Vec<CalibrationRow>,
    /// Paper designs counted: a paper error and a finite error of ours, and not a copy
    /// of an earlier row.
    pub n: usize,
    pub geometric_mean_ratio: f64,
    pub min_ratio: f64,
    pub max_ratio: f64,
    /// How many ratios lie within [1 / f, f], f = [`ClaimRules::calibration_factor`].
    pub within_factor: usize,
    /// Spearman correlation of the paper's errors and ours at the paper's designs.
    pub spearman_paper_vs_ours: f64,
    /// Spearman correlation of the paper's errors and the designs' distance from the
    /// reference (a consistent error measure should give a strongly positive value).
    pub spearman_paper_vs_distance: f64,
    /// The same for our errors at the paper's designs.
    pub spearman_ours_vs_distance: f64,
    /// Pairs (a, b) where a's design is at least
    /// [`ClaimRules::discordance_distance_factor`] times
    /// farther from the reference than b's, yet the paper reports a lower error for a.
    pub paper_discordant_pairs: Vec<[String; 2]>,
    /// The same pairs under our model (our errors at the paper's designs).
    pub our_discordant_pairs: Vec<[String; 2]>,
    /// Median of the ratios.
    pub median_ratio: f64,
    /// The scenario whose ratio lies farthest (in log) from the geometric mean.
    pub outlier: Option<String>,
}

/// Pairs (a, b) with `dist[a] >= factor * dist[b]` but `err[a] < err[b]`.
fn discordant(names: &[&str], dist: &[f64], err: &[f64], factor: f64) -> Vec<[String; 2]> {
    let mut out = Vec::new();
    for a in 0..names.len() {
        for b in 0..names.len() {
            if dist[a] >= factor * dist[b] && err[a] < err[b] {
                out.push([names[a].to_string(), names[b].to_string()]);
            }
        }
    }
    out
}

fn calibration_row(s: &ScenarioRecord) -> Option<CalibrationRow> {
    let (p, pc) = (s.experiment.paper.as_ref()?, s.paper_check.as_ref()?);
    let r = s.experiment.reference_mm();
    Some(CalibrationRow {
        scenario: s.experiment.name.clone(),
        paper_l1_mm: p.l1_mm,
        paper_l2_mm: p.l2_mm,
        distance_from_reference_mm: (p.l1_mm - r[0]).hypot(p.l2_mm - r[1]),
        paper_error: p.error,
        our_error_m: pc.our_error_m,
        ratio: p
            .error
            .filter(|e| *e > 0.0)
            .map(|e| pc.our_error_m / e)
            .filter(|r| r.is_finite()),
        copy_of: None,
    })
}

/// Mark each row that repeats an earlier row's paper design and error.
fn mark_copies(rows: &mut [CalibrationRow]) {
    for k in 1..rows.len() {
        let (earlier, rest) = rows.split_at_mut(k);
        let r = &mut rest[0];
        r.copy_of = earlier
            .iter()
            .find(|e| {
                e.copy_of.is_none()
                    && e.paper_l1_mm == r.paper_l1_mm
                    && e.paper_l2_mm == r.paper_l2_mm
                    && e.paper_error == r.paper_error
            })
            .map(|e| e.scenario.clone());
    }
}

/// The calibration check over the paper scenarios (`[meta] kind = "paper"`) that have a
/// paper result; the [30, 80] mm variants repeat the same designs and are left out.
pub(crate) fn calibration(rep: &Results) -> Calibration {
    let rules = &rep.rules.claims;
    let rows: Vec<CalibrationRow> = rep
        .scenarios
        .iter()
        .filter(|s| s.is_paper())
        .filter_map(calibration_row)
        .collect();
    let mut rows = rows;
    mark_copies(&mut rows);
    let used: Vec<&CalibrationRow> = rows
        .iter()
        .filter(|r| r.ratio.is_some() && r.copy_of.is_none())
        .collect();
    let ratios: Vec<f64> = used.iter().filter_map(|r| r.ratio).collect();
    let paper: Vec<f64> = used.iter().filter_map(|r| r.paper_error).collect();
    let ours: Vec<f64> = used.iter().map(|r| r.our_error_m).collect();
    let dist: Vec<f64> = used.iter().map(|r| r.distance_from_reference_mm).collect();
    let names: Vec<&str> = used.iter().map(|r| r.scenario.as_str()).collect();
    let gm = geometric_mean(&ratios);
    let outlier = used
        .iter()
        .filter_map(|r| Some((r.scenario.clone(), (r.ratio? / gm).ln().abs())))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, _)| n);
    let within_factor = ratios
        .iter()
        .filter(|r| **r <= rules.calibration_factor && **r >= 1.0 / rules.calibration_factor)
        .count();
    Calibration {
        n: used.len(),
        geometric_mean_ratio: gm,
        median_ratio: median(&ratios),
        outlier,
        paper_discordant_pairs: discordant(
            &names,
            &dist,
            &paper,
            rules.discordance_distance_factor,
        ),
        our_discordant_pairs: discordant(&names, &dist, &ours, rules.discordance_distance_factor),
        min_ratio: ratios.iter().copied().fold(f64::NAN, f64::min),
        max_ratio: ratios.iter().copied().fold(f64::NAN, f64::max),
        within_factor,
        spearman_paper_vs_ours: spearman(&paper, &ours),
        spearman_paper_vs_distance: spearman(&paper, &dist),
        spearman_ours_vs_distance: spearman(&ours, &dist),
        rows,
    }
}

/// One scenario's robustness statistics in `claims.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustnessRow {
    pub scenario: String,
    #[serde(flatten)]
    pub summary: RobustnessSummary,
}

/// `claims.json`: everything behind the verdicts, no wall times.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClaimsFile {
    pub flexcrank_version: String,
    pub budget: Budget,
    pub thresholds: Thresholds,
    pub claims: Vec<ClaimResult>,
    pub calibration: Calibration,
    pub robustness: Vec<RobustnessRow>,
    /// The claims across rig variants (claim x variant, each cell with its verdict and
    /// the statistic behind it); absent when the variant study was not run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variants: Option<crate::experiment::verdicts::variants::VariantStudy>,
    /// The verdicts beyond the paper, each with its numbers.
    pub beyond: Beyond,
}

/// Verdicts beyond the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Beyond {
    /// Per compared problem, the cheapest method over the seeded instances.
    pub cheapest_optimiser: Vec<CheapestVerdict>,
    /// Per parameter set and target of the three-parameter identification.
    pub identifiability: Vec<IdentifiabilityVerdict>,
}

/// The cheapest optimiser of one problem: the method with the lowest ERT to
/// `target_m` among those whose final design is within the success tolerance in at
/// least `min_success` of the instances (`method` None: no method qualifies).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheapestVerdict {
    pub problem: String,
    pub instances: u64,
    pub budget: u64,
    pub target_m: f64,
    pub min_success: f64,
    pub method: Option<String>,
    pub ert: Option<f64>,
    pub success_fraction: Option<f64>,
    /// The paper GA's ERT to the same target (None: it never reached it).
    pub paper_ga_ert: Option<f64>,
}

/// Whether (l1, l2, p3) can be identified from one target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifiabilityVerdict {
    pub parameters: Vec<String>,
    /// "noise-free" or "`SNR` dB".
    pub target: String,
    pub identifiable: bool,
    pub at_optimum: bool,
    pub on_bound: Vec<String>,
    pub cost: f64,
    pub condition_number: f64,
    pub max_abs_correlation: f64,
    /// Relative standard error of p3.
    pub relative_se: f64,
    pub starts: usize,
    pub reached: usize,
}

impl Beyond {
    /// The verdicts of the comparison section and the identification study.
    pub(crate) fn of(
        optimisers: Option<&crate::experiment::compare::section::OptimiserSection>,
        identification: Option<
            &crate::experiment::studies::identification_report::IdentificationStudy,
        >,
    ) -> Self {
        let cheapest_optimiser = optimisers.map_or_else(Vec::new, |o| {
            o.problems
                .iter()
                .map(|p| {
                    let row = p
                        .cheapest
                        .as_ref()
                        .and_then(|c| p.rows.iter().find(|r| r.method == c.method));
                    CheapestVerdict {
                        problem: p.scenario.clone(),
                        instances: o.seeds,
                        budget: o.budget,
                        target_m: o.cheapest_target_m,
                        min_success: o.min_success,
                        method: p.cheapest.as_ref().map(|c| c.method.clone()),
                        ert: p.cheapest.as_ref().map(|c| c.ert),
                        success_fraction: row.map(|r| r.success_fraction),
                        paper_ga_ert: p.paper_ga.as_ref().and_then(|r| r.ert_cheapest_target),
                    }
                })
                .collect()
        });
        let identifiability = identification.map_or_else(Vec::new, |s| {
            s.more
                .iter()
                .map(|r| IdentifiabilityVerdict {
                    parameters: vec!["crank.length".into(), "rod.length".into(), r.key.clone()],
                    target: r
                        .snr_db
                        .map_or_else(|| "noise-free".into(), |db| format!("{db} dB")),
                    identifiable: r.identifiable,
                    at_optimum: r.at_optimum,
                    on_bound: r.on_bound.clone(),
                    cost: r.cost,
                    condition_number: r.condition_number,
                    max_abs_correlation: r.correlation.iter().fold(0.0, |m, c| c.abs().max(m)),
                    relative_se: r.relative_se,
                    starts: r.starts,
                    reached: r.reached,
                })
                .collect()
        });
        Self {
            cheapest_optimiser,
            identifiability,
        }
    }
}

impl ClaimsFile {
    /// Evaluate every claim and the calibration of `rep`.
    pub(crate) fn new(rep: &Results) -> Self {
        Self {
            flexcrank_version: env!("CARGO_PKG_VERSION").to_string(),
            budget: rep.budget.clone(),
            thresholds: Thresholds {
                success_mm: rep.success_mm(),
                rules: rep.rules.claims,
            },
            claims: evaluate(&ScenarioRuns::of(rep), &rep.rules.claims),
            calibration: calibration(rep),
            robustness: rep
                .scenarios
                .iter()
                .map(|s| RobustnessRow {
                    scenario: s.experiment.name.clone(),
                    summary: RobustnessSummary::new(&s.robustness),
                })
                .collect(),
            variants: None,
            beyond: Beyond::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::studies::stats::erfc;

    fn outcome(seed: u64, error: f64, within: bool) -> SeedOutcome {
        SeedOutcome {
            seed,
            best_l1_mm: if within { 50.0 } else { 45.0 },
            best_l2_mm: if within { 350.0 } else { 367.7 },
            best_error_m: error,
            convergence_generation: 10,
            evaluations: 100,
            success: within,
        }
    }

    /// `n` runs, the first `ok` of them successful, errors `base * (1 + i / n)`.
    fn runs(n: usize, ok: usize, base: f64) -> Vec<SeedOutcome> {
        (0..n)
            .map(|i| outcome(i as u64, base * (1.0 + i as f64 / n as f64), i < ok))
            .collect()
    }

    fn entry(family: Family, size: (usize, usize), r: Vec<SeedOutcome>) -> ScenarioRuns {
        let (kind, l1) = match family {
            Family::Reduced => (Kind::Paper, [45.0, 55.0]),
            Family::Enlarged => (Kind::Paper, [20.0, 80.0]),
            Family::Enlarged30 => (Kind::Variant, [30.0, 80.0]),
        };
        let l2 = if family == Family::Reduced {
            [345.0, 355.0]
        } else {
            [300.0, 400.0]
        };
        ScenarioRuns {
            name: format!("{}-{}x{}", family.name(), size.0, size.1),
            meta: Meta {
                kind,
                family,
                table: "Table I".into(),
                population_size: size.0,
                generations: size.1,
                figures: Vec::new(),
                paper_calls_inaccurate: false,
            },
            bounds_mm: [l1, l2],
            reference_mm: [50.0, 350.0],
            success_mm: 1.0,
            runs: r,
        }
    }

    /// A data set where every claim holds.
    fn all_hold() -> Vec<ScenarioRuns> {
        use Family::*;
        vec![
            entry(Reduced, (10, 50), runs(10, 10, 1e-4)),
            entry(Reduced, (10, 250), runs(10, 10, 1e-5)),
            entry(Reduced, (20, 50), runs(10, 9, 1e-4)),
            entry(Reduced, (20, 250), runs(10, 10, 1e-5)),
            entry(Enlarged, (10, 50), runs(10, 2, 1e-3)),
            entry(Enlarged, (10, 250), runs(10, 4, 5e-4)),
            entry(Enlarged, (20, 50), runs(10, 3, 1e-3)),
            entry(Enlarged, (20, 250), runs(10, 10, 1e-5)),
        ]
    }

    fn replace(mut d: Vec<ScenarioRuns>, name: &str, r: Vec<SeedOutcome>) -> Vec<ScenarioRuns> {
        d.iter_mut().find(|s| s.name == name).unwrap().runs = r;
        d
    }

    /// The thresholds the shipped scenarios study declares.
    fn shipped() -> ClaimRules {
        crate::experiment::file::plan::StudyPlan::load(std::path::Path::new("experiments/studies"))
            .unwrap()
            .scenarios
            .claims
    }

    /// The first evaluation of claim `id` on `d` under `rules`.
    fn claim(d: &[ScenarioRuns], rules: &ClaimRules, id: &str) -> ClaimResult {
        evaluate(d, rules).into_iter().find(|c| c.id == id).unwrap()
    }

    /// The evaluation of claim `id` on `family` (C2: the joint one) under the shipped rules.
    fn result_of(d: &[ScenarioRuns], id: &str, family: Family) -> ClaimResult {
        let label = family.name();
        evaluate(d, &shipped())
            .into_iter()
            .find(|c| c.id == id && (id == "C2" || c.family.starts_with(&format!("{label} "))))
            .unwrap()
    }

    fn verdict(d: &[ScenarioRuns], id: &str, family: Family) -> Verdict {
        result_of(d, id, family).verdict
    }

    /// The statistic `name` of `c`.
    fn statistic(c: &ClaimResult, name: &str) -> f64 {
        c.statistics.iter().find(|s| s.name == name).unwrap().value
    }

    #[test]
    fn all_claims_hold_on_the_synthetic_set_and_rules_read_as_declared() {
        let v = evaluate(&all_hold(), &shipped());
        assert_eq!(v.len(), 5, "no variants -> one verdict per claim");
        for c in &v {
            assert_eq!(c.verdict, Verdict::Holds, "{}: {}", c.id, c.summary);
        }
        assert_eq!(
            v[0].rule,
            "holds if the success fraction (both lengths within 1 mm of (50, 350) mm) of reduced-10x50 and reduced-20x50 is >= 0.9"
        );
        assert_eq!(
            v[1].rule,
            "holds if the median final error at 250 generations is below that at 50 generations for all four (interval, population size) pairs"
        );
        assert_eq!(v[2].family, "enlarged [20, 80] x [300, 400] mm");
        assert_eq!(
            v[4].rule,
            "holds if a two-sided Mann-Whitney U test (normal approximation, tie and continuity corrections) of the final errors of enlarged-10x50 against enlarged-20x50 gives p >= 0.05"
        );
    }

    #[test]
    fn c1_flips_below_the_threshold() {
        let d = replace(all_hold(), "reduced-20x50", runs(10, 8, 1e-4));
        assert_eq!(verdict(&d, "C1", Family::Reduced), Verdict::DoesNotHold);
    }

    #[test]
    fn c2_needs_all_four_medians_to_drop() {
        let d = replace(all_hold(), "enlarged-20x250", runs(10, 10, 2e-3));
        let c = result_of(&d, "C2", Family::Reduced);
        assert_eq!(c.verdict, Verdict::Partially, "{}", c.summary);
        let factor = statistic(&c, "factor_250_over_50 enlarged-20");
        assert!((factor - 2.0).abs() < 1e-12);
    }

    #[test]
    fn c3_holds_partially_or_not() {
        let d = replace(all_hold(), "enlarged-10x250", runs(10, 5, 5e-4));
        assert_eq!(verdict(&d, "C3", Family::Enlarged), Verdict::Partially);
        let d = replace(d, "enlarged-10x50", runs(10, 7, 1e-3));
        assert_eq!(verdict(&d, "C3", Family::Enlarged), Verdict::DoesNotHold);
    }

    #[test]
    fn c4_flips_below_the_threshold() {
        let d = replace(all_hold(), "enlarged-20x250", runs(10, 8, 1e-5));
        assert_eq!(verdict(&d, "C4", Family::Enlarged), Verdict::DoesNotHold);
    }

    #[test]
    fn c5_flips_when_the_samples_separate() {
        // Complete separation: U = 100, z = (50 - 0.5) / sqrt(175), p = 1.8e-4.
        let d = replace(all_hold(), "enlarged-20x50", runs(10, 3, 1e-5));
        let c = result_of(&d, "C5", Family::Enlarged);
        assert_eq!(c.verdict, Verdict::DoesNotHold, "{}", c.summary);
        let p = statistic(&c, "mann_whitney_p");
        assert!((p - erfc(49.5 / 175f64.sqrt() / std::f64::consts::SQRT_2)).abs() < 1e-12);
    }

    #[test]
    fn missing_scenarios_are_not_tested_and_variants_get_their_row() {
        let d: Vec<_> = all_hold()
            .into_iter()
            .filter(|s| s.name != "reduced-20x50")
            .collect();
        let c = result_of(&d, "C1", Family::Reduced);
        assert_eq!(c.verdict, Verdict::NotTested);
        assert_eq!(c.summary, "no runs for reduced-20x50");
        let mut d = all_hold();
        d.push(entry(Family::Enlarged30, (10, 50), runs(10, 10, 1e-4)));
        let v = evaluate(&d, &shipped());
        assert_eq!(v.len(), 8);
        let c3: Vec<_> = v.iter().filter(|c| c.id == "C3").collect();
        assert_eq!(
            c3[1].verdict,
            Verdict::NotTested,
            "enlarged30-10x250 missing"
        );
        assert_eq!(c3[1].family, "enlarged30 [30, 80] x [300, 400] mm variants");
    }

    #[test]
    fn each_threshold_decides_its_own_claim() {
        // enlarged-20x250 succeeds in 9 of 10 runs, reduced-20x50 in 9 of 10
        let d = replace(all_hold(), "enlarged-20x250", runs(10, 9, 1e-5));
        let verdicts = |rules: &ClaimRules| {
            let of = |id: &str| claim(&d, rules, id).verdict;
            (of("C1"), of("C4"))
        };
        let shipped = shipped();
        assert_eq!(verdicts(&shipped), (Verdict::Holds, Verdict::Holds));
        let c1 = ClaimRules {
            c1_success_min: 1.0,
            ..shipped
        };
        assert_eq!(verdicts(&c1), (Verdict::DoesNotHold, Verdict::Holds));
        let c4 = ClaimRules {
            c4_success_min: 1.0,
            ..shipped
        };
        assert_eq!(verdicts(&c4), (Verdict::Holds, Verdict::DoesNotHold));
    }

    #[test]
    fn the_thresholds_decide_the_verdicts_and_their_rule_text() {
        let d = all_hold();
        let c1 = |rules: &ClaimRules| claim(&d, rules, "C1");
        let shipped = shipped();
        assert_eq!(c1(&shipped).verdict, Verdict::Holds);
        // reduced-20x50 succeeds in 9 of 10 runs: not enough for a threshold of 1
        let strict = ClaimRules {
            c1_success_min: 1.0,
            ..shipped
        };
        let c = c1(&strict);
        assert_eq!(c.verdict, Verdict::DoesNotHold);
        assert!(c.rule.ends_with(">= 1"), "{}", c.rule);
        let c5 = |rules: &ClaimRules| claim(&d, rules, "C5").rule;
        let loose = ClaimRules {
            c5_alpha: 0.01,
            ..shipped
        };
        assert!(c5(&loose).ends_with("p >= 0.01"), "{}", c5(&loose));
    }

    #[test]
    fn a_rule_without_its_scenarios_names_no_number() {
        let c1 = |d: &[ScenarioRuns]| claim(d, &shipped(), "C1");
        let d: Vec<ScenarioRuns> = all_hold()
            .into_iter()
            .filter(|s| s.meta.family != Family::Reduced)
            .collect();
        let missing = c1(&d);
        assert_eq!(missing.verdict, Verdict::NotTested);
        assert!(
            missing.rule.contains(
                "(both lengths within their tolerance) of reduced-10x50 and reduced-20x50"
            ),
            "{}",
            missing.rule
        );
        let held = c1(&all_hold()).rule;
        assert!(
            held.contains("(both lengths within 1 mm of (50, 350) mm) of"),
            "{held}"
        );
    }

    #[test]
    fn discordant_pairs_need_four_times_the_distance() {
        let names = ["near", "mid", "far"];
        let dist = [1.0, 1.5, 8.0];
        let d = discordant(&names, &dist, &[3.0, 2.0, 1.0], 4.0);
        assert_eq!(
            d,
            vec![
                ["far".to_string(), "near".to_string()],
                ["far".to_string(), "mid".to_string()]
            ]
        );
        assert!(discordant(&names, &dist, &[1.0, 2.0, 3.0], 4.0).is_empty());
    }
}
