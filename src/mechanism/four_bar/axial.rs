//! Axial force N(s, t) in the four-bar's coupler for geometric stiffening
//! (`coupler.stiffening = "rigid"`), the four-bar's counterpart of the slider crank's
//! `axial_force`: the quasi-static axial equilibrium of the coupler moving as a rigid
//! body with the driven rigid four-bar's kinematics (`kinematics`).
//!
//! - Along the coupler, as for the rod: dN/ds = rho A (a_A . e1 - th2'^2 s + g sin th2)
//!   (`axial_force::along_rod`), e1 = (cos th2, sin th2), a_A the crank-pin acceleration.
//! - The force F_B of the rocker on the coupler at B has two unknown components, fixed by
//!   two moment balances:
//!   - the coupler about A: l2 (e1 x F_B) = J2 th2'' + S2 (e1 x a_A) + S2 g cos th2;
//!   - the rocker about O4 (it carries -F_B at B): l3 (e3 x F_B) = -(J3 th3'' +
//!     g m3 l3 / 2 cos th3), e3 = (cos th3, sin th3).
//!
//!   The 2 x 2 system has determinant sin(th3 - th2), nonzero away from a toggle.
//! - End value N(l2) = F_B . e1 (tension positive).
//!
//! The geometric stiffness is K_g = sum_j n_j G^j with N(s) = n0 + n1 s + n2 s^2 and
//! G^j = int s^j phi_i' phi_j' ds (`shape::RodShape::geometric`), as for the rod
//! (Wallrapp & Schwertassek, Int. J. Numer. Meth. Eng. 32, 1991).

use super::kinematics::State;
use crate::mechanism::axial_force::along_rod;

/// Data the coupler's axial-force polynomial needs (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplerLoad {
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    /// rho A of the coupler (kg/m).
    pub rho_a: f64,
    /// Coupler inertia about the crank pin A (kg m^2).
    pub j2: f64,
    /// First moment of the coupler mass about A, m2 l2 / 2 (kg m).
    pub s2: f64,
    /// Rocker mass (kg) and inertia about O4 (kg m^2).
    pub m3: f64,
    pub j3: f64,
    /// Gravity along -y (m/s^2).
    pub g: f64,
}

/// The rigid four-bar's motion as [`CouplerLoad`] reads it: the sines and cosines of
/// th1, th2, th3, their rates and accelerations (the reduced equations have these
/// without the angles themselves).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub sin: [f64; 3],
    pub cos: [f64; 3],
    pub rate: [f64; 3],
    pub acceleration: [f64; 3],
}

impl Motion {
    /// The motion of the rigid state `k`.
    pub fn of(k: &State) -> Self {
        let (s1, c1) = k.th1.sin_cos();
        let (s2, c2) = k.th2.sin_cos();
        let (s3, c3) = k.th3.sin_cos();
        Self {
            sin: [s1, s2, s3],
            cos: [c1, c2, c3],
            rate: [k.dth1, k.dth2, k.dth3],
            acceleration: [k.ddth1, k.ddth2, k.ddth3],
        }
    }
}

impl CouplerLoad {
    /// The force (x, y) of the rocker on the coupler at B in the rigid motion `k`.
    pub fn pin_force(&self, k: &State) -> [f64; 2] {
        self.pin_force_of(&Motion::of(k))
    }

    /// [`CouplerLoad::pin_force`] of a [`Motion`].
    pub fn pin_force_of(&self, k: &Motion) -> [f64; 2] {
        let ([s1, s2, s3], [c1, c2, c3]) = (k.sin, k.cos);
        let (ax, ay) = self.crank_pin_acceleration(k, s1, c1);
        let cross = c2 * ay - s2 * ax; // e1 x a_A
        let v = (self.j2 * k.acceleration[1] + self.s2 * cross + self.s2 * self.g * c2) / self.l2;
        let w = -(self.j3 * k.acceleration[2] + 0.5 * self.g * self.m3 * self.l3 * c3) / self.l3;
        // [-s2, c2; -s3, c3] F = (v, w)
        let det = c2 * s3 - s2 * c3;
        [(v * c3 - c2 * w) / det, (s3 * v - s2 * w) / det]
    }

    /// Coefficients [n0, n1, n2] of N(s) = n0 + n1 s + n2 s^2 (N, N/m, N/m^2).
    pub fn coefficients(&self, k: &State) -> [f64; 3] {
        self.coefficients_of(&Motion::of(k))
    }

    /// [`CouplerLoad::coefficients`] of a [`Motion`].
    pub fn coefficients_of(&self, k: &Motion) -> [f64; 3] {
        let (s1, c1) = (k.sin[0], k.cos[0]);
        let (s2, c2) = (k.sin[1], k.cos[1]);
        let (ax, ay) = self.crank_pin_acceleration(k, s1, c1);
        let [fx, fy] = self.pin_force_of(k);
        let n_end = fx * c2 + fy * s2;
        along_rod(
            self.rho_a,
            self.l2,
            ax * c2 + ay * s2 + self.g * s2,
            k.rate[1],
            n_end,
        )
    }

