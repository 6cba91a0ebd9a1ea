//! `nelder-mead`: the downhill simplex of Nelder and Mead (Computer J. 7, 1965) with
//! the standard coefficients reflection 1, expansion 2, contraction 1/2, shrink 1/2
//! (Lagarias, Reeds, Wright and Wright, SIAM J. Optim. 9, 1998, eq. 2.1), in unit
//! coordinates, bounded by projecting every trial point onto the box.
//!
//! Restarts ([`super::restart`]): when the simplex is smaller than `MIN_DIAMETER` or
//! its costs agree to `REL_SPREAD`, the next start is taken: the experiment's initial
//! chromosomes in order of their error (all evaluated first, as one batch), then uniform
//! points. The
//! initial simplex is the start plus `STEP` along each axis (away from the nearer
//! bound), the usual axis-aligned simplex (e.g. MATLAB fminsearch uses 5 %).

use crate::problem::Bound;

use super::restart::{LocalRun, Restarting};
use super::unit::from_unit;
use super::{Evaluated, Setup, Solver};

/// Edge of the initial simplex, as a fraction of each bound's width.
pub(crate) const STEP: f64 = 0.1;
/// Restart below this simplex diameter (unit coordinates, max norm).
pub(crate) const MIN_DIAMETER: f64 = 1e-10;
/// Restart when (worst - best) <= REL_SPREAD * |best| over the simplex.
pub(crate) const REL_SPREAD: f64 = 1e-14;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Simplex,
    Reflect,
    Expand { fr: f64 },
    Outside { fr: f64 },
    Inside,
    Shrink,
}

/// One simplex run from a start (unit coordinates).
pub struct Simplex {
    bounds: Vec<Bound>,
    vertices: Vec<(Vec<f64>, f64)>,
    /// Vertex indices (or the trial) awaiting costs, in unit coordinates.
    pending: Vec<Vec<f64>>,
    slots: Vec<usize>,
    reflected: Vec<f64>,
    phase: Phase,
    /// A restart rule fired: the run has ended.
    ended: bool,
}

/// Bounded Nelder-Mead with restarts.
pub type NelderMead = Restarting<Simplex>;

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    Box::new(NelderMead::new(setup))
}

impl LocalRun for Simplex {
    /// The simplex around `u0`; its unknown vertices are asked for.
    fn begin(bounds: &[Bound], u0: Vec<f64>, known: Option<Evaluated>) -> Option<Self> {
        let n = u0.len();
        let mut vertices = vec![(u0.clone(), f64::NAN)];
        for i in 0..n {
            let mut v = u0.clone();
            v[i] = if u0[i] + STEP <= 1.0 {
                u0[i] + STEP
            } else {
                u0[i] - STEP
            };
            vertices.push((v, f64::NAN));
        }
        let first = match known {
            Some(e) => {
                vertices[0].1 = e.cost;
                1
            }
            None => 0,
        };
        let slots: Vec<usize> = (first..=n).collect();
        let pending = slots.iter().map(|&i| vertices[i].0.clone()).collect();
        Some(Self {
            bounds: bounds.to_vec(),
            vertices,
            pending,
            slots,
            reflected: Vec::new(),
            phase: Phase::Simplex,
            ended: false,
        })
    }

    fn ask(&self) -> Vec<Vec<f64>> {
        self.pending
            .iter()
            .map(|u| from_unit(u, &self.bounds))
            .collect()
    }

    fn tell(&mut self, results: &[Evaluated]) -> bool {
        let f: Vec<f64> = results.iter().map(|r| r.cost).collect();
        match self.phase {
            Phase::Simplex | Phase::Shrink => {
                for (&slot, &c) in self.slots.iter().zip(&f) {
                    self.vertices[slot].1 = c;
                }
                self.iterate();
            }
            Phase::Reflect => self.after_reflection(f[0]),
            Phase::Expand { fr } => {
                if f[0] < fr {
                    self.replace_worst(self.pending[0].clone(), f[0]);
                } else {
                    self.replace_worst(self.reflected.clone(), fr);
                }
            }
            Phase::Outside { fr } => {
                if f[0] <= fr {
                    self.replace_worst(self.pending[0].clone(), f[0]);
                } else {
                    self.shrink();
                }
            }
            Phase::Inside => {
                let worst = self.vertices.last().expect("simplex").1;
                if f[0] < worst {
                    self.replace_worst(self.pending[0].clone(), f[0]);
                } else {
                    self.shrink();
                }
            }
        }
        !self.ended
    }
}

impl Simplex {
    /// Sort, test the restart rules, then reflect the worst vertex.
    fn iterate(&mut self) {
        self.vertices.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (self.vertices[0].1, self.vertices.last().expect("simplex").1);
        let b0 = self.vertices[0].0.clone();
        let diameter = self
            .vertices
            .iter()
            .flat_map(|(v, _)| v.iter().zip(&b0).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        if diameter < MIN_DIAMETER || worst - best <= REL_SPREAD * best.abs() {
            self.ended = true;
            return;
        }
        let xr = self.towards(1.0);
        self.reflected = xr.clone();
        self.pending = vec![xr];
        self.phase = Phase::Reflect;
    }

    /// c + t (c - x_worst), projected onto [0, 1]^n (t = 1 reflects, 2 expands,
    /// 1/2 contracts outside, -1/2 inside).
    fn towards(&self, t: f64) -> Vec<f64> {
        let n = self.vertices.len() - 1;
        let worst = &self.vertices[n].0;
        (0..worst.len())
            .map(|j| {
                let c = self.vertices[..n].iter().map(|(v, _)| v[j]).sum::<f64>() / n as f64;
                (c + t * (c - worst[j])).clamp(0.0, 1.0)
            })
            .collect()
    }

    fn after_reflection(&mut self, fr: f64) {
        let n = self.vertices.len() - 1;
        let (best, second_worst, worst) = (
            self.vertices[0].1,
            self.vertices[n - 1].1,
            self.vertices[n].1,
        );
        if fr < best {
            self.pending = vec![self.towards(2.0)];
            self.phase = Phase::Expand { fr };
        } else if fr < second_worst {
            self.replace_worst(self.reflected.clone(), fr);
        } else if fr < worst {
            self.pending = vec![self.towards(0.5)];
            self.phase = Phase::Outside { fr };
        } else {
            self.pending = vec![self.towards(-0.5)];
            self.phase = Phase::Inside;
        }
    }

    fn replace_worst(&mut self, x: Vec<f64>, f: f64) {
        *self.vertices.last_mut().expect("simplex") = (x, f);
        self.iterate();
    }

    /// v_i <- v_0 + (v_i - v_0) / 2 for every vertex but the best.
    fn shrink(&mut self) {
        let b0 = self.vertices[0].0.clone();
        for (v, f) in &mut self.vertices[1..] {
            for (a, b) in v.iter_mut().zip(&b0) {
                *a = b + 0.5 * (*a - b);
            }
            *f = f64::NAN;
        }
        self.slots = (1..self.vertices.len()).collect();
        self.pending = self
            .slots
            .iter()
            .map(|&i| self.vertices[i].0.clone())
            .collect();
        self.phase = Phase::Shrink;
    }
}
