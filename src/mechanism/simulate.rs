//! Simulation front: builds the fixed-size model for a rig, integrates it and samples the
//! outputs (coordinates, w_mid, multipliers, constraint residuals).
//!
//! The model sizes are compile-time constants (fixed-size nalgebra types); this module
//! maps the rig's runtime mode count onto them.

use super::augmented::{Augmented, Index1};
use super::nonlinear::{Frame, SecondOrder};
use super::reduced::{Driven, Grid, Reduced, Tabulated};
use super::Mechanism;
use crate::integrate::{
    dopri5, join, numerov, rk4, split, IntegrateError, Linear, OdeSystem, Stats,
};
#[cfg(target_arch = "x86_64")]
use crate::lanes::F64x4;
use crate::lanes::Real;
use crate::rig::{fmt_num, Formulation, InitialKind, IntegratorKind, Rig, RigError, Simulation};
use nalgebra::SVector;
use thiserror::Error;

macro_rules! by_size {
    ($n:expr, $f:ident ($arg:expr); $($k:literal => $s:literal $(, $d:literal, $s2:literal)?);+ $(;)?) => {
        match $n {
            $($k => $f::<$k, $s $(, $d, $s2)?>($arg),)+
            other => unreachable!("size {other} is excluded by Rig::validate"),
        }
    };
}

/// Why a simulation produced no result. Every message names its cause once (no
/// repeated source text) and, where one exists, the rig field to change.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum SimError {
    /// The integrator failed (non-finite state, step underflow, too many steps).
    #[error("integration failed: {e}: {hint}", e = .0, hint = integrate_hint(.0))]
    Integrate(IntegrateError),
    /// The rig cannot be simulated as set (stability limit, memory or time estimate).
    #[error("{0}")]
    Rejected(RigError),
    /// An output (coordinate, rate, multiplier, w_mid) is not finite.
    #[error("the simulation blew up: {what} is not finite at t = {}", fmt_num(*t))]
    NonFinite { what: String, t: f64 },
    /// The midpoint deflection exceeds the rod length: the small-deflection model no
    /// longer describes the motion (the rod buckles, or the settings are unstable).
    #[error("the simulation blew up: |w_mid| = {} m exceeds rod.length = {} m at t = {} (the small-deflection model is invalid: the rod buckles or the step is unstable)", fmt_num(*w), fmt_num(*l2), fmt_num(*t))]
    Deflection { w: f64, l2: f64, t: f64 },
    /// A constraint residual exceeds its tolerance.
    #[error("{what} = {} exceeds its tolerance {} ({hint})", fmt_num(*value), fmt_num(*tolerance))]
    Residual {
        what: &'static str,
        value: f64,
        tolerance: f64,
        hint: &'static str,
    },
}

/// What an integrator failure says of the rig, and the fields to change (the
/// integrator knows nothing of mechanisms).
pub(crate) fn integrate_hint(e: &IntegrateError) -> &'static str {
    match e {
        IntegrateError::NonFinite { .. } => "the motion diverged (the drive, drive.omega, loads the links beyond what the model can follow, or a fixed step is too coarse for the motion: simulation.substeps, simulation.integrator)",
        IntegrateError::StepUnderflow { .. } => "the motion is too stiff for the step control (simulation.rtol, simulation.atol, drive.omega)",
        IntegrateError::TooManySteps { .. } => "the run needs more steps than the integrator may take (simulation.t_end, simulation.rtol, simulation.integrator)",
        IntegrateError::BadOutputTimes => "the sample times are not ascending (simulation.t_end, simulation.samples)",
    }
}

impl From<IntegrateError> for SimError {
    fn from(e: IntegrateError) -> Self {
        SimError::Integrate(e)
    }
}

/// One output sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    /// Generalised coordinates (theta1, theta2, x, q...).
    pub p: Vec<f64>,
    /// Their rates.
    pub v: Vec<f64>,
    /// Multipliers of (phi_1 vertical loop, phi_2 horizontal loop, phi_3 drive).
    pub lambda: [f64; 3],
    /// Midpoint deflection (m).
    pub w_mid: f64,
}

impl Sample {
    /// Force exerted by the slider on the rod at the slider pin (N), from the multipliers:
    /// the constraint force is -G^T lambda, so F = (lambda_2, -lambda_1).
    pub fn slider_pin_force(&self) -> [f64; 2] {
        [self.lambda[1], -self.lambda[0]]
    }
    /// Torque the drive applies to the crank (N m): -lambda_3.
    pub fn drive_torque(&self) -> f64 {
        -self.lambda[2]
    }
}

