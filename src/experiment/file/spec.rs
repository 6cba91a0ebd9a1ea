//! The `[[design]]` and `[target]` tables of an experiment file,
//! their static checks (`validate`, called from `Experiment::validate`), the
//! construction of an [`Identification`] from a loaded experiment ([`build`]) and its
//! test fit from the default start ([`fit`]).
//! The noise table's type, [`NoiseSpec`], is the engine's ([`crate::identify::target`]).
//!
//! ```toml
//! [[design]]
//! key = "rod.youngs_modulus"      # any real-valued rig field by its --set name
//! bounds = [1.5e11, 2.5e11]       # SI
//! reference = 2.0e11              # optional: the true value
//! display_unit = "GPa"            # optional, with display_scale = 1e-9
//! display_scale = 1e-9
//!
//! [target]
//! kind = "csv"                    # or "simulated" (default): the rig at the references
//! path = "peer.csv"               # relative to the experiment file
//! time_column = "t"               # default t
//! column = "w_mid"                # default w_mid; or columns = ["w_mid", "dx"]
//! weights = [1.0]                 # optional; default 1 for one response, 1/RMS each else
//! [target.noise]
//! snr_db = 30.0                   # in [-20, 120] dB; or sigma_m (>= 0, in the columns' SI unit)
//! seed = 7
//! ```

use crate::experiment::{Experiment, LoadedExperiment};
use crate::identify::design::{Design, RigTemplate};
use crate::identify::lsq::LmOptions;
use crate::identify::run::{self, IdentifySummary};
use crate::identify::target::{self, NoiseSpec, Target};
use crate::identify::{invalid, Identification, IdentifyError};
use crate::mechanism::AnyRig;
use crate::rig::{fmt_num, RigError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One `[[design]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// Dotted rig key (`crank.length`, `rod.youngs_modulus`, ...).
    pub key: String,
    /// Search interval [lo, hi] in SI units.
    pub bounds: [f64; 2],
    /// True value (SI), needed for a simulated target (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<f64>,
    /// Unit shown in reports (default: the SI unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub display_unit: Option<String>,
    /// Factor from SI to `display_unit` (default: 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub display_scale: Option<f64>,
    /// Success tolerance (SI): a run succeeds when every design is within its tolerance
    /// of the reference (default: 1 % of the bound width).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Explicit initial population of the GA, one SI value per chromosome (all designs
    /// the same count, or none: `ga.population_size` random chromosomes).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub initial: Vec<f64>,
}

/// The explicit initial population's size (`None`: random): every `[[design]]` gives
/// `initial` with the same count, or none does; each value finite and inside its bounds.
pub(crate) fn validate_initial(design: &[DesignSpec]) -> Result<Option<usize>, IdentifyError> {
    let Some(first) = design.first().filter(|d| !d.initial.is_empty()) else {
        if let Some(i) = design.iter().position(|d| !d.initial.is_empty()) {
            return Err(invalid(
                &format!("design[{i}].initial"),
                format!("[{} values]", design[i].initial.len()),
                "design[0] has no initial values; give initial values for every design variable or for none",
            ));
        }
        return Ok(None);
    };
    let n = first.initial.len();
    for (i, d) in design.iter().enumerate() {
        if d.initial.len() != n {
            return Err(invalid(
                &format!("design[{i}].initial"),
                format!("[{} values]", d.initial.len()),
                &format!("must have as many values as design[0].initial ({n}), one per chromosome"),
            ));
        }
        let [lo, hi] = d.bounds;
        if let Some((j, v)) = d
            .initial
            .iter()
            .enumerate()
            .find(|(_, v)| !(lo..=hi).contains(*v))
        {
            return Err(invalid(
                &format!("design[{i}].initial[{j}] ({})", d.key),
                v,
                &format!("must be finite and lie in design[{i}].bounds = [{lo}, {hi}]"),
            ));
        }
    }
    Ok(Some(n))
}

/// The explicit initial chromosomes (SI) of `[[design]]` tables, if given.
pub(crate) fn initial_chromosomes(design: &[DesignSpec]) -> Option<Vec<Vec<f64>>> {
    let n = design.first().map_or(0, |d| d.initial.len());
    (n > 0).then(|| {
        (0..n)
            .map(|j| design.iter().map(|d| d.initial[j]).collect())
            .collect()
    })
}

/// Where the target comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TargetKind {
    /// The rig simulated at the designs' reference values (the paper's target).
    #[default]
    Simulated,
    /// Columns of a CSV file whose times are the rig's sample times.
    Csv,
}

fn default_time_column() -> String {
    "t".into()
}
fn is_default_time_column(s: &String) -> bool {
    s == "t"
}

/// The `[target]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    #[serde(default)]
    pub kind: TargetKind,
    /// CSV file, relative to the experiment file (kind = "csv" only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    /// Time column of the CSV (default: t).
    #[serde(
        default = "default_time_column",
        skip_serializing_if = "is_default_time_column"
    )]
    pub time_column: String,
    /// One response column (default: w_mid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<String>,
    /// Several response columns (instead of `column`); given, at least one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    /// Residual weight per response (default: 1 for one response, 1 / RMS(target) each
    /// for several).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weights: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
}

