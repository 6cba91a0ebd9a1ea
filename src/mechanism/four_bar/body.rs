//! The bodies of the four-bar's index-1 model ([`super::model::FourBarModel`]): the
//! crank and coupler, and the rocker, behind one trait ([`Bodies`]) so that the loop
//! closure, the solve, the projection and the joint forces are written once.
//!
//! - [`Augmented`] (the slider crank's crank-rod body, the slider's mass replaced by the
//!   rocker's inertia J3 about O4): a rigid rocker, coordinates (th1, th2, th3, q);
//! - [`WithRocker`]: the same body followed by the lateral coordinates r_1..r_M of a
//!   flexible rocker (`[rocker.flexible]`), coordinates (th1, th2, th3, q, r).
//!
//! The flexible rocker is a uniform Euler-Bernoulli beam in a floating frame at O4 whose
//! x axis is the chord O4 -> B (angle th3), with pinned-pinned modes phi_j = sin(j pi s /
//! l3), so that B stays on the chord at distance l3 and the loop closure is unchanged.
//! Its material points are at R(th3) (s, v), v = sum phi_j r_j; with rho A uniform, the
//! kinetic energy 1/2 int rho A |r'|^2 ds gives (Shabana, *Dynamics of Multibody
//! Systems*, floating frame of a body pinned to the ground)
//!
//! ```text
//! M33 = J3 + m r.r,  M3r_j = b_j,  Mrr = m I,
//! f3 = -2 th3' m r.r' + g (c.r) sin th3,
//! fr_j = th3'^2 m r_j - k_j r_j - d_j r_j' - g c_j cos th3,
//! ```
//!
//! with the modal mass m = rho A l3 / 2, b_j = int rho A s phi_j ds = rho A l3^2 (-1)^(j+1)
//! / (j pi), c_j = int rho A phi_j ds = rho A l3 (1 - (-1)^j) / (j pi), the stiffness
//! k_j = E I (j pi / l3)^4 l3 / 2 and the modal damping d_j = 2 zeta omega_j m; the strain
//! energy is 1/2 sum k_j r_j^2 and the rocker's elastic gravity potential g (c.r) cos
//! th3. No axial field. With `geometric_stiffening` (default) the chord O4 -> B
//! foreshortens, L3 = l3 - 1/2 r^T G0 r (the inextensible beam's, to second order), in
//! the loop closure: the multipliers then load the rocker along its chord and the
//! constraint force -lambda . dphi/dr = N_B G0 r is the geometric stiffness of the load
//! at B (the distributed axial inertia of the rocker, whose kinematics keep u = 0, is
//! left out).

use super::rig::FlexibleRocker;
use crate::mechanism::augmented::Augmented;
use crate::mechanism::Mechanism;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use std::f64::consts::PI;
use std::sync::Arc;

/// (c, c', c'') of a first moment of mass in a body's frame, each as (x, y).
pub type MomentRates = ([f64; 2], [f64; 2], [f64; 2]);

/// What the four-bar model needs of its bodies, for D coordinates.
pub trait Bodies<const D: usize>: Clone + std::fmt::Debug + Send + Sync {
    fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D>;
    /// Generalised forces without the constraint forces and the rocker's rigid gravity.
    fn forces(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D>;
    /// Kinetic energy and potential energy (strain and gravity, without the rocker's
    /// rigid gravity).
    fn energy(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64);
    /// Coupler midpoint deflection from its chord.
    fn w_mid(&self, p: &SVector<f64, D>) -> f64;
    /// The coupler's chord A -> B: its length, gradient, rates, and whether it is l2.
    fn chord(&self, p: &SVector<f64, D>) -> f64;
    fn chord_gradient(&self, p: &SVector<f64, D>) -> SVector<f64, D>;
    fn chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64);
    fn chord_is_rigid(&self) -> bool;
    /// The coupler's first moment of mass and its rates under the nonlinear stiffening
    /// model (exact kinematics); `None` otherwise.
    fn exact_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> Option<MomentRates>;
    /// The rocker's first moment of mass int rho A (s, v) ds in its frame and its rates
    /// (`None`: a rigid rocker, whose centre of mass is at l3 / 2).
    fn rocker_moment_rates(
        &self,
        _p: &SVector<f64, D>,
        _v: &SVector<f64, D>,
        _acc: &SVector<f64, D>,
    ) -> Option<MomentRates> {
        None
    }
    /// The rocker's midpoint deflection from its chord (`None`: rigid).
    fn rocker_w_mid(&self, _p: &SVector<f64, D>) -> Option<f64> {
        None
    }
    /// A foreshortening rocker's chord O4 -> B: its length L3 and gradient (`None`: the
    /// constant l3).
    fn rocker_chord(&self, _p: &SVector<f64, D>) -> Option<(f64, SVector<f64, D>)> {
        None
    }
    /// A foreshortening rocker's chord length L3 alone ([`Bodies::rocker_chord`]'s first
    /// part, without building the gradient; `None`: the constant l3).
    fn rocker_chord_length(&self, _p: &SVector<f64, D>) -> Option<f64> {
        None
    }
    /// L3' and the part of L3'' that is not its gradient times p''.
    fn rocker_chord_rates(&self, _p: &SVector<f64, D>, _v: &SVector<f64, D>) -> (f64, f64) {
        (0.0, 0.0)
    }
    /// Elastic coordinates of the coupler (lateral, then axial) and of the rocker.
    fn elastic(&self) -> (usize, usize);
}

