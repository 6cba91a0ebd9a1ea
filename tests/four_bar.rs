//! Validation of the flexible four-bar (issue 20, the engine part): (a) the rigid limit
//! against the closed-form (Freudenstein) position and velocity analysis and a rigid
//! inverse-dynamics drive torque, (b) the energy balance of the drive's work with its
//! step-size convergence, (c) the preset over two crank revolutions, bad designs and bad
//! fields as errors naming the field, (d) the joint forces against the moment balances
//! of crank and rocker.

use flexcrank::mechanism::four_bar::{simulate, Branch, FourBarError, FourBarRig};
use flexcrank::rig::Formulation;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::time::Instant;

fn preset_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/rigs/four-bar.toml")
}

fn preset(overrides: &[&str]) -> Result<FourBarRig, flexcrank::rig::RigError> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    FourBarRig::load(&preset_path(), &o)
}

/// Angle difference wrapped into (-pi, pi].
fn wrap(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

/// Closed-form position analysis by Freudenstein's equation in the half-angle form
/// (Norton, *Design of Machinery*, eqs. 4.10): with a = l1, b = l2, c = l3, d = l0,
/// K1 = d / a, K2 = d / c, K3 = (a^2 - b^2 + c^2 + d^2) / (2 a c),
/// A = cos t1 - K1 - K2 cos t1 + K3, B = -2 sin t1, C = K1 - (K2 + 1) cos t1 + K3,
/// th3 = 2 atan((-B +- sqrt(B^2 - 4 A C)) / (2 A)); th2 from the loop. The root is the one
/// whose sign of sin(th3 - th2) is the branch's. Independent of the library's kinematics.
fn freudenstein(rig: &FourBarRig, th1: f64, branch: Branch) -> (f64, f64) {
    let (a, b, c, d) = (
        rig.crank.length,
        rig.coupler.length,
        rig.rocker.length,
        rig.ground.length,
    );
    let (k1, k2, k3) = (
        d / a,
        d / c,
        (a * a - b * b + c * c + d * d) / (2.0 * a * c),
    );
    let (s1, c1) = th1.sin_cos();
    let ca = c1 - k1 - k2 * c1 + k3;
    let cb = -2.0 * s1;
    let cc = k1 - (k2 + 1.0) * c1 + k3;
    let disc = (cb * cb - 4.0 * ca * cc).sqrt();
    let sign = if branch == Branch::Open { 1.0 } else { -1.0 };
    for root in [1.0, -1.0] {
        let th3 = 2.0 * ((-cb + root * disc) / (2.0 * ca)).atan();
        let th2 = (c * th3.sin() - a * s1).atan2(d + c * th3.cos() - a * c1);
        if (th3 - th2).sin() * sign > 0.0 {
            return (th2, th3);
        }
    }
    panic!("no root on the {branch:?} branch at th1 = {th1}");
}

/// Velocity analysis: the time derivative of the loop solved by Cramer's rule,
/// [-l2 s2, l3 s3; l2 c2, -l3 c3] (w2, w3) = (l1 s1 w1, -l1 c1 w1).
fn loop_rates(rig: &FourBarRig, th1: f64, th2: f64, th3: f64, w1: f64) -> (f64, f64) {
    let (l1, l2, l3) = (rig.crank.length, rig.coupler.length, rig.rocker.length);
    let (a11, a12, a21, a22) = (
        -l2 * th2.sin(),
        l3 * th3.sin(),
        l2 * th2.cos(),
        -l3 * th3.cos(),
    );
    let (r1, r2) = (l1 * th1.sin() * w1, -l1 * th1.cos() * w1);
    let det = a11 * a22 - a12 * a21;
    ((r1 * a22 - a12 * r2) / det, (a11 * r2 - r1 * a21) / det)
}

/// Drive torque of the rigid four-bar at constant crank speed (no gravity) from the
/// power balance tau omega = sum of m a_G . v_G + J_G alpha omega over the moving links
/// (crank: zero at constant speed; coupler: uniform bar, J_G = m2 l2^2 / 12; rocker
/// about O4). Accelerations from the closed form of `kinematics` (unit-tested there).
fn rigid_torque(rig: &FourBarRig, th1: f64, branch: Branch) -> f64 {
    let g = rig.geometry();
    let w1 = rig.drive.omega;
    let s = g.state(th1, w1, 0.0, branch).unwrap();
    let c = &rig.coupler;
    let m2 = c.density * c.width * c.height * c.length;
    let (_, j3) = rig.rocker_mass_inertia();
    let (l1, h2) = (g.l1, 0.5 * g.l2);
    let (s1, c1) = s.th1.sin_cos();
    let (s2, c2) = s.th2.sin_cos();
    let va = [-l1 * s1 * w1, l1 * c1 * w1];
    let aa = [-l1 * c1 * w1 * w1, -l1 * s1 * w1 * w1];
    let vg = [va[0] - h2 * s2 * s.dth2, va[1] + h2 * c2 * s.dth2];
    let ag = [
        aa[0] - h2 * (s2 * s.ddth2 + c2 * s.dth2 * s.dth2),
        aa[1] + h2 * (c2 * s.ddth2 - s2 * s.dth2 * s.dth2),
    ];
    let power = m2 * (ag[0] * vg[0] + ag[1] * vg[1])
        + m2 * g.l2 * g.l2 / 12.0 * s.ddth2 * s.dth2
        + j3 * s.ddth3 * s.dth3;
    power / w1
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

/// (a) Rigid limit: coupler 1e6 x stiffer, one mode, one crank turn sampled every degree,
/// both branches: angles and rates against Freudenstein and the loop rates, the drive
/// torque against the rigid inverse dynamics. The straight, undeformed initial coupler
/// is not in quasi-static equilibrium: its free vibration has an amplitude ~ 1 / w1^2 but
/// accelerations (hence forces) that do not vanish as the stiffness grows, so the torque
/// is compared after that vibration has died out (damping ratio 0.05 at w1 = 7.8e5 rad/s:
/// e-folding time 2.6e-5 s; compared from t = 2e-3 s, 6 degrees of crank). Both
/// formulations: the index-1 model and the reduced equations (their algebraic rigid
/// motion, not the library's `Geometry`, against Freudenstein).
#[test]
fn rigid_limit_matches_closed_form_on_both_branches() {
    for (branch, formulation) in [Branch::Open, Branch::Crossed]
        .into_iter()
        .flat_map(|b| [(b, "augmented"), (b, "reduced")])
    {
        let rig = preset(&[
            &format!("simulation.formulation={formulation}"),
            "coupler.youngs_modulus=7.1e16",
            "coupler.lateral_modes=1",
            "coupler.axial=false",
            "coupler.geometric_stiffening=false",
            "coupler.damping_ratio=0.05",
            "simulation.t_end=0.12",
            "simulation.samples=361",
            "simulation.substeps=128",
            &format!("initial.branch=\"{}\"", branch.name()),
        ])
        .unwrap();
        let traj = simulate(&rig).unwrap();
        let (mut e_pos, mut e_vel, mut e_tau, mut tau_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for s in &traj.samples {
            let th1 = rig.drive.theta0 + rig.drive.omega * s.t;
            let (th2, th3) = freudenstein(&rig, th1, branch);
            let (w2, w3) = loop_rates(&rig, th1, th2, th3, rig.drive.omega);
            e_pos = e_pos
                .max(wrap(s.p[0] - th1).abs())
                .max(wrap(s.p[1] - th2).abs())
                .max(wrap(s.p[2] - th3).abs());
            e_vel = e_vel
                .max((s.v[1] - w2).abs() / rig.drive.omega)
                .max((s.v[2] - w3).abs() / rig.drive.omega);
            let tau = rigid_torque(&rig, th1, branch);
            tau_max = tau_max.max(tau.abs());
            if s.t >= 2e-3 {
                e_tau = e_tau.max((s.forces.drive_torque - tau).abs());
            }
        }
        println!(
            "{branch:?}, {formulation}: max angle error {e_pos:.3e} rad, max rate error {e_vel:.3e} x omega, max torque error {e_tau:.3e} N m of {tau_max:.3e} N m"
        );
        assert!(e_pos < 1e-9, "{branch:?}: angle error {e_pos:e} rad");
        assert!(e_vel < 1e-9, "{branch:?}: rate error {e_vel:e} x omega");
        assert!(
            e_tau < 1e-5 * tau_max,
            "{branch:?}: torque error {e_tau:e} N m"
        );
    }
}

use flexcrank::mechanism::four_bar::checks::energy_residual;

/// The coupler without stiffening or axial field, 3 modes (a rigid chord).
const PLAIN: [&str; 3] = [
    "coupler.geometric_stiffening=false",
    "coupler.axial=false",
    "coupler.lateral_modes=3",
];

/// Relative energy residuals of the preset with `extra` overrides, undamped, for each
/// sample count (RK4 with 2 steps per sample, two revolutions).
fn energy_residuals(extra: &[&str], gravity: f64, samples: &[usize]) -> Vec<f64> {
    let omega = preset(&[]).unwrap().drive.omega;
    samples
        .iter()
        .map(|n| {
            let mut set = vec![
                format!("gravity={gravity}"),
                "coupler.damping_ratio=0".to_string(),
                format!("simulation.samples={n}"),
                "simulation.substeps=2".to_string(),
            ];
            set.extend(extra.iter().map(|s| s.to_string()));
            let set: Vec<&str> = set.iter().map(|s| s.as_str()).collect();
            let r = energy_residual(&simulate(&preset(&set).unwrap()).unwrap(), omega);
            println!("{extra:?}, g = {gravity}, samples {n}: relative energy residual {r:.3e}");
            r
        })
        .collect()
}

/// (b) Energy: undamped, the drive's work W(t) = int tau omega dt (composite Simpson on
/// the samples) against the change of kinetic plus strain (and gravitational) energy, at
/// every other sample, over two revolutions.
///
/// The coupler without stiffening (3 modes): refining samples (hence the RK4 step, 2 per
/// sample, and Simpson's spacing) by 2 divides the residual by 16 (measured: 4.9e-6,
/// 2.8e-7, 1.8e-8, 1.1e-9 relative to max |E(t) - E(0)| for 1201..9601 samples): it is the
/// h^4 discretisation error of both, not a modelling gap. The tolerance 1e-8 at the finest
/// level is 10 x the measured value; each refinement must gain at least a factor 10.
#[test]
fn drive_work_balances_kinetic_plus_strain_energy() {
    let res = energy_residuals(&PLAIN, 0.0, &[1201, 2401, 4801, 9601]);
    assert!(res[3] < 1e-8, "finest level: residual {:e}", res[3]);
    for w in res.windows(2) {
        assert!(w[0] > 10.0 * w[1], "no h^4 convergence: {res:?}");
    }
    // with gravity (potential energy of all three links) at the finest level
    let r = energy_residuals(&PLAIN, 9.81, &[9601])[0];
    assert!(r < 1e-8, "with gravity: residual {r:e}");
}

/// The same balance for the preset's coupler model (nonlinear stiffening, axial field, 4
/// modes) over a quarter turn: the consistent model conserves energy too. Its axial field
/// (94 200 rad/s) rings from the impulsive start; RK4 dissipates that ringing unless h
/// omega is small, so the steps here are 4 and 8 times finer than the preset's. Measured
/// 5.1e-7 and 3.0e-8 (a factor 17: RK4's h^4); the bound 1e-7 leaves a factor 3.
#[test]
fn the_stiffened_coupler_balances_energy_too() {
    let span = ["simulation.t_end=0.03"];
    let res = energy_residuals(&span, 0.0, &[2401, 4801]);
    assert!(res[1] < 1e-7, "finest level: residual {:e}", res[1]);
    assert!(res[0] > 10.0 * res[1], "no h^4 convergence: {res:?}");
    let r = energy_residuals(&span, 9.81, &[4801])[0];
    assert!(r < 1e-7, "with gravity: residual {r:e}");
}

/// (c) The preset over two revolutions: no error, w_mid finite and non-trivial.
#[test]
fn preset_runs_two_revolutions() {
    let rig = preset(&[]).unwrap();
    let start = Instant::now();
    let traj = simulate(&rig).unwrap();
    let secs = start.elapsed().as_secs_f64();
    let last = traj.samples.last().unwrap();
    assert!((last.p[0] - rig.drive.theta0 - 4.0 * PI).abs() < 1e-9);
    let w = traj.w_mid();
    assert!(w.iter().all(|x| x.is_finite()));
    let w_max = max_abs(w.iter().copied());
    println!(
        "preset: {} samples in {secs:.3} s, max |w_mid| = {w_max:.3e} m, max |phi| = {:.1e}, max |G v - nu| = {:.1e}, {} rhs evaluations, {} projections",
        traj.samples.len(),
        traj.max_position_residual,
        traj.max_velocity_residual,
        traj.stats.rhs_evaluations,
        traj.stats.projections
    );
    assert!(
        w_max > 1e-4 && w_max < 0.02 * rig.coupler.length,
        "{w_max:e}"
    );
    let csv = String::from_utf8(traj.to_csv()).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,theta1,theta2,theta3,w_mid,q1,q2,q3,"));
    assert!(header.contains("lambda1,lambda2,lambda3,o2_fx"));
    assert!(header.contains("drive_torque"));
    assert_eq!(csv.lines().count(), rig.simulation.samples + 1);
}

fn rig_error(overrides: &[&str]) -> String {
    match preset(overrides) {
        Err(e) => e.to_string(),
        Ok(rig) => match simulate(&rig) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{overrides:?} simulated"),
        },
    }
}

/// Computed values in a message carry no rounding noise (0.40480000000000005): at most
/// 6 significant digits, the inputs as written.
#[test]
fn computed_values_in_messages_are_short() {
    let long = |e: &str| {
        let mut run = 0;
        e.chars().any(|c| {
            run = if c.is_ascii_digit() { run + 1 } else { 0 };
            run > 8
        })
    };
    for set in [
        &["crank.length=0.3"][..],
        &["simulation.substeps=1"],
        &["coupler.length=0.01"],
        &["ground.length=0.6"],
        &["ground.length=0.1526"],
        &["simulation.integrator=\"dopri5\"", "simulation.t_end=100"],
    ] {
        let e = rig_error(set);
        println!("{set:?}: {e}");
        assert!(!long(&e), "{set:?}: {e}");
    }
}

/// (c) Designs that cannot assemble or turn, and bad fields: errors naming the field.
#[test]
fn bad_designs_and_fields_are_named() {
    // l0 + l1 = 0.7524 > l2 + l3 = 0.6096: the crank cannot pass theta1 = pi
    let e = rig_error(&["ground.length=0.6"]);
    assert!(e.starts_with("crank.length = 0.1524: the crank cannot turn fully: crank.length + ground.length = 0.7524"), "{e}");
    // a coupler too short for the pivot gap: |l0 - l1| = 0.1016 <= |l2 - l3| = 0.2
    let e = rig_error(&["coupler.length=0.1048"]);
    assert!(e.contains("|ground.length - crank.length| = 0.1016 must be larger than |coupler.length - rocker.length| = 0.2"), "{e}");
    // nearly a change-point mechanism: within 1 deg of a toggle
    let e = rig_error(&["ground.length=0.1526"]);
    assert!(e.contains("transmission angle comes within"), "{e}");
    let e = rig_error(&["ground.length=-1"]);
    assert!(e.starts_with("ground.length = -1: must be positive"), "{e}");
    let e = rig_error(&["coupler.lateral_modes=9"]);
    assert!(
        e.starts_with("coupler.lateral_modes = 9: must be an integer in 1..=8"),
        "{e}"
    );
    let e = rig_error(&["coupler.youngs_modulus=1e30"]);
    assert!(
        e.starts_with("coupler.youngs_modulus = 1e30: must lie in"),
        "{e}"
    );
    let e = rig_error(&["rocker.mass_per_length=0"]);
    assert!(
        e.starts_with("rocker.mass_per_length = 0: must be positive"),
        "{e}"
    );
    let e = rig_error(&["coupler.axial_mass_scale=15"]);
    assert!(
        e.starts_with("coupler.axial_mass_scale = 15: must be 1 with coupler.axial = true"),
        "{e}"
    );
    let e = rig_error(&["drive.mode=\"free\""]);
    assert!(e.starts_with("drive.mode = free"), "{e}");
    let e = rig_error(&["initial.branch=\"sideways\""]);
    assert!(e.contains("initial.branch"), "{e}");
    let e = rig_error(&["rocker.colour=1"]);
    assert!(
        e.contains("rocker") && e.contains("unknown field `colour`"),
        "{e}"
    );
    let e = rig_error(&[
        "simulation.samples=401",
        "simulation.substeps=1",
        "coupler.lateral_modes=8",
    ]);
    assert!(
        e.starts_with("simulation.substeps = 1: with simulation.samples"),
        "{e}"
    );
    let e = rig_error(&["mechanism=\"slider-crank\""]);
    assert!(e.contains("mechanism"), "{e}");
}

/// `simulate` validates again: a rig changed in code after loading (here beyond the
/// coupler's and rocker's reach) is a typed error, never a panic.
#[test]
fn simulate_revalidates_a_rig_changed_in_code() {
    let mut bad = preset(&[]).unwrap();
    bad.ground.length = 0.7;
    match simulate(&bad) {
        Err(FourBarError::Rig(e)) => assert!(e.to_string().starts_with("crank.length"), "{e}"),
        other => panic!("{other:?}"),
    }
}

/// (d) Joint forces against the moment balances (with gravity): crank at constant speed,
/// tau = r_A x F_A + m1 g l1 / 2 cos th1; rocker, J3 th3'' = (B - O4) x (lambda_1,
/// lambda_2) - m3 g l3 / 2 cos th3 with th3'' from the closed form (with a rigid chord
/// the coupler's chord, hence th3(t), is kinematically fixed by the driven crank).
#[test]
fn joint_forces_balance_the_crank_and_the_rocker() {
    let mut set = vec![
        "gravity=9.81",
        "simulation.t_end=0.12",
        "simulation.samples=601",
        "simulation.substeps=16",
    ];
    set.extend(PLAIN);
    let rig = preset(&set).unwrap();
    let traj = simulate(&rig).unwrap();
    let g = rig.geometry();
    let (m3, j3) = rig.rocker_mass_inertia();
    let m1 = rig.crank.mass_per_length * g.l1;
    let (mut e_crank, mut e_rocker, mut scale) = (0.0f64, 0.0f64, 0.0f64);
    for s in &traj.samples {
        let f = &s.forces;
        let (s1, c1) = s.p[0].sin_cos();
        let (s3, c3) = s.p[2].sin_cos();
        let (ax, ay) = (g.l1 * c1, g.l1 * s1);
        let crank = ax * f.a[1] - ay * f.a[0] + m1 * rig.gravity * 0.5 * g.l1 * c1;
        e_crank = e_crank.max((f.drive_torque - crank).abs());
        let k = g
            .state(s.p[0], rig.drive.omega, 0.0, rig.initial.branch)
            .unwrap();
        let moment = g.l3 * (c3 * -f.b[1] + s3 * f.b[0]) - m3 * rig.gravity * 0.5 * g.l3 * c3;
        e_rocker = e_rocker.max((j3 * k.ddth3 - moment).abs());
        scale = scale.max(f.drive_torque.abs());
    }
    println!("moment balance: crank {e_crank:.3e} N m, rocker {e_rocker:.3e} N m, max |tau| {scale:.3e} N m");
    assert!(e_crank < 1e-9 * scale.max(1.0), "crank {e_crank:e}");
    assert!(e_rocker < 1e-6 * scale.max(1.0), "rocker {e_rocker:e}");
}

/// The crank's moment balance with the preset's coupler model (nonlinear stiffening,
/// axial field): the force at A follows from the coupler's momentum balance with its
/// first moments by quadrature, the drive torque from the multipliers; they agree.
#[test]
fn joint_forces_balance_the_crank_with_the_stiffened_coupler() {
    let rig = preset(&[
        "gravity=9.81",
        "simulation.t_end=0.12",
        "simulation.samples=1201",
    ])
    .unwrap();
    let traj = simulate(&rig).unwrap();
    let g = rig.geometry();
    let m1 = rig.crank.mass_per_length * g.l1;
    let (mut e_crank, mut scale) = (0.0f64, 0.0f64);
    for s in &traj.samples {
        let f = &s.forces;
        let (s1, c1) = s.p[0].sin_cos();
        let crank = g.l1 * (c1 * f.a[1] - s1 * f.a[0]) + m1 * rig.gravity * 0.5 * g.l1 * c1;
        e_crank = e_crank.max((f.drive_torque - crank).abs());
        scale = scale.max(f.drive_torque.abs());
    }
    println!("stiffened coupler: crank moment balance {e_crank:.3e} N m of {scale:.3e} N m");
    assert!(e_crank < 1e-9 * scale.max(1.0), "crank {e_crank:e}");
}

/// `flexcrank simulate` dispatches on `mechanism = "four-bar"`: the CSV is the
/// trajectory's, a bad field is an input error (exit 2) naming it, nothing written.
#[test]
fn simulate_command_writes_the_four_bar_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("four-bar.csv");
    let set = vec![
        "simulation.t_end=0.01".to_string(),
        "simulation.samples=101".to_string(),
    ];
    let o = flexcrank::app::simulate(&preset_path(), &set, Some(&out)).unwrap();
    let written = std::fs::read(&out).unwrap();
    assert_eq!(written, o.csv);
    let rig = preset(&["simulation.t_end=0.01", "simulation.samples=101"]).unwrap();
    assert_eq!(written, simulate(&rig).unwrap().to_csv());
    assert!(
        o.summary.starts_with("101 samples, four-bar (open branch)"),
        "{}",
        o.summary
    );
    let bad = dir.path().join("bad.csv");
    let e = flexcrank::app::simulate(&preset_path(), &["ground.length=0.6".into()], Some(&bad))
        .unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.to_string()
            .starts_with("crank.length = 0.1524: the crank cannot turn fully"),
        "{e}"
    );
    assert!(!bad.exists());
}

