//! Simulation of a four-bar rig: checks, the fixed-size model for the rig's mode count,
//! the rigid initial assembly on the chosen branch, integration, and the sampled outputs
//! with their checks (finite, |w_mid| <= l2, the branch kept and away from a toggle,
//! constraint residuals within tolerance).
//!
//! Two formulations (`simulation.formulation`): the index-1 model (`model`; DOPRI5, or
//! RK4 for `rk4` and `numerov`) and, for a coupler without axial field, the reduced
//! equations (`reduced`; Numerov when undamped, else RK4, or DOPRI5), whose states give
//! the multipliers, forces and energies through the index-1 model. A synthesis's
//! responses (angles and w_mid) on the reduced equations skip those
//! (`kinematic_responses`; several designs of the stiffened coupler at once in vector
//! lanes, `kinematic_responses_batch`).
//!
//! The branch is chosen once, by the closed-form assembly at t = 0
//! (`kinematics::Geometry::position`); afterwards the integration is continuous and the
//! projection (a Newton correction from the current state) cannot jump to the other
//! branch, which is separated by a toggle. Every sample checks that sin(th3 - th2) keeps
//! the branch's sign and stays away from zero.

use super::body::{Bodies, RockerModes, WithRocker};
use super::kinematics::Branch;
use super::model::{coupler_load, FourBarModel, JointForces, Links};
use super::reduced::{emit_grid, grid_shape, stiffened_grids, Angles, FourBarReduced};
use super::rig::FourBarRig;
use crate::integrate::{join, split, IntegrateError, Stats};
use crate::mechanism::augmented::{embed_vec, Index1};
use crate::mechanism::health::{self, DOPRI5_MAX_STEPS, DOPRI5_REACH, RK4_LIMIT};
use crate::mechanism::simulate::{integrate_first_order, sample_times};
use crate::mechanism::Mechanism;
use crate::rig::{
    fmt_num, fmt_sig, invalid, Formulation, Initial, IntegratorKind, Rig, RigError, Slider,
    Stiffening,
};
use nalgebra::SVector;
use thiserror::Error;

/// Why a four-bar simulation produced no result.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum FourBarError {
    /// A field is out of range, or the design cannot assemble or turn fully.
    #[error("{0}")]
    Rig(RigError),
    #[error("integration failed: {e}: {hint}", e = .0, hint = crate::mechanism::simulate::integrate_hint(.0))]
    Integrate(IntegrateError),
    /// The closed-form assembly failed at the start.
    #[error("the four-bar cannot assemble at theta1 = {} rad (crank.length, coupler.length, rocker.length, ground.length)", fmt_sig(*theta1))]
    Assembly { theta1: f64 },
    /// The coupler and rocker came (near) collinear.
    #[error("toggle position at t = {} s: coupler and rocker within {} deg of collinear (|sin(theta3 - theta2)| = {}); the multipliers are undefined there; the link lengths (crank.length, coupler.length, rocker.length, ground.length) and the deflection bring this design too near a toggle", fmt_sig(*t), fmt_sig(*degrees), fmt_sig(*sin))]
    Toggle { t: f64, sin: f64, degrees: f64 },
    /// The motion left the branch it was assembled on.
    #[error("the four-bar left the {} branch (initial.branch) at t = {} s", branch.name(), fmt_num(*t))]
    BranchLost { branch: Branch, t: f64 },
    #[error("the simulation blew up: {what} is not finite at t = {} s", fmt_num(*t))]
    NonFinite { what: String, t: f64 },
    #[error("the simulation blew up: |w_mid| = {} m exceeds coupler.length = {} m at t = {} s (the small-deflection model is invalid)", fmt_num(*w), fmt_num(*l2), fmt_num(*t))]
    Deflection { w: f64, l2: f64, t: f64 },
    #[error("the simulation blew up: |rocker_w_mid| = {} m exceeds rocker.length = {} m at t = {} s (the small-deflection model is invalid)", fmt_num(*w), fmt_num(*l3), fmt_num(*t))]
    RockerDeflection { w: f64, l3: f64, t: f64 },
    #[error("{what} = {} exceeds its tolerance {} (tighten simulation.rtol or simulation.projection_tolerance, or add simulation.substeps)", fmt_sig(*value), fmt_sig(*tolerance))]
    Residual {
        what: &'static str,
        value: f64,
        tolerance: f64,
    },
}

