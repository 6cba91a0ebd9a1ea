//! Design variables resolved against a rig: any real-valued rig field, named by its
//! dotted `--set` key (`crank.length`, `rod.youngs_modulus`, `slider.mass_ratio`, ...).
//!
//! The rig is held as a TOML table ([`RigTemplate`]); a design is applied by writing its
//! values into a copy of the table and deserialising it, so every `f64` field of
//! [`crate::rig::Rig`] (also ones added later) is a design key without a list to keep.
//! The round trip Rig -> table -> Rig is exact (values stay `f64`, no decimal text), and
//! [`RigTemplate::new`] checks that it reproduces the rig. Masses and inertias follow the
//! lengths as in the paper (sec. III.A) because [`crate::mechanism::Mechanism::from_rig`]
//! derives them from the rig's per-length data.

use super::{invalid, IdentifyError};
use crate::mechanism::health::Output;
use crate::mechanism::AnyRig;
use crate::problem::Bound;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// The outcome of a design that [`RigTemplate::responses_until`] did not start because
/// its stop flag was set.
pub(crate) const STOPPED: &str = "stopped before this design was simulated";

/// One resolved design variable (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Dotted rig key, e.g. `rod.youngs_modulus`.
    pub key: String,
    pub bound: Bound,
    /// True value where known (simulated targets, bias, coverage).
    pub reference: Option<f64>,
    /// Unit shown in reports (e.g. "mm"); SI when absent.
    pub display_unit: Option<String>,
    /// Factor from SI to the display unit (e.g. 1000 for mm).
    pub display_scale: f64,
}

impl Design {
    /// The paper's two design variables l1 = `crank.length`, l2 = `rod.length` (eq. 8),
    /// shown in mm as in the paper's tables.
    pub fn paper_lengths(bounds: [Bound; 2], reference: [f64; 2]) -> Vec<Design> {
        ["crank.length", "rod.length"]
            .iter()
            .zip(bounds.iter().zip(reference))
            .map(|(key, (b, r))| Design {
                key: key.to_string(),
                bound: *b,
                reference: Some(r),
                display_unit: Some("mm".into()),
                display_scale: 1000.0,
            })
            .collect()
    }
}

/// Top-level rig sections that are not physical parameters: `simulation` (t_end would
/// move the sample times, tolerances are numerics) and `initial` (state vectors).
const NOT_DESIGN: [&str; 2] = ["simulation", "initial"];

/// A rig of any mechanism as a TOML table, ready to take design values.
#[derive(Debug, Clone)]
pub struct RigTemplate {
    table: toml::Table,
    /// The rig itself, for the keys with a direct field ([`AnyRig::direct`]).
    rig: AnyRig,
}

pub use crate::mechanism::any::{direct, DIRECT_KEYS};

impl RigTemplate {
    /// The table of a validated rig; fails if the exact round trip does not hold.
    pub fn new(rig: impl Into<AnyRig>) -> Result<Self, IdentifyError> {
        let rig: AnyRig = rig.into();
        let table = rig
            .to_table()
            .map_err(|e| invalid("rig", rig.name(), &format!("cannot be tabulated: {e}")))?;
        let template = Self {
            table,
            rig: rig.clone(),
        };
        let back = template.deserialize(template.table.clone())?;
        if back != rig {
            return Err(invalid(
                "rig",
                rig.name(),
                "does not survive the TOML table round trip exactly",
            ));
        }
        Ok(template)
    }

