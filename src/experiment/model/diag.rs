//! Two sections of the [`ReportModel`](crate::experiment::model::ReportModel): where the paper's
//! designs come from (nearest and best initial chromosomes, Tables I and II) and the
//! paper's inconsistencies (contradicting intervals, CPU times, errors against distance).
//! Numbers only; `templates/REPORT.md.j2` words them.

use crate::experiment::file::meta::Family;
use crate::experiment::model::{of_family, COINCIDENT_MM, SEC_V_L1_MIN_MM, SENSITIVITY_STEP_MM};
use crate::experiment::results::{Results, ScenarioRecord};
use crate::experiment::verdicts::claims::ClaimsFile;
use serde::Serialize;

/// Section "Where the paper's designs come from".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostics {
    pub rows: Vec<DiagRow>,
    pub facts: Vec<CoincidentFact>,
    pub enlarged_start: Option<EnlargedStart>,
    /// Paper scenarios whose result is worse than their best initial chromosome.
    pub worse: Vec<String>,
    /// Paper scenarios with a paper design to check.
    pub n_checked: usize,
}

/// The paper's result against the scenario's best initial chromosome (our model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Comparison {
    Better,
    Equal,
    Worse,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiagRow {
    pub scenario: String,
    pub paper_mm: [f64; 2],
    /// C-number (1-based) of the nearest initial chromosome, and its distance (mm).
    pub nearest: usize,
    pub nearest_distance_mm: f64,
    /// C-number (1-based) of the best initial chromosome under our model, its error (m).
    pub best_initial: usize,
    pub best_initial_error_m: f64,
    pub our_error_m: f64,
    pub comparison: Comparison,
    /// our_error_m / best_initial_error_m.
    pub factor: f64,
}

/// A paper result that (almost) is one of its initial chromosomes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoincidentFact {
    pub scenario: String,
    pub paper_mm: [f64; 2],
    pub table: String,
    pub chromosome: usize,
    pub chromosome_mm: Option<[f64; 2]>,
    pub exact: bool,
    pub distance_mm: f64,
    pub worse: bool,
    pub best_initial: usize,
    pub best_initial_error_m: f64,
}

/// Why the enlarged interval is easy under our model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnlargedStart {
    pub best_initial: usize,
    pub chromosome_mm: [f64; 2],
    pub l1_off_mm: f64,
    pub l2_off_mm: f64,
    pub sensitivity: Option<Sensitivity>,
}

/// Errors on the landscape one step from the reference along l1 (a) and l2 (b).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    pub more_on_l2: bool,
    pub a_mm: [f64; 2],
    pub a_error_m: f64,
    pub b_mm: [f64; 2],
    pub b_error_m: f64,
}

fn diag_row(s: &ScenarioRecord) -> Option<DiagRow> {
    let (p, pc) = (s.experiment.paper.as_ref()?, s.paper_check.as_ref()?);
    let comparison = match pc.our_error_m.partial_cmp(&pc.best_initial_error_m) {
        Some(std::cmp::Ordering::Less) => Comparison::Better,
        Some(std::cmp::Ordering::Equal) => Comparison::Equal,
        _ => Comparison::Worse,
    };
    Some(DiagRow {
        scenario: s.experiment.name.clone(),
        paper_mm: [p.l1_mm, p.l2_mm],
        nearest: pc.nearest_initial + 1,
        nearest_distance_mm: pc.nearest_distance_mm,
        best_initial: pc.best_initial + 1,
        best_initial_error_m: pc.best_initial_error_m,
        our_error_m: pc.our_error_m,
        comparison,
        factor: pc.our_error_m / pc.best_initial_error_m,
    })
}

fn coincident_fact(s: &ScenarioRecord) -> Option<CoincidentFact> {
    let (p, pc) = (s.experiment.paper.as_ref()?, s.paper_check.as_ref()?);
    if pc.nearest_distance_mm > COINCIDENT_MM || !s.is_paper() {
        return None;
    }
    let chromosome_mm = s
        .experiment
        .chromosomes_mm()
        .and_then(|c| c.get(pc.nearest_initial).copied());
    Some(CoincidentFact {
        scenario: s.experiment.name.clone(),
        paper_mm: [p.l1_mm, p.l2_mm],
        table: s.table(),
        chromosome: pc.nearest_initial + 1,
        chromosome_mm,
        exact: pc.nearest_distance_mm < 1e-9,
        distance_mm: pc.nearest_distance_mm,
        worse: pc.our_error_m > pc.best_initial_error_m,
        best_initial: pc.best_initial + 1,
        best_initial_error_m: pc.best_initial_error_m,
    })
}

/// Error (m) on the landscape grid point nearest to (l1, l2) mm, with that point.
fn landscape_at(rep: &Results, l1: f64, l2: f64) -> Option<([f64; 2], f64)> {
    let l = &rep.landscape;
    let nearest = |g: &[f64], v: f64| {
        g.iter()
            .enumerate()
            .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
            .map(|(i, _)| i)
    };
    let (i1, i2) = (nearest(&l.l1_mm, l1)?, nearest(&l.l2_mm, l2)?);
    let e = *l.error_m.get(i2 * l.l1_mm.len() + i1)?;
    Some(([l.l1_mm[i1], l.l2_mm[i2]], e))
}