/// Full simulation output.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub formulation: Formulation,
    pub samples: Vec<Sample>,
    pub stats: Stats,
    /// Largest |phi| over the samples (m or rad).
    pub max_position_residual: f64,
    /// Largest |G v - nu| over the samples.
    pub max_velocity_residual: f64,
}

impl Trajectory {
    pub fn w_mid(&self) -> Vec<f64> {
        self.samples.iter().map(|s| s.w_mid).collect()
    }
}

/// Only the response w_mid(t_i) (the GA's fast path).
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub w_mid: Vec<f64>,
    pub stats: Stats,
}

/// A rig ready to simulate.
#[derive(Debug, Clone)]
pub struct Simulator {
    pub rig: Rig,
    pub mech: Mechanism,
    pub times: Vec<f64>,
}

/// Designs per call that fill the vector lanes of [`responses`] (a batch of this many
/// costs about as much as one or two single responses).
pub const BATCH: usize = 4;

/// The responses of several validated rigs, each exactly (to the bit) what
/// `Simulator::new(rig).response()` returns: the GA's batch path. Rigs that differ only
/// in values (lengths, masses, material, speed), not in the model's structure, are
/// simulated [`BATCH`] at a time in vector lanes.
pub fn responses(rigs: &[Rig]) -> Vec<Result<Response, SimError>> {
    let sims: Vec<Simulator> = rigs.iter().map(Simulator::new).collect();
    responses_of(&sims)
}

/// [`responses`] of simulators already built.
pub fn responses_of(sims: &[Simulator]) -> Vec<Result<Response, SimError>> {
    let mut out = Vec::with_capacity(sims.len());
    for chunk in sims.chunks(BATCH) {
        match lane_responses(chunk) {
            Some(r) => out.extend(r),
            None => out.extend(chunk.iter().map(Simulator::response)),
        }
    }
    out
}

/// Whether [`responses`] simulates these rigs (2 to [`BATCH`] of them) in lanes, as
/// far as their settings tell (a failed start still falls back to one by one).
pub fn in_lanes(rigs: &[Rig]) -> bool {
    let sims: Vec<Simulator> = rigs.iter().map(Simulator::new).collect();
    lane_key(&sims).is_some()
}

/// Designs per [`responses`] call for rigs like `rig`: [`BATCH`] where its model runs in
/// vector lanes on this processor (AVX2), else 1, so that callers keep such designs in
/// parallel instead. The results do not depend on it (lanes give the same bits).
pub fn lane_width(rig: &Rig) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        let sim = Simulator::new(rig);
        if lane_key(&[sim.clone(), sim]).is_some() {
            return BATCH;
        }
    }
    1
}

/// The shared mode count of `chunk` if its simulators can run in lanes: 2 to [`BATCH`]
/// of them, all on the reduced undamped nonlinear model under Numerov with the same mode
/// count and sample grid.
fn lane_key(chunk: &[Simulator]) -> Option<usize> {
    let first = chunk.first()?;
    let key = |s: &Simulator| {
        let sim = &s.rig.simulation;
        (
            s.formulation(),
            sim.integrator,
            s.mech.shape.dofs(),
            s.mech.nonlinear(),
            s.mech.damping.amax() == 0.0,
            sim.samples,
            sim.substeps,
            sim.t_end.to_bits(),
        )
    };
    let ready = first.formulation() == Formulation::Reduced
        && first.rig.simulation.integrator == IntegratorKind::Numerov
        && first.mech.nonlinear()
        && first.mech.damping.amax() == 0.0;
    let same = chunk.iter().all(|s| key(s) == key(first));
    (ready && same && (2..=BATCH).contains(&chunk.len())).then(|| first.mech.shape.dofs())
}

/// The responses of `chunk` (2 to [`BATCH`] simulators) in lanes, or `None` where
/// lanes do not apply: another model than the reduced undamped nonlinear one under
/// Numerov, different mode counts, sample grids or model structures, a failed start.
#[cfg(target_arch = "x86_64")]
fn lane_responses(chunk: &[Simulator]) -> Option<Vec<Result<Response, SimError>>> {
    // F64x4 needs AVX2 (its safety contract): everything below runs after this check
    if !std::arch::is_x86_feature_detected!("avx2") {
        return None;
    }
    by_size!(lane_key(chunk)?, lane_responses_reduced(chunk);
        1 => 2; 2 => 4; 3 => 6; 4 => 8; 5 => 10; 6 => 12; 7 => 14; 8 => 16)
}

