//! Axial force N(s, t) in the rod for geometric (axial-force) stiffening.
//!
//! N follows from the quasi-static axial equilibrium of the rod moving as a rigid body
//! with the driven slider-crank kinematics (see `kinematics`):
//! - rigid rod acceleration at arclength s, along the rod axis e1:
//!   a_ax(s) = a_A . e1 - th2'^2 s, with a_A the crank-pin acceleration;
//! - axial equilibrium dN/ds = rho A (a_ax(s) + g sin th2) (tension positive);
//! - end condition at the slider pin s = l2 from the slider's horizontal balance, where the
//!   pin force has an axial part N(l2) and a shear part V:
//!   N(l2) cos th2 - V sin th2 = -m3 x'' ;
//! - V from the rod's moment balance about the crank pin:
//!   l2 V = J2 th2'' + S2 (e1 x a_A) + S2 g cos th2, S2 = m2 l2 / 2.
//!
//! The result is a quadratic N(s) = n0 + n1 s + n2 s^2 whose geometric stiffness is
//! K_g = sum_j n_j G^j with G^j = int s^j phi_i' phi_j' ds (`shape::RodShape::geometric`).
//! This is the classical "geometric stiffening" correction of linear floating-frame
//! models (Wallrapp & Schwertassek, Int. J. Numer. Meth. Eng. 32, 1991; Sharf,
//! Multibody Syst. Dyn. 3, 1999): the axial load is computed from rigid-body inertia and
//! fed back as a stiffness on the lateral modes.

use super::kinematics::RigidState;
use crate::lanes::{gather, Real};

/// Data the axial-force polynomial needs (of one design, or of several in lanes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialLoad<R = f64> {
    pub l1: R,
    pub l2: R,
    /// rho A of the rod (kg/m).
    pub rho_a: R,
    /// Rod inertia about the crank-pin end (kg m^2).
    pub j2: R,
    /// First moment of the rod mass about the crank pin, m2 l2 / 2 (kg m).
    pub s2: R,
    /// Slider mass (kg).
    pub m3: R,
    /// Gravity along -y (m/s^2).
    pub g: R,
}

impl<R: Real> AxialLoad<R> {
    /// The designs `parts` in lanes.
    pub fn gather(parts: &[&AxialLoad]) -> Self {
        AxialLoad {
            l1: gather(parts, |p| p.l1),
            l2: gather(parts, |p| p.l2),
            rho_a: gather(parts, |p| p.rho_a),
            j2: gather(parts, |p| p.j2),
            s2: gather(parts, |p| p.s2),
            m3: gather(parts, |p| p.m3),
            g: gather(parts, |p| p.g),
        }
    }

    /// Coefficients [n0, n1, n2] of N(s) = n0 + n1 s + n2 s^2 (N, N/m, N/m^2).
    #[inline(always)]
    pub fn coefficients(&self, k: &RigidState<R>) -> [R; 3] {
        // crank-pin acceleration a_A = l1 (th1'' e_perp - th1'^2 e_crank)
        let w2 = k.dth1 * k.dth1;
        let ax = -self.l1 * (w2 * k.cos1 + k.ddth1 * k.sin1);
        let ay = -self.l1 * (w2 * k.sin1 - k.ddth1 * k.cos1);
        let a_axial = ax * k.cos2 + ay * k.sin2; // a_A . e1
        let cross = k.cos2 * ay - k.sin2 * ax; // e1 x a_A
        let shear = (self.j2 * k.ddth2 + self.s2 * cross + self.s2 * self.g * k.cos2) / self.l2;
        let n_end = (shear * k.sin2 - self.m3 * k.ddx) / k.cos2;
        along_rod(
            self.rho_a,
            self.l2,
            a_axial + self.g * k.sin2,
            k.dth2,
            n_end,
        )
    }
}

/// [n0, n1, n2] of N(s) = N(l2) - int_s^l2 rho A (a_ax(s) + g sin th2) ds, the axial
/// equilibrium of a rigidly moving rod of length `l2` with a_ax(s) = a_A . e1 - th2'^2 s:
/// `axial` = a_A . e1 + g sin th2, `dth2` = th2', `n_end` = N(l2) (tension positive).
/// Shared by the slider crank's rod and the four-bar's coupler, which differ only in the
/// end force.
#[inline(always)]
pub(crate) fn along_rod<R: Real>(rho_a: R, l2: R, axial: R, dth2: R, n_end: R) -> [R; 3] {
    let lin = rho_a * axial;
    let quad = rho_a * -0.5 * dth2 * dth2;
    let n0 = n_end - lin * l2 - quad * l2 * l2;
    [n0, lin, quad]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::kinematics::SliderCrank;

    /// At theta1 = 0 the shear vanishes and the slider is pulled by the rod:
    /// N(l2) = -m3 x'' and N(0) adds the rod's own inertia.
    #[test]
    fn dead_centre_values() {
        let (l1, l2, w) = (0.05, 0.35, 300.0);
        let rho_a = 7870.0 * 6.4e-5;
        let m2 = rho_a * l2;
        let load = AxialLoad {
            l1,
            l2,
            rho_a,
            j2: m2 * l2 * l2 / 3.0,
            s2: m2 * l2 / 2.0,
            m3: m2 / 2.0,
            g: 0.0,
        };
        let k = SliderCrank { l1, l2 }.driven(0.0, w, 0.0);
        let [n0, n1, n2] = load.coefficients(&k);
        let n_at = |s: f64| n0 + n1 * s + n2 * s * s;
        let ddx = -l1 * w * w - l2 * (l1 * w / l2).powi(2);
        assert!((n_at(l2) - (-m2 / 2.0 * ddx)).abs() < 1e-9);
        // dN/ds = rho A a_ax = rho A (-l1 w^2 - th2'^2 s)
        let th2d2 = (l1 * w / l2).powi(2);
        assert!((n1 - rho_a * (-l1 * w * w)).abs() < 1e-9);
        assert!((n2 + 0.5 * rho_a * th2d2).abs() < 1e-12);
        assert!(n_at(0.0) > n_at(l2) && n_at(l2) > 0.0);
    }
}
