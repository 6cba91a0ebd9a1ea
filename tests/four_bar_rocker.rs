//! The four-bar's flexible rocker (`[rocker.flexible]`): a uniform Euler-Bernoulli beam
//! pinned at O4 and B in a floating frame along its chord, its lateral coordinates after
//! the coupler's. (a) Energy: undamped, the drive's work balances kinetic plus strain
//! (and gravitational) energy with RK4's h^4 convergence; (b) the rigid limit: a rocker
//! 1e6 x stiffer moves as the rigid rocker; (c) the rocker's moment balance about O4
//! from the pin force, gravity and its angular momentum; (d) outputs and bad fields.

use flexcrank::mechanism::four_bar::checks::energy_residual;
use flexcrank::mechanism::four_bar::{simulate, FourBarRig, Trajectory};
use std::path::PathBuf;

fn preset_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/rigs/four-bar.toml")
}

/// The preset with a rigid-chord coupler (3 modes, no stiffening, no axial field) and a
/// flexible rocker of the coupler's aluminium section (E I = 7.1e10 x 8.58e-11 N m^2,
/// 2 modes), plus `extra`.
fn rig(extra: &[&str]) -> Result<FourBarRig, flexcrank::rig::RigError> {
    let mut set: Vec<String> = [
        "coupler.geometric_stiffening=false",
        "coupler.axial=false",
        "coupler.lateral_modes=3",
        "coupler.damping_ratio=0",
        "rocker.flexible={youngs_modulus=7.1e10, second_moment=8.58e-11, lateral_modes=2}",
    ]
    .map(String::from)
    .to_vec();
    set.extend(extra.iter().map(|s| s.to_string()));
    FourBarRig::load(&preset_path(), &set)
}

fn run(extra: &[&str]) -> Trajectory {
    simulate(&rig(extra).unwrap()).unwrap()
}

/// (a) Two revolutions, RK4 with 2 steps per sample: refining the samples by 2 divides
/// the residual by 11 to 17 (RK4's and Simpson's h^4), measured 5.1e-6, 4.7e-7, 2.8e-8
/// and 1.8e-9 relative to max |E(t) - E(0)| for 1201..9601 samples (with the rocker's
/// foreshortening, the default). The bound 1e-8 at the
/// finest level is about 10 x the measured value; each refinement must gain a factor 10.
/// With gravity (the rocker's elastic potential g (c.r) cos th3 included) the same bound.
#[test]
fn a_flexible_rocker_balances_the_drive_work() {
    let omega = rig(&[]).unwrap().drive.omega;
    let residual = |g: f64, n: usize| {
        let t = run(&[
            &format!("gravity={g}"),
            &format!("simulation.samples={n}"),
            "simulation.substeps=2",
        ]);
        let r = energy_residual(&t, omega);
        println!("g = {g}, samples {n}: relative energy residual {r:.3e}");
        r
    };
    let res: Vec<f64> = [1201, 2401, 4801, 9601]
        .iter()
        .map(|&n| residual(0.0, n))
        .collect();
    assert!(res[3] < 1e-8, "finest level: {res:?}");
    for w in res.windows(2) {
        assert!(w[0] > 10.0 * w[1], "no h^4 convergence: {res:?}");
    }
    let r = residual(9.81, 9601);
    assert!(r < 1e-8, "with gravity: {r:e}");
}