/// Without x86_64 there are no lanes: one design at a time.
#[cfg(not(target_arch = "x86_64"))]
fn lane_responses(_chunk: &[Simulator]) -> Option<Vec<Result<Response, SimError>>> {
    None
}

/// [`lane_responses`] for N modes: each response as `response_reduced` and
/// [`Simulator::response`] make it, from grid values computed in lanes.
#[cfg(target_arch = "x86_64")]
fn lane_responses_reduced<const N: usize, const S: usize>(
    chunk: &[Simulator],
) -> Option<Vec<Result<Response, SimError>>> {
    let models: Vec<Reduced<N, S>> = chunk.iter().map(|s| Reduced::new(&s.mech)).collect();
    if !models
        .iter()
        .all(|m| m.undamped() && m.nonlinear().is_some())
    {
        return None;
    }
    let (h, count) = numerov_step(&chunk[0]);
    let grids = lane_grids(&models, h, count)?;
    let respond = |((sim, model), q): ((&Simulator, &Reduced<N, S>), Vec<SVector<f64, N>>)| {
        let mut w_mid = Vec::with_capacity(sim.times.len());
        let stats = emit_grid(sim, &q, false, |_, _, y: &SVector<f64, S>| {
            w_mid.push(model.w_mid(&y.fixed_rows::<N>(0).into_owned()));
        })?;
        check_response(&w_mid, &sim.times, sim.mech.l2)?;
        Ok(Response { w_mid, stats })
    };
    Some(chunk.iter().zip(&models).zip(grids).map(respond).collect())
}

/// The grid values of up to 4 nonlinear models in the lanes of [`F64x4`] (a short
/// batch padded with copies of its last model): start values and fitted weights per
/// model as in [`perturbed_grid`], then one run of [`run_perturbed`] for all. `None` if
/// a start failed or the models' structures differ.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::type_complexity)]
fn lane_grids<const N: usize, const S: usize>(
    models: &[Reduced<N, S>],
    h: f64,
    count: usize,
) -> Option<Vec<Vec<SVector<f64, N>>>> {
    let setups: Vec<_> = models
        .iter()
        .map(|m| perturbed_setup(m, h, count))
        .collect::<Option<_>>()?;
    let lane: [usize; 4] = std::array::from_fn(|l| l.min(models.len() - 1));
    let rods = lane.map(|l| models[l].driven());
    let rod = Driven::<N, F64x4>::gather(&rods)?;
    let parts = lane.map(|l| &setups[l]);
    let b = crate::lanes::gather_array::<_, F64x4, N>(&parts, |s| s.1);
    let start = numerov::gather_start(&parts, |s| &s.0);
    let mut q: Vec<Vec<SVector<f64, N>>> = models
        .iter()
        .map(|_| Vec::with_capacity(count + 1))
        .collect();
    let out = |_: usize, qk: &[F64x4; N]| {
        for (l, ql) in q.iter_mut().enumerate() {
            ql.push(SVector::from_fn(|j, _| qk[j].lane(l)));
        }
    };
    // SAFETY: the processor supports AVX2 (checked in `lane_responses`).
    unsafe { run_perturbed_avx2(&rod, h, count, &b, &start, out) };
    Some(q)
}

/// [`run_perturbed`] compiled for AVX2: a lane operation of [`F64x4`] is one 256-bit
/// instruction (the same IEEE operations, lane by lane, as the scalar code).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_perturbed_avx2<const N: usize>(
    rod: &Driven<N, F64x4>,
    h: f64,
    count: usize,
    b: &[F64x4; N],
    start: &numerov::Start<N, F64x4>,
    out: impl FnMut(usize, &[F64x4; N]),
) {
    run_perturbed(rod, h, count, b, start, out)
}

/// The sample times of `s`: `samples` points evenly over [0, t_end].
pub(crate) fn sample_times(s: &Simulation) -> Vec<f64> {
    let n = s.samples;
    (0..n)
        .map(|i| s.t_end * i as f64 / (n - 1) as f64)
        .collect()
}

