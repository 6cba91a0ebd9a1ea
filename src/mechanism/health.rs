//! Checks a rig must pass before any simulation work: the stability limit of the
//! fixed-step integrators, the step budget of DOPRI5, and a memory and time estimate
//! against documented limits (README "Numerical health and resource limits").
//!
//! - Highest modal frequency: omega_max^2 = largest |eigenvalue| of M_e^-1 K_eff with
//!   K_eff = K + sum_j n_j(theta) G_j - theta2'^2 M_e over 36 crank angles (the
//!   geometric term only with `rod.geometric_stiffening`), i.e. the q-block of the
//!   reduced equations (`reduced` module docs).
//! - Fixed-step stability on the harmonic test equation q'' = -omega^2 q: RK4 is stable
//!   for h omega <= 2 sqrt(2) (boundary of its stability region on the imaginary axis,
//!   Hairer & Wanner, *Solving ODEs II*, sec. IV.2, Fig. 2.1); Numerov for h^2 omega^2 < 6
//!   (its interval of periodicity, Lambert, *Computational Methods in ODEs*, 1973,
//!   sec. 6.5). We require h omega_max <= 0.9 x that limit (margin for the
//!   time-dependent coefficients and damping).
//! - DOPRI5 needs at least t_end omega_max / 3.3 steps (its stability region reaches
//!   |h lambda| ~ 3.3 on the imaginary axis, Hairer, Norsett & Wanner, *Solving ODEs I*,
//!   sec. II.5, and the step-size bound is what limits an explicit method on an
//!   oscillation); above its `max_steps` (1e6) it is rejected before it starts.
//! - Memory and time: a linear cost model calibrated on the 2-core development machine
//!   (release build, measured in the issue-9 notes; within about a factor 2).

use super::Mechanism;
use crate::rig::{fmt_num, fmt_sig, invalid, Formulation, IntegratorKind, Rig, RigError};
use nalgebra::DMatrix;

/// What a run keeps: the full trajectory (`simulate`) or w_mid only (the GA).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    Trajectory,
    Response,
}

/// Largest memory a run may need (bytes): 4 GiB, a sixth of the 24 GiB machine, so that
/// two helpers' builds and a run fit side by side.
pub(crate) const MEMORY_LIMIT: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
/// Longest estimated single-core time of one command (s): 6 h.
pub(crate) const TIME_LIMIT: f64 = 6.0 * 3600.0;
/// Safety factor on the fixed-step stability limits.
pub(crate) const STABILITY_MARGIN: f64 = 0.9;
/// RK4 stability limit of h omega on the imaginary axis: 2 sqrt(2).
pub(crate) const RK4_LIMIT: f64 = 2.0 * std::f64::consts::SQRT_2;
/// Numerov's interval of periodicity: h omega < sqrt(6).
pub(crate) const NUMEROV_LIMIT: f64 = 2.449_489_742_783_178;
/// DOPRI5's reach on the imaginary axis, |h lambda| ~ 3.3.
pub(crate) const DOPRI5_REACH: f64 = 3.3;
/// DOPRI5's step budget (`dopri5::Options::default().max_steps`).
pub(crate) const DOPRI5_MAX_STEPS: f64 = 1e6;

/// Estimated needs of one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Highest modal frequency of the rod (rad/s).
    pub omega_max: f64,
    /// Integration steps.
    pub steps: f64,
    /// Peak memory (bytes).
    pub memory_bytes: f64,
    /// Single-core wall time (s).
    pub seconds: f64,
}

/// Highest modal frequency omega_max (rad/s) of the rod's elastic coordinates.
pub(crate) fn highest_frequency(mech: &Mechanism) -> f64 {
    let loads: Vec<([f64; 3], f64)> = if mech.geometric_stiffening && mech.driven {
        let (sc, load) = (mech.slider_crank(), mech.axial_load());
        (0..36)
            .map(|i| {
                let th = std::f64::consts::TAU * i as f64 / 36.0;
                let kin = sc.state(th, mech.omega, 0.0);
                (load.coefficients(&kin), kin.dth2)
            })
            .collect()
    } else {
        Vec::new()
    };
    highest_frequency_under(mech, &loads)
}

