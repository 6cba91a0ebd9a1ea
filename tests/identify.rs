//! Issue 12: identification as a user runs it (design variables as data, targets,
//! least squares, uncertainty). The paper problem (l1, l2) is the special case, bit for bit.
mod common;
#[allow(unused_imports)]
use flexcrank::identify::lsq;
use flexcrank::identify::lsq::{levenberg_marquardt, LmOptions};
use flexcrank::identify::{uncertainty, Design, Identification, Target};
use flexcrank::problem::{Bound, Problem};

fn paper_bounds() -> [Bound; 2] {
    [Bound::new(0.045, 0.055), Bound::new(0.345, 0.355)]
}

fn w_mid() -> Vec<String> {
    vec!["w_mid".to_string()]
}

/// The paper problem is eq. 7 on the rig's own simulations, bit for bit: the target is
/// the reference rig's w_mid, each cost the RMS of the difference of two simulations.
#[test]
fn paper_problem_is_eq7_on_the_simulations_bit_for_bit() {
    use flexcrank::mechanism::Simulator;
    use flexcrank::problem::rms_error;
    let rig = common::rig("paper-rig.toml", &[]);
    let reference = [0.050, 0.350];
    let designs = Design::paper_lengths(paper_bounds(), reference);
    let p = Identification::simulated(&rig, designs, &reference, &w_mid()).unwrap();
    let direct = |x: &[f64; 2]| {
        let mut r = rig.clone();
        r.crank.length = x[0];
        r.rod.length = x[1];
        Simulator::new(&r).response().unwrap().w_mid
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let target = direct(&reference);
    assert_eq!(bits(&target), bits(&p.target().values[0]));
    assert_eq!(Simulator::new(&rig).times, p.times());
    for x in [
        [0.050, 0.350],
        [0.0458, 0.3544],
        [0.0541, 0.3456],
        [0.0485, 0.3519],
    ] {
        assert_eq!(bits(&direct(&x)), bits(&p.response(&x).unwrap()[0]));
        assert_eq!(
            rms_error(&direct(&x), &target).to_bits(),
            p.cost(&x).unwrap().to_bits(),
            "cost at {x:?}"
        );
    }
    // An infeasible design (l1 >= l2) is refused.
    assert!(p.cost(&[0.36, 0.35]).is_err());
}

fn relative_errors(x: &[f64], truth: &[f64]) -> Vec<f64> {
    x.iter()
        .zip(truth)
        .map(|(a, b)| ((a - b) / b).abs())
        .collect()
}

#[test]
fn least_squares_recovers_two_lengths() {
    let rig = common::rig("paper-rig.toml", &[]);
    let truth = [0.050, 0.350];
    let p = Identification::simulated(
        &rig,
        Design::paper_lengths(paper_bounds(), truth),
        &truth,
        &w_mid(),
    )
    .unwrap();
    for start in [[0.0458, 0.3544], [0.0541, 0.3456]] {
        let fit = levenberg_marquardt(&p, &start, &LmOptions::default()).unwrap();
        let rel = relative_errors(&fit.x, &truth);
        assert!(
            rel.iter().all(|e| *e < 1e-6),
            "from {start:?}: {fit:?}, {rel:?}"
        );
    }
}

fn three_designs(third: &str, bound: [f64; 2], reference: f64) -> Vec<Design> {
    let mut d = Design::paper_lengths(paper_bounds(), [0.050, 0.350]);
    d.push(Design {
        key: third.into(),
        bound: Bound::new(bound[0], bound[1]),
        reference: Some(reference),
        display_unit: None,
        display_scale: 1.0,
    });
    d
}

#[test]
fn least_squares_recovers_three_parameters() {
    let rig = common::rig("paper-rig.toml", &[]);
    let truth = [0.050, 0.350, 2.0e11];
    let designs = three_designs("rod.youngs_modulus", [1.6e11, 2.4e11], 2.0e11);
    let p = Identification::simulated(&rig, designs, &truth, &w_mid()).unwrap();
    // A start inside the basin of the truth: 1 % off in l1, 0.14 % in l2, 5 % in E. From
    // (48.5 mm, 351.9 mm, 1.8e11 Pa) the rigid-stiffening model (the preset before issue 10)
    // converges, the nonlinear preset stops at a local minimum on the l1 and l2 bounds
    // (cost 1.37e-3 m; measured; the cost is multimodal in the response's phase).
    let fit = levenberg_marquardt(&p, &[0.0495, 0.3505, 1.9e11], &LmOptions::default()).unwrap();
    let rel = relative_errors(&fit.x, &truth);
    assert!(rel.iter().all(|e| *e < 1e-6), "{fit:?}, {rel:?}");
}

/// y = a + b t_i on 15 points with seeded Gaussian noise: linear in the parameters.
struct Line {
    t: Vec<f64>,
    y: Vec<f64>,
    bounds: [Bound; 2],
}

impl Problem for Line {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> Result<f64, flexcrank::problem::CostError> {
        let r = lsq::LeastSquares::residuals(self, x)?;
        Ok(flexcrank::identify::problem::rms_of(&r))
    }
}

impl lsq::LeastSquares for Line {
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, flexcrank::problem::CostError> {
        Ok(self
            .t
            .iter()
            .zip(&self.y)
            .map(|(t, y)| x[0] + x[1] * t - y)
            .collect())
    }
}

#[test]
fn intervals_cover_the_truth_near_95_percent_on_a_linear_problem() {
    use flexcrank::identify::NoiseSpec;
    let truth = [1.0, 2.0];
    let t: Vec<f64> = (0..15).map(|i| i as f64 / 14.0).collect();
    let clean: Vec<f64> = t.iter().map(|t| truth[0] + truth[1] * t).collect();
    let designs: Vec<Design> = ["a", "b"]
        .iter()
        .zip(truth)
        .map(|(k, r)| Design {
            key: k.to_string(),
            bound: Bound::new(-10.0, 10.0),
            reference: Some(r),
            display_unit: None,
            display_scale: 1.0,
        })
        .collect();
    let mut covered = [0usize; 2];
    let seeds = 400;
    for seed in 0..seeds {
        let mut target = Target {
            columns: w_mid(),
            values: vec![clean.clone()],
            noise_sigma: vec![0.0],
        };
        target.add_noise(&NoiseSpec {
            sigma_m: Some(0.3),
            snr_db: None,
            seed,
        });
        let line = Line {
            t: t.clone(),
            y: target.values[0].clone(),
            bounds: [Bound::new(-10.0, 10.0); 2],
        };
        let fit = levenberg_marquardt(&line, &[0.0, 0.0], &LmOptions::default()).unwrap();
        let u = uncertainty::at_optimum(&line, &designs, &fit.x).unwrap();
        assert_eq!(u.dof, 13);
        for (k, p) in u.parameters.iter().enumerate() {
            let [lo, hi] = p.ci95.unwrap();
            covered[k] += usize::from(lo <= truth[k] && truth[k] <= hi);
        }
    }
    for (k, c) in covered.iter().enumerate() {
        let rate = *c as f64 / seeds as f64;
        assert!(
            (0.90..=0.99).contains(&rate),
            "parameter {k}: coverage {rate}"
        );
    }
}

#[test]
fn noise_is_seeded_and_reproducible() {
    use flexcrank::identify::NoiseSpec;
    let clean = Target {
        columns: w_mid(),
        values: vec![vec![1e-3; 2000]],
        noise_sigma: vec![0.0],
    };
    let noisy = |seed, snr_db| {
        let mut t = clean.clone();
        t.add_noise(&NoiseSpec {
            sigma_m: None,
            snr_db: Some(snr_db),
            seed,
        });
        t
    };
    let (a, b, c) = (noisy(7, 20.0), noisy(7, 20.0), noisy(8, 20.0));
    let bits = |t: &Target| t.values[0].iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    // SNR 20 dB on a constant 1e-3 m signal: sigma = 1e-4 m.
    // (relative 1e-12: the RMS sums 2000 squares in floating point)
    assert!(
        (a.noise_sigma[0] / 1e-4 - 1.0).abs() < 1e-12,
        "{}",
        a.noise_sigma[0]
    );
    let n = a.len() as f64;
    let mean = a.values[0].iter().map(|v| v - 1e-3).sum::<f64>() / n;
    let sd = (a.values[0]
        .iter()
        .map(|v| (v - 1e-3 - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    assert!(mean.abs() < 4.0 * 1e-4 / n.sqrt(), "mean {mean}");
    assert!((sd / 1e-4 - 1.0).abs() < 0.05, "sd {sd}");
}

#[test]
fn trajectory_columns_follow_the_simulate_csv() {
    let rig = common::rig(
        "paper-rig.toml",
        &[
            "simulation.samples=11",
            "simulation.t_end=0.01",
            "simulation.substeps=4",
        ],
    );
    let traj = flexcrank::mechanism::simulate(&rig).unwrap();
    let header = flexcrank::io::trajectory_header(&rig);
    let names: Vec<String> = header[1..].to_vec();
    let cols = flexcrank::identify::target::trajectory_columns(&rig, &traj, &names);
    let bytes = flexcrank::io::trajectory_csv(&rig, &traj);
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.unwrap();
        for (c, col) in cols.iter().enumerate() {
            let v: f64 = rec[c + 1].parse().unwrap();
            assert_eq!(v.to_bits(), col[i].to_bits(), "row {i} column {}", names[c]);
        }
    }
}

#[test]
fn fit_and_uncertainty_do_not_depend_on_the_thread_count() {
    let rig = common::rig("paper-rig.toml", &[]);
    let truth = [0.050, 0.350];
    let mut target = Identification::simulated(
        &rig,
        Design::paper_lengths(paper_bounds(), truth),
        &truth,
        &w_mid(),
    )
    .unwrap()
    .target()
    .clone();
    target.add_noise(&flexcrank::identify::NoiseSpec {
        sigma_m: None,
        snr_db: Some(30.0),
        seed: 11,
    });
    let p = Identification::new(
        &rig,
        Design::paper_lengths(paper_bounds(), truth),
        target,
        None,
    )
    .unwrap();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let fit = levenberg_marquardt(&p, &[0.0485, 0.3519], &LmOptions::default()).unwrap();
            let u = uncertainty::at_optimum(&p, p.designs(), &fit.x).unwrap();
            serde_json::to_string(&(fit.x, u)).unwrap()
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn line_fit_matches_the_closed_form_least_squares() {
    let t: Vec<f64> = (0..15).map(|i| i as f64 / 14.0).collect();
    // Deterministic "noise" (no generator needed for a closed-form check).
    let y: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(i, t)| 1.0 + 2.0 * t + 0.3 * ((i * 7 % 5) as f64 - 2.0))
        .collect();
    let line = Line {
        t: t.clone(),
        y: y.clone(),
        bounds: [Bound::new(-10.0, 10.0); 2],
    };
    let designs: Vec<Design> = ["a", "b"]
        .iter()
        .map(|k| Design {
            key: k.to_string(),
            bound: Bound::new(-10.0, 10.0),
            reference: None,
            display_unit: None,
            display_scale: 1.0,
        })
        .collect();
    let fit = levenberg_marquardt(&line, &[0.0, 0.0], &LmOptions::default()).unwrap();
    let u = uncertainty::at_optimum(&line, &designs, &fit.x).unwrap();
    // Closed form: b = Sxy / Sxx, a = ybar - b tbar, se_b = s / sqrt(Sxx),
    // se_a = s sqrt(1/n + tbar^2 / Sxx), s^2 = RSS / (n - 2).
    let n = t.len() as f64;
    let (tbar, ybar) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = t.iter().map(|t| (t - tbar).powi(2)).sum();
    let sxy: f64 = t.iter().zip(&y).map(|(t, y)| (t - tbar) * (y - ybar)).sum();
    let b = sxy / sxx;
    let a = ybar - b * tbar;
    let rss: f64 = t.iter().zip(&y).map(|(t, y)| (a + b * t - y).powi(2)).sum();
    let s = (rss / (n - 2.0)).sqrt();
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1.0);
    assert!(
        close(fit.x[0], a) && close(fit.x[1], b),
        "{:?} vs {a}, {b}",
        fit.x
    );
    let se = [s * (1.0 / n + tbar * tbar / sxx).sqrt(), s / sxx.sqrt()];
    for (q, want) in u.parameters.iter().zip(se) {
        let got = q.std_error.unwrap();
        assert!(
            (got / want - 1.0).abs() < 1e-6,
            "se {}: {got} vs {want}",
            q.key
        );
    }
    // corr(a, b) = -tbar / sqrt(Sxx / n + tbar^2)
    let corr = -tbar / (sxx / n + tbar * tbar).sqrt();
    assert!((u.correlation[0][1] - corr).abs() < 1e-6);
    assert!(
        (u.t_quantile - 2.160369).abs() < 1e-5,
        "t_0.975,13 = {}",
        u.t_quantile
    );
}

/// A driven crank's mass does not enter w_mid: J has a zero column, J^T J is singular,
/// and the uncertainty says so (no standard error, no condition number).
#[test]
fn a_parameter_without_influence_is_reported_unidentifiable() {
    let rig = common::rig("paper-rig.toml", &[]);
    let truth = [0.050, 0.350, 2.4];
    let designs = three_designs("crank.mass_per_length", [1.0, 4.0], 2.4);
    let p = Identification::simulated(&rig, designs, &truth, &w_mid()).unwrap();
    let j = lsq::jacobian(&p, &truth).unwrap();
    assert!(j.column(2).iter().all(|v| *v == 0.0));
    let u = uncertainty::at_optimum(&p, p.designs(), &truth).unwrap();
    assert!(u.condition_number.is_none());
    assert!(u.parameters.iter().all(|q| q.std_error.is_none()));
}

/// A bound that cuts off the unconstrained optimum: b stops at its bound, a is the best
/// intercept for that slope (ybar - b tbar), and the fit converges.
#[test]
fn least_squares_stops_on_an_active_bound() {
    let t: Vec<f64> = (0..15).map(|i| i as f64 / 14.0).collect();
    let y: Vec<f64> = t.iter().map(|t| 1.0 + 2.0 * t).collect();
    let line = Line {
        t: t.clone(),
        y: y.clone(),
        bounds: [Bound::new(-10.0, 10.0), Bound::new(-1.0, 1.5)],
    };
    let fit = levenberg_marquardt(&line, &[0.0, 0.0], &LmOptions::default()).unwrap();
    assert!(fit.converged, "{fit:?}");
    let n = t.len() as f64;
    let (tbar, ybar) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    assert_eq!(fit.x[1], 1.5);
    assert!((fit.x[0] - (ybar - 1.5 * tbar)).abs() < 1e-9, "{fit:?}");
}

/// Study (c)'s valley maps (issue 12 item 5c): with E free the noise-free cost has a
/// valley along E ~ l2^4 (constant first bending frequency of the rod, omega1 =
/// (pi / l2)^2 sqrt(E I / rho A)) that stays below the 30 dB threshold over most of the
/// l2 interval; with the slider mass ratio free only the grid point at the truth does.
#[test]
fn valley_maps_tell_the_identifiable_third_parameter_from_the_other() {
    use flexcrank::experiment::file::study_file::Figures;
    use flexcrank::experiment::model::identification_figures::{valley_figure, valley_map};
    let f = Figures::default();
    let rig = common::rig("paper-rig.toml", &[]);
    let third = |key: &str, b: [f64; 2], r: f64| Design {
        key: key.into(),
        bound: Bound::new(b[0], b[1]),
        reference: Some(r),
        display_unit: None,
        display_scale: 1.0,
    };
    let e = valley_map(
        &rig,
        &common::study_lengths(),
        third("rod.youngs_modulus", [1.6e11, 2.4e11], 2.0e11),
        &f,
    )
    .unwrap();
    assert_eq!(e.cost.len(), f.map_cells[0] * f.map_cells[1]);
    let [lo, hi] = e
        .span
        .expect("the E valley is below the threshold somewhere");
    assert!(hi - lo > 0.005, "E valley spans {lo}..{hi} m");
    let k = e.exponent.expect("at least 3 points");
    assert!((3.8..4.2).contains(&k), "E ~ l2^{k}");
    assert_eq!(e.floor.len(), f.floor_points);
    let floor_at_truth = e.floor[f.floor_points / 2];
    assert!((floor_at_truth[0] - 0.350).abs() < 1e-12);
    assert!(
        (floor_at_truth[2] / 2.0e11 - 1.0).abs() < 1e-6,
        "{floor_at_truth:?}"
    );
    let m = valley_map(
        &rig,
        &common::study_lengths(),
        third("slider.mass_ratio", [0.3, 0.7], 0.5),
        &f,
    )
    .unwrap();
    let [lo, hi] = m.span.expect("the truth is on the grid");
    assert!(
        (lo - 0.350).abs() < 1e-12 && (hi - 0.350).abs() < 1e-12,
        "{lo}..{hi}"
    );
    assert!(m.exponent.is_none());
    // The drawn floor is that of the slice: at the truth's column, the truth.
    let at = m.slice_floor[f.map_cells[0] / 2];
    assert!(
        (at[0] - 0.350).abs() < 1e-12 && (at[1] - 0.5).abs() < 1e-3,
        "{at:?}"
    );
    let spec = valley_figure(&m);
    assert_eq!(spec.name, "fig_identify_valley_mass_ratio.png");
    assert!(
        spec.caption.contains("350.00 to 350.00 mm"),
        "{}",
        spec.caption
    );
}

/// The direct fields of the design template give the rig the TOML table gives, to the
/// bit, for every key that has one (and the same refusal for an invalid value).
#[test]
fn direct_design_keys_give_the_rig_of_the_table_path() {
    use flexcrank::identify::design::{RigTemplate, DIRECT_KEYS};
    let rig = common::rig("paper-rig.toml", &[]);
    let template = RigTemplate::new(&rig).unwrap();
    for key in DIRECT_KEYS {
        let parts = vec![key.split('.').map(String::from).collect::<Vec<_>>()];
        for v in [0.0123, 0.37, 7.1e3, 2.1e11, -1.0, f64::NAN] {
            let a = template.rig_with(&parts, &[v]);
            let b = template.rig_by_table(&parts, &[v]);
            match (a, b) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "{key} = {v}"),
                (Err(a), Err(b)) => assert_eq!(a, b, "{key} = {v}"),
                (a, b) => panic!("{key} = {v}: direct {a:?}, table {b:?}"),
            }
        }
    }
}