impl From<RigError> for FourBarError {
    fn from(e: RigError) -> Self {
        FourBarError::Rig(e)
    }
}

impl From<IntegrateError> for FourBarError {
    fn from(e: IntegrateError) -> Self {
        FourBarError::Integrate(e)
    }
}

/// Smallest |sin(th3 - th2)| a sample may show: half a degree (validation admits
/// designs down to 1 deg, `rig::MIN_TRANSMISSION_DEG`).
pub(crate) const TOGGLE_SIN: f64 = 0.008_726_535_498_373_935; // sin(0.5 deg)

/// One output sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    /// (theta1, theta2, theta3, q_1..q_N, r_1..r_M): the coupler's elastic coordinates,
    /// then a flexible rocker's.
    pub p: Vec<f64>,
    /// Their rates.
    pub v: Vec<f64>,
    /// Multipliers of (phi_1 loop x, phi_2 loop y, phi_3 drive).
    pub lambda: [f64; 3],
    /// Coupler midpoint deflection from its chord (m).
    pub w_mid: f64,
    /// A flexible rocker's midpoint deflection from its chord O4 -> B (m).
    pub rocker_w_mid: Option<f64>,
    pub forces: JointForces,
    /// Kinetic energy (J).
    pub kinetic: f64,
    /// Strain plus gravitational energy (J).
    pub potential: f64,
}

/// Full simulation output.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub samples: Vec<Sample>,
    pub stats: Stats,
    /// Largest |phi| over the samples (m or rad).
    pub max_position_residual: f64,
    /// Largest |G v - nu| over the samples.
    pub max_velocity_residual: f64,
    /// Number of elastic coordinates of the coupler (lateral modes, plus the two axial
    /// nodes with `coupler.axial`).
    pub modes: usize,
    /// Number of lateral modes of a flexible rocker (0: rigid).
    pub rocker_modes: usize,
}

impl Trajectory {
    /// CSV column names, in the order of [`Trajectory::rows`] (`header`).
    pub fn header(&self) -> Vec<String> {
        header(self.modes, self.rocker_modes)
    }

    /// One row of numbers per sample.
    pub fn rows(&self) -> impl Iterator<Item = Vec<f64>> + '_ {
        self.samples.iter().map(|s| {
            let mut row = vec![s.t, s.p[0], s.p[1], s.p[2], s.w_mid];
            row.extend(s.rocker_w_mid);
            row.extend_from_slice(&s.p[3..]);
            row.extend_from_slice(&s.v);
            row.extend_from_slice(&s.lambda);
            let f = &s.forces;
            for xy in [f.o2, f.a, f.b, f.o4] {
                row.extend_from_slice(&xy);
            }
            row.extend([f.drive_torque, s.kinetic, s.potential]);
            row
        })
    }

    /// The trajectory as CSV bytes (shortest round-trip decimal floats).
    pub fn to_csv(&self) -> Vec<u8> {
        let mut out = self.header().join(",");
        out.push('\n');
        for row in self.rows() {
            let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out.into_bytes()
    }

    pub fn w_mid(&self) -> Vec<f64> {
        self.samples.iter().map(|s| s.w_mid).collect()
    }
}

/// CSV column names of a trajectory with `modes` elastic coupler coordinates (lateral
/// modes, then the axial nodes) and `rocker_modes` of a flexible rocker (its midpoint
/// deflection `rocker_w_mid` after `w_mid`, its coordinates r1.. after the coupler's),
/// in the order of [`Trajectory::rows`].
pub(crate) fn header(modes: usize, rocker_modes: usize) -> Vec<String> {
    let (n, m) = (modes, rocker_modes);
    let mut h: Vec<String> = ["t", "theta1", "theta2", "theta3", "w_mid"]
        .map(String::from)
        .to_vec();
    if m > 0 {
        h.push("rocker_w_mid".into());
    }
    h.extend((1..=n).map(|i| format!("q{i}")));
    h.extend((1..=m).map(|i| format!("r{i}")));
    h.extend(["dtheta1", "dtheta2", "dtheta3"].map(String::from));
    h.extend((1..=n).map(|i| format!("dq{i}")));
    h.extend((1..=m).map(|i| format!("dr{i}")));
    h.extend(
        [
            "lambda1",
            "lambda2",
            "lambda3",
            "o2_fx",
            "o2_fy",
            "a_fx",
            "a_fy",
            "b_fx",
            "b_fy",
            "o4_fx",
            "o4_fy",
            "drive_torque",
            "kinetic_energy",
            "potential_energy",
        ]
        .map(String::from),
    );
    h
}

