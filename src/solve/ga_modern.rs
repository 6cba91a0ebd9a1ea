//! `ga-modern`: a real-coded GA as Deb's NSGA-II reduced to one objective (Deb, Pratap,
//! Agarwal and Meyarivan, IEEE TEC 6(2), 2002): binary tournament selection, simulated
//! binary crossover (SBX; Deb and Agrawal, Complex Systems 9, 1995) and polynomial
//! mutation (Deb and Goyal, 1996), both in the bounded form of Deb's NSGA-II code, and
//! elitist (mu + lambda) survival of the best N of parents and children.
//!
//! Settings (Deb's usual ones, NSGA-II paper sec. VI): crossover probability 0.9,
//! eta_c = 20, mutation probability 1/n per variable, eta_m = 20. Population: the
//! experiment's initial population (its size N, at least 4, padded with uniform points).

use crate::problem::Bound;
use crate::rng::{GaRng, Purpose, Streams};

use super::population::{collapsed, fresh, initial, Stagnation};
use super::unit::ranked;
use super::{Setup, Solver, Told};

/// Crossover probability (Deb et al. 2002, sec. VI).
pub(crate) const CROSSOVER_PROBABILITY: f64 = 0.9;
/// SBX distribution index eta_c (Deb et al. 2002, sec. VI).
pub(crate) const ETA_C: f64 = 20.0;
/// Polynomial-mutation distribution index eta_m (Deb et al. 2002, sec. VI).
pub(crate) const ETA_M: f64 = 20.0;
/// Smallest population (two tournaments need distinct competitors).
pub(crate) const MIN_SIZE: usize = 4;

/// The real-coded GA.
pub struct ModernGa {
    bounds: Vec<Bound>,
    streams: Streams,
    size: usize,
    parents: Vec<Vec<f64>>,
    costs: Vec<f64>,
    /// Designs of the last ask (the first is the initial population).
    asked: Vec<Vec<f64>>,
    generation: usize,
    restarts: usize,
    stagnation: Stagnation,
}

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    let streams = Streams::new(setup.seed);
    let size = setup.initial.len().max(MIN_SIZE);
    let asked = initial(&setup.initial, size, &setup.bounds, &streams);
    let stagnation = Stagnation::new(setup.bounds.len(), asked.len());
    Box::new(ModernGa {
        stagnation,
        bounds: setup.bounds.clone(),
        streams,
        size: asked.len(),
        parents: Vec::new(),
        costs: Vec::new(),
        asked,
        generation: 0,
        restarts: 0,
    })
}

impl Solver for ModernGa {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if !self.parents.is_empty() {
            self.generation += 1;
            self.asked = self.offspring();
        }
        Some(self.asked.clone())
    }

    fn tell(&mut self, told: &Told<'_>) {
        let mut pool = std::mem::take(&mut self.parents);
        let mut costs = std::mem::take(&mut self.costs);
        pool.append(&mut self.asked);
        costs.extend(told.results.iter().map(|r| r.cost));
        let keep: Vec<usize> = ranked(&costs).into_iter().take(self.size).collect();
        self.parents = keep.iter().map(|&i| pool[i].clone()).collect();
        self.costs = keep.iter().map(|&i| costs[i]).collect();
        let stagnated = self.stagnation.stagnated(self.costs[0]);
        if stagnated || collapsed(&self.parents, &self.bounds) {
            self.stagnation.reset();
            // Restart: keep the best, draw the rest anew.
            self.restarts += 1;
            let mut next = fresh(self.size - 1, &self.bounds, &self.streams, self.restarts);
            next.insert(0, self.parents[0].clone());
            self.parents.clear();
            self.costs.clear();
            self.asked = next;
        }
    }
}

impl ModernGa {
    fn offspring(&self) -> Vec<Vec<f64>> {
        let mut children = Vec::with_capacity(self.size);
        let mut pair = 0;
        while children.len() < self.size {
            let mut rng = self.streams.stream(Purpose::Method, self.generation, pair);
            let a = self.tournament(&mut rng);
            let b = self.tournament(&mut rng);
            let (mut c1, mut c2) = (self.parents[a].clone(), self.parents[b].clone());
            if rng.chance(CROSSOVER_PROBABILITY) {
                sbx(&mut c1, &mut c2, &self.bounds, &mut rng);
            }
            for mut child in [c1, c2] {
                if children.len() < self.size {
                    polynomial_mutation(&mut child, &self.bounds, &mut rng);
                    children.push(child);
                }
            }
            pair += 1;
        }
        children
    }

    /// Binary tournament: the better of two distinct members (lower index on ties).
    fn tournament(&self, rng: &mut GaRng) -> usize {
        let i = rng.index(0..self.size);
        let mut j = rng.index(0..self.size - 1);
        if j >= i {
            j += 1;
        }
        let (lo, hi) = (i.min(j), i.max(j));
        if self.costs[hi] < self.costs[lo] {
            hi
        } else {
            lo
        }
    }
}

/// The SBX spread factor beta_q for a uniform draw `u` and bound term `beta`.
fn beta_q(u: f64, beta: f64) -> f64 {
    let alpha = 2.0 - beta.powf(-(ETA_C + 1.0));
    let e = 1.0 / (ETA_C + 1.0);
    if u <= 1.0 / alpha {
        (u * alpha).powf(e)
    } else {
        (1.0 / (2.0 - u * alpha)).powf(e)
    }
}

/// Bounded SBX, each variable with probability 0.5 (Deb's NSGA-II code).
pub(crate) fn sbx(a: &mut [f64], b: &mut [f64], bounds: &[Bound], rng: &mut GaRng) {
    for (i, bound) in bounds.iter().enumerate() {
        if !rng.chance(0.5) || (a[i] - b[i]).abs() <= 1e-14 || bound.width() <= 0.0 {
            continue;
        }
        let (y1, y2) = (a[i].min(b[i]), a[i].max(b[i]));
        let u = rng.unit();
        let d = y2 - y1;
        let c1 = 0.5 * ((y1 + y2) - beta_q(u, 1.0 + 2.0 * (y1 - bound.lower) / d) * d);
        let c2 = 0.5 * ((y1 + y2) + beta_q(u, 1.0 + 2.0 * (bound.upper - y2) / d) * d);
        let (c1, c2) = (
            c1.clamp(bound.lower, bound.upper),
            c2.clamp(bound.lower, bound.upper),
        );
        if rng.chance(0.5) {
            (a[i], b[i]) = (c2, c1);
        } else {
            (a[i], b[i]) = (c1, c2);
        }
    }
}

/// Bounded polynomial mutation, each variable with probability 1/n (Deb's NSGA-II code).
pub(crate) fn polynomial_mutation(x: &mut [f64], bounds: &[Bound], rng: &mut GaRng) {
    let pm = 1.0 / bounds.len() as f64;
    let power = 1.0 / (ETA_M + 1.0);
    for (v, b) in x.iter_mut().zip(bounds) {
        if !rng.chance(pm) || b.width() <= 0.0 {
            continue;
        }
        let (d1, d2) = ((*v - b.lower) / b.width(), (b.upper - *v) / b.width());
        let u = rng.unit();
        let dq = if u <= 0.5 {
            let val = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1).powf(ETA_M + 1.0);
            val.powf(power) - 1.0
        } else {
            let val = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2).powf(ETA_M + 1.0);
            1.0 - val.powf(power)
        };
        *v = (*v + dq * b.width()).clamp(b.lower, b.upper);
    }
}