/// Largest |w_mid| and |drive torque| differences, sample by sample.
fn integrator_gaps(a: &[&str], b: &[&str]) -> (f64, f64, f64) {
    let rk4 = simulate(&preset(a).unwrap()).unwrap();
    let dp = simulate(&preset(b).unwrap()).unwrap();
    let dw = max_abs(
        rk4.samples
            .iter()
            .zip(&dp.samples)
            .map(|(a, b)| a.w_mid - b.w_mid),
    );
    let dtau = max_abs(
        rk4.samples
            .iter()
            .zip(&dp.samples)
            .map(|(a, b)| a.forces.drive_torque - b.forces.drive_torque),
    );
    let tau = max_abs(rk4.samples.iter().map(|s| s.forces.drive_torque));
    (dw, dtau, tau)
}

const DOPRI5: [&str; 3] = [
    "simulation.integrator=\"dopri5\"",
    "simulation.rtol=1e-10",
    "simulation.atol=1e-14",
];

/// The preset's coupler model (axial field: 94 200 rad/s): its w_mid at the preset's RK4
/// step (8 per sample) agrees with DOPRI5 to 6.9e-8 m of 3.0e-3 m (measured, half a turn),
/// but RK4 at that step damps the axial field's start-up ringing, which the drive torque
/// carries: 6.9 % of max |tau| (the rig file says so). Resolved (RK4 with 128 steps per
/// sample) the two agree to 8.3e-6 of max |tau| (measured). Over a quarter turn here.
#[test]
fn dopri5_and_rk4_agree_on_the_stiffened_coupler_when_resolved() {
    let span = ["simulation.t_end=0.03", "simulation.samples=301"];
    let mut dp: Vec<&str> = span.to_vec();
    dp.extend(DOPRI5);
    let (dw, _, _) = integrator_gaps(&span, &dp);
    println!("preset step vs dopri5: max |dw_mid| = {dw:.3e} m");
    assert!(dw < 2e-7, "{dw:e}");
    let mut fine: Vec<&str> = span.to_vec();
    fine.push("simulation.substeps=128");
    let (_, dtau, tau) = integrator_gaps(&fine, &dp);
    println!("128 steps vs dopri5: max |dtau| = {dtau:.3e} of {tau:.3e} N m");
    assert!(dtau < 4e-5 * tau, "{dtau:e}");
}