/// The crank-coupler body model of the slider crank ([`Mechanism::from_rig`] on a
/// slider-crank rig with the four-bar's crank, coupler, drive and gravity), with the
/// slider's mass replaced by the rocker's inertia about O4 (`model` docs).
pub fn body_mechanism(rig: &FourBarRig) -> Mechanism {
    Mechanism::from_rig(&body_rig(rig))
}

/// The slider-crank rig of [`body_mechanism`]: the four-bar's crank, coupler (as the
/// rod), drive, gravity and simulation, a slider of the rocker's inertia.
fn body_rig(rig: &FourBarRig) -> Rig {
    let (_, j3) = rig.rocker_mass_inertia();
    Rig {
        name: rig.name.clone(),
        crank: rig.crank.clone(),
        rod: rig.coupler.clone(),
        slider: Slider {
            mass_ratio: 1.0,
            mass: Some(j3),
        },
        drive: rig.drive.clone(),
        gravity: rig.gravity,
        initial: Initial::default(),
        simulation: rig.simulation.clone(),
    }
}

/// Memory and time of one simulation of a validated rig ([`health::estimate`] of its
/// crank-coupler body: the same integrator, samples and modes).
pub(crate) fn estimate(rig: &FourBarRig, output: health::Output) -> health::Estimate {
    health::estimate(&body_rig(rig), output)
}

/// Link data of the model.
pub(crate) fn links(rig: &FourBarRig, body: &Mechanism) -> Links {
    let g = rig.geometry();
    let (m3, j3) = rig.rocker_mass_inertia();
    Links {
        l0: g.l0,
        l1: g.l1,
        l2: g.l2,
        l3: g.l3,
        m1: body.m1,
        m2: body.m2,
        m3,
        j3,
        gravity: rig.gravity,
        omega: rig.drive.omega,
        theta0: rig.drive.theta0,
    }
}

/// Highest modal frequency of the coupler (rad/s), unloaded and, with geometric
/// stiffening, under the rigid four-bar's axial load at 36 crank angles (`axial`), as
/// `health::highest_frequency` does for the rod of the slider crank.
pub(crate) fn highest_frequency(rig: &FourBarRig) -> f64 {
    let body = body_mechanism(rig);
    let g = rig.geometry();
    let load = coupler_load(&body, &links(rig, &body));
    let w = rig.drive.omega;
    let loads: Vec<([f64; 3], f64)> = if body.geometric_stiffening {
        (0..36)
            .filter_map(|i| {
                let th = rig.drive.theta0 + std::f64::consts::TAU * i as f64 / 36.0;
                let k = g.state(th, w, 0.0, rig.initial.branch)?;
                Some((load.coefficients(&k), k.dth2))
            })
            .collect()
    } else {
        Vec::new()
    };
    let coupler = health::highest_frequency_under(&body, &loads);
    rocker_modes(rig).map_or(coupler, |r| coupler.max(r.omega[r.omega.len() - 1]))
}

/// The modal data of a flexible rocker (`None`: rigid).
pub(crate) fn rocker_modes(rig: &FourBarRig) -> Option<RockerModes> {
    let f = rig.rocker.flexible.as_ref()?;
    Some(RockerModes::new(
        f,
        rig.rocker.length,
        rig.rocker.mass_per_length,
        rig.gravity,
    ))
}

/// [`health::check_inertia`] of the coupler.
pub(crate) fn check_coupler_inertia(rig: &FourBarRig) -> Result<(), RigError> {
    health::check_inertia("coupler.inertia", rig.coupler.inertia, || {
        body_mechanism(rig)
    })
}

