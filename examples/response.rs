//! Runs the paper-rig response N times (for profilers: `valgrind --tool=callgrind`).
use flexcrank::mechanism::Simulator;
use flexcrank::rig::Rig;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let rig =
        Rig::load(std::path::Path::new("experiments/rigs/paper-rig.toml"), &[]).expect("preset");
    let sim = Simulator::new(&rig);
    let mut acc = 0.0;
    for _ in 0..n {
        acc += sim.response().expect("simulates").w_mid[500];
    }
    println!("{acc:e}");
}