impl Default for TargetSpec {
    fn default() -> Self {
        Self {
            kind: TargetKind::Simulated,
            path: None,
            time_column: default_time_column(),
            column: None,
            columns: None,
            weights: Vec::new(),
            noise: None,
        }
    }
}

impl TargetSpec {
    /// The response column names, in order.
    pub(crate) fn response_columns(&self) -> Vec<String> {
        match (&self.column, &self.columns) {
            (_, Some(list)) => list.clone(),
            (Some(c), None) => vec![c.clone()],
            (None, None) => vec!["w_mid".into()],
        }
    }
}

/// Static checks of the design and target tables (no rig needed).
pub(crate) fn validate(
    design: &[DesignSpec],
    target: Option<&TargetSpec>,
) -> Result<(), IdentifyError> {
    for (i, d) in design.iter().enumerate() {
        validate_design(i, d)?;
        if let Some(j) = design[..i].iter().position(|o| o.key == d.key) {
            return Err(invalid(
                &format!("design[{i}].key"),
                &d.key,
                &format!("is already design[{j}]; each key may appear once"),
            ));
        }
    }
    if let Some(t) = target {
        validate_target(t)?;
        if t.kind == TargetKind::Simulated {
            if let Some(i) = design.iter().position(|d| d.reference.is_none()) {
                return Err(invalid(
                    &format!("design[{i}].reference"),
                    "none",
                    "is needed for target.kind = \"simulated\" (the target is the rig at the references)",
                ));
            }
        }
    }
    Ok(())
}

fn validate_design(i: usize, d: &DesignSpec) -> Result<(), IdentifyError> {
    let [lo, hi] = d.bounds;
    let field = format!("design[{i}].bounds ({})", d.key);
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(invalid(&field, format!("[{lo}, {hi}]"), "must be finite"));
    }
    if lo >= hi {
        return Err(invalid(
            &field,
            format!("[{lo}, {hi}]"),
            "the lower bound must be smaller than the upper bound",
        ));
    }
    if let Some(r) = d.reference {
        if !(lo..=hi).contains(&r) {
            return Err(invalid(
                &format!("design[{i}].reference ({})", d.key),
                r,
                &format!("must lie within bounds = [{lo}, {hi}]"),
            ));
        }
    }
    if let Some(t) = d.tolerance {
        if !t.is_finite() || t <= 0.0 {
            return Err(invalid(
                &format!("design[{i}].tolerance ({})", d.key),
                t,
                "must be positive and finite",
            ));
        }
    }
    if let Some(s) = d.display_scale {
        if !s.is_finite() || s <= 0.0 {
            return Err(invalid(
                &format!("design[{i}].display_scale ({})", d.key),
                s,
                "must be positive and finite",
            ));
        }
    }
    Ok(())
}