/// The two integrators agree on the coupler without stiffening (3 modes): DOPRI5 at rtol
/// 1e-10 against RK4 (8 steps per sample), w_mid and the drive torque at every sample.
/// Measured: 1.1e-9 m of 3.8e-3 m and 9.0e-5 N m of 20.6 N m, RK4's h^4 error (32 steps
/// per sample: 4.5e-12 m, 256 x less); the bounds leave a factor 4.5.
#[test]
fn dopri5_and_rk4_agree_on_the_preset() {
    let mut dp: Vec<&str> = PLAIN.to_vec();
    dp.extend(DOPRI5);
    let (dw, dtau, tau) = integrator_gaps(&PLAIN, &dp);
    println!("rk4 vs dopri5: max |dw_mid| = {dw:.3e} m, max |dtau| = {dtau:.3e} of {tau:.3e} N m");
    assert!(dw < 5e-9, "{dw:e}");
    assert!(dtau < 2e-5 * tau, "{dtau:e}");
}

/// The `mechanism` key: `"slider-crank"` is the slider crank's default (same rig as
/// without it); a four-bar rig given to a slider-crank command is refused naming the
/// key and saying which command runs it; anything else names the allowed values.
#[test]
fn the_mechanism_key_selects_and_refuses_by_name() {
    let paper = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/rigs/paper-rig.toml");
    let plain = flexcrank::rig::Rig::load(&paper, &[]).unwrap();
    let named = flexcrank::rig::Rig::load(&paper, &["mechanism=\"slider-crank\"".into()]).unwrap();
    assert_eq!(plain, named);
    // an override cannot change the file's mechanism (the fields are the file's)
    let e = flexcrank::rig::Rig::load(&paper, &["mechanism=\"four-bar\"".into()]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("--set mechanism=\"four-bar\": the mechanism is the rig file's own"),
        "{e}"
    );
    let e = flexcrank::rig::Rig::load(&preset_path(), &[]).unwrap_err();
    assert!(
        e.to_string()
            .contains("flexcrank simulate, synth and compare also run the four-bar"),
        "{e}"
    );
    let text = std::fs::read_to_string(&paper).unwrap();
    let e = flexcrank::rig::Rig::from_toml_str(&format!("mechanism = \"six-bar\"\n{text}"), &[])
        .unwrap_err();
    assert!(
        e.to_string().starts_with("mechanism = six-bar: one of"),
        "{e}"
    );
}

