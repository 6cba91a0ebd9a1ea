//! Acceptance against Simeon's IVP Test Set problem `crank` (issue 2, tests 1 and 3).
mod common;
use common::{mescd, rig, SIMEON_REF};
use flexcrank::mechanism::simulate;

#[test]
fn simeon_reference_digits() {
    let traj = simulate(&rig("simeon.toml", &[])).unwrap();
    let last = traj.samples.last().unwrap();
    assert!((last.t - 0.1).abs() < 1e-15);
    let m = mescd(&last.p[..7]);
    let q1_rel = (last.p[3] - SIMEON_REF[3]).abs() / SIMEON_REF[3].abs();
    eprintln!(
        "mescd {m:.2}, q1 rel err {q1_rel:.2e}, stats {:?}",
        traj.stats
    );
    for (i, (v, r)) in last.p.iter().zip(SIMEON_REF).enumerate() {
        eprintln!(
            "  {i}: {v:.16e} ref {r:.16e} rel {:.2e}",
            (v - r).abs() / r.abs()
        );
    }
    assert!(m >= 10.0, "mescd {m}");
    assert!(q1_rel <= 1e-8, "q1 relative error {q1_rel:e}");
}
