//! `pso`: particle swarm optimisation with Clerc and Kennedy's constriction (IEEE TEC
//! 6(1), 2002, "type 1''" with phi = 4.1): v <- chi (v + c1 r1 (p - x) + c2 r2 (g - x)),
//! x <- x + v, global-best topology, synchronous updates (one batch per iteration).
//!
//! Settings: chi = 0.7298, c1 = c2 = 2.05 (Clerc and Kennedy 2002); swarm size
//! max(N, 10 + floor(2 sqrt n)) (Standard PSO 2007, Clerc), the experiment's N
//! chromosomes first; initial velocities (u - x) / 2 with u uniform in the box (SPSO
//! 2007); a particle leaving the box stops on the bound with that velocity component
//! set to zero (SPSO 2007 confinement); |v_j| at most the box width (Eberhart and Shi,
//! CEC 2000: Vmax = Xmax with constriction). When the swarm has collapsed onto its
//! best (spread below `COLLAPSED`), it restarts as a fresh uniform
//! swarm around the best particle kept.

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::population::{fresh, initial};
use super::unit::{ranked, uniform};
use super::{Setup, Solver, Told};

/// Constriction coefficient chi (Clerc and Kennedy 2002).
pub(crate) const CHI: f64 = 0.7298;
/// Cognitive and social acceleration c1 = c2 (Clerc and Kennedy 2002).
pub(crate) const C: f64 = 2.05;

/// The swarm.
pub struct Pso {
    bounds: Vec<Bound>,
    streams: Streams,
    x: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    best_x: Vec<Vec<f64>>,
    best_cost: Vec<f64>,
    iteration: usize,
    restarts: usize,
    fresh: bool,
}

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    let streams = Streams::new(setup.seed);
    let n = setup.bounds.len();
    let size = setup
        .initial
        .len()
        .max(10 + (2.0 * (n as f64).sqrt()).floor() as usize);
    let x = initial(&setup.initial, size, &setup.bounds, &streams);
    let mut pso = Pso {
        bounds: setup.bounds.clone(),
        streams,
        v: Vec::new(),
        x,
        best_x: Vec::new(),
        best_cost: Vec::new(),
        iteration: 0,
        restarts: 0,
        fresh: true,
    };
    pso.v = pso.initial_velocities();
    Box::new(pso)
}

impl Solver for Pso {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if !self.fresh {
            self.iteration += 1;
            self.step();
        }
        Some(self.x.clone())
    }

    fn tell(&mut self, told: &Told<'_>) {
        if self.fresh {
            self.best_x = self.x.clone();
            self.best_cost = told.results.iter().map(|r| r.cost).collect();
            self.fresh = false;
        } else {
            for (i, r) in told.results.iter().enumerate() {
                if r.cost < self.best_cost[i] {
                    self.best_cost[i] = r.cost;
                    self.best_x[i] = self.x[i].clone();
                }
            }
        }
        let best = ranked(&self.best_cost)[0];
        let mut all: Vec<Vec<f64>> = self.x.clone();
        all.push(self.best_x[best].clone());
        if swarm_collapsed(&all, &self.bounds) {
            self.restarts += 1;
            let keep = self.best_x[best].clone();
            self.x = fresh(self.x.len(), &self.bounds, &self.streams, self.restarts);
            self.x[0] = keep; // a cache hit: the restart keeps the best for free
            self.v = self.initial_velocities();
            self.fresh = true;
        }
    }
}

/// Spread (unit coordinates) of the swarm and its best below which the swarm counts as
/// collapsed: the particles then move by less than the cost can resolve near a
/// quadratic minimum (a relative cost change ~1e-16 needs a step ~1e-8).
pub(crate) const COLLAPSED: f64 = 1e-8;

fn swarm_collapsed(points: &[Vec<f64>], bounds: &[Bound]) -> bool {
    let unit: Vec<Vec<f64>> = points
        .iter()
        .map(|x| super::unit::to_unit(x, bounds))
        .collect();
    super::unit::spread(&unit) < COLLAPSED
}

impl Pso {
    /// v = (u - x) / 2, u uniform in the box (SPSO 2007); stream index offset by the
    /// swarm size so it never meets the padding draws.
    fn initial_velocities(&self) -> Vec<Vec<f64>> {
        let s = self.x.len();
        (0..s)
            .map(|i| {
                let mut rng = self.streams.stream(Purpose::Restart, self.restarts, s + i);
                let u = uniform(&self.bounds, &mut rng);
                u.iter()
                    .zip(&self.x[i])
                    .map(|(a, b)| 0.5 * (a - b))
                    .collect()
            })
            .collect()
    }

    fn step(&mut self) {
        let g = self.best_x[ranked(&self.best_cost)[0]].clone();
        for i in 0..self.x.len() {
            let mut rng = self.streams.stream(Purpose::Method, self.iteration, i);
            for (j, b) in self.bounds.iter().enumerate() {
                let (x, p) = (self.x[i][j], self.best_x[i][j]);
                let (r1, r2) = (rng.unit(), rng.unit());
                let v = CHI * (self.v[i][j] + C * r1 * (p - x) + C * r2 * (g[j] - x));
                let v = v.clamp(-b.width(), b.width());
                let next = x + v;
                if next < b.lower || next > b.upper {
                    self.x[i][j] = next.clamp(b.lower, b.upper);
                    self.v[i][j] = 0.0;
                } else {
                    self.x[i][j] = next;
                    self.v[i][j] = v;
                }
            }
        }
    }
}
