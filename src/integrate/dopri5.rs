//! Dormand-Prince 5(4) embedded Runge-Kutta pair (Dormand & Prince, J. Comp. Appl.
//! Math. 6, 1980) with the error estimator, PI step-size controller and 4th-order
//! continuous extension of Hairer, Norsett & Wanner, *Solving ODEs I*, 2nd ed.,
//! sec. II.4-II.6 (the `DOPRI5` code). FSAL: six new stages per accepted step.
//!
//! Output times are served by dense output, so sampling does not constrain the steps.

use super::{check_times, IntegrateError, OdeSystem, Stats};
use nalgebra::SVector;

/// Options of the adaptive integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Relative tolerance (default: 1e-8).
    pub rtol: f64,
    /// Absolute tolerance (default: 1e-10).
    pub atol: f64,
    /// Initial step; 0 selects it automatically (default: 0).
    pub h0: f64,
    /// Largest step; 0 means the whole interval (default: 0).
    pub h_max: f64,
    /// Step limit (default: 1_000_000).
    pub max_steps: usize,
    /// Safety factor of the controller (default: 0.9).
    pub safety: f64,
    /// PI controller parameter beta (default: 0.04, as in DOPRI5).
    pub beta: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            h0: 0.0,
            h_max: 0.0,
            max_steps: 1_000_000,
            safety: 0.9,
            beta: 0.04,
        }
    }
}

// Butcher tableau (Hairer-Norsett-Wanner Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients b - b_hat.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output coefficients (Hairer's CONTD5, Shampine 1986).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Continuous extension of one accepted step on [t, t + h].
struct Dense<const S: usize> {
    t: f64,
    h: f64,
    r: [SVector<f64, S>; 5],
}

impl<const S: usize> Dense<S> {
    #[inline]
    fn eval(&self, t: f64) -> SVector<f64, S> {
        let th = (t - self.t) / self.h;
        let th1 = 1.0 - th;
        let [r1, r2, r3, r4, r5] = &self.r;
        r1 + (r2 + (r3 + (r4 + r5 * th1) * th) * th1) * th
    }
}

fn error_norm<const S: usize>(
    e: &SVector<f64, S>,
    y0: &SVector<f64, S>,
    y1: &SVector<f64, S>,
    o: &Options,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..S {
        let sk = o.atol + o.rtol * y0[i].abs().max(y1[i].abs());
        let r = e[i] / sk;
        sum += r * r;
    }
    (sum / S as f64).sqrt()
}

/// Starting step size (Hairer-Norsett-Wanner sec. II.4, algorithm HINIT).
fn initial_step<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    t0: f64,
    y0: &SVector<f64, S>,
    f0: &SVector<f64, S>,
    span: f64,
    o: &Options,
) -> f64 {
    let scale = |i: usize| o.atol + o.rtol * y0[i].abs();
    let rms = |v: &SVector<f64, S>| {
        ((0..S).map(|i| (v[i] / scale(i)).powi(2)).sum::<f64>() / S as f64).sqrt()
    };
    let d0 = rms(y0);
    let d1 = rms(f0);
    let mut h = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h = h.min(span);
    let y1 = y0 + f0 * h;
    let f1 = sys.rhs(t0 + h, &y1);
    let d2 = rms(&(f1 - f0)) / h;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    (100.0 * h).min(h1).min(span)
}

/// The state after an accepted step to `t_new` (finite, projected) and its derivative
/// (FSAL `k7` unless the projection moved the state).
#[inline(always)]
fn accepted<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    t_new: f64,
    y_new: SVector<f64, S>,
    k7: SVector<f64, S>,
    stats: &mut Stats,
) -> Result<(SVector<f64, S>, SVector<f64, S>), IntegrateError> {
    if !y_new.iter().all(|v| v.is_finite()) {
        return Err(IntegrateError::NonFinite { t: t_new });
    }
    let mut y = y_new;
    if sys.project(t_new, &mut y) {
        stats.projections += 1;
        stats.rhs_evaluations += 1;
        Ok((y, sys.rhs(t_new, &y)))
    } else {
        Ok((y, k7))
    }
}

