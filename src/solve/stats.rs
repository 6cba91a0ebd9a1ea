//! Benchmark statistics in the COCO/BBOB style (Hansen, Auger, Ros, Mersmann, Tusar and
//! Brockhoff, "COCO: a platform for comparing continuous optimizers in a black-box
//! setting", Optim. Methods Softw. 36, 2021): runtimes counted in simulations, targets
//! on the error, expected running time
//! ERT = (sum over runs of the evaluations spent until the target was reached, or the
//! whole run if it never was) / (number of runs that reached it)
//! (Auger and Hansen, CEC 2005), with a percentile bootstrap 95 % interval (Efron and
//! Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 13), and the empirical
//! runtime distribution over (run, target) pairs (ECDF). Every reduction is sequential
//! in run order; the bootstrap draws from seeded ChaCha streams.

use serde::{Deserialize, Serialize};

use crate::rng::{Purpose, Streams};

use super::TracePoint;

/// Bootstrap resamples (Efron and Tibshirani 1993 suggest >= 1000 for percentiles).
pub(crate) const BOOTSTRAP_SAMPLES: usize = 1000;
/// Seed of the bootstrap streams (fixed: the summary is a function of the runs only).
pub(crate) const BOOTSTRAP_SEED: u64 = 20_240_611;
/// Target errors per decade (COCO: 5 per decade, "1e2..1e-8, 51 targets").
pub(crate) const TARGETS_PER_DECADE: usize = 5;
/// Largest and smallest target error (m): 1e-3 to 1e-8 m.
pub(crate) const TARGET_RANGE_M: (i32, i32) = (-3, -8);

/// Whether two target errors are the same target (to 1e-9 relative: a target written
/// in a file against one of [`targets`], which are computed by powers of ten).
pub(crate) fn same_target(a: f64, b: f64) -> bool {
    (a / b - 1.0).abs() < 1e-9
}

/// The target errors (m), largest first: 10^(-3 - k / 5), k = 0..=25.
pub(crate) fn targets() -> Vec<f64> {
    let (hi, lo) = TARGET_RANGE_M;
    let steps = (hi - lo) as usize * TARGETS_PER_DECADE;
    (0..=steps)
        .map(|k| 10f64.powf(hi as f64 - k as f64 / TARGETS_PER_DECADE as f64))
        .collect()
}

/// One run as the statistics see it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    pub evaluations: u64,
    pub best_error: f64,
    pub success: bool,
    pub trace: Vec<TracePoint>,
}

impl RunRecord {
    /// Simulations after which the best-so-far first reached `target`, if it did.
    pub fn hitting(&self, target: f64) -> Option<u64> {
        self.trace
            .iter()
            .find(|p| p.best <= target)
            .map(|p| p.evaluations)
    }

    /// Best-so-far error after `evaluations` simulations (infinite before the first).
    pub fn best_after(&self, evaluations: u64) -> f64 {
        self.trace
            .iter()
            .take_while(|p| p.evaluations <= evaluations)
            .last()
            .map_or(f64::INFINITY, |p| p.best)
    }
}

