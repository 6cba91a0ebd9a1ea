//! The study files of `reproduce` (`experiments/studies/*.toml`): what the reproduction
//! runs, declared as data. Each file names its kind with `study = "..."`:
//!
//! | `study`            | fields                                                       |
//! |--------------------|--------------------------------------------------------------|
//! | `"scenarios"`      | `experiments` (folder), `robustness_seeds`, `[claims]` (verdict thresholds), `[local_minima]` (methods, budget) |
//! | `"landscape"`      | `scenario`, `grid = [n1, n2]`, `paths` (scenario)            |
//! | `"variants"`       | `rigs` (folder of rig variant files), `seeds`                |
//! | `"comparison"`     | `scenarios` (names), `seeds` (instances), `budget`, `[cheapest]` (the rule of "cheapest method") |
//! | `"identification"` | see [`crate::experiment::file::study_file`]                          |
//!
//! Paths are relative to the study file. A folder holds at most one file of each kind;
//! `scenarios` and `landscape` are required, the others optional (a study without its
//! file is not run). Every field is checked on load, and an error names the file, the
//! field, its value and the rule. The command line may override the seeds and budgets
//! (quick runs), never the choice of experiments.

use crate::experiment::file::study_file::LoadedStudy;
use crate::experiment::studies::study::{Budget, CompareBudget};
use crate::experiment::verdicts::variants::VariantBudget;
use crate::experiment::{invalid, ExperimentError};
use crate::io::MAX_TOML_BYTES;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest seed count and grid size a study file may ask for (memory and time; the
/// resource estimate of the run is the finer check).
pub(crate) const MAX_SEEDS: u64 = 10_000;
pub(crate) const MAX_GRID: usize = 2_000;
pub(crate) const MAX_BUDGET: u64 = 1_000_000;

/// The kinds of study `reproduce` knows.
pub(crate) const KINDS: [&str; 6] = [
    "scenarios",
    "landscape",
    "variants",
    "comparison",
    "identification",
    "four-bar",
];

#[derive(Deserialize)]
struct Tag {
    study: Option<toml::Value>,
}

/// `study = "scenarios"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenariosStudy {
    /// Folder of the experiment files (and of its `variants/` folder).
    pub experiments: PathBuf,
    /// GA seeds 0..N-1 per scenario.
    pub robustness_seeds: u64,
    /// The thresholds of the claims' verdicts and of the calibration check.
    pub claims: ClaimRules,
    /// The local methods run from each initial chromosome alone.
    pub local_minima: LocalMinimaStudy,
}

/// The rules of the report's verdicts and of the local-minima runs, as the study files
/// declare them; `reproduction.json` holds them, so that the report reads them from the
/// results folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    pub claims: ClaimRules,
    pub local_minima: LocalMinimaStudy,
    /// None without a comparison study.
    pub cheapest: Option<CheapestRule>,
}

/// `[claims]` of the scenarios study: the thresholds behind the verdicts on the paper's
/// claims (C1-C5) and the calibration check. The paper states its claims in words; these
/// numbers are ours, and the report prints them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimRules {
    /// C1 holds if the success fraction of both reduced 50-generation runs is at least this.
    pub c1_success_min: f64,
    /// C3 holds if the success fraction of both enlarged 10-chromosome runs is below this.
    pub c3_success_max: f64,
    /// C4 holds if the success fraction of the enlarged 20 x 250 run is at least this.
    pub c4_success_min: f64,
    /// C5 holds if the two-sided Mann-Whitney p value is at least this.
    pub c5_alpha: f64,
    /// Calibration: our errors at the paper's designs should lie within this factor of
    /// the paper's.
    pub calibration_factor: f64,
    /// A design at least this many times farther from the reference than another should
    /// not have the lower error (the error-against-distance check of the paper's numbers).
    pub discordance_distance_factor: f64,
}

/// `[local_minima]` of the scenarios study: where each local method ends when started
/// from one initial chromosome alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalMinimaStudy {
    /// Registry methods, in report order.
    pub methods: Vec<String>,
    /// Simulations per run.
    pub budget: u64,
}

