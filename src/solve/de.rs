//! `de`: differential evolution DE/rand/1/bin (Storn and Price, J. Global Optim. 11,
//! 1997).
//!
//! Settings: F = 0.5 and CR = 0.9 (Storn and Price 1997, sec. 4: "F = 0.5 is usually a
//! good initial choice", CR = 0.9 for variables that are not separable, as l1 and l2
//! are), NP = max(N, 10 n) (ibid.: "NP between 5 D and 10 D"), the experiment's N
//! chromosomes first, padded with uniform points. A trial component that leaves the box
//! is put midway between the base vector and the violated bound (the "bounce-back" of
//! Price, Storn and Lampinen, *Differential Evolution*, Springer 2005, sec. 4.3.2).
//! Generations are synchronous: one batch of NP trials, simulated in parallel.

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::population::{collapsed, fresh, initial, Stagnation};
use super::unit::ranked;
use super::{Setup, Solver, Told};

/// Differential weight F (Storn and Price 1997).
pub(crate) const F: f64 = 0.5;
/// Crossover rate CR (Storn and Price 1997).
pub(crate) const CR: f64 = 0.9;
/// Population per design variable (Storn and Price 1997: NP = 10 D).
pub(crate) const NP_PER_DIM: usize = 10;

/// DE/rand/1/bin.
pub struct De {
    bounds: Vec<Bound>,
    streams: Streams,
    members: Vec<Vec<f64>>,
    costs: Vec<f64>,
    trials: Vec<Vec<f64>>,
    generation: usize,
    restarts: usize,
    stagnation: Stagnation,
}

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    let streams = Streams::new(setup.seed);
    let np = setup
        .initial
        .len()
        .max(NP_PER_DIM * setup.bounds.len())
        .max(4);
    let trials = initial(&setup.initial, np, &setup.bounds, &streams);
    Box::new(De {
        bounds: setup.bounds.clone(),
        streams,
        members: Vec::new(),
        costs: Vec::new(),
        trials,
        generation: 0,
        restarts: 0,
        stagnation: Stagnation::new(setup.bounds.len(), np),
    })
}

impl Solver for De {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if !self.members.is_empty() {
            self.generation += 1;
            self.trials = (0..self.members.len()).map(|i| self.trial(i)).collect();
        }
        Some(self.trials.clone())
    }

    fn tell(&mut self, told: &Told<'_>) {
        let costs: Vec<f64> = told.results.iter().map(|r| r.cost).collect();
        if self.members.is_empty() {
            self.members = std::mem::take(&mut self.trials);
            self.costs = costs;
        } else {
            for (i, (trial, cost)) in self.trials.drain(..).zip(costs).enumerate() {
                if cost <= self.costs[i] {
                    self.members[i] = trial;
                    self.costs[i] = cost;
                }
            }
        }
        let best_index = ranked(&self.costs)[0];
        let stagnated = self.stagnation.stagnated(self.costs[best_index]);
        if stagnated || collapsed(&self.members, &self.bounds) {
            self.stagnation.reset();
            self.restarts += 1;
            let best = self.members[best_index].clone();
            let mut next = fresh(
                self.members.len() - 1,
                &self.bounds,
                &self.streams,
                self.restarts,
            );
            next.insert(0, best);
            self.members.clear();
            self.costs.clear();
            self.trials = next;
        }
    }
}

impl De {
    /// Trial vector of target `i`: base r1, difference r2 - r3, all distinct from `i`.
    fn trial(&self, i: usize) -> Vec<f64> {
        let np = self.members.len();
        let mut rng = self.streams.stream(Purpose::Method, self.generation, i);
        let mut pick = |taken: &[usize]| loop {
            let r = rng.index(0..np);
            if !taken.contains(&r) {
                break r;
            }
        };
        let r1 = pick(&[i]);
        let r2 = pick(&[i, r1]);
        let r3 = pick(&[i, r1, r2]);
        let n = self.bounds.len();
        let j_rand = rng.index(0..n);
        let (x, a, b, c) = (
            &self.members[i],
            &self.members[r1],
            &self.members[r2],
            &self.members[r3],
        );
        (0..n)
            .map(|j| {
                if !(rng.chance(CR) || j == j_rand) {
                    return x[j];
                }
                let v = a[j] + F * (b[j] - c[j]);
                let bound = self.bounds[j];
                if v < bound.lower {
                    0.5 * (a[j] + bound.lower)
                } else if v > bound.upper {
                    0.5 * (a[j] + bound.upper)
                } else {
                    v
                }
            })
            .collect()
    }
}
