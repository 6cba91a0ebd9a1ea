//! Issue 12, first-look studies (run by hand, they print markdown tables):
//! `cargo test --release --test identify_studies -- --ignored --nocapture`.
//! The numbers go to the notes; the report layer turns them into REPORT.md later.
mod common;
use flexcrank::identify::lsq::{levenberg_marquardt, LmOptions};
use flexcrank::identify::{uncertainty, Design, Identification, NoiseSpec, Target};
use flexcrank::problem::Bound;

fn paper_designs() -> Vec<Design> {
    Design::paper_lengths(
        [Bound::new(0.045, 0.055), Bound::new(0.345, 0.355)],
        [0.050, 0.350],
    )
}

fn fmt_ci(p: &flexcrank::identify::ParameterEstimate) -> (String, bool) {
    match (p.ci95, p.reference) {
        (Some([lo, hi]), Some(r)) => (
            format!("[{:.4}, {:.4}]", lo * 1e3, hi * 1e3),
            lo <= r && r <= hi,
        ),
        _ => ("-".into(), false),
    }
}

/// (l1, l2) from the ANCF peer curves (golden/peer, paper rig at each speed) with each
/// stiffening model and mode count.
#[test]
#[ignore]
fn model_form_error_from_the_peer_curves() {
    println!("| omega | model | modes | l1 (mm) | l2 (mm) | bias l1, l2 (mm) | cost (m) | rel. cost | se l1, l2 (mm) | ci95 l1 | ci95 l2 | covers | iters |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for omega in [50, 100, 150, 200, 250, 300] {
        for (model, modes) in [
            ("rigid", 2),
            ("rigid", 4),
            ("nonlinear", 2),
            ("nonlinear", 4),
        ] {
            let rig = common::rig(
                "paper-rig.toml",
                &[
                    &format!("drive.omega={omega}"),
                    &format!("rod.stiffening=\"{model}\""),
                    &format!("rod.lateral_modes={modes}"),
                ],
            );
            let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join(format!("golden/peer/w_mid_omega{omega}.csv"));
            let times = flexcrank::mechanism::Simulator::new(&rig).times;
            let target = Target::from_csv(&path, "t", &["w_mid".into()], &times).unwrap();
            let rms_peer = flexcrank::identify::target::rms(&target.values[0]);
            let p = Identification::new(&rig, paper_designs(), target, None).unwrap();
            let fit = levenberg_marquardt(&p, &[0.0485, 0.3519], &LmOptions::default()).unwrap();
            let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
            let (c1, k1) = fmt_ci(&u.parameters[0]);
            let (c2, k2) = fmt_ci(&u.parameters[1]);
            let se = |k: usize| u.parameters[k].std_error.unwrap_or(f64::NAN) * 1e3;
            println!(
                "| {omega} | {model} | {modes} | {:.4} | {:.4} | {:+.4}, {:+.4} | {:.3e} | {:.3} % | {:.2e}, {:.2e} | {c1} | {c2} | {} | {} |",
                fit.x[0] * 1e3,
                fit.x[1] * 1e3,
                (fit.x[0] - 0.050) * 1e3,
                (fit.x[1] - 0.350) * 1e3,
                fit.cost,
                100.0 * fit.cost / rms_peer,
                se(0),
                se(1),
                match (k1, k2) { (true, true) => "both", (true, false) => "l1", (false, true) => "l2", _ => "neither" },
                fit.iterations,
            );
        }
    }
}

