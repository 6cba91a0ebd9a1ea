//! Verdicts on the paper's claims (issue 4, C1-C5) and the statistics behind them:
//! success fractions, medians, the Mann-Whitney U test, Spearman's rank correlation,
//! geometric means.
//!
//! Everything here is a pure function of the robustness runs ([`SeedOutcome`]), so the
//! verdict logic can be tested on synthetic data.

use crate::experiment::study::{
    quantile, Budget, Reproduction, RobustnessSummary, SeedOutcome, PAPER_SCENARIOS, SUCCESS_MM,
};
use serde::Serialize;

/// C1 holds if the success fraction of both reduced 50-generation runs is at least this.
pub const C1_SUCCESS_MIN: f64 = 0.9;
/// C3 holds if the success fraction of both enlarged 10-chromosome runs is below this.
pub const C3_SUCCESS_MAX: f64 = 0.5;
/// C4 holds if the success fraction of the enlarged 20 x 250 run is at least this.
pub const C4_SUCCESS_MIN: f64 = 0.9;
/// C5 holds if the two-sided Mann-Whitney p value is at least this.
pub const C5_ALPHA: f64 = 0.05;
/// Calibration check: our errors at the paper's designs should lie within this factor.
pub const CALIBRATION_FACTOR: f64 = 2.0;

/// Outcome of a claim under our model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    Holds,
    Partially,
    DoesNotHold,
    /// A scenario the claim needs is missing (or has no runs).
    NotTested,
}

impl Verdict {
    pub fn label(self) -> &'static str {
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
    /// Which scenarios: e.g. "enlarged [20, 80] mm" or "enlarged30 [30, 80] mm variants".
    pub family: String,
    /// When the claim holds (thresholds spelled out).
    pub rule: String,
    pub verdict: Verdict,
    /// The statistic in words, e.g. "success fraction 0.95 (reduced-10x50), 1.00 (...)".
    pub summary: String,
    pub statistics: Vec<Statistic>,
}

/// The robustness runs of the scenarios, looked up by scenario name.
#[derive(Debug, Clone, Copy)]
pub struct Runs<'a> {
    entries: &'a [(String, Vec<SeedOutcome>)],
}

impl<'a> Runs<'a> {
    pub fn new(entries: &'a [(String, Vec<SeedOutcome>)]) -> Self {
        Self { entries }
    }

    /// The runs of `name` (None if missing or empty).
    pub fn get(&self, name: &str) -> Option<&'a [SeedOutcome]> {
        self.entries
            .iter()
            .find(|(n, r)| n == name && !r.is_empty())
            .map(|(_, r)| r.as_slice())
    }
}

/// Fraction of runs ending within 1 mm of the reference in both lengths.
pub fn success_fraction(runs: &[SeedOutcome]) -> f64 {
    runs.iter().filter(|r| r.within_1mm).count() as f64 / runs.len().max(1) as f64
}

/// Final errors (m) of the runs.
pub fn final_errors(runs: &[SeedOutcome]) -> Vec<f64> {
    runs.iter().map(|r| r.best_error_m).collect()
}

/// Median (linear interpolation between order statistics; NaN for an empty sample).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

/// Geometric mean of positive values (NaN if empty or any value is not positive).
pub fn geometric_mean(values: &[f64]) -> f64 {
    if values.is_empty() || values.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return f64::NAN;
    }
    (values.iter().map(|v| v.ln()).sum::<f64>() / values.len() as f64).exp()
}

/// Ranks 1..n of `values`, ties sharing the average rank. Also returns the tie
/// correction sum over tie groups of (t^3 - t).
fn ranks(values: &[f64]) -> (Vec<f64>, f64) {
    let n = values.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut r = vec![0.0; n];
    let mut ties = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = avg;
        }
        let t = (j - i + 1) as f64;
        ties += t * t * t - t;
        i = j + 1;
    }
    (r, ties)
}

