//! Classical fixed-step Runge-Kutta method of order 4 (Kutta 1901; Hairer, Norsett &
//! Wanner, *Solving ODEs I*, Table II.1.2), with a fixed number of steps per output
//! interval so that every output time is hit exactly.

use super::{check_times, IntegrateError, OdeSystem, Stats};
use nalgebra::SVector;

/// One RK4 step of size `h` from `(t, y)`.
#[inline]
pub fn step<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    t: f64,
    y: &SVector<f64, S>,
    h: f64,
) -> SVector<f64, S> {
    let k1 = sys.rhs(t, y);
    let k2 = sys.rhs(t + 0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = sys.rhs(t + 0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = sys.rhs(t + h, &(y + k3 * h));
    y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// Integrate from `times[0]` with `substeps` equal steps inside every output interval,
/// calling `out(i, t_i, y_i)` at each output time (including the first).
pub fn integrate<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    y0: SVector<f64, S>,
    times: &[f64],
    substeps: usize,
    mut out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    check_times(times.first().copied().unwrap_or(f64::NAN), times)?;
    let substeps = substeps.max(1);
    let mut y = y0;
    let mut projections = 0;
    out(0, times[0], &y);
    for (i, w) in times.windows(2).enumerate() {
        let h = (w[1] - w[0]) / substeps as f64;
        for k in 0..substeps {
            let t_next = if k + 1 == substeps {
                w[1]
            } else {
                w[0] + (k + 1) as f64 * h
            };
            y = step(sys, w[0] + k as f64 * h, &y, h);
            projections += usize::from(sys.project(t_next, &mut y));
        }
        if !y.iter().all(|v| v.is_finite()) {
            return Err(IntegrateError::NonFinite { t: w[1] });
        }
        out(i + 1, w[1], &y);
    }
    let steps = substeps * (times.len() - 1);
    Ok(Stats {
        accepted: steps,
        rejected: 0,
        rhs_evaluations: 4 * steps,
        projections,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::test_systems::Oscillator;

    fn final_error(substeps: usize) -> f64 {
        let sys = Oscillator { w: 2.0 };
        let times: Vec<f64> = (0..=10).map(|i| i as f64 * 0.3).collect();
        let mut last = SVector::<f64, 2>::zeros();
        integrate(&sys, sys.exact(0.0), &times, substeps, |_, _, y| last = *y).unwrap();
        (last - sys.exact(3.0)).norm()
    }

    #[test]
    fn order_four_on_oscillator() {
        let ratio = final_error(8) / final_error(16);
        assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}");
    }

    #[test]
    fn rejects_unordered_times() {
        let sys = Oscillator { w: 1.0 };
        let r = integrate(&sys, sys.exact(0.0), &[0.0, 1.0, 0.5], 1, |_, _, _| {});
        assert_eq!(r, Err(IntegrateError::BadOutputTimes));
    }
}
