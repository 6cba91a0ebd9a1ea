//! `cma-es`: Hansen's CMA-ES, (mu/mu_w, lambda) with rank-one and rank-mu updates and
//! cumulative step-size adaptation, every constant as in N. Hansen, "The CMA Evolution
//! Strategy: A Tutorial" (arXiv:1604.00772, 2016), Table 1 and Fig. 6 (positive weights
//! only), with IPOP restarts (Auger and Hansen, CEC 2005: population doubled at each
//! restart, fresh uniform mean).
//!
//! The search runs in unit coordinates [0, 1]^n. Bounds: a sample outside the box is
//! redrawn (up to `RESAMPLES` times, then projected onto the box, its step y taken
//! from the projected point); resampling is among the best bound handlings for CMA-ES
//! in Biedrzycki, "Handling bound constraints in CMA-ES: an experimental study"
//! (Swarm Evol. Comput. 52, 2020). First mean: the best chromosome of the experiment's
//! initial population (evaluated first), sigma0 = 0.3 of the box (tutorial, sec. B.1:
//! "sigma0 = 0.3 (b - a)"). Stopping before a restart (tutorial, App. B.3): TolX
//! (sigma max(sqrt(C_ii), |p_c,i|) < 1e-12), TolFun (range of the recent best costs and
//! of the last generation below 1e-12 of the best), ConditionCov (> 1e14), NoEffectAxis.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::unit::{from_unit, ranked, to_unit, uniform};
use super::{Setup, Solver, Told};

/// Redraws of a sample outside the box before it is projected.
pub(crate) const RESAMPLES: usize = 30;
/// Initial step size in unit coordinates (tutorial, sec. B.1).
pub(crate) const SIGMA0: f64 = 0.3;
/// Largest population after IPOP doublings (keeps stream indices in range).
pub(crate) const MAX_LAMBDA: usize = 1 << 14;

/// The strategy parameters of one population size (tutorial, Table 1).
struct Params {
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c1: f64,
    c_mu: f64,
    chi_n: f64,
}

impl Params {
    fn new(n: usize, lambda: usize) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Self {
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c1,
            c_mu,
            chi_n,
        }
    }
}

/// The state of one CMA-ES run between restarts.
struct State {
    mean: DVector<f64>,
    sigma: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    generation: usize,
    recent_best: Vec<f64>,
}

impl State {
    fn new(mean: Vec<f64>) -> Self {
        let n = mean.len();
        Self {
            mean: DVector::from_vec(mean),
            sigma: SIGMA0,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            generation: 0,
            recent_best: Vec::new(),
        }
    }
}

/// CMA-ES with IPOP restarts.
pub struct CmaEs {
    bounds: Vec<Bound>,
    streams: Streams,
    params: Params,
    state: Option<State>,
    /// The initial population, asked once first.
    initial: Vec<Vec<f64>>,
    /// Unit-coordinate samples of the last ask.
    samples: Vec<DVector<f64>>,
    /// Generations over all restarts (stream counter).
    total_generations: usize,
    restarts: usize,
}

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    let n = setup.bounds.len();
    let lambda = 4 + (3.0 * (n as f64).ln()).floor() as usize;
    Box::new(CmaEs {
        bounds: setup.bounds.clone(),
        streams: Streams::new(setup.seed),
        params: Params::new(n, lambda),
        state: None,
        initial: setup.initial.clone(),
        samples: Vec::new(),
        total_generations: 0,
        restarts: 0,
    })
}

impl Solver for CmaEs {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if self.state.is_none() && !self.initial.is_empty() {
            return Some(self.initial.clone());
        }
        if self.state.is_none() {
            self.state = Some(State::new(self.random_mean()));
        }
        self.total_generations += 1;
        self.samples = (0..self.params.lambda).map(|k| self.sample(k)).collect();
        Some(
            self.samples
                .iter()
                .map(|u| from_unit(u.as_slice(), &self.bounds))
                .collect(),
        )
    }

    fn tell(&mut self, told: &Told<'_>) {
        let costs: Vec<f64> = told.results.iter().map(|r| r.cost).collect();
        if self.state.is_none() {
            let best = &self.initial[ranked(&costs)[0]];
            self.state = Some(State::new(to_unit(best, &self.bounds)));
            self.initial.clear();
            return;
        }
        let stop = self.update(&costs);
        if stop {
            self.restarts += 1;
            let lambda = (self.params.lambda * 2).min(MAX_LAMBDA);
            self.params = Params::new(self.bounds.len(), lambda);
            self.state = None;
        }
    }
}