/// Complementary error function (Numerical Recipes `erfcc`, fractional error < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Result of a two-sided Mann-Whitney U test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MannWhitney {
    /// U of the first sample: the number of pairs (a, b) with a > b, ties counting 1/2.
    pub u: f64,
    /// Standard score of U (tie-corrected variance, continuity correction 1/2).
    pub z: f64,
    /// Two-sided p value from the normal approximation.
    pub p: f64,
}

/// Two-sided Mann-Whitney U test of `a` against `b`: normal approximation with tie
/// correction and continuity correction,
/// `z = (|U - n1 n2 / 2| - 1/2) / sigma`,
/// `sigma^2 = n1 n2 / 12 * ((n + 1) - sum(t^3 - t) / (n (n - 1)))`, `p = erfc(z / sqrt 2)`.
/// `p = 1` when every value is tied; NaN values for an empty sample.
pub fn mann_whitney(a: &[f64], b: &[f64]) -> MannWhitney {
    let (n1, n2) = (a.len() as f64, b.len() as f64);
    if a.is_empty() || b.is_empty() {
        return MannWhitney {
            u: f64::NAN,
            z: f64::NAN,
            p: f64::NAN,
        };
    }
    let all: Vec<f64> = a.iter().chain(b).copied().collect();
    let (r, ties) = ranks(&all);
    let r1: f64 = r[..a.len()].iter().sum();
    let u = r1 - n1 * (n1 + 1.0) / 2.0;
    let n = n1 + n2;
    let var = n1 * n2 / 12.0 * ((n + 1.0) - ties / (n * (n - 1.0)));
    if var.is_nan() || var <= 0.0 {
        return MannWhitney { u, z: 0.0, p: 1.0 };
    }
    let z = ((u - n1 * n2 / 2.0).abs() - 0.5).max(0.0) / var.sqrt();
    MannWhitney {
        u,
        z,
        p: erfc(z / std::f64::consts::SQRT_2).min(1.0),
    }
}

/// Spearman's rank correlation (Pearson correlation of average ranks); NaN for fewer
/// than 2 pairs or a constant sample.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    if n < 2 {
        return f64::NAN;
    }
    let (rx, _) = ranks(&x[..n]);
    let (ry, _) = ranks(&y[..n]);
    let mean = (n as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mean) * (b - mean);
        sxx += (a - mean) * (a - mean);
        syy += (b - mean) * (b - mean);
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// `x` with 2 decimals, or "n/a" when not finite.
fn f2(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "n/a".into()
    }
}

/// A p value: 3 decimals, or 2 significant digits below 0.001.
pub fn p_value(p: f64) -> String {
    if !p.is_finite() {
        "n/a".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// `x` in scientific notation with 3 significant digits, or "n/a".
pub fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "n/a".into()
    }
}

fn missing(
    id: &str,
    claim: &str,
    family: &str,
    rule: String,
    names: &[&str],
    runs: Runs,
) -> Option<ClaimResult> {
    let absent: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| runs.get(n).is_none())
        .collect();
    if absent.is_empty() {
        return None;
    }
    Some(ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family: family.into(),
        rule,
        verdict: Verdict::NotTested,
        summary: format!("no runs for {}", absent.join(", ")),
        statistics: Vec::new(),
    })
}

/// Success fractions of `names` as statistics and words.
fn success_stats(names: &[&str], runs: Runs) -> (Vec<f64>, Vec<Statistic>, String) {
    let fr: Vec<f64> = names
        .iter()
        .map(|n| success_fraction(runs.get(n).unwrap_or(&[])))
        .collect();
    let stats = names
        .iter()
        .zip(&fr)
        .map(|(n, f)| stat(format!("success_fraction {n}"), *f))
        .collect();
    let words = names
        .iter()
        .zip(&fr)
        .zip(names.iter().map(|n| runs.get(n).map_or(0, <[_]>::len)))
        .map(|((n, f), k)| format!("{} of {k} seeds ({n})", f2(*f)))
        .collect::<Vec<_>>()
        .join(", ");
    (fr, stats, format!("Success fraction {words}"))
}

