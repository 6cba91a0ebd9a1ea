//! Cost-to-fitness transforms for the roulette wheel (paper III.C).
//!
//! The paper minimises an RMS error (eq. 6-7) but selects with a "casino
//! wheel" that needs a non-negative fitness where higher is better. The
//! transforms are described on [`FitnessTransform`]. All reductions are
//! sequential, in chromosome order.

use super::options::FitnessTransform;

/// Fitness of each cost (all costs finite). Every value is finite and
/// `>= 0`, and at least one is `> 0`.
pub fn fitness(transform: FitnessTransform, costs: &[f64]) -> Vec<f64> {
    match transform {
        FitnessTransform::Inverse { epsilon } => inverse(costs, epsilon),
        FitnessTransform::Linear => linear(costs),
        FitnessTransform::Rank => rank(costs),
    }
}

fn min_max(costs: &[f64]) -> (f64, f64) {
    costs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &c| {
            (lo.min(c), hi.max(c))
        })
}

fn inverse(costs: &[f64], epsilon: f64) -> Vec<f64> {
    let (best, _) = min_max(costs);
    let shift = best.min(0.0);
    costs.iter().map(|&c| 1.0 / (c - shift + epsilon)).collect()
}

fn linear(costs: &[f64]) -> Vec<f64> {
    let (best, worst) = min_max(costs);
    let span = worst - best;
    if !(span > 0.0 && span.is_finite()) {
        return vec![1.0; costs.len()];
    }
    let tiny = 1e-9 * span;
    costs.iter().map(|&c| (worst - c) + tiny).collect()
}

fn rank(costs: &[f64]) -> Vec<f64> {
    let n = costs.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    let mut out = vec![0.0; n];
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && costs[order[end]] == costs[order[start]] {
            end += 1;
        }
        // Positions start..end (0 = best) get ranks n - position; average them.
        let mean_rank = (2 * n - start - end + 1) as f64 / 2.0;
        for &i in &order[start..end] {
            out[i] = mean_rank;
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_is_one_over_error() {
        let f = fitness(FitnessTransform::Inverse { epsilon: 1e-12 }, &[1.0, 0.5]);
        assert!((f[0] - 1.0).abs() < 1e-9 && (f[1] - 2.0).abs() < 1e-9);
    }

    #[test]
    fn inverse_shifts_negative_costs() {
        let f = fitness(FitnessTransform::Inverse { epsilon: 1.0 }, &[-1.0, 0.0]);
        assert_eq!(f, vec![1.0, 0.5]);
    }

    #[test]
    fn linear_is_max_minus() {
        let f = fitness(FitnessTransform::Linear, &[1.0, 3.0, 2.0]);
        assert!((f[0] - 2.0).abs() < 1e-6 && f[1] > 0.0 && f[1] < 1e-6);
        assert!((f[2] - 1.0).abs() < 1e-6);
        assert_eq!(
            fitness(FitnessTransform::Linear, &[2.0, 2.0]),
            vec![1.0, 1.0]
        );
    }

    #[test]
    fn rank_averages_ties() {
        let f = fitness(FitnessTransform::Rank, &[0.3, 0.1, 0.3, 0.2]);
        assert_eq!(f, vec![1.5, 4.0, 1.5, 3.0]);
    }
}
