//! Acceptance 8 (issue 2): the engine with geometric stiffening against the converged
//! geometrically nonlinear FE peer (Exudyn ANCF cable, 64 elements, trapezoidal rule,
//! h = 6.25e-7 s; `golden/peer/README.md` gives the commands that made the curves).
mod common;
use flexcrank::mechanism::Simulator;

fn peer_curve(omega: u32) -> (Vec<f64>, Vec<f64>) {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("golden/peer/w_mid_omega{omega}.csv"));
    let mut r = csv::Reader::from_path(&path).expect("peer curve present");
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (
                rec[0].parse::<f64>().unwrap(),
                rec[1].parse::<f64>().unwrap(),
            )
        })
        .unzip()
}

fn relative_rms_gap(omega: u32, stiffening: bool) -> f64 {
    let (t, peer) = peer_curve(omega);
    let rig = common::rig(
        "paper-rig.toml",
        &[
            &format!("drive.omega={omega}"),
            &format!("rod.geometric_stiffening={stiffening}"),
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-10",
            "simulation.atol=1e-14",
        ],
    );
    let sim = Simulator::new(&rig);
    assert_eq!(sim.times.len(), t.len());
    assert!(sim.times.iter().zip(&t).all(|(a, b)| (a - b).abs() < 1e-12));
    let w = sim.response().unwrap().w_mid;
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        (s / n as f64).sqrt()
    };
    rms(&mut w.iter().zip(&peer).map(|(a, b)| a - b)) / rms(&mut peer.iter().copied())
}

#[test]
fn stiffened_engine_matches_ancf_peer() {
    let g150 = relative_rms_gap(150, true);
    let g300 = relative_rms_gap(300, true);
    eprintln!(
        "RMS(w_engine - w_peer) / RMS(w_peer): {:.3} % at 150 rad/s, {:.3} % at 300 rad/s",
        100.0 * g150,
        100.0 * g300
    );
    assert!(g150 <= 0.01, "150 rad/s: {g150}");
    assert!(g300 <= 0.05, "300 rad/s: {g300}");
}

/// The stiffening matters: the linear model is far off at 300 rad/s (about 37 %).
#[test]
fn linear_engine_misses_the_peer_at_300() {
    let g = relative_rms_gap(300, false);
    eprintln!("linear model: {:.1} % at 300 rad/s", 100.0 * g);
    assert!(g > 0.2, "{g}");
}