/// The preset's coupler of constant chord length (no stiffening, no axial field, 3 modes)
/// over half a revolution, with `extra` overrides.
fn plain(extra: &[&str]) -> FourBarRig {
    let mut set = PLAIN.to_vec();
    set.extend(["simulation.t_end=0.06", "simulation.samples=601"]);
    set.extend(extra);
    preset(&set).unwrap()
}

/// One output of a trajectory sample.
type Column = fn(&flexcrank::mechanism::four_bar::Sample) -> f64;

/// max |a - b| over max |b| of one column of two trajectories.
fn gap(
    a: &flexcrank::mechanism::four_bar::Trajectory,
    b: &flexcrank::mechanism::four_bar::Trajectory,
    col: Column,
) -> f64 {
    let scale = b.samples.iter().map(|s| col(s).abs()).fold(0.0, f64::max);
    let err = a
        .samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| (col(x) - col(y)).abs())
        .fold(0.0, f64::max);
    err / scale
}

/// (e) The reduced equations of a coupler of constant chord length are the index-1
/// model's ODE with the rigid motion in closed form: on DOPRI5 at rtol 1e-12 both give
/// the same w_mid, rocker angle, multipliers and drive torque (measured 2e-13 relative),
/// on the same RK4 steps likewise, with and without gravity, damping and the crossed
/// branch; Numerov with 4 steps per sample (the synthesis
/// experiments' model) is within 1e-6 of max |w_mid| of the converged run (measured
/// 2.9e-7; 4.6e-6 with 2 steps, 7.6e-5 with 1).
#[test]
fn reduced_equations_are_the_index_1_model() {
    let tight = [
        "simulation.integrator=dopri5",
        "simulation.rtol=1e-12",
        "simulation.atol=1e-16",
    ];
    let run = |formulation: &str, extra: &[&str]| {
        let mut set = vec![formulation];
        set.extend(extra);
        simulate(&plain(&set)).unwrap()
    };
    let columns: [(&str, Column); 5] = [
        ("w_mid", |s| s.w_mid),
        ("theta3", |s| s.p[2]),
        ("lambda1", |s| s.lambda[0]),
        ("lambda2", |s| s.lambda[1]),
        ("drive_torque", |s| s.forces.drive_torque),
    ];
    let converged = run("simulation.formulation=augmented", &tight);
    let rk4 = ["simulation.integrator=rk4", "simulation.substeps=8"];
    // the preset as it is, then with gravity, damping and the crossed branch
    let loaded = [
        "gravity=9.81",
        "coupler.damping_ratio=0.02",
        "initial.branch=crossed",
    ];
    for (case, more) in [
        ("preset", &[][..]),
        ("gravity, damping, crossed", &loaded[..]),
    ] {
        for (name, integrator) in [
            ("DOPRI5", &tight[..]),
            ("RK4, 8 steps per sample", &rk4[..]),
        ] {
            let extra: Vec<&str> = integrator.iter().chain(more).copied().collect();
            let a = run("simulation.formulation=augmented", &extra);
            let r = run("simulation.formulation=reduced", &extra);
            for (col, f) in columns {
                let g = gap(&r, &a, f);
                println!("{case}, {name}: {col} reduced vs index-1 {g:.2e} relative");
                assert!(g < 1e-9, "{case}, {name}: {col} gap {g:e}");
            }
        }
    }
    let numerov = run(
        "simulation.formulation=reduced",
        &["simulation.integrator=numerov", "simulation.substeps=4"],
    );
    let g = gap(&numerov, &converged, |s| s.w_mid);
    println!("Numerov, 4 steps per sample: w_mid {g:.2e} of max |w_mid| from the converged run");
    assert!(g < 1e-6, "Numerov gap {g:e}");
    // `auto` takes the reduced equations for such a coupler
    let auto = run(
        "simulation.formulation=auto",
        &["simulation.integrator=numerov", "simulation.substeps=4"],
    );
    assert_eq!(auto.samples, numerov.samples);
}