fn validate_target(t: &TargetSpec) -> Result<(), IdentifyError> {
    match (t.kind, &t.path) {
        (TargetKind::Csv, None) => {
            return Err(invalid(
                "target.path",
                "none",
                "is needed for kind = \"csv\"",
            ))
        }
        (TargetKind::Simulated, Some(p)) => {
            return Err(invalid(
                "target.path",
                p.display(),
                "is only read for kind = \"csv\"",
            ))
        }
        _ => {}
    }
    if t.kind == TargetKind::Simulated && !is_default_time_column(&t.time_column) {
        return Err(invalid(
            "target.time_column",
            &t.time_column,
            "is only read for kind = \"csv\" (a simulated target has the rig's sample times)",
        ));
    }
    if let Some(list) = &t.columns {
        if t.column.is_some() {
            return Err(invalid(
                "target.columns",
                format!("{list:?}"),
                "give either column or columns, not both",
            ));
        }
        if list.is_empty() {
            return Err(invalid(
                "target.columns",
                "[]",
                "needs at least one response column (leave columns out for w_mid alone)",
            ));
        }
    }
    let columns = t.response_columns();
    if let Some((i, c)) = columns
        .iter()
        .enumerate()
        .find(|(i, c)| columns[..*i].contains(c))
    {
        return Err(invalid(
            "target.columns",
            format!("{columns:?}"),
            &format!(
                "lists {c:?} twice (entries {} and {}): each response column once (to weigh one column more, give target.weights)",
                columns.iter().position(|x| x == c).unwrap_or(0) + 1,
                i + 1
            ),
        ));
    }
    let n = columns.len();
    if !t.weights.is_empty() && t.weights.len() != n {
        return Err(invalid(
            "target.weights",
            format!("{:?}", t.weights),
            &format!("must have one weight per response column ({n})"),
        ));
    }
    if let Some(w) = t.weights.iter().find(|w| !w.is_finite() || **w <= 0.0) {
        return Err(invalid(
            "target.weights",
            w,
            "every weight must be positive and finite",
        ));
    }
    if let Some(noise) = &t.noise {
        validate_noise(noise)?;
    }
    Ok(())
}

/// The signal-to-noise ratios a target's noise may have (dB): the range of the study
/// files' `snr_db` fields. Below -20 dB the noise is ten times the signal and the fit
/// tells nothing; above 120 dB the noise is below the simulation's own error.
const SNR_DB: std::ops::RangeInclusive<f64> = -20.0..=120.0;

fn validate_noise(n: &NoiseSpec) -> Result<(), IdentifyError> {
    match (n.sigma_m, n.snr_db) {
        (Some(_), Some(_)) | (None, None) => Err(invalid(
            "target.noise",
            match (n.sigma_m, n.snr_db) {
                (Some(s), Some(db)) => {
                    format!("sigma_m = {}, snr_db = {}", fmt_num(s), fmt_num(db))
                }
                _ => "neither sigma_m nor snr_db".into(),
            },
            "give exactly one of sigma_m and snr_db",
        )),
        (Some(s), None) if !s.is_finite() || s < 0.0 => Err(invalid(
            "target.noise.sigma_m",
            s,
            "must be zero or positive and finite",
        )),
        (None, Some(db)) if !(db.is_finite() && SNR_DB.contains(&db)) => Err(invalid(
            "target.noise.snr_db",
            db,
            "must be finite, in [-20, 120] dB",
        )),
        _ => Ok(()),
    }
}

/// The resolved design of an experiment (its `[[design]]` tables; a file in the paper's
/// form has them made from its paper fields when it is read).
pub fn designs(exp: &Experiment) -> Vec<Design> {
    exp.design
        .iter()
        .map(|d| Design {
            key: d.key.clone(),
            bound: crate::problem::Bound::new(d.bounds[0], d.bounds[1]),
            reference: d.reference,
            display_unit: d.display_unit.clone(),
            display_scale: d.display_scale.unwrap_or(1.0),
        })
        .collect()
}

impl DesignSpec {
    /// The success tolerance (SI): the file's, else 1 % of the bound width.
    pub(crate) fn success_tolerance(&self) -> f64 {
        self.tolerance
            .unwrap_or(0.01 * (self.bounds[1] - self.bounds[0]))
    }
}

/// The success test, the only one (robustness runs, the optimiser comparison, the
/// report): every design variable within its tolerance of the reference (all SI).
pub(crate) fn within_tolerances(x: &[f64], reference: &[f64], tolerances: &[f64]) -> bool {
    x.len() == reference.len()
        && x.len() == tolerances.len()
        && x.iter()
            .zip(reference)
            .zip(tolerances)
            .all(|((x, r), t)| (x - r).abs() <= *t)
}

