//! Crossover operators (paper III.D, Fig. 3).
//!
//! The runner decides with probability `crossover_probability` whether a
//! pair is crossed; a [`Crossover`] only says how. New operators (BLX-alpha,
//! SBX, ...) are one more implementation of the trait; they must keep every
//! allele within its bound.

use crate::problem::Bound;

use super::options::CrossoverKind;
use crate::rng::GaRng;

/// A crossover operator producing two children from two parents.
pub trait Crossover: Sync {
    /// Children of parents `a` and `b` (same length as `bounds`, within it).
    fn cross(
        &self,
        a: &[f64],
        b: &[f64],
        bounds: &[Bound],
        rng: &mut GaRng,
    ) -> (Vec<f64>, Vec<f64>);
}

/// The crossover operator configured by `kind`.
pub(crate) fn build(kind: CrossoverKind) -> Box<dyn Crossover> {
    match kind {
        CrossoverKind::OnePoint => Box::new(OnePoint),
    }
}

/// One-point crossover: a cut `c` uniform in `1..dim`; child 1 is
/// `a[..c] ++ b[c..]`, child 2 is `b[..c] ++ a[c..]`. For `dim < 2` there is
/// no cut and the children are copies. Children only hold parent alleles,
/// so they stay within bounds.
#[derive(Debug, Clone, Copy, Default)]
pub struct OnePoint;

impl OnePoint {
    /// Children for a given cut (`1 <= cut < dim`).
    pub fn exchange(a: &[f64], b: &[f64], cut: usize) -> (Vec<f64>, Vec<f64>) {
        let c1 = a[..cut].iter().chain(&b[cut..]).copied().collect();
        let c2 = b[..cut].iter().chain(&a[cut..]).copied().collect();
        (c1, c2)
    }
}

impl Crossover for OnePoint {
    fn cross(
        &self,
        a: &[f64],
        b: &[f64],
        _bounds: &[Bound],
        rng: &mut GaRng,
    ) -> (Vec<f64>, Vec<f64>) {
        if a.len() < 2 {
            return (a.to_vec(), b.to_vec());
        }
        let cut = rng.index(1..a.len());
        Self::exchange(a, b, cut)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_alleles_swap_the_second() {
        let (c1, c2) = OnePoint::exchange(&[1.0, 2.0], &[3.0, 4.0], 1);
        assert_eq!(c1, vec![1.0, 4.0]);
        assert_eq!(c2, vec![3.0, 2.0]);
    }
}