/// The responses a synthesis asks for (angles and w_mid) on the reduced equations skip
/// the multipliers, to the bit the columns of the whole trajectory.
#[test]
fn reduced_kinematic_responses_are_the_trajectory_columns() {
    use flexcrank::mechanism::AnyRig;
    for extra in [
        &["simulation.integrator=numerov", "simulation.substeps=4"][..],
        &[
            "simulation.integrator=rk4",
            "simulation.substeps=2",
            "coupler.damping_ratio=0.02",
        ][..],
        &[
            "coupler.geometric_stiffening=true",
            "simulation.integrator=numerov",
            "simulation.substeps=1",
        ][..],
    ] {
        let mut set = vec!["simulation.formulation=reduced"];
        set.extend(extra);
        let rig = AnyRig::from(plain(&set));
        let cols: Vec<String> = ["theta1", "theta2", "theta3", "w_mid"]
            .map(String::from)
            .to_vec();
        let fast = rig.responses(&cols).unwrap();
        let mut all = cols.clone();
        all.push("lambda1".into()); // a column the fast path does not serve
        let slow = rig.responses(&all).unwrap();
        assert_eq!(fast.len(), 4);
        for (f, s) in fast.iter().zip(&slow) {
            assert_eq!(
                f.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                s.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{extra:?}"
            );
        }
    }
}