/// C1: reduced interval converges even at 50 generations.
pub fn c1(runs: Runs) -> ClaimResult {
    let (id, claim, family) = (
        "C1",
        "reduced interval converges even at 50 generations",
        "reduced [45, 55] x [345, 355] mm",
    );
    let rule = format!(
        "holds if the success fraction (both lengths within 1 mm of (50, 350) mm) of reduced-10x50 and reduced-20x50 is >= {C1_SUCCESS_MIN}"
    );
    let names = ["reduced-10x50", "reduced-20x50"];
    if let Some(m) = missing(id, claim, family, rule.clone(), &names, runs) {
        return m;
    }
    let (fr, statistics, summary) = success_stats(&names, runs);
    let verdict = if fr.iter().all(|f| *f >= C1_SUCCESS_MIN) {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family: family.into(),
        rule,
        verdict,
        summary,
        statistics,
    }
}

/// C2: more generations lower the error (median final error, 250 vs 50 generations, for
/// each (interval, population size) pair).
pub fn c2(runs: Runs) -> ClaimResult {
    let (id, claim, family) = (
        "C2",
        "more generations lower the error",
        "reduced and enlarged [20, 80] mm",
    );
    let rule = "holds if the median final error at 250 generations is below that at 50 generations for all four (interval, population size) pairs".to_string();
    let pairs = [
        ("reduced-10x50", "reduced-10x250"),
        ("reduced-20x50", "reduced-20x250"),
        ("enlarged-10x50", "enlarged-10x250"),
        ("enlarged-20x50", "enlarged-20x250"),
    ];
    let names: Vec<&str> = pairs.iter().flat_map(|(a, b)| [*a, *b]).collect();
    if let Some(m) = missing(id, claim, family, rule.clone(), &names, runs) {
        return m;
    }
    let mut statistics = Vec::new();
    let mut words = Vec::new();
    let mut drops = 0;
    for (short, long) in pairs {
        let m50 = median(&final_errors(runs.get(short).unwrap_or(&[])));
        let m250 = median(&final_errors(runs.get(long).unwrap_or(&[])));
        let factor = m250 / m50;
        if m250 < m50 {
            drops += 1;
        }
        let pair = short.trim_end_matches("x50");
        statistics.push(stat(format!("median_error_m {short}"), m50));
        statistics.push(stat(format!("median_error_m {long}"), m250));
        statistics.push(stat(format!("factor_250_over_50 {pair}"), factor));
        words.push(format!(
            "{pair}: {} -> {} m (x {})",
            sci(m50),
            sci(m250),
            if factor.is_finite() {
                format!("{factor:.3}")
            } else {
                "n/a".into()
            }
        ));
    }
    statistics.push(stat("pairs_with_lower_median", drops as f64));
    let verdict = if drops == pairs.len() {
        Verdict::Holds
    } else if drops > 0 {
        Verdict::Partially
    } else {
        Verdict::DoesNotHold
    };
    ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family: family.into(),
        rule,
        verdict,
        summary: format!(
            "Median final error 50 -> 250 generations: {}; lower in {drops} of {} pairs",
            words.join("; "),
            pairs.len()
        ),
        statistics,
    }
}

/// The family label of an enlarged prefix ("enlarged" or "enlarged30").
pub fn family_label(prefix: &str) -> String {
    if prefix == "enlarged30" {
        "enlarged30 [30, 80] x [300, 400] mm variants".into()
    } else {
        format!("{prefix} [20, 80] x [300, 400] mm")
    }
}