/// `[cheapest]` of the comparison study: "cheapest method" is the method, among those
/// whose runs succeed in at least `min_success` of the instances, with the smallest ERT
/// to the error `target_m` (one of the comparison's recorded targets).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheapestRule {
    pub min_success: f64,
    /// m.
    pub target_m: f64,
}

/// `study = "landscape"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandscapeStudy {
    /// The scenario whose box, target and population are mapped.
    pub scenario: String,
    /// Grid points along l1 and l2.
    pub grid: [usize; 2],
    /// The scenario whose robustness runs give the local ends drawn on the map.
    pub paths: String,
}

/// `study = "variants"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantsStudy {
    /// Folder of the rig variant files.
    pub rigs: PathBuf,
    /// GA seeds 0..N-1 per paper scenario and variant.
    pub seeds: u64,
}

/// `study = "comparison"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonStudy {
    /// Scenario names compared on, in report order.
    pub scenarios: Vec<String>,
    /// Problem instances 0..N-1 per method.
    pub seeds: u64,
    /// Simulations per run.
    pub budget: u64,
    /// The rule of "cheapest method".
    pub cheapest: CheapestRule,
}

/// Every study file of a folder, checked, with paths resolved against it.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyPlan {
    pub scenarios: ScenariosStudy,
    pub landscape: LandscapeStudy,
    pub variants: Option<VariantsStudy>,
    pub comparison: Option<ComparisonStudy>,
    /// The identification study file (checked on load, run by the study itself).
    pub identification: Option<PathBuf>,
    /// The four-bar study file (checked on load).
    pub four_bar: Option<PathBuf>,
}

fn file_error(path: &Path, e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::File {
        path: path.display().to_string(),
        reason: e.to_string().replace('\n', " "),
    }
}

fn parse<T: for<'de> Deserialize<'de>>(path: &Path, text: &str) -> Result<T, ExperimentError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| file_error(path, e))?;
    table.remove("study");
    T::deserialize(table).map_err(|e| file_error(path, e))
}

fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
    path: &Path,
    field: &str,
    v: T,
    range: std::ops::RangeInclusive<T>,
) -> Result<(), ExperimentError> {
    if range.contains(&v) {
        Ok(())
    } else {
        Err(invalid(
            &format!("{}: {field}", path.display()),
            v,
            &format!("must lie in {}..={}", range.start(), range.end()),
        ))
    }
}

/// `v` finite and `ok`, else an error naming the file, the field and `rule`.
fn check_fraction(
    path: &Path,
    field: &str,
    v: f64,
    ok: bool,
    rule: &str,
) -> Result<(), ExperimentError> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            &format!("{}: {field}", path.display()),
            crate::rig::fmt_num(v),
            rule,
        ))
    }
}

fn check_claims(path: &Path, c: &ClaimRules) -> Result<(), ExperimentError> {
    for (field, v) in [
        ("claims.c1_success_min", c.c1_success_min),
        ("claims.c3_success_max", c.c3_success_max),
        ("claims.c4_success_min", c.c4_success_min),
    ] {
        check_fraction(
            path,
            field,
            v,
            v > 0.0 && v <= 1.0,
            "must be a success fraction in (0, 1]",
        )?;
    }
    if c.c3_success_max > c.c1_success_min.min(c.c4_success_min) {
        return Err(invalid(
            &format!("{}: claims.c3_success_max", path.display()),
            crate::rig::fmt_num(c.c3_success_max),
            &format!(
                "must not exceed c1_success_min ({}) or c4_success_min ({}): a success fraction cannot count as failing and as succeeding",
                crate::rig::fmt_num(c.c1_success_min),
                crate::rig::fmt_num(c.c4_success_min)
            ),
        ));
    }
    check_fraction(
        path,
        "claims.c5_alpha",
        c.c5_alpha,
        c.c5_alpha > 0.0 && c.c5_alpha < 1.0,
        "must be a significance level in (0, 1)",
    )?;
    for (field, v) in [
        ("claims.calibration_factor", c.calibration_factor),
        (
            "claims.discordance_distance_factor",
            c.discordance_distance_factor,
        ),
    ] {
        check_fraction(path, field, v, v > 1.0, "must be a finite factor > 1")?;
    }
    Ok(())
}

