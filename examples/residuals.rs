//! What one `Problem.residuals(x)` costs from Rust, against the simulation alone: for the
//! (l1, l2) identification of an experiment file (`problem_for`, as the Python `Problem`
//! builds it), prints per call, as the minimum over `ROUNDS` blocks of `n` calls of the
//! block's mean:
//! - `residuals`: `Identification::residuals(x)` (rig for the design, validation, model
//!   building, simulation, weighted misfit), the work the Python method wraps;
//! - `simulation`: `Simulator::response()` of that design's rig, built once outside the
//!   loop (the simulation itself).
//!
//! The two blocks alternate, so that a slow spell of a shared machine meets both.
//! Usage: `residuals EXPERIMENT N X1 X2 ...` (x in SI, in the order of the design keys).
use flexcrank::experiment::{studies::synth::problem_for, LoadedExperiment};
use flexcrank::mechanism::Simulator;
use std::hint::black_box;
use std::time::Instant;

const ROUNDS: usize = 7;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: residuals EXPERIMENT N X...");
    let n: usize = args.next().and_then(|s| s.parse().ok()).expect("N calls");
    let x: Vec<f64> = args.map(|s| s.parse().expect("a number")).collect();
    let exp = LoadedExperiment::load(std::path::Path::new(&path), &[]).expect("experiment");
    let (_, problem) = problem_for(&exp).expect("problem");
    let rig = problem.rig_for(&x).expect("design");
    let sim = Simulator::new(rig.slider_crank().expect("a slider-crank experiment"));
    let (mut best_res, mut best_sim) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..ROUNDS {
        let start = Instant::now();
        for _ in 0..n {
            black_box(problem.residuals(black_box(&x)).expect("simulates"));
        }
        best_res = best_res.min(start.elapsed().as_secs_f64() / n as f64);
        let start = Instant::now();
        for _ in 0..n {
            black_box(black_box(&sim).response().expect("simulates"));
        }
        best_sim = best_sim.min(start.elapsed().as_secs_f64() / n as f64);
    }
    println!(
        "residuals {:.3} us\nsimulation {:.3} us",
        best_res * 1e6,
        best_sim * 1e6
    );
}