/// Highest modal frequency of the rod's elastic coordinates, unloaded and under each
/// axial load `(n, th2')` of `loads`: N(s) = n0 + n1 s + n2 s^2 and the rod's angular
/// rate, i.e. the largest |eigenvalue| of M_e^-1 (K + sum_j n_j G^j - th2'^2 M_e).
pub(crate) fn highest_frequency_under(mech: &Mechanism, loads: &[([f64; 3], f64)]) -> f64 {
    let m = &mech.shape.mass;
    let Some(chol) = m.clone().cholesky() else {
        return f64::INFINITY;
    };
    let Some(l_inv) = chol.l().try_inverse() else {
        return f64::INFINITY;
    };
    let largest = |k: &DMatrix<f64>| -> f64 {
        let a = &l_inv * k * l_inv.transpose();
        let a = (&a + a.transpose()) * 0.5;
        a.symmetric_eigenvalues().amax()
    };
    let mut w2 = largest(&mech.shape.stiffness);
    let g = &mech.shape.geometric;
    for ([n0, n1, n2], dth2) in loads {
        let k = &mech.shape.stiffness + &g[0] * *n0 + &g[1] * *n1 + &g[2] * *n2 - m * (dth2 * dth2);
        w2 = w2.max(largest(&k));
    }
    if w2.is_finite() {
        w2.sqrt()
    } else {
        f64::INFINITY
    }
}

/// Memory and time estimate of one simulation of a validated rig.
pub fn estimate(rig: &Rig, output: Output) -> Estimate {
    let mech = Mechanism::from_rig(rig);
    let omega_max = highest_frequency(&mech);
    let s = &rig.simulation;
    let n = rig.elastic_dofs() as f64;
    let d = 3.0 + n;
    let samples = s.samples as f64;
    let reduced = rig.resolved_formulation() == Formulation::Reduced;
    let (steps, rhs_per_step) = match s.integrator {
        // dense output: the samples do not force steps
        IntegratorKind::Dopri5 => ((s.t_end * omega_max / DOPRI5_REACH).max(1.0), 6.0),
        IntegratorKind::Rk4 => ((samples - 1.0) * s.substeps as f64, 4.0),
        IntegratorKind::Numerov => ((samples - 1.0) * s.substeps as f64, 1.0),
    };
    let fixed = s.integrator != IntegratorKind::Dopri5;
    // Coefficient tables of the reduced fixed-step paths: 2 entries per step (RK4 half
    // steps), each N x N + 3 N + 8 numbers.
    let table_entries = if reduced && fixed {
        2.0 * steps + 1.0
    } else {
        0.0
    };
    let per_sample = match output {
        Output::Trajectory => 150.0 + 16.0 * d + 26.0 * (14.0 + 2.0 * n),
        Output::Response => 16.0,
    };
    let memory_bytes = samples * (8.0 + per_sample) + table_entries * 8.0 * (n * n + 3.0 * n + 8.0);
    // ns per right-hand side, per table entry, per output sample (measured, see notes)
    let rhs_ns = if reduced {
        10.0 + 2.0 * n * n
    } else {
        50.0 + 20.0 * d * d
    };
    let out_ns = match output {
        Output::Trajectory => 2000.0 + 50.0 * d * d,
        Output::Response => 10.0,
    };
    let seconds = 1e-9
        * (steps * rhs_per_step * rhs_ns + table_entries * (10.0 + 2.0 * n * n) + samples * out_ns);
    Estimate {
        omega_max,
        steps,
        memory_bytes,
        seconds,
    }
}

/// Short human form of a byte count.
pub(crate) fn fmt_bytes(b: f64) -> String {
    const GIB: f64 = 1024.0 * 1024.0 * 1024.0;
    if b >= GIB {
        format!("{} GiB", fmt_num(round3(b / GIB)))
    } else {
        format!("{:.0} MiB", (b / (1024.0 * 1024.0)).max(1.0))
    }
}

/// Short human form of a duration.
pub(crate) fn fmt_seconds(s: f64) -> String {
    if s >= 3600.0 {
        format!("{} h", fmt_num(round3(s / 3600.0)))
    } else {
        format!("{:.0} s", s.max(1.0))
    }
}