impl<const D: usize, const S: usize> Bodies<D> for Augmented<D, S> {
    #[inline]
    fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        Augmented::mass_matrix(self, p)
    }
    #[inline]
    fn forces(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        Augmented::forces(self, t, p, v)
    }
    fn energy(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        Augmented::energy(self, p, v)
    }
    fn w_mid(&self, p: &SVector<f64, D>) -> f64 {
        Augmented::w_mid(self, p)
    }
    #[inline]
    fn chord(&self, p: &SVector<f64, D>) -> f64 {
        Augmented::chord(self, p)
    }
    #[inline]
    fn chord_gradient(&self, p: &SVector<f64, D>) -> SVector<f64, D> {
        Augmented::chord_gradient(self, p)
    }
    #[inline]
    fn chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        Augmented::chord_rates(self, p, v)
    }
    #[inline]
    fn chord_is_rigid(&self) -> bool {
        Augmented::chord_is_rigid(self)
    }
    fn exact_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> Option<MomentRates> {
        self.exact().map(|e| e.first_moment_rates(p, v, acc))
    }
    fn elastic(&self) -> (usize, usize) {
        (D - 3, 0)
    }
}

/// The crank-coupler body on plain slices, whatever its size (so that [`WithRocker`]
/// needs no second size parameter).
trait SliceBody: std::fmt::Debug + Send + Sync {
    fn mass(&self, p: &[f64]) -> DMatrix<f64>;
    fn forces(&self, t: f64, p: &[f64], v: &[f64]) -> DVector<f64>;
    fn energy(&self, p: &[f64], v: &[f64]) -> (f64, f64);
    fn w_mid(&self, p: &[f64]) -> f64;
    fn chord(&self, p: &[f64]) -> f64;
    fn chord_gradient(&self, p: &[f64]) -> DVector<f64>;
    fn chord_rates(&self, p: &[f64], v: &[f64]) -> (f64, f64);
    fn chord_is_rigid(&self) -> bool;
    fn exact_moment_rates(&self, p: &[f64], v: &[f64], acc: &[f64]) -> Option<MomentRates>;
}

fn sv<const D: usize>(x: &[f64]) -> SVector<f64, D> {
    SVector::from_column_slice(&x[..D])
}

impl<const D: usize, const S: usize> SliceBody for Augmented<D, S> {
    fn mass(&self, p: &[f64]) -> DMatrix<f64> {
        let m = Augmented::mass_matrix(self, &sv(p));
        DMatrix::from_column_slice(D, D, m.as_slice())
    }
    fn forces(&self, t: f64, p: &[f64], v: &[f64]) -> DVector<f64> {
        DVector::from_column_slice(Augmented::forces(self, t, &sv(p), &sv(v)).as_slice())
    }
    fn energy(&self, p: &[f64], v: &[f64]) -> (f64, f64) {
        Augmented::energy(self, &sv(p), &sv(v))
    }
    fn w_mid(&self, p: &[f64]) -> f64 {
        Augmented::w_mid(self, &sv(p))
    }
    fn chord(&self, p: &[f64]) -> f64 {
        Augmented::chord(self, &sv(p))
    }
    fn chord_gradient(&self, p: &[f64]) -> DVector<f64> {
        DVector::from_column_slice(Augmented::chord_gradient(self, &sv(p)).as_slice())
    }
    fn chord_rates(&self, p: &[f64], v: &[f64]) -> (f64, f64) {
        Augmented::chord_rates(self, &sv(p), &sv(v))
    }
    fn chord_is_rigid(&self) -> bool {
        Augmented::chord_is_rigid(self)
    }
    fn exact_moment_rates(&self, p: &[f64], v: &[f64], acc: &[f64]) -> Option<MomentRates> {
        self.exact()
            .map(|e| e.first_moment_rates(&sv(p), &sv(v), &sv(acc)))
    }
}