/// Validate the rig, then check the integrator's stability limit (RK4: h omega_max <=
/// 0.9 x 2 sqrt 2 with omega_max the coupler's highest modal frequency; Numerov on the
/// reduced undamped equations: 0.9 x sqrt 6) or DOPRI5's step budget, as
/// `health::check_run` does for the slider crank. Returns omega_max.
pub(crate) fn check_run(rig: &FourBarRig) -> Result<f64, RigError> {
    rig.validate()?;
    check_coupler_inertia(rig)?;
    let omega_max = highest_frequency(rig);
    let s = &rig.simulation;
    match s.integrator {
        IntegratorKind::Dopri5 => {
            let steps = s.t_end * omega_max / DOPRI5_REACH;
            if steps > DOPRI5_MAX_STEPS {
                return Err(invalid(
                    "simulation.t_end",
                    fmt_num(s.t_end),
                    &format!(
                        "DOPRI5 would need at least {} steps (t_end x omega_max / {DOPRI5_REACH}, omega_max = {} rad/s), above its limit of {}: shorten simulation.t_end or use integrator = \"rk4\"",
                        fmt_sig(steps.ceil()),
                        fmt_sig(omega_max),
                        fmt_num(DOPRI5_MAX_STEPS)
                    ),
                ));
            }
        }
        IntegratorKind::Rk4 | IntegratorKind::Numerov => {
            let interval = s.t_end / (s.samples - 1) as f64;
            let h = interval / s.substeps as f64;
            // Numerov runs the reduced undamped equations; elsewhere its steps are RK4's
            let numerov = s.integrator == IntegratorKind::Numerov
                && rig.resolved_formulation() == Formulation::Reduced
                && rig.coupler.damping_ratio == 0.0;
            let (method, limit) = if numerov {
                ("Numerov", health::NUMEROV_LIMIT)
            } else {
                ("RK4", RK4_LIMIT)
            };
            let allowed = health::STABILITY_MARGIN * limit;
            if (h * omega_max).is_nan() || h * omega_max > allowed {
                let need = (interval * omega_max / allowed).ceil();
                return Err(invalid(
                    "simulation.substeps",
                    s.substeps,
                    &format!(
                        "with simulation.samples = {} the step is h = {} s and h x omega_max = {} exceeds {} x the {method} stability limit {} (omega_max = {} rad/s, the highest modal frequency of the coupler and a flexible rocker); simulation.substeps >= {} would work",
                        s.samples,
                        fmt_sig(h),
                        fmt_sig(h * omega_max),
                        health::STABILITY_MARGIN,
                        if numerov { "sqrt 6" } else { "2 sqrt 2" },
                        fmt_sig(omega_max),
                        fmt_num(need)
                    ),
                ));
            }
            let steps = (s.samples - 1) as f64 * s.substeps as f64;
            if steps > 1e8 {
                return Err(invalid(
                    "simulation.substeps",
                    s.substeps,
                    &format!(
                        "the run would take {} {method} steps; at most 1e8 are allowed",
                        fmt_num(steps)
                    ),
                ));
            }
        }
    }
    Ok(omega_max)
}

/// Dispatch on the coupler's lateral modes N: `$f::<N, 2 N, 3 + N, 2 (3 + N)>`.
macro_rules! by_modes {
    ($n:expr, $f:ident ($($arg:expr),*)) => {
        match $n {
            1 => $f::<1, 2, 4, 8>($($arg),*),
            2 => $f::<2, 4, 5, 10>($($arg),*),
            3 => $f::<3, 6, 6, 12>($($arg),*),
            4 => $f::<4, 8, 7, 14>($($arg),*),
            5 => $f::<5, 10, 8, 16>($($arg),*),
            6 => $f::<6, 12, 9, 18>($($arg),*),
            7 => $f::<7, 14, 10, 20>($($arg),*),
            8 => $f::<8, 16, 11, 22>($($arg),*),
            other => Err(FourBarError::Rig(invalid(
                "coupler.lateral_modes",
                other,
                "must be an integer in 1..=8",
            ))),
        }
    };
}

macro_rules! by_dofs {
    ($n:expr, $f:ident ($arg:expr); $($k:literal => $d:literal, $s:literal);+ $(;)?) => {
        match $n {
            $($k => $f::<$d, $s>($arg),)+
            other => Err(FourBarError::Rig(invalid(
                "coupler.lateral_modes",
                other,
                "must be an integer in 1..=8 (plus 2 axial coordinates with coupler.axial)",
            ))),
        }
    };
}

