//! Acceptance tests of the dynamics engine (issue 2, tests 2-4, 6, 7).
mod common;
use common::rig;
use flexcrank::mechanism::kinematics::SliderCrank;
use flexcrank::mechanism::{simulate, Simulator};

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Test 3: position-constraint residual <= 1e-10 at every sample, both presets and both
/// formulations of the paper rig. The published Simeon initial vector itself violates phi
/// by 2.03e-10 m (shared/reference/simeon-crank.md) and its reference keeps those
/// positions; the integration preserves that residual (drift <= 1e-10 from it), and with
/// `initial.position_projection = true` the residual is below 1e-10 everywhere, at the
/// price of a 2e-10 shift of the solution (mescd about 9.8 instead of 12.6).
#[test]
fn constraint_residuals_stay_below_1e_10() {
    for (name, set, absolute) in [
        ("simeon.toml", vec![], false),
        (
            "simeon.toml",
            vec!["initial.position_projection=true"],
            true,
        ),
        ("paper-rig.toml", vec![], true),
        (
            "paper-rig.toml",
            vec!["simulation.formulation=augmented"],
            true,
        ),
    ] {
        let r = rig(name, &set);
        let traj = simulate(&r).unwrap();
        let sim = Simulator::new(&r);
        let residuals: Vec<[f64; 3]> = traj
            .samples
            .iter()
            .map(|s| sim.position_residuals(s))
            .collect();
        let at0 = residuals[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let drift = residuals
            .iter()
            .flat_map(|r| r.iter().zip(&residuals[0]).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        let worst = residuals
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        eprintln!(
            "{name} {set:?}: |phi(0)| {at0:.2e}, max |phi| {worst:.2e}, max drift {drift:.2e}, max |G v - nu| {:.2e}, {:?}",
            traj.max_velocity_residual, traj.stats
        );
        assert!(drift <= 1e-10, "{name}: drift {drift:e}");
        if absolute {
            assert!(worst <= 1e-10, "{name}: {worst:e}");
        } else {
            assert!(
                (at0 - 2.03e-10).abs() < 0.01e-10,
                "published residual {at0:e}"
            );
        }
    }
}

/// Test 2: with E x 1e6 the flexible mechanism (axial field on, so the rod length enters
/// the constraints) follows the closed-form rigid slider-crank to 1e-9 relative. The
/// axial modes reach ~1e8 rad/s, so the explicit integrator is stability-limited
/// (h ~ 1.5e-8 s): the run covers 5 ms (1.5 rad of crank motion).
#[test]
fn rigid_limit_matches_closed_form_kinematics() {
    let r = rig(
        "paper-rig.toml",
        &[
            "rod.youngs_modulus=2.0e17",
            "rod.axial=true",
            "rod.geometric_stiffening=false",
            "simulation.formulation=augmented",
            "simulation.t_end=0.005",
            "simulation.samples=51",
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-10",
            "simulation.atol=1e-6",
        ],
    );
    let traj = simulate(&r).unwrap();
    let sc = SliderCrank {
        l1: r.crank.length,
        l2: r.rod.length,
    };
    let mut worst: f64 = 0.0;
    for s in &traj.samples {
        let k = sc.driven(0.0, r.drive.omega, s.t);
        worst = worst.max((s.p[1] - k.th2()).abs() / k.th2().abs().max(1e-3));
        worst = worst.max((s.p[2] - k.x).abs() / k.x.abs());
    }
    eprintln!(
        "rigid limit: worst relative deviation {worst:.2e}, {:?}",
        traj.stats
    );
    assert!(worst <= 1e-9, "worst relative deviation {worst:e}");
}

/// Test 4: free crank, no damping, no drive: total energy constant to 1e-8 relative.
#[test]
fn free_crank_conserves_energy() {
    use flexcrank::mechanism::augmented::Augmented;
    use nalgebra::SVector;
    for axial in [false, true] {
        let r = rig(
            "paper-rig.toml",
            &[
                "drive.mode=\"free\"",
                "rod.geometric_stiffening=false",
                &format!("rod.axial={axial}"),
                "simulation.formulation=augmented",
                "simulation.integrator=\"dopri5\"",
                "simulation.rtol=1e-12",
                "simulation.atol=1e-14",
                "simulation.samples=101",
            ],
        );
        let traj = simulate(&r).unwrap();
        let sim = Simulator::new(&r);
        let energy = |p: &[f64], v: &[f64]| -> f64 {
            macro_rules! e {
                ($d:literal, $s:literal) => {{
                    let m = Augmented::<$d, $s>::new(&sim.mech);
                    let (t, u) = m.energy(
                        &SVector::<f64, $d>::from_column_slice(p),
                        &SVector::<f64, $d>::from_column_slice(v),
                    );
                    t + u
                }};
            }
            match p.len() {
                5 => e!(5, 10),
                6 => e!(6, 12),
                7 => e!(7, 14),
                8 => e!(8, 16),
                n => panic!("unexpected size {n}"),
            }
        };
        let e0 = energy(&traj.samples[0].p, &traj.samples[0].v);
        let drift = traj
            .samples
            .iter()
            .map(|s| (energy(&s.p, &s.v) - e0).abs() / e0)
            .fold(0.0, f64::max);
        let last = traj.samples.last().unwrap();
        eprintln!(
            "axial={axial}: E0 {e0:.6} J, max relative drift {drift:.2e}, crank speed at end {:.3}",
            last.v[0]
        );
        assert!(drift <= 1e-8, "energy drift {drift:e}");
        // the crank really moved freely: its speed changed
        assert!((last.v[0] - 300.0).abs() > 1e-3);
    }
}

/// Test 6: fixed-step RK4 shows order 4 on the paper rig.
#[test]
fn rk4_has_order_four_on_paper_rig() {
    let reference = Simulator::new(&rig(
        "paper-rig.toml",
        &[
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-13",
            "simulation.atol=1e-16",
        ],
    ))
    .response()
    .unwrap()
    .w_mid;
    let err = |sub: usize| {
        let w = Simulator::new(&rig(
            "paper-rig.toml",
            &[
                "simulation.integrator=\"rk4\"",
                &format!("simulation.substeps={sub}"),
            ],
        ))
        .response()
        .unwrap()
        .w_mid;
        max_abs_diff(&w, &reference)
    };
    let (e1, e2, e3) = (err(4), err(8), err(16));
    eprintln!(
        "rk4 errors {e1:.3e} {e2:.3e} {e3:.3e}, ratios {:.2} {:.2}",
        e1 / e2,
        e2 / e3
    );
    for ratio in [e1 / e2, e2 / e3] {
        assert!((13.0..19.0).contains(&ratio), "error ratio {ratio}");
    }
}

/// Test 7: augmented and reduced formulations agree on the paper rig. For the linear and
/// the rigid-stiffening models both integrate the same equations (1e-10 m). For
/// `rod.stiffening = "nonlinear"` the augmented formulation takes the inextensible
/// kinematics exactly and the reduced one to second order (`mechanism::nonlinear`): at
/// 300 rad/s they differ by 1.3e-7 m at most (2.7e-5 of the largest deflection, 2.2e-5
/// relative RMS), at 150 rad/s by 1.7e-10 m (the gap falls with the fourth power of the
/// amplitude); the slider-pin force differs by 6.7e-4 N at 300 rad/s.
#[test]
fn augmented_and_reduced_agree() {
    for (model, omega, bound, lambda_bound) in [
        ("linear", 300.0, 1e-10, 1e-3),
        ("rigid", 300.0, 1e-10, 1e-3),
        ("nonlinear", 300.0, 4e-7, 2e-3),
        ("nonlinear", 150.0, 1e-9, 1e-3),
    ] {
        let set = |f: &str| {
            vec![
                format!("drive.omega={omega}"),
                format!("rod.geometric_stiffening={}", model != "linear"),
                format!(
                    "rod.stiffening=\"{}\"",
                    if model == "nonlinear" {
                        "nonlinear"
                    } else {
                        "rigid"
                    }
                ),
                format!("simulation.formulation=\"{f}\""),
                "simulation.integrator=\"dopri5\"".to_string(),
                "simulation.rtol=1e-12".to_string(),
                "simulation.atol=1e-15".to_string(),
            ]
        };
        let run = |f: &str| {
            let s = set(f);
            let s: Vec<&str> = s.iter().map(String::as_str).collect();
            simulate(&rig("paper-rig.toml", &s)).unwrap()
        };
        let (a, r) = (run("augmented"), run("reduced"));
        let d = max_abs_diff(&a.w_mid(), &r.w_mid());
        let diff: Vec<f64> = a
            .w_mid()
            .iter()
            .zip(r.w_mid())
            .map(|(x, y)| x - y)
            .collect();
        // the multipliers agree too (reduced reconstructs them from the augmented solve)
        let l = a
            .samples
            .iter()
            .zip(&r.samples)
            .map(|(x, y)| (x.lambda[1] - y.lambda[1]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{model} at {omega} rad/s: max |w_aug - w_red| = {d:.2e} m, relative RMS {:.2e} \
             (rms w {:.2e}), max |lambda2 diff| {l:.2e} N, residuals {:.1e} {:.1e}",
            rms(&diff) / rms(&r.w_mid()),
            rms(&r.w_mid()),
            r.max_position_residual,
            r.max_velocity_residual
        );
        assert!(d <= bound, "{model}: difference {d:e}");
        assert!(l < lambda_bound, "{model}: lambda2 difference {l}");
        // the reduced model's reconstructed rigid coordinates close the loop
        assert!(r.max_position_residual < 1e-12 && r.max_velocity_residual < 1e-9);
    }
}

/// The paper-rig preset (nonlinear model, 3 modes, fitted IMEX Numerov with h = 1e-4 s,
/// the GA's configuration) is within 1e-8 m of a converged run, and so is RK4 with 4 steps
/// per sample (RK4 at the preset's step: 7.4e-7 m). The elastic rates (Numerov: 4th-order
/// differences of its grid) are within 1e-3 m/s, below 3e-4 of their ~3 m/s amplitude.
#[test]
fn paper_rig_preset_is_within_1e_8_of_converged() {
    let converged = simulate(&rig(
        "paper-rig.toml",
        &[
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-13",
            "simulation.atol=1e-16",
        ],
    ))
    .unwrap();
    for (integrator, substeps) in [("numerov", None), ("rk4", Some(4))] {
        let mut set = vec![format!("simulation.integrator=\"{integrator}\"")];
        set.extend(substeps.map(|n| format!("simulation.substeps={n}")));
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        check_against_converged(&rig("paper-rig.toml", &set), &converged, integrator);
    }
}

/// A fixed-step run of `r` is within 1e-8 m (w_mid) and 1e-3 m/s (elastic rates) of
/// `converged`, and `run()` and `response()` give the same w_mid.
fn check_against_converged(
    r: &flexcrank::rig::Rig,
    converged: &flexcrank::mechanism::Trajectory,
    label: &str,
) -> flexcrank::mechanism::Trajectory {
    let fast = Simulator::new(r).response().unwrap().w_mid;
    let err = max_abs_diff(&fast, &converged.w_mid());
    let traj = simulate(r).unwrap();
    let rate_err = traj
        .samples
        .iter()
        .zip(&converged.samples)
        .flat_map(|(a, b)| a.v[3..].iter().zip(&b.v[3..]).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    eprintln!("{label}: max |w - w_converged| = {err:.2e} m, max |dq - dq_converged| = {rate_err:.2e} m/s");
    assert!(err <= 1e-8, "{label}: {err:e}");
    assert!(rate_err <= 1e-3, "{label}: {rate_err:e}");
    assert_eq!(traj.w_mid(), fast, "{label}: run and response differ");
    traj
}

/// The nonlinear model's fast path (`integrator = "numerov"`: fitted IMEX Numerov with
/// the second-order terms explicit, `integrate::numerov::integrate_perturbed`) at one
/// step per sample (h = 1e-4 s) is within 1e-8 m of a converged run of the same model
/// for 2, 3 and 4 modes at 300 rad/s (measured 1.5e-9, 1.8e-9, 1.7e-9 m); its rates
/// (finite differences of the grid) are within 1e-3 m/s of the converged ones (measured
/// 1.1e-4 .. 5.6e-4 m/s, the largest in the high modes; amplitude ~3 m/s
/// amplitude), and `run()` and `response()` give the same w_mid.
#[test]
fn nonlinear_fast_path_is_within_1e_8_of_converged() {
    for modes in [2, 3, 4] {
        let base = [
            "rod.stiffening=\"nonlinear\"".to_string(),
            format!("rod.lateral_modes={modes}"),
        ];
        let with = |extra: &[&str]| {
            let mut s: Vec<&str> = base.iter().map(String::as_str).collect();
            s.extend_from_slice(extra);
            rig("paper-rig.toml", &s)
        };
        let converged = simulate(&with(&[
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-13",
            "simulation.atol=1e-16",
        ]))
        .unwrap();
        let r = with(&["simulation.integrator=\"numerov\"", "simulation.substeps=1"]);
        let label = format!("nonlinear, {modes} modes, h = 1e-4 s");
        let traj = check_against_converged(&r, &converged, &label);
        assert!(traj.max_position_residual < 1e-12);
    }
}

/// The fast path against the exact augmented nonlinear formulation (DOPRI5, rtol 1e-12),
/// with the bounds of [`augmented_and_reduced_agree`] for the converged reduced model:
/// the integration error of the fast path (1e-9 m at 300 rad/s) is small beside the
/// second-order expansion's 1.3e-7 m there (measured 1.31e-7 m), and keeps the 1e-9 m at
/// 150 rad/s (2.1e-10 m).
#[test]
fn nonlinear_fast_path_agrees_with_exact_augmented() {
    for (omega, bound) in [(300.0, 4e-7), (150.0, 1e-9)] {
        let run = |extra: &[&str]| {
            let mut s = vec![
                format!("drive.omega={omega}"),
                "rod.stiffening=\"nonlinear\"".to_string(),
            ];
            s.extend(extra.iter().map(|x| x.to_string()));
            let s: Vec<&str> = s.iter().map(String::as_str).collect();
            simulate(&rig("paper-rig.toml", &s)).unwrap()
        };
        let exact = run(&[
            "simulation.formulation=\"augmented\"",
            "simulation.integrator=\"dopri5\"",
            "simulation.rtol=1e-12",
            "simulation.atol=1e-15",
        ]);
        let fast = run(&["simulation.integrator=\"numerov\"", "simulation.substeps=1"]);
        let d = max_abs_diff(&exact.w_mid(), &fast.w_mid());
        eprintln!("nonlinear fast path vs exact augmented at {omega} rad/s: {d:.2e} m");
        assert!(d <= bound, "{omega} rad/s: {d:e}");
    }
}

/// `rod.stiffening` parses, defaults to "rigid" and refuses the axial field.
#[test]
fn stiffening_field_is_validated() {
    use flexcrank::rig::{Rig, Stiffening};
    // simeon.toml does not set the field
    assert_eq!(rig("simeon.toml", &[]).rod.stiffening, Stiffening::Rigid);
    assert_eq!(
        rig("paper-rig.toml", &["rod.stiffening=\"nonlinear\""])
            .rod
            .stiffening,
        Stiffening::Nonlinear
    );
    let load = |set: &[&str]| {
        let o: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Rig::load(&common::rig_path("paper-rig.toml"), &o)
    };
    let err = load(&["rod.stiffening=\"bent\""]).unwrap_err().to_string();
    assert!(err.contains("rod.stiffening"), "{err}");
    let err = load(&["rod.stiffening=\"nonlinear\"", "rod.axial=true"])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("rod.stiffening") && err.contains("rod.axial"),
        "{err}"
    );
    // without geometric stiffening the field has no effect, so it is accepted
    assert!(load(&[
        "rod.stiffening=\"nonlinear\"",
        "rod.axial=true",
        "rod.geometric_stiffening=false"
    ])
    .is_ok());
}
