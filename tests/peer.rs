//! Acceptance 8 (issue 2): the engine with geometric stiffening against the converged
//! geometrically nonlinear FE peer (Exudyn ANCF cable, 64 elements, trapezoidal rule,
//! h = 6.25e-7 s; `golden/peer/README.md` gives the commands that made the curves).
//!
//! Gaps are RMS(w_engine - w_peer) / RMS(w_peer) over the 1001 samples. Measured (2 modes
//! unless stated; DOPRI5, rtol 1e-10):
//!
//! | omega | linear | rigid | nonlinear | nonlinear, 4 modes |
//! |---|---|---|---|---|
//! | 50 | 0.454 % | 0.386 % | 0.385 % | 0.033 % |
//! | 100 | 1.334 % | 0.418 % | 0.379 % | 0.032 % |
//! | 150 | 3.039 % | 0.652 % | 0.369 % | 0.030 % |
//! | 200 | 6.038 % | 1.261 % | 0.356 % | 0.031 % |
//! | 250 | 11.008 % | 2.188 % | 0.345 % | 0.035 % |
//! | 300 | 36.787 % | 3.551 % | 0.342 % | 0.053 % |
//!
//! The nonlinear model's remaining 0.34-0.39 % with 2 modes is mode truncation: the same
//! kinematics taken exactly (augmented formulation) give the same numbers, and 4 modes
//! bring the gap to 0.03-0.05 % at every speed.
mod common;
use flexcrank::mechanism::Simulator;

/// Crank speeds with a committed peer curve, and the bounds asserted for them:
/// (omega, rigid-stiffening gap, nonlinear gap with 2 modes, with 4 modes).
const SPEEDS: [(u32, f64, f64, f64); 6] = [
    (50, 0.0040, 0.0040, 0.0004),
    (100, 0.0044, 0.0040, 0.0004),
    (150, 0.0070, 0.0040, 0.0004),
    (200, 0.0135, 0.0040, 0.0004),
    (250, 0.0230, 0.0040, 0.0004),
    (300, 0.0370, 0.0040, 0.0006),
];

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

/// Relative RMS gap to the peer for a model: "linear", "rigid" or "nonlinear" (DOPRI5,
/// rtol 1e-10).
fn relative_rms_gap(omega: u32, model: &str, modes: usize) -> f64 {
    gap_with(
        omega,
        model,
        modes,
        &[
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-10",
            "simulation.atol=1e-14",
        ],
    )
}

/// The same on the GA's fast path: Numerov with one step per sample (h = 1e-4 s).
fn fast_gap(omega: u32, modes: usize) -> f64 {
    gap_with(
        omega,
        "nonlinear",
        modes,
        &["simulation.integrator=\"numerov\"", "simulation.substeps=1"],
    )
}

fn gap_with(omega: u32, model: &str, modes: usize, integrator: &[&str]) -> f64 {
    let (t, peer) = peer_curve(omega);
    let stiffening = if model == "nonlinear" {
        "nonlinear"
    } else {
        "rigid"
    };
    let model_set = [
        format!("drive.omega={omega}"),
        format!("rod.geometric_stiffening={}", model != "linear"),
        format!("rod.stiffening=\"{stiffening}\""),
        format!("rod.lateral_modes={modes}"),
    ];
    let mut set: Vec<&str> = model_set.iter().map(String::as_str).collect();
    set.extend_from_slice(integrator);
    let rig = common::rig("paper-rig.toml", &set);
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

/// Every committed peer curve is listed in `SPEEDS` (and so checked below).
#[test]
fn every_peer_curve_is_checked() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden/peer");
    let mut found: Vec<u32> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_prefix("w_mid_omega")?
                .strip_suffix(".csv")?
                .parse()
                .ok()
        })
        .collect();
    found.sort_unstable();
    let listed: Vec<u32> = SPEEDS.iter().map(|s| s.0).collect();
    assert_eq!(found, listed);
}