/// Simulate a four-bar rig with all outputs.
pub fn simulate(rig: &FourBarRig) -> Result<Trajectory, FourBarError> {
    check_run(rig)?;
    if rig.resolved_formulation() == Formulation::Reduced {
        return by_modes!(rig.coupler.lateral_modes, run_reduced(rig));
    }
    if rig.rocker_modes() > 0 {
        return by_dofs!(rig.elastic_dofs() + rig.rocker_modes(), run_flexible(rig);
            2 => 5, 10; 3 => 6, 12; 4 => 7, 14; 5 => 8, 16; 6 => 9, 18; 7 => 10, 20;
            8 => 11, 22; 9 => 12, 24; 10 => 13, 26; 11 => 14, 28; 12 => 15, 30;
            13 => 16, 32; 14 => 17, 34);
    }
    by_dofs!(rig.elastic_dofs(), run(rig);
        1 => 4, 8; 2 => 5, 10; 3 => 6, 12; 4 => 7, 14; 5 => 8, 16;
        6 => 9, 18; 7 => 10, 20; 8 => 11, 22; 9 => 12, 24; 10 => 13, 26)
}

/// The reduced equations (`reduced`), every output from the index-1 model at the
/// reduced states (the same checks as [`run`]'s).
fn run_reduced<const N: usize, const S: usize, const D: usize, const S2: usize>(
    rig: &FourBarRig,
) -> Result<Trajectory, FourBarError> {
    let body = body_mechanism(rig);
    let model = FourBarModel::<D, S2>::new(&body, links(rig, &body), rig.initial.branch);
    let reduced = FourBarReduced::<N, S>::new(rig, &body);
    let (states, stats) = reduced_states::<N, S, D>(rig, &reduced, true, None)?;
    finish(&model, rig.initial.branch, states, stats)
}

/// The samples (t, p, v) of a run on the reduced equations: p = (th1, th2, th3, q),
/// v = (th1', th2', th3', q'), the elastic rates zero unless `rates`.
#[allow(clippy::type_complexity)]
fn reduced_states<const N: usize, const S: usize, const D: usize>(
    rig: &FourBarRig,
    reduced: &FourBarReduced<N, S>,
    rates: bool,
    grid: Option<(Vec<SVector<f64, N>>, bool)>,
) -> Result<(Vec<(f64, SVector<f64, D>, SVector<f64, D>)>, Stats), FourBarError> {
    let times = sample_times(&rig.simulation);
    let mut states = Vec::with_capacity(times.len());
    let mut open = None;
    let mut angles = Angles::default();
    let mut emit = |_, t, q: &SVector<f64, N>, qd: &SVector<f64, N>| {
        let Some(k) = reduced.rigid_foreshortened(t, q, qd) else {
            open.get_or_insert(t);
            return;
        };
        let mut p = SVector::<f64, D>::zeros();
        let mut v = SVector::<f64, D>::zeros();
        let th = angles.next(&k, reduced.geometry(), reduced.branch());
        p.fixed_rows_mut::<3>(0).copy_from_slice(&th);
        v.fixed_rows_mut::<3>(0).copy_from_slice(&k.rates);
        p.fixed_rows_mut::<N>(3).copy_from(q);
        v.fixed_rows_mut::<N>(3).copy_from(qd);
        states.push((t, p, v));
    };
    let stats = match grid {
        Some((grid, solved)) => emit_grid(
            grid,
            solved,
            &times,
            rig.simulation.substeps,
            rates,
            &mut emit,
        )?,
        None => reduced.integrate(rig, &times, rates, &mut emit)?,
    };
    match open {
        Some(t) => Err(FourBarError::Assembly {
            theta1: rig.drive.theta0 + rig.drive.omega * t,
        }),
        None => Ok((states, stats)),
    }
}

/// The columns `theta1`, `theta2`, `theta3` and `w_mid` of [`simulate`], to the bit, for
/// a rig on the reduced equations without the multipliers, forces and energies the
/// other columns need (the synthesis's responses); `None` when the rig is not on the
/// reduced equations or a column is not one of these. The same checks as [`simulate`]
/// except the multipliers' and the constraint residuals' (the rigid motion is closed
/// form, the residuals those of the kinematics).
pub(crate) fn kinematic_responses(
    rig: &FourBarRig,
    columns: &[String],
) -> Option<Result<Vec<Vec<f64>>, FourBarError>> {
    let fast = rig.resolved_formulation() == Formulation::Reduced
        && columns.iter().all(|c| KINEMATIC.contains(&c.as_str()));
    if !fast {
        return None;
    }
    let run = || {
        check_run(rig)?;
        by_modes!(rig.coupler.lateral_modes, reduced_columns(rig, columns))
    };
    Some(run())
}