/// (b) The rigid limit: with E 1e6 x larger (and modal damping 0.05 against the start-up
/// ringing) the rocker's deflection (4 mm at the preset's E) falls to nanometres and the
/// motion is the rigid rocker's over one revolution. Measured: angles 1.8e-13 rad, the
/// coupler's w_mid 4.7e-14 m of its 3.8e-3 m amplitude, the rocker's w_mid 2.5e-9 m; bounds
/// 1e-9 rad, 1e-9 of the amplitude and 1e-8 m.
#[test]
fn a_stiff_rocker_moves_as_the_rigid_one() {
    let set = [
        "rocker.flexible.youngs_modulus=7.1e16",
        "rocker.flexible.damping_ratio=0.05",
        "simulation.t_end=0.12",
        "simulation.samples=1201",
        "simulation.substeps=256",
    ];
    let stiff = run(&set);
    let mut rigid_rig = rig(&set).unwrap();
    rigid_rig.rocker.flexible = None;
    let rigid = simulate(&rigid_rig).unwrap();
    let (mut angle, mut w, mut rocker_w, mut amp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (a, b) in stiff.samples.iter().zip(&rigid.samples) {
        for k in 0..3 {
            angle = angle.max((a.p[k] - b.p[k]).abs());
        }
        w = w.max((a.w_mid - b.w_mid).abs());
        amp = amp.max(b.w_mid.abs());
        rocker_w = rocker_w.max(a.rocker_w_mid.unwrap().abs());
    }
    println!("stiff rocker against rigid: angles {angle:.3e} rad, w_mid {w:.3e} m of {amp:.3e} m, rocker w_mid {rocker_w:.3e} m");
    assert!(angle < 1e-9, "angles {angle:e}");
    assert!(w < 1e-9 * amp, "w_mid {w:e} of {amp:e}");
    assert!(rocker_w < 1e-8, "rocker w_mid {rocker_w:e}");
}

/// (c) The rocker's moment balance about O4: its angular momentum
/// H = th3' (J3 + m r.r) + b.r' (m = rho A l3 / 2, b_j = rho A l3^2 (-1)^(j+1) / (j pi)) changes at the moment
/// of the pin force at B, L3 e3 x F_B (B on the foreshortened chord), plus gravity's, -g (S3 cos th3 - (c.r) sin th3);
/// dH/dt by 4th-order central differences of the samples (every 1e-5 s). The joint
/// forces come from the multipliers, H from the state: a wrong mass matrix, force or
/// multiplier term breaks the balance. Measured 1.5e-8 N m against a largest pin moment
/// of 11.7 N m (1.3e-9 of it: the differences' h^4 error); bound 1e-7 of it.
#[test]
fn the_flexible_rocker_balances_its_moments() {
    let rig = rig(&[
        "gravity=9.81",
        "simulation.t_end=0.06",
        "simulation.samples=6001",
    ])
    .unwrap();
    let t = simulate(&rig).unwrap();
    let (l3, rho_a, g) = (rig.rocker.length, rig.rocker.mass_per_length, rig.gravity);
    let (_, j3) = rig.rocker_mass_inertia();
    let m = 0.5 * rho_a * l3;
    let n = t.modes; // coupler coordinates; the rocker's follow them
    let b = |j: usize| {
        let s = if j % 2 == 1 { 1.0 } else { -1.0 };
        rho_a * l3 * l3 * s / (j as f64 * std::f64::consts::PI)
    };
    let c = |j: usize| {
        let s = if j % 2 == 1 { 2.0 } else { 0.0 };
        rho_a * l3 * s / (j as f64 * std::f64::consts::PI)
    };
    let h: Vec<f64> = t
        .samples
        .iter()
        .map(|s| {
            let r = &s.p[3 + n..];
            let rd = &s.v[3 + n..];
            let rr: f64 = r.iter().map(|x| x * x).sum();
            let br: f64 = rd.iter().enumerate().map(|(j, x)| b(j + 1) * x).sum();
            s.v[2] * (j3 + m * rr) + br
        })
        .collect();
    let dt = t.samples[1].t - t.samples[0].t;
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for k in 2..h.len() - 2 {
        let s = &t.samples[k];
        let dh = (h[k - 2] - 8.0 * h[k - 1] + 8.0 * h[k + 1] - h[k + 2]) / (12.0 * dt);
        let (s3, c3) = s.p[2].sin_cos();
        let cr: f64 = s.p[3 + n..]
            .iter()
            .enumerate()
            .map(|(j, x)| c(j + 1) * x)
            .sum();
        let f_on_rocker = [-s.forces.b[0], -s.forces.b[1]];
        // B on the chord at L3 = l3 - sum (j pi)^2 / (4 l3) r_j^2 (the foreshortening)
        let short: f64 = s.p[3 + n..]
            .iter()
            .enumerate()
            .map(|(j, x)| ((j + 1) as f64 * std::f64::consts::PI).powi(2) / (4.0 * l3) * x * x)
            .sum();
        let pin = (l3 - short) * (c3 * f_on_rocker[1] - s3 * f_on_rocker[0]);
        let gravity = -g * (0.5 * rho_a * l3 * l3 * c3 - cr * s3);
        worst = worst.max((dh - pin - gravity).abs());
        scale = scale.max(pin.abs());
    }
    println!("rocker moment balance: {worst:.3e} N m of max |M_B| {scale:.3e} N m");
    assert!(worst < 1e-7 * scale, "{worst:e} of {scale:e}");
}

/// (d) The trajectory's columns name the rocker's deflection and coordinates; the
/// reduced equations refuse a flexible rocker and `auto` takes the index-1 model.
#[test]
fn outputs_and_formulation_of_a_flexible_rocker() {
    let t = run(&["simulation.t_end=0.01", "simulation.samples=101"]);
    let h = t.header();
    assert_eq!(
        &h[..6],
        ["t", "theta1", "theta2", "theta3", "w_mid", "rocker_w_mid"]
    );
    for name in ["q3", "r1", "r2", "dr2", "o4_fy"] {
        assert!(h.iter().any(|c| c == name), "{name} in {h:?}");
    }
    assert!(t.rows().all(|r| r.len() == h.len()));
    let w: Vec<f64> = t.samples.iter().map(|s| s.rocker_w_mid.unwrap()).collect();
    assert!(w.iter().any(|x| x.abs() > 1e-6), "the rocker deflects");
    let e = rig(&["simulation.formulation=\"reduced\""]).unwrap_err();
    assert!(e.to_string().contains("rigid rocker"), "{e}");
    let auto = rig(&[
        "simulation.formulation=\"auto\"",
        "simulation.t_end=0.01",
        "simulation.samples=101",
    ])
    .unwrap();
    assert_eq!(
        auto.resolved_formulation(),
        flexcrank::rig::Formulation::Augmented
    );
}

#[test]
fn bad_flexible_rocker_fields_are_named() {
    let err = |set: &[&str]| rig(set).unwrap_err().to_string();
    for (set, field) in [
        (
            &["rocker.flexible.lateral_modes=5"][..],
            "rocker.flexible.lateral_modes",
        ),
        (
            &["rocker.flexible.lateral_modes=0"],
            "rocker.flexible.lateral_modes",
        ),
        (
            &["rocker.flexible.youngs_modulus=0"],
            "rocker.flexible.youngs_modulus",
        ),
        (
            &["rocker.flexible.second_moment=-1e-10"],
            "rocker.flexible.second_moment",
        ),
        (
            &["rocker.flexible.damping_ratio=1"],
            "rocker.flexible.damping_ratio",
        ),
        (&["rocker.inertia=1e-3"], "rocker.inertia"),
        (&["rocker.flexible.height=0.01"], "height"),
    ] {
        let e = err(set);
        println!("{set:?}: {e}");
        assert!(e.contains(field), "{set:?}: {e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }
}

/// (t, w_mid, theta3, rocker_w_mid) of a committed peer curve of the flexible rocker.
fn peer_curve(stem: &str) -> [Vec<f64>; 4] {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("golden/peer/four-bar/{stem}.csv"));
    let mut r = csv::Reader::from_path(&path).expect("peer curve present");
    let mut out: [Vec<f64>; 4] = Default::default();
    for rec in r.records() {
        let rec = rec.unwrap();
        for (col, v) in out.iter_mut().zip(rec.iter()) {
            col.push(v.parse().unwrap());
        }
    }
    out
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n as f64).sqrt()
}

/// (w_mid gap, rocker_w_mid gap, max theta3 gap) of the engine against a peer curve:
/// relative RMS over the samples.
fn gaps(t: &Trajectory, peer: &[Vec<f64>; 4]) -> (f64, f64, f64) {
    let s = &t.samples;
    assert_eq!(s.len(), peer[0].len());
    assert!(s.iter().zip(&peer[0]).all(|(a, b)| (a.t - b).abs() < 1e-12));
    let gap = |eng: &dyn Fn(usize) -> f64, col: &[f64]| {
        rms((0..s.len()).map(|i| eng(i) - col[i])) / rms(col.iter().copied())
    };
    let w = gap(&|i| s[i].w_mid, &peer[1]);
    let r = gap(&|i| s[i].rocker_w_mid.unwrap(), &peer[3]);
    let th = (0..s.len())
        .map(|i| (s[i].p[2] - peer[2][i]).abs())
        .fold(0.0, f64::max);
    (w, r, th)
}

/// The preset (its validated coupler model: nonlinear stiffening, axial field, 4 modes)
/// with the flexible rocker of [`rig`]'s section against an Exudyn ANCF peer whose
/// rocker is 16 cable elements pinned at O4 and B (`golden/peer/four-bar/README.md`,
/// 60 ms from the rigid start). Measured with the rocker's foreshortening
/// (`geometric_stiffening`, the default): rocker_w_mid 3.86 % and w_mid 1.32 % RMS off at
/// 500 rpm, 0.99 % and 2.20 % at 250 rpm; bounds: those rounded up. Without it the
/// rocker is 91 % off at 500 rpm (its axial load reaches 0.31 of its Euler load): the
/// test asserts the stiffened model is at least 10 x closer.
#[test]
fn the_flexible_rocker_against_the_fe_peer() {
    let peer_set = |omega: &str| {
        vec![
            "rocker.flexible={youngs_modulus=7.1e10, second_moment=8.58e-11, lateral_modes=2}"
                .to_string(),
            "simulation.t_end=0.06".to_string(),
            "simulation.samples=601".to_string(),
            format!("drive.omega={omega}"),
        ]
    };
    let at = |set: &[String]| simulate(&FourBarRig::load(&preset_path(), set).unwrap()).unwrap();
    let cases = [
        (
            "flexible_rocker_500rpm",
            "52.35987755982988",
            0.015,
            0.04,
            2e-4,
        ),
        (
            "flexible_rocker_250rpm",
            "26.17993877991494",
            0.023,
            0.011,
            5e-5,
        ),
    ];
    for (stem, omega, w_bound, r_bound, th_bound) in cases {
        let peer = peer_curve(stem);
        let (w, r, th) = gaps(&at(&peer_set(omega)), &peer);
        println!(
            "{stem}: w_mid {:.3} %, rocker_w_mid {:.3} %, theta3 {th:.2e} rad",
            w * 100.0,
            r * 100.0
        );
        assert!(
            w < w_bound && r < r_bound && th < th_bound,
            "{stem}: {w} {r} {th}"
        );
        if omega.starts_with("52") {
            let mut linear = peer_set(omega);
            linear.push("rocker.flexible.geometric_stiffening=false".into());
            let (_, r_lin, _) = gaps(&at(&linear), &peer);
            println!("{stem}, linear rocker: rocker_w_mid {:.1} %", r_lin * 100.0);
            assert!(r_lin > 10.0 * r, "{r_lin} against {r}");
        }
    }
}

/// The report's validation numbers take a flexible rocker into account: the rigid limit
/// stiffens it too (else its deflection would show as a gap to the closed form), and the
/// energy balance runs it undamped. Measured 2.4e-13 rad and 1.1e-9; bounds 1e-9 rad and
/// 1e-7.
#[test]
fn the_report_checks_stiffen_and_undamp_the_rocker() {
    use flexcrank::mechanism::four_bar::checks::{energy_balance, rigid_limit_error};
    let r = rig(&["rocker.flexible.damping_ratio=0.1"]).unwrap();
    let gap = rigid_limit_error(&r).unwrap();
    println!("rigid limit with a flexible rocker: {gap:.3e} rad");
    assert!(gap < 1e-9, "{gap:e}");
    let e = energy_balance(&r, 0.03, 1201).unwrap();
    println!("energy balance with a flexible rocker: {e:.3e}");
    assert!(e < 1e-7, "{e:e}");
}