/// Integrate the first-order system `sys` from `y0` and sample it at `times` by the
/// integrator of `s`: DOPRI5 with its tolerances, else RK4 with `substeps` steps per
/// sample interval (Numerov needs the reduced undamped equations: elsewhere the same
/// steps, by RK4).
pub(crate) fn integrate_first_order<const S: usize, F: OdeSystem<S>>(
    s: &Simulation,
    sys: &F,
    y0: SVector<f64, S>,
    times: &[f64],
    out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    match s.integrator {
        IntegratorKind::Dopri5 => {
            let opts = dopri5::Options {
                rtol: s.rtol,
                atol: s.atol,
                ..Default::default()
            };
            dopri5::integrate(sys, y0, times, &opts, out)
        }
        IntegratorKind::Rk4 | IntegratorKind::Numerov => {
            rk4::integrate(sys, y0, times, s.substeps, out)
        }
    }
}

/// Simulate a validated rig with all outputs.
pub fn simulate(rig: &Rig) -> Result<Trajectory, SimError> {
    super::health::check_run(rig, super::health::Output::Trajectory).map_err(SimError::Rejected)?;
    Simulator::new(rig).run()
}

impl Simulator {
    /// `rig` must have passed [`Rig::validate`].
    pub fn new(rig: &Rig) -> Self {
        Self {
            rig: rig.clone(),
            mech: Mechanism::from_rig(rig),
            times: sample_times(&rig.simulation),
        }
    }

    pub fn formulation(&self) -> Formulation {
        self.rig.resolved_formulation()
    }

    /// Full trajectory.
    pub fn run(&self) -> Result<Trajectory, SimError> {
        match self.formulation() {
            Formulation::Reduced => by_size!(self.mech.shape.dofs(), run_reduced(self);
                1 => 2, 4, 8; 2 => 4, 5, 10; 3 => 6, 6, 12; 4 => 8, 7, 14;
                5 => 10, 8, 16; 6 => 12, 9, 18; 7 => 14, 10, 20; 8 => 16, 11, 22),
            _ => by_size!(self.mech.dofs(), run_augmented(self);
                4 => 8; 5 => 10; 6 => 12; 7 => 14; 8 => 16; 9 => 18; 10 => 20;
                11 => 22; 12 => 24; 13 => 26),
        }
    }

    /// Only w_mid at the sample times.
    pub fn response(&self) -> Result<Response, SimError> {
        match self.formulation() {
            Formulation::Reduced => {
                let r = by_size!(self.mech.shape.dofs(), response_reduced(self);
                1 => 2; 2 => 4; 3 => 6; 4 => 8; 5 => 10; 6 => 12; 7 => 14; 8 => 16)?;
                check_response(&r.w_mid, &self.times, self.mech.l2)?;
                Ok(r)
            }
            _ => {
                let traj = self.run()?;
                Ok(Response {
                    w_mid: traj.w_mid(),
                    stats: traj.stats,
                })
            }
        }
    }

    /// Position constraint values phi of a sample (m, m, rad).
    pub fn position_residuals(&self, s: &Sample) -> [f64; 3] {
        macro_rules! residual {
            ($($d:literal => $s:literal),+) => {
                match s.p.len() {
                    $($d => Augmented::<$d, $s>::new(&self.mech)
                        .constraints(s.t, &SVector::<f64, $d>::from_column_slice(&s.p))
                        .into(),)+
                    other => unreachable!("size {other} is excluded by Rig::validate"),
                }
            };
        }
        residual!(4 => 8, 5 => 10, 6 => 12, 7 => 14, 8 => 16, 9 => 18, 10 => 20, 11 => 22, 12 => 24, 13 => 26)
    }

    /// Initial generalised coordinates and rates (before velocity projection).
    fn initial_state<const D: usize>(&self) -> (SVector<f64, D>, SVector<f64, D>) {
        let init = &self.rig.initial;
        match init.kind {
            InitialKind::Explicit => (
                SVector::<f64, D>::from_column_slice(&init.p),
                SVector::<f64, D>::from_column_slice(&init.v),
            ),
            InitialKind::Rigid => {
                let k = self
                    .mech
                    .slider_crank()
                    .state(self.mech.theta0, self.mech.omega, 0.0);
                let mut p = SVector::<f64, D>::zeros();
                let mut v = SVector::<f64, D>::zeros();
                p[0] = k.th1;
                p[1] = k.th2();
                p[2] = k.x;
                v[0] = k.dth1;
                v[1] = k.dth2;
                v[2] = k.dx;
                (p, v)
            }
        }
    }
}