/// The crank-coupler body of `mech` on slices, for its coordinate count.
fn slice_body(mech: &Mechanism) -> Arc<dyn SliceBody> {
    macro_rules! sized {
        ($($d:literal => $s:literal),+) => {
            match mech.dofs() {
                $($d => Arc::new(Augmented::<$d, $s>::new(mech)),)+
                other => unreachable!("validated coupler coordinates: {other}"),
            }
        };
    }
    sized!(4 => 8, 5 => 10, 6 => 12, 7 => 14, 8 => 16, 9 => 18, 10 => 20, 11 => 22,
        12 => 24, 13 => 26)
}

/// Modal data of a flexible rocker (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RockerModes {
    /// Modal mass m = rho A l3 / 2.
    pub mass: f64,
    /// First moment of the straight rocker about O4, int rho A s ds = rho A l3^2 / 2.
    pub first_moment: f64,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub k: Vec<f64>,
    pub damping: Vec<f64>,
    /// phi_j(l3 / 2).
    pub mid: Vec<f64>,
    /// Natural frequencies omega_j (rad/s), pinned-pinned.
    pub omega: Vec<f64>,
    pub gravity: f64,
    pub l3: f64,
    /// With geometric stiffening, the foreshortening weights a_j = (j pi)^2 / (4 l3) of
    /// L3 = l3 - sum a_j r_j^2 (1/2 r^T G0 r, G0_jj = int phi_j'^2 ds).
    pub shortening: Option<Vec<f64>>,
}

impl RockerModes {
    /// The modes of a rocker of length `l3` and mass per length `rho_a`.
    pub fn new(f: &FlexibleRocker, l3: f64, rho_a: f64, gravity: f64) -> Self {
        let ei = f.youngs_modulus * f.second_moment;
        let mass = 0.5 * rho_a * l3;
        let js: Vec<f64> = (1..=f.lateral_modes).map(|j| j as f64).collect();
        let sign = |j: f64| if j as usize % 2 == 1 { 1.0 } else { -1.0 };
        let omega: Vec<f64> = js
            .iter()
            .map(|&j| (j * PI / l3).powi(2) * (ei / rho_a).sqrt())
            .collect();
        Self {
            mass,
            first_moment: 0.5 * rho_a * l3 * l3,
            b: js
                .iter()
                .map(|&j| rho_a * l3 * l3 * sign(j) / (j * PI))
                .collect(),
            c: js
                .iter()
                .map(|&j| rho_a * l3 * (1.0 + sign(j)) / (j * PI))
                .collect(),
            k: js
                .iter()
                .map(|&j| ei * (j * PI / l3).powi(4) * 0.5 * l3)
                .collect(),
            damping: omega
                .iter()
                .map(|w| 2.0 * f.damping_ratio * w * mass)
                .collect(),
            mid: js.iter().map(|&j| (0.5 * j * PI).sin()).collect(),
            omega,
            gravity,
            l3,
            shortening: f
                .geometric_stiffening
                .then(|| js.iter().map(|&j| (j * PI).powi(2) / (4.0 * l3)).collect()),
        }
    }
}

/// The crank-coupler body followed by a flexible rocker's coordinates.
#[derive(Debug, Clone)]
pub struct WithRocker<const D: usize> {
    body: Arc<dyn SliceBody>,
    /// Coordinates of the body (th1, th2, th3, q): the rocker's start here.
    at: usize,
    rocker: RockerModes,
}

impl<const D: usize> WithRocker<D> {
    /// `plain` is the crank-coupler body (`simulate::body_mechanism`, with J3 = rho A
    /// l3^3 / 3), and D its coordinates plus the rocker's modes.
    pub fn new(plain: &Mechanism, rocker: RockerModes) -> Self {
        assert_eq!(plain.dofs() + rocker.modes(), D, "four-bar size mismatch");
        Self {
            body: slice_body(plain),
            at: plain.dofs(),
            rocker,
        }
    }

    fn r<'a>(&self, x: &'a SVector<f64, D>) -> &'a [f64] {
        &x.as_slice()[self.at..]
    }

    fn head<'a>(&self, x: &'a SVector<f64, D>) -> &'a [f64] {
        &x.as_slice()[..self.at]
    }

    fn embed(&self, v: &DVector<f64>) -> SVector<f64, D> {
        let mut out = SVector::<f64, D>::zeros();
        out.rows_mut(0, self.at).copy_from(v);
        out
    }
}

