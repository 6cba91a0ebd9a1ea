//! Runs the paper-rig response N times (for profilers: `valgrind --tool=callgrind`) and
//! prints the best of 5 rounds' mean wall time per response on stderr.
//! Usage: `response [N] [KEY=VALUE]...` (rig overrides as with `--set`); with
//! `FLEXCRANK_BATCH=1` in the environment, batches of `mechanism::BATCH` copies through
//! `mechanism::responses_of` (time per design).
use flexcrank::mechanism::{responses_of, Simulator, BATCH};
use flexcrank::rig::Rig;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10);
    let set: Vec<String> = args.collect();
    let rig = Rig::load(
        std::path::Path::new("experiments/rigs/paper-rig.toml"),
        &set,
    )
    .expect("preset");
    let sim = Simulator::new(&rig);
    let batch = std::env::var_os("FLEXCRANK_BATCH").is_some_and(|v| v == "1");
    let sims = vec![sim.clone(); BATCH];
    let per_call = if batch { BATCH } else { 1 };
    let mut acc = 0.0;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        for _ in 0..n.div_ceil(5 * per_call) {
            if batch {
                acc += responses_of(&sims)[0].as_ref().expect("simulates").w_mid[500];
            } else {
                acc += sim.response().expect("simulates").w_mid[500];
            }
        }
        let designs = (n.div_ceil(5 * per_call) * per_call) as f64;
        best = best.min(start.elapsed().as_secs_f64() / designs);
    }
    println!("{acc:e}");
    eprintln!("{:.2} us per response (best of 5 rounds)", best * 1e6);
}