/// The paper problem (reference 50, 350 mm, paper rig) with noise at 40, 30, 20, 10 dB,
/// 100 seeds each, least squares from (48.5, 351.9) mm (the paper's sec. IV result).
#[test]
#[ignore]
fn noise_study_first_look() {
    let rig = common::rig("paper-rig.toml", &[]);
    let clean =
        Identification::simulated(&rig, paper_designs(), &[0.050, 0.350], &["w_mid".into()])
            .unwrap();
    println!("| SNR (dB) | sigma (m) | bias l1, l2 (um) | sd l1, l2 (um) | mean se l1, l2 (um) | within 1 mm | coverage l1, l2 | both | mean corr | mean cond | unconverged |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let seeds = 100u64;
    for snr in [40.0, 30.0, 20.0, 10.0] {
        let (mut e1, mut e2, mut s1, mut s2) = (vec![], vec![], vec![], vec![]);
        let (mut cover, mut both, mut within, mut unconv) = ([0, 0], 0, 0, 0);
        let (mut corr, mut cond, mut sigma) = (0.0, 0.0, 0.0);
        for seed in 0..seeds {
            let mut target = clean.target().clone();
            target.add_noise(&NoiseSpec {
                sigma_m: None,
                snr_db: Some(snr),
                seed,
            });
            sigma = target.noise_sigma[0];
            let p = Identification::new(&rig, paper_designs(), target, None).unwrap();
            let fit = levenberg_marquardt(&p, &[0.0485, 0.3519], &LmOptions::default()).unwrap();
            unconv += usize::from(!fit.converged);
            let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
            let (_, k1) = fmt_ci(&u.parameters[0]);
            let (_, k2) = fmt_ci(&u.parameters[1]);
            cover[0] += usize::from(k1);
            cover[1] += usize::from(k2);
            both += usize::from(k1 && k2);
            within +=
                usize::from((fit.x[0] - 0.050).abs() <= 1e-3 && (fit.x[1] - 0.350).abs() <= 1e-3);
            e1.push(fit.x[0] - 0.050);
            e2.push(fit.x[1] - 0.350);
            s1.push(u.parameters[0].std_error.unwrap());
            s2.push(u.parameters[1].std_error.unwrap());
            corr += u.correlation[0][1] / seeds as f64;
            cond += u.condition_number.unwrap() / seeds as f64;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let sd = |v: &[f64]| {
            let m = mean(v);
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
        };
        println!(
            "| {snr} | {sigma:.3e} | {:+.2}, {:+.2} | {:.2}, {:.2} | {:.2}, {:.2} | {within}/{seeds} | {}/{seeds}, {}/{seeds} | {both}/{seeds} | {corr:.3} | {cond:.2} | {unconv} |",
            mean(&e1) * 1e6, mean(&e2) * 1e6, sd(&e1) * 1e6, sd(&e2) * 1e6,
            mean(&s1) * 1e6, mean(&s2) * 1e6, cover[0], cover[1],
        );
    }
}

/// (l1, l2, E) and (l1, l2, slider.mass_ratio): noise-free and 30 dB, condition and correlations.
#[test]
#[ignore]
fn three_parameters_first_look() {
    let rig = common::rig("paper-rig.toml", &[]);
    for (key, bound, reference, start) in [
        ("rod.youngs_modulus", [1.6e11, 2.4e11], 2.0e11, 1.8e11),
        ("slider.mass_ratio", [0.3, 0.7], 0.5, 0.45),
    ] {
        let mut designs = paper_designs();
        designs.push(Design {
            key: key.into(),
            bound: Bound::new(bound[0], bound[1]),
            reference: Some(reference),
            display_unit: None,
            display_scale: 1.0,
        });
        let truth = [0.050, 0.350, reference];
        let clean =
            Identification::simulated(&rig, designs.clone(), &truth, &["w_mid".into()]).unwrap();
        for snr in [None, Some(30.0)] {
            let mut target = clean.target().clone();
            if let Some(db) = snr {
                target.add_noise(&NoiseSpec {
                    sigma_m: None,
                    snr_db: Some(db),
                    seed: 1,
                });
            }
            let p = Identification::new(&rig, designs.clone(), target, None).unwrap();
            let fit =
                levenberg_marquardt(&p, &[0.0485, 0.3519, start], &LmOptions::default()).unwrap();
            let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
            println!(
                "{key}, snr {snr:?}: x = {:?}, cost {:.3e}, iters {}, cond {:.3e}",
                fit.x,
                fit.cost,
                fit.iterations,
                u.condition_number.unwrap_or(f64::NAN)
            );
            for q in &u.parameters {
                println!(
                    "   {}: value {:.6e} se {:?} ci95 {:?} ref {:?}",
                    q.key, q.value, q.std_error, q.ci95, q.reference
                );
            }
            println!("   correlation {:?}", u.correlation);
        }
    }
}

/// Peer fits: independence of the start point and of the integrator, and the residuals'
/// lag-1 autocorrelation (why the white-noise intervals are too narrow).
#[test]
#[ignore]
fn peer_fit_checks() {
    println!("| omega | model | modes | integrator | start (mm) | l1 (mm) | l2 (mm) | cost (m) | lag-1 autocorr | n_eff | se x sqrt(n/n_eff) l1, l2 (mm) | covers (inflated) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for omega in [50, 150, 300] {
        for (model, modes) in [("rigid", 2), ("nonlinear", 2), ("nonlinear", 4)] {
            for integrator in ["numerov", "dopri5"] {
                let starts: &[[f64; 2]] = if integrator == "numerov" {
                    &[[0.0485, 0.3519], [0.046, 0.354], [0.054, 0.346]]
                } else {
                    &[[0.0485, 0.3519]]
                };
                for start in starts {
                    let rig = common::rig(
                        "paper-rig.toml",
                        &[
                            &format!("drive.omega={omega}"),
                            &format!("rod.stiffening=\"{model}\""),
                            &format!("rod.lateral_modes={modes}"),
                            &format!("simulation.integrator=\"{integrator}\""),
                            "simulation.rtol=1e-10",
                            "simulation.atol=1e-14",
                        ],
                    );
                    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                        .join(format!("golden/peer/w_mid_omega{omega}.csv"));
                    let times = flexcrank::mechanism::Simulator::new(&rig).times;
                    let target = Target::from_csv(&path, "t", &["w_mid".into()], &times).unwrap();
                    let p = Identification::new(&rig, paper_designs(), target, None).unwrap();
                    let fit = levenberg_marquardt(&p, start, &LmOptions::default()).unwrap();
                    let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
                    let r = p.residuals(&fit.x).unwrap();
                    let n = r.len() as f64;
                    let mean = r.iter().sum::<f64>() / n;
                    let var = r.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
                    let rho = r
                        .windows(2)
                        .map(|w| (w[0] - mean) * (w[1] - mean))
                        .sum::<f64>()
                        / var;
                    let n_eff = n * (1.0 - rho) / (1.0 + rho);
                    let inflate = (n / n_eff).sqrt();
                    let se: Vec<f64> = u
                        .parameters
                        .iter()
                        .map(|q| q.std_error.unwrap() * inflate)
                        .collect();
                    let cov: Vec<bool> = u
                        .parameters
                        .iter()
                        .zip(&se)
                        .map(|(q, s)| {
                            let t = u.t_quantile;
                            (q.value - q.reference.unwrap()).abs() <= t * s
                        })
                        .collect();
                    println!(
                        "| {omega} | {model} | {modes} | {integrator} | {:.1}, {:.1} | {:.4} | {:.4} | {:.3e} | {rho:.5} | {n_eff:.2} | {:.3}, {:.3} | {:?} |",
                        start[0] * 1e3, start[1] * 1e3, fit.x[0] * 1e3, fit.x[1] * 1e3, fit.cost, se[0] * 1e3, se[1] * 1e3, cov,
                    );
                }
            }
        }
    }
}

/// Three parameters at 30 dB, 100 seeds: spread, standard errors and coverage per parameter.
#[test]
#[ignore]
fn three_parameters_100_seeds_at_30_db() {
    let rig = common::rig("paper-rig.toml", &[]);
    println!("| problem | parameter | bias | sd | mean se | coverage | unconverged |");
    println!("|---|---|---|---|---|---|---|");
    for (key, bound, reference, start) in [
        ("rod.youngs_modulus", [1.6e11, 2.4e11], 2.0e11, 1.8e11),
        ("slider.mass_ratio", [0.3, 0.7], 0.5, 0.45),
    ] {
        let mut designs = paper_designs();
        designs.push(Design {
            key: key.into(),
            bound: Bound::new(bound[0], bound[1]),
            reference: Some(reference),
            display_unit: None,
            display_scale: 1.0,
        });
        let truth = [0.050, 0.350, reference];
        let clean =
            Identification::simulated(&rig, designs.clone(), &truth, &["w_mid".into()]).unwrap();
        let seeds = 100u64;
        let (mut err, mut se, mut cover, mut unconv) =
            (vec![vec![]; 3], vec![vec![]; 3], [0; 3], 0);
        for seed in 0..seeds {
            let mut target = clean.target().clone();
            target.add_noise(&NoiseSpec {
                sigma_m: None,
                snr_db: Some(30.0),
                seed,
            });
            let p = Identification::new(&rig, designs.clone(), target, None).unwrap();
            let fit =
                levenberg_marquardt(&p, &[0.0485, 0.3519, start], &LmOptions::default()).unwrap();
            if !fit.converged {
                println!("unconverged: seed {seed}, {fit:?}");
            }
            unconv += usize::from(!fit.converged);
            let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
            for (k, q) in u.parameters.iter().enumerate() {
                err[k].push(q.value - truth[k]);
                se[k].push(q.std_error.unwrap());
                let [lo, hi] = q.ci95.unwrap();
                cover[k] += usize::from(lo <= truth[k] && truth[k] <= hi);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let sd = |v: &[f64]| {
            let m = mean(v);
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
        };
        for k in 0..3 {
            println!(
                "| l1, l2, {key} | {} | {:.3e} | {:.3e} | {:.3e} | {}/{seeds} | {unconv} |",
                designs[k].key,
                mean(&err[k]),
                sd(&err[k]),
                mean(&se[k]),
                cover[k]
            );
        }
    }
}

/// Cost of one evaluation: the identification problem against the bare simulation.
#[test]
#[ignore]
fn evaluation_overhead() {
    use flexcrank::problem::{rms_error, Problem};
    let rig = common::rig("paper-rig.toml", &[]);
    let target = {
        let mut r = rig.clone();
        r.crank.length = 0.05;
        r.rod.length = 0.35;
        flexcrank::mechanism::Simulator::new(&r)
            .response()
            .unwrap()
            .w_mid
    };
    let old_cost = |x: &[f64; 2]| {
        let mut r = rig.clone();
        r.crank.length = x[0];
        r.rod.length = x[1];
        rms_error(
            &flexcrank::mechanism::Simulator::new(&r)
                .response()
                .unwrap()
                .w_mid,
            &target,
        )
    };
    let new = Identification::simulated(&rig, paper_designs(), &[0.050, 0.350], &["w_mid".into()])
        .unwrap();
    let xs: Vec<[f64; 2]> = (0..400)
        .map(|i| [0.046 + 1e-5 * i as f64, 0.346 + 2e-5 * i as f64])
        .collect();
    for round in 0..2 {
        let t0 = std::time::Instant::now();
        let a: f64 = xs.iter().map(old_cost).sum();
        let t1 = t0.elapsed();
        let t0 = std::time::Instant::now();
        let b: f64 = xs.iter().map(|x| new.cost(x).unwrap()).sum();
        let t2 = t0.elapsed();
        let t0 = std::time::Instant::now();
        for x in &xs {
            std::hint::black_box(new.rig_for(x).unwrap());
        }
        let t3 = t0.elapsed();
        assert_eq!(a.to_bits(), b.to_bits());
        println!("round {round}: bare simulation {:.1} us/eval, Identification {:.1} us/eval, of which rig_for {:.1} us",
            t1.as_secs_f64() / 400.0 * 1e6, t2.as_secs_f64() / 400.0 * 1e6, t3.as_secs_f64() / 400.0 * 1e6);
    }
}

/// Wall time of the report's identification study and of its figures' data (issue 12
/// items 4 and 5c), with the valley numbers.
#[test]
#[ignore]
fn report_study_time_and_valleys() {
    use flexcrank::experiment::model::identification_figures as figures;
    use flexcrank::experiment::studies::identification_report as report;
    let rig =
        flexcrank::rig::Rig::load(std::path::Path::new("experiments/rigs/paper-rig.toml"), &[])
            .unwrap();
    let t = std::time::Instant::now();
    let p = figures::profile_study(&rig, &common::study_lengths(), &Default::default()).unwrap();
    println!(
        "profile study {:.3} s, x {:?}, cost {:e}",
        t.elapsed().as_secs_f64(),
        p.x,
        p.cost
    );
    let loaded = flexcrank::experiment::file::study_file::LoadedStudy::load(std::path::Path::new(
        "experiments/studies/identification.toml",
    ))
    .unwrap();
    let s = report::study(&rig, &loaded.study, &loaded.peer_dir()).unwrap();
    println!("whole study {:.3} s", t.elapsed().as_secs_f64());
    for v in &s.valleys {
        println!(
            "{}: threshold {:e} span {:?}",
            v.design.key, v.threshold, v.span
        );
        for f in &v.floor {
            println!(
                "  l2 {:.4} mm l1 {:.6} mm p3 {:e} cost {:e}",
                f[0] * 1e3,
                f[1] * 1e3,
                f[2],
                f[3]
            );
        }
    }
    for x in &s.sentences {
        println!("{x}");
    }
    let t = std::time::Instant::now();
    for v in &s.valleys {
        figures::valley_map(
            &rig,
            &common::study_lengths(),
            v.design.clone(),
            &Default::default(),
        )
        .unwrap();
    }
    println!("valley maps alone {:.3} s", t.elapsed().as_secs_f64());
    let dir = std::path::Path::new("/tmp/ident-figs");
    std::fs::create_dir_all(dir).unwrap();
    let t = std::time::Instant::now();
    let files = flexcrank::report::figures::write_figures(dir, &report::figures(&s)).unwrap();
    println!("drawing the figures {:.3} s", t.elapsed().as_secs_f64());
    for f in files {
        println!("{}: {}", f.name, f.caption);
    }
}