fn run_augmented<const D: usize, const S: usize>(sim: &Simulator) -> Result<Trajectory, SimError> {
    let model = Augmented::<D, S>::new(&sim.mech);
    let (mut p0, mut v0) = sim.initial_state::<D>();
    if sim.rig.initial.position_projection {
        (p0, v0) = model.project_state(0.0, &p0, &v0);
    }
    if sim.rig.initial.velocity_projection {
        v0 = model.project_velocity(&p0, &v0);
    }
    let tol = sim.rig.simulation.projection_tolerance;
    let phi0 = model.constraints(0.0, &p0);
    let model = model.with_projection((tol >= 0.0).then_some(tol), phi0);
    let mut samples = Vec::with_capacity(sim.times.len());
    let y0 = join(&p0, &v0);
    let stats = integrate_first_order(&sim.rig.simulation, &model, y0, &sim.times, |_, t, y| {
        let (p, v) = split::<D, S>(y);
        samples.push(sample(&model, t, &p, &v));
    })?;
    finish(sim, &model, Formulation::Augmented, samples, stats)
}

/// Integrate the reduced model; RK4 runs on tabulated coefficients (its stage times lie
/// on a uniform grid of half its step), DOPRI5 on the model itself.
fn integrate_reduced<const N: usize, const S: usize>(
    sim: &Simulator,
    model: &Reduced<N, S>,
    rates: bool,
    out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    let y0 = SVector::<f64, S>::zeros();
    let s = &sim.rig.simulation;
    match s.integrator {
        IntegratorKind::Numerov if model.undamped() => integrate_numerov(sim, model, rates, out),
        IntegratorKind::Rk4 | IntegratorKind::Numerov => {
            let spacing = s.t_end / (s.samples - 1) as f64;
            let table = Tabulated::new(model, 0.5 * spacing / s.substeps as f64, s.t_end);
            rk4::integrate(&table, y0, &sim.times, s.substeps, out)
        }
        IntegratorKind::Dopri5 => integrate_first_order(s, model, y0, &sim.times, out),
    }
}

/// Numerov on the grid of `substeps` steps per sample (with the second-order terms of
/// the nonlinear stiffening model as an explicit perturbation, `numerov::integrate_perturbed`);
/// with `rates`, the rates at the samples from 4th-order finite differences of the grid
/// values (one-sided at the ends), else zeros.
fn integrate_numerov<const N: usize, const S: usize>(
    sim: &Simulator,
    model: &Reduced<N, S>,
    rates: bool,
    out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    let (h, count) = numerov_step(sim);
    let q = numerov_grid(model, h, count);
    emit_grid(sim, &q, rates, out)
}

/// Step and step count of the Numerov grid: `substeps` steps per sample interval.
fn numerov_step(sim: &Simulator) -> (f64, usize) {
    let s = &sim.rig.simulation;
    let sub = s.substeps;
    (
        s.t_end / ((s.samples - 1) * sub) as f64,
        (s.samples - 1) * sub,
    )
}

/// The samples of the grid values `q` (every `substeps`-th), checked finite, with rates
/// from finite differences if `rates`.
fn emit_grid<const N: usize, const S: usize>(
    sim: &Simulator,
    q: &[SVector<f64, N>],
    rates: bool,
    mut out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    let s = &sim.rig.simulation;
    let sub = s.substeps;
    let (h, count) = numerov_step(sim);
    let zero = SVector::<f64, N>::zeros();
    if q.len() != count + 1 || q.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(IntegrateError::NonFinite { t: s.t_end });
    }
    for (i, &t) in sim.times.iter().enumerate() {
        let k = i * sub;
        let rate = if k == 0 || !rates {
            zero
        } else {
            finite_difference_rate(q, k, h)
        };
        out(i, t, &join(&q[k], &rate));
    }
    Ok(Stats {
        accepted: count,
        rejected: 0,
        rhs_evaluations: count + 5,
        projections: 0,
    })
}