    /// a_A = l1 (th1'' e_perp - th1'^2 e_crank).
    fn crank_pin_acceleration(&self, k: &Motion, s1: f64, c1: f64) -> (f64, f64) {
        let w2 = k.rate[0] * k.rate[0];
        (
            -self.l1 * (w2 * c1 + k.acceleration[0] * s1),
            -self.l1 * (w2 * s1 - k.acceleration[0] * c1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::four_bar::{Branch, Geometry};

    fn load(g: &Geometry, gravity: f64) -> CouplerLoad {
        let rho_a = 0.11246;
        let m2 = rho_a * g.l2;
        let m3 = rho_a * g.l3;
        CouplerLoad {
            l1: g.l1,
            l2: g.l2,
            l3: g.l3,
            rho_a,
            j2: m2 * g.l2 * g.l2 / 3.0,
            s2: m2 * g.l2 / 2.0,
            m3,
            j3: m3 * g.l3 * g.l3 / 3.0,
            g: gravity,
        }
    }

    /// Newton's law for the rigid coupler: the pin forces at A and B, gravity and the
    /// axial force at A agree. The force at A follows from the coupler's momentum
    /// balance m2 a_G = F_A + F_B - m2 g e_y; the axial force there is -F_A . e1 (the
    /// crank pulls the coupler towards itself in tension), which must equal N(0).
    #[test]
    fn end_values_balance_the_coupler() {
        let g = Geometry {
            l0: 0.254,
            l1: 0.1524,
            l2: 0.3048,
            l3: 0.3048,
        };
        for gravity in [0.0, 9.81] {
            let cl = load(&g, gravity);
            for i in 0..12 {
                let th1 = std::f64::consts::TAU * i as f64 / 12.0;
                let k = g.state(th1, 52.36, 3.0, Branch::Open).unwrap();
                let (s1, c1) = th1.sin_cos();
                let (s2, c2) = k.th2.sin_cos();
                let (ax, ay) = cl.crank_pin_acceleration(&Motion::of(&k), s1, c1);
                let h = 0.5 * g.l2;
                let agx = ax + h * (-s2 * k.ddth2 - c2 * k.dth2 * k.dth2);
                let agy = ay + h * (c2 * k.ddth2 - s2 * k.dth2 * k.dth2);
                let m2 = cl.rho_a * g.l2;
                let fb = cl.pin_force(&k);
                let fa = [m2 * agx - fb[0], m2 * agy - fb[1] + m2 * gravity];
                let [n0, n1, n2] = cl.coefficients(&k);
                let scale = fb[0].hypot(fb[1]).max(1e-3);
                assert!(((n0 + fa[0] * c2 + fa[1] * s2) / scale).abs() < 1e-12);
                let end = n0 + n1 * g.l2 + n2 * g.l2 * g.l2;
                assert!(((end - (fb[0] * c2 + fb[1] * s2)) / scale).abs() < 1e-12);
            }
        }
    }

    /// The pin force at B against the engine's multipliers in the rigid limit (coupler
    /// 1e6 x stiffer, lightly damped): an independent route (Lagrange multipliers of the
    /// full model) to the same force, with gravity, over one crank turn.
    #[test]
    fn pin_force_is_the_rigid_limit_of_the_multipliers() {
        use crate::mechanism::four_bar::{model, simulate, FourBarRig};
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/experiments/rigs/four-bar.toml"
        );
        let mut rig =
            FourBarRig::load(std::path::Path::new(path), &["gravity=9.81".into()]).unwrap();
        rig.coupler.youngs_modulus *= 1e6;
        rig.coupler.lateral_modes = 1;
        rig.coupler.axial = false;
        rig.coupler.geometric_stiffening = false;
        rig.coupler.damping_ratio = 0.05;
        rig.simulation.t_end = 0.12;
        rig.simulation.samples = 361;
        rig.simulation.substeps = 128;
        let traj = simulate(&rig).unwrap();
        let body = simulate::body_mechanism(&rig);
        let cl = model::coupler_load(&body, &simulate::links(&rig, &body));
        let g = rig.geometry();
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for s in traj.samples.iter().skip(20) {
            let th1 = rig.drive.theta0 + rig.drive.omega * s.t;
            let k = g
                .state(th1, rig.drive.omega, 0.0, rig.initial.branch)
                .unwrap();
            let f = cl.pin_force(&k);
            let b = s.forces.b;
            worst = worst.max((f[0] - b[0]).abs()).max((f[1] - b[1]).abs());
            scale = scale.max(f[0].hypot(f[1]));
        }
        assert!(scale > 1.0, "a force worth comparing: {scale} N");
        assert!(worst < 1e-3 * scale, "pin force gap {worst} N of {scale} N");
    }
}