/// Load the experiment's rig, resolve its design keys, read or simulate the target, add
/// the noise and build the identification problem. Nothing is written.
pub fn build(exp: &LoadedExperiment) -> Result<(AnyRig, Identification), IdentifyError> {
    let rig = AnyRig::load(&exp.rig_path(), &exp.experiment.rig_set)?;
    let problem = build_on(exp, &rig)?;
    Ok((rig, problem))
}

/// [`build`] on an already loaded rig.
pub(crate) fn build_on(
    exp: &LoadedExperiment,
    rig: &AnyRig,
) -> Result<Identification, IdentifyError> {
    build_at(exp, rig, None, 0)
}

/// A problem instance of a simulated target: the target simulated at `reference`
/// instead of the design tables' references, its noise seed offset by `seed`.
pub(crate) fn build_instance(
    exp: &LoadedExperiment,
    rig: &AnyRig,
    reference: &[f64],
    seed: u64,
) -> Result<Identification, IdentifyError> {
    build_at(exp, rig, Some(reference), seed)
}

fn build_at(
    exp: &LoadedExperiment,
    rig: &AnyRig,
    at: Option<&[f64]>,
    noise_offset: u64,
) -> Result<Identification, IdentifyError> {
    let e = &exp.experiment;
    let designs = designs(e);
    let template = RigTemplate::new(rig.clone())?;
    for (i, d) in designs.iter().enumerate() {
        template.resolve(&format!("design[{i}].key"), &d.key)?;
    }
    let spec = e.target.clone().unwrap_or_default();
    validate(&e.design, Some(&spec))?;
    let columns = spec.response_columns();
    target::check_columns(rig, &columns)?;
    let mut tgt = match spec.kind {
        TargetKind::Simulated => {
            let reference: Vec<f64> = match at {
                Some(r) => r.to_vec(),
                None => designs.iter().filter_map(|d| d.reference).collect(),
            };
            Target::simulated(&template, &designs, &reference, &columns)?
        }
        TargetKind::Csv => {
            let times = rig.times();
            Target::from_csv(
                &target_path(exp, &spec),
                &spec.time_column,
                &columns,
                &times,
            )?
        }
    };
    moving(&tgt, &spec, || target_path(exp, &spec))?;
    if spec.kind == TargetKind::Csv {
        scorable(&tgt.values, &[], || {
            (
                "target.path".into(),
                target_path(exp, &spec).display().to_string(),
            )
        })?;
    }
    if let Some(noise) = &spec.noise {
        let mut noise = noise.clone();
        noise.seed = noise.seed.wrapping_add(noise_offset);
        tgt.add_noise(&noise);
        scorable(&tgt.values, &[], || match (noise.sigma_m, noise.snr_db) {
            (Some(s), _) => ("target.noise.sigma_m".into(), crate::rig::fmt_num(s)),
            (_, Some(db)) => ("target.noise.snr_db".into(), crate::rig::fmt_num(db)),
            _ => ("target.noise".into(), "(none)".into()),
        })?;
    }
    let weights = (!spec.weights.is_empty()).then(|| spec.weights.clone());
    if let Some(w) = &weights {
        scorable(&tgt.values, w, || {
            ("target.weights".into(), format!("{:?}", spec.weights))
        })?;
    }
    Identification::new(rig.clone(), designs, tgt, weights)
}

/// A noise-free target column that is 0 at every sample (to f64 precision: its squares
/// underflow) tells no design from another:
/// refused when every column is (nothing to fit; no optimum could be verified on a
/// relative scale), and when its default weight, 1 / RMS, would be infinite.
fn moving(
    tgt: &Target,
    spec: &TargetSpec,
    path: impl FnOnce() -> PathBuf,
) -> Result<(), IdentifyError> {
    let still: Vec<&str> = tgt
        .columns
        .iter()
        .zip(&tgt.values)
        .filter(|(_, v)| target::rms(v) == 0.0)
        .map(|(c, _)| c.as_str())
        .collect();
    let Some(first) = still.first() else {
        return Ok(());
    };
    let all = still.len() == tgt.columns.len();
    if !all && (!spec.weights.is_empty() || tgt.columns.len() == 1) {
        return Ok(());
    }
    let (field, value, what) = match spec.kind {
        TargetKind::Simulated => (
            "target",
            format!("{first} simulated at the reference design"),
            "is 0 at every sample, to f64 precision (the rig at the reference does not move this response: drive.omega = 0, say)".to_string(),
        ),
        TargetKind::Csv => (
            "target.path",
            path().display().to_string(),
            format!("column {first} is 0 at every sample, to f64 precision"),
        ),
    };
    let rule = if all {
        format!("{what}: no design can be told from another by it and no optimum can be verified")
    } else {
        format!("{what}: its default weight 1 / RMS is infinite; give target.weights, or leave the column out")
    };
    Err(invalid(field, value, &rule))
}