/// C3: enlarged interval with 10 chromosomes fails (`prefix` = "enlarged" or "enlarged30").
pub fn c3(runs: Runs, prefix: &str) -> ClaimResult {
    let (id, claim, family) = (
        "C3",
        "enlarged interval with 10 chromosomes fails",
        family_label(prefix),
    );
    let short = format!("{prefix}-10x50");
    let long = format!("{prefix}-10x250");
    let rule = format!(
        "holds if the success fraction of {short} and {long} is < {C3_SUCCESS_MAX}; partially if only that of {short} is"
    );
    let names = [short.as_str(), long.as_str()];
    if let Some(m) = missing(id, claim, &family, rule.clone(), &names, runs) {
        return m;
    }
    let (fr, statistics, summary) = success_stats(&names, runs);
    let verdict = match (fr[0] < C3_SUCCESS_MAX, fr[1] < C3_SUCCESS_MAX) {
        (true, true) => Verdict::Holds,
        (true, false) => Verdict::Partially,
        _ => Verdict::DoesNotHold,
    };
    ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family,
        rule,
        verdict,
        summary,
        statistics,
    }
}

/// C4: enlarged with 20 chromosomes and 250 generations succeeds.
pub fn c4(runs: Runs, prefix: &str) -> ClaimResult {
    let (id, claim, family) = (
        "C4",
        "enlarged interval with 20 chromosomes and 250 generations succeeds",
        family_label(prefix),
    );
    let name = format!("{prefix}-20x250");
    let rule = format!("holds if the success fraction of {name} is >= {C4_SUCCESS_MIN}");
    let names = [name.as_str()];
    if let Some(m) = missing(id, claim, &family, rule.clone(), &names, runs) {
        return m;
    }
    let (fr, statistics, summary) = success_stats(&names, runs);
    let verdict = if fr[0] >= C4_SUCCESS_MIN {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family,
        rule,
        verdict,
        summary,
        statistics,
    }
}

/// C5: at 50 generations the population size does not matter on the enlarged interval.
pub fn c5(runs: Runs, prefix: &str) -> ClaimResult {
    let (id, claim, family) = (
        "C5",
        "at 50 generations the population size does not matter on the enlarged interval",
        family_label(prefix),
    );
    let a = format!("{prefix}-10x50");
    let b = format!("{prefix}-20x50");
    let rule = format!(
        "holds if a two-sided Mann-Whitney U test (normal approximation, tie and continuity corrections) of the final errors of {a} against {b} gives p >= {C5_ALPHA}"
    );
    let names = [a.as_str(), b.as_str()];
    if let Some(m) = missing(id, claim, &family, rule.clone(), &names, runs) {
        return m;
    }
    let ea = final_errors(runs.get(&a).unwrap_or(&[]));
    let eb = final_errors(runs.get(&b).unwrap_or(&[]));
    let test = mann_whitney(&ea, &eb);
    let (ma, mb) = (median(&ea), median(&eb));
    let ratio = mb / ma;
    let verdict = if test.p >= C5_ALPHA {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    ClaimResult {
        id: id.into(),
        claim: claim.into(),
        family,
        rule,
        verdict,
        summary: format!(
            "Median final error {} m ({a}) vs {} m ({b}), ratio 20/10 = {}; Mann-Whitney U = {}, z = {}, p = {} (n = {}, {}); success fractions {} and {}",
            sci(ma),
            sci(mb),
            if ratio.is_finite() { format!("{ratio:.3}") } else { "n/a".into() },
            test.u,
            f2(test.z),
            p_value(test.p),
            ea.len(),
            eb.len(),
            f2(success_fraction(runs.get(&a).unwrap_or(&[]))),
            f2(success_fraction(runs.get(&b).unwrap_or(&[])))
        ),
        statistics: vec![
            stat(format!("median_error_m {a}"), ma),
            stat(format!("median_error_m {b}"), mb),
            stat("median_ratio_20_over_10", ratio),
            stat("mann_whitney_u", test.u),
            stat("mann_whitney_z", test.z),
            stat("mann_whitney_p", test.p),
        ],
    }
}

/// Every claim: C1 and C2 once, C3-C5 for the [20, 80] mm scenarios and, if present,
/// for the [30, 80] mm variants (names starting with `enlarged30-`).
pub fn evaluate(runs: Runs) -> Vec<ClaimResult> {
    let mut out = vec![c1(runs), c2(runs)];
    let has_variants = runs
        .entries
        .iter()
        .any(|(n, _)| n.starts_with("enlarged30-"));
    for f in [c3, c4, c5] {
        out.push(f(runs, "enlarged"));
        if has_variants {
            out.push(f(runs, "enlarged30"));
        }
    }
    out
}

/// The thresholds behind the verdicts (printed in the report, stored in `claims.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    pub success_mm: f64,
    pub c1_success_min: f64,
    pub c3_success_max: f64,
    pub c4_success_min: f64,
    pub c5_alpha: f64,
    pub calibration_factor: f64,
    pub discordance_distance_factor: f64,
}

