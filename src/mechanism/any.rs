//! The mechanism seam: [`AnyRig`], a rig of any mechanism the engine simulates, and
//! everything the layers above `mechanism` ask of one (identification, synthesis,
//! comparison): its parameters as a TOML table (every real-valued field is a design
//! key), its validation and resource checks, its sample times, its output columns and
//! its responses (any output column of `flexcrank simulate`).
//!
//! - the slider crank (paper sec. II, eqs. 1-5; `mechanism = "slider-crank"`, the
//!   default): [`crate::rig::Rig`], simulated by [`crate::mechanism::Simulator`] (the
//!   response `w_mid` alone in the vector lanes);
//! - the flexible four-bar (`mechanism = "four-bar"`): [`FourBarRig`], simulated by
//!   [`four_bar::simulate()`] (full trajectory, one design at a time).
//!
//! A third mechanism is one module under `mechanism/` plus one variant here: the
//! `match` arms of this file are the whole registry.

use super::four_bar::{self, FourBarRig};
use super::health::{self, Estimate, Output};
use crate::rig::{invalid, Rig, RigError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A validated rig of one of the engine's mechanisms. Serialises as the rig itself (the
/// slider crank's JSON is unchanged by the seam).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AnyRig {
    SliderCrank(Rig),
    FourBar(FourBarRig),
}

impl From<Rig> for AnyRig {
    fn from(r: Rig) -> Self {
        AnyRig::SliderCrank(r)
    }
}

impl From<&Rig> for AnyRig {
    fn from(r: &Rig) -> Self {
        AnyRig::SliderCrank(r.clone())
    }
}

impl From<FourBarRig> for AnyRig {
    fn from(r: FourBarRig) -> Self {
        AnyRig::FourBar(r)
    }
}

impl From<&FourBarRig> for AnyRig {
    fn from(r: &FourBarRig) -> Self {
        AnyRig::FourBar(r.clone())
    }
}

/// The `mechanism` a rig file declares after `overrides` (default: `slider-crank`).
/// Unreadable files and values other than a string are left to the rig's own loader,
/// whose errors name them.
fn declared(path: &Path, overrides: &[String]) -> Option<String> {
    // only a regular file is read (a FIFO would block); the rig's own loader names the rest
    let text = crate::io::read_input_to_string("rig", path, crate::io::MAX_TOML_BYTES).ok()?;
    let mut table: toml::Table = text.parse().ok()?;
    for o in overrides {
        crate::rig::apply_override(&mut table, o).ok()?;
    }
    table.get("mechanism")?.as_str().map(str::to_string)
}

