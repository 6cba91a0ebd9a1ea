//! Reduced (embedded) equations for a driven crank without axial field.
//!
//! The lateral modes vanish at both rod ends, so the loop constraints (paper eq. 5) do not
//! involve the elastic coordinates and the rigid motion is the closed-form slider-crank
//! kinematics (`kinematics`). The elastic rows of the augmented system then decouple
//! from the multipliers (theta1'' = 0, a = su = B = 0 for lateral modes):
//!
//! Me q'' = l1 omega^2 sin(th1 - th2) b - th2'' sv + th2'^2 Me q - (K + K_g(t)) q - D q'
//!          - g cos(th2) b
//!
//! which is exactly the q-block of `augmented` with the rigid accelerations substituted.

use super::axial_force::AxialLoad;
use super::kinematics::{RigidState, SliderCrank};
use super::Mechanism;
use crate::integrate::OdeSystem;
use nalgebra::{SMatrix, SVector};

/// Reduced model with N lateral modes and state size S = 2 N.
#[derive(Debug, Clone)]
pub struct Reduced<const N: usize, const S: usize> {
    sc: SliderCrank,
    omega: f64,
    theta0: f64,
    gravity: f64,
    me_inv: SMatrix<f64, N, N>,
    me: SMatrix<f64, N, N>,
    k: SMatrix<f64, N, N>,
    damp: SMatrix<f64, N, N>,
    b: SVector<f64, N>,
    sv: SVector<f64, N>,
    mid: SVector<f64, N>,
    geometric: Option<([SMatrix<f64, N, N>; 3], AxialLoad)>,
}

fn fixed<const N: usize>(m: &nalgebra::DMatrix<f64>) -> SMatrix<f64, N, N> {
    SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)])
}

fn fixed_vec<const N: usize>(v: &nalgebra::DVector<f64>) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|i, _| v[i])
}

impl<const N: usize, const S: usize> Reduced<N, S> {
    /// Needs a driven crank and no axial field (checked by `Rig::validate`).
    pub fn new(mech: &Mechanism) -> Self {
        let sh = &mech.shape;
        assert!(
            S == 2 * N && N == sh.dofs() && !sh.axial && mech.driven,
            "reduced model misuse"
        );
        let me = fixed::<N>(&sh.mass);
        let geometric = mech.geometric_stiffening.then(|| {
            (
                [
                    fixed::<N>(&sh.geometric[0]),
                    fixed::<N>(&sh.geometric[1]),
                    fixed::<N>(&sh.geometric[2]),
                ],
                mech.axial_load(),
            )
        });
        Self {
            sc: mech.slider_crank(),
            omega: mech.omega,
            theta0: mech.theta0,
            gravity: mech.gravity,
            me_inv: me
                .try_inverse()
                .expect("lateral mass matrix is diagonal positive"),
            me,
            k: fixed::<N>(&sh.stiffness),
            damp: fixed::<N>(&mech.damping),
            b: fixed_vec::<N>(&sh.b),
            sv: fixed_vec::<N>(&sh.sv),
            mid: fixed_vec::<N>(&sh.mid_weights),
            geometric,
        }
    }

    /// Closed-form rigid motion at time t.
    #[inline]
    pub fn rigid(&self, t: f64) -> RigidState {
        self.sc.driven(self.theta0, self.omega, t)
    }

    /// Elastic accelerations for the rigid state `kin` and elastic state (q, q').
    #[inline]
    pub fn acceleration(
        &self,
        kin: &RigidState,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        // sin(th1 - th2) = s1 c2 - c1 s2
        let s12 = kin.sin1 * kin.cos2 - kin.cos1 * kin.sin2;
        let mut stiff = self.k * q + self.damp * qd;
        if let Some((g, load)) = &self.geometric {
            let [n0, n1, n2] = load.coefficients(kin);
            stiff += (g[0] * n0 + g[1] * n1 + g[2] * n2) * q;
        }
        let drive = self.sc.l1 * kin.dth1 * kin.dth1 * s12 - self.gravity * kin.cos2;
        let rhs =
            self.b * drive - self.sv * kin.ddth2 + self.me * q * (kin.dth2 * kin.dth2) - stiff;
        self.me_inv * rhs
    }

    pub fn w_mid(&self, q: &SVector<f64, N>) -> f64 {
        self.mid.dot(q)
    }

    #[inline]
    pub fn split(y: &SVector<f64, S>) -> (SVector<f64, N>, SVector<f64, N>) {
        (
            y.fixed_rows::<N>(0).into_owned(),
            y.fixed_rows::<N>(N).into_owned(),
        )
    }
}

impl<const N: usize, const S: usize> OdeSystem<S> for Reduced<N, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        let (q, qd) = Self::split(y);
        let acc = self.acceleration(&self.rigid(t), &q, &qd);
        let mut dy = SVector::<f64, S>::zeros();
        dy.fixed_rows_mut::<N>(0).copy_from(&qd);
        dy.fixed_rows_mut::<N>(N).copy_from(&acc);
        dy
    }
}
