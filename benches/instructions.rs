//! Instruction-count benchmarks (gungraun, callgrind) of the kernels the criterion benches
//! time (`integrator.rs`, `ga.rs`), with the same fixtures (`common`). These counts are
//! what the CI regression gate compares (scripts/perf/gate.sh, baseline in
//! golden/perf/instructions.toml); wall clock is criterion's job.
//!
//! Only the benchmark function is measured: fixtures (rig and experiment loading,
//! reference trajectories, the GA problem's target response) are built in the argument
//! expressions and handed back in the return value, so neither their construction nor
//! their drop is counted. Rayon's global pool is the benchmark thread alone
//! (`common::single_thread_rayon`): callgrind only counts the benchmarked thread, and one
//! thread keeps the counts deterministic.
//!
//! Under valgrind (no cache simulation) every kernel is about 20-50x slower than natively;
//! the whole set, including the two whole scenarios, runs in about a minute.
mod common;

use gungraun::{
    library_benchmark, library_benchmark_group, main, Callgrind, LibraryBenchmarkConfig,
};
use std::hint::black_box;

#[library_benchmark]
#[bench::augmented_paper_rig_5(common::rhs_augmented_paper())]
fn rhs_augmented_paper(
    f: common::RhsFixture<flexcrank::mechanism::augmented::Augmented<5, 10>, 10>,
) -> (nalgebra::SVector<f64, 10>, impl Sized) {
    (black_box(f.run()), f)
}

#[library_benchmark]
#[bench::augmented_simeon_7(common::rhs_augmented_simeon())]
fn rhs_augmented_simeon(
    f: common::RhsFixture<flexcrank::mechanism::augmented::Augmented<7, 14>, 14>,
) -> (nalgebra::SVector<f64, 14>, impl Sized) {
    (black_box(f.run()), f)
}

#[library_benchmark]
#[bench::reduced_paper_rig_2(common::rhs_reduced_paper())]
fn rhs_reduced_paper(
    f: common::RhsFixture<flexcrank::mechanism::reduced::Reduced<2, 4>, 4>,
) -> (nalgebra::SVector<f64, 4>, impl Sized) {
    (black_box(f.run()), f)
}

#[library_benchmark]
#[bench::tabulated_paper_rig_2(common::rhs_tabulated_paper())]
fn rhs_tabulated_paper(f: common::TabulatedFixture) -> (nalgebra::SVector<f64, 4>, impl Sized) {
    (black_box(f.run()), f)
}

#[library_benchmark]
#[bench::rigid_2(common::paper_rig_rigid_2())]
#[bench::nonlinear_2(common::paper_rig_nonlinear(2))]
#[bench::nonlinear_3(common::paper_rig_nonlinear(3))]
#[bench::nonlinear_4(common::paper_rig_nonlinear(4))]
fn response(f: common::SimFixture) -> (f64, impl Sized) {
    (black_box(f.response()), f)
}

#[library_benchmark]
#[bench::nonlinear_2_x4(common::paper_rig_lanes(2))]
#[bench::nonlinear_3_x4(common::paper_rig_lanes(3))]
#[bench::nonlinear_4_x4(common::paper_rig_lanes(4))]
fn responses(f: common::LanesFixture) -> (f64, impl Sized) {
    (black_box(f.responses()), f)
}

#[library_benchmark]
#[bench::simeon_to_0_1(common::simeon())]
fn run(f: common::SimFixture) -> (f64, impl Sized) {
    (black_box(f.run()), f)
}

/// The GA kernels run the pre-issue-10 model ([`common::RIGID_2`]) or the nonlinear one
/// with 3 modes, pinned, so that none moves with the preset.
fn generation_fixture(name: &str, model: &[impl AsRef<str>]) -> common::GenerationFixture {
    common::single_thread_rayon();
    common::ga_generation(name, model)
}

fn scenario_fixture(name: &str, model: &[impl AsRef<str>]) -> common::ScenarioFixture {
    common::single_thread_rayon();
    let keys = common::rig_keys(model);
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    common::scenario(name, &keys)
}

#[library_benchmark]
#[bench::generation_20(generation_fixture("reduced-20x250.toml", &common::RIGID_2))]
#[bench::generation_20_nonlinear_3(generation_fixture("reduced-20x250.toml", &common::nonlinear_set(3)))]
fn ga(f: common::GenerationFixture) -> (Vec<f64>, impl Sized) {
    (black_box(f.run()), f)
}

#[library_benchmark]
#[bench::reduced_10x50(scenario_fixture("reduced-10x50.toml", &common::RIGID_2))]
#[bench::reduced_20x250(scenario_fixture("reduced-20x250.toml", &common::RIGID_2))]
#[bench::reduced_10x50_nonlinear_3(scenario_fixture("reduced-10x50.toml", &common::nonlinear_set(3)))]
fn scenario(f: common::ScenarioFixture) -> (f64, impl Sized) {
    (black_box(f.run()), f)
}

library_benchmark_group!(
    name = kernels,
    benchmarks = [
        rhs_augmented_paper,
        rhs_augmented_simeon,
        rhs_reduced_paper,
        rhs_tabulated_paper,
        response,
        responses,
        run,
        ga,
        scenario
    ]
);

// Instruction counts only: no cache simulation (about twice as fast under valgrind; the
// gate compares `Ir`). The environment is cleared (gungraun's default) except for the
// slow-down switch, so the counts do not depend on the caller's environment.
main!(
    config = LibraryBenchmarkConfig::default()
        .tool(Callgrind::with_args(["cache-sim=no"]))
        .pass_through_env(common::SLOWDOWN_ENV),
    library_benchmark_groups = kernels
);