impl AnyRig {
    /// Read a rig file of any mechanism (its `mechanism` key), apply `--set` overrides,
    /// validate.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, RigError> {
        match declared(path, overrides).as_deref() {
            Some(FOUR_BAR) => Ok(FourBarRig::load(path, overrides)?.into()),
            _ => Ok(Rig::load(path, overrides)?.into()),
        }
    }

    /// The `mechanism` key of this rig.
    pub fn mechanism(&self) -> &'static str {
        match self {
            AnyRig::SliderCrank(_) => SLIDER_CRANK,
            AnyRig::FourBar(_) => FOUR_BAR,
        }
    }

    /// The slider-crank rig, where the rig is one (the paper's studies need it).
    pub fn slider_crank(&self) -> Option<&Rig> {
        match self {
            AnyRig::SliderCrank(r) => Some(r),
            AnyRig::FourBar(_) => None,
        }
    }

    /// The four-bar rig, where the rig is one.
    pub fn four_bar(&self) -> Option<&FourBarRig> {
        match self {
            AnyRig::SliderCrank(_) => None,
            AnyRig::FourBar(r) => Some(r),
        }
    }

    /// The rig file's free-text name.
    pub fn name(&self) -> &str {
        match self {
            AnyRig::SliderCrank(r) => &r.name,
            AnyRig::FourBar(r) => &r.name,
        }
    }

    /// Check every field and the mechanism's assembly.
    pub fn validate(&self) -> Result<(), RigError> {
        match self {
            AnyRig::SliderCrank(r) => r.validate(),
            AnyRig::FourBar(r) => r.validate(),
        }
    }

    /// The rig as a TOML table (values stay `f64`: the round trip is exact).
    pub fn to_table(&self) -> Result<toml::Table, String> {
        match self {
            AnyRig::SliderCrank(r) => toml::Table::try_from(r),
            AnyRig::FourBar(r) => toml::Table::try_from(r),
        }
        .map_err(|e| e.to_string())
    }

    /// A rig of this rig's mechanism from `table` (not validated).
    pub fn like(&self, table: toml::Table) -> Result<Self, toml::de::Error> {
        Ok(match self {
            AnyRig::SliderCrank(_) => AnyRig::SliderCrank(table.try_into()?),
            AnyRig::FourBar(_) => AnyRig::FourBar(table.try_into()?),
        })
    }

    /// The plain `f64` field a design key names, for the keys optimisers vary most (no
    /// table round trip); `None` for any other key, which takes the table path. Setting
    /// it directly gives the rig the table path gives, to the bit (tested per key).
    pub fn direct(&mut self, key: &str) -> Option<&mut f64> {
        match self {
            AnyRig::SliderCrank(r) => direct(r, key),
            AnyRig::FourBar(r) => four_bar_direct(r, key),
        }
    }

    /// Sample times (s): `simulation.samples` points evenly over [0, t_end].
    pub fn times(&self) -> Vec<f64> {
        super::simulate::sample_times(match self {
            AnyRig::SliderCrank(r) => &r.simulation,
            AnyRig::FourBar(r) => &r.simulation,
        })
    }

    /// The output columns of `flexcrank simulate` for this rig, `t` first.
    pub fn output_columns(&self) -> Vec<String> {
        match self {
            AnyRig::SliderCrank(r) => crate::io::trajectory_header(r),
            AnyRig::FourBar(r) => four_bar::simulate::header(r.elastic_dofs(), r.rocker_modes()),
        }
    }

    /// Memory and time of one simulation (validated rig).
    pub fn estimate(&self, output: Output) -> Estimate {
        match self {
            AnyRig::SliderCrank(r) => health::estimate(r, output),
            AnyRig::FourBar(r) => four_bar::simulate::estimate(r, output),
        }
    }

    /// Validate, then check the integrator's stability limit and the resource estimate
    /// ([`health::check_run`]); the error names the field to change.
    /// The flexible link's inertia, where the rig gives one, against the least its mass
    /// and modes allow (a rule of a valid rig between fields; part of [`Self::check_run`]).
    pub fn check_inertia(&self) -> Result<(), RigError> {
        match self {
            AnyRig::SliderCrank(r) => health::check_rod_inertia(r),
            AnyRig::FourBar(r) => four_bar::simulate::check_coupler_inertia(r),
        }
    }

    pub fn check_run(&self, output: Output) -> Result<Estimate, RigError> {
        match self {
            AnyRig::SliderCrank(r) => health::check_run(r, output),
            AnyRig::FourBar(r) => {
                four_bar::simulate::check_run(r)?;
                let est = self.estimate(output);
                let samples = r.simulation.samples.to_string();
                health::check_budget(&est, "simulation.samples", &samples)?;
                Ok(est)
            }
        }
    }

    /// Designs per batch of the batch simulator for these response columns: the
    /// slider crank's vector lanes for `w_mid` alone, the four-bar's for its kinematic
    /// columns on the stiffened reduced equations, else 1.
    pub fn lane_width(&self, columns: &[String]) -> usize {
        match self {
            AnyRig::SliderCrank(r) if w_mid_only(columns) => super::lane_width(r),
            AnyRig::SliderCrank(_) => 1,
            AnyRig::FourBar(r) => four_bar::simulate::lane_width(r, columns),
        }
    }

    /// The named output columns of one simulation (`t` excluded), in order. `w_mid`
    /// alone of a slider crank takes the simulator's fast path (the paper problem's).
    pub fn responses(&self, columns: &[String]) -> Result<Vec<Vec<f64>>, String> {
        match self {
            AnyRig::SliderCrank(r) => {
                let sim = super::Simulator::new(r);
                if w_mid_only(columns) {
                    return sim
                        .response()
                        .map(|r| vec![r.w_mid])
                        .map_err(|e| e.to_string());
                }
                let traj = sim.run().map_err(|e| e.to_string())?;
                let header = crate::io::trajectory_header(r);
                Ok(pick(
                    &header,
                    crate::io::trajectory_rows(&traj).into_iter(),
                    columns,
                ))
            }
            AnyRig::FourBar(r) => {
                if let Some(columns) = four_bar::simulate::kinematic_responses(r, columns) {
                    return columns.map_err(|e| e.to_string());
                }
                let traj = four_bar::simulate(r).map_err(|e| e.to_string())?;
                Ok(pick(&traj.header(), traj.rows(), columns))
            }
        }
    }

    /// [`Self::responses`] of several rigs, in order, each to the bit what
    /// [`Self::responses`] returns for it: slider cranks with `w_mid` alone go through
    /// the batch simulator ([`super::responses`]), four-bars on the stiffened reduced
    /// equations through theirs (`four_bar::simulate::kinematic_responses_batch`),
    /// anything else rig by rig.
    pub fn responses_batch(
        rigs: &[AnyRig],
        columns: &[String],
    ) -> Vec<Result<Vec<Vec<f64>>, String>> {
        // The simulators straight from the rigs (what `super::responses` builds, without
        // a copy of each rig first).
        let sims: Option<Vec<super::Simulator>> = if w_mid_only(columns) {
            rigs.iter()
                .map(|r| r.slider_crank().map(super::Simulator::new))
                .collect()
        } else {
            None
        };
        if let Some(sims) = sims {
            return super::responses_of(&sims)
                .into_iter()
                .map(|r| r.map(|r| vec![r.w_mid]).map_err(|e| e.to_string()))
                .collect();
        }
        let four_bars: Option<Vec<&FourBarRig>> = rigs.iter().map(AnyRig::four_bar).collect();
        if let Some(batch) =
            four_bars.and_then(|fb| four_bar::simulate::kinematic_responses_batch(&fb, columns))
        {
            return batch
                .into_iter()
                .map(|r| r.map_err(|e| e.to_string()))
                .collect();
        }
        rigs.iter().map(|r| r.responses(columns)).collect()
    }
}