    /// Check that `key` names a real-valued rig field that can be set. `field` names the
    /// design in errors (e.g. `design[2].key`).
    pub fn resolve(&self, field: &str, key: &str) -> Result<(), IdentifyError> {
        let parts: Vec<&str> = key.split('.').collect();
        if key.is_empty() || parts.iter().any(|p| p.is_empty()) {
            return Err(invalid(
                field,
                key,
                "must be a dotted rig field such as rod.length",
            ));
        }
        if NOT_DESIGN.contains(&parts[0]) {
            return Err(invalid(
                field,
                key,
                "simulation and initial settings cannot be design variables (only physical rig fields)",
            ));
        }
        if let Some(existing) = lookup(&self.table, &parts) {
            if !matches!(existing, toml::Value::Float(_)) {
                return Err(invalid(field, key, &not_a_number(existing)));
            }
        }
        // Unknown keys and non-float fields (absent optional ones too) fail here: every
        // rig section denies unknown fields.
        let mut table = self.table.clone();
        set(&mut table, &parts, 1.0).map_err(|rule| invalid(field, key, &rule))?;
        let rig = self
            .rig
            .like(table)
            .map_err(|e| invalid(field, key, &unknown_rule(e.message())))?;
        let back = rig.to_table().expect("a rig tabulates");
        match lookup(&back, &parts) {
            Some(toml::Value::Float(v)) if *v == 1.0 => Ok(()),
            _ => Err(invalid(
                field,
                key,
                "is not a settable real-valued rig field",
            )),
        }
    }

    /// The rig with `keys[i] = x[i]`, validated.
    pub fn rig_with(&self, keys: &[Vec<String>], x: &[f64]) -> Result<AnyRig, IdentifyError> {
        let mut rig = self.rig.clone();
        let all_direct = keys
            .iter()
            .zip(x)
            .all(|(parts, &v)| rig.direct(&parts.join(".")).map(|f| *f = v).is_some());
        if all_direct {
            rig.validate()?;
            return Ok(rig);
        }
        self.rig_by_table(keys, x)
    }

    /// [`Self::rig_with`] through the TOML table (any real-valued key).
    pub fn rig_by_table(&self, keys: &[Vec<String>], x: &[f64]) -> Result<AnyRig, IdentifyError> {
        let mut table = self.table.clone();
        for (parts, &v) in keys.iter().zip(x) {
            let parts: Vec<&str> = parts.iter().map(String::as_str).collect();
            set(&mut table, &parts, v).map_err(|rule| invalid(&parts.join("."), v, &rule))?;
        }
        let rig = self.deserialize(table)?;
        rig.validate()?;
        Ok(rig)
    }

    /// One output column (`w_mid`, ...) of many designs, written into `out`: design `i`
    /// sets `keys[j] = xs[i][j]` ([`Self::rig_with`]), is health-checked
    /// ([`AnyRig::check_run`], the command line's stability and resource checks) and
    /// simulated ([`AnyRig::responses_batch`]); its `samples` values (the rig's sample
    /// times) are row `i` of `out` (`xs.len()` rows, row-major). Designs go in batches of
    /// the rig's lane width, the batches in parallel on rayon's current pool, each batch
    /// building, checking, simulating and writing its own designs, so that nothing of the
    /// per-design work is serial. One outcome per design, in order, the same for any
    /// thread count; a row is to the bit the column of [`AnyRig::responses`] of its rig.
    /// A design that cannot be built, fails its checks or cannot be simulated gets the
    /// one-line reason (its row is NaN); it does not change the other designs' rows.
    ///
    /// # Panics
    /// If `out.len()` is not `xs.len()` times the rig's sample count.
    pub fn responses_into(
        &self,
        keys: &[Vec<String>],
        xs: &[&[f64]],
        column: &str,
        out: &mut [f64],
    ) -> Vec<Result<(), String>> {
        self.responses_until(keys, xs, column, out, &AtomicBool::new(false))
    }

    /// [`Self::responses_into`] in one parallel pass that `stop` can cut short: each batch
    /// of designs (one vector-lane width) checks the flag before it starts, and once it
    /// is set the batches not yet started leave their rows NaN with the reason
    /// `STOPPED`. Batches already running finish.
    pub fn responses_until(
        &self,
        keys: &[Vec<String>],
        xs: &[&[f64]],
        column: &str,
        out: &mut [f64],
        stop: &AtomicBool,
    ) -> Vec<Result<(), String>> {
        let samples = self.rig.times().len();
        assert_eq!(
            out.len(),
            xs.len() * samples,
            "responses_into: out holds one row of {samples} values per design"
        );
        if column == "t" || !self.rig.output_columns().iter().any(|c| c == column) {
            out.fill(f64::NAN);
            let why = format!("column {column}: is not a response column of this rig");
            return vec![Err(why); xs.len()];
        }
        let columns = [column.to_string()];
        let width = self.rig.lane_width(&columns).max(1);
        let batch = |(xs, rows): (&[&[f64]], &mut [f64])| {
            if stop.load(Ordering::Relaxed) {
                rows.fill(f64::NAN);
                return vec![Err(STOPPED.to_string()); xs.len()];
            }
            self.batch_into(keys, xs, &columns, rows, samples)
        };
        if xs.len() <= width {
            return batch((xs, out));
        }
        let batches: Vec<Vec<Result<(), String>>> = xs
            .par_chunks(width)
            .zip(out.par_chunks_mut(width * samples))
            .map(batch)
            .collect();
        batches.into_iter().flatten().collect()
    }