/// The registry methods that run from one given design (a descent, a simplex, a search
/// distribution centred on it): those `[local_minima]` may start from a chromosome alone.
pub(crate) const LOCAL_METHODS: [&str; 3] = ["levenberg-marquardt", "nelder-mead", "cma-es"];

fn check_local(path: &Path, l: &LocalMinimaStudy) -> Result<(), ExperimentError> {
    in_range(path, "local_minima.budget", l.budget, 1..=10_000)?;
    if l.methods.is_empty() {
        return Err(invalid(
            &format!("{}: local_minima.methods", path.display()),
            "[]",
            &format!("names at least one of {}", LOCAL_METHODS.join(", ")),
        ));
    }
    for (i, m) in l.methods.iter().enumerate() {
        let field = format!("{}: local_minima.methods[{i}]", path.display());
        if !LOCAL_METHODS.contains(&m.as_str()) {
            return Err(invalid(
                &field,
                m,
                &format!(
                    "must be a method that runs from one given design: {}",
                    LOCAL_METHODS.join(", ")
                ),
            ));
        }
        if l.methods[..i].contains(m) {
            return Err(invalid(&field, m, "is listed twice"));
        }
    }
    Ok(())
}

fn check_cheapest(path: &Path, c: &CheapestRule) -> Result<(), ExperimentError> {
    check_fraction(
        path,
        "cheapest.min_success",
        c.min_success,
        c.min_success > 0.0 && c.min_success <= 1.0,
        "must be a success fraction in (0, 1]",
    )?;
    let targets = crate::solve::stats::targets();
    if !targets
        .iter()
        .any(|t| crate::solve::stats::same_target(c.target_m, *t))
    {
        return Err(invalid(
            &format!("{}: cheapest.target_m", path.display()),
            crate::rig::fmt_num(c.target_m),
            &format!(
                "must be one of the comparison's error targets, {} per decade from {} to {} m",
                crate::solve::stats::TARGETS_PER_DECADE,
                crate::rig::fmt_num(targets[0]),
                crate::rig::fmt_num(targets[targets.len() - 1])
            ),
        ));
    }
    Ok(())
}

impl Rules {
    /// Every rule within its range; `path` is where they were read (a study folder or a
    /// results folder's index), named in the error with the field.
    pub(crate) fn check(&self, path: &Path) -> Result<(), ExperimentError> {
        check_claims(path, &self.claims)?;
        check_local(path, &self.local_minima)?;
        self.cheapest
            .as_ref()
            .map_or(Ok(()), |c| check_cheapest(path, c))
    }
}

