//! The identification studies as library code (the report section
//! "Identification beyond the paper" is built from these by
//! [`super::identification_report`]): (a)
//! model-form error, (l1, l2) from an ANCF peer curve with one stiffening model and mode
//! count ([`model_form_row`]); (b) noise, the paper problem at one SNR over seeds 0..n
//! ([`noise_row`]). Least squares ([`crate::identify::lsq`]) over the lengths, their truth
//! and start the study file declares (`[lengths]`: the paper's reduced interval, Table I's
//! reference, the sec. IV GA result as the start); seeds run in parallel with rayon, results kept in seed order, so
//! the numbers do not depend on the thread count.

use crate::experiment::file::study_file::Lengths;
use crate::identify::lsq::{levenberg_marquardt, LmOptions, LmResult};
use crate::identify::uncertainty;
use crate::identify::{Identification, IdentifyError, NoiseSpec, Target};
use crate::problem::CostError;
use crate::rig::Rig;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a fit of the lengths says of them: its error (identified minus true, m), its
/// standard errors (NaN where there is none) and whether each 95 % interval covers the
/// truth.
type SeedFit = ([f64; 2], [f64; 2], [bool; 2]);

/// Least squares on the lengths problem `p` from `start`, and what it says of the
/// lengths at its optimum (against their truth, the designs' reference).
fn fit_lengths(p: &Identification, start: &[f64]) -> Result<(LmResult, SeedFit), CostError> {
    let fit = levenberg_marquardt(p, start, &LmOptions::default())?;
    let u = uncertainty::at_optimum(p, p.designs(), &fit.x)?;
    let at = |k: usize| {
        let q = &u.parameters[k];
        let truth = q.reference.unwrap_or(f64::NAN);
        let covers = matches!(q.ci95, Some([lo, hi]) if lo <= truth && truth <= hi);
        (fit.x[k] - truth, q.std_error.unwrap_or(f64::NAN), covers)
    };
    let [a, b] = [at(0), at(1)];
    Ok((fit, ([a.0, b.0], [a.1, b.1], [a.2, b.2])))
}

/// One row of the model-form table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFormRow {
    pub omega: f64,
    pub stiffening: String,
    pub modes: usize,
    /// Identified (l1, l2) and their bias from the peer's design (`model_form.peer_design`), in m.
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub x: [f64; 2],
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub bias: [f64; 2],
    /// Cost at the optimum (m) and relative to RMS(peer).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub cost: f64,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub relative_cost: f64,
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub std_error: [f64; 2],
    /// Whether each 95 % interval contains the truth.
    pub covers: [bool; 2],
}

/// (l1, l2) from the peer curve `peer_csv` (columns t, w_mid) with `rig` (its speed,
/// stiffening model and mode count set by the caller), over `lengths`, against the
/// peer's design `peer_design` (m).
pub fn model_form_row(
    rig: &Rig,
    lengths: &Lengths,
    peer_design: [f64; 2],
    peer_csv: &Path,
) -> Result<ModelFormRow, IdentifyError> {
    let times = crate::mechanism::Simulator::new(rig).times;
    let target = Target::from_csv(peer_csv, "t", &["w_mid".into()], &times)?;
    let rms_peer = crate::identify::target::rms(&target.values[0]);
    let p = Identification::new(rig, lengths.designs_at(peer_design), target, None)?;
    let (fit, (bias, std_error, covers)) = fit_lengths(&p, &lengths.start).map_err(|e| {
        crate::identify::invalid("peer", peer_csv.display(), &format!("the fit failed: {e}"))
    })?;
    Ok(ModelFormRow {
        omega: rig.drive.omega,
        stiffening: format!("{:?}", rig.rod.stiffening).to_lowercase(),
        modes: rig.rod.lateral_modes,
        x: [fit.x[0], fit.x[1]],
        bias,
        cost: fit.cost,
        relative_cost: fit.cost / rms_peer,
        std_error,
        covers,
    })
}

/// One row of the noise table: the paper problem at `snr_db` over the noise seeds
/// `first_seed..first_seed + seeds` (each SNR level its own draws).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseRow {
    pub snr_db: f64,
    /// The noise seeds `first_seed..first_seed + seeds`.
    pub first_seed: u64,
    pub seeds: u64,
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub sigma: f64,
    /// Mean error and its sample standard deviation per length (m).
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub bias: [f64; 2],
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub spread: [f64; 2],
    /// Mean Gauss-Newton standard error per length (m).
    #[serde(deserialize_with = "crate::io::nan::array")]
    pub mean_std_error: [f64; 2],
    /// Seeds with both lengths within `lengths.tolerance` of the truth.
    pub within: u64,
    /// Seeds whose 95 % interval covers the truth, per length.
    pub coverage: [u64; 2],
}

/// The lengths problem with its noise-free target: w_mid simulated at `lengths.reference`.
pub(crate) fn clean_lengths(rig: &Rig, lengths: &Lengths) -> Result<Identification, IdentifyError> {
    Identification::simulated(
        rig,
        lengths.designs(),
        &lengths.reference,
        &["w_mid".into()],
    )
}

/// `clean` with noise at `snr_db` drawn from `seed`.
pub(crate) fn noisy(clean: &Target, snr_db: f64, seed: u64) -> Target {
    let mut target = clean.clone();
    target.add_noise(&NoiseSpec {
        sigma_m: None,
        snr_db: Some(snr_db),
        seed,
    });
    target
}

/// The lengths problem (the rig at `lengths.reference`) with noise at `snr_db`, noise
/// seeds `first_seed..first_seed + seeds`.
pub fn noise_row(
    rig: &Rig,
    lengths: &Lengths,
    snr_db: f64,
    first_seed: u64,
    seeds: u64,
) -> Result<NoiseRow, IdentifyError> {
    let clean = clean_lengths(rig, lengths)?;
    let fits: Vec<SeedFit> = (first_seed..first_seed + seeds)
        .into_par_iter()
        .map(|s| {
            let target = noisy(clean.target(), snr_db, s);
            let p = Identification::new(rig, lengths.designs(), target, None)
                .map_err(|e| e.to_string())?;
            let (_, fit) = fit_lengths(&p, &lengths.start).map_err(|e| e.to_string())?;
            Ok(fit)
        })
        .collect::<Result<_, String>>()
        .map_err(|e| crate::identify::invalid("noise study", snr_db, &e))?;
    let probe = noisy(clean.target(), snr_db, first_seed);
    let n = fits.len() as f64;
    let mean = |f: &dyn Fn(&SeedFit) -> f64| fits.iter().map(f).sum::<f64>() / n;
    let sd = |f: &dyn Fn(&SeedFit) -> f64| {
        let m = mean(f);
        (fits.iter().map(|x| (f(x) - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    let count = |f: &dyn Fn(&SeedFit) -> bool| fits.iter().filter(|x| f(x)).count() as u64;
    Ok(NoiseRow {
        snr_db,
        first_seed,
        seeds,
        sigma: probe.noise_sigma[0],
        bias: [mean(&|f| f.0[0]), mean(&|f| f.0[1])],
        spread: [sd(&|f| f.0[0]), sd(&|f| f.0[1])],
        mean_std_error: [mean(&|f| f.1[0]), mean(&|f| f.1[1])],
        within: count(&|f| f.0.iter().all(|e| e.abs() <= lengths.tolerance)),
        coverage: [count(&|f| f.2[0]), count(&|f| f.2[1])],
    })
}