/// The rigid-body stiffening (`rod.stiffening = "rigid"`): the hard limits 1 % at
/// 150 rad/s and 5 % at 300 rad/s, and its measured gaps at every speed.
#[test]
fn stiffened_engine_matches_ancf_peer() {
    let g150 = relative_rms_gap(150, "rigid", 2);
    let g300 = relative_rms_gap(300, "rigid", 2);
    eprintln!(
        "RMS(w_engine - w_peer) / RMS(w_peer): {:.3} % at 150 rad/s, {:.3} % at 300 rad/s",
        100.0 * g150,
        100.0 * g300
    );
    assert!(g150 <= 0.01, "150 rad/s: {g150}");
    assert!(g300 <= 0.05, "300 rad/s: {g300}");
    for (omega, bound, ..) in SPEEDS {
        let g = relative_rms_gap(omega, "rigid", 2);
        eprintln!("rigid stiffening, {omega} rad/s: {:.3} %", 100.0 * g);
        assert!(g <= bound, "{omega} rad/s: {g}");
    }
}

/// The second-order inextensible-rod model (`rod.stiffening = "nonlinear"`) stays below
/// 0.4 % at every committed speed with 2 modes, and below 0.06 % with 4.
#[test]
fn nonlinear_engine_matches_ancf_peer_at_every_speed() {
    for (omega, _, bound2, bound4) in SPEEDS {
        let g2 = relative_rms_gap(omega, "nonlinear", 2);
        let g4 = relative_rms_gap(omega, "nonlinear", 4);
        eprintln!(
            "nonlinear stiffening, {omega} rad/s: {:.3} % (2 modes), {:.3} % (4 modes)",
            100.0 * g2,
            100.0 * g4
        );
        assert!(g2 <= bound2, "{omega} rad/s, 2 modes: {g2}");
        assert!(g4 <= bound4, "{omega} rad/s, 4 modes: {g4}");
    }
}

/// The fast path (fitted IMEX Numerov, h = 1e-4 s) keeps the gaps of the converged
/// runs to 1e-7 (measured <= 3e-8, i.e. 3e-6 %) and so the bounds above; with
/// 3 modes the gap is at most 0.053 % (0.030-0.053 %, mode 4 does not show in w_mid), the
/// fewest modes within 0.1 % at every committed speed (2 modes: 0.34-0.39 %).
#[test]
fn nonlinear_fast_path_matches_ancf_peer() {
    for (omega, _, bound2, bound4) in SPEEDS {
        let (g2, g3, g4) = (fast_gap(omega, 2), fast_gap(omega, 3), fast_gap(omega, 4));
        let (c2, c4) = (
            relative_rms_gap(omega, "nonlinear", 2),
            relative_rms_gap(omega, "nonlinear", 4),
        );
        eprintln!(
            "fast path, {omega} rad/s: {:.4} % (2 modes), {:.4} % (3), {:.4} % (4)",
            100.0 * g2,
            100.0 * g3,
            100.0 * g4
        );
        assert!(g2 <= bound2 && g4 <= bound4, "{omega} rad/s: {g2} {g4}");
        assert!(g3 <= 0.001 && g3 <= bound4, "{omega} rad/s, 3 modes: {g3}");
        eprintln!("  vs converged: {:.1e}, {:.1e}", g2 - c2, g4 - c4);
        assert!((g2 - c2).abs() <= 1e-7, "{omega}: {g2} vs {c2}");
        assert!((g4 - c4).abs() <= 1e-7, "{omega}: {g4} vs {c4}");
    }
}

/// The stiffening matters: the linear model is far off at 300 rad/s (about 37 %).
#[test]
fn linear_engine_misses_the_peer_at_300() {
    let g = relative_rms_gap(300, "linear", 2);
    eprintln!("linear model: {:.1} % at 300 rad/s", 100.0 * g);
    assert!(g > 0.2, "{g}");
}