    /// One batch of [`Self::responses_into`] (on one thread).
    fn batch_into(
        &self,
        keys: &[Vec<String>],
        xs: &[&[f64]],
        columns: &[String],
        rows: &mut [f64],
        samples: usize,
    ) -> Vec<Result<(), String>> {
        let mut outcome: Vec<Result<(), String>> = Vec::with_capacity(xs.len());
        let mut rigs = Vec::with_capacity(xs.len());
        let mut at = Vec::with_capacity(xs.len());
        for (i, x) in xs.iter().enumerate() {
            let checked =
                self.rig_with(keys, x)
                    .map_err(|e| e.to_string())
                    .and_then(|rig| match rig.check_run(Output::Response) {
                        Ok(_) => Ok(rig),
                        Err(e) => Err(e.to_string()),
                    });
            match checked {
                Ok(rig) => {
                    rigs.push(rig);
                    at.push(i);
                    outcome.push(Ok(()));
                }
                Err(e) => outcome.push(Err(e)),
            }
        }
        let mut got = AnyRig::responses_batch(&rigs, columns).into_iter();
        for i in at {
            let r = got
                .next()
                .unwrap_or_else(|| Err("the batch returned no outcome for this design".into()));
            let row = &mut rows[i * samples..(i + 1) * samples];
            match r {
                Ok(cols) if cols.len() == 1 && cols[0].len() == samples => {
                    row.copy_from_slice(&cols[0]);
                }
                Ok(cols) => {
                    let len = cols.first().map_or(0, Vec::len);
                    outcome[i] = Err(format!(
                        "the simulation returned {len} samples of {}, not {samples}",
                        columns[0]
                    ));
                }
                Err(e) => outcome[i] = Err(e),
            }
        }
        for (i, o) in outcome.iter().enumerate() {
            if o.is_err() {
                rows[i * samples..(i + 1) * samples].fill(f64::NAN);
            }
        }
        outcome
    }

    fn deserialize(&self, table: toml::Table) -> Result<AnyRig, IdentifyError> {
        self.rig
            .like(table)
            .map_err(|e| invalid("rig", "<design>", e.message()))
    }
}

fn not_a_number(v: &toml::Value) -> String {
    let kind = match v {
        toml::Value::Integer(_) => "an integer",
        toml::Value::String(_) => "a string",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a section",
        _ => "not a real number",
    };
    format!("is {kind} rig field; a design variable must be a real-valued (f64) rig field")
}

fn unknown_rule(msg: &str) -> String {
    if msg.contains("unknown field") {
        format!("is not a rig field ({})", msg.trim())
    } else {
        format!(
            "is not a real-valued rig field ({}); a design variable must be an f64 field",
            msg.trim()
        )
    }
}

fn lookup<'a>(table: &'a toml::Table, parts: &[&str]) -> Option<&'a toml::Value> {
    let (last, sections) = parts.split_last()?;
    let mut node = table;
    for p in sections {
        node = node.get(*p)?.as_table()?;
    }
    node.get(*last)
}