/// The thresholds in force.
pub const THRESHOLDS: Thresholds = Thresholds {
    success_mm: SUCCESS_MM,
    c1_success_min: C1_SUCCESS_MIN,
    c3_success_max: C3_SUCCESS_MAX,
    c4_success_min: C4_SUCCESS_MIN,
    c5_alpha: C5_ALPHA,
    calibration_factor: CALIBRATION_FACTOR,
    discordance_distance_factor: DISCORDANCE_DISTANCE_FACTOR,
};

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
}

/// Our errors at the paper's reported designs against the paper's errors (the check of
/// the rig's assumed speed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    pub rows: Vec<CalibrationRow>,
    /// Scenarios with both a paper error and a finite error of ours.
    pub n: usize,
    pub geometric_mean_ratio: f64,
    pub min_ratio: f64,
    pub max_ratio: f64,
    /// How many ratios lie within [1 / CALIBRATION_FACTOR, CALIBRATION_FACTOR].
    pub within_factor: usize,
    /// Spearman correlation of the paper's errors and ours at the paper's designs.
    pub spearman_paper_vs_ours: f64,
    /// Spearman correlation of the paper's errors and the designs' distance from the
    /// reference (a consistent error measure should give a strongly positive value).
    pub spearman_paper_vs_distance: f64,
    /// The same for our errors at the paper's designs.
    pub spearman_ours_vs_distance: f64,
    /// Pairs (a, b) where a's design is at least [`DISCORDANCE_DISTANCE_FACTOR`] times
    /// farther from the reference than b's, yet the paper reports a lower error for a.
    pub paper_discordant_pairs: Vec<[String; 2]>,
    /// The same pairs under our model (our errors at the paper's designs).
    pub our_discordant_pairs: Vec<[String; 2]>,
    /// Median of the ratios.
    pub median_ratio: f64,
    /// The scenario whose ratio lies farthest (in log) from the geometric mean.
    pub outlier: Option<String>,
}

/// A design at least this many times farther from the reference than another should
/// not have the lower error (the error-against-distance check of the paper's numbers).
pub const DISCORDANCE_DISTANCE_FACTOR: f64 = 4.0;

/// Pairs (a, b) with `dist[a] >= DISCORDANCE_DISTANCE_FACTOR * dist[b]` but
/// `err[a] < err[b]`.
fn discordant(names: &[&str], dist: &[f64], err: &[f64]) -> Vec<[String; 2]> {
    let mut out = Vec::new();
    for a in 0..names.len() {
        for b in 0..names.len() {
            if dist[a] >= DISCORDANCE_DISTANCE_FACTOR * dist[b] && err[a] < err[b] {
                out.push([names[a].to_string(), names[b].to_string()]);
            }
        }
    }
    out
}

