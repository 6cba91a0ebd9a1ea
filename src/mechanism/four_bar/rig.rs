//! The four-bar's rig file (`mechanism = "four-bar"`): every physical and numerical
//! parameter of one simulation, read from TOML (`experiments/rigs/four-bar.toml`), with
//! `--set dotted.key=value` overrides (`crate::rig::apply_override`) and checked by
//! [`FourBarRig::validate`] before any model is built. SI units throughout.
//!
//! Tables: `[crank]` (the slider crank's [`Crank`]), `[coupler]` (the fields of the
//! slider crank's `[rod]`, [`Rod`]), `[rocker]`, `[ground]`, `[drive]` ([`Drive`]),
//! `[initial]` (the assembly branch), `[simulation]` ([`Simulation`]); top-level `name`
//! and `gravity` (m/s^2 along -y). Every table denies unknown fields; every error names
//! the field, its value and the rule.

use super::kinematics::{Branch, Geometry, Infeasible};
use crate::rig::{
    check_below_critical, check_finite, check_range, fmt_num, fmt_sig, invalid, load_file,
    parse_table, Crank, Drive, DriveMode, Formulation, RigError, Rod, Simulation, Stiffening,
    INERTIA, INERTIA_WHY, LENGTH, MAX_LATERAL_MODES, PROJECTION_MAX,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `mechanism` key of a four-bar rig file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MechanismKey {
    #[serde(rename = "four-bar")]
    FourBar,
}

/// The rocker pivoted at O4 = (l0, 0): rigid, or flexible with `[rocker.flexible]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rocker {
    /// Rocker length l3 in m (no default).
    pub length: f64,
    /// Mass per unit length in kg/m (rho A of a flexible rocker); the rocker mass is
    /// `mass_per_length * length`, its centre of mass at mid-length (no default).
    pub mass_per_length: f64,
    /// Moment of inertia about O4 in kg m^2 (default: none, meaning m3 l3^2 / 3; a
    /// flexible rocker is a uniform beam and takes no other).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// The rocker as a flexible beam (default: none, a rigid rocker).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flexible: Option<FlexibleRocker>,
}

/// `[rocker.flexible]`: the rocker as a uniform Euler-Bernoulli beam in a floating frame
/// at O4 along its chord O4 -> B, with pinned-pinned lateral modes sin(j pi s / l3) (as
/// the coupler's), so that B stays on the chord. Inextensible (no axial field); with
/// `geometric_stiffening` its chord foreshortens in the loop closure, l3 - 1/2 r^T G0 r,
/// so that the axial load at B stiffens it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleRocker {
    /// Young's modulus E in Pa (no default).
    pub youngs_modulus: f64,
    /// Second moment of area I of the section for bending in the plane, in m^4 (no
    /// default).
    pub second_moment: f64,
    /// Number of lateral modes, 1..=`MAX_ROCKER_MODES` (no default).
    pub lateral_modes: usize,
    /// Modal damping ratio of every rocker mode (default: 0).
    #[serde(default)]
    pub damping_ratio: f64,
    /// The chord's foreshortening in the loop closure, and with it the stiffening by the
    /// axial load at B (default: true; false: a linear rocker of constant chord l3).
    #[serde(default = "yes")]
    pub geometric_stiffening: bool,
}

fn yes() -> bool {
    true
}

/// Most lateral modes of a flexible rocker (our choice: each count is a compiled model
/// size; the rocker's bending is far stiffer than the coupler's in the usual designs).
pub(crate) const MAX_ROCKER_MODES: usize = 4;

/// The ground link O2 O4 along the x axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ground {
    /// Pivot distance l0 in m (no default).
    pub length: f64,
}

/// Initial state: the rigid assembly on the chosen branch at th1 = theta0, rigid
/// velocities, coupler straight and at rest in its frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `open` (B to the left of the line crank pin -> rocker pivot) or `crossed`
    /// (default: open). Kept through the run.
    #[serde(default)]
    pub branch: Branch,
}

