//! The validation numbers of a four-bar rig that the report quotes, computed from the
//! rig as the tests compute them:
//!
//! - rigid limit: the coupler 1e6 x stiffer (one lateral mode, no axial field or
//!   stiffening, lightly damped; a flexible rocker 1e6 x stiffer, one mode and lightly damped too),
//!   one crank turn
//!   sampled every degree; the largest gap of (th1, th2, th3) to the closed-form position
//!   analysis ([`super::Geometry::position`], the law of cosines on triangle A B O4);
//! - energy: undamped, the drive's work W(t) = int tau omega dt (composite Simpson on the
//!   samples) against the change of kinetic plus strain (and gravitational) energy; the
//!   largest |W - (E - E0)| over the even samples relative to max |E - E0|.

use super::{simulate, FourBarError, FourBarRig, Trajectory};

/// Largest angle gap (rad) of the stiffened rig to the closed-form analysis over one
/// crank turn.
pub fn rigid_limit_error(rig: &FourBarRig) -> Result<f64, FourBarError> {
    let mut stiff = rig.clone();
    stiff.coupler.youngs_modulus *= 1e6;
    stiff.coupler.lateral_modes = 1;
    // the lateral modes carry the rigid limit; an axial field 1e6 x stiffer would need
    // 1000 x the steps, and stiffening vanishes with the deflection
    stiff.coupler.axial = false;
    stiff.coupler.geometric_stiffening = false;
    stiff.coupler.damping_ratio = 0.05;
    if let Some(f) = stiff.rocker.flexible.as_mut() {
        f.youngs_modulus *= 1e6;
        f.lateral_modes = 1;
        f.damping_ratio = 0.05;
    }
    let turn = 2.0 * std::f64::consts::PI / rig.drive.omega.abs();
    stiff.simulation.t_end = turn;
    stiff.simulation.samples = 361;
    stiff.simulation.substeps = 128;
    let traj = simulate(&stiff)?;
    let g = stiff.geometry();
    let wrap = |a: f64| a.sin().atan2(a.cos()).abs();
    let mut worst = 0.0f64;
    for s in &traj.samples {
        let th1 = stiff.drive.theta0 + stiff.drive.omega * s.t;
        let (th2, th3) = g
            .position(th1, stiff.initial.branch)
            .ok_or(FourBarError::Assembly { theta1: th1 })?;
        worst = worst
            .max(wrap(s.p[0] - th1))
            .max(wrap(s.p[1] - th2))
            .max(wrap(s.p[2] - th3));
    }
    Ok(worst)
}

/// Largest |W(t) - (E(t) - E(0))| over the even samples, relative to max |E(t) - E(0)|.
pub fn energy_residual(traj: &Trajectory, omega: f64) -> f64 {
    let s = &traj.samples;
    let e0 = s[0].kinetic + s[0].potential;
    let power: Vec<f64> = s.iter().map(|x| x.forces.drive_torque * omega).collect();
    let h = s[1].t - s[0].t;
    let (mut work, mut worst, mut scale) = (0.0, 0.0f64, 0.0f64);
    for k in (2..s.len()).step_by(2) {
        work += h / 3.0 * (power[k - 2] + 4.0 * power[k - 1] + power[k]);
        let de = s[k].kinetic + s[k].potential - e0;
        worst = worst.max((work - de).abs());
        scale = scale.max(de.abs());
    }
    worst / scale
}

/// [`energy_residual`] of the rig undamped over [0, `t_end`], sampled `samples` times
/// (RK4 with 2 steps per sample).
pub fn energy_balance(rig: &FourBarRig, t_end: f64, samples: usize) -> Result<f64, FourBarError> {
    let mut r = rig.clone();
    r.coupler.damping_ratio = 0.0;
    if let Some(f) = r.rocker.flexible.as_mut() {
        f.damping_ratio = 0.0;
    }
    r.simulation.t_end = t_end;
    r.simulation.samples = samples;
    r.simulation.substeps = 2;
    r.simulation.integrator = crate::rig::IntegratorKind::Rk4;
    Ok(energy_residual(&simulate(&r)?, r.drive.omega))
}
