//! Runs the paper-rig response N times (for profilers: `valgrind --tool=callgrind`) and
//! prints the best of 5 rounds' mean wall time per response on stderr.
//! Usage: `response [N] [KEY=VALUE]...` (rig overrides as with `--set`).
use flexcrank::mechanism::Simulator;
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
    let mut acc = 0.0;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        for _ in 0..n.div_ceil(5) {
            acc += sim.response().expect("simulates").w_mid[500];
        }
        best = best.min(start.elapsed().as_secs_f64() / n.div_ceil(5) as f64);
    }
    println!("{acc:e}");
    eprintln!("{:.2} us per response (best of 5 rounds)", best * 1e6);
}