/// The enlarged scenario with the largest initial population (the last such one).
fn biggest_enlarged(rep: &Results) -> Option<&ScenarioRecord> {
    of_family(rep, Family::Enlarged)
        .into_iter()
        .max_by_key(|s| s.experiment.population_size())
}

fn enlarged_start(rep: &Results) -> Option<EnlargedStart> {
    let s = biggest_enlarged(rep)?;
    let pc = s.paper_check.as_ref()?;
    let chromosomes_mm = s.experiment.chromosomes_mm()?;
    let c = *chromosomes_mm.get(pc.best_initial)?;
    let r = s.experiment.reference_mm();
    let step = SENSITIVITY_STEP_MM;
    let sensitivity = match (
        landscape_at(rep, r[0] + step, r[1]),
        landscape_at(rep, r[0], r[1] + step),
    ) {
        (Some((a, ea)), Some((b, eb)))
            if (a[0] - r[0]).abs() >= step / 2.0
                && (b[1] - r[1]).abs() >= step / 2.0
                && ea.is_finite()
                && eb.is_finite() =>
        {
            Some(Sensitivity {
                more_on_l2: eb > ea,
                a_mm: a,
                a_error_m: ea,
                b_mm: b,
                b_error_m: eb,
            })
        }
        _ => None,
    };
    Some(EnlargedStart {
        best_initial: pc.best_initial + 1,
        chromosome_mm: c,
        l1_off_mm: (c[0] - r[0]).abs(),
        l2_off_mm: (c[1] - r[1]).abs(),
        sensitivity,
    })
}

/// Section 4 of the report.
pub(crate) fn diagnostics(rep: &Results) -> Diagnostics {
    let rows: Vec<DiagRow> = rep.scenarios.iter().filter_map(diag_row).collect();
    let paper: Vec<&str> = rep
        .scenarios
        .iter()
        .filter(|s| s.is_paper())
        .map(|s| s.experiment.name.as_str())
        .collect();
    Diagnostics {
        worse: rows
            .iter()
            .filter(|r| r.comparison == Comparison::Worse && paper.contains(&r.scenario.as_str()))
            .map(|r| r.scenario.clone())
            .collect(),
        n_checked: rep
            .scenarios
            .iter()
            .filter(|s| s.is_paper() && s.paper_check.is_some())
            .count(),
        facts: rep.scenarios.iter().filter_map(coincident_fact).collect(),
        enlarged_start: enlarged_start(rep),
        rows,
    }
}

/// Section "The paper's inconsistencies and our assumptions".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inconsistencies {
    pub notes: Vec<NoteGroup>,
    pub readings: Vec<Reading>,
    pub enlarged: Option<EnlargedInterval>,
    pub identical_cpu: Vec<IdenticalCpu>,
    pub cpu_rows: Vec<CpuRow>,
    pub inaccurate: Option<Inaccurate>,
    /// `"scenario = Table C<n>"` for paper results that are initial chromosomes.
    pub coincident: Vec<[String; 3]>,
}

/// One note of the experiment files and the scenarios that carry it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoteGroup {
    pub note: String,
    pub all: bool,
    pub scenarios: Vec<String>,
}

/// How the paper's numbers were read for some scenarios.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reading {
    pub source: String,
    pub remark: String,
    pub scenarios: Vec<String>,
}

/// The contradicting l1 intervals of the enlarged scenarios.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnlargedInterval {
    /// (C-number, l1 mm) of the chromosomes below the sec. V lower bound.
    pub below: Vec<(usize, f64)>,
    pub l1_mm: [f64; 2],
    pub variants: Vec<String>,
}

/// Two paper scenarios with the same CPU time but different generations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdenticalCpu {
    pub cpu_s: f64,
    pub a: String,
    pub b: String,
    pub generations_a: usize,
    pub generations_b: usize,
    pub times: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CpuRow {
    pub scenario: String,
    pub cpu_s: f64,
    pub per_generation_s: f64,
    pub per_chromosome_generation_s: f64,
}

/// A result the paper calls inaccurate but whose error is lower than closer designs'.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inaccurate {
    pub paper_mm: [f64; 2],
    pub distance_mm: f64,
    pub paper_error: f64,
    /// (scenario, paper error, distance mm) of closer designs with a larger error.
    pub closer: Vec<(String, f64, f64)>,
    pub our_error_m: f64,
    pub ratio: f64,
}

/// Equal notes grouped; notes naming the variant file differ only in its size, which is
/// replaced by a placeholder before grouping.
fn note_groups(rep: &Results) -> Vec<NoteGroup> {
    let mut groups: Vec<NoteGroup> = Vec::new();
    for s in &rep.scenarios {
        let name = &s.experiment.name;
        let size = s.meta().map(|m| m.size());
        for note in &s.experiment.notes {
            let generic = match &size {
                Some(z) => note.replace(&format!("-{z}.toml"), "-<size>.toml"),
                None => note.clone(),
            };
            match groups.iter_mut().find(|g| g.note == generic) {
                Some(g) => g.scenarios.push(name.clone()),
                None => groups.push(NoteGroup {
                    note: generic,
                    all: false,
                    scenarios: vec![name.clone()],
                }),
            }
        }
    }
    for g in &mut groups {
        g.all = g.scenarios.len() == rep.scenarios.len();
    }
    groups
}