/// The calibration check over the paper scenarios (`PAPER_SCENARIOS`) that have a
/// paper result; the [30, 80] mm variants repeat the same designs and are left out.
pub fn calibration(rep: &Reproduction) -> Calibration {
    let mut rows = Vec::new();
    for name in PAPER_SCENARIOS {
        let Some(s) = rep.scenarios.iter().find(|s| s.experiment.name == name) else {
            continue;
        };
        let (Some(p), Some(pc)) = (&s.experiment.paper, &s.paper_check) else {
            continue;
        };
        let r = s.experiment.reference_mm;
        rows.push(CalibrationRow {
            scenario: name.to_string(),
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
        });
    }
    let used: Vec<&CalibrationRow> = rows.iter().filter(|r| r.ratio.is_some()).collect();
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
        .filter(|r| **r <= CALIBRATION_FACTOR && **r >= 1.0 / CALIBRATION_FACTOR)
        .count();
    Calibration {
        n: used.len(),
        geometric_mean_ratio: gm,
        median_ratio: median(&ratios),
        outlier,
        paper_discordant_pairs: discordant(&names, &dist, &paper),
        our_discordant_pairs: discordant(&names, &dist, &ours),
        min_ratio: ratios.iter().copied().fold(f64::NAN, f64::min),
        max_ratio: ratios.iter().copied().fold(f64::NAN, f64::max),
        within_factor,
        spearman_paper_vs_ours: spearman(&paper, &ours),
        spearman_paper_vs_distance: spearman(&paper, &dist),
        spearman_ours_vs_distance: spearman(&ours, &dist),
        rows,
    }
}

/// The robustness runs of every scenario, by name.
pub fn runs_of(rep: &Reproduction) -> Vec<(String, Vec<SeedOutcome>)> {
    rep.scenarios
        .iter()
        .map(|s| (s.experiment.name.clone(), s.robustness.clone()))
        .collect()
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
}

