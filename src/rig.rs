//! Rig description: every physical and numerical parameter of one simulation.
//!
//! A rig is read from TOML (`experiments/rigs/*.toml`), may be overridden with
//! `--set dotted.key=value`, and is checked by [`Rig::validate`] before any
//! model is built. All quantities are SI (m, kg, s, rad, N, Pa).
//!
//! Fields marked *quirk* exist to reproduce the published Simeon benchmark
//! (`shared/reference/simeon-crank.md`) digit for digit; their defaults are the
//! physically consistent choice.

use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// A rig field that failed validation or parsing: names the field, the value and the rule.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum RigError {
    #[error("{field} = {value}: {rule}")]
    Invalid {
        field: String,
        value: String,
        rule: String,
    },
    /// A field outside its own admissible range (whatever the other fields are): a
    /// range any design variable's bounds must lie in.
    #[error("{field} = {value}: {rule}")]
    Range {
        field: String,
        value: String,
        rule: String,
    },
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    #[error("--set {assignment}: {reason}")]
    Override { assignment: String, reason: String },
}

impl RigError {
    /// The same error with rig fields named as an experiment addresses them
    /// (`rig.rod.height`, `--set rig.rod={...}`).
    pub fn in_experiment(&self) -> RigError {
        match self.clone() {
            RigError::Invalid { field, value, rule } if !field.starts_with("rig.") => {
                RigError::Invalid {
                    field: format!("rig.{field}"),
                    value,
                    rule: prefix_fields(&rule),
                }
            }
            RigError::Range { field, value, rule } if !field.starts_with("rig.") => {
                RigError::Range {
                    field: format!("rig.{field}"),
                    value,
                    rule: prefix_fields(&rule),
                }
            }
            RigError::Override { assignment, reason } if !assignment.starts_with("rig.") => {
                RigError::Override {
                    assignment: format!("rig.{assignment}"),
                    reason,
                }
            }
            other => other,
        }
    }
}

/// Rig field names mentioned in a rule (`simulation.substeps >= 4`), prefixed `rig.`.
fn prefix_fields(rule: &str) -> String {
    const SECTIONS: [&str; 9] = [
        "crank.",
        "rod.",
        "slider.",
        "drive.",
        "initial.",
        "simulation.",
        "coupler.",
        "rocker.",
        "ground.",
    ];
    let mut out = String::with_capacity(rule.len() + 16);
    let mut rest = rule;
    while let Some(c) = rest.chars().next() {
        let at_word = out.is_empty() || out.ends_with([' ', '(', '"', '`']);
        if at_word && SECTIONS.iter().any(|s| rest.starts_with(s)) {
            out.push_str("rig.");
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> RigError {
    RigError::Invalid {
        field: field.to_string(),
        value: value.to_string(),
        rule: rule.to_string(),
    }
}

/// Rigid crank, pivoted at the origin (paper Fig. 1, body 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Crank {
    /// Crank length l1 in m (no default).
    pub length: f64,
    /// Mass per unit length in kg/m; the crank mass is `mass_per_length * length` (default: 2.4).
    #[serde(default = "default_crank_mass_per_length")]
    pub mass_per_length: f64,
    /// Moment of inertia about the pivot in kg m^2 (default: none, meaning m1 l1^2 / 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
}

fn default_crank_mass_per_length() -> f64 {
    2.4 // Simeon benchmark: M1 = 0.36 kg for L1 = 0.15 m
}

/// Flexible connecting rod: Euler-Bernoulli beam in a floating frame (paper eq. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rod {
    /// Rod length l2 in m (no default).
    pub length: f64,
    /// Density in kg/m^3 (default: 7870, steel as in the Simeon benchmark).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Young's modulus in Pa (default: 2.0e11).
    #[serde(default = "default_youngs_modulus")]
    pub youngs_modulus: f64,
    /// Section width b in m (default: 0.008).
    #[serde(default = "default_section")]
    pub width: f64,
    /// Section height h in m, the bending thickness (default: 0.008).
    #[serde(default = "default_section")]
    pub height: f64,
    /// Number N of lateral modes sin(i pi s / l2), 1..=8 (default: 2).
    #[serde(default = "default_lateral_modes")]
    pub lateral_modes: usize,
    /// Axial field: 2-node quadratic ansatz of the Simeon benchmark (default: false).
    #[serde(default)]
    pub axial: bool,
    /// Geometric (axial-force) stiffening from quasi-static axial equilibrium (default: false).
    #[serde(default)]
    pub geometric_stiffening: bool,
    /// Model of the geometric stiffening, used only when `geometric_stiffening = true`:
    /// `rigid`: geometric stiffness from the axial force of the rigidly moving rod;
    /// `nonlinear`: inextensible rod with the foreshortening u = -1/2 int v'^2 in the
    /// kinematics and in the loop closure and the nonlinear curvature, consistent to
    /// second order in the deflection (needs `rod.axial = false`) (default: rigid).
    #[serde(default)]
    pub stiffening: Stiffening,
    /// Modal damping ratio of every elastic mode, in [0, 1) (default: 0).
    #[serde(default)]
    pub damping_ratio: f64,
    /// Moment of inertia of the rod about its crank-pin end in kg m^2
    /// (default: none, meaning the continuum value m2 l2^2 / 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// *Quirk*: factor on the axial-axial block of the elastic mass matrix (default: 1;
    /// the Simeon test set uses 15).
    #[serde(default = "one")]
    pub axial_mass_scale: f64,
    /// *Quirk*: value of pi used in the closed-form elastic integrals
    /// (default: std::f64::consts::PI; the Simeon test set uses 3.1415927).
    #[serde(default = "default_pi")]
    pub pi: f64,
}

/// Geometric-stiffening model (`rod.stiffening`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stiffening {
    /// K_g from the quasi-static axial force of the rigidly moving rod.
    #[default]
    Rigid,
    /// Second-order inextensible rod: foreshortening in the kinematics and in the loop
    /// closure, nonlinear curvature (`mechanism::nonlinear`).
    Nonlinear,
}