fn readings(rep: &Results) -> Vec<Reading> {
    let mut out: Vec<Reading> = Vec::new();
    for s in &rep.scenarios {
        let Some(p) = s.experiment.paper.as_ref().filter(|p| !p.remark.is_empty()) else {
            continue;
        };
        match out
            .iter_mut()
            .find(|r| r.source == p.source && r.remark == p.remark)
        {
            Some(r) => r.scenarios.push(s.experiment.name.clone()),
            None => out.push(Reading {
                source: p.source.clone(),
                remark: p.remark.clone(),
                scenarios: vec![s.experiment.name.clone()],
            }),
        }
    }
    out
}

fn enlarged_interval(rep: &Results) -> Option<EnlargedInterval> {
    let big = biggest_enlarged(rep)?;
    let variants = of_family(rep, Family::Enlarged30);
    let lower = variants
        .first()
        .map_or(SEC_V_L1_MIN_MM, |v| v.experiment.bounds_mm()[0][0]);
    let below = big
        .experiment
        .chromosomes_mm()
        .unwrap_or_default()
        .iter()
        .enumerate()
        .filter(|(_, c)| c[0] < lower)
        .map(|(i, c)| (i + 1, c[0]))
        .collect();
    Some(EnlargedInterval {
        below,
        l1_mm: big.experiment.bounds_mm()[0],
        variants: variants.iter().map(|s| s.experiment.name.clone()).collect(),
    })
}

fn identical_cpu(with_cpu: &[(&ScenarioRecord, f64)]) -> Vec<IdenticalCpu> {
    let mut out = Vec::new();
    for (i, (a, ca)) in with_cpu.iter().enumerate() {
        for (b, cb) in &with_cpu[i + 1..] {
            let (ga, gb) = (a.experiment.ga.generations, b.experiment.ga.generations);
            if ca == cb && ga != gb && a.experiment.paper != b.experiment.paper {
                out.push(IdenticalCpu {
                    cpu_s: *ca,
                    a: a.experiment.name.clone(),
                    b: b.experiment.name.clone(),
                    generations_a: ga,
                    generations_b: gb,
                    times: gb as f64 / ga as f64,
                });
            }
        }
    }
    out
}

fn inaccurate(rep: &Results, claims: &ClaimsFile) -> Option<Inaccurate> {
    let flagged = rep
        .scenarios
        .iter()
        .find(|s| s.is_paper() && s.meta().is_some_and(|m| m.paper_calls_inaccurate))?;
    let rows = &claims.calibration.rows;
    let row = rows
        .iter()
        .find(|r| r.scenario == flagged.experiment.name && r.paper_error.is_some())?;
    let e = row.paper_error?;
    let d = row.distance_from_reference_mm;
    let closer = rows
        .iter()
        .filter(|o| o.paper_error.is_some_and(|pe| pe > e) && o.distance_from_reference_mm < d)
        .map(|o| {
            (
                o.scenario.clone(),
                o.paper_error.unwrap_or(f64::NAN),
                o.distance_from_reference_mm,
            )
        })
        .collect();
    Some(Inaccurate {
        paper_mm: [row.paper_l1_mm, row.paper_l2_mm],
        distance_mm: d,
        paper_error: e,
        closer,
        our_error_m: row.our_error_m,
        ratio: row.our_error_m / e,
    })
}

/// Section 6 of the report.
pub(crate) fn inconsistencies(rep: &Results, claims: &ClaimsFile) -> Inconsistencies {
    let with_cpu: Vec<(&ScenarioRecord, f64)> = rep
        .scenarios
        .iter()
        .filter(|s| s.is_paper())
        .filter_map(|s| Some((s, s.experiment.paper.as_ref()?.cpu_s?)))
        .collect();
    let cpu_rows = with_cpu
        .iter()
        .map(|(s, c)| {
            let g = s.experiment.ga.generations.max(1) as f64;
            let n = s.experiment.population_size().max(1) as f64;
            CpuRow {
                scenario: s.experiment.name.clone(),
                cpu_s: *c,
                per_generation_s: c / g,
                per_chromosome_generation_s: c / (g * n),
            }
        })
        .collect();
    let coincident = rep
        .scenarios
        .iter()
        .filter_map(coincident_fact)
        .map(|f| [f.scenario, f.table, f.chromosome.to_string()])
        .collect();
    Inconsistencies {
        notes: note_groups(rep),
        readings: readings(rep),
        enlarged: enlarged_interval(rep),
        identical_cpu: identical_cpu(&with_cpu),
        cpu_rows,
        inaccurate: inaccurate(rep, claims),
        coincident,
    }
}
