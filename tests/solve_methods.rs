//! Every registered method on analytic box problems (issue 11, "tests that can fail"):
//! stated accuracy within a stated budget, never a design outside the bounds, exact
//! budget accounting (cache hits free), and the runner's own rules.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use flexcrank::problem::{rms, Bound, CostError, Evaluation, Problem};
use flexcrank::solve::ga::GaOptions;
use flexcrank::solve::{self, Ending, Runner, Setup, Silent, Solver, Told, METHODS};

/// A least-squares test problem r(x) in a box; cost = RMS of r. Counts its calls and
/// the designs it saw outside the box.
struct LeastSquares {
    bounds: Vec<Bound>,
    residuals: fn(&[f64]) -> Vec<f64>,
    calls: AtomicU64,
    outside: AtomicU64,
}

impl LeastSquares {
    fn new(bounds: Vec<Bound>, residuals: fn(&[f64]) -> Vec<f64>) -> Self {
        Self {
            bounds,
            residuals,
            calls: AtomicU64::new(0),
            outside: AtomicU64::new(0),
        }
    }
}

impl Problem for LeastSquares {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        Ok(self.evaluate(x)?.cost)
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        if x.iter().zip(&self.bounds).any(|(v, b)| !b.contains(*v)) {
            self.outside.fetch_add(1, Ordering::Relaxed);
        }
        let r = (self.residuals)(x);
        Ok(Evaluation {
            cost: rms(&r),
            residuals: Some(r),
        })
    }
}

/// Sphere centred at (1, -2): r = x - c, minimum 0.
fn sphere(x: &[f64]) -> Vec<f64> {
    vec![x[0] - 1.0, x[1] + 2.0]
}

/// Rosenbrock as least squares: r = (10 (x2 - x1^2), 1 - x1), minimum 0 at (1, 1).
fn rosenbrock(x: &[f64]) -> Vec<f64> {
    vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]]
}

/// Freudenstein and Roth (Moré, Garbow and Hillstrom, ACM TOMS 7, 1981, problem 2):
/// global minimum 0 at (5, 4), a local minimum with sum of squares 48.9842 (cost
/// 4.949) at (11.41..., -0.8968...).
fn freudenstein_roth(x: &[f64]) -> Vec<f64> {
    let (a, b) = (x[0], x[1]);
    vec![
        -13.0 + a + ((5.0 - b) * b - 2.0) * b,
        -29.0 + a + ((b + 1.0) * b - 14.0) * b,
    ]
}

fn grid_population(bounds: &[Bound], around: [f64; 2], spread: f64) -> Vec<Vec<f64>> {
    (0..10)
        .map(|i| {
            let t = i as f64 / 9.0 - 0.5;
            let s = ((i * 7) % 10) as f64 / 9.0 - 0.5;
            vec![
                (around[0] + spread * t * bounds[0].width())
                    .clamp(bounds[0].lower, bounds[0].upper),
                (around[1] + spread * s * bounds[1].width())
                    .clamp(bounds[1].lower, bounds[1].upper),
            ]
        })
        .collect()
}

struct Case {
    name: &'static str,
    bounds: Vec<Bound>,
    residuals: fn(&[f64]) -> Vec<f64>,
    /// Initial population centre and spread (fraction of the box).
    start: ([f64; 2], f64),
    /// Stated budget (simulations).
    budget: u64,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "sphere",
            bounds: vec![Bound::new(-5.0, 5.0), Bound::new(-5.0, 5.0)],
            residuals: sphere,
            start: ([-3.0, 3.0], 0.3),
            budget: 2000,
        },
        Case {
            name: "rosenbrock",
            bounds: vec![Bound::new(-2.0, 2.0), Bound::new(-1.0, 3.0)],
            residuals: rosenbrock,
            start: ([-1.2, 1.0], 0.2),
            budget: 2000,
        },
        // Every initial chromosome sits in the basin of the local minimum, whose basin is
        // also the larger one: the global methods need restarts, hence the larger budget.
        Case {
            name: "freudenstein-roth",
            bounds: vec![Bound::new(0.0, 20.0), Bound::new(-2.0, 6.0)],
            residuals: freudenstein_roth,
            start: ([11.4, -0.9], 0.1),
            budget: 20_000,
        },
    ]
}