fn default_density() -> f64 {
    7870.0 // Simeon benchmark, steel
}
fn default_youngs_modulus() -> f64 {
    2.0e11 // Simeon benchmark E = 0.20e12 Pa
}
fn default_section() -> f64 {
    0.008 // Simeon benchmark B = H = 8 mm
}
fn default_lateral_modes() -> usize {
    2 // Simeon benchmark: two lateral modal functions
}
fn one() -> f64 {
    1.0
}
fn default_pi() -> f64 {
    std::f64::consts::PI
}

/// Slider (paper Fig. 1, body 3) moving on the x-axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slider {
    /// Slider mass as a fraction of the rod mass (default: 0.5, Simeon's M3 = M2 / 2).
    #[serde(default = "default_slider_ratio")]
    pub mass_ratio: f64,
    /// Absolute slider mass in kg; overrides `mass_ratio` when given (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
}

fn default_slider_ratio() -> f64 {
    0.5
}

impl Default for Slider {
    fn default() -> Self {
        Self {
            mass_ratio: default_slider_ratio(),
            mass: None,
        }
    }
}

/// How the crank moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveMode {
    /// Driving constraint theta1 = theta0 + omega t (paper and Simeon benchmark).
    Driven,
    /// No driving constraint; the crank starts at speed omega and moves freely.
    Free,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Driven or free crank (default: driven).
    #[serde(default = "default_drive_mode")]
    pub mode: DriveMode,
    /// Crank speed in rad/s (no default).
    pub omega: f64,
    /// Crank angle at t = 0 in rad (default: 0).
    #[serde(default)]
    pub theta0: f64,
}

fn default_drive_mode() -> DriveMode {
    DriveMode::Driven
}

/// Initial state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `rigid`: rod straight and undeformed, rigid-mechanism velocities, elastic rates zero;
    /// `explicit`: the vectors `p` and `v` below (default: rigid).
    #[serde(default = "default_initial_kind")]
    pub kind: InitialKind,
    /// Explicit positions (theta1, theta2, x, q...) (default: empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub p: Vec<f64>,
    /// Explicit velocities, same order (default: empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub v: Vec<f64>,
    /// Correct the initial velocities by an impulse in the mass metric so that they satisfy
    /// the velocity constraints; positions stay as given (default: true).
    #[serde(default = "yes")]
    pub velocity_projection: bool,
    /// Move the initial positions onto the position constraints (mass metric) before the
    /// velocity correction. Off by default: the Simeon reference keeps its published
    /// positions, which violate phi by ~2e-10 m, and the integration then preserves that
    /// residual (default: false).
    #[serde(default)]
    pub position_projection: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialKind {
    Rigid,
    Explicit,
}