/// One complete four-bar rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FourBarRig {
    /// Must be `"four-bar"`.
    pub mechanism: MechanismKey,
    /// Free text (default: empty).
    #[serde(default)]
    pub name: String,
    pub crank: Crank,
    pub coupler: Rod,
    pub rocker: Rocker,
    pub ground: Ground,
    pub drive: Drive,
    /// Gravity in m/s^2 acting along -y (default: 0).
    #[serde(default)]
    pub gravity: f64,
    #[serde(default)]
    pub initial: Initial,
    pub simulation: Simulation,
}

/// Smallest admissible transmission angle over a crank turn (deg): nearer a toggle the
/// constraint Jacobian's (th2, th3) block, with determinant l2 l3 sin(th2 - th3), is too
/// ill-conditioned for the multipliers to mean anything.
pub(crate) const MIN_TRANSMISSION_DEG: f64 = 1.0;

impl FourBarRig {
    /// Parse from TOML text, apply `--set` overrides, validate.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Self, RigError> {
        let rig: FourBarRig = parse_table(text, overrides, |_| Ok(()))?;
        rig.validate()?;
        Ok(rig)
    }

    /// Read a rig file, apply overrides, validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, RigError> {
        load_file(path, |text| Self::from_toml_str(text, overrides))
    }

    /// Number of elastic coordinates of the coupler: its lateral modes, plus the two
    /// axial nodes with `coupler.axial`.
    pub fn elastic_dofs(&self) -> usize {
        self.coupler.lateral_modes + if self.coupler.axial { 2 } else { 0 }
    }

    /// Number of lateral modes of the rocker (0: rigid).
    pub fn rocker_modes(&self) -> usize {
        self.rocker.flexible.as_ref().map_or(0, |f| f.lateral_modes)
    }

    /// The formulation actually used: `auto` is the reduced equations for a coupler of
    /// constant chord length (`super::reduced::reduced_by_default`), else the index-1
    /// (augmented) model.
    pub fn resolved_formulation(&self) -> Formulation {
        match self.simulation.formulation {
            Formulation::Auto if super::reduced::reduced_by_default(self) => Formulation::Reduced,
            Formulation::Auto => Formulation::Augmented,
            f => f,
        }
    }

    pub fn geometry(&self) -> Geometry {
        Geometry {
            l0: self.ground.length,
            l1: self.crank.length,
            l2: self.coupler.length,
            l3: self.rocker.length,
        }
    }

    /// Rocker mass (kg) and inertia about O4 (kg m^2).
    pub fn rocker_mass_inertia(&self) -> (f64, f64) {
        let r = &self.rocker;
        let m = r.mass_per_length * r.length;
        (m, r.inertia.unwrap_or(m * r.length * r.length / 3.0))
    }

    /// Check every field against its admissible range and the assembly (the driven crank
    /// must turn fully, the transmission angle stay above `MIN_TRANSMISSION_DEG`).
    pub fn validate(&self) -> Result<(), RigError> {
        self.validate_lengths()?;
        self.validate_links()?;
        self.validate_coupler()?;
        self.validate_rocker()?;
        self.validate_drive()?;
        self.validate_simulation()?;
        self.validate_assembly()
    }

    fn validate_lengths(&self) -> Result<(), RigError> {
        const WHY: &str = "a mechanism between 0.1 mm and 100 m: keeps masses, inertias and modal frequencies within f64 range";
        for (field, v) in [
            ("ground.length", self.ground.length),
            ("crank.length", self.crank.length),
            ("coupler.length", self.coupler.length),
            ("rocker.length", self.rocker.length),
        ] {
            check_range(field, v, LENGTH, "m", WHY)?;
        }
        Ok(())
    }

    fn validate_links(&self) -> Result<(), RigError> {
        check_range(
            "crank.mass_per_length",
            self.crank.mass_per_length,
            (0.0, 1e5),
            "kg/m",
            "from massless to 100 t/m: keeps the crank's inertia within f64 range",
        )?;
        check_range(
            "rocker.mass_per_length",
            self.rocker.mass_per_length,
            (1e-6, 1e5),
            "kg/m",
            "the rocker angle theta3 carries only the rocker's inertia: a massless rocker makes the mass matrix singular",
        )?;
        for (field, v) in [
            ("crank.inertia", self.crank.inertia),
            ("coupler.inertia", self.coupler.inertia),
            ("rocker.inertia", self.rocker.inertia),
        ] {
            if let Some(v) = v {
                check_range(field, v, INERTIA, "kg m^2", INERTIA_WHY)?;
            }
        }
        Ok(())
    }

    fn validate_coupler(&self) -> Result<(), RigError> {
        let c = &self.coupler;
        check_range(
            "coupler.density",
            c.density,
            (1.0, 1e5),
            "kg/m^3",
            "from foams to beyond osmium: keeps the coupler mass within f64 range",
        )?;
        check_range("coupler.youngs_modulus", c.youngs_modulus, (1e5, 1e18), "Pa",
            "from soft rubber to 1e6 x steel (the rigid-limit check); outside it the modal frequencies leave the range the integrators can follow")?;
        for (field, v) in [("coupler.width", c.width), ("coupler.height", c.height)] {
            check_range(field, v, (1e-5, 1.0), "m",
                "a section between 10 um and 1 m: keeps the coupler mass, E I and the modal frequencies within f64 range")?;
        }
        check_range(
            "coupler.pi",
            c.pi,
            (3.1, 3.2),
            "",
            "quirk: a rounding of pi, nothing else",
        )?;
        check_range(
            "coupler.axial_mass_scale",
            c.axial_mass_scale,
            (1e-3, 1e3),
            "",
            "quirk factor of the axial mass block (unused without an axial field)",
        )?;
        if !(1..=MAX_LATERAL_MODES).contains(&c.lateral_modes) {
            return Err(invalid(
                "coupler.lateral_modes",
                c.lateral_modes,
                &format!("must be an integer in 1..={MAX_LATERAL_MODES}"),
            ));
        }
        if c.axial
            && c.geometric_stiffening
            && c.stiffening == Stiffening::Nonlinear
            && c.axial_mass_scale != 1.0
        {
            return Err(invalid("coupler.axial_mass_scale", fmt_num(c.axial_mass_scale),
                "must be 1 with coupler.axial = true under coupler.stiffening = \"nonlinear\": that model integrates the consistent axial mass"));
        }
        check_below_critical("coupler.damping_ratio", c.damping_ratio)
    }

    fn validate_rocker(&self) -> Result<(), RigError> {
        let Some(f) = &self.rocker.flexible else {
            return Ok(());
        };
        if let Some(j) = self.rocker.inertia {
            return Err(invalid(
                "rocker.inertia",
                fmt_num(j),
                "must be left out with [rocker.flexible]: a flexible rocker is a uniform beam, its inertia about O4 is mass_per_length x length^3 / 3",
            ));
        }
        check_range("rocker.flexible.youngs_modulus", f.youngs_modulus, (1e5, 1e18), "Pa",
            "from soft rubber to 1e6 x steel; outside it the modal frequencies leave the range the integrators can follow")?;
        check_range("rocker.flexible.second_moment", f.second_moment, (1e-20, 1.0), "m^4",
            "a section's second moment of area between that of a 10 um square and of a 1 m square, within f64 range")?;
        if !(1..=MAX_ROCKER_MODES).contains(&f.lateral_modes) {
            return Err(invalid(
                "rocker.flexible.lateral_modes",
                f.lateral_modes,
                &format!("must be an integer in 1..={MAX_ROCKER_MODES}"),
            ));
        }
        check_below_critical("rocker.flexible.damping_ratio", f.damping_ratio)
    }

    fn validate_drive(&self) -> Result<(), RigError> {
        if self.drive.mode != DriveMode::Driven {
            return Err(invalid(
                "drive.mode",
                "free",
                "must be \"driven\" for the four-bar (theta1 = theta0 + omega t)",
            ));
        }
        check_range("drive.omega", self.drive.omega, (-1e4, 1e4), "rad/s",
            "|omega| <= 1e4 rad/s: beyond it the rigid-crank, small-deflection model is meaningless")?;
        check_range(
            "drive.theta0",
            self.drive.theta0,
            (-1e4, 1e4),
            "rad",
            "|theta0| <= 1e4 rad: larger angles lose the precision of sin and cos",
        )?;
        check_range(
            "gravity",
            self.gravity,
            (-1e4, 1e4),
            "m/s^2",
            "|g| <= 1e4 m/s^2 (1000 g)",
        )
    }

    fn validate_simulation(&self) -> Result<(), RigError> {
        let s = &self.simulation;
        check_range(
            "simulation.t_end",
            s.t_end,
            (1e-6, 1e4),
            "s",
            "from 1 us to about 3 h of simulated time",
        )?;
        let turn = self.drive.theta0.abs() + self.drive.omega.abs() * s.t_end;
        if turn > 1e6 {
            return Err(invalid(
                "simulation.t_end",
                fmt_num(s.t_end),
                &format!(
                    "the crank angle would reach {} rad; it must stay below 1e6 rad (|theta0| + |omega| t_end)",
                    fmt_sig(turn)
                ),
            ));
        }
        if s.samples < 2 {
            return Err(invalid(
                "simulation.samples",
                s.samples,
                "must be at least 2",
            ));
        }
        if s.samples > 10_000_000 {
            return Err(invalid(
                "simulation.samples",
                s.samples,
                "must be at most 1e7 (memory of the trajectory)",
            ));
        }
        if s.substeps == 0 {
            return Err(invalid("simulation.substeps", 0, "must be at least 1"));
        }
        if s.formulation == Formulation::Reduced && !super::reduced::reduced_allowed(self) {
            return Err(invalid(
                "simulation.formulation",
                "reduced",
                "the reduced equations need a driven crank, a coupler without axial field (coupler.axial = false) and a rigid rocker (no [rocker.flexible]): use \"augmented\" or \"auto\"",
            ));
        }
        check_range(
            "simulation.rtol",
            s.rtol,
            (1e-13, 0.1),
            "",
            "DOPRI5 cannot resolve a relative error below ~100 machine epsilons",
        )?;
        check_range(
            "simulation.atol",
            s.atol,
            (1e-20, 1.0),
            "SI",
            "an absolute error floor above f64 underflow",
        )?;
        check_finite("simulation.projection_tolerance", s.projection_tolerance)?;
        if s.projection_tolerance > PROJECTION_MAX {
            return Err(invalid(
                "simulation.projection_tolerance",
                fmt_num(s.projection_tolerance),
                "must be at most 1e-6 (a negative value disables projection): a larger drift would exceed the residual tolerance 1e-6 x coupler.length",
            ));
        }
        Ok(())
    }

    /// The driven crank must turn fully (Grashof, crank as the rotating input) and stay
    /// [`MIN_TRANSMISSION_DEG`] away from a toggle.
    fn validate_assembly(&self) -> Result<(), RigError> {
        let g = self.geometry();
        let l1 = fmt_num(g.l1);
        match g.full_rotation() {
            Err(Infeasible::TooFar { reach, gap }) => Err(invalid(
                "crank.length",
                &l1,
                &format!(
                    "the crank cannot turn fully: crank.length + ground.length = {} must be smaller than coupler.length + rocker.length = {} (at theta1 = pi the crank pin would be out of the coupler's and rocker's reach)",
                    fmt_sig(gap),
                    fmt_sig(reach)
                ),
            )),
            Err(Infeasible::TooClose { gap, fold }) => Err(invalid(
                "crank.length",
                &l1,
                &format!(
                    "the crank cannot turn fully: |ground.length - crank.length| = {} must be larger than |coupler.length - rocker.length| = {} (at theta1 = 0 the crank pin would be too close to the rocker pivot for the loop to close)",
                    fmt_sig(gap),
                    fmt_sig(fold)
                ),
            )),
            Ok((sin_mu, at)) => {
                let min = MIN_TRANSMISSION_DEG.to_radians().sin();
                if sin_mu < min {
                    let mu = sin_mu.asin().to_degrees();
                    return Err(invalid(
                        "crank.length",
                        &l1,
                        &format!(
                            "the transmission angle comes within {} deg of a toggle (coupler and rocker collinear) at theta1 = {}; it must stay at least {MIN_TRANSMISSION_DEG} deg away",
                            fmt_sig(mu),
                            if at == 0.0 { "0" } else { "pi" }
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}
