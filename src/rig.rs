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
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    #[error("--set {assignment}: {reason}")]
    Override { assignment: String, reason: String },
}

fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> RigError {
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
    /// Reduced when allowed (driven crank, no axial field), augmented otherwise.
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

/// Largest number of lateral modes (keeps the fixed-size systems bounded).
pub const MAX_LATERAL_MODES: usize = 8;

impl Rig {
    /// Parse a rig from TOML text, apply `--set` overrides, validate.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Self, RigError> {
        let mut value: toml::Table = text.parse().map_err(|e: toml::de::Error| RigError::File {
            path: "<rig>".into(),
            reason: e.message().to_string(),
        })?;
        for assignment in overrides {
            apply_override(&mut value, assignment)?;
        }
        let rig: Rig = serde_path_to_error::deserialize(value).map_err(|e| RigError::File {
            path: "<rig>".into(),
            reason: describe(&e),
        })?;
        rig.validate()?;
        Ok(rig)
    }

    /// Read a rig file, apply overrides, validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, RigError> {
        let text = std::fs::read_to_string(path).map_err(|e| RigError::File {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, overrides).map_err(|e| match e {
            RigError::File { reason, .. } => RigError::File {
                path: path.display().to_string(),
                reason,
            },
            other => other,
        })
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

    /// Check every field; the error names the field, its value and the rule.
    pub fn validate(&self) -> Result<(), RigError> {
        let positive = [
            ("crank.length", self.crank.length),
            ("rod.length", self.rod.length),
            ("rod.density", self.rod.density),
            ("rod.youngs_modulus", self.rod.youngs_modulus),
            ("rod.width", self.rod.width),
            ("rod.height", self.rod.height),
            ("rod.axial_mass_scale", self.rod.axial_mass_scale),
            ("rod.pi", self.rod.pi),
            ("simulation.t_end", self.simulation.t_end),
            ("simulation.rtol", self.simulation.rtol),
            ("simulation.atol", self.simulation.atol),
        ];
        for (field, v) in positive {
            check_positive(field, v)?;
        }
        let non_negative = [
            ("crank.mass_per_length", self.crank.mass_per_length),
            ("slider.mass_ratio", self.slider.mass_ratio),
            ("rod.damping_ratio", self.rod.damping_ratio),
        ];
        for (field, v) in non_negative {
            check_non_negative(field, v)?;
        }
        for (field, v) in [
            ("crank.inertia", self.crank.inertia),
            ("rod.inertia", self.rod.inertia),
        ] {
            if let Some(v) = v {
                check_positive(field, v)?;
            }
        }
        if let Some(m) = self.slider.mass {
            check_non_negative("slider.mass", m)?;
        }
        check_finite("drive.omega", self.drive.omega)?;
        check_finite("drive.theta0", self.drive.theta0)?;
        check_finite("gravity", self.gravity)?;
        check_finite(
            "simulation.projection_tolerance",
            self.simulation.projection_tolerance,
        )?;
        if self.crank.length >= self.rod.length {
            return Err(invalid(
                "crank.length",
                self.crank.length,
                &format!(
                    "must be smaller than rod.length = {} so that the crank can turn",
                    self.rod.length
                ),
            ));
        }
        if self.rod.damping_ratio >= 1.0 {
            return Err(invalid(
                "rod.damping_ratio",
                self.rod.damping_ratio,
                "must lie in [0, 1)",
            ));
        }
        if !(1..=MAX_LATERAL_MODES).contains(&self.rod.lateral_modes) {
            return Err(invalid(
                "rod.lateral_modes",
                self.rod.lateral_modes,
                &format!("must be an integer in 1..={MAX_LATERAL_MODES}"),
            ));
        }
        if self.simulation.samples < 2 {
            return Err(invalid(
                "simulation.samples",
                self.simulation.samples,
                "must be at least 2",
            ));
        }
        if self.simulation.substeps == 0 {
            return Err(invalid("simulation.substeps", 0, "must be at least 1"));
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
        self.validate_initial()
    }

    fn validate_initial(&self) -> Result<(), RigError> {
        if self.initial.kind != InitialKind::Explicit {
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
            if let Some(bad) = vec.iter().find(|v| !v.is_finite()) {
                return Err(invalid(field, bad, "every value must be finite"));
            }
        }
        Ok(())
    }
}

fn check_finite(field: &str, v: f64) -> Result<(), RigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, v, "must be a finite number"))
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), RigError> {
    check_finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must be positive"))
    }
}

fn check_non_negative(field: &str, v: f64) -> Result<(), RigError> {
    check_finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must be zero or positive"))
    }
}

/// Apply one `dotted.key=value` assignment to a parsed TOML table. The value is read as
/// a TOML value (number, boolean, array) and otherwise as a plain string. Unknown keys are
/// caught when the table is deserialised (every section denies unknown fields).
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), RigError> {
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
    let last = parts.pop().expect("split yields at least one part");
    let mut node = table;
    for part in parts {
        let entry = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = entry
            .as_table_mut()
            .ok_or_else(|| fail(&format!("`{part}` is not a section")))?;
    }
    node.insert(last.to_string(), value);
    Ok(())
}

/// "field: message" for a deserialisation error, naming the dotted path.
pub fn describe(e: &serde_path_to_error::Error<toml::de::Error>) -> String {
    let path = e.path().to_string();
    let msg = e.inner().message().to_string();
    if path.is_empty() || path == "." {
        msg
    } else {
        format!("{path}: {msg}")
    }
}

fn parse_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}