fn default_initial_kind() -> InitialKind {
    InitialKind::Rigid
}

impl Default for Initial {
    fn default() -> Self {
        Self {
            kind: InitialKind::Rigid,
            p: Vec::new(),
            v: Vec::new(),
            velocity_projection: true,
            position_projection: false,
        }
    }
}

/// Which equations of motion are integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// Reduced when allowed (driven crank, no axial field; the four-bar's coupler also
    /// without geometric stiffening), augmented otherwise.
    Auto,
    /// Index-1 augmented system [M G^T; G 0] (paper eqs. 1-5).
    Augmented,
    /// Rigid coordinates in closed form; only the elastic coordinates are integrated.
    Reduced,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Adaptive Dormand-Prince 5(4) with dense output.
    Dopri5,
    /// Classical fixed-step Runge-Kutta 4.
    Rk4,
    /// Numerov's fixed-step 4th-order method: one coefficient evaluation per step. It
    /// applies to the reduced, undamped equations; elsewhere (augmented formulation,
    /// damping) the same fixed steps are taken with RK4.
    Numerov,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// End time in s (no default).
    pub t_end: f64,
    /// Number of equally spaced samples in [0, t_end], both ends included (no default).
    pub samples: usize,
    /// Equations integrated (default: auto).
    #[serde(default = "default_formulation")]
    pub formulation: Formulation,
    /// Integrator (default: dopri5).
    #[serde(default = "default_integrator")]
    pub integrator: IntegratorKind,
    /// Relative tolerance of the adaptive integrator (default: 1e-8).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance of the adaptive integrator (default: 1e-10).
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Steps per sample interval of the fixed-step integrators rk4 and numerov (default: 4).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Augmented formulation: after a step whose drift of the position constraints from
    /// their initial residual, or whose velocity constraint residual, exceeds this, project
    /// the state back (m, rad, m/s, rad/s); a negative value disables projection
    /// (default: 1e-12).
    #[serde(default = "default_projection_tolerance")]
    pub projection_tolerance: f64,
}

fn default_formulation() -> Formulation {
    Formulation::Auto
}
fn default_integrator() -> IntegratorKind {
    IntegratorKind::Dopri5
}
fn default_rtol() -> f64 {
    1e-8
}
fn default_atol() -> f64 {
    1e-10
}
fn default_substeps() -> usize {
    4
}
fn default_projection_tolerance() -> f64 {
    1e-12
}

/// One complete rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    /// Free text shown in reports (default: empty).
    #[serde(default)]
    pub name: String,
    pub crank: Crank,
    pub rod: Rod,
    #[serde(default)]
    pub slider: Slider,
    pub drive: Drive,
    /// Gravity in m/s^2 acting along -y (default: 0).
    #[serde(default)]
    pub gravity: f64,
    #[serde(default)]
    pub initial: Initial,
    pub simulation: Simulation,
}

/// The `mechanism` key of a rig file: absent or `"slider-crank"` for this rig type; a
/// four-bar rig (`"four-bar"`, [`crate::mechanism::four_bar`]) is refused here with a
/// message that says which command runs it.
fn take_mechanism(table: &mut toml::Table) -> Result<(), RigError> {
    match table.remove("mechanism") {
        None => Ok(()),
        Some(toml::Value::String(m)) if m == "slider-crank" => Ok(()),
        Some(toml::Value::String(m)) if m == "four-bar" => Err(invalid(
            "mechanism",
            "four-bar",
            "this command needs a slider-crank rig: the paper's studies and the Python simulate and responses take the slider crank only; flexcrank simulate, synth and compare also run the four-bar",
        )),
        Some(toml::Value::String(m)) => Err(invalid(
            "mechanism",
            m,
            "one of \"slider-crank\" (the default) or \"four-bar\"",
        )),
        Some(other) => Err(invalid(
            "mechanism",
            other,
            "one of \"slider-crank\" (the default) or \"four-bar\"",
        )),
    }
}

/// The range of a link's inertia field: the f64 range; the least inertia its mass and
/// modes allow is checked with the modes ([`crate::mechanism::health`]).
pub(crate) const INERTIA: (f64, f64) = (1e-12, 1e6);
pub(crate) const INERTIA_WHY: &str = "an inertia within f64 range; it must also exceed the least inertia about the pin that the link's mass and lateral modes allow";

