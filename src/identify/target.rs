//! Target series of an identification: the rig simulated at the reference values or
//! columns of a CSV file on the rig's sample times, with optional seeded Gaussian noise.
//!
//! Response columns are any output column of `flexcrank simulate`
//! ([`crate::io::trajectory_header`]). Noise: a ChaCha8 stream (`rand_chacha`, pinned)
//! keyed by the noise seed expanded with SplitMix64 (`crate::rng::key_from_seed`),
//! stream id `NOISE_STREAM`, uniforms from `rand`'s `random::<f64>()` and normal deviates
//! by Marsaglia's polar method (hand-written; Marsaglia and Bray 1964), drawn column by
//! column, sample by sample. Same seed, same bits (on one platform: `ln` is libm's).

use super::design::{Design, RigTemplate};
use super::{invalid, IdentifyError};
use crate::mechanism::{self, AnyRig, Trajectory};
use crate::rig::Rig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Stream id of the target noise ("NOISE" in ASCII); GA streams carry a purpose byte
/// 1..=4 in bits 56..64 (`crate::rng`), this one 0, so they never coincide for one key.
pub(crate) const NOISE_STREAM: u64 = 0x004E_4F49_5345;

/// Tolerance on CSV times against the rig's sample times (s).
pub(crate) const TIME_TOLERANCE: f64 = 1e-9;

/// `[target.noise]`: seeded Gaussian noise added once to the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Standard deviation in the columns' SI unit (m for w_mid), >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    /// Signal-to-noise ratio in dB: sigma = RMS(column) 10^(-snr_db / 20), per column.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snr_db: Option<f64>,
    /// Seed of the noise stream.
    pub seed: u64,
}

/// Target values per response column on the rig's sample times.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub columns: Vec<String>,
    /// `values[c][i]`: column c at sample i (SI).
    pub values: Vec<Vec<f64>>,
    /// Noise standard deviation added per column (0 without noise).
    pub noise_sigma: Vec<f64>,
}