/// The reduced equations need a coupler without axial field: an error naming the
/// field. A stiffened coupler is allowed, but `auto` keeps it on the index-1 model.
#[test]
fn reduced_needs_a_coupler_without_axial_field() {
    let base = [
        "coupler.lateral_modes=3",
        "coupler.axial=false",
        "coupler.geometric_stiffening=false",
    ];
    let with = |more: &[&str]| {
        let mut set = base.to_vec();
        set.extend(more);
        preset(&set)
    };
    let err = with(&["coupler.axial=true", "simulation.formulation=reduced"])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("simulation.formulation") && err.contains("without axial field"),
        "{err}"
    );
    for model in ["nonlinear", "rigid"] {
        let stiffening = format!("coupler.stiffening={model}");
        let stiffened = ["coupler.geometric_stiffening=true", stiffening.as_str()];
        let rig = with(&[&stiffened[..], &["simulation.formulation=reduced"]].concat()).unwrap();
        assert_eq!(rig.resolved_formulation(), Formulation::Reduced, "{model}");
        let rig = with(&[&stiffened[..], &["simulation.formulation=auto"]].concat()).unwrap();
        assert_eq!(
            rig.resolved_formulation(),
            Formulation::Augmented,
            "{model}"
        );
    }
}

/// RMS of a - b over the RMS of b, of one column of two trajectories.
fn rms_gap(
    a: &flexcrank::mechanism::four_bar::Trajectory,
    b: &flexcrank::mechanism::four_bar::Trajectory,
    col: Column,
) -> f64 {
    let (mut d, mut r) = (0.0, 0.0);
    for (x, y) in a.samples.iter().zip(&b.samples) {
        d += (col(x) - col(y)).powi(2);
        r += col(y).powi(2);
    }
    (d / r).sqrt()
}