/// Largest number of lateral modes (keeps the fixed-size systems bounded).
pub(crate) const MAX_LATERAL_MODES: usize = 8;

impl Rig {
    /// Parse a rig from TOML text, apply `--set` overrides, validate.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Self, RigError> {
        let rig: Rig = parse_table(text, overrides, take_mechanism)?;
        rig.validate()?;
        Ok(rig)
    }

    /// Read a rig file, apply overrides, validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, RigError> {
        load_file(path, |text| Self::from_toml_str(text, overrides))
    }

    /// Number of elastic coordinates: lateral modes plus 2 axial nodes when enabled.
    pub fn elastic_dofs(&self) -> usize {
        self.rod.lateral_modes + if self.rod.axial { 2 } else { 0 }
    }

    /// The formulation actually used after resolving `auto`.
    pub fn resolved_formulation(&self) -> Formulation {
        match self.simulation.formulation {
            Formulation::Auto if self.reduced_allowed() => Formulation::Reduced,
            Formulation::Auto => Formulation::Augmented,
            f => f,
        }
    }

    fn reduced_allowed(&self) -> bool {
        self.drive.mode == DriveMode::Driven
            && !self.rod.axial
            && self.initial.kind == InitialKind::Rigid
    }

    /// Check every field against its admissible range (README "Rig files" lists each
    /// range with its reason); the error names the field, its value and the rule.
    /// Ranges that depend on the model (stability of the fixed-step integrators, memory
    /// and time of a run) are checked by [`crate::mechanism::health::check_run`].
    pub fn validate(&self) -> Result<(), RigError> {
        self.validate_geometry()?;
        self.validate_drive()?;
        self.validate_simulation()?;
        self.validate_models()?;
        self.validate_initial()
    }

    fn validate_geometry(&self) -> Result<(), RigError> {
        let (c, r) = (&self.crank, &self.rod);
        for (field, v) in [("crank.length", c.length), ("rod.length", r.length)] {
            check_range(field, v, LENGTH, "m", LENGTH_WHY)?;
        }
        if c.length >= r.length {
            return Err(invalid(
                "crank.length",
                fmt_num(c.length),
                &format!(
                    "must be smaller than rod.length = {} so that the crank can turn",
                    fmt_num(r.length)
                ),
            ));
        }
        check_range(
            "crank.mass_per_length",
            c.mass_per_length,
            (0.0, 1e5),
            "kg/m",
            "from massless to 100 t/m: keeps the crank's inertia within f64 range",
        )?;
        check_range(
            "rod.density",
            r.density,
            (1.0, 1e5),
            "kg/m^3",
            "from foams (~10) to beyond osmium (22590): keeps the rod mass within f64 range",
        )?;
        check_range("rod.youngs_modulus", r.youngs_modulus, (1e5, 1e18), "Pa",
            "from soft rubber (~1e6) to 1e6 x steel (the rigid-limit check); outside it the modal frequencies leave the range the integrators can follow")?;
        for (field, v) in [("rod.width", r.width), ("rod.height", r.height)] {
            check_range(field, v, (1e-5, 1.0), "m",
                "a section between 10 um and 1 m: keeps the rod mass, E I and the modal frequencies within f64 range")?;
        }
        for (field, v) in [("crank.inertia", c.inertia), ("rod.inertia", r.inertia)] {
            if let Some(v) = v {
                check_range(field, v, INERTIA, "kg m^2", INERTIA_WHY)?;
            }
        }
        check_range("rod.axial_mass_scale", r.axial_mass_scale, (1e-3, 1e3), "",
            "quirk factor (Simeon: 15); outside it the axial mass block makes the mass matrix singular in f64")?;
        check_range(
            "rod.pi",
            r.pi,
            (3.1, 3.2),
            "",
            "quirk: a rounding of pi (Simeon: 3.1415927), nothing else",
        )?;
        self.validate_slider()
    }

    /// The slider coordinate x carries only the slider's mass (the rod's far end moves
    /// with it through the constraints): with m3 = 0 the mass matrix is singular and the
    /// multipliers, hence the force columns, are undefined. So m3 / m2 >= 1e-6.
    fn validate_slider(&self) -> Result<(), RigError> {
        const WHY: &str = "the slider coordinate x carries only the slider's mass: a massless slider makes the mass matrix singular and the pin forces undefined";
        match self.slider.mass {
            None => check_range(
                "slider.mass_ratio",
                self.slider.mass_ratio,
                SLIDER_RATIO,
                "",
                WHY,
            ),
            Some(m) => {
                check_range("slider.mass", m, (1e-12, 1e6), "kg", WHY)?;
                let m2 = self.rod.density * self.rod.width * self.rod.height * self.rod.length;
                if m / m2 < SLIDER_RATIO.0 || m / m2 > SLIDER_RATIO.1 {
                    return Err(invalid(
                        "slider.mass",
                        fmt_num(m),
                        &format!(
                            "must lie in [1e-6, 1e3] x the rod mass {} kg: {WHY}",
                            fmt_num(m2)
                        ),
                    ));
                }
                Ok(())
            }
        }
    }

    fn validate_drive(&self) -> Result<(), RigError> {
        check_range("drive.omega", self.drive.omega, (-1e4, 1e4), "rad/s",
            "|omega| <= 1e4 rad/s (95,000 rpm): beyond it the rigid-crank, small-deflection model is meaningless")?;
        check_range("drive.theta0", self.drive.theta0, (-1e4, 1e4), "rad",
            "|theta0| <= 1e4 rad: larger angles lose the precision of sin and cos (a 1e308 angle has no digits left)")?;
        check_range(
            "gravity",
            self.gravity,
            (-1e4, 1e4),
            "m/s^2",
            "|g| <= 1e4 m/s^2 (1000 g)",
        )?;
        check_below_critical("rod.damping_ratio", self.rod.damping_ratio)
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
                    "the crank angle would reach {} rad; it must stay below 1e6 rad (|theta0| + |omega| t_end) so that sin and cos keep 10 digits",
                    fmt_num(turn)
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
        if s.substeps == 0 {
            return Err(invalid("simulation.substeps", 0, "must be at least 1"));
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
            "an absolute error floor above f64 underflow (the elastic coordinates start at 0)",
        )?;
        let tol = s.projection_tolerance;
        check_finite("simulation.projection_tolerance", tol)?;
        if tol > PROJECTION_MAX {
            return Err(invalid(
                "simulation.projection_tolerance",
                fmt_num(tol),
                "must be at most 1e-6 (a negative value disables projection): a larger drift would exceed the residual tolerance 1e-6 x rod.length",
            ));
        }
        Ok(())
    }

    fn validate_models(&self) -> Result<(), RigError> {
        if !(1..=MAX_LATERAL_MODES).contains(&self.rod.lateral_modes) {
            return Err(invalid(
                "rod.lateral_modes",
                self.rod.lateral_modes,
                &format!("must be an integer in 1..={MAX_LATERAL_MODES}"),
            ));
        }
        if self.rod.geometric_stiffening && self.drive.mode != DriveMode::Driven {
            return Err(invalid(
                "rod.geometric_stiffening",
                true,
                "needs drive.mode = \"driven\" (the axial force follows the driven rigid motion)",
            ));
        }
        if self.rod.geometric_stiffening
            && self.rod.stiffening == Stiffening::Nonlinear
            && self.rod.axial
        {
            return Err(invalid(
                "rod.stiffening",
                "nonlinear",
                "needs rod.axial = false (the nonlinear model has its own axial kinematics)",
            ));
        }
        if self.simulation.formulation == Formulation::Reduced && !self.reduced_allowed() {
            return Err(invalid(
                "simulation.formulation",
                "reduced",
                "needs drive.mode = \"driven\", rod.axial = false and initial.kind = \"rigid\"",
            ));
        }
        Ok(())
    }

    fn validate_initial(&self) -> Result<(), RigError> {
        if self.initial.kind != InitialKind::Explicit {
            // a state given but not used is a contradiction, not a default
            for (field, vec) in [
                ("initial.p", &self.initial.p),
                ("initial.v", &self.initial.v),
            ] {
                if !vec.is_empty() {
                    return Err(invalid(
                        field,
                        format!("[{} values]", vec.len()),
                        "is given, but initial.kind = \"rigid\" starts from the rigid mechanism's state and would ignore it: set initial.kind = \"explicit\" or leave it out",
                    ));
                }
            }
            return Ok(());
        }
        let n = 3 + self.elastic_dofs();
        for (field, vec) in [
            ("initial.p", &self.initial.p),
            ("initial.v", &self.initial.v),
        ] {
            if vec.len() != n {
                return Err(invalid(
                    field,
                    format!("[{} values]", vec.len()),
                    &format!(
                        "must have {n} values (theta1, theta2, x, then the elastic coordinates)"
                    ),
                ));
            }
            if let Some(bad) = vec.iter().find(|v| !v.is_finite() || v.abs() > 1e6) {
                return Err(invalid(
                    field,
                    fmt_num(*bad),
                    "every value must be finite with |value| <= 1e6 (SI)",
                ));
            }
        }
        Ok(())
    }
}