/// Validate `rig`, then check the stability limit of its integrator and its memory and
/// time estimate against `MEMORY_LIMIT` and `TIME_LIMIT`. The error names the field
/// to change and says what would work or what the run would need.
pub fn check_run(rig: &Rig, output: Output) -> Result<Estimate, RigError> {
    rig.validate()?;
    check_rod_inertia(rig)?;
    let est = estimate(rig, output);
    let s = &rig.simulation;
    if s.integrator != IntegratorKind::Dopri5 {
        let (name, limit) = match s.integrator {
            IntegratorKind::Numerov => ("Numerov", NUMEROV_LIMIT),
            _ => ("RK4", RK4_LIMIT),
        };
        let interval = s.t_end / (s.samples - 1) as f64;
        let h = interval / s.substeps as f64;
        let allowed = STABILITY_MARGIN * limit;
        if (h * est.omega_max).is_nan() || h * est.omega_max > allowed {
            let need = (interval * est.omega_max / allowed).ceil();
            return Err(invalid(
                "simulation.substeps",
                s.substeps,
                &format!(
                    "with simulation.samples = {} the step is h = {} s and h x omega_max = {} exceeds {} x the {name} stability limit {} (omega_max = {} rad/s, the highest modal frequency); simulation.substeps >= {} would work",
                    s.samples,
                    fmt_num(h),
                    fmt_num(round3(h * est.omega_max)),
                    STABILITY_MARGIN,
                    fmt_num(round3(limit)),
                    fmt_num(round3(est.omega_max)),
                    fmt_num(need)
                ),
            ));
        }
    } else if est.steps > DOPRI5_MAX_STEPS {
        return Err(invalid(
            "simulation.t_end",
            fmt_num(s.t_end),
            &format!(
                "DOPRI5 would need at least {} steps (t_end x omega_max / {DOPRI5_REACH}, omega_max = {} rad/s), above its limit of {}: shorten simulation.t_end or use integrator = \"numerov\" or \"rk4\"",
                fmt_num(round3(est.steps.ceil())),
                fmt_num(round3(est.omega_max)),
                fmt_num(DOPRI5_MAX_STEPS)
            ),
        ));
    }
    check_budget(&est, "simulation.samples", &s.samples.to_string())?;
    Ok(est)
}

/// [`check_inertia`] of the slider crank's rod.
pub(crate) fn check_rod_inertia(rig: &Rig) -> Result<(), RigError> {
    check_inertia("rod.inertia", rig.rod.inertia, || Mechanism::from_rig(rig))
}

/// A flexible link's inertia about its pin end, where the rig gives one (`given`),
/// against the least its mass and modes allow ([`super::shape::RodShape::least_inertia`]
/// of the rod of `mech`, built only when an inertia is given): below it the link's mass
/// matrix is not positive definite and the first step would divide by a non-positive
/// pivot.
pub(crate) fn check_inertia(
    field: &str,
    given: Option<f64>,
    mech: impl FnOnce() -> Mechanism,
) -> Result<(), RigError> {
    let Some(j) = given else { return Ok(()) };
    let mech = &mech();
    let least = mech.shape.least_inertia(mech.m2, mech.s2);
    if least.is_some_and(|least| j > least) {
        return Ok(());
    }
    let modes = match mech.shape.lateral {
        1 => "its lateral mode".to_string(),
        n => format!("its {n} lateral modes"),
    };
    // rounded up to 4 significant digits: any value the message shows as allowed is
    let up = |l: f64| {
        let scale = 10f64.powi(3 - l.abs().log10().floor() as i32);
        (l * scale).ceil() / scale
    };
    let bound = least.map_or("the least".to_string(), |l| {
        format!("{} kg m^2, the least", fmt_num(up(l)))
    });
    Err(invalid(
        field,
        fmt_num(j),
        &format!(
            "must exceed {bound} inertia about the crank pin that the link's mass ({} kg) and {modes} allow (m l^2 / 4 for a rigid uniform link, by the parallel-axis theorem; the modes raise it); below it the mass matrix is not positive definite (leave the field out for the uniform link's m l^2 / 3 = {} kg m^2)",
            fmt_sig(mech.m2),
            fmt_sig(mech.m2 * mech.l2 * mech.l2 / 3.0),
        ),
    ))
}

/// Memory and time of an estimate against the limits; `field` is the one to lower.
pub(crate) fn check_budget(est: &Estimate, field: &str, value: &str) -> Result<(), RigError> {
    if est.memory_bytes > MEMORY_LIMIT || est.seconds > TIME_LIMIT {
        return Err(invalid(
            field,
            value,
            &format!(
                "the run would need about {} of memory and {} on one core ({} integration steps); the limits are {} and {}",
                fmt_bytes(est.memory_bytes),
                fmt_seconds(est.seconds),
                fmt_num(round3(est.steps.ceil())),
                fmt_bytes(MEMORY_LIMIT),
                fmt_seconds(TIME_LIMIT)
            ),
        ));
    }
    Ok(())
}

/// `v` rounded to 3 significant digits.
fn round3(v: f64) -> f64 {
    format!("{v:.2e}").parse().unwrap_or(v)
}
