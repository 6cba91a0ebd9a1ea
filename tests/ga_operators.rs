//! Operator tests: roulette frequencies (chi-square), crossover and mutation
//! invariants, bounds kept during a whole run.

use flexcrank::problem::{Bound, CostError, Problem};
use flexcrank::rng::{GaRng, Purpose, Streams};
use flexcrank::solve::ga::crossover::{Crossover, OnePoint};
use flexcrank::solve::ga::fitness::fitness;
use flexcrank::solve::ga::mutation::{Mutation, UniformReset};
use flexcrank::solve::ga::selection::{Roulette, RouletteWheel, Selection, Selector};
use flexcrank::solve::ga::{FitnessTransform, Ga, GaOptions, Initial, NoopObserver};

/// 0.999 quantile of the chi-square distribution with 4 degrees of freedom.
const CHI2_4DOF_999: f64 = 18.467;
const DRAWS: usize = 100_000;

fn rng(seed: u64, index: usize) -> GaRng {
    Streams::new(seed).stream(Purpose::Selection, 0, index)
}

fn counts(selector: &dyn Selector, n: usize, seed: u64) -> Vec<usize> {
    let mut r = rng(seed, 0);
    let mut c = vec![0; n];
    for _ in 0..DRAWS {
        c[selector.pick(&mut r)] += 1;
    }
    c
}

fn chi_square(observed: &[usize], weights: &[f64]) -> f64 {
    let total: f64 = weights.iter().sum();
    observed
        .iter()
        .zip(weights)
        .map(|(&o, &w)| {
            let e = DRAWS as f64 * w / total;
            (o as f64 - e).powi(2) / e
        })
        .sum()
}

const COSTS: [f64; 5] = [0.1, 0.2, 0.4, 0.5, 1.0];

#[test]
fn roulette_frequencies_match_fitness_proportions() {
    for transform in [
        FitnessTransform::Inverse { epsilon: 1e-12 },
        FitnessTransform::Linear,
        FitnessTransform::Rank,
    ] {
        let selector = Roulette { transform }.prepare(&COSTS);
        let observed = counts(selector.as_ref(), COSTS.len(), 2024);
        let expected = fitness(transform, &COSTS);
        let stat = chi_square(&observed, &expected);
        assert!(
            stat < CHI2_4DOF_999,
            "{transform:?}: chi2 = {stat} >= {CHI2_4DOF_999}, counts {observed:?}"
        );
    }
}

#[test]
fn inverse_fitness_proportions_are_one_over_error() {
    // 1/0.1 : 1/0.2 : 1/0.4 : 1/0.5 : 1/1 = 10 : 5 : 2.5 : 2 : 1 (sum 20.5).
    let selector = Roulette {
        transform: FitnessTransform::default(),
    }
    .prepare(&COSTS);
    let observed = counts(selector.as_ref(), 5, 7);
    let stat = chi_square(&observed, &[10.0, 5.0, 2.5, 2.0, 1.0]);
    assert!(stat < CHI2_4DOF_999, "chi2 = {stat}, counts {observed:?}");
}

#[test]
fn chi_square_detects_wrong_proportions() {
    // The same sample tested against uniform weights must be rejected, so the
    // goodness-of-fit test above has power.
    let selector = Roulette {
        transform: FitnessTransform::default(),
    }
    .prepare(&COSTS);
    let observed = counts(selector.as_ref(), 5, 2024);
    assert!(chi_square(&observed, &[1.0; 5]) > 100.0 * CHI2_4DOF_999);
}

#[test]
fn roulette_never_draws_zero_fitness() {
    let wheel = RouletteWheel::new(&[0.0, 1.0, 0.0, 2.0, 0.0]);
    let c = counts(&wheel, 5, 3);
    assert_eq!((c[0], c[2], c[4]), (0, 0, 0));
    assert_eq!(c[1] + c[3], DRAWS);
}

/// Random bounds of random dimension and two parents within them.
fn random_case(r: &mut GaRng) -> (Vec<Bound>, Vec<f64>, Vec<f64>) {
    let dim = r.index(2..7);
    let bounds: Vec<Bound> = (0..dim)
        .map(|_| {
            let lo = r.within(-100.0, 100.0);
            Bound::new(lo, lo + r.within(0.0, 50.0))
        })
        .collect();
    let draw = |r: &mut GaRng| bounds.iter().map(|b| r.within(b.lower, b.upper)).collect();
    let a = draw(r);
    let b = draw(r);
    (bounds, a, b)
}

