//! The four-bar study file, `experiments/studies/four-bar.toml`: what `reproduce` runs
//! for the report section on the second mechanism, declared as data (the rig, the
//! synthesis experiments, their seeds and the tolerance of "recovered", the validation's
//! energy check and peer goal, the experiment of the optimiser comparison, its
//! overrides, instances and budget). Paths are relative to the file; every field is
//! checked on load, and an error names it, its value and the rule.
//!
//! ```toml
//! study = "four-bar"
//! rig = "../rigs/four-bar.toml"
//! experiments = ["../four-bar/lengths-reduced.toml"]
//! seeds = 2                          # synthesis runs per experiment: seeds 0..seeds-1
//! recovered_relative = 1e-6          # "recovered": every variable within this of the truth
//! [validation]
//! energy_span_s = 0.03               # the energy balance over [0, span]
//! energy_samples = 4801
//! peer_goal = 0.001                  # validated: within 0.1 % RMS of the preset's peer curves
//! [comparison]
//! experiment = "../four-bar/lengths-reduced.toml"
//! set = ['rig_set=["simulation.t_end=0.03", "simulation.samples=301"]']
//! seeds = 3                          # instances 0..seeds-1 per method
//! budget = 40                        # simulations per run
//! [[peer]]                           # an FE peer curve: t, w_mid, theta3
//! name = "preset, 250 rpm"
//! curve = "../../golden/peer/four-bar/preset_250rpm.csv"
//! set = ["drive.omega=26.17993877991494"]
//! [landscape]                        # optional: cost over 2-D slices through the reference
//! points = 13                        # grid points per axis, over the experiment's bounds
//! [[landscape.slice]]
//! experiment = "../four-bar/lengths-reduced.toml"
//! axes = ["crank.length", "coupler.length"]   # x, y; the other variables at the reference
//! ```

use crate::experiment::{invalid, ExperimentError};
use crate::io::MAX_TOML_BYTES;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest number of synthesis seeds or comparison instances.
const MAX_SEEDS: u64 = 1000;
/// Largest comparison budget (simulations per run).
const MAX_BUDGET: u64 = 100_000;
/// Largest landscape grid (points per axis).
pub(crate) const MAX_LANDSCAPE_POINTS: usize = 401;

/// The file, as written (paths resolved against it by [`FourBarStudy::load`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FourBarStudy {
    /// The kind of study: `"four-bar"`.
    pub study: String,
    /// The four-bar rig the section describes and validates.
    pub rig: PathBuf,
    /// The synthesis experiments, each run with its own method at every seed.
    pub experiments: Vec<PathBuf>,
    /// Synthesis runs per experiment: seeds 0..seeds-1.
    pub seeds: u64,
    /// A synthesis run recovers its reference when every design variable lies within
    /// this relative error of it.
    pub recovered_relative: f64,
    pub validation: FourBarValidation,
    pub comparison: FourBarComparison,
    /// The converged nonlinear FE peer's curves the rig is compared with.
    pub peer: Vec<PeerCase>,
    /// The cost over 2-D slices of design spaces (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub landscape: Option<FourBarLandscape>,
}

/// `[validation]`: the energy-balance check of the rig (undamped, RK4 at 2 steps per
/// sample) over [0, `energy_span_s`] with `energy_samples` samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FourBarValidation {
    pub energy_span_s: f64,
    pub energy_samples: usize,
    /// The preset is validated when its coupler midpoint deflection lies within this
    /// relative RMS gap of every preset peer curve's.
    pub peer_goal: f64,
}

/// `[landscape]`: the synthesis cost of an experiment (its identification's cost, as
/// its synthesis minimises it) on a grid over two of its design variables, the others
/// at their references.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FourBarLandscape {
    /// Grid points per axis, evenly spaced from the lower to the upper bound.
    pub points: usize,
    /// The slices, in the report's order.
    pub slice: Vec<LandscapeSlice>,
}

/// `[[landscape.slice]]`: one 2-D slice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LandscapeSlice {
    pub experiment: PathBuf,
    /// The two design variables varied, x then y (keys of the experiment's design).
    pub axes: Vec<String>,
}

/// `[[peer]]`: one curve of the FE peer (`t, w_mid, theta3` on the rig's sample times)
/// and the rig overrides that make the engine's design and speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PeerCase {
    /// Short name shown in the report (e.g. `preset, 500 rpm`).
    pub name: String,
    pub curve: PathBuf,
    #[serde(default)]
    pub set: Vec<String>,
}

/// `[comparison]`: every registry method at an equal budget on one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FourBarComparison {
    pub experiment: PathBuf,
    /// `--set` overrides of that experiment (default: none).
    #[serde(default)]
    pub set: Vec<String>,
    /// Problem instances 0..seeds-1 per method.
    pub seeds: u64,
    /// Simulations per run.
    pub budget: u64,
}

