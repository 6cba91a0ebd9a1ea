//! The flexible four-bar against a converged geometrically nonlinear FE peer (Exudyn
//! ANCF cable coupler, `scripts/peer/exudyn_four_bar.py`; the curves, the commands and
//! the convergence study are in `golden/peer/four-bar/README.md`). Three designs at two
//! crank speeds, the engine at the preset's settings: nonlinear stiffening (foreshortening
//! in the kinematics and the loop closure), the coupler's axial field, 4 lateral modes,
//! RK4 with 8 steps per sample.
//!
//! Gap = RMS(w_engine - w_peer) / RMS(w_peer) over all 2401 samples (t = 0 .. 0.24 s);
//! theta3 gap = max |theta3_engine - theta3_peer|.
//!
//! The acceptance rule: the preset within 0.1 % of the peer's w_mid at both speeds, with
//! the fewest lateral modes that get there (4; 3 modes give 0.146 / 0.147 %). The other
//! two designs are recorded with bounds that are their measured gaps rounded up (a record
//! of change, not a 0.1 % validation: the long coupler deflects 1.6 % of its length and
//! is 0.26 % off).
//!
//! Why each ingredient is needed (measured, all in this file's tests or the README):
//! - without stiffening the gap is 99 % at 500 rpm: the coupler's axial force reaches 0.3
//!   of its Euler load, which stiffens it laterally in the peer;
//! - the inextensible coupler (nonlinear stiffening, no axial field) is 2.0 % off the
//!   peer and 0.031 % off a peer run with EA x 100 (`diagnostic_preset_500rpm_EA100.csv`,
//!   30 ms): the rest is the coupler's axial compliance, which the axial field carries.

use flexcrank::mechanism::four_bar::{simulate, FourBarRig};
use std::path::PathBuf;

const RPM500: f64 = 52.35987755982988;
const RPM250: f64 = 26.17993877991494;
const LONG: &[(&str, f64)] = &[
    ("ground.length", 0.3048),
    ("coupler.length", 0.3556),
    ("rocker.length", 0.254),
];
const SHORT: &[(&str, f64)] = &[("crank.length", 0.1016)];