/// Every name must be an output column of `flexcrank simulate` for this rig (not `t`).
pub(crate) fn check_columns(rig: &AnyRig, columns: &[String]) -> Result<(), IdentifyError> {
    let header = rig.output_columns();
    for c in columns {
        if c == "t" || !header.contains(c) {
            return Err(invalid(
                "target.column",
                c,
                &format!(
                    "must be an output column of flexcrank simulate: {}",
                    header[1..].join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// Values of the named columns of a slider-crank trajectory, in the layout of
/// [`crate::io::trajectory_csv`] (checked against it by a test).
pub fn trajectory_columns(rig: &Rig, traj: &Trajectory, columns: &[String]) -> Vec<Vec<f64>> {
    let header = crate::io::trajectory_header(rig);
    mechanism::any::pick(
        &header,
        crate::io::trajectory_rows(traj).into_iter(),
        columns,
    )
}

pub use crate::mechanism::any::w_mid_only;

/// How many data rows a target file must have against the rig's sample times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rows {
    Exactly,
    AtLeast,
}

impl Target {
    /// The rig at `reference` (one value per design), simulated.
    pub fn simulated(
        template: &RigTemplate,
        designs: &[Design],
        reference: &[f64],
        columns: &[String],
    ) -> Result<Self, IdentifyError> {
        let keys = key_parts(designs);
        let rig = template.rig_with(&keys, reference)?;
        let values = rig.responses(columns).map_err(|e| {
            invalid(
                "design.reference",
                format!("{reference:?}"),
                &format!("the reference design must simulate: {e}"),
            )
        })?;
        Ok(Self {
            columns: columns.to_vec(),
            noise_sigma: vec![0.0; columns.len()],
            values,
        })
    }

    /// Columns of a CSV file; its `time_column` must equal `times` within
    /// `TIME_TOLERANCE`, row for row. The file is read through
    /// `crate::io::open_input`: a regular file (symlinks followed) of at most
    /// `crate::io::MAX_CSV_BYTES`; rows beyond `times.len()` are counted, not stored.
    pub fn from_csv(
        path: &Path,
        time_column: &str,
        columns: &[String],
        times: &[f64],
    ) -> Result<Self, IdentifyError> {
        Self::read_csv(path, time_column, columns, times, Rows::Exactly)
    }

    /// [`Target::from_csv`] on the file's first `times.len()` rows: a longer file (a
    /// curve over a longer run) is read up to the last of `times`.
    pub fn from_csv_leading(
        path: &Path,
        time_column: &str,
        columns: &[String],
        times: &[f64],
    ) -> Result<Self, IdentifyError> {
        Self::read_csv(path, time_column, columns, times, Rows::AtLeast)
    }

    fn read_csv(
        path: &Path,
        time_column: &str,
        columns: &[String],
        times: &[f64],
        rows_rule: Rows,
    ) -> Result<Self, IdentifyError> {
        let shown = path.display().to_string();
        let file = crate::io::open_input("target.path", path, crate::io::MAX_CSV_BYTES)
            .map_err(|e| invalid(&e.field, &e.value, &e.rule))?;
        let mut reader = csv::Reader::from_reader(file);
        let header = reader
            .headers()
            .map_err(|e| invalid("target.path", &shown, &format!("has no header: {e}")))?
            .clone();
        let find = |name: &str, field: &str| {
            header
                .iter()
                .position(|h| h.trim() == name)
                .ok_or_else(|| invalid(field, name, &format!("is not a column of {shown}")))
        };
        let t_index = find(time_column, "target.time_column")?;
        let index: Vec<usize> = columns
            .iter()
            .map(|c| find(c, "target.column"))
            .collect::<Result<_, _>>()?;
        let mut values = vec![Vec::with_capacity(times.len()); columns.len()];
        let mut rows = 0usize;
        for (i, rec) in reader.records().enumerate() {
            let rec =
                rec.map_err(|e| invalid("target.path", &shown, &format!("cannot be read: {e}")))?;
            rows += 1;
            if i >= times.len() {
                continue; // too many rows: counted for the error below, not stored
            }
            let row = i + 2; // 1-based, after the header line
            let get =
                |k: usize, name: &str| cell(&rec, k, &format!("{shown} line {row}, column {name}"));
            let t = get(t_index, time_column)?;
            if let Some(&expected) = times.get(i) {
                if (t - expected).abs() > TIME_TOLERANCE {
                    return Err(invalid(
                        &format!("{shown} line {row}, column {time_column}"),
                        t,
                        &format!("must equal the rig's sample time {expected} s within {TIME_TOLERANCE:e} s"),
                    ));
                }
            }
            for ((v, &k), name) in values.iter_mut().zip(&index).zip(columns) {
                v.push(get(k, name)?);
            }
        }
        let short = rows < times.len();
        if short || (rows > times.len() && rows_rule == Rows::Exactly) {
            let rule = match rows_rule {
                Rows::Exactly => "",
                Rows::AtLeast => ", and the file must have at least as many",
            };
            return Err(invalid(
                "target.path",
                &shown,
                &format!(
                    "has {rows} data rows; the rig has {} sample times (simulation.samples){rule}",
                    times.len()
                ),
            ));
        }
        Ok(Self {
            columns: columns.to_vec(),
            noise_sigma: vec![0.0; columns.len()],
            values,
        })
    }

    /// Add seeded Gaussian noise once: sigma_m to every column, or per column
    /// sigma = RMS(column) 10^(-snr_db / 20).
    pub fn add_noise(&mut self, noise: &NoiseSpec) {
        let mut rng = ChaCha8Rng::from_seed(crate::rng::key_from_seed(noise.seed));
        rng.set_stream(NOISE_STREAM);
        let mut normal = PolarNormal::default();
        for (col, sigma_out) in self.values.iter_mut().zip(&mut self.noise_sigma) {
            let sigma = match (noise.sigma_m, noise.snr_db) {
                (Some(s), _) => s,
                (None, Some(db)) => rms(col) * 10f64.powf(-db / 20.0),
                (None, None) => 0.0,
            };
            for v in col.iter_mut() {
                *v += sigma * normal.draw(&mut rng);
            }
            *sigma_out = sigma;
        }
    }

    /// Number of samples per column.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The number in column `k` of a CSV record; `field` names it in errors.
fn cell(rec: &csv::StringRecord, k: usize, field: &str) -> Result<f64, IdentifyError> {
    let text = rec.get(k).unwrap_or("").trim();
    let v: f64 = text
        .parse()
        .map_err(|_| invalid(field, text, "must be a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, v, "must be finite (no NaN)"))
    }
}

/// Root mean square of a series (summed in order: eq. 7 on residuals).
pub use crate::problem::rms;

/// The dotted keys of the designs, split once.
pub(crate) fn key_parts(designs: &[Design]) -> Vec<Vec<String>> {
    designs
        .iter()
        .map(|d| d.key.split('.').map(str::to_string).collect())
        .collect()
}

/// Marsaglia's polar method: pairs of standard normal deviates from uniforms in (-1, 1).
#[derive(Debug, Default)]
pub struct PolarNormal {
    spare: Option<f64>,
}

impl PolarNormal {
    pub fn draw(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let u = 2.0 * rng.random::<f64>() - 1.0;
            let v = 2.0 * rng.random::<f64>() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }
}