impl StudyPlan {
    /// Read and check every `*.toml` of `dir`.
    pub fn load(dir: &Path) -> Result<Self, ExperimentError> {
        let files = crate::experiment::studies::study::toml_files(dir)?;
        let (mut scenarios, mut landscape, mut variants, mut comparison, mut identification) =
            (None, None, None, None, None);
        let mut four_bar = None;
        let mut seen: Vec<(String, &Path)> = Vec::new();
        for f in &files {
            let text = crate::io::read_input_to_string("study file", f, MAX_TOML_BYTES)?;
            let tag: Tag = toml::from_str(&text).map_err(|e| file_error(f, e))?;
            let kind = match tag.study {
                Some(toml::Value::String(s)) => s,
                other => {
                    return Err(invalid(
                        &format!("{}: study", f.display()),
                        other.map_or("(missing)".to_string(), |v| v.to_string()),
                        &format!("names the kind of study, one of {}", KINDS.join(", ")),
                    ))
                }
            };
            if let Some((_, first)) = seen.iter().find(|(k, _)| *k == kind) {
                return Err(invalid(
                    &format!("{}: study", f.display()),
                    &kind,
                    &format!(
                        "{} is of this kind too: a folder holds one file per kind",
                        first.display()
                    ),
                ));
            }
            seen.push((kind.clone(), f));
            let dir = f.parent().unwrap_or(Path::new("."));
            match kind.as_str() {
                "scenarios" => {
                    let mut s: ScenariosStudy = parse(f, &text)?;
                    in_range(f, "robustness_seeds", s.robustness_seeds, 1..=MAX_SEEDS)?;
                    check_claims(f, &s.claims)?;
                    check_local(f, &s.local_minima)?;
                    s.experiments = dir.join(&s.experiments);
                    scenarios = Some(s);
                }
                "landscape" => {
                    let s: LandscapeStudy = parse(f, &text)?;
                    in_range(f, "grid[0]", s.grid[0], 2..=MAX_GRID)?;
                    in_range(f, "grid[1]", s.grid[1], 2..=MAX_GRID)?;
                    landscape = Some(s);
                }
                "variants" => {
                    let mut s: VariantsStudy = parse(f, &text)?;
                    in_range(f, "seeds", s.seeds, 1..=MAX_SEEDS)?;
                    s.rigs = dir.join(&s.rigs);
                    variants = Some(s);
                }
                "comparison" => {
                    let s: ComparisonStudy = parse(f, &text)?;
                    in_range(f, "seeds", s.seeds, 1..=MAX_SEEDS)?;
                    in_range(f, "budget", s.budget, 1..=MAX_BUDGET)?;
                    if s.scenarios.is_empty() {
                        return Err(invalid(
                            &format!("{}: scenarios", f.display()),
                            "[]",
                            "names at least one scenario",
                        ));
                    }
                    check_cheapest(f, &s.cheapest)?;
                    comparison = Some(s);
                }
                "identification" => {
                    LoadedStudy::load(f)?;
                    identification = Some(f.clone());
                }
                "four-bar" => {
                    super::four_bar_study::FourBarStudy::load(f)?;
                    four_bar = Some(f.clone());
                }
                other => {
                    return Err(invalid(
                        &format!("{}: study", f.display()),
                        other,
                        &format!("must be one of {}", KINDS.join(", ")),
                    ))
                }
            }
        }
        let missing = |kind: &str| {
            invalid(
                &dir.display().to_string(),
                format!("(no study = \"{kind}\")"),
                "a study folder needs one scenarios file and one landscape file",
            )
        };
        Ok(Self {
            scenarios: scenarios.ok_or_else(|| missing("scenarios"))?,
            landscape: landscape.ok_or_else(|| missing("landscape"))?,
            variants,
            comparison,
            identification,
            four_bar,
        })
    }

    /// The reproduction's budget as the files declare it (no generation cap).
    pub fn budget(&self) -> Budget {
        let compare = self.comparison.as_ref().map(|c| CompareBudget {
            seeds: c.seeds,
            budget: c.budget,
            scenarios: c.scenarios.clone(),
        });
        Budget {
            seeds: self.scenarios.robustness_seeds,
            max_generations: None,
            landscape: (self.landscape.grid[0], self.landscape.grid[1]),
            landscape_scenario: self.landscape.scenario.clone(),
            paths_scenario: self.landscape.paths.clone(),
            compare,
            identification: self.identification.clone(),
            rules: Some(Rules {
                claims: self.scenarios.claims,
                local_minima: self.scenarios.local_minima.clone(),
                cheapest: self.comparison.as_ref().map(|c| c.cheapest),
            }),
        }
    }

    /// The rig-variant study's folder and budget, if the folder has a variants file.
    pub fn variant_budget(&self) -> Option<(PathBuf, VariantBudget)> {
        self.variants.as_ref().map(|v| {
            (
                v.rigs.clone(),
                VariantBudget {
                    seeds: v.seeds,
                    max_generations: None,
                    claims: self.scenarios.claims,
                },
            )
        })
    }
}