/// RK4 steps per grid interval for the start values of the perturbed Numerov scheme (1
/// step: max error 7.1e-9 m with 3 and 4 modes instead of 1.8e-9 m, for 1.3 % fewer
/// instructions; measured, scripts/perf/README.md).
pub(crate) const START_SUBSTEPS: usize = 2;

/// Elastic coordinates on the grid t_k = k h, k = 0..=count, by Numerov from rest
/// (shorter than count + 1 if the start failed; non-finite from a singular step on).
fn numerov_grid<const N: usize, const S: usize>(
    model: &Reduced<N, S>,
    h: f64,
    count: usize,
) -> Vec<SVector<f64, N>> {
    if model.nonlinear().is_some() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { perturbed_grid_avx2(model, h, count) };
        }
        return perturbed_grid(model, h, count);
    }
    let (table, _) = model.table(h, count);
    let mut q = Vec::with_capacity(count + 1);
    let zero = SVector::<f64, N>::zeros();
    let coeff = |t: f64| model.coefficients(&model.rigid(t));
    numerov::integrate(&table, h, zero, zero, coeff, 1, |_, qk| q.push(*qk));
    q
}

/// [`perturbed_grid`] compiled for AVX2 (the same arithmetic in the same order, so the
/// same bits: Rust never contracts a * b + c into an FMA, and AVX2 adds only wider
/// vectors and three-operand forms; about 20 % (2 modes) to 40 % (4 modes) fewer
/// instructions, scripts/perf/README.md).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn perturbed_grid_avx2<const N: usize, const S: usize>(
    model: &Reduced<N, S>,
    h: f64,
    count: usize,
) -> Vec<SVector<f64, N>> {
    perturbed_grid(model, h, count)
}

/// Grid points whose stiffness the fitted Numerov weights are averaged over: every
/// `MEAN_STRIDE`-th (against the full grid the max error moves by at most 6e-11 m,
/// measured with 2, 3 and 4 modes, scripts/perf/README.md).
pub(crate) const MEAN_STRIDE: usize = 16;

/// The start values of the perturbed scheme (RK4 on the model itself, `START_SUBSTEPS`
/// steps per grid interval) and the Numerov weights fitted to the mean of each mode's
/// diagonal stiffness over the run; `None` if the start failed.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn perturbed_setup<const N: usize, const S: usize>(
    model: &Reduced<N, S>,
    h: f64,
    count: usize,
) -> Option<(numerov::Start<N, f64>, [f64; N])> {
    let start = numerov::rk4_start::<N, S>(model, h, START_SUBSTEPS)?;
    let mean = model.mean_stiffness_diagonal(h, count, MEAN_STRIDE);
    Some((start, mean.map(|w2| numerov::fitted_weight(w2, h)).into()))
}

/// The nonlinear model on the grid: fitted IMEX Numerov (`numerov::integrate_perturbed`)
/// with the second-order terms as the perturbation, from start values by RK4. The
/// coefficients and frames are generated inside the step loop (nothing tabulated).
#[inline(always)]
fn perturbed_grid<const N: usize, const S: usize>(
    model: &Reduced<N, S>,
    h: f64,
    count: usize,
) -> Vec<SVector<f64, N>> {
    let mut q = Vec::with_capacity(count + 1);
    let Some((start, b)) = perturbed_setup(model, h, count) else {
        return q;
    };
    run_perturbed(model.driven(), h, count, &b, &start, |_, qk| {
        q.push(SVector::from(*qk))
    });
    q
}

/// The perturbed Numerov run of `rod` (one design, or several in lanes).
#[inline(always)]
fn run_perturbed<const N: usize, R: Real>(
    rod: &Driven<N, R>,
    h: f64,
    count: usize,
    b: &[R; N],
    start: &numerov::Start<N, R>,
    out: impl FnMut(usize, &[R; N]),
) {
    let nl = rod.nonlinear().expect("nonlinear model");
    let mut sys = SecondOrderSystem {
        rod,
        nl,
        grid: rod.grid(h),
        frame: Frame::default(),
    };
    numerov::integrate_perturbed(count, h, b, start, &mut sys, out);
}

/// The nonlinear model as the perturbed system of the Numerov scheme: linear
/// coefficients and frames generated along the grid, and the second-order terms (the
/// nonlinear acceleration minus the linear one) at the current frame.
struct SecondOrderSystem<'a, const N: usize, R> {
    rod: &'a Driven<N, R>,
    nl: &'a SecondOrder<N, R>,
    grid: Grid<R>,
    frame: Frame<R>,
}