/// Admissible lengths l1, l2 (m).
pub(crate) const LENGTH: (f64, f64) = (1e-4, 100.0);
const LENGTH_WHY: &str =
    "a mechanism between 0.1 mm and 100 m: keeps masses (~l), inertias (~l^3) and modal frequencies (~1/l^2) within f64 range";
/// Admissible slider-to-rod mass ratio m3 / m2.
pub(crate) const SLIDER_RATIO: (f64, f64) = (1e-6, 1e3);
/// Largest projection tolerance; the residual tolerance of a run is 1e-6 x l2.
pub(crate) const PROJECTION_MAX: f64 = 1e-6;

/// A number in short form: plain decimals for 1e-4 <= |v| < 1e6, scientific otherwise
/// (`1e-299`, not 300 digits).
pub(crate) fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A computed value (a sum of lengths, an angle, a frequency) in a message: 6
/// significant digits (no rounding noise such as 0.40480000000000005), as [`fmt_num`]
/// prints them.
pub(crate) fn fmt_sig(v: f64) -> String {
    fmt_num(format!("{v:.5e}").parse().unwrap_or(v))
}

pub(crate) fn check_finite(field: &str, v: f64) -> Result<(), RigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(out_of_range(field, v, "must be a finite number"))
    }
}

/// A [`RigError::Range`]: `v` is outside the field's own range.
fn out_of_range(field: &str, v: impl std::fmt::Display, rule: &str) -> RigError {
    RigError::Range {
        field: field.to_string(),
        value: v.to_string(),
        rule: rule.to_string(),
    }
}