/// The columns [`kinematic_responses`] serves.
const KINEMATIC: [&str; 4] = ["theta1", "theta2", "theta3", "w_mid"];

fn reduced_columns<const N: usize, const S: usize, const D: usize, const S2: usize>(
    rig: &FourBarRig,
    columns: &[String],
) -> Result<Vec<Vec<f64>>, FourBarError> {
    let body = body_mechanism(rig);
    let reduced = FourBarReduced::<N, S>::new(rig, &body);
    let states = reduced_states::<N, S, D>(rig, &reduced, false, None)?.0;
    pick_columns(rig, &body, states, columns)
}

/// The kinematic `columns` of the reduced samples `states` of `rig` (crank-coupler body
/// `body`), with [`sample_checks`].
fn pick_columns<const D: usize>(
    rig: &FourBarRig,
    body: &Mechanism,
    states: Vec<(f64, SVector<f64, D>, SVector<f64, D>)>,
    columns: &[String],
) -> Result<Vec<Vec<f64>>, FourBarError> {
    // the index-1 model's w_mid weights (`Augmented::w_mid`): the same bits as `simulate`
    let mid = embed_vec::<D>(&body.shape.mid_weights);
    let mut out = vec![Vec::with_capacity(states.len()); columns.len()];
    for (t, p, _) in states {
        let w_mid = sample_checks(&p, t, rig.initial.branch, mid.dot(&p), rig.coupler.length)?;
        for (col, name) in out.iter_mut().zip(columns) {
            col.push(match name.as_str() {
                "theta1" => p[0],
                "theta2" => p[1],
                "theta3" => p[2],
                _ => w_mid,
            });
        }
    }
    Ok(out)
}

/// Designs per call of `kinematic_responses_batch` for rigs like `rig` and these
/// columns: 4 (the vector lanes of AVX2) where the rig runs on the stiffened reduced
/// equations under Numerov (with the consistent stiffening, undamped) and the processor has AVX2, else 1. The
/// results do not depend on it (lanes give the same bits).
pub fn lane_width(rig: &FourBarRig, columns: &[String]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && lane_ready(rig, columns) {
        return crate::mechanism::simulate::BATCH;
    }
    1
}

/// Whether `rig`'s `columns` come from the vector lanes: kinematic columns of a rig on
/// the reduced equations with the consistent stiffening model (`"nonlinear"`), undamped,
/// under Numerov.
fn lane_ready(rig: &FourBarRig, columns: &[String]) -> bool {
    let c = &rig.coupler;
    rig.resolved_formulation() == Formulation::Reduced
        && rig.simulation.integrator == IntegratorKind::Numerov
        && c.geometric_stiffening
        && c.stiffening == Stiffening::Nonlinear
        && c.damping_ratio == 0.0
        && columns.iter().all(|c| KINEMATIC.contains(&c.as_str()))
}

/// [`kinematic_responses`] of several rigs, each to the bit what it returns for that rig,
/// the rigs simulated four at a time in vector lanes; `None` unless there are 2 or more
/// rigs, all on those equations with one mode count and one sample grid (then each rig goes
/// its own way).
pub(crate) fn kinematic_responses_batch(
    rigs: &[&FourBarRig],
    columns: &[String],
) -> Option<Vec<Result<Vec<Vec<f64>>, FourBarError>>> {
    let first = rigs.first()?;
    let shape = |r: &FourBarRig| {
        let s = &r.simulation;
        (
            r.coupler.lateral_modes,
            s.samples,
            s.substeps,
            s.t_end.to_bits(),
        )
    };
    let same = rigs
        .iter()
        .all(|r| lane_ready(r, columns) && shape(r) == shape(first));
    if rigs.len() < 2 || !same {
        return None;
    }
    let run = || by_modes!(first.coupler.lateral_modes, batch_columns(rigs, columns));
    Some(run().unwrap_or_else(|e| rigs.iter().map(|_| Err(e.clone())).collect()))
}

