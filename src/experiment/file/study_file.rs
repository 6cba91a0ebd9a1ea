//! The identification study file, `experiments/studies/identification.toml`: what
//! `reproduce` runs for the report section "Identification beyond the paper", declared
//! as data (the rig, the two lengths every fit identifies, the peer curves, their design
//! and speeds, the model variants of (a), the
//! SNRs and noise seeds of (b), the third parameters, the noise seed, the budget, the
//! start corners and the identifiability thresholds of (c)). Paths are relative to the file. Every field is checked on load; an error names
//! it, its value and the rule.
//!
//! ```toml
//! study = "identification"
//! rig = "../rigs/paper-rig.toml"
//! [lengths]                             # crank.length, rod.length (m)
//! bounds = [[0.045, 0.055], [0.345, 0.355]]
//! reference = [0.050, 0.350]            # the truth of the simulated targets
//! start = [0.0485, 0.3519]              # every least-squares fit starts here
//! tolerance = 0.001                     # "within": both lengths within 1 mm
//! [model_form]
//! peer_dir = "../../golden/peer"        # w_mid_omega<speed>.csv
//! peer_design = [0.050, 0.350]          # the (l1, l2) of the peer curves
//! omegas = [50, 100, 150, 200, 250, 300]
//! models = [{ stiffening = "rigid", modes = 2 }, { stiffening = "nonlinear", modes = 4 }]
//! [noise]
//! snr_db = [40.0, 30.0, 20.0, 10.0]
//! seeds_per_level = 100                 # level i uses seeds i n .. i n + n - 1
//! [more]
//! noise_seed = 1
//! restart_seed = 1                      # the uniform restarts after the given starts
//! snr_db = 30.0
//! budget = 3000
//! corner_fractions = [0.25, 0.75]       # the 8 start corners, fractions of each bound width
//! max_abs_correlation = 0.99            # identifiable: every |correlation| below this
//! max_condition_number = 1e4            # and the condition number below this
//! same_optimum = 1e-6                   # a start reached the best: within this of each bound width
//! [[more.parameter]]
//! key = "slider.mass_ratio"
//! bounds = [0.3, 0.7]
//! reference = 0.5
//! start = 0.45
//! [figures]                             # optional; these are the defaults
//! profile_seed = 7
//! snr_db = 30.0
//! profile_points = 41
//! map_cells = [81, 81]
//! floor_points = 33
//! ```

use crate::experiment::file::fmt_pair;
use crate::experiment::{invalid, ExperimentError};
use crate::identify::Design;
use crate::io::MAX_TOML_BYTES;
use crate::problem::Bound;
use crate::rig::{fmt_num, Stiffening, LENGTH};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The kind of study: `"identification"`.
    pub study: String,
    /// The rig of every fit (path relative to the file).
    pub rig: PathBuf,
    pub lengths: Lengths,
    pub model_form: ModelForm,
    pub noise: Noise,
    pub more: More,
    /// The section's figures (default: [`Figures::default`]).
    #[serde(default)]
    pub figures: Figures,
}

/// The settings of the section's figures: the profile figure's noisy target and its
/// points, the valley maps' grid and the l2 values of their re-fitted floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figures {
    /// Noise seed of the profile figure's target (default: 7, as
    /// `experiments/identify/lengths-30db.toml`).
    pub profile_seed: u64,
    /// SNR (dB) of the profile figure's target and of the measurement whose 95 %
    /// threshold the valley maps mark (default: 30).
    pub snr_db: f64,
    /// Points per parameter of each profile, across its bounds (default: 41).
    pub profile_points: usize,
    /// Cells of a valley map along l2 and the third parameter, one simulation each
    /// (default: [81, 81]; odd along l2, so that the grid holds the midpoint of the l2
    /// bounds, the truth 350 mm of the shipped file).
    pub map_cells: [usize; 2],
    /// Values of l2 at which the floor re-fits l1 and the third parameter (default: 33;
    /// odd, so that they hold the midpoint of the l2 bounds).
    pub floor_points: usize,
}

impl Default for Figures {
    fn default() -> Self {
        Self {
            profile_seed: 7,
            snr_db: 30.0,
            profile_points: 41,
            map_cells: [81, 81],
            floor_points: 33,
        }
    }
}

impl Figures {
    fn validate(&self) -> Result<(), ExperimentError> {
        if !(self.snr_db.is_finite() && (-20.0..=120.0).contains(&self.snr_db)) {
            return Err(invalid(
                "figures.snr_db",
                self.snr_db,
                "must be finite, in [-20, 120] dB",
            ));
        }
        if !(3..=1001).contains(&self.profile_points) {
            return Err(invalid(
                "figures.profile_points",
                self.profile_points,
                "must lie in 3..=1001",
            ));
        }
        let [nx, ny] = self.map_cells;
        if !(3..=401).contains(&nx) || !(3..=401).contains(&ny) || nx % 2 == 0 {
            return Err(invalid(
                "figures.map_cells",
                format!("{:?}", self.map_cells),
                "needs two counts in 3..=401, the first (l2) odd so that the grid holds the truth",
            ));
        }
        if !(3..=1001).contains(&self.floor_points) || self.floor_points % 2 == 0 {
            return Err(invalid(
                "figures.floor_points",
                self.floor_points,
                "must be odd, in 3..=1001, so that the floor holds the truth",
            ));
        }
        Ok(())
    }
}