impl ClaimsFile {
    pub fn new(rep: &Reproduction, claims: &[ClaimResult], calibration: &Calibration) -> Self {
        Self {
            flexcrank_version: env!("CARGO_PKG_VERSION").to_string(),
            budget: rep.budget,
            thresholds: THRESHOLDS,
            claims: claims.to_vec(),
            calibration: calibration.clone(),
            robustness: rep
                .scenarios
                .iter()
                .map(|s| RobustnessRow {
                    scenario: s.experiment.name.clone(),
                    summary: RobustnessSummary::new(&s.robustness),
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(seed: u64, error: f64, within: bool) -> SeedOutcome {
        SeedOutcome {
            seed,
            best_l1_mm: if within { 50.0 } else { 45.0 },
            best_l2_mm: if within { 350.0 } else { 367.7 },
            best_error_m: error,
            convergence_generation: 10,
            evaluations: 100,
            within_1mm: within,
        }
    }

    /// `n` runs, the first `ok` of them successful, errors `base * (1 + i / n)`.
    fn runs(n: usize, ok: usize, base: f64) -> Vec<SeedOutcome> {
        (0..n)
            .map(|i| outcome(i as u64, base * (1.0 + i as f64 / n as f64), i < ok))
            .collect()
    }

    fn entry(name: &str, r: Vec<SeedOutcome>) -> (String, Vec<SeedOutcome>) {
        (name.to_string(), r)
    }

    /// A data set where every claim holds.
    fn all_hold() -> Vec<(String, Vec<SeedOutcome>)> {
        vec![
            entry("reduced-10x50", runs(10, 10, 1e-4)),
            entry("reduced-10x250", runs(10, 10, 1e-5)),
            entry("reduced-20x50", runs(10, 9, 1e-4)),
            entry("reduced-20x250", runs(10, 10, 1e-5)),
            entry("enlarged-10x50", runs(10, 2, 1e-3)),
            entry("enlarged-10x250", runs(10, 4, 5e-4)),
            entry("enlarged-20x50", runs(10, 3, 1e-3)),
            entry("enlarged-20x250", runs(10, 10, 1e-5)),
        ]
    }

    fn replace(
        mut d: Vec<(String, Vec<SeedOutcome>)>,
        name: &str,
        r: Vec<SeedOutcome>,
    ) -> Vec<(String, Vec<SeedOutcome>)> {
        d.iter_mut().find(|(n, _)| n == name).unwrap().1 = r;
        d
    }

    #[test]
    fn mann_whitney_matches_hand_computation_with_ties() {
        // Pooled ranks: 1 -> 1, the three 2s -> 3, 3 -> 5, 5 -> 6, 6 -> 7, 7 -> 8, 8 -> 9.
        // R_a = 1 + 3 + 3 + 6 = 13, U_a = 13 - 4 * 5 / 2 = 3, mean 10,
        // var = 20 / 12 * (10 - 24 / 72) = 16.1111, z = (7 - 0.5) / 4.01386 = 1.61939,
        // p = erfc(z / sqrt 2) = 0.105364.
        let t = mann_whitney(&[1.0, 2.0, 2.0, 5.0], &[2.0, 3.0, 6.0, 7.0, 8.0]);
        assert_eq!(t.u, 3.0);
        assert!((t.z - 1.619_387).abs() < 1e-5, "z = {}", t.z);
        assert!((t.p - 0.105_364).abs() < 1e-5, "p = {}", t.p);
        // Symmetric in the samples (U becomes n1 n2 - U).
        let s = mann_whitney(&[2.0, 3.0, 6.0, 7.0, 8.0], &[1.0, 2.0, 2.0, 5.0]);
        assert_eq!(s.u, 17.0);
        assert!((s.p - t.p).abs() < 1e-12);
    }

    #[test]
    fn mann_whitney_without_ties_and_degenerate_cases() {
        // Complete separation: U = 0, var = 9 / 12 * 7 = 5.25, z = 4 / 2.29129 = 1.74574,
        // p = 0.080856.
        let t = mann_whitney(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
        assert_eq!(t.u, 0.0);
        assert!((t.p - 0.080_856).abs() < 1e-5, "p = {}", t.p);
        assert_eq!(mann_whitney(&[1.0, 1.0], &[1.0, 1.0]).p, 1.0);
        assert!(mann_whitney(&[], &[1.0]).p.is_nan());
    }

    #[test]
    fn erfc_is_accurate() {
        for (x, want) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (2.0, 0.004_677_734_981_047_266),
            (-1.0, 1.842_700_792_949_715),
        ] {
            assert!((erfc(x) - want).abs() <= 2e-7 * want, "erfc({x})");
        }
    }

    #[test]
    fn spearman_and_geometric_mean() {
        assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // Ties: ranks x = (1, 2.5, 2.5, 4), y = (1, 2, 3, 4): rho = 4.5 / sqrt(4.5 * 5).
        let rho = spearman(&[1.0, 2.0, 2.0, 3.0], &[1.0, 2.0, 3.0, 4.0]);
        assert!((rho - 4.5 / (4.5f64 * 5.0).sqrt()).abs() < 1e-12);
        assert!(spearman(&[1.0], &[1.0]).is_nan());
        assert!(spearman(&[1.0, 1.0], &[1.0, 2.0]).is_nan());
        assert!((geometric_mean(&[0.5, 2.0]) - 1.0).abs() < 1e-12);
        assert!((geometric_mean(&[1.0, 4.0, 16.0]) - 4.0).abs() < 1e-12);
        assert!(geometric_mean(&[1.0, 0.0]).is_nan());
    }

    #[test]
    fn discordant_pairs_need_four_times_the_distance() {
        let names = ["near", "mid", "far"];
        let dist = [1.0, 1.5, 8.0];
        // "far" has the lowest error: discordant with "near" (8 >= 4 x 1) and "mid"
        // (8 >= 4 x 1.5); "mid" below "near" is not (1.5 < 4 x 1).
        let err = [3.0, 2.0, 1.0];
        let d = discordant(&names, &dist, &err);
        assert_eq!(
            d,
            vec![
                ["far".to_string(), "near".to_string()],
                ["far".to_string(), "mid".to_string()]
            ]
        );
        assert!(discordant(&names, &dist, &[1.0, 2.0, 3.0]).is_empty());
    }

    #[test]
    fn all_claims_hold_on_the_synthetic_set() {
        let d = all_hold();
        let r = Runs::new(&d);
        let v = evaluate(r);
        assert_eq!(v.len(), 5, "no variants -> one verdict per claim");
        for c in &v {
            assert_eq!(c.verdict, Verdict::Holds, "{}: {}", c.id, c.summary);
        }
    }

    #[test]
    fn c1_flips_below_the_threshold() {
        let d = replace(all_hold(), "reduced-20x50", runs(10, 8, 1e-4));
        assert_eq!(c1(Runs::new(&d)).verdict, Verdict::DoesNotHold);
        let d = replace(all_hold(), "reduced-20x50", runs(10, 9, 1e-4));
        assert_eq!(c1(Runs::new(&d)).verdict, Verdict::Holds, "0.9 is enough");
    }

    #[test]
    fn c2_needs_all_four_medians_to_drop() {
        let d = replace(all_hold(), "enlarged-20x250", runs(10, 10, 2e-3));
        let c = c2(Runs::new(&d));
        assert_eq!(c.verdict, Verdict::Partially, "{}", c.summary);
        let factor = c
            .statistics
            .iter()
            .find(|s| s.name == "factor_250_over_50 enlarged-20")
            .unwrap()
            .value;
        assert!((factor - 2.0).abs() < 1e-12);
        let mut d = all_hold();
        for name in [
            "reduced-10x250",
            "reduced-20x250",
            "enlarged-10x250",
            "enlarged-20x250",
        ] {
            d = replace(d, name, runs(10, 10, 1.0));
        }
        assert_eq!(c2(Runs::new(&d)).verdict, Verdict::DoesNotHold);
    }

    #[test]
    fn c3_holds_partially_or_not() {
        let r = all_hold();
        assert_eq!(c3(Runs::new(&r), "enlarged").verdict, Verdict::Holds);
        let d = replace(all_hold(), "enlarged-10x250", runs(10, 5, 5e-4));
        assert_eq!(c3(Runs::new(&d), "enlarged").verdict, Verdict::Partially);
        let d = replace(d, "enlarged-10x50", runs(10, 7, 1e-3));
        assert_eq!(c3(Runs::new(&d), "enlarged").verdict, Verdict::DoesNotHold);
    }

    #[test]
    fn c4_flips_below_the_threshold() {
        let d = replace(all_hold(), "enlarged-20x250", runs(10, 8, 1e-5));
        assert_eq!(c4(Runs::new(&d), "enlarged").verdict, Verdict::DoesNotHold);
    }

    #[test]
    fn c5_flips_when_the_samples_separate() {
        // 10 x 50 errors 1e-3 * (1 .. 1.9), 20 x 50 errors 1e-5 * (...): complete separation,
        // U = 100, z = (50 - 0.5) / sqrt(175) = 3.742, p = 1.8e-4.
        let d = replace(all_hold(), "enlarged-20x50", runs(10, 3, 1e-5));
        let c = c5(Runs::new(&d), "enlarged");
        assert_eq!(c.verdict, Verdict::DoesNotHold, "{}", c.summary);
        let p = c
            .statistics
            .iter()
            .find(|s| s.name == "mann_whitney_p")
            .unwrap()
            .value;
        assert!((p - erfc(49.5 / 175f64.sqrt() / std::f64::consts::SQRT_2)).abs() < 1e-12);
        let d = all_hold();
        let c = c5(Runs::new(&d), "enlarged");
        assert_eq!(c.verdict, Verdict::Holds, "identical samples: p = 1");
    }

    #[test]
    fn missing_scenarios_are_not_tested_and_variants_get_their_column() {
        let d: Vec<_> = all_hold()
            .into_iter()
            .filter(|(n, _)| n != "reduced-20x50")
            .collect();
        assert_eq!(c1(Runs::new(&d)).verdict, Verdict::NotTested);
        assert_eq!(c2(Runs::new(&d)).verdict, Verdict::NotTested);
        let mut d = all_hold();
        d.push(entry("enlarged30-10x50", runs(10, 10, 1e-4)));
        let v = evaluate(Runs::new(&d));
        assert_eq!(v.len(), 8);
        let c3v: Vec<_> = v.iter().filter(|c| c.id == "C3").collect();
        assert_eq!(c3v.len(), 2);
        assert_eq!(
            c3v[1].verdict,
            Verdict::NotTested,
            "enlarged30-10x250 missing"
        );
        assert!(c3v[1].family.starts_with("enlarged30"));
    }
}