/// (golden file stem, length overrides, omega, w_mid gap bound, theta3 bound in rad).
type Case = (&'static str, &'static [(&'static str, f64)], f64, f64, f64);

/// Bounds: for the preset the acceptance goal 0.1 %; for the other designs the measured
/// gaps rounded up. Measured (peer N = 32, h = 6.25e-7 s for the preset at 500 rpm,
/// 2.5e-6 s otherwise; its own error 1.5e-4 and 5e-4 relative, README):
///
/// | case | RMS w_peer [m] | w_mid gap | theta3 gap [rad] |
/// |---|---|---|---|
/// | preset_500rpm | 9.926e-4 | 0.094 % | 4.8e-5 |
/// | preset_250rpm | 2.311e-4 | 0.095 % | 1.3e-5 |
/// | shortcrank_500rpm | 4.277e-4 | 0.076 % | 1.1e-5 |
/// | shortcrank_250rpm | 1.048e-4 | 0.076 % | 2.5e-6 |
/// | longcoupler_500rpm | 2.243e-3 | 0.263 % | 1.0e-4 |
/// | longcoupler_250rpm | 6.400e-4 | 0.215 % | 2.6e-5 |
const CASES: [Case; 6] = [
    ("preset_500rpm", &[], RPM500, 0.001, 1e-4),
    ("preset_250rpm", &[], RPM250, 0.001, 3e-5),
    ("shortcrank_500rpm", SHORT, RPM500, 0.0009, 3e-5),
    ("shortcrank_250rpm", SHORT, RPM250, 0.0009, 5e-6),
    ("longcoupler_500rpm", LONG, RPM500, 0.003, 2e-4),
    ("longcoupler_250rpm", LONG, RPM250, 0.0025, 5e-5),
];

/// The engine's coupler without stiffening or axial field (3 modes: the synthesis
/// experiments' model).
const PLAIN: [&str; 6] = [
    "coupler.geometric_stiffening=false",
    "coupler.axial=false",
    "coupler.lateral_modes=3",
    "simulation.formulation=reduced",
    "simulation.integrator=numerov",
    "simulation.substeps=4",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (t, w_mid, theta3) of a golden peer curve.
fn peer_curve(stem: &str) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let path = root().join(format!("golden/peer/four-bar/{stem}.csv"));
    let mut r = csv::Reader::from_path(&path).expect("peer curve present");
    let (mut t, mut w, mut th) = (vec![], vec![], vec![]);
    for rec in r.records() {
        let rec = rec.unwrap();
        t.push(rec[0].parse::<f64>().unwrap());
        w.push(rec[1].parse::<f64>().unwrap());
        th.push(rec[2].parse::<f64>().unwrap());
    }
    (t, w, th)
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n as f64).sqrt()
}

/// Relative RMS gap of w_mid over the samples with t <= t_max, and max |theta3 gap|
/// over all samples, of the engine with `set` against the golden curve `stem`.
fn gaps(stem: &str, set: &[String], t_max: f64) -> (f64, f64) {
    let rig = FourBarRig::load(&root().join("experiments/rigs/four-bar.toml"), set).unwrap();
    let traj = simulate(&rig).unwrap();
    let (t, w, th) = peer_curve(stem);
    assert_eq!(traj.samples.len(), t.len(), "{stem}: sample count");
    for (s, tp) in traj.samples.iter().zip(&t) {
        assert!(
            (s.t - tp).abs() < 1e-12,
            "{stem}: sample time {} vs {tp}",
            s.t
        );
    }
    let n = t.iter().take_while(|&&x| x <= t_max + 1e-12).count();
    let gap_w = rms(traj.samples[..n].iter().zip(&w).map(|(s, p)| s.w_mid - p))
        / rms(w[..n].iter().copied());
    let gap_th = traj
        .samples
        .iter()
        .zip(&th)
        .map(|(s, p)| (s.p[2] - p).abs())
        .fold(0.0, f64::max);
    (gap_w, gap_th)
}

fn case_set(case: &Case) -> Vec<String> {
    let mut set = vec![format!("drive.omega={:?}", case.2)];
    set.extend(case.1.iter().map(|(k, v)| format!("{k}={v:?}")));
    set
}

/// Every case within its bound (all six in one test).
#[test]
fn engine_against_the_peer_at_three_designs_and_two_speeds() {
    let mut failures = vec![];
    for case in &CASES {
        let (gw, gt) = gaps(case.0, &case_set(case), f64::INFINITY);
        eprintln!(
            "{}: w_mid gap {:.4} % (bound {:.2} %), theta3 gap {:.3e} rad (bound {:.0e})",
            case.0,
            100.0 * gw,
            100.0 * case.3,
            gt,
            case.4
        );
        if !(gw <= case.3 && gt <= case.4) {
            failures.push(case.0);
        }
    }
    assert!(failures.is_empty(), "outside their bounds: {failures:?}");
}

/// The mode count is the fewest within 0.1 % at both speeds: 3 modes are not (0.146 %).
#[test]
fn three_modes_are_not_enough_for_the_preset() {
    let mut set = case_set(&CASES[0]);
    set.push("coupler.lateral_modes=3".into());
    let (gw, _) = gaps("preset_500rpm", &set, f64::INFINITY);
    eprintln!("3 modes: gap {:.4} %", 100.0 * gw);
    assert!(
        gw > 0.001,
        "3 modes reach {:.4} %: lower the preset's count",
        100.0 * gw
    );
}

/// Without stiffening the deflection is far off (99 % at 500 rpm, the axial force up to
/// 0.3 of the Euler load), and the inextensible coupler is still 2 % off: both
/// ingredients of the preset are needed.
#[test]
fn stiffening_and_axial_compliance_are_both_needed() {
    let mut plain = case_set(&CASES[0]);
    plain.extend(PLAIN.map(String::from));
    let (g_plain, _) = gaps("preset_500rpm", &plain, f64::INFINITY);
    let mut inext = case_set(&CASES[0]);
    inext.push("coupler.axial=false".into());
    let (g_inext, _) = gaps("preset_500rpm", &inext, f64::INFINITY);
    eprintln!(
        "no stiffening: {:.2} %, inextensible: {:.3} %",
        100.0 * g_plain,
        100.0 * g_inext
    );
    assert!(g_plain > 0.5, "no stiffening {:.2} %", 100.0 * g_plain);
    assert!(g_inext > 0.01, "inextensible {:.3} %", 100.0 * g_inext);
}

/// The inextensible model against a near-inextensible peer (EA x 100, EI as the rig's;
/// peer N = 32, h = 1.25e-6 s, 30 ms; N = 16 at h = 2.5e-6 s differs by 8.1e-5
/// relative): 0.031 % (measured; 0.018 % with 8 modes), theta3 to 2e-6 rad.
#[test]
fn inextensible_coupler_matches_a_near_inextensible_peer() {
    let mut set = case_set(&CASES[0]);
    set.extend(
        [
            "coupler.axial=false",
            "simulation.t_end=0.03",
            "simulation.samples=301",
        ]
        .map(String::from),
    );
    let (gw, gt) = gaps("diagnostic_preset_500rpm_EA100", &set, f64::INFINITY);
    eprintln!("EA x 100: gap {:.4} %, theta3 {gt:.2e} rad", 100.0 * gw);
    assert!(gw <= 0.0004, "gap {:.4} %", 100.0 * gw);
    assert!(gt <= 5e-6, "theta3 gap {gt:e}");
}

/// The unstiffened model with E x 100 in both codes (peer N = 16, h = 1.25e-6 s): the
/// axial force is then 0.003 of the Euler load instead of 0.3; the gap over the first 10
/// ms is 0.47 %, over the run 7.06 % (the free vibration's phase drift), theta3 2e-6 rad.
#[test]
fn near_rigid_coupler_removes_most_of_the_unstiffened_gap() {
    let mut set = case_set(&CASES[0]);
    set.extend(PLAIN.map(String::from));
    set.push("coupler.youngs_modulus=7.1e12".into());
    set.push("simulation.substeps=160".into());
    let stem = "diagnostic_preset_500rpm_E100";
    let (early, gt) = gaps(stem, &set, 0.01);
    let (full, _) = gaps(stem, &set, f64::INFINITY);
    eprintln!(
        "E x 100: gap {:.3} % over [0, 10 ms], {:.3} % over the run, theta3 {gt:.2e} rad",
        100.0 * early,
        100.0 * full
    );
    assert!(early <= 0.005, "early gap {:.3} %", 100.0 * early);
    assert!(full <= 0.075, "full gap {:.3} %", 100.0 * full);
    assert!(gt <= 5e-6, "theta3 gap {gt:e}");
}

/// Every committed peer curve is one of `CASES`, the diagnostics or the flexible rocker's
/// (checked in `tests/four_bar_rocker.rs`), and the preset's case is the first.
#[test]
fn every_peer_curve_is_checked() {
    let mut found: Vec<String> = std::fs::read_dir(root().join("golden/peer/four-bar"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".csv").map(String::from)
        })
        .collect();
    found.sort();
    let mut listed: Vec<String> = CASES.iter().map(|c| c.0.to_string()).collect();
    listed.push("diagnostic_preset_500rpm_E100".into());
    listed.push("diagnostic_preset_500rpm_EA100".into());
    listed.push("flexible_rocker_500rpm".into());
    listed.push("flexible_rocker_250rpm".into());
    listed.sort();
    assert_eq!(found, listed);
    assert_eq!(CASES[0].0, "preset_500rpm");
}
