//! Small helpers shared by the methods: the map between the box and the unit cube
//! (methods with step sizes work in [0, 1]^n so that one step size fits every
//! variable), ranking, and uniform points.

use crate::problem::Bound;
use crate::rng::GaRng;

/// `x` in unit coordinates: (x - lower) / width (0 for a zero-width bound).
pub(crate) fn to_unit(x: &[f64], bounds: &[Bound]) -> Vec<f64> {
    x.iter()
        .zip(bounds)
        .map(|(&v, b)| {
            if b.width() > 0.0 {
                (v - b.lower) / b.width()
            } else {
                0.0
            }
        })
        .collect()
}

/// The design of unit coordinates `u`, inside the bounds also after rounding (each
/// `u_i` is first clamped to [0, 1]).
pub(crate) fn from_unit(u: &[f64], bounds: &[Bound]) -> Vec<f64> {
    u.iter()
        .zip(bounds)
        .map(|(&v, b)| (b.lower + v.clamp(0.0, 1.0) * b.width()).clamp(b.lower, b.upper))
        .collect()
}

/// Indices ordered by cost (lowest first), ties by index.
pub(crate) fn ranked(costs: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    order
}

/// A point drawn uniformly in the box.
pub(crate) fn uniform(bounds: &[Bound], rng: &mut GaRng) -> Vec<f64> {
    bounds
        .iter()
        .map(|b| rng.within(b.lower, b.upper))
        .collect()
}

/// Largest coordinate spread of `points` (unit coordinates), 0 for one point.
pub(crate) fn spread(points: &[Vec<f64>]) -> f64 {
    let n = points.first().map_or(0, Vec::len);
    (0..n)
        .map(|j| {
            let (lo, hi) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                    (a.0.min(p[j]), a.1.max(p[j]))
                });
            hi - lo
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_map_round_trips_inside_the_box() {
        let b = [Bound::new(0.045, 0.055), Bound::new(0.345, 0.355)];
        let x = [0.05, 0.355];
        let y = from_unit(&to_unit(&x, &b), &b);
        assert!((y[0] - x[0]).abs() < 1e-15 && y[1] <= 0.355);
        assert_eq!(from_unit(&[-3.0, 7.0], &b), vec![0.045, 0.355]);
    }
}