/// Stated accuracy (cost = RMS of the residuals, the square root of the usual sum of
/// squares up to a factor 2) within the case's budget per method: local and covariance
/// methods solve these 2-d problems to 1e-8; DE and PSO to 1e-4 (1e-2 on Rosenbrock's
/// curved valley: a sum of squares of 2e-4); the GAs to 1e-2 (0.2 on Rosenbrock).
/// ga-modern: SBX and polynomial mutation with eta = 20 take small steps with a
/// 10-member population (measured 6.4e-4 at 2000 and 1.0e-6 at 8000 simulations on the
/// sphere: linear convergence). The paper's GA exchanges coordinates and resets them
/// uniformly, which suits the separable sphere only. Random search reaches the size of
/// the cell its samples cover, and on the local-minimum problem less than 1 (the local
/// minimum is 4.949).
fn accuracy(method: &str, case: &str) -> f64 {
    match (method, case) {
        ("levenberg-marquardt" | "nelder-mead" | "cma-es", _) => 1e-8,
        ("de" | "pso", "rosenbrock") => 1e-2,
        ("de" | "pso", _) => 1e-4,
        ("ga-modern" | "ga-paper", "rosenbrock") => 0.2,
        ("ga-modern", _) | ("ga-paper", "sphere") => 1e-2,
        ("ga-paper", _) => 0.1,
        ("random", "sphere") => 0.2,
        ("random", "rosenbrock") => 0.5,
        ("random", _) => 1.0,
        _ => unreachable!(),
    }
}

fn setup(case: &Case, seed: u64) -> Setup {
    Setup {
        bounds: case.bounds.clone(),
        initial: grid_population(&case.bounds, case.start.0, case.start.1),
        seed,
        ga: GaOptions::default(),
        stop_cost: None,
    }
}