/// (f) The reduced equations of the stiffened coupler without axial field. With the
/// consistent (`"nonlinear"`) model they are the index-1 model's equations expanded to
/// second order in the deflection about the rigid four-bar (the slider crank's reduced
/// rod equations with the rocker's circle for the slider's line): on the preset's
/// coupler (4 modes, 500 and 250 rpm, 60 ms) Numerov with one step per sample is within
/// 1e-4 RMS of the index-1 model's w_mid on the preset's RK4 steps (measured 1.6e-5 and
/// 2.0e-5; over the whole 0.24 s 2.0e-5 and 2.1e-5, the same with 2 or 4 Numerov steps
/// per sample: the gap is the expansion's), and its angles satisfy the index-1 model's
/// loop closure with the foreshortened chord. With the `"rigid"` model (stiffness of
/// the rigid-motion axial force alone) they are the index-1 model's ODE: 4 Numerov steps
/// per sample are within 1e-5 (measured 2e-6).
#[test]
fn reduced_stiffened_coupler_is_the_index_1_model() {
    let columns: [(&str, Column); 2] = [("w_mid", |s| s.w_mid), ("theta3", |s| s.p[2])];
    for omega in ["52.35987755982988", "26.17993877991494"] {
        let speed = format!("drive.omega={omega}");
        for (model, substeps, goal) in [("nonlinear", "1", 1e-4), ("rigid", "4", 1e-5)] {
            let stiffening = format!("coupler.stiffening={model}");
            let steps = format!("simulation.substeps={substeps}");
            let base = [
                "coupler.axial=false",
                "coupler.geometric_stiffening=true",
                stiffening.as_str(),
                speed.as_str(),
                "simulation.t_end=0.06",
                "simulation.samples=601",
            ];
            let index1 = simulate(&preset(&base).unwrap()).unwrap();
            let mut set = base.to_vec();
            set.extend([
                "simulation.formulation=reduced",
                "simulation.integrator=numerov",
            ]);
            set.push(&steps);
            let reduced = simulate(&preset(&set).unwrap()).unwrap();
            for (col, f) in columns {
                let g = rms_gap(&reduced, &index1, f);
                println!("{model} at omega {omega}: {col} reduced vs index-1 {g:.2e} RMS");
                assert!(g < goal, "{model} at {omega}: {col} gap {g:e}");
            }
            assert!(
                reduced.max_position_residual < 1e-12,
                "{model}: loop closure {:e}",
                reduced.max_position_residual
            );
        }
    }
}

