//! The identification study file: the shipped one loads; a bad field is an error that
//! names it, its value and the rule.
use flexcrank::experiment::file::study_file::LoadedStudy;
use std::path::PathBuf;

fn shipped() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/studies/identification.toml")
}

#[test]
fn the_shipped_study_file_loads_and_names_existing_files() {
    let s = LoadedStudy::load(&shipped()).unwrap();
    assert!(s.rig_path().is_file(), "{:?}", s.rig_path());
    for w in &s.study.model_form.omegas {
        let f = s.peer_dir().join(format!("w_mid_omega{w}.csv"));
        assert!(f.is_file(), "{f:?}");
    }
    assert_eq!(s.study.noise.snr_db.len(), 4);
    assert!(s.study.noise.seeds_per_level >= 100);
    assert_eq!(s.study.more.parameter.len(), 2);
    // The shipped figure settings are written out, and they are the documented defaults.
    let text = std::fs::read_to_string(shipped()).unwrap();
    assert!(text.contains("[figures]"));
    assert_eq!(
        s.study.figures,
        flexcrank::experiment::file::study_file::Figures::default()
    );
}

#[test]
fn a_bad_field_is_an_error_naming_it() {
    let text = std::fs::read_to_string(shipped()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "seeds_per_level = 100",
            "seeds_per_level = 1",
            "noise.seeds_per_level = 1",
        ),
        ("budget = 3000", "budget = 0", "more.budget = 0"),
        ("snr_db = 30.0", "snr_db = nan", "more.snr_db = NaN"),
        (
            "reference = 0.5",
            "reference = 0.9",
            "more.parameter[1] (slider.mass_ratio)",
        ),
        ("omegas = [50,", "omegas = [0,", "model_form.omegas"),
        (
            "map_cells = [81, 81]",
            "map_cells = [80, 81]",
            "figures.map_cells",
        ),
        (
            "floor_points = 33",
            "floor_points = 32",
            "figures.floor_points = 32",
        ),
        (
            "profile_points = 41",
            "profile_points = 2",
            "figures.profile_points = 2",
        ),
        (
            "start = [0.0485, 0.3519]",
            "start = [0.0485, 0.3600]",
            "lengths.start (l2) = 0.36: must lie within lengths.bounds [0.345, 0.355] m",
        ),
        (
            "peer_design = [0.050, 0.350]",
            "peer_design = [0.050, 0.36]",
            "model_form.peer_design (l2) = 0.36: must lie within lengths.bounds",
        ),
        (
            "tolerance = 0.001",
            "tolerance = 0",
            "lengths.tolerance = 0",
        ),
        (
            "bounds = [[0.045, 0.055], [0.345, 0.355]]",
            "bounds = [[0.045, 0.4], [0.345, 0.355]]",
            "lengths.bounds = l1 up to 0.4 m, l2 from 0.345 m: every crank length l1 must be shorter",
        ),
        (
            "bounds = [[0.045, 0.055], [0.345, 0.355]]",
            "bounds = [[0.045, 0.055], [0.345, 355.0]]",
            "lengths.bounds (l2) = [0.345, 355]: must be lower < upper within the rig's lengths",
        ),
        (
            "bounds = [[0.045, 0.055]",
            "bounds = [[0.055, 0.045]",
            "lengths.bounds (l1)",
        ),
        (
            "reference = [0.050, 0.350]",
            "reference = [0.050, 0.350, 1.0]",
            "lengths.reference",
        ),
        (
            "budget = 3000",
            "budget = 3000\ncolour = 1",
            "unknown field `colour`",
        ),
    ];
    for (i, (from, to, expect)) in cases.iter().enumerate() {
        assert!(text.contains(from), "{from}");
        let p = dir.path().join(format!("s{i}.toml"));
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
        let e = LoadedStudy::load(&p).unwrap_err().to_string();
        assert!(e.contains(expect), "{to}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

mod plan {
    use flexcrank::experiment::file::plan::StudyPlan;
    use std::path::{Path, PathBuf};

    fn shipped_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/studies")
    }

    /// A copy of the shipped study folder with `file` edited (`from` -> `to`).
    fn edited(file: &str, from: &str, to: &str) -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("studies");
        std::fs::create_dir(&dir).unwrap();
        for e in std::fs::read_dir(shipped_dir()).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_owned();
            let mut text = std::fs::read_to_string(&p).unwrap();
            if name == "four-bar.toml" {
                // its paths are checked on load: make them point at the shipped files
                text = text.replace("\"../", &format!("\"{}/../", shipped_dir().display()));
            }
            if Path::new(&name) == Path::new(file) {
                assert!(text.contains(from), "{file}: {from}");
                text = text.replacen(from, to, 1);
            }
            std::fs::write(dir.join(name), text).unwrap();
        }
        (tmp, dir)
    }

    #[test]
    fn the_shipped_plan_declares_every_study_of_reproduce() {
        let plan = StudyPlan::load(&shipped_dir()).unwrap();
        assert!(plan
            .scenarios
            .experiments
            .join("reduced-10x50.toml")
            .is_file());
        assert!(plan.variants.as_ref().unwrap().rigs.is_dir());
        assert!(plan.identification.as_ref().unwrap().is_file());
        assert!(plan.four_bar.as_ref().unwrap().is_file());
        let b = plan.budget();
        assert_eq!(b.seeds, plan.scenarios.robustness_seeds);
        assert_eq!(
            b.landscape,
            (plan.landscape.grid[0], plan.landscape.grid[1])
        );
        let c = b.compare.unwrap();
        let declared = plan.comparison.unwrap();
        assert_eq!((c.seeds, c.budget), (declared.seeds, declared.budget));
        assert_eq!(c.scenarios, declared.scenarios);
        for name in &c.scenarios {
            let under = [
                plan.scenarios.experiments.join(format!("{name}.toml")),
                plan.scenarios
                    .experiments
                    .join(format!("variants/{name}.toml")),
            ];
            assert!(under.iter().any(|p| p.is_file()), "{name}");
        }
    }

    #[test]
    fn a_bad_study_file_is_an_error_naming_file_field_and_rule() {
        let cases = [
            (
                "scenarios.toml",
                "robustness_seeds = 100",
                "robustness_seeds = 0",
                "robustness_seeds = 0",
            ),
            (
                "landscape.toml",
                "grid = [121, 101]",
                "grid = [1, 101]",
                "grid[0] = 1",
            ),
            (
                "scenarios.toml",
                "c5_alpha = 0.05",
                "c5_alpha = 1.5",
                "scenarios.toml: claims.c5_alpha = 1.5: must be a significance level in (0, 1)",
            ),
            (
                "scenarios.toml",
                "c1_success_min = 0.9",
                "c1_success_min = 90",
                "claims.c1_success_min = 90: must be a success fraction in (0, 1]",
            ),
            (
                "scenarios.toml",
                "c4_success_min = 0.9",
                "",
                "missing field `c4_success_min`",
            ),
            (
                "scenarios.toml",
                "c3_success_max = 0.5",
                "c3_success_max = 0.95",
                "claims.c3_success_max = 0.95: must not exceed c1_success_min (0.9) or c4_success_min (0.9)",
            ),
            (
                "scenarios.toml",
                "methods = [\"levenberg-marquardt\", \"nelder-mead\"]",
                "methods = [\"random\"]",
                "local_minima.methods[0] = random: must be a method that runs from one given design",
            ),
            (
                "four-bar.toml",
                "peer_goal = 0.001 ",
                "peer_goal = 0 ",
                "four-bar.toml: validation.peer_goal = 0: must be a relative RMS gap in (0, 1)",
            ),
            (
                "scenarios.toml",
                "calibration_factor = 2.0",
                "calibration_factor = 0.5",
                "claims.calibration_factor = 0.5: must be a finite factor > 1",
            ),
            (
                "scenarios.toml",
                "\"nelder-mead\"]",
                "\"nelder-mead\", \"gradient\"]",
                "local_minima.methods[2] = gradient: must be a method that runs from one given design",
            ),
            (
                "scenarios.toml",
                "budget = 80",
                "budget = 0",
                "local_minima.budget = 0",
            ),
            (
                "comparison.toml",
                "target_m = 1e-4",
                "target_m = 3e-4",
                "cheapest.target_m = 0.0003: must be one of the comparison's error targets",
            ),
            (
                "comparison.toml",
                "min_success = 0.95",
                "min_success = 0",
                "cheapest.min_success = 0: must be a success fraction in (0, 1]",
            ),
            (
                "identification.toml",
                "max_abs_correlation = 0.99",
                "max_abs_correlation = 1.5",
                "more.max_abs_correlation = 1.5: must lie in (0, 1]",
            ),
            (
                "identification.toml",
                "max_condition_number = 1e4",
                "max_condition_number = 0.5",
                "more.max_condition_number = 0.5",
            ),
            (
                "identification.toml",
                "same_optimum = 1e-6 ",
                "same_optimum = 1 ",
                "more.same_optimum = 1: must be a fraction of the bound width in (0, 1)",
            ),
            (
                "identification.toml",
                "corner_fractions = [0.25, 0.75]",
                "corner_fractions = [0.75, 0.25]",
                "more.corner_fractions = [0.75, 0.25]: must be two fractions",
            ),
            (
                "landscape.toml",
                "grid = [121, 101]",
                "grid = [121]",
                "landscape.toml",
            ),
            (
                "variants.toml",
                "seeds = 50",
                "seeds = 50\ncolour = 1",
                "unknown field `colour`",
            ),
            (
                "comparison.toml",
                "budget = 500",
                "budget = 0",
                "budget = 0",
            ),
            (
                "comparison.toml",
                "seeds = 30",
                "seeds = 100000000",
                "seeds = 100000000",
            ),
            (
                "comparison.toml",
                "study = \"comparison\"",
                "study = \"benchmark\"",
                "study = benchmark",
            ),
            (
                "comparison.toml",
                "study = \"comparison\"",
                "",
                "study = (missing)",
            ),
            (
                "identification.toml",
                "budget = 3000",
                "budget = 0",
                "more.budget = 0",
            ),
            (
                "four-bar.toml",
                "seeds = 2 ",
                "seeds = 0 ",
                "four-bar.toml: seeds = 0",
            ),
            (
                "four-bar.toml",
                "budget = 60",
                "budget = 0",
                "comparison.budget = 0",
            ),
            (
                "four-bar.toml",
                "recovered_relative = 1e-6 ",
                "recovered_relative = 2 ",
                "four-bar.toml: recovered_relative = 2: must be a relative error in (0, 1)",
            ),
            (
                "four-bar.toml",
                "energy_samples = 4801 ",
                "energy_samples = 2 ",
                "four-bar.toml: validation.energy_samples = 2: must lie in 3..=200001",
            ),
            (
                "four-bar.toml",
                "energy_span_s = 0.03 ",
                "",
                "missing field `energy_span_s`",
            ),
            (
                "four-bar.toml",
                "preset_250rpm.csv",
                "preset_999rpm.csv",
                "must name an existing file",
            ),
            (
                "four-bar.toml",
                "points = 13",
                "points = 1",
                "four-bar.toml: landscape.points = 1: must lie in 2..=401",
            ),
            (
                "four-bar.toml",
                "points = 13",
                "points = 13\nsteps = 3",
                "unknown field `steps`",
            ),
            (
                "four-bar.toml",
                "axes = [\"crank.length\", \"coupler.length\"]",
                "axes = [\"crank.length\", \"crank.length\"]",
                "landscape.slice[0].axes = [\"crank.length\", \"crank.length\"]: must name two different design variables",
            ),
            (
                "four-bar.toml",
                "axes = [\"crank.length\", \"coupler.length\"]",
                "axes = [\"crank.length\"]",
                "landscape.slice[0].axes = [\"crank.length\"]: must name two different design variables",
            ),
            (
                "four-bar.toml",
                "axes = [\"crank.length\", \"ground.length\"]",
                "axes = [\"crank.length\", \"ground.lenght\"]",
                "landscape.slice[2].axes = ground.lenght: must be a design variable of four-bar-lengths-ground-reduced",
            ),
            (
                "four-bar.toml",
                "lengths-ground-reduced.toml\"\naxes",
                "lengths-ground-reduce.toml\"\naxes",
                "lengths-ground-reduce.toml: must name an existing file",
            ),
        ];
        for (file, from, to, expect) in cases {
            let (_tmp, dir) = edited(file, from, to);
            let e = StudyPlan::load(&dir).unwrap_err().to_string();
            assert!(e.contains(expect), "{file}: {to}: {e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
        let (_tmp, dir) = edited("landscape.toml", "", "");
        std::fs::copy(dir.join("landscape.toml"), dir.join("landscape-b.toml")).unwrap();
        let e = StudyPlan::load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("landscape.toml: study = landscape")
                && e.contains("landscape-b.toml is of this kind too"),
            "{e}"
        );
        std::fs::remove_file(dir.join("landscape-b.toml")).unwrap();
        std::fs::remove_file(dir.join("landscape.toml")).unwrap();
        let e = StudyPlan::load(&dir).unwrap_err().to_string();
        assert!(e.contains("no study = \"landscape\""), "{e}");
    }

    /// A scenario name the reproduction does not have is refused by `reproduce` with exit
    /// 2, naming the study field, before any result is written.
    #[test]
    fn reproduce_refuses_an_unknown_scenario_name() {
        let (tmp, dir) = edited(
            "landscape.toml",
            "scenario = \"enlarged-10x50\"",
            "scenario = \"enlarged-99x50\"",
        );
        let experiments = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/paper");
        let out = tmp.path().join("out");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
            .args(["reproduce", "--studies"])
            .arg(&dir)
            .arg("--experiments")
            .arg(&experiments)
            .args([
                "--seeds",
                "1",
                "--max-generations",
                "1",
                "--landscape",
                "2",
                "2",
                "--no-variants",
            ])
            .arg("--out-dir")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("landscape: scenario = enlarged-99x50"),
            "{err}"
        );
        assert!(!out.exists());
    }
}