impl<const N: usize, R: Real> numerov::Perturbed<N, R> for SecondOrderSystem<'_, N, R> {
    #[inline(always)]
    fn coefficients(&mut self, _k: usize) -> Linear<N, R> {
        let kin = self.grid.next_state();
        self.frame = self.rod.frame(&kin);
        self.rod.coefficients(&kin)
    }

    #[inline(always)]
    fn perturbation(&self, q: &[R; N], v: &[R; N], lin: &[R; N]) -> [R; N] {
        let mut acc = self.nl.accelerate(&self.frame, q, v, lin);
        for (a, l) in acc.iter_mut().zip(lin) {
            *a -= *l;
        }
        acc
    }
}

/// dq/dt at grid point k by 4th-order central differences, one-sided near the ends; on a
/// grid of fewer than 5 points (a run of a few steps) the 2nd-order central difference
/// where it fits, else the 1st-order one-sided one (zero on a single point).
pub(crate) fn finite_difference_rate<const N: usize>(
    q: &[SVector<f64, N>],
    k: usize,
    h: f64,
) -> SVector<f64, N> {
    let last = q.len().saturating_sub(1);
    let w = 1.0 / (12.0 * h);
    if k >= 2 && k + 2 <= last {
        (q[k - 2] - q[k - 1] * 8.0 + q[k + 1] * 8.0 - q[k + 2]) * w
    } else if k + 4 <= last {
        (q[k] * -25.0 + q[k + 1] * 48.0 - q[k + 2] * 36.0 + q[k + 3] * 16.0 - q[k + 4] * 3.0) * w
    } else if k >= 4 {
        (q[k] * 25.0 - q[k - 1] * 48.0 + q[k - 2] * 36.0 - q[k - 3] * 16.0 + q[k - 4] * 3.0) * w
    } else if k >= 1 && k < last {
        (q[k + 1] - q[k - 1]) * (0.5 / h)
    } else if k < last {
        (q[k + 1] - q[k]) * (1.0 / h)
    } else if k >= 1 {
        (q[k] - q[k - 1]) * (1.0 / h)
    } else {
        SVector::zeros()
    }
}

fn run_reduced<const N: usize, const S: usize, const D: usize, const S2: usize>(
    sim: &Simulator,
) -> Result<Trajectory, SimError> {
    let model = Reduced::<N, S>::new(&sim.mech);
    let full = Augmented::<D, S2>::new(&sim.mech);
    let mut samples = Vec::with_capacity(sim.times.len());
    let stats = integrate_reduced(sim, &model, true, |_, t, y| {
        let (q, qd) = split::<N, S>(y);
        let (rigid_p, rigid_v) = model.rigid_coordinates(t, &q, &qd);
        let mut p = SVector::<f64, D>::zeros();
        let mut v = SVector::<f64, D>::zeros();
        p.fixed_rows_mut::<3>(0).copy_from_slice(&rigid_p);
        v.fixed_rows_mut::<3>(0).copy_from_slice(&rigid_v);
        p.fixed_rows_mut::<N>(3).copy_from(&q);
        v.fixed_rows_mut::<N>(3).copy_from(&qd);
        samples.push(sample(&full, t, &p, &v));
    })?;
    finish(sim, &full, Formulation::Reduced, samples, stats)
}

fn response_reduced<const N: usize, const S: usize>(sim: &Simulator) -> Result<Response, SimError> {
    let model = Reduced::<N, S>::new(&sim.mech);
    let mut w_mid = Vec::with_capacity(sim.times.len());
    let stats = integrate_reduced(sim, &model, false, |_, _, y| {
        w_mid.push(model.w_mid(&y.fixed_rows::<N>(0).into_owned()));
    })?;
    Ok(Response { w_mid, stats })
}

fn sample<const D: usize, const S: usize>(
    model: &Augmented<D, S>,
    t: f64,
    p: &SVector<f64, D>,
    v: &SVector<f64, D>,
) -> Sample {
    let lambda = model.solve(t, p, v).lambda;
    Sample {
        t,
        p: p.as_slice().to_vec(),
        v: v.as_slice().to_vec(),
        lambda: [lambda[0], lambda[1], lambda[2]],
        w_mid: model.w_mid(p),
    }
}

