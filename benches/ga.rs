//! Wall-clock benchmarks of the GA on the paper rig (issue 5), on rayon's global pool
//! (all cores; RAYON_NUM_THREADS=1 for one thread).
//!
//! - `ga/generation_20`: one generation of reduced-20x250: `Evaluator::evaluate` of the
//!   20 Table I chromosomes with a fresh cache, i.e. 20 cost evaluations (each a rig
//!   clone and validation, `Simulator::new`, a paper-rig response and the RMS error) in
//!   parallel, as `Ga::run` does per generation (`ga.generations` must be >= 1, so a
//!   whole `Ga::run` would be two generations). The identification problem (its target
//!   response) is built outside the timed closure.
//! - `ga/generation_20_nonlinear_3`: the same with the nonlinear model, 3 modes, on its
//!   fast path (`common::nonlinear_set`); the other kernels are pinned to the model before
//!   issue 10 (`common::RIGID_2`), so that none moves with the preset.
//! - `ga/scenario_reduced_10x50`, `ga/scenario_reduced_20x250`: a whole experiment as
//!   `flexcrank synth` runs it, minus writing the result files: `synth::run` = rig load,
//!   target response, all generations (with the run-wide cache), best response; with the
//!   experiment's own seed.
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn ga(c: &mut Criterion) {
    let mut g = c.benchmark_group("ga");
    let generation = common::ga_generation("reduced-20x250.toml", &common::RIGID_2);
    g.bench_function("generation_20", |b| b.iter(|| black_box(generation.run())));
    let nonlinear = common::ga_generation("reduced-20x250.toml", &common::nonlinear_set(3));
    g.bench_function("generation_20_nonlinear_3", |b| {
        b.iter(|| black_box(nonlinear.run()))
    });
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    let keys = common::rig_keys(&common::RIGID_2);
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    let small = common::scenario("reduced-10x50.toml", &keys);
    g.bench_function("scenario_reduced_10x50", |b| {
        b.iter(|| black_box(small.run()))
    });
    let big = common::scenario("reduced-20x250.toml", &keys);
    g.bench_function("scenario_reduced_20x250", |b| {
        b.iter(|| black_box(big.run()))
    });
    g.finish();
}

criterion_group!(benches, ga);
criterion_main!(benches);
