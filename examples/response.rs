//! Runs the paper-rig response N times (for profilers: `valgrind --tool=callgrind`).
//! Usage: `response [N] [KEY=VALUE]...` (rig overrides as with `--set`).
use flexcrank::mechanism::Simulator;
use flexcrank::rig::Rig;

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
    for _ in 0..n {
        acc += sim.response().expect("simulates").w_mid[500];
    }
    println!("{acc:e}");
}