/// |w_mid| must be finite and at most the rod length.
fn check_deflection(w: f64, l2: f64, t: f64) -> Result<(), SimError> {
    if !w.is_finite() {
        return Err(SimError::NonFinite {
            what: "w_mid".into(),
            t,
        });
    }
    if w.abs() > l2 {
        return Err(SimError::Deflection { w, l2, t });
    }
    Ok(())
}

/// Every w_mid finite and |w_mid| <= l2. Hot path of the GA: one vectorisable sum of
/// squares (non-finite values propagate into it; max w^2 <= sum), the sample scan only
/// when it exceeds l2^2.
fn check_response(w_mid: &[f64], times: &[f64], l2: f64) -> Result<(), SimError> {
    let mut acc = [0.0f64; 4]; // four lanes: the compiler vectorises the sum
    let chunks = w_mid.chunks_exact(4);
    let tail: f64 = chunks.remainder().iter().map(|w| w * w).sum();
    for c in chunks {
        for (a, w) in acc.iter_mut().zip(c) {
            *a += w * w;
        }
    }
    let ss = acc.iter().sum::<f64>() + tail;
    if ss.is_finite() && ss <= l2 * l2 {
        return Ok(());
    }
    for (&t, &w) in times.iter().zip(w_mid) {
        check_deflection(w, l2, t)?;
    }
    Ok(())
}

/// Every output of a sample must be finite (the first non-finite column is named).
fn check_sample(s: &Sample, l2: f64) -> Result<(), SimError> {
    let name = |what: &str, i: usize| format!("{what}[{i}]");
    let bad =
        s.p.iter()
            .position(|v| !v.is_finite())
            .map(|i| name("p", i))
            .or_else(|| {
                s.v.iter()
                    .position(|v| !v.is_finite())
                    .map(|i| name("v", i))
            })
            .or_else(|| {
                s.lambda
                    .iter()
                    .position(|v| !v.is_finite())
                    .map(|i| format!("lambda{} (a pin force)", i + 1))
            });
    if let Some(what) = bad {
        return Err(SimError::NonFinite { what, t: s.t });
    }
    check_deflection(s.w_mid, l2, s.t)
}

/// Check every sample, compute the residuals and check them against their tolerances
/// (position 1e-6 l2, velocity 1e-6 l2 (1/s + |omega|); see README "Numerical health").
fn finish<const D: usize, const S: usize>(
    sim: &Simulator,
    model: &Augmented<D, S>,
    formulation: Formulation,
    samples: Vec<Sample>,
    stats: Stats,
) -> Result<Trajectory, SimError> {
    let (mut pos, mut vel) = (0.0f64, 0.0f64);
    for s in &samples {
        check_sample(s, sim.mech.l2)?;
        let p = SVector::<f64, D>::from_column_slice(&s.p);
        let v = SVector::<f64, D>::from_column_slice(&s.v);
        pos = pos.max(model.constraints(s.t, &p).amax());
        vel = vel.max(model.velocity_constraints(&p, &v).amax());
    }
    let (tol_p, tol_v) = residual_tolerances(&sim.rig);
    if pos.is_nan() || pos > tol_p {
        return Err(SimError::Residual {
            what: "max |phi| (position constraint residual)",
            value: pos,
            tolerance: tol_p,
            hint: "explicit initial positions off the constraints need initial.position_projection = true; otherwise tighten simulation.rtol or simulation.projection_tolerance",
        });
    }
    if vel.is_nan() || vel > tol_v {
        return Err(SimError::Residual {
            what: "max |G v - nu| (velocity constraint residual)",
            value: vel,
            tolerance: tol_v,
            hint: "tighten simulation.rtol or simulation.projection_tolerance",
        });
    }
    Ok(Trajectory {
        formulation,
        samples,
        stats,
        max_position_residual: pos,
        max_velocity_residual: vel,
    })
}

/// Tolerances of the position residual (m, rad) and velocity residual (m/s, rad/s):
/// 1e-6 l2 and 1e-6 l2 (1/s + |omega|). Both presets stay below 2e-10 and 1e-12; a
/// larger residual means the output no longer describes the closed mechanism.
pub(crate) fn residual_tolerances(rig: &Rig) -> (f64, f64) {
    let l2 = rig.rod.length;
    (1e-6 * l2, 1e-6 * l2 * (1.0 + rig.drive.omega.abs()))
}
