//! Wall-clock benchmarks of the dynamics engine (issue 2 "Speed", issue 5).
//! Fixtures are the committed presets, the same the tests use (`common`); the
//! instruction-count twins of these benches are in `instructions.rs`.
//!
//! - `rhs/*`: 1000 right-hand-side evaluations at states of the model's own trajectory
//!   (criterion reports the time per evaluation as throughput);
//! - `paper_rig_response`: `Simulator::response()` of the paper rig (the GA's fast path);
//! - `paper_rig_build_and_response`: the same plus `Simulator::new` (what one GA cost
//!   evaluation does besides the rig clone and validation);
//! - `paper_rig_model/*`: `Simulator::response()` of the paper rig with the model before
//!   issue 10 (`rigid_2`: rigid-body stiffening, 2 modes, Numerov h = 5e-5 s) and with the
//!   nonlinear model on its fast path (`nonlinear_N`, N modes, fitted IMEX Numerov
//!   h = 1e-4 s);
//! - `paper_rig_lanes/nonlinear_N_x4`: `mechanism::responses_of` of four designs of the
//!   paper rig on the nonlinear model in vector lanes (throughput: designs per second;
//!   the time per design is the time per iteration / 4);
//! - `simeon/simeon_to_0.1`: `Simulator::run()` of the Simeon preset to t = 0.1;
//! - `mechanisms/*`: the four-bar preset (validated and unstiffened) beside the paper
//!   rig, one design each, and the stiffened reduced four-bar one at a time and four in
//!   lanes beside the paper rig's four in lanes (throughput: designs per second).
mod common;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use flexcrank::mechanism::Simulator;
use std::hint::black_box;

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    g.throughput(Throughput::Elements(common::RHS_BATCH as u64));
    let aug_paper = common::rhs_augmented_paper();
    g.bench_function("augmented_paper_rig_5", |b| {
        b.iter(|| black_box(aug_paper.run()))
    });
    let aug_simeon = common::rhs_augmented_simeon();
    g.bench_function("augmented_simeon_7", |b| {
        b.iter(|| black_box(aug_simeon.run()))
    });
    let reduced = common::rhs_reduced_paper();
    g.bench_function("reduced_paper_rig_2", |b| {
        b.iter(|| black_box(reduced.run()))
    });
    let tab = common::rhs_tabulated_paper();
    g.bench_function("tabulated_paper_rig_2", |b| b.iter(|| black_box(tab.run())));
    g.finish();
}

fn paper_rig(c: &mut Criterion) {
    let fixture = common::paper_rig();
    c.bench_function("paper_rig_response", |b| {
        b.iter(|| black_box(fixture.response()))
    });
    let rig = fixture.sim.rig.clone();
    c.bench_function("paper_rig_build_and_response", |b| {
        b.iter(|| black_box(Simulator::new(black_box(&rig)).response().unwrap()))
    });
    let mut g = c.benchmark_group("paper_rig_model");
    let rigid = common::paper_rig_rigid_2();
    g.bench_function("rigid_2", |b| b.iter(|| black_box(rigid.response())));
    for modes in [2, 3, 4] {
        let f = common::paper_rig_nonlinear(modes);
        g.bench_function(format!("nonlinear_{modes}"), |b| {
            b.iter(|| black_box(f.response()))
        });
    }
    g.finish();
    // four designs per call in vector lanes: criterion's throughput is designs per second
    let mut g = c.benchmark_group("paper_rig_lanes");
    g.throughput(Throughput::Elements(4));
    for modes in [2, 3, 4] {
        let f = common::paper_rig_lanes(modes);
        g.bench_function(format!("nonlinear_{modes}_x4"), |b| {
            b.iter(|| black_box(f.responses()))
        });
    }
    g.finish();
}

fn simeon(c: &mut Criterion) {
    let fixture = common::simeon();
    let mut g = c.benchmark_group("simeon");
    g.sample_size(10);
    g.bench_function("simeon_to_0.1", |b| b.iter(|| black_box(fixture.run())));
    let loose = common::simeon_mescd10();
    g.bench_function("simeon_to_0.1_mescd10", |b| {
        b.iter(|| black_box(loose.run()))
    });
    g.finish();
}

/// The four-bar preset against the slider crank's, one design each, side by side in one
/// run: `paper_rig` (the paper rig's response, the GA's fast path), `four_bar_preset`
/// (the validated coupler: nonlinear stiffening, axial field, 4 modes) and
/// `four_bar_unstiffened_3` (no stiffening or axial field, 3 modes, on the reduced
/// equations), each one `simulate` of the rig's own samples, and
/// `four_bar_unstiffened_3_responses`, the responses a synthesis would ask of that model
/// (w_mid and theta3, health check included, no multipliers); then the synthesis
/// experiments' model, the stiffened coupler without axial field on the reduced
/// equations, over the preset's two revolutions.
fn four_bar(c: &mut Criterion) {
    let paper = common::paper_rig();
    let validated = common::four_bar_preset(&[]);
    let cheap = common::four_bar_preset(&common::FOUR_BAR_UNSTIFFENED);
    let mut g = c.benchmark_group("mechanisms");
    g.sample_size(10);
    g.bench_function("paper_rig", |b| b.iter(|| black_box(paper.response())));
    g.bench_function("four_bar_preset", |b| {
        b.iter(|| black_box(flexcrank::mechanism::four_bar::simulate(&validated).unwrap()))
    });
    g.bench_function("four_bar_unstiffened_3", |b| {
        b.iter(|| black_box(flexcrank::mechanism::four_bar::simulate(&cheap).unwrap()))
    });
    // what a synthesis would ask of that model: w_mid and theta3 alone (no multipliers)
    let cheap = flexcrank::mechanism::AnyRig::from(cheap);
    let columns = ["w_mid".to_string(), "theta3".to_string()];
    g.bench_function("four_bar_unstiffened_3_responses", |b| {
        b.iter(|| black_box(cheap.responses(&columns).unwrap()))
    });
    // the stiffened coupler without axial field on the reduced equations, the synthesis
    // experiments' model (w_mid and theta3, health check included): one design, then
    // four designs in lanes
    let stiffened = flexcrank::mechanism::AnyRig::from(common::four_bar_preset(
        &common::FOUR_BAR_STIFFENED_REDUCED,
    ));
    g.bench_function("four_bar_stiffened_reduced_responses", |b| {
        b.iter(|| black_box(stiffened.responses(&columns).unwrap()))
    });
    g.finish();
    let mut g = c.benchmark_group("mechanisms_x4");
    g.sample_size(10);
    g.throughput(Throughput::Elements(4));
    let four: Vec<_> = ["0.1524", "0.1500", "0.1550", "0.1480"]
        .iter()
        .map(|l1| {
            let crank = format!("crank.length={l1}");
            let mut set = common::FOUR_BAR_STIFFENED_REDUCED.to_vec();
            set.push(&crank);
            flexcrank::mechanism::AnyRig::from(common::four_bar_preset(&set))
        })
        .collect();
    g.bench_function("four_bar_stiffened_reduced_responses", |b| {
        b.iter(|| {
            black_box(flexcrank::mechanism::AnyRig::responses_batch(
                &four, &columns,
            ))
        })
    });
    let papers = common::paper_rig_lanes(3);
    g.bench_function("paper_rig", |b| b.iter(|| black_box(papers.responses())));
    g.finish();
}

criterion_group!(benches, rhs, paper_rig, simeon, four_bar);
criterion_main!(benches);