/// Quantile `q` of `values` with linear interpolation (Hyndman and Fan 1996, type 7).
pub(crate) fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let h = (v.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    if v[lo] == v[hi] || h == lo as f64 {
        return v[lo];
    }
    if !v[hi].is_finite() {
        return v[hi];
    }
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// Per run: simulations spent on a target (until it was reached, else the whole run)
/// and whether it was reached.
fn spent(runs: &[RunRecord], target: f64) -> Vec<(u64, bool)> {
    runs.iter()
        .map(|r| match r.hitting(target) {
            Some(e) => (e, true),
            None => (r.evaluations, false),
        })
        .collect()
}

/// ERT over the runs with indices `sample` (infinite if none reached the target).
fn ert(spent: &[(u64, bool)], sample: impl Iterator<Item = usize>) -> f64 {
    let (mut total, mut reached) = (0u64, 0u64);
    for i in sample {
        total += spent[i].0;
        reached += spent[i].1 as u64;
    }
    if reached == 0 {
        f64::INFINITY
    } else {
        total as f64 / reached as f64
    }
}

/// ERT with its bootstrap 95 % interval and the fraction of runs that reached a target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetStat {
    pub target_m: f64,
    pub reached_fraction: f64,
    /// `None` if no run reached the target.
    pub ert_evaluations: Option<f64>,
    /// Percentile bootstrap interval; `None` where the resampled ERT is infinite.
    pub ert_ci95: [Option<f64>; 2],
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Target statistics; `stream` separates the bootstrap streams of different methods.
pub(crate) fn target_stats(runs: &[RunRecord], stream: usize) -> Vec<TargetStat> {
    let streams = Streams::new(BOOTSTRAP_SEED);
    let n = runs.len();
    targets()
        .into_iter()
        .enumerate()
        .map(|(k, target)| {
            let spent = spent(runs, target);
            let reached = spent.iter().filter(|s| s.1).count();
            if n == 0 {
                return TargetStat {
                    target_m: target,
                    reached_fraction: 0.0,
                    ert_evaluations: None,
                    ert_ci95: [None, None],
                };
            }
            let mut rng = streams.stream(Purpose::Method, stream, k);
            let mut boot: Vec<f64> = (0..BOOTSTRAP_SAMPLES)
                .map(|_| {
                    let sample: Vec<usize> = (0..n).map(|_| rng.index(0..n)).collect();
                    ert(&spent, sample.into_iter())
                })
                .collect();
            boot.sort_by(f64::total_cmp);
            let lo = boot[BOOTSTRAP_SAMPLES * 25 / 1000];
            let hi = boot[BOOTSTRAP_SAMPLES * 975 / 1000 - 1];
            TargetStat {
                target_m: target,
                reached_fraction: reached as f64 / n as f64,
                ert_evaluations: finite(ert(&spent, 0..n)),
                ert_ci95: [finite(lo), finite(hi)],
            }
        })
        .collect()
}

/// Median and quartiles of the best-so-far error at a fixed budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetStat {
    pub evaluations: u64,
    pub median_error_m: f64,
    pub q1_error_m: f64,
    pub q3_error_m: f64,
}

/// Fixed-budget statistics at 1, 2, 5, 10, 20, ... simulations and at `budget`.
pub(crate) fn budget_stats(runs: &[RunRecord], budget: u64) -> Vec<BudgetStat> {
    let mut grid = Vec::new();
    let mut decade = 1u64;
    'outer: loop {
        for m in [1, 2, 5] {
            if m * decade >= budget {
                break 'outer;
            }
            grid.push(m * decade);
        }
        decade *= 10;
    }
    grid.push(budget);
    grid.into_iter()
        .map(|e| {
            let best: Vec<f64> = runs.iter().map(|r| r.best_after(e)).collect();
            BudgetStat {
                evaluations: e,
                median_error_m: quantile(&best, 0.5),
                q1_error_m: quantile(&best, 0.25),
                q3_error_m: quantile(&best, 0.75),
            }
        })
        .collect()
}

/// Fraction of (run, target) pairs reached within `evaluations` simulations.
pub(crate) fn ecdf(runs: &[RunRecord], evaluations: u64) -> f64 {
    let targets = targets();
    let hits = runs
        .iter()
        .map(|r| {
            targets
                .iter()
                .filter(|&&t| r.hitting(t).is_some_and(|e| e <= evaluations))
                .count()
        })
        .sum::<usize>();
    hits as f64 / (runs.len() * targets.len()).max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(evaluations: u64, trace: &[(u64, f64)]) -> RunRecord {
        RunRecord {
            evaluations,
            best_error: trace.last().unwrap().1,
            success: false,
            trace: trace
                .iter()
                .map(|&(evaluations, best)| TracePoint { evaluations, best })
                .collect(),
        }
    }

    #[test]
    fn ert_counts_unsuccessful_runs_whole() {
        let runs = [run(100, &[(1, 1e-2), (40, 1e-4)]), run(100, &[(1, 1e-2)])];
        // target 1e-3: (40 + 100) / 1
        assert_eq!(ert(&spent(&runs, 1e-3), 0..2), 140.0);
        assert_eq!(ert(&spent(&runs, 1e-2), 0..2), 1.0);
        assert!(ert(&spent(&runs, 1e-9), 0..2).is_infinite());
        assert!(target_stats(&[], 0)
            .iter()
            .all(|t| t.ert_evaluations.is_none()));
    }

    #[test]
    fn targets_are_log_spaced_from_1e3_to_1e8() {
        let t = targets();
        assert_eq!(t.len(), 26);
        assert_eq!(t[0], 1e-3);
        assert!((t[25] / 1e-8 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn quantile_interpolates() {
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), 2.5);
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.25), 1.5);
    }
}
