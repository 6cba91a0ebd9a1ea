//! Wall-clock benchmarks of the dynamics engine (issue 2 "Speed", issue 5).
//! Fixtures are the committed presets, the same the tests use.
use criterion::{criterion_group, criterion_main, Criterion};
use flexcrank::mechanism::Simulator;
use flexcrank::rig::Rig;
use std::hint::black_box;
use std::path::PathBuf;

fn preset(name: &str) -> Rig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/rigs")
        .join(name);
    Rig::load(&path, &[]).expect("preset loads")
}

fn paper_rig(c: &mut Criterion) {
    let sim = Simulator::new(&preset("paper-rig.toml"));
    c.bench_function("paper_rig_response", |b| {
        b.iter(|| black_box(sim.response().unwrap()))
    });
    let rig = preset("paper-rig.toml");
    c.bench_function("paper_rig_build_and_response", |b| {
        b.iter(|| black_box(Simulator::new(black_box(&rig)).response().unwrap()))
    });
}

fn simeon(c: &mut Criterion) {
    let sim = Simulator::new(&preset("simeon.toml"));
    let mut g = c.benchmark_group("simeon");
    g.sample_size(10);
    g.bench_function("simeon_to_0.1", |b| {
        b.iter(|| black_box(sim.run().unwrap()))
    });
    g.finish();
}

criterion_group!(benches, paper_rig, simeon);
criterion_main!(benches);