/// [`kinematic_responses_batch`] for N modes.
#[allow(clippy::type_complexity)]
fn batch_columns<const N: usize, const S: usize, const D: usize, const S2: usize>(
    rigs: &[&FourBarRig],
    columns: &[String],
) -> Result<Vec<Result<Vec<Vec<f64>>, FourBarError>>, FourBarError> {
    let checked: Vec<Result<(), FourBarError>> = rigs
        .iter()
        .map(|r| check_run(r).map(|_| ()).map_err(FourBarError::from))
        .collect();
    let bodies: Vec<Mechanism> = rigs.iter().map(|r| body_mechanism(r)).collect();
    let models: Vec<Option<FourBarReduced<N, S>>> = rigs
        .iter()
        .zip(&bodies)
        .zip(&checked)
        .map(|((r, b), ok)| ok.is_ok().then(|| FourBarReduced::new(r, b)))
        .collect();
    let ready: Vec<&FourBarReduced<N, S>> = models.iter().flatten().collect();
    let times = sample_times(&rigs[0].simulation);
    let (h, count, stride) = grid_shape(&times, rigs[0].simulation.substeps, false);
    let mut grids = stiffened_grids(&ready, h, count, stride).into_iter();
    let mut out = Vec::with_capacity(rigs.len());
    for (((rig, body), model), ok) in rigs.iter().zip(&bodies).zip(&models).zip(checked) {
        let one = match (ok, model) {
            (Err(e), _) => Err(e),
            (Ok(()), Some(model)) => {
                let grid = grids.next().expect("one grid per checked design");
                let solved = grid.is_some();
                reduced_states::<N, S, D>(
                    rig,
                    model,
                    false,
                    Some((grid.unwrap_or_default(), solved)),
                )
                .and_then(|(states, _)| pick_columns(rig, body, states, columns))
            }
            (Ok(()), None) => unreachable!("a checked design has a model"),
        };
        out.push(one);
    }
    Ok(out)
}

/// A sample's checks of [`finish`] that need no multipliers: finite coordinates, the
/// branch kept away from a toggle, |w_mid| finite and at most l2. Returns w_mid.
fn sample_checks<const D: usize>(
    p: &SVector<f64, D>,
    t: f64,
    branch: Branch,
    w_mid: f64,
    l2: f64,
) -> Result<f64, FourBarError> {
    finite("p", p.as_slice(), t)?;
    branch_check(p, t, branch)?;
    deflection_check(w_mid, l2, t)
}

/// Every value of `x` finite, else the first that is not, by name.
fn finite(what: &str, x: &[f64], t: f64) -> Result<(), FourBarError> {
    match x.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(FourBarError::NonFinite {
            what: format!("{what}[{i}]"),
            t,
        }),
        None => Ok(()),
    }
}

/// sin(th3 - th2) keeps the branch's sign and stays away from a toggle.
fn branch_check<const D: usize>(
    p: &SVector<f64, D>,
    t: f64,
    branch: Branch,
) -> Result<(), FourBarError> {
    let sin = (p[2] - p[1]).sin();
    if sin.abs() < TOGGLE_SIN {
        return Err(FourBarError::Toggle {
            t,
            sin: sin.abs(),
            degrees: sin.abs().asin().to_degrees(),
        });
    }
    if sin * branch.sign() < 0.0 {
        return Err(FourBarError::BranchLost { branch, t });
    }
    Ok(())
}

/// A flexible rocker's |w_mid| finite and at most l3; returns it.
fn rocker_deflection_check(w: f64, l3: f64, t: f64) -> Result<f64, FourBarError> {
    if !w.is_finite() {
        return Err(FourBarError::NonFinite {
            what: "rocker_w_mid".into(),
            t,
        });
    }
    if w.abs() > l3 {
        return Err(FourBarError::RockerDeflection { w, l3, t });
    }
    Ok(w)
}

/// |w_mid| finite and at most l2; returns it.
fn deflection_check(w_mid: f64, l2: f64, t: f64) -> Result<f64, FourBarError> {
    if !w_mid.is_finite() {
        return Err(FourBarError::NonFinite {
            what: "w_mid".into(),
            t,
        });
    }
    if w_mid.abs() > l2 {
        return Err(FourBarError::Deflection { w: w_mid, l2, t });
    }
    Ok(w_mid)
}

fn run<const D: usize, const S: usize>(rig: &FourBarRig) -> Result<Trajectory, FourBarError> {
    let body = body_mechanism(rig);
    let model = FourBarModel::<D, S>::new(&body, links(rig, &body), rig.initial.branch);
    integrate_model(rig, model)
}

