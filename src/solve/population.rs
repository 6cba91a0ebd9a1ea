//! The shared start of the population methods: the experiment's initial population,
//! padded with uniform points (stream `Restart`, restart 0) up to the method's size,
//! and the restart rule when a population has collapsed.

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::unit::{spread, to_unit, uniform};

/// Spread (largest coordinate range in unit coordinates) below which a population
/// counts as collapsed and is restarted.
pub(crate) const COLLAPSED: f64 = 1e-10;

/// Relative improvement of the population's best below which a generation counts as
/// stagnant (the TolFun of Hansen's CMA-ES tutorial, App. B.3, made relative).
pub(crate) const STAGNANT: f64 = 1e-12;

/// Restart rule on stagnation: the best cost has improved by less than `STAGNANT`
/// (relative) over the last 10 + ceil(30 n / size) generations (the history length of
/// the tutorial's TolFun).
#[derive(Debug, Clone)]
pub struct Stagnation {
    window: usize,
    history: Vec<f64>,
}

impl Stagnation {
    pub fn new(dim: usize, size: usize) -> Self {
        Self::with_window(10 + (30 * dim).div_ceil(size.max(1)))
    }

    /// A rule over `window` generations.
    pub fn with_window(window: usize) -> Self {
        Self {
            window,
            history: Vec::new(),
        }
    }

    /// Record a generation's best; true when the run has stagnated.
    pub fn stagnated(&mut self, best: f64) -> bool {
        self.history.push(best);
        let h = &self.history;
        if h.len() <= self.window {
            return false;
        }
        let old = h[h.len() - 1 - self.window];
        old - best <= STAGNANT * best.abs()
    }

    /// Forget the history (after a restart).
    pub fn reset(&mut self) {
        self.history.clear();
    }
}

/// The first `size` members: the initial population in order, then uniform points.
/// If the initial population is larger than `size`, all of it is kept.
pub(crate) fn initial(
    setup_initial: &[Vec<f64>],
    size: usize,
    bounds: &[Bound],
    streams: &Streams,
) -> Vec<Vec<f64>> {
    let mut members: Vec<Vec<f64>> = setup_initial.to_vec();
    let mut i = 0;
    while members.len() < size {
        let mut rng = streams.stream(Purpose::Restart, 0, i);
        members.push(uniform(bounds, &mut rng));
        i += 1;
    }
    members
}

/// A fresh uniform population for restart number `restart` (>= 1).
pub(crate) fn fresh(
    size: usize,
    bounds: &[Bound],
    streams: &Streams,
    restart: usize,
) -> Vec<Vec<f64>> {
    (0..size)
        .map(|i| {
            let mut rng = streams.stream(Purpose::Restart, restart, i);
            uniform(bounds, &mut rng)
        })
        .collect()
}

/// Whether `members` have collapsed onto (nearly) one point.
pub(crate) fn collapsed(members: &[Vec<f64>], bounds: &[Bound]) -> bool {
    let unit: Vec<Vec<f64>> = members.iter().map(|x| to_unit(x, bounds)).collect();
    spread(&unit) < COLLAPSED
}
