//! `mechanism::responses` (designs in vector lanes) against one-by-one simulation: the
//! same bits for every design, in every batch size and mix.

mod common;

use flexcrank::mechanism::{in_lanes, responses, Response, SimError, Simulator};
use flexcrank::rig::Rig;

fn one_by_one(rigs: &[Rig]) -> Vec<Result<Response, SimError>> {
    rigs.iter().map(|r| Simulator::new(r).response()).collect()
}

/// Equal to the bit (w_mid and stats), or the same error.
fn assert_same(rigs: &[Rig]) {
    let (batch, single) = (responses(rigs), one_by_one(rigs));
    assert_eq!(batch.len(), rigs.len());
    for (i, (b, s)) in batch.iter().zip(&single).enumerate() {
        match (b, s) {
            (Ok(b), Ok(s)) => {
                assert_eq!(b.stats, s.stats, "design {i}: stats");
                let bits = |r: &Response| r.w_mid.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(b), bits(s), "design {i}: w_mid bits");
            }
            (Err(b), Err(s)) => assert_eq!(b, s, "design {i}: error"),
            _ => panic!("design {i}: batch {b:?} against single {s:?}"),
        }
    }
}

/// The preset with lengths (mm) and further overrides.
fn design(l1_mm: f64, l2_mm: f64, more: &[&str]) -> Rig {
    let l1 = format!("crank.length={}", l1_mm * 1e-3);
    let l2 = format!("rod.length={}", l2_mm * 1e-3);
    let mut set = vec![l1.as_str(), l2.as_str()];
    set.extend_from_slice(more);
    common::rig("paper-rig.toml", &set)
}

#[test]
fn lanes_equal_single_designs_for_every_batch_size() {
    let lengths = [
        (50.0, 350.0),
        (45.0, 345.0),
        (55.0, 355.0),
        (40.0, 360.0),
        (60.0, 340.0),
        (52.5, 347.5),
        (48.0, 352.0),
        (41.0, 343.0),
        (59.0, 358.0),
    ];
    let rigs: Vec<Rig> = lengths.iter().map(|&(a, b)| design(a, b, &[])).collect();
    for n in [1, 2, 3, 4, 5, 9] {
        assert_same(&rigs[..n]);
    }
    assert!(in_lanes(&rigs[..2]) && in_lanes(&rigs[..4]));
    assert!(
        !in_lanes(&rigs[..1]) && !in_lanes(&rigs[..5]),
        "1 to 4 designs a call"
    );
}

#[test]
fn lanes_carry_every_rig_value_per_design() {
    // material, section, slider, speed and start angle differ lane by lane
    let rigs = vec![
        design(50.0, 350.0, &["rod.youngs_modulus=1.5e11"]),
        design(47.0, 352.0, &["slider.mass_ratio=1.0"]),
        design(53.0, 348.0, &["drive.omega=150.0"]),
        design(50.0, 350.0, &["rod.density=2700.0"]),
    ];
    assert_same(&rigs);
    assert!(in_lanes(&rigs));
}

#[test]
fn mixed_structures_fall_back_to_single_designs() {
    for modes in [2, 4] {
        let m = format!("rod.lateral_modes={modes}");
        let pair = [design(50.0, 350.0, &[&m]), design(46.0, 351.0, &[&m])];
        assert_same(&pair);
        assert!(in_lanes(&pair));
    }
    // a linear (no stiffening) and a rigid-stiffening rig among nonlinear ones, and a
    // different mode count
    let rigs = vec![
        design(50.0, 350.0, &[]),
        design(
            50.0,
            350.0,
            &["rod.geometric_stiffening=false", "rod.lateral_modes=2"],
        ),
        design(48.0, 349.0, &[]),
        design(51.0, 352.0, &["rod.lateral_modes=2"]),
        design(
            49.0,
            347.0,
            &["rod.stiffening=\"rigid\"", "rod.lateral_modes=2"],
        ),
    ];
    assert_same(&rigs);
    assert!(!in_lanes(&rigs[..4]) && !in_lanes(&rigs[1..2]));
    assert!(
        !in_lanes(&[rigs[1].clone(), rigs[1].clone()]),
        "linear model: one by one"
    );
    // damping: the reduced model is not undamped, Numerov gives way to RK4
    let damped = [
        design(50.0, 350.0, &["rod.damping_ratio=0.01"]),
        design(47.0, 351.0, &["rod.damping_ratio=0.01"]),
    ];
    assert_same(&damped);
    assert!(
        responses(&damped).iter().all(Result::is_ok),
        "damped designs simulate"
    );
    assert!(!in_lanes(&damped));
}