/// `v` must be finite and lie in the closed interval `range` (unit `unit`, reason `why`).
pub(crate) fn check_range(
    field: &str,
    v: f64,
    range: (f64, f64),
    unit: &str,
    why: &str,
) -> Result<(), RigError> {
    check_finite(field, v)?;
    if v >= range.0 && v <= range.1 && !(range.0 > 0.0 && v <= 0.0) {
        return Ok(()); // the hot path (every GA design is validated): no formatting
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let admissible = format!("[{}, {}]{unit}", fmt_num(range.0), fmt_num(range.1));
    let rule = if range.0 > 0.0 && v <= 0.0 {
        format!("must be positive (admissible: {admissible}; {why})")
    } else if range.0 == 0.0 && v < 0.0 {
        format!("must be zero or positive (admissible: {admissible}; {why})")
    } else {
        format!("must lie in {admissible}: {why}")
    };
    Err(out_of_range(field, fmt_num(v), &rule))
}

/// A modal damping ratio in [0, 1): below critical damping (the modal step assumes it).
pub(crate) fn check_below_critical(field: &str, v: f64) -> Result<(), RigError> {
    if (0.0..1.0).contains(&v) {
        return Ok(());
    }
    let rule = "must lie in [0, 1): a modal damping ratio below critical";
    Err(out_of_range(field, fmt_num(v), rule))
}

/// Apply one `dotted.key=value` assignment to a parsed TOML table. The value is read as
/// a TOML value (number, boolean, array) and otherwise as a plain string. Unknown keys are
/// caught when the table is deserialised (every section denies unknown fields).
pub(crate) fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), RigError> {
    let fail = |reason: &str| RigError::Override {
        assignment: assignment.to_string(),
        reason: reason.to_string(),
    };
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| fail("expected KEY=VALUE"))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(fail(
            "the key must be a dotted field name such as rod.length",
        ));
    }
    let value = parse_value(raw);
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut node = table;
    let mut parts = parts.into_iter().peekable();
    let mut above = String::new();
    while let Some(part) = parts.next() {
        above = if above.is_empty() {
            part.to_string()
        } else {
            format!("{above}.{part}")
        };
        let entry = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = match entry {
            toml::Value::Table(t) => t,
            // `design.1.bounds`: a table of an array of tables, by its index from 0
            toml::Value::Array(items) if items.iter().all(toml::Value::is_table) => {
                let n = items.len();
                let index = match parts.peek() {
                    Some(_) => parts.next(),
                    None => Some(last),
                };
                let slot =
                    index.and_then(|i| i.parse::<usize>().ok().filter(|n| n.to_string() == i));
                let Some(toml::Value::Table(t)) = slot.and_then(|i| items.get_mut(i)) else {
                    return Err(fail(&format!(
                        "`{above}` is a list of {n} tables: name one by its index, 0 to {} ({above}.0.FIELD=VALUE)",
                        n.saturating_sub(1)
                    )));
                };
                if index == Some(last) {
                    // `design.0={bounds = [...]}` merges into that table
                    let toml::Value::Table(new) = value else {
                        return Err(fail(&format!(
                            "`{above}.{last}` is a table: set one of its fields ({above}.{last}.FIELD=VALUE) or give a table {{FIELD = VALUE, ...}}"
                        )));
                    };
                    merge(t, new);
                    return Ok(());
                }
                t
            }
            _ => return Err(fail(&format!("`{above}` is not a section"))),
        };
    }
    match (node.get_mut(last), value) {
        // `--set rod={length=0.3}` changes rod.length and keeps the other rod fields.
        (Some(toml::Value::Table(existing)), toml::Value::Table(new)) => merge(existing, new),
        (Some(toml::Value::Table(_)), _) => {
            return Err(fail(&format!(
                "`{key}` is a section: set one of its fields ({key}.FIELD=VALUE) or give a table {{FIELD = VALUE, ...}}"
            )))
        }
        (_, value) => {
            node.insert(last.to_string(), value);
        }
    }
    Ok(())
}