/// The cost (the RMS of the weighted residuals) stays a finite number for every design
/// whose response is within the target's own scale: the weighted target, doubled, has
/// finite values and a finite sum of squares. Otherwise every design would be
/// penalised; the field that made the target so is named.
fn scorable(
    values: &[Vec<f64>],
    weights: &[f64],
    field: impl FnOnce() -> (String, String),
) -> Result<(), IdentifyError> {
    let mut sum = 0.0_f64;
    for (c, column) in values.iter().enumerate() {
        let w = weights.get(c).copied().unwrap_or(1.0);
        for v in column {
            let x = 2.0 * w * v;
            sum += x * x;
        }
    }
    if sum.is_finite() {
        return Ok(());
    }
    let (field, value) = field();
    Err(crate::identify::IdentifyError::Invalid {
        field,
        value,
        rule: "makes the weighted target too large for its least-squares cost to be a finite number (no design could be scored); the weighted target's values must stay far below 1e150".into(),
    })
}

/// Both bounds of design `i` inside its rig field's own range (the rule the rig file
/// states for the field whatever the other fields are): a design variable can then take
/// every value of its bounds. Corners that break a rule between fields (l1 < l2, the
/// four-bar's assembly) remain penalised designs.
fn check_field_range(template: &RigTemplate, i: usize, d: &Design) -> Result<(), IdentifyError> {
    let parts = [d.key.split('.').map(String::from).collect::<Vec<_>>()];
    for (name, v) in [("lower", d.bound.lower), ("upper", d.bound.upper)] {
        if let Err(IdentifyError::Rig(RigError::Range { field, value, rule })) =
            template.rig_with(&parts, &[v])
        {
            if field == d.key {
                return Err(invalid(
                    &format!("design[{i}].bounds ({})", d.key),
                    super::fmt_pair([d.bound.lower, d.bound.upper]),
                    &format!("the {name} bound {value} is not an admissible {field}, which {rule}"),
                ));
            }
        }
    }
    Ok(())
}

/// A CSV target's path, relative to the experiment file.
fn target_path(exp: &LoadedExperiment, spec: &TargetSpec) -> PathBuf {
    let rel = spec.path.clone().unwrap_or_default();
    exp.path
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(rel)
}

/// Build the experiment's problem and fit it from the default start
/// ([`crate::identify::run::fit`]).
pub fn fit(
    exp: &LoadedExperiment,
    opts: &LmOptions,
    profile_points: usize,
) -> Result<IdentifySummary, IdentifyError> {
    let (_, problem) = build(exp)?;
    let start = run::default_start(&problem);
    run::fit(&problem, &start, opts, profile_points)
}

/// Load-time checks that need the rig (called from `LoadedExperiment::load`): the rig loads, every design key is
/// a real-valued rig field, the response columns exist and a CSV target reads with the
/// rig's sample times and no NaN. No simulation is run and nothing is written.
pub(crate) fn check(exp: &LoadedExperiment) -> Result<(), IdentifyError> {
    let e = &exp.experiment;
    let rig = AnyRig::load(&exp.rig_path(), &e.rig_set)?;
    let template = RigTemplate::new(rig.clone())?;
    for (i, d) in designs(e).iter().enumerate() {
        template.resolve(&format!("design[{i}].key"), &d.key)?;
        check_field_range(&template, i, d)?;
    }
    let spec = e.target.clone().unwrap_or_default();
    let columns = spec.response_columns();
    target::check_columns(&rig, &columns)?;
    if spec.kind == TargetKind::Csv {
        let times = rig.times();
        let path = target_path(exp, &spec);
        let tgt = Target::from_csv(&path, &spec.time_column, &columns, &times)?;
        moving(&tgt, &spec, || path)?;
    }
    Ok(())
}