impl CmaEs {
    fn random_mean(&self) -> Vec<f64> {
        let mut rng = self.streams.stream(Purpose::Restart, self.restarts, 0);
        to_unit(&uniform(&self.bounds, &mut rng), &self.bounds)
    }

    /// Sample k: m + sigma B D z, redrawn while outside [0, 1]^n.
    fn sample(&self, k: usize) -> DVector<f64> {
        let s = self.state.as_ref().expect("state");
        let n = self.bounds.len();
        let mut rng = self
            .streams
            .stream(Purpose::Method, self.total_generations, k);
        let mut x = DVector::zeros(n);
        for _ in 0..=RESAMPLES {
            let z = DVector::from_fn(n, |_, _| rng.gaussian());
            x = &s.mean + s.sigma * (&s.b * s.d.component_mul(&z));
            if x.iter().all(|v| (0.0..=1.0).contains(v)) {
                return x;
            }
        }
        x.apply(|v| *v = v.clamp(0.0, 1.0));
        x
    }

    /// One generation's update (tutorial, Fig. 6); true when a stopping rule fires.
    fn update(&mut self, costs: &[f64]) -> bool {
        let p = &self.params;
        let s = self.state.as_mut().expect("state");
        let n = s.mean.len();
        let order = ranked(costs);
        let ys: Vec<DVector<f64>> = order[..p.weights.len()]
            .iter()
            .map(|&i| (&self.samples[i] - &s.mean) / s.sigma)
            .collect();
        let y_w = ys
            .iter()
            .zip(&p.weights)
            .fold(DVector::zeros(n), |a, (y, w)| a + y * *w);
        s.mean += s.sigma * &y_w;
        let inv_sqrt_c = &s.b * DMatrix::from_diagonal(&s.d.map(|d| 1.0 / d)) * s.b.transpose();
        s.p_sigma = (1.0 - p.c_sigma) * &s.p_sigma
            + (p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff).sqrt() * (inv_sqrt_c * &y_w);
        s.generation += 1;
        let norm = s.p_sigma.norm();
        let h_sigma = norm / (1.0 - (1.0 - p.c_sigma).powi(2 * s.generation as i32)).sqrt()
            < (1.4 + 2.0 / (n as f64 + 1.0)) * p.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        s.p_c = (1.0 - p.c_c) * &s.p_c + h * (p.c_c * (2.0 - p.c_c) * p.mu_eff).sqrt() * &y_w;
        let delta = (1.0 - h) * p.c_c * (2.0 - p.c_c);
        let rank_mu = ys
            .iter()
            .zip(&p.weights)
            .fold(DMatrix::zeros(n, n), |a, (y, w)| a + y * y.transpose() * *w);
        s.c = (1.0 + p.c1 * delta - p.c1 - p.c_mu) * &s.c
            + p.c1 * &s.p_c * s.p_c.transpose()
            + p.c_mu * rank_mu;
        s.c = 0.5 * (&s.c + s.c.transpose());
        s.sigma *= ((p.c_sigma / p.d_sigma) * (norm / p.chi_n - 1.0)).exp();
        let eig = SymmetricEigen::new(s.c.clone());
        s.b = eig.eigenvectors;
        s.d = eig.eigenvalues.map(|e| e.max(1e-300).sqrt());
        s.mean.apply(|v| *v = v.clamp(0.0, 1.0));
        let best = costs[order[0]];
        let worst = costs[order[costs.len() - 1]];
        s.recent_best.push(best);
        let window = 10 + (30.0 * n as f64 / p.lambda as f64).ceil() as usize;
        stopping(s, best, worst, window)
    }
}

/// The restart rules of the tutorial's App. B.3.
fn stopping(s: &State, best: f64, worst: f64, window: usize) -> bool {
    let tol_x = (0..s.mean.len()).all(|i| s.sigma * s.c[(i, i)].sqrt().max(s.p_c[i].abs()) < 1e-12);
    let recent = &s.recent_best[s.recent_best.len().saturating_sub(window)..];
    let (lo, hi) = recent
        .iter()
        .fold((best, worst), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    let tol_fun = s.recent_best.len() >= window && hi - lo <= 1e-12 * lo.abs().max(1e-300);
    let dmax = s.d.max();
    let dmin = s.d.min();
    let condition = (dmax / dmin).powi(2) > 1e14;
    let axis = s.generation % s.mean.len();
    let step = 0.1 * s.sigma * s.d[axis] * s.b.column(axis);
    let no_effect = (&s.mean + step) == s.mean;
    tol_x || tol_fun || condition || no_effect || !s.sigma.is_finite()
}
