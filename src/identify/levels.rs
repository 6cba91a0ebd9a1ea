//! [`Levels`]: the two scales of a target that say what cost a fit should reach, the
//! noise level (when known) and the RMS of the weighted target. [`super::assess()`] warns
//! when a fit's cost is far above them and the least squares with restarts of
//! `synth` (`solve::Setup::stop_cost`) stops restarting once the best cost is down to
//! [`Levels::stop_cost`].
//!
//! - noise level s = sqrt(1/C sum_c (w_c sigma_c)^2), the weighted noise standard
//!   deviation as an RMS over the C columns (all columns have the same number of
//!   samples, so it is the expected cost sqrt(|r|^2 / N) at the true design); `None` when
//!   no column has added noise (a noise-free simulated target, or a measured CSV target
//!   whose noise is unknown);
//! - signal RMS = sqrt(1/N sum_c sum_i (w_c y_c,target(t_i))^2), the cost of the design
//!   whose response is zero.

use super::{invalid, Identification, IdentifyError};
use serde::{Deserialize, Serialize};

/// Factor on the noise level s of the restarts' stop level: the cost at the
/// least-squares optimum is s (1 +- 1 / sqrt(2 N)) to first order for N residuals
/// (chi-square with N - p degrees of freedom), so 1.1 s is more than 4 of those
/// standard deviations above it for N >= 1000, and 2.2 for N = 250.
pub(crate) const NOISE_STOP_FACTOR: f64 = 1.1;

/// Stop level of a noise-free target as a fraction of the signal RMS: a fit within
/// 1e-9 of the signal is below the engine's integration error (1.8e-9 m against a
/// 2.6e-3 m RMS signal, 7e-7 of it: rig file, tests/engine.rs) and far above rounding
/// (about 1e-15 of it), so a start that gets there has found the optimum.
pub(crate) const NOISE_FREE_STOP_FRACTION: f64 = 1e-9;

/// Noise and signal scales of a target (in the weighted residual's units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Levels {
    /// Weighted noise level s (see the module docs); None when not known.
    pub noise: Option<f64>,
    /// RMS of the weighted target (positive).
    pub signal_rms: f64,
}

impl Levels {
    /// The levels of a built problem's target, its noise and weights.
    pub fn of(problem: &Identification) -> Self {
        let t = problem.target();
        let w = problem.weights();
        let noise_sq: f64 = t
            .noise_sigma
            .iter()
            .zip(w)
            .map(|(s, w)| (s * w) * (s * w))
            .sum::<f64>()
            / t.noise_sigma.len().max(1) as f64;
        let (mut sum, mut n) = (0.0, 0usize);
        for (col, w) in t.values.iter().zip(w) {
            sum += col.iter().map(|v| (w * v) * (w * v)).sum::<f64>();
            n += col.len();
        }
        Self {
            noise: (noise_sq > 0.0).then(|| noise_sq.sqrt()),
            signal_rms: (sum / n.max(1) as f64).sqrt(),
        }
    }

    /// Errors name the field, the value and the rule.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        if !(self.signal_rms.is_finite() && self.signal_rms > 0.0) {
            return Err(invalid(
                "levels.signal_rms",
                self.signal_rms,
                "must be positive and finite (a target that is zero everywhere cannot be fitted on a relative scale)",
            ));
        }
        match self.noise {
            Some(s) if !(s.is_finite() && s > 0.0) => Err(invalid(
                "levels.noise",
                s,
                "must be positive and finite, or absent when unknown",
            )),
            _ => Ok(()),
        }
    }

    /// The cost at which restarting stops: `NOISE_STOP_FACTOR` s with a known noise
    /// level s, else `NOISE_FREE_STOP_FRACTION` times the signal RMS.
    pub fn stop_cost(&self) -> f64 {
        match self.noise {
            Some(s) => NOISE_STOP_FACTOR * s,
            None => NOISE_FREE_STOP_FRACTION * self.signal_rms,
        }
    }
}
