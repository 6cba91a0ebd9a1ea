//! Validation errors name the field, the value and the rule; options
//! deserialize with documented defaults and reject unknown fields.

use flexcrank::problem::{Bound, CostError, Problem};
use flexcrank::solve::ga::{FitnessTransform, Ga, GaError, GaOptions, Initial, NoopObserver};

struct Flat(Vec<Bound>);

impl Problem for Flat {
    fn bounds(&self) -> &[Bound] {
        &self.0
    }
    fn cost(&self, _x: &[f64]) -> Result<f64, CostError> {
        Ok(1.0)
    }
}

fn paper_box() -> Flat {
    Flat(vec![Bound::new(45.0, 55.0), Bound::new(345.0, 355.0)])
}

fn message(options: GaOptions) -> String {
    options.validate(2).unwrap_err().to_string()
}

#[test]
fn option_errors_name_field_value_and_rule() {
    let d = GaOptions::default;
    let cases = [
        (
            GaOptions {
                crossover_probability: 1.5,
                ..d()
            },
            "ga.crossover_probability = 1.5: must lie in [0, 1]",
        ),
        (
            GaOptions {
                crossover_probability: -0.1,
                ..d()
            },
            "ga.crossover_probability = -0.1: must lie in [0, 1]",
        ),
        (
            GaOptions {
                mutation_probability: f64::NAN,
                ..d()
            },
            "ga.mutation_probability = NaN: must lie in [0, 1]",
        ),
        (
            GaOptions {
                generations: 0,
                ..d()
            },
            "ga.generations = 0: must be at least 1",
        ),
        (
            GaOptions {
                population_size: 1,
                elitism: 0,
                ..d()
            },
            "ga.population_size = 1: must be at least 2",
        ),
        (
            GaOptions { elitism: 10, ..d() },
            "ga.elitism = 10: must be smaller than the population size (10)",
        ),
        (
            GaOptions {
                fitness: FitnessTransform::Inverse { epsilon: 0.0 },
                ..d()
            },
            "ga.fitness.epsilon = 0: must be finite and > 0",
        ),
        (
            GaOptions {
                penalty_cost: f64::INFINITY,
                ..d()
            },
            "ga.penalty_cost = inf: must be finite",
        ),
    ];
    for (options, expected) in cases {
        assert_eq!(message(options), expected);
    }
}

#[test]
fn defaults_are_valid_and_match_the_paper() {
    let d = GaOptions::default();
    d.validate(2).unwrap();
    assert_eq!(
        (d.crossover_probability, d.mutation_probability),
        (0.9, 0.3)
    );
    assert_eq!((d.population_size, d.generations, d.elitism), (10, 50, 1));
    assert_eq!(d.fitness, FitnessTransform::Inverse { epsilon: 1e-12 });
    assert_eq!(d.penalty_cost, 1.0);
}

#[test]
fn dimension_rules() {
    assert_eq!(
        GaOptions::default().validate(0).unwrap_err(),
        GaError::EmptyProblem
    );
    let msg = GaOptions::default().validate(1).unwrap_err().to_string();
    assert!(
        msg.starts_with("ga.crossover = one-point: needs at least 2"),
        "{msg}"
    );
    let no_crossover = GaOptions {
        crossover_probability: 0.0,
        ..GaOptions::default()
    };
    no_crossover.validate(1).unwrap();
}

#[test]
fn run_reports_option_errors_instead_of_panicking() {
    let options = GaOptions {
        generations: 0,
        ..GaOptions::default()
    };
    let err = Ga::new(options)
        .run(&paper_box(), Initial::Random, 0, &mut NoopObserver)
        .unwrap_err();
    assert_eq!(err.to_string(), "ga.generations = 0: must be at least 1");
}

fn explicit_error(population: Vec<Vec<f64>>, options: GaOptions) -> String {
    Ga::new(options)
        .run(
            &paper_box(),
            Initial::Explicit(population),
            0,
            &mut NoopObserver,
        )
        .unwrap_err()
        .to_string()
}

#[test]
fn explicit_population_errors_name_chromosome_and_allele() {
    let d = GaOptions::default;
    assert_eq!(
        explicit_error(vec![vec![50.0, 350.0], vec![60.0, 350.0]], d()),
        "initial population chromosome 1: allele 0 = 60 lies outside its bound [45, 55]"
    );
    assert_eq!(
        explicit_error(
            vec![vec![50.0, 350.0], vec![50.0, 350.0], vec![50.0, 344.0]],
            d()
        ),
        "initial population chromosome 2: allele 1 = 344 lies outside its bound [345, 355]"
    );
    assert_eq!(
        explicit_error(vec![vec![50.0, 350.0], vec![50.0]], d()),
        "initial population chromosome 1: has 1 alleles, the problem has 2"
    );
    assert_eq!(
        explicit_error(vec![vec![50.0, 350.0]], d()),
        "initial population: 1 chromosome(s) given, at least 2 are required"
    );
    assert_eq!(
        explicit_error(
            vec![vec![50.0, 350.0], vec![51.0, 350.0]],
            GaOptions { elitism: 2, ..d() }
        ),
        "ga.elitism = 2: must be smaller than the population size (2)"
    );
}

#[test]
fn explicit_population_size_overrides_population_size() {
    let options = GaOptions {
        population_size: 3,
        elitism: 2,
        generations: 2,
        ..GaOptions::default()
    };
    let population: Vec<Vec<f64>> = (0..5).map(|i| vec![45.0 + i as f64, 350.0]).collect();
    let r = Ga::new(options)
        .run(
            &paper_box(),
            Initial::Explicit(population),
            0,
            &mut NoopObserver,
        )
        .unwrap();
    assert_eq!(r.history[0].cache_hits + r.history[0].evaluations, 5);
}

#[test]
fn bad_bounds_are_named() {
    let problem = Flat(vec![Bound::new(0.0, 1.0), Bound::new(3.0, 2.0)]);
    let err = Ga::new(GaOptions::default())
        .run(&problem, Initial::Random, 0, &mut NoopObserver)
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "problem bound 1 = [3, 2]: bounds must be finite with lower <= upper"
    );
}

#[test]
fn deserialization_uses_defaults_and_rejects_unknown_fields() {
    let empty: GaOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(empty, GaOptions::default());

    let o: GaOptions = serde_json::from_str(
        r#"{"generations": 250, "fitness": {"kind": "inverse"}, "crossover": "one-point",
            "mutation": "uniform-reset", "selection": "roulette"}"#,
    )
    .unwrap();
    assert_eq!(o.generations, 250);
    assert_eq!(o.fitness, FitnessTransform::Inverse { epsilon: 1e-12 });

    let rank: GaOptions = serde_json::from_str(r#"{"fitness": {"kind": "rank"}}"#).unwrap();
    assert_eq!(rank.fitness, FitnessTransform::Rank);

    let err = serde_json::from_str::<GaOptions>(r#"{"mutation_rate": 0.3}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown field `mutation_rate`"), "{err}");

    let err = serde_json::from_str::<GaOptions>(r#"{"fitness": {"kind": "inverse", "eps": 1}}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("eps"), "{err}");

    let round_trip: GaOptions =
        serde_json::from_str(&serde_json::to_string(&GaOptions::default()).unwrap()).unwrap();
    assert_eq!(round_trip, GaOptions::default());
}