/// (a) Model-form error: the peer curves and the engine models fitted to them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelForm {
    /// Folder of the peer curves `w_mid_omega<speed>.csv` (relative to the file).
    pub peer_dir: PathBuf,
    /// The (l1, l2) (m) the peer curves were computed at: the truth of the model-form
    /// fits, what their bias is measured from and their intervals are checked against.
    pub peer_design: [f64; 2],
    /// Crank speeds (rad/s) of the peer curves.
    pub omegas: Vec<u32>,
    /// Stiffening model and mode count of each fit.
    pub models: Vec<Model>,
}

/// One engine model of (a).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    pub stiffening: Stiffening,
    pub modes: usize,
}

/// (b) Noise: SNR levels and the noise seeds per level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub snr_db: Vec<f64>,
    pub seeds_per_level: u64,
}

/// (c) More parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct More {
    /// Noise seed of the noisy target.
    pub noise_seed: u64,
    /// Seed of the uniform restarts that follow the given starts.
    pub restart_seed: u64,
    /// SNR of the noisy target (dB); every parameter is also fitted noise-free.
    pub snr_db: f64,
    /// Simulations per multi-start fit.
    pub budget: usize,
    /// The fractions of each bound's width where the start corners lie: the 2^3 corners
    /// of the box [lo + f0 w, lo + f1 w] per parameter are the starts after the first.
    pub corner_fractions: [f64; 2],
    /// Identifiable needs every |correlation| of the three estimates below this.
    pub max_abs_correlation: f64,
    /// Identifiable needs the condition number of the bound-scaled J^T J below this.
    pub max_condition_number: f64,
    /// A start "ended at the best design" when its end lies within this fraction of each
    /// bound's width of the best end.
    pub same_optimum: f64,
    pub parameter: Vec<ThirdParameter>,
}

/// The two lengths (l1 = `crank.length`, l2 = `rod.length`) every fit identifies, in m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lengths {
    /// Search interval per length.
    pub bounds: [[f64; 2]; 2],
    /// The true design: where the simulated targets are made, and the design of the
    /// peer curves the model-form fits read.
    pub reference: [f64; 2],
    /// Where every least-squares fit starts.
    pub start: [f64; 2],
    /// A fit succeeds when both lengths lie within this of the reference.
    pub tolerance: f64,
}

impl Lengths {
    /// The two design variables, shown in mm, with `reference` as their truth.
    pub(crate) fn designs(&self) -> Vec<Design> {
        self.designs_at(self.reference)
    }

    /// The two design variables with another truth (e.g. the peer curves' design).
    pub(crate) fn designs_at(&self, truth: [f64; 2]) -> Vec<Design> {
        Design::paper_lengths(
            [
                Bound::new(self.bounds[0][0], self.bounds[0][1]),
                Bound::new(self.bounds[1][0], self.bounds[1][1]),
            ],
            truth,
        )
    }

    /// `v` (the value of `field` for length `j`) inside that length's bounds.
    fn check_within(&self, field: &str, j: usize, v: f64) -> Result<(), ExperimentError> {
        let [lo, hi] = self.bounds[j];
        if (lo..=hi).contains(&v) {
            return Ok(());
        }
        Err(invalid(
            &format!("{field} ({})", ["l1", "l2"][j]),
            fmt_num(v),
            &format!("must lie within lengths.bounds {} m", fmt_pair([lo, hi])),
        ))
    }

    fn validate(&self) -> Result<(), ExperimentError> {
        for (j, name) in ["l1", "l2"].iter().enumerate() {
            let [lo, hi] = self.bounds[j];
            if !(LENGTH.0 <= lo && lo < hi && hi <= LENGTH.1) {
                return Err(invalid(
                    &format!("lengths.bounds ({name})"),
                    fmt_pair([lo, hi]),
                    &format!(
                        "must be lower < upper within the rig's lengths {} m",
                        fmt_pair([LENGTH.0, LENGTH.1])
                    ),
                ));
            }
            for (field, v) in [("reference", self.reference[j]), ("start", self.start[j])] {
                self.check_within(&format!("lengths.{field}"), j, v)?;
            }
        }
        if self.bounds[0][1] >= self.bounds[1][0] {
            return Err(invalid(
                "lengths.bounds",
                format!(
                    "l1 up to {} m, l2 from {} m",
                    fmt_num(self.bounds[0][1]),
                    fmt_num(self.bounds[1][0])
                ),
                "every crank length l1 must be shorter than every rod length l2, so that the crank turns",
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(invalid(
                "lengths.tolerance",
                fmt_num(self.tolerance),
                "must be a finite length > 0 (m)",
            ));
        }
        Ok(())
    }
}

/// A third design variable of (c), beside l1 and l2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThirdParameter {
    pub key: String,
    pub bounds: [f64; 2],
    pub reference: f64,
    /// Its value in the first start (the others are box corners).
    pub start: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub display_unit: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub display_scale: Option<f64>,
}

impl ThirdParameter {
    /// The design variable.
    pub(crate) fn design(&self) -> Design {
        Design {
            key: self.key.clone(),
            bound: Bound::new(self.bounds[0], self.bounds[1]),
            reference: Some(self.reference),
            display_unit: self.display_unit.clone(),
            display_scale: self.display_scale.unwrap_or(1.0),
        }
    }
}

/// The loaded study: the file and the folder its paths are relative to.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedStudy {
    pub study: StudyFile,
    pub dir: PathBuf,
}