#[test]
fn every_method_reaches_its_accuracy_and_stays_in_the_box() {
    let mut failures = Vec::new();
    for case in cases() {
        for m in METHODS {
            let problem = LeastSquares::new(case.bounds.clone(), case.residuals);
            let out = solve::run_method(m, &problem, &setup(&case, 3), case.budget, &mut Silent);
            let best = out.best.as_ref().unwrap().1;
            let want = accuracy(m.name, case.name);
            eprintln!(
                "{:>20} {:>18}: best {:.3e} (stated {:.0e}), {:?}",
                m.name, case.name, best, want, out.ending
            );
            if best > want {
                failures.push(format!(
                    "{} on {}: {best:.3e} > {want:.0e}",
                    m.name, case.name
                ));
            }
            assert_eq!(
                problem.outside.load(Ordering::Relaxed),
                0,
                "{} evaluated outside the box on {}",
                m.name,
                case.name
            );
            assert_eq!(
                out.projected, 0,
                "{} proposed designs outside the box on {}",
                m.name, case.name
            );
            assert_eq!(
                out.ending,
                Ending::BudgetSpent,
                "{} on {}",
                m.name,
                case.name
            );
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn budget_is_exact_and_cache_hits_are_free() {
    let case = &cases()[1];
    for m in METHODS {
        for budget in [1, 2, 7, 50, 333] {
            let problem = LeastSquares::new(case.bounds.clone(), case.residuals);
            let out = solve::run_method(m, &problem, &setup(case, 11), budget, &mut Silent);
            let calls = problem.calls.load(Ordering::Relaxed);
            assert_eq!(
                calls, budget,
                "{} with budget {budget} ran {calls} simulations",
                m.name
            );
            assert_eq!(out.totals.evaluations, calls, "{}", m.name);
            assert_eq!(
                out.trace.last().map(|p| p.evaluations <= budget),
                Some(true)
            );
        }
    }
}

/// Asks the same two designs forever.
struct Repeater(Mutex<u64>);

impl Solver for Repeater {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        Some(vec![vec![0.5, 0.5], vec![0.5, 0.5], vec![1.0, 1.0]])
    }
    fn tell(&mut self, told: &Told<'_>) {
        *self.0.lock().unwrap() = told.totals.cache_hits;
    }
}

#[test]
fn repeated_designs_cost_nothing_and_a_stuck_solver_stalls() {
    let problem = LeastSquares::new(vec![Bound::new(0.0, 2.0), Bound::new(0.0, 2.0)], sphere);
    let mut solver = Repeater(Mutex::new(0));
    let out = Runner::new(&problem, 100, 1.0).run(&mut solver, &mut Silent);
    assert_eq!(problem.calls.load(Ordering::Relaxed), 2);
    assert_eq!(out.totals.evaluations, 2);
    assert_eq!(out.ending, Ending::Stalled);
    // first batch: one duplicate; then three hits per batch
    assert_eq!(
        out.totals.cache_hits,
        1 + 3 * (solve::runner::STALL_BATCHES as u64)
    );
}

#[test]
fn a_batch_that_overruns_the_budget_is_cut() {
    let problem = LeastSquares::new(vec![Bound::new(0.0, 2.0), Bound::new(0.0, 2.0)], sphere);
    struct Many(usize);
    impl Solver for Many {
        fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
            self.0 += 1;
            Some(
                (0..10)
                    .map(|i| vec![i as f64 * 0.1, self.0 as f64 * 0.01])
                    .collect(),
            )
        }
        fn tell(&mut self, _: &Told<'_>) {}
    }
    let out = Runner::new(&problem, 25, 1.0).run(&mut Many(0), &mut Silent);
    assert_eq!(out.totals.evaluations, 25);
    assert_eq!(problem.calls.load(Ordering::Relaxed), 25);
}

/// The record of a restarting method's local runs: one per descent, the given starts
/// first in order of their cost, each run's best a design it was told of, and the run
/// that found the overall best holds it. Freudenstein and Roth from one start in each
/// basin: the descent from (4, 3) reaches the global minimum (cost 0), the one from
/// (12, -1) the local one (cost 4.949), and uniform restarts follow until the budget.
#[test]
fn restarts_record_each_local_run() {
    use flexcrank::solve::lm::LmRun;
    use flexcrank::solve::restart::run_recorded;
    let bounds = vec![Bound::new(0.0, 20.0), Bound::new(-2.0, 6.0)];
    let p = LeastSquares::new(bounds.clone(), freudenstein_roth);
    let setup = Setup {
        bounds,
        initial: vec![vec![12.0, -1.0], vec![4.0, 3.0]],
        seed: 3,
        ga: GaOptions::default(),
        stop_cost: None,
    };
    let (out, runs) = run_recorded::<LmRun, _>(&p, &setup, 400, &mut Silent);
    assert!(runs.len() >= 3, "{runs:?}");
    // ranked by cost: (12, -1) has the lower one (5.39 against 22.1)
    let start = |k: usize| (runs[k].start.clone(), runs[k].given);
    assert_eq!(start(0), (vec![12.0, -1.0], true));
    assert_eq!(start(1), (vec![4.0, 3.0], true));
    assert!(runs[2..].iter().all(|r| !r.given));
    let (_, c0) = runs[0].best.clone().unwrap();
    assert!((c0 - 4.949).abs() < 1e-3, "{c0}");
    let (x1, c1) = runs[1].best.clone().unwrap();
    let global = (x1[0] - 5.0).abs() < 1e-6 && (x1[1] - 4.0).abs() < 1e-6;
    assert!(c1 < 1e-8 && global, "{x1:?} {c1}");
    let (best, cost) = out.best.unwrap();
    assert!(runs.iter().all(|r| r.best.as_ref().unwrap().1 >= cost));
    assert!(runs
        .iter()
        .any(|r| r.best.as_ref().unwrap() == &(best.clone(), cost)));
    assert_eq!(out.totals.evaluations, 400);
}

/// Half of the box cannot be simulated (x1 > 0 fails), the other half costs at least
/// 10: a penalty below every attainable error (1e-9, 0, -5) must not make a design that
/// could not be simulated the best, for any method; and with a penalty above every
/// error the best is the same as before.
struct HalfFails {
    bounds: Vec<Bound>,
}

impl Problem for HalfFails {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        if x[0] > 0.0 {
            return Err(CostError::Failed("cannot be simulated".into()));
        }
        Ok(10.0 + (x[0] + 0.5).powi(2) + x[1] * x[1])
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        let c = self.cost(x)?;
        let r = vec![c];
        Ok(Evaluation {
            cost: c,
            residuals: Some(r),
        })
    }
}

#[test]
fn a_penalised_design_is_never_the_best_of_a_run() {
    let p = HalfFails {
        bounds: vec![Bound::new(-1.0, 1.0), Bound::new(-1.0, 1.0)],
    };
    for penalty in [1e-9, 0.0, -5.0, 1e6] {
        for m in METHODS {
            let setup = Setup {
                bounds: p.bounds().to_vec(),
                initial: vec![
                    vec![0.5, 0.5],
                    vec![-0.9, 0.9],
                    vec![0.9, -0.9],
                    vec![-0.2, 0.1],
                ],
                seed: 4,
                ga: GaOptions {
                    penalty_cost: penalty,
                    ..GaOptions::default()
                },
                stop_cost: None,
            };
            let out = solve::run_method(m, &p, &setup, 200, &mut Silent);
            let (x, cost) = out.best.expect("a best design");
            assert!(out.totals.penalised < out.totals.evaluations, "{}", m.name);
            // the trace improves at every point and ends at the best (what a results
            // folder's reader checks), with no penalised point in it
            let t = &out.trace;
            assert!(
                t.windows(2)
                    .all(|w| w[1].best < w[0].best && w[1].evaluations > w[0].evaluations),
                "{} with penalty {penalty}: trace {t:?}",
                m.name
            );
            assert_eq!(t.last().map(|q| q.best.to_bits()), Some(cost.to_bits()));
            assert!(t.iter().all(|q| q.best >= 10.0), "{}: {t:?}", m.name);
            assert!(
                x[0] <= 0.0 && cost >= 10.0,
                "{} with penalty {penalty}: best {x:?} at cost {cost} could not be simulated",
                m.name
            );
        }
    }
}