impl RockerModes {
    /// Number of lateral modes.
    pub fn modes(&self) -> usize {
        self.k.len()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl<const D: usize> Bodies<D> for WithRocker<D> {
    fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        let mut m = SMatrix::<f64, D, D>::zeros();
        m.view_mut((0, 0), (self.at, self.at))
            .copy_from(&self.body.mass(self.head(p)));
        let (ro, r) = (&self.rocker, self.r(p));
        m[(2, 2)] += ro.mass * dot(r, r);
        for (j, &b) in ro.b.iter().enumerate() {
            let i = self.at + j;
            m[(2, i)] = b;
            m[(i, 2)] = b;
            m[(i, i)] = ro.mass;
        }
        m
    }

    fn forces(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        let mut f = self.embed(&self.body.forces(t, self.head(p), self.head(v)));
        let (ro, r, rd) = (&self.rocker, self.r(p), self.r(v));
        let (s3, c3) = p[2].sin_cos();
        let w3 = v[2];
        f[2] += -2.0 * w3 * ro.mass * dot(r, rd) + ro.gravity * dot(&ro.c, r) * s3;
        for j in 0..r.len() {
            f[self.at + j] = w3 * w3 * ro.mass * r[j]
                - ro.k[j] * r[j]
                - ro.damping[j] * rd[j]
                - ro.gravity * ro.c[j] * c3;
        }
        f
    }

    fn energy(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        let (kin, pot) = self.body.energy(self.head(p), self.head(v));
        let (ro, r, rd) = (&self.rocker, self.r(p), self.r(v));
        let w3 = v[2];
        let kin_r = 0.5
            * (w3 * w3 * ro.mass * dot(r, r) + 2.0 * w3 * dot(&ro.b, rd) + ro.mass * dot(rd, rd));
        let strain: f64 = ro.k.iter().zip(r).map(|(k, x)| 0.5 * k * x * x).sum();
        let grav = ro.gravity * dot(&ro.c, r) * p[2].cos();
        (kin + kin_r, pot + strain + grav)
    }

    fn w_mid(&self, p: &SVector<f64, D>) -> f64 {
        self.body.w_mid(self.head(p))
    }

    fn chord(&self, p: &SVector<f64, D>) -> f64 {
        self.body.chord(self.head(p))
    }

    fn chord_gradient(&self, p: &SVector<f64, D>) -> SVector<f64, D> {
        self.embed(&self.body.chord_gradient(self.head(p)))
    }

    fn chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        self.body.chord_rates(self.head(p), self.head(v))
    }

    fn chord_is_rigid(&self) -> bool {
        self.body.chord_is_rigid()
    }

    fn exact_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> Option<MomentRates> {
        self.body
            .exact_moment_rates(self.head(p), self.head(v), self.head(acc))
    }

    fn rocker_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> Option<MomentRates> {
        let ro = &self.rocker;
        let (r, rd, rdd) = (self.r(p), self.r(v), self.r(acc));
        Some((
            [ro.first_moment, dot(&ro.c, r)],
            [0.0, dot(&ro.c, rd)],
            [0.0, dot(&ro.c, rdd)],
        ))
    }

    fn rocker_w_mid(&self, p: &SVector<f64, D>) -> Option<f64> {
        Some(dot(&self.rocker.mid, self.r(p)))
    }

    fn rocker_chord(&self, p: &SVector<f64, D>) -> Option<(f64, SVector<f64, D>)> {
        let a = self.rocker.shortening.as_ref()?;
        let r = self.r(p);
        let mut grad = SVector::<f64, D>::zeros();
        let mut short = 0.0;
        for (j, (aj, rj)) in a.iter().zip(r).enumerate() {
            short += aj * rj * rj;
            grad[self.at + j] = -2.0 * aj * rj;
        }
        Some((self.rocker.l3 - short, grad))
    }

    fn rocker_chord_length(&self, p: &SVector<f64, D>) -> Option<f64> {
        let a = self.rocker.shortening.as_ref()?;
        let mut short = 0.0;
        for (aj, rj) in a.iter().zip(self.r(p)) {
            short += aj * rj * rj;
        }
        Some(self.rocker.l3 - short)
    }

    fn rocker_chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        let Some(a) = self.rocker.shortening.as_ref() else {
            return (0.0, 0.0);
        };
        let (r, rd) = (self.r(p), self.r(v));
        let (mut rate, mut rest) = (0.0, 0.0);
        for ((aj, rj), vj) in a.iter().zip(r).zip(rd) {
            rate -= 2.0 * aj * rj * vj;
            rest -= 2.0 * aj * vj * vj;
        }
        (rate, rest)
    }

    fn elastic(&self) -> (usize, usize) {
        (self.at - 3, self.rocker.modes())
    }
}