fn set(table: &mut toml::Table, parts: &[&str], v: f64) -> Result<(), String> {
    let (last, sections) = parts.split_last().ok_or("empty key")?;
    let mut node = table;
    for p in sections {
        node = node
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a rig section"))?;
    }
    node.insert(last.to_string(), toml::Value::Float(v));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::Simulator;
    use crate::rig::Rig;
    use std::path::Path;

    fn paper_rig(set: &[String]) -> Rig {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/rigs/paper-rig.toml");
        Rig::load(&path, set).expect("preset loads")
    }

    /// `responses_into` (what `flexcrank.responses` runs): every row is, to the bit, the
    /// `w_mid` of the rig the command line builds for that design, for 1, 2 and 3
    /// threads; a design that fails its checks gets its message and a NaN row, and
    /// changes no other row.
    #[test]
    fn responses_into_rows_are_single_simulations_for_any_thread_count() {
        let base = paper_rig(&[]);
        let template = RigTemplate::new(&base).expect("tabulates");
        let keys: Vec<Vec<String>> = ["crank.length", "rod.length"]
            .iter()
            .map(|k| k.split('.').map(str::to_string).collect())
            .collect();
        let mut xs: Vec<[f64; 2]> = (0..11)
            .map(|i| [0.046 + 0.0008 * i as f64, 0.354 - 0.0007 * i as f64])
            .collect();
        xs[6][0] = -1.0; // fails validation
        let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
        let samples = Simulator::new(&base).times.len();
        let bits = |w: &[f64]| w.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut all = Vec::new();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut out = vec![0.0; xs.len() * samples];
            let got = pool.install(|| template.responses_into(&keys, &refs, "w_mid", &mut out));
            assert_eq!(got.len(), xs.len());
            for (i, (x, r)) in xs.iter().zip(&got).enumerate() {
                let row = &out[i * samples..(i + 1) * samples];
                if i == 6 {
                    let e = r.as_ref().expect_err("design 6 has a negative crank");
                    assert!(e.contains("crank.length = -1"), "{e}");
                    assert!(row.iter().all(|v| v.is_nan()));
                    continue;
                }
                r.as_ref().expect("simulates");
                let set = [
                    format!("crank.length={:?}", x[0]),
                    format!("rod.length={:?}", x[1]),
                ];
                let one = Simulator::new(&paper_rig(&set))
                    .response()
                    .expect("simulates");
                assert_eq!(bits(row), bits(&one.w_mid), "design {i}, {threads} threads");
            }
            all.push(bits(&out));
        }
        assert!(all.windows(2).all(|w| w[0] == w[1]));
    }

    /// A stop flag set before the pass: no design is simulated, every row is NaN and
    /// every outcome is [`STOPPED`]; a flag never set changes nothing.
    #[test]
    fn responses_until_a_set_flag_simulates_nothing() {
        let template = RigTemplate::new(paper_rig(&[])).expect("tabulates");
        let keys = vec![vec!["crank".to_string(), "length".to_string()]];
        let xs: Vec<[f64; 1]> = (0..9).map(|i| [0.046 + 0.001 * i as f64]).collect();
        let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
        let samples = template.rig.times().len();
        let mut out = vec![0.0; xs.len() * samples];
        let got = template.responses_until(&keys, &refs, "w_mid", &mut out, &AtomicBool::new(true));
        assert_eq!(got, vec![Err(STOPPED.to_string()); xs.len()]);
        assert!(out.iter().all(|v| v.is_nan()));
        let mut free = vec![0.0; xs.len() * samples];
        let got =
            template.responses_until(&keys, &refs, "w_mid", &mut free, &AtomicBool::new(false));
        let mut plain = vec![0.0; xs.len() * samples];
        assert_eq!(
            got,
            template.responses_into(&keys, &refs, "w_mid", &mut plain)
        );
        assert!(got.iter().all(|r| r.is_ok()));
        let bits = |w: &[f64]| w.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&free), bits(&plain));
    }

    #[test]
    fn responses_into_names_a_column_it_cannot_give() {
        let template = RigTemplate::new(paper_rig(&[])).expect("tabulates");
        let keys = vec![vec!["crank".to_string(), "length".to_string()]];
        let x = [0.05];
        let samples = template.rig.times().len();
        let mut out = vec![0.0; samples];
        let got = template.responses_into(&keys, &[&x], "w_tip", &mut out);
        assert_eq!(
            got,
            vec![Err(
                "column w_tip: is not a response column of this rig".to_string()
            )]
        );
    }
}
