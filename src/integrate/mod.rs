//! Time integrators for explicit ODEs y' = f(t, y) on fixed-size state vectors.
//!
//! This module knows nothing about slider cranks: a model implements [`OdeSystem`]
//! and the integrators sample the solution at given output times.
//! - [`rk4`]: classical fixed-step Runge-Kutta of order 4.
//! - [`numerov`]: Numerov's 4th-order two-step method for undamped linear second-order
//!   systems with tabulated coefficients, and its IMEX form with an explicit
//!   perturbation, generic over the number type (`crate::lanes`: one system, or several
//!   in vector lanes; the GA's fast path).
//! - [`dopri5`]: Dormand-Prince 5(4) embedded pair with PI step-size control and the
//!   4th-order dense output of Hairer, Norsett & Wanner, *Solving ODEs I*, sec. II.5-II.6.

pub mod dopri5;
pub mod numerov;
pub mod rk4;

use crate::lanes::Real;
use nalgebra::SVector;
use thiserror::Error;

/// An explicit ODE system of state dimension `S`.
///
/// The right-hand side cannot fail; a model that meets an impossible state returns
/// non-finite values and the adaptive integrator reports it.
pub trait OdeSystem<const S: usize> {
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S>;

    /// Map a state back onto an invariant manifold after an accepted step (coordinate
    /// projection, Hairer-Lubich-Wanner, *Geometric Numerical Integration*, sec. IV.4).
    /// Returns whether `y` changed. Default: no projection.
    fn project(&self, _t: f64, _y: &mut SVector<f64, S>) -> bool {
        false
    }
}

/// The first-order state y = (p, v) of a second-order system (S = 2 D) split into its
/// halves.
#[inline]
pub(crate) fn split<const D: usize, const S: usize>(
    y: &SVector<f64, S>,
) -> (SVector<f64, D>, SVector<f64, D>) {
    (
        y.fixed_rows::<D>(0).into_owned(),
        y.fixed_rows::<D>(D).into_owned(),
    )
}

/// The first-order state y = (p, v) from its halves (`split`'s inverse).
#[inline]
pub fn join<const D: usize, const S: usize>(
    p: &SVector<f64, D>,
    v: &SVector<f64, D>,
) -> SVector<f64, S> {
    let mut y = SVector::<f64, S>::zeros();
    y.fixed_rows_mut::<D>(0).copy_from(p);
    y.fixed_rows_mut::<D>(D).copy_from(v);
    y
}

/// Coefficients of a linear second-order system q'' = force - stiffness q at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearCoefficients<const N: usize> {
    pub force: SVector<f64, N>,
    pub stiffness: nalgebra::SMatrix<f64, N, N>,
}

impl<const N: usize> LinearCoefficients<N> {
    /// Acceleration force - stiffness q.
    #[inline]
    pub fn accel(&self, q: &SVector<f64, N>) -> SVector<f64, N> {
        self.force - self.stiffness * q
    }
}

/// [`LinearCoefficients`] on plain arrays and generic over the number type, so that one
/// code runs one system (`f64`) or several in lanes (`crate::lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear<const N: usize, R = f64> {
    pub force: [R; N],
    /// Row-major: `stiffness[i][j]`.
    pub stiffness: [[R; N]; N],
}

impl<const N: usize, R: Real> Linear<N, R> {
    /// Acceleration force - stiffness q, each row summed over j = 0, 1, ... (the order
    /// of nalgebra's matrix-vector product: the same bits as [`LinearCoefficients::accel`]).
    #[inline(always)]
    pub fn accel(&self, q: &[R; N]) -> [R; N] {
        let mut a = self.force;
        for (i, ai) in a.iter_mut().enumerate() {
            let row = &self.stiffness[i];
            let mut sq = row[0] * q[0];
            for j in 1..N {
                sq += row[j] * q[j];
            }
            *ai -= sq;
        }
        a
    }
}

impl<const N: usize> From<Linear<N>> for LinearCoefficients<N> {
    #[inline(always)]
    fn from(c: Linear<N>) -> Self {
        LinearCoefficients {
            force: SVector::from(c.force),
            stiffness: nalgebra::SMatrix::from_fn(|i, j| c.stiffness[i][j]),
        }
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evaluations: usize,
    /// Accepted steps after which the state was projected.
    pub projections: usize,
}

#[derive(Debug, Clone, Error, PartialEq)]
pub enum IntegrateError {
    #[error("step size underflow at t = {t:e} (h = {h:e})")]
    StepUnderflow { t: f64, h: f64 },
    #[error("more than {max_steps} steps before t = {t:e}")]
    TooManySteps { max_steps: usize, t: f64 },
    #[error("non-finite state at t = {t:e}")]
    NonFinite { t: f64 },
    #[error("output times must be ascending and start at t0")]
    BadOutputTimes,
}

/// Check that `times` starts at `t0` and never decreases.
pub(crate) fn check_times(t0: f64, times: &[f64]) -> Result<(), IntegrateError> {
    let ascending = times.windows(2).all(|w| w[1] >= w[0]);
    if times.is_empty() || times[0] != t0 || !ascending {
        return Err(IntegrateError::BadOutputTimes);
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod test_systems {
    use super::OdeSystem;
    use nalgebra::SVector;

    /// Harmonic oscillator y'' = -w^2 y; exact solution cos(w t) from (1, 0).
    pub struct Oscillator {
        pub w: f64,
    }

    impl OdeSystem<2> for Oscillator {
        fn rhs(&self, _t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
            SVector::<f64, 2>::new(y[1], -self.w * self.w * y[0])
        }
    }

    impl Oscillator {
        pub fn exact(&self, t: f64) -> SVector<f64, 2> {
            SVector::<f64, 2>::new((self.w * t).cos(), -self.w * (self.w * t).sin())
        }
    }

    /// Non-autonomous scalar test y' = cos(t) y, y(0) = 1; exact exp(sin t).
    pub struct Growth;

    impl OdeSystem<1> for Growth {
        fn rhs(&self, t: f64, y: &SVector<f64, 1>) -> SVector<f64, 1> {
            SVector::<f64, 1>::new(t.cos() * y[0])
        }
    }
}