/// Parse a rig's TOML `text`, apply `overrides` (in order), let `prepare` take keys that
/// are not fields (the `mechanism`), deserialise. A value that does not deserialise is
/// blamed on the `--set` that wrote it, else on the file (`<rig>`; [`load_file`] names
/// it).
pub(crate) fn parse_table<T: serde::de::DeserializeOwned>(
    text: &str,
    overrides: &[String],
    prepare: impl FnOnce(&mut toml::Table) -> Result<(), RigError>,
) -> Result<T, RigError> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| RigError::File {
        path: "<rig>".into(),
        reason: syntax_error(text, &e),
    })?;
    let own = table.get("mechanism").cloned();
    let own = own
        .as_ref()
        .and_then(toml::Value::as_str)
        .unwrap_or("slider-crank");
    for assignment in overrides {
        let changes_mechanism = assignment.split_once('=').is_some_and(|(k, v)| {
            k.trim() == "mechanism" && parse_value(v.trim()).as_str() != Some(own)
        });
        if changes_mechanism {
            return Err(RigError::Override {
                assignment: assignment.clone(),
                reason: "the mechanism is the rig file's own (each mechanism has its own fields): choose a rig file of that mechanism, such as experiments/rigs/four-bar.toml".into(),
            });
        }
        apply_override(&mut table, assignment)?;
    }
    prepare(&mut table)?;
    serde_path_to_error::deserialize(table).map_err(|e| {
        let reason = describe(&e);
        match overrides
            .iter()
            .rev()
            .find(|a| wrote(a, &e.path().to_string()))
        {
            Some(a) => RigError::Override {
                assignment: a.clone(),
                reason,
            },
            None => RigError::File {
                path: "<rig>".into(),
                reason,
            },
        }
    })
}

/// Whether the `--set` `assignment` wrote the value at the deserialiser's `path`
/// (`rod.width`, `initial.p[2]`; a table value writes each of its leaves).
pub(crate) fn wrote(assignment: &str, path: &str) -> bool {
    let Some((key, raw)) = assignment.split_once('=') else {
        return false;
    };
    let mut leaves = Vec::new();
    collect_leaves(
        key.trim().to_string(),
        &parse_value(raw.trim()),
        &mut leaves,
    );
    // `design[0].bounds` is the key `design.0.bounds`; a path above a leaf is a table
    // the assignment created or left incomplete (`foo.bar=1`: unknown field `foo`)
    let path = path.replace('[', ".").replace(']', "");
    let within = |a: &str, b: &str| {
        a.strip_prefix(b)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
    };
    leaves
        .iter()
        .any(|leaf| within(&path, leaf) || within(leaf, &path))
}

