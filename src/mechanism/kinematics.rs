//! Closed-form kinematics of the rigid slider-crank with a driven crank
//! theta1 = theta0 + omega t (paper eq. 5 with the rod's far end on the x-axis):
//! l1 sin th1 + l2 sin th2 = 0, x = l1 cos th1 + l2 cos th2 (assembly with x > 0).

use crate::lanes::Real;

/// Rigid-mechanism state at one instant (of one design, or of several in lanes:
/// `crate::lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidState<R = f64> {
    pub th1: R,
    pub dth1: R,
    pub ddth1: R,
    pub dth2: R,
    pub ddth2: R,
    pub x: R,
    pub dx: R,
    pub ddx: R,
    pub sin1: R,
    pub cos1: R,
    pub sin2: R,
    pub cos2: R,
}

impl RigidState {
    /// Rod angle theta2 in (-pi/2, pi/2).
    pub fn th2(&self) -> f64 {
        self.sin2.atan2(self.cos2)
    }
}

/// Slider-crank with crank length `l1` and rod length `l2` (l1 < l2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderCrank<R = f64> {
    pub l1: R,
    pub l2: R,
}

impl SliderCrank {
    /// Positions, velocities and accelerations for crank angle, speed and acceleration.
    #[inline]
    pub fn state(&self, th1: f64, dth1: f64, ddth1: f64) -> RigidState {
        let (sin1, cos1) = th1.sin_cos();
        self.state_from(th1, sin1, cos1, dth1, ddth1)
    }

    /// Driven crank at constant speed.
    #[inline]
    pub fn driven(&self, theta0: f64, omega: f64, t: f64) -> RigidState {
        self.state(theta0 + omega * t, omega, 0.0)
    }
}

impl<R: Real> SliderCrank<R> {
    /// As [`SliderCrank::state`], with sin and cos of the crank angle given.
    #[inline(always)]
    pub fn state_from(&self, th1: R, sin1: R, cos1: R, dth1: R, ddth1: R) -> RigidState<R> {
        let r = self.l1 / self.l2;
        let sin2 = -r * sin1;
        let cos2 = (R::splat(1.0) - sin2 * sin2).sqrt();
        // d/dt (l1 sin th1 + l2 sin th2) = 0
        let dth2 = -r * cos1 * dth1 / cos2;
        // d2/dt2: l1 (c1 dd1 - s1 d1^2) + l2 (c2 dd2 - s2 d2^2) = 0
        let ddth2 = (r * (sin1 * dth1 * dth1 - cos1 * ddth1) + sin2 * dth2 * dth2) / cos2;
        let x = self.l1 * cos1 + self.l2 * cos2;
        let dx = -self.l1 * sin1 * dth1 - self.l2 * sin2 * dth2;
        let ddx = -self.l1 * (cos1 * dth1 * dth1 + sin1 * ddth1)
            - self.l2 * (cos2 * dth2 * dth2 + sin2 * ddth2);
        RigidState {
            th1,
            dth1,
            ddth1,
            dth2,
            ddth2,
            x,
            dx,
            ddx,
            sin1,
            cos1,
            sin2,
            cos2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let sc = SliderCrank { l1: 0.05, l2: 0.35 };
        let (th0, w) = (0.3, 300.0);
        let h = 1e-7;
        for &t in &[0.0, 0.0031, 0.017] {
            let s = sc.driven(th0, w, t);
            let (p, m) = (sc.driven(th0, w, t + h), sc.driven(th0, w, t - h));
            let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
            assert!((fd(p.th2(), m.th2()) - s.dth2).abs() < 1e-5 * s.dth2.abs().max(1.0));
            assert!((fd(p.dth2, m.dth2) - s.ddth2).abs() < 1e-4 * s.ddth2.abs().max(1.0));
            assert!((fd(p.x, m.x) - s.dx).abs() < 1e-6 * s.dx.abs().max(1.0));
            assert!((fd(p.dx, m.dx) - s.ddx).abs() < 1e-4 * s.ddx.abs().max(1.0));
            // loop closure
            assert!((sc.l1 * s.sin1 + sc.l2 * s.sin2).abs() < 1e-15);
        }
    }
}