fn within(x: &[f64], bounds: &[Bound]) -> bool {
    x.len() == bounds.len() && x.iter().zip(bounds).all(|(&v, b)| b.contains(v))
}

#[test]
fn one_point_children_exchange_parent_tails_within_bounds() {
    let streams = Streams::new(11);
    for trial in 0..20_000 {
        let mut r = streams.stream(Purpose::Init, 0, trial);
        let (bounds, a, b) = random_case(&mut r);
        let (c1, c2) = OnePoint.cross(&a, &b, &bounds, &mut r);
        assert!(within(&c1, &bounds) && within(&c2, &bounds));
        let cut = (1..a.len())
            .find(|&c| c1[..c] == a[..c] && c1[c..] == b[c..])
            .unwrap_or_else(|| panic!("child {c1:?} is not a one-point cross of {a:?}, {b:?}"));
        assert_eq!(c2[..cut], b[..cut]);
        assert_eq!(c2[cut..], a[cut..]);
    }
}

#[test]
fn one_point_cut_is_uniform_in_one_to_dim() {
    let (a, b) = (vec![0.0; 5], vec![1.0; 5]);
    let bounds = vec![Bound::new(0.0, 1.0); 5];
    let mut r = rng(5, 1);
    let mut seen = [0usize; 5];
    for _ in 0..DRAWS {
        let (c1, _) = OnePoint.cross(&a, &b, &bounds, &mut r);
        seen[c1.iter().filter(|&&v| v == 0.0).count()] += 1;
    }
    assert_eq!(seen[0], 0, "cut 0 would copy the whole second parent");
    let observed = &seen[1..];
    let stat = chi_square(observed, &[1.0; 4]);
    // 3 degrees of freedom, 0.999 quantile 16.27.
    assert!(stat < 16.27, "cut frequencies {observed:?}, chi2 {stat}");
}

#[test]
fn two_allele_crossover_swaps_l2_as_in_fig_3() {
    let bounds = [Bound::new(45e-3, 55e-3), Bound::new(345e-3, 355e-3)];
    let (a, b) = ([45.8e-3, 354.4e-3], [54.1e-3, 345.6e-3]);
    let mut r = rng(1, 2);
    let (c1, c2) = OnePoint.cross(&a, &b, &bounds, &mut r);
    assert_eq!(c1, vec![a[0], b[1]]);
    assert_eq!(c2, vec![b[0], a[1]]);
}

#[test]
fn uniform_reset_changes_exactly_one_allele_within_bounds() {
    let streams = Streams::new(12);
    let mut hits = [0usize; 6];
    for trial in 0..20_000 {
        let mut r = streams.stream(Purpose::Mutation, 0, trial);
        let (bounds, a, _) = random_case(&mut r);
        let mut m = a.clone();
        UniformReset.mutate(&mut m, &bounds, &mut r);
        assert!(within(&m, &bounds), "{m:?} outside {bounds:?}");
        let changed: Vec<usize> = (0..a.len()).filter(|&j| a[j] != m[j]).collect();
        assert_eq!(changed.len(), 1, "{a:?} -> {m:?}");
        hits[changed[0]] += 1;
    }
    assert!(
        hits.iter().all(|&h| h > 0),
        "every position is mutated sometimes"
    );
}

/// A problem that fails the test if the GA ever evaluates a design outside
/// the bounds.
struct BoundsChecker(Vec<Bound>);

impl Problem for BoundsChecker {
    fn bounds(&self) -> &[Bound] {
        &self.0
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        assert!(within(x, &self.0), "evaluated {x:?} outside {:?}", self.0);
        Ok(x.iter().map(|v| v.sin()).sum::<f64>().abs())
    }
}

#[test]
fn a_whole_run_evaluates_only_designs_within_bounds() {
    let problem = BoundsChecker(vec![
        Bound::new(45e-3, 55e-3),
        Bound::new(345e-3, 345e-3),
        Bound::new(-1.0, 2.0),
    ]);
    let options = GaOptions {
        population_size: 12,
        generations: 40,
        mutation_probability: 1.0,
        crossover_probability: 1.0,
        ..GaOptions::default()
    };
    let result = Ga::new(options)
        .run(&problem, Initial::Random, 3, &mut NoopObserver)
        .unwrap();
    assert!(result.totals.evaluations > 12);
}