/// The dotted keys a value writes: itself, or each leaf of a table (none for `{}`).
fn collect_leaves(key: String, value: &toml::Value, out: &mut Vec<String>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                collect_leaves(format!("{key}.{k}"), v, out);
            }
        }
        _ => out.push(key),
    }
}

/// Read a rig file (at most [`crate::io::MAX_TOML_BYTES`]) and `parse` it; errors
/// of the text are named by the file's path.
pub(crate) fn load_file<T>(
    path: &Path,
    parse: impl FnOnce(&str) -> Result<T, RigError>,
) -> Result<T, RigError> {
    let text =
        crate::io::read_input_to_string("rig", path, crate::io::MAX_TOML_BYTES).map_err(|e| {
            RigError::File {
                path: format!("{} = {}", e.field, e.value),
                reason: e.rule,
            }
        })?;
    parse(&text).map_err(|e| match e {
        RigError::File { reason, .. } => RigError::File {
            path: path.display().to_string(),
            reason,
        },
        other => other,
    })
}

/// Merge `new` into `existing`, section by section (values of `new` win).
fn merge(existing: &mut toml::Table, new: toml::Table) {
    for (k, v) in new {
        match (existing.get_mut(&k), v) {
            (Some(toml::Value::Table(e)), toml::Value::Table(n)) => merge(e, n),
            (_, v) => {
                existing.insert(k, v);
            }
        }
    }
}

/// One line for a TOML syntax error: line, column, the key at that place (with its
/// section) and the parser's message.
pub(crate) fn syntax_error(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return e.message().to_string();
    };
    let at = span.start.min(text.len());
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    let line_text = text[line_start..].lines().next().unwrap_or("");
    let section = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let place = match (section, key) {
        (Some(s), Some(k)) if !line_text.trim_start().starts_with('[') => {
            format!(", key `{s}.{k}`")
        }
        (None, Some(k)) => format!(", key `{k}`"),
        (Some(s), _) => format!(", section `{s}`"),
        _ => String::new(),
    };
    let message = e.message().lines().next().unwrap_or("").trim().to_string();
    format!("line {line}, column {column}{place}: TOML syntax error: {message}")
}

/// "field: message" for a deserialisation error, naming the dotted path, with the
/// deserialiser's type names in plain words ([`plain_types`]).
pub(crate) fn describe(e: &serde_path_to_error::Error<toml::de::Error>) -> String {
    let path = e.path().to_string();
    let msg = plain_types(e.inner().message());
    if path.is_empty() || path == "." {
        msg
    } else {
        format!("{path}: {msg}")
    }
}

/// A deserialiser's message with the Rust type names it expects in plain words:
/// "expected f64" reads "expected a number", "expected usize" (and the other unsigned
/// integer types) "expected a whole number (0 or more)", "expected i64" "expected a
/// whole number", "floating point `1.5`" "the number `1.5`", and "there are no
/// fields" (a table kind without fields given one) "this kind takes no other field".
pub(crate) fn plain_types(msg: &str) -> String {
    const WORDS: [(&str, &str); 11] = [
        // a kind of table without fields (`kind = "random"`) given one
        ("there are no fields", "this kind takes no other field"),
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected usize", "expected a whole number (0 or more)"),
        ("expected u64", "expected a whole number (0 or more)"),
        ("expected u32", "expected a whole number (0 or more)"),
        ("expected u16", "expected a whole number (0 or more)"),
        ("expected u8", "expected a whole number (0 or more)"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("floating point `", "the number `"),
    ];
    let mut out = msg.to_string();
    for (from, to) in WORDS {
        let mut at = 0;
        while let Some(i) = out[at..].find(from) {
            let start = at + i;
            let end = start + from.len();
            // a whole word only: "expected u8" is not the start of "expected u80"
            let whole =
                from.ends_with('`') || !out[end..].starts_with(|c: char| c.is_ascii_alphanumeric());
            if whole {
                out.replace_range(start..end, to);
                at = start + to.len();
            } else {
                at = end;
            }
        }
    }
    out
}

fn parse_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}