/// The step budget and the step-size floor.
fn check_step(stats: &Stats, opts: &Options, t: f64, h: f64) -> Result<(), IntegrateError> {
    if stats.accepted + stats.rejected >= opts.max_steps {
        return Err(IntegrateError::TooManySteps {
            max_steps: opts.max_steps,
            t,
        });
    }
    if h.abs() < 1e-14 * t.abs().max(1.0) {
        return Err(IntegrateError::StepUnderflow { t, h });
    }
    Ok(())
}

impl<const S: usize> Dense<S> {
    /// The dense output of the accepted step of size h from (t, y) to y_new with stages `k`.
    #[inline(always)]
    fn new(
        t: f64,
        h: f64,
        y: &SVector<f64, S>,
        y_new: &SVector<f64, S>,
        k: &[SVector<f64, S>; 7],
    ) -> Self {
        let [k1, _, k3, k4, k5, k6, k7] = *k;
        let dy = y_new - y;
        Dense {
            t,
            h,
            r: [
                *y,
                dy,
                k1 * h - dy,
                dy - k7 * h - (k1 * h - dy),
                (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
            ],
        }
    }
}

/// The stages k1..k7 of one Dormand-Prince step of size h from (t, y), k1 = f(t, y)
/// given, and the 5th-order solution y_new (k7 = f(t + h, y_new), FSAL).
#[inline(always)]
fn trial<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    t: f64,
    y: &SVector<f64, S>,
    k1: SVector<f64, S>,
    h: f64,
) -> (SVector<f64, S>, [SVector<f64, S>; 7]) {
    let y = *y;
    let k2 = sys.rhs(t + C2 * h, &(y + k1 * (A21 * h)));
    let k3 = sys.rhs(t + C3 * h, &(y + (k1 * A31 + k2 * A32) * h));
    let k4 = sys.rhs(t + C4 * h, &(y + (k1 * A41 + k2 * A42 + k3 * A43) * h));
    let k5 = sys.rhs(
        t + C5 * h,
        &(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
    );
    let k6 = sys.rhs(
        t + h,
        &(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
    );
    let y_new = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
    let k7 = sys.rhs(t + h, &y_new);
    (y_new, [k1, k2, k3, k4, k5, k6, k7])
}

/// Write the outputs times[next_out..] that the accepted step ending at `t_new` (state
/// `y_new`, projected) covers, from the dense output (projected too); returns the index
/// of the next output.
#[inline(always)]
fn emit<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    times: &[f64],
    mut next_out: usize,
    t_new: f64,
    y_new: &SVector<f64, S>,
    dense: &Dense<S>,
    out: &mut impl FnMut(usize, f64, &SVector<f64, S>),
) -> usize {
    while next_out < times.len() && times[next_out] <= t_new {
        let ti = times[next_out];
        let yi = if ti == t_new {
            *y_new
        } else {
            let mut yi = dense.eval(ti);
            sys.project(ti, &mut yi);
            yi
        };
        out(next_out, ti, &yi);
        next_out += 1;
    }
    next_out
}

/// Integrate from `times[0]` to `times.last()`, calling `out(i, t_i, y_i)` at every
/// output time. `times` must be ascending and start at the initial time. Kept out of
/// line: whether the step loop is inlined into its caller would otherwise depend on how
/// the crate's monomorphs fall into codegen units, and move its instruction count.
#[inline(never)]
pub fn integrate<const S: usize, F: OdeSystem<S>>(
    sys: &F,
    y0: SVector<f64, S>,
    times: &[f64],
    opts: &Options,
    mut out: impl FnMut(usize, f64, &SVector<f64, S>),
) -> Result<Stats, IntegrateError> {
    check_times(times.first().copied().unwrap_or(f64::NAN), times)?;
    let t0 = times[0];
    let t_end = *times.last().expect("checked non-empty");
    let mut stats = Stats::default();
    out(0, t0, &y0);
    let mut next_out = 1;
    if t_end == t0 {
        return Ok(stats);
    }
    let span = t_end - t0;
    let h_max = if opts.h_max > 0.0 { opts.h_max } else { span };
    let mut t = t0;
    let mut y = y0;
    let mut k1 = sys.rhs(t, &y);
    stats.rhs_evaluations += if opts.h0 > 0.0 { 1 } else { 2 };
    let mut h = if opts.h0 > 0.0 {
        opts.h0
    } else {
        initial_step(sys, t, &y, &k1, span, opts)
    }
    .min(h_max);
    let mut fac_old: f64 = 1e-4;
    let expo1 = 0.2 - opts.beta * 0.75;
    let mut last_rejected = false;
    while next_out < times.len() {
        check_step(&stats, opts, t, h)?;
        let last = t + h >= t_end - 1e-14 * span;
        if last {
            h = t_end - t;
        }
        let (y_new, ks) = trial(sys, t, &y, k1, h);
        stats.rhs_evaluations += 6;
        let [_, _, k3, k4, k5, k6, k7] = ks;
        let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
        let err = error_norm(&e, &y, &y_new, opts);
        if !err.is_finite() {
            if h < 1e-12 * span {
                return Err(IntegrateError::NonFinite { t });
            }
            h *= 0.1;
            stats.rejected += 1;
            last_rejected = true;
            continue;
        }
        // PI step-size control (Hairer's DOPRI5, with facmin 0.2 and facmax 10).
        let fac11 = err.powf(expo1);
        let fac = (fac11 / fac_old.powf(opts.beta) / opts.safety).clamp(0.1, 5.0);
        let mut h_new = h / fac;
        if err <= 1.0 {
            fac_old = err.max(1e-4);
            stats.accepted += 1;
            let dense = Dense::new(t, h, &y, &y_new, &ks);
            let t_new = if last { t_end } else { t + h };
            (y, k1) = accepted(sys, t_new, y_new, k7, &mut stats)?;
            next_out = emit(sys, times, next_out, t_new, &y, &dense, &mut out);
            t = t_new;
            h_new = h_new.min(h_max);
            if last_rejected {
                h_new = h_new.min(h);
            }
            last_rejected = false;
            h = h_new;
        } else {
            h_new = h / (fac11 / opts.safety).min(5.0);
            stats.rejected += 1;
            last_rejected = true;
            h = h_new;
        }
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::test_systems::{Growth, Oscillator};

    #[test]
    fn meets_tolerance_on_oscillator_and_samples_densely() {
        let sys = Oscillator { w: 3.0 };
        let times: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let o = Options {
            rtol: 1e-10,
            atol: 1e-12,
            ..Default::default()
        };
        let mut worst: f64 = 0.0;
        let stats = integrate(&sys, sys.exact(0.0), &times, &o, |_, t, y| {
            worst = worst.max((y - sys.exact(t)).norm());
        })
        .unwrap();
        assert!(worst < 1e-8, "worst sampled error {worst}");
        assert!(stats.accepted < 1000, "{stats:?}");
    }

    #[test]
    fn error_shrinks_with_tolerance_at_fifth_order_rate() {
        // Global error ~ tol^(5/5); steps ~ tol^(-1/5): 100x tighter -> ~2.5x more steps.
        let run = |tol: f64| {
            let mut last = 0.0;
            let s = integrate(
                &Growth,
                SVector::<f64, 1>::new(1.0),
                &[0.0, 10.0],
                &Options {
                    rtol: tol,
                    atol: tol,
                    ..Default::default()
                },
                |_, _, y| last = y[0],
            )
            .unwrap();
            ((last - 10f64.sin().exp()).abs(), s.accepted)
        };
        let (e1, n1) = run(1e-6);
        let (e2, n2) = run(1e-8);
        assert!(e2 < e1 / 20.0, "errors {e1} {e2}");
        let ratio = n2 as f64 / n1 as f64;
        assert!(
            ratio > 2.0 && ratio < 3.2,
            "step ratio {ratio} ({n1}, {n2})"
        );
    }

    #[test]
    fn dense_output_is_fourth_order_accurate() {
        // One large step, compare the dense output mid-step with the exact solution.
        let sys = Oscillator { w: 1.0 };
        let errs: Vec<f64> = [0.2, 0.1]
            .iter()
            .map(|&h| {
                let mut mid = SVector::<f64, 2>::zeros();
                integrate(
                    &sys,
                    sys.exact(0.0),
                    &[0.0, 0.5 * h, h],
                    &Options {
                        h0: h,
                        rtol: 1.0,
                        atol: 1.0,
                        ..Default::default()
                    },
                    |i, _, y| {
                        if i == 1 {
                            mid = *y
                        }
                    },
                )
                .unwrap();
                (mid - sys.exact(0.5 * h)).norm()
            })
            .collect();
        let ratio = errs[0] / errs[1];
        // local error of a 4th-order interpolant is O(h^5): ratio ~ 32
        assert!(ratio > 20.0, "ratio {ratio} ({errs:?})");
    }
}