/// [`run`] with a flexible rocker: its coordinates after the coupler's.
fn run_flexible<const D: usize, const S: usize>(
    rig: &FourBarRig,
) -> Result<Trajectory, FourBarError> {
    let body = body_mechanism(rig);
    let rocker = rocker_modes(rig).expect("a flexible rocker");
    let model = FourBarModel::<D, S, WithRocker<D>>::with_bodies(
        &body,
        links(rig, &body),
        rig.initial.branch,
        |plain| WithRocker::new(plain, rocker),
    );
    integrate_model(rig, model)
}

/// Integrate `model` from the rigid assembly on the rig's branch (elastic coordinates
/// and rates zero) and sample every output.
fn integrate_model<const D: usize, const S: usize, B: Bodies<D>>(
    rig: &FourBarRig,
    model: FourBarModel<D, S, B>,
) -> Result<Trajectory, FourBarError> {
    let s = &rig.simulation;
    let tol = s.projection_tolerance;
    let branch = rig.initial.branch;
    let model = model.with_projection((tol >= 0.0).then_some(tol));
    let g = rig.geometry();
    let th0 = rig.drive.theta0;
    let k = g
        .state(th0, rig.drive.omega, 0.0, branch)
        .ok_or(FourBarError::Assembly { theta1: th0 })?;
    let mut p0 = SVector::<f64, D>::zeros();
    let mut v0 = SVector::<f64, D>::zeros();
    (p0[0], p0[1], p0[2]) = (k.th1, k.th2, k.th3);
    (v0[0], v0[1], v0[2]) = (k.dth1, k.dth2, k.dth3);
    let times = sample_times(&rig.simulation);
    let mut states: Vec<(f64, SVector<f64, D>, SVector<f64, D>)> = Vec::with_capacity(times.len());
    let y0 = join(&p0, &v0);
    let out = |_: usize, t: f64, y: &SVector<f64, S>| {
        let (p, v) = split::<D, S>(y);
        states.push((t, p, v));
    };
    let stats = integrate_first_order(s, &model, y0, &times, out)?;
    finish(&model, branch, states, stats)
}

fn finish<const D: usize, const S: usize, B: Bodies<D>>(
    model: &FourBarModel<D, S, B>,
    branch: Branch,
    states: Vec<(f64, SVector<f64, D>, SVector<f64, D>)>,
    stats: Stats,
) -> Result<Trajectory, FourBarError> {
    let l = *model.links();
    let (tol_p, tol_v) = (1e-6 * l.l2, 1e-6 * l.l2 * (1.0 + l.omega.abs()));
    let (mut pos, mut vel) = (0.0f64, 0.0f64);
    let mut samples = Vec::with_capacity(states.len());
    for (t, p, v) in states {
        finite("p", p.as_slice(), t)?;
        finite("v", v.as_slice(), t)?;
        branch_check(&p, t, branch)?;
        let sol = model.solve(t, &p, &v);
        finite("lambda", sol.lambda.as_slice(), t)?;
        let forces = model.joint_forces(&p, &v, &sol);
        let w_mid = deflection_check(model.w_mid(&p), l.l2, t)?;
        let rocker_w_mid = model
            .rocker_w_mid(&p)
            .map(|w| rocker_deflection_check(w, l.l3, t))
            .transpose()?;
        pos = pos.max(model.constraints(t, &p).amax());
        vel = vel.max(model.velocity_constraints(&p, &v).amax());
        let (kinetic, potential) = model.energy(&p, &v);
        samples.push(Sample {
            t,
            p: p.as_slice().to_vec(),
            v: v.as_slice().to_vec(),
            lambda: [sol.lambda[0], sol.lambda[1], sol.lambda[2]],
            w_mid,
            rocker_w_mid,
            forces,
            kinetic,
            potential,
        });
    }
    if pos.is_nan() || pos > tol_p {
        return Err(FourBarError::Residual {
            what: "max |phi| (position constraint residual)",
            value: pos,
            tolerance: tol_p,
        });
    }
    if vel.is_nan() || vel > tol_v {
        return Err(FourBarError::Residual {
            what: "max |G v - nu| (velocity constraint residual)",
            value: vel,
            tolerance: tol_v,
        });
    }
    Ok(Trajectory {
        samples,
        stats,
        max_position_residual: pos,
        max_velocity_residual: vel,
        modes: model.elastic().0,
        rocker_modes: model.elastic().1,
    })
}