impl LoadedStudy {
    /// Read and check `path`.
    pub fn load(path: &Path) -> Result<Self, ExperimentError> {
        let text = crate::io::read_input_to_string("identification study", path, MAX_TOML_BYTES)?;
        let study: StudyFile = super::from_toml(&text).map_err(|e| {
            invalid(
                "identification study",
                path.display(),
                &e.replace('\n', " "),
            )
        })?;
        study.validate()?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Ok(Self { study, dir })
    }

    pub fn rig_path(&self) -> PathBuf {
        self.dir.join(&self.study.rig)
    }

    pub fn peer_dir(&self) -> PathBuf {
        self.dir.join(&self.study.model_form.peer_dir)
    }
}

impl StudyFile {
    /// Every field within its rule.
    pub(crate) fn validate(&self) -> Result<(), ExperimentError> {
        if self.study != "identification" {
            return Err(invalid(
                "study",
                &self.study,
                "an identification study file says study = \"identification\"",
            ));
        }
        self.lengths.validate()?;
        for (j, &v) in self.model_form.peer_design.iter().enumerate() {
            self.lengths.check_within("model_form.peer_design", j, v)?;
        }
        let m = &self.model_form;
        if m.omegas.is_empty() || m.omegas.iter().any(|&w| w == 0 || w > 10_000) {
            return Err(invalid(
                "model_form.omegas",
                format!("{:?}", m.omegas),
                "must list at least one speed in 1..=10000 rad/s",
            ));
        }
        if m.models.is_empty() || m.models.iter().any(|x| !(1..=8).contains(&x.modes)) {
            return Err(invalid(
                "model_form.models",
                format!("[{} models]", m.models.len()),
                "must list at least one model, each with modes in 1..=8",
            ));
        }
        let n = &self.noise;
        if n.snr_db.is_empty()
            || n.snr_db
                .iter()
                .any(|s| !(s.is_finite() && (-20.0..=120.0).contains(s)))
        {
            return Err(invalid(
                "noise.snr_db",
                format!("{:?}", n.snr_db),
                "must list at least one finite SNR in [-20, 120] dB",
            ));
        }
        if !(2..=10_000).contains(&n.seeds_per_level) {
            return Err(invalid(
                "noise.seeds_per_level",
                n.seeds_per_level,
                "must lie in 2..=10000",
            ));
        }
        let c = &self.more;
        if !(c.snr_db.is_finite() && (-20.0..=120.0).contains(&c.snr_db)) {
            return Err(invalid(
                "more.snr_db",
                c.snr_db,
                "must be finite, in [-20, 120] dB",
            ));
        }
        if !(20..=100_000).contains(&c.budget) {
            return Err(invalid(
                "more.budget",
                c.budget,
                "must lie in 20..=100000 simulations",
            ));
        }
        let [f0, f1] = c.corner_fractions;
        if !(0.0 <= f0 && f0 < f1 && f1 <= 1.0) {
            return Err(invalid(
                "more.corner_fractions",
                fmt_pair([f0, f1]),
                "must be two fractions of the bound width with 0 <= first < second <= 1",
            ));
        }
        if !(c.max_abs_correlation > 0.0 && c.max_abs_correlation <= 1.0) {
            return Err(invalid(
                "more.max_abs_correlation",
                fmt_num(c.max_abs_correlation),
                "must lie in (0, 1]",
            ));
        }
        if !(c.same_optimum > 0.0 && c.same_optimum < 1.0) {
            return Err(invalid(
                "more.same_optimum",
                fmt_num(c.same_optimum),
                "must be a fraction of the bound width in (0, 1)",
            ));
        }
        if !(c.max_condition_number.is_finite() && c.max_condition_number > 1.0) {
            return Err(invalid(
                "more.max_condition_number",
                fmt_num(c.max_condition_number),
                "must be finite and > 1 (a condition number is at least 1)",
            ));
        }
        for (i, p) in c.parameter.iter().enumerate() {
            let [lo, hi] = p.bounds;
            let ok = lo.is_finite() && hi.is_finite() && lo < hi;
            if !ok || !(lo..=hi).contains(&p.reference) || !(lo..=hi).contains(&p.start) {
                return Err(invalid(
                    &format!("more.parameter[{i}] ({})", p.key),
                    format!(
                        "bounds {:?}, reference {}, start {}",
                        p.bounds, p.reference, p.start
                    ),
                    "needs finite bounds lower < upper with the reference and the start inside",
                ));
            }
        }
        self.figures.validate()
    }
}
