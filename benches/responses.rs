//! The Rust side of `flexcrank.responses` (issue 21, "the Python overhead is small"):
//! 1,000 designs of the paper rig (`common::design`, l1 and l2 over the reduced
//! interval), each built from the rig's design template, health-checked
//! (`AnyRig::check_run`) and simulated in vector lanes, batches in parallel, its w_mid row
//! written into one preallocated designs x samples array: `RigTemplate::responses_into`,
//! the very call `flexcrank.responses` makes (which adds the dict and array conversions
//! and a Ctrl-C check every 256 designs). On a rayon pool of 1 and of 2 threads (the
//! `threads` argument of `flexcrank.responses`), built once outside the timing.
//!
//! `make bench-python` runs this bench and the Python call side by side and prints both
//! and their ratio (benches/python/overhead.py). Flat sampling: one iteration (1,000
//! designs, a few hundred ms) per sample.
mod common;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};
use std::hint::black_box;

/// Designs per iteration (the 1,000).
pub const DESIGNS: usize = 1000;

fn responses(c: &mut Criterion) {
    let fixture = common::paper_rig_designs(DESIGNS);
    let mut out = vec![0.0; DESIGNS * fixture.samples];
    let mut g = c.benchmark_group("responses_1000");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(DESIGNS as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        g.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| {
                pool.install(|| fixture.run(&mut out));
                black_box(out[DESIGNS * fixture.samples - 1])
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = responses
}
criterion_main!(benches);