/// The `mechanism` key of the slider crank (the default).
pub(crate) const SLIDER_CRANK: &str = "slider-crank";
/// The `mechanism` key of the four-bar.
pub(crate) const FOUR_BAR: &str = "four-bar";

/// The columns are `w_mid` alone (the slider crank's fast path and its batch path).
pub fn w_mid_only(columns: &[String]) -> bool {
    columns.len() == 1 && columns[0] == "w_mid"
}

/// The columns `columns` of rows laid out as `header` (every name checked beforehand
/// against the header).
pub(crate) fn pick(
    header: &[String],
    rows: impl Iterator<Item = Vec<f64>>,
    columns: &[String],
) -> Vec<Vec<f64>> {
    let index: Vec<usize> = columns
        .iter()
        .map(|c| header.iter().position(|h| h == c).expect("checked column"))
        .collect();
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    for row in rows {
        for (o, &k) in out.iter_mut().zip(&index) {
            o.push(row[k]);
        }
    }
    out
}

/// The plain `f64` field a key names, for the keys the paper and its studies vary
/// (the hot path of every optimiser: no table round trip). Setting it directly gives the
/// rig the table path gives, to the bit (a test checks every key listed here); any other
/// key takes the table path.
pub fn direct<'r>(rig: &'r mut Rig, key: &str) -> Option<&'r mut f64> {
    Some(match key {
        "crank.length" => &mut rig.crank.length,
        "crank.mass_per_length" => &mut rig.crank.mass_per_length,
        "rod.length" => &mut rig.rod.length,
        "rod.density" => &mut rig.rod.density,
        "rod.youngs_modulus" => &mut rig.rod.youngs_modulus,
        "rod.width" => &mut rig.rod.width,
        "rod.height" => &mut rig.rod.height,
        "slider.mass_ratio" => &mut rig.slider.mass_ratio,
        "drive.omega" => &mut rig.drive.omega,
        "gravity" => &mut rig.gravity,
        _ => return None,
    })
}

/// Every key [`direct`] sets.
pub const DIRECT_KEYS: [&str; 10] = [
    "crank.length",
    "crank.mass_per_length",
    "rod.length",
    "rod.density",
    "rod.youngs_modulus",
    "rod.width",
    "rod.height",
    "slider.mass_ratio",
    "drive.omega",
    "gravity",
];

fn four_bar_direct<'r>(r: &'r mut FourBarRig, key: &str) -> Option<&'r mut f64> {
    Some(match key {
        "ground.length" => &mut r.ground.length,
        "crank.length" => &mut r.crank.length,
        "coupler.length" => &mut r.coupler.length,
        "rocker.length" => &mut r.rocker.length,
        "coupler.youngs_modulus" => &mut r.coupler.youngs_modulus,
        "coupler.density" => &mut r.coupler.density,
        "rocker.mass_per_length" => &mut r.rocker.mass_per_length,
        "drive.omega" => &mut r.drive.omega,
        "gravity" => &mut r.gravity,
        _ => return None,
    })
}

/// Refuse a rig of another mechanism than `wanted` (commands that only know one).
pub(crate) fn expect(rig: &AnyRig, wanted: &str, why: &str) -> Result<(), RigError> {
    if rig.mechanism() == wanted {
        return Ok(());
    }
    Err(invalid("mechanism", rig.mechanism(), why))
}