impl FourBarStudy {
    /// Read, check and resolve the file at `path`.
    pub(crate) fn load(path: &Path) -> Result<Self, ExperimentError> {
        let text = crate::io::read_input_to_string("study file", path, MAX_TOML_BYTES)?;
        let field = |f: &str| format!("{}: {f}", path.display());
        let mut s: FourBarStudy =
            super::from_toml(&text).map_err(|e| invalid(&field("file"), "(toml)", e.trim()))?;
        if s.study != "four-bar" {
            return Err(invalid(&field("study"), &s.study, "must be \"four-bar\""));
        }
        if s.experiments.is_empty() {
            return Err(invalid(
                &field("experiments"),
                "[]",
                "names at least one experiment",
            ));
        }
        for (name, v, max) in [
            ("seeds", s.seeds, MAX_SEEDS),
            ("comparison.seeds", s.comparison.seeds, MAX_SEEDS),
            ("comparison.budget", s.comparison.budget, MAX_BUDGET),
        ] {
            if !(1..=max).contains(&v) {
                return Err(invalid(&field(name), v, &format!("must lie in 1..={max}")));
            }
        }
        if !(s.recovered_relative > 0.0 && s.recovered_relative < 1.0) {
            return Err(invalid(
                &field("recovered_relative"),
                crate::rig::fmt_num(s.recovered_relative),
                "must be a relative error in (0, 1)",
            ));
        }
        let v = &s.validation;
        if !(v.energy_span_s > 0.0 && v.energy_span_s <= 10.0) {
            return Err(invalid(
                &field("validation.energy_span_s"),
                crate::rig::fmt_num(v.energy_span_s),
                "must be a span in (0, 10] s",
            ));
        }
        if !(v.peer_goal > 0.0 && v.peer_goal < 1.0) {
            return Err(invalid(
                &field("validation.peer_goal"),
                crate::rig::fmt_num(v.peer_goal),
                "must be a relative RMS gap in (0, 1)",
            ));
        }
        if !(3..=200_001).contains(&v.energy_samples) {
            return Err(invalid(
                &field("validation.energy_samples"),
                v.energy_samples,
                "must lie in 3..=200001",
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        s.rig = dir.join(&s.rig);
        for e in &mut s.experiments {
            *e = dir.join(&*e);
        }
        s.comparison.experiment = dir.join(&s.comparison.experiment);
        for c in &mut s.peer {
            c.curve = dir.join(&c.curve);
        }
        for c in s.landscape.iter_mut().flat_map(|l| &mut l.slice) {
            c.experiment = dir.join(&c.experiment);
        }
        let curves = s.peer.iter().map(|c| &c.curve);
        let slices = s.landscape.iter().flat_map(|l| &l.slice);
        for p in s
            .experiments
            .iter()
            .chain([&s.rig, &s.comparison.experiment])
            .chain(curves)
            .chain(slices.map(|c| &c.experiment))
        {
            if !p.is_file() {
                return Err(invalid(
                    &field("experiments"),
                    p.display(),
                    "must name an existing file (relative to the study file)",
                ));
            }
        }
        if let Some(l) = &s.landscape {
            check_landscape(l, &field)?;
        }
        Ok(s)
    }
}

/// The landscape's grid and slices: each slice names two distinct design variables of
/// its experiment, and every variable of that experiment has a reference (the slice
/// passes through it).
fn check_landscape(
    l: &FourBarLandscape,
    field: &dyn Fn(&str) -> String,
) -> Result<(), ExperimentError> {
    if !(2..=MAX_LANDSCAPE_POINTS).contains(&l.points) {
        return Err(invalid(
            &field("landscape.points"),
            l.points,
            &format!("must lie in 2..={MAX_LANDSCAPE_POINTS}"),
        ));
    }
    if l.slice.is_empty() {
        return Err(invalid(
            &field("landscape.slice"),
            "[]",
            "names at least one slice (or leave out [landscape])",
        ));
    }
    for (k, c) in l.slice.iter().enumerate() {
        let at = |f: &str| field(&format!("landscape.slice[{k}].{f}"));
        let shown = format!("{:?}", c.axes);
        if c.axes.len() != 2 || c.axes[0] == c.axes[1] {
            return Err(invalid(
                &at("axes"),
                &shown,
                "must name two different design variables (x, y)",
            ));
        }
        let exp = crate::experiment::LoadedExperiment::load(&c.experiment, &[])?;
        let keys = exp.experiment.keys();
        if let Some(a) = c.axes.iter().find(|a| !keys.contains(&a.as_str())) {
            return Err(invalid(
                &at("axes"),
                a,
                &format!(
                    "must be a design variable of {} ({})",
                    exp.experiment.name,
                    keys.join(", ")
                ),
            ));
        }
        if let Some(d) = exp.experiment.design.iter().find(|d| d.reference.is_none()) {
            return Err(invalid(
                &at("experiment"),
                c.experiment.display(),
                &format!(
                    "every design variable needs a reference (the slice passes through it); {} has none",
                    d.key
                ),
            ));
        }
    }
    Ok(())
}