/// The preset's coupler without axial field on the stiffened reduced equations (one
/// Numerov step per sample, 30 ms), with crank length `l1` (m).
fn stiffened_reduced(l1: &str) -> FourBarRig {
    let crank = format!("crank.length={l1}");
    preset(&[
        "coupler.axial=false",
        "simulation.formulation=reduced",
        "simulation.integrator=numerov",
        "simulation.substeps=1",
        "simulation.t_end=0.03",
        "simulation.samples=301",
        crank.as_str(),
    ])
    .unwrap()
}

/// The stiffened reduced equations of several designs in the vector lanes are, to the
/// bit, each design's alone.
#[test]
fn stiffened_designs_in_lanes_are_each_alone() {
    use flexcrank::mechanism::four_bar::reduced::{perturbed_grids, FourBarReduced};
    use flexcrank::mechanism::four_bar::simulate::body_mechanism;
    let rigs: Vec<FourBarRig> = ["0.1524", "0.1400", "0.1450"]
        .map(stiffened_reduced)
        .to_vec();
    let bodies: Vec<_> = rigs.iter().map(body_mechanism).collect();
    let models: Vec<FourBarReduced<4, 8>> = rigs
        .iter()
        .zip(&bodies)
        .map(|(r, b)| FourBarReduced::new(r, b))
        .collect();
    let (h, count) = (1e-4, 300);
    let nls: Vec<_> = models.iter().map(|m| m.nonlinear().unwrap()).collect();
    let setups: Vec<_> = models
        .iter()
        .zip(&nls)
        .map(|(m, nl)| m.perturbed_setup(nl, h, count).unwrap())
        .collect();
    let together = perturbed_grids(&setups.iter().collect::<Vec<_>>(), &nls, h, count, 1);
    assert_eq!(together.len(), 3);
    for (i, grid) in together.iter().enumerate() {
        let alone = perturbed_grids(&[&setups[i]], &[nls[i]], h, count, 1).remove(0);
        assert_eq!(grid.len(), count + 1);
        let bits = |g: &[nalgebra::SVector<f64, 4>]| {
            g.iter()
                .flat_map(|q| q.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(grid), bits(&alone), "design {i}");
        assert!(grid[count].amax() > 1e-5, "design {i} deflects");
    }
}

/// The batch simulator serves stiffened four-bars in lanes: each design's columns are
/// to the bit its own `responses` (five designs: four in lanes, one alone), and the
/// lane width is 4 with AVX2.
#[test]
fn stiffened_batch_responses_are_each_designs_own() {
    use flexcrank::mechanism::AnyRig;
    let rigs: Vec<AnyRig> = ["0.1524", "0.1400", "0.1450", "0.2000", "0.1300"]
        .map(|l1| AnyRig::from(stiffened_reduced(l1)))
        .to_vec();
    let cols: Vec<String> = ["w_mid", "theta3"].map(String::from).to_vec();
    if std::arch::is_x86_feature_detected!("avx2") {
        assert_eq!(rigs[0].lane_width(&cols), 4);
    }
    assert_eq!(rigs[0].lane_width(&["lambda1".to_string()]), 1);
    let batch = AnyRig::responses_batch(&rigs, &cols);
    assert_eq!(batch.len(), rigs.len());
    for (i, (r, b)) in rigs.iter().zip(&batch).enumerate() {
        let alone = r.responses(&cols);
        match (b, &alone) {
            (Ok(b), Ok(a)) => {
                let bits = |c: &Vec<Vec<f64>>| {
                    c.iter()
                        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(b), bits(a), "design {i}");
            }
            (Err(b), Err(a)) => assert_eq!(b, a, "design {i}"),
            _ => panic!("design {i}: batch {b:?} against alone {alone:?}"),
        }
    }
    assert!(batch.iter().all(Result::is_ok));
}

/// A run of a few steps (fewer grid points than the rates' 5-point differences need)
/// simulates on the reduced equations of both mechanisms instead of failing.
#[test]
fn a_run_of_a_few_numerov_steps_simulates() {
    for (samples, substeps) in [(2, 1), (2, 2), (2, 3), (3, 1), (5, 1)] {
        let set = [
            "simulation.formulation=reduced".to_string(),
            "simulation.integrator=numerov".to_string(),
            "simulation.t_end=1e-4".to_string(),
            format!("simulation.samples={samples}"),
            format!("simulation.substeps={substeps}"),
        ];
        let refs: Vec<&str> = set.iter().map(String::as_str).collect();
        let traj = simulate(&plain(&refs)).unwrap();
        assert_eq!(traj.samples.len(), samples);
        let rig = flexcrank::rig::Rig::load(
            &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/rigs/paper-rig.toml"),
            &set,
        )
        .unwrap();
        let traj = flexcrank::mechanism::simulate(&rig).unwrap();
        assert_eq!(
            traj.samples.len(),
            samples,
            "slider crank {samples} x {substeps}"
        );
    }
}
