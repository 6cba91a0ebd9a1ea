//! Index-1 equations of motion of the flexible four-bar (Lagrange's equations with
//! multipliers, as the paper's eqs. 1-5 for the slider crank):
//!
//! ```text
//! [ M(p)  G(p)^T ] [ p''    ]   [ f(t, p, p') ]
//! [ G(p)  0      ] [ lambda ] = [ gamma(p, p') ]
//! ```
//!
//! Coordinates p = (th1, th2, th3, q_1..q_N): crank angle, angle of the coupler's chord
//! (its floating frame's x axis, from the crank pin A to the rocker pin B), rocker angle,
//! and the coupler's lateral elastic coordinates (pinned-pinned sine modes, `shape`), so
//! that B stays at distance l2 from A on the frame's x axis.
//!
//! Kinetic and strain energy of crank and coupler are exactly the slider crank's
//! (crank pivoted at the origin, coupler in a floating frame at the crank pin): M, f and
//! the energy are those of [`Augmented`], called with the slider's translational inertia
//! M33 = m3 replaced by the rocker's rotational inertia J3 about O4 (the slider's
//! coordinate x carried no other term). The rocker adds its gravity force
//! -g m3 l3 / 2 cos th3 and potential g m3 l3 / 2 sin th3.
//!
//! Constraints (the loop closure of `kinematics` and the drive), with L(q) the chord
//! A -> B (l2, or l2 - c(q) under the nonlinear stiffening model, see below):
//! phi_1 = l1 cos th1 + L cos th2 - l0 - l3 cos th3,
//! phi_2 = l1 sin th1 + L sin th2 - l3 sin th3,
//! phi_3 = th1 - theta0 - omega t,
//! so G = [[-l1 s1, -L s2, l3 s3, c2 L_q], [l1 c1, L c2, -l3 c3, s2 L_q], [1, 0, 0, 0]]
//! and gamma = (l1 c1 th1'^2 + L c2 th2'^2 + 2 L' s2 th2' - c2 L''_r - l3 c3 th3'^2,
//! l1 s1 th1'^2 + L s2 th2'^2 - 2 L' c2 th2' - s2 L''_r - l3 s3 th3'^2, 0), L''_r the
//! part of L'' not L_q q''. With a rigid chord L = l2 the elastic coordinates do not
//! enter the constraints.
//!
//! Geometric stiffening of the coupler (`coupler.geometric_stiffening`), by the rod's
//! two models:
//! - `"nonlinear"`: the inextensible coupler's foreshortening c(q) = 1/2 q^T G0 q in its
//!   kinematics and in the chord L = l2 - c(q) (`nonlinear::ExactKinematics`); the
//!   multipliers then load the coupler axially and the stiffening follows;
//! - `"rigid"`: K_g(t) q added to the elastic forces, K_g from the quasi-static axial
//!   force of the coupler in the driven rigid four-bar's motion (`axial`).
//!
//! Solved by a Cholesky factorisation of M and the 3 x 3 Schur complement G M^-1 G^T
//! (the slider crank's `augmented::schur_solve`, with its projection, `Index1`),
//! which is singular exactly at a toggle (sin(th2 - th3) = 0): the solve then returns
//! NaNs and the integrator reports a non-finite state; nothing panics.
//!
//! Joint forces follow from the multipliers and Newton's law per body (`JointForces`).

use super::axial::CouplerLoad;
use super::body::Bodies;
use super::kinematics::{Branch, Geometry};
use crate::integrate::OdeSystem;
use crate::mechanism::augmented::{embed, embed_vec, Augmented, Index1, Solved};
use crate::mechanism::Mechanism;
use nalgebra::{SMatrix, SVector, Vector3};

/// Physical data of the four-bar beyond the crank-coupler body model (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Links {
    pub l0: f64,
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    /// Crank mass (centre of mass at l1 / 2).
    pub m1: f64,
    /// Coupler mass (centre of mass of the undeformed coupler at l2 / 2).
    pub m2: f64,
    /// Rocker mass (centre of mass at l3 / 2) and inertia about O4.
    pub m3: f64,
    pub j3: f64,
    pub gravity: f64,
    pub omega: f64,
    pub theta0: f64,
}

/// Joint forces at one instant (N), each as (x, y).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointForces {
    /// Ground on crank at O2.
    pub o2: [f64; 2],
    /// Crank on coupler at A.
    pub a: [f64; 2],
    /// Rocker on coupler at B.
    pub b: [f64; 2],
    /// Ground on rocker at O4.
    pub o4: [f64; 2],
    /// Torque of the drive on the crank (N m): -lambda_3.
    pub drive_torque: f64,
}

/// The rigid-motion geometric stiffness of the coupler: G^0..G^2 embedded, the load
/// data, and the rigid four-bar whose driven motion gives N(s, t).
#[derive(Debug, Clone)]
struct Stiffening<const D: usize> {
    g: [SMatrix<f64, D, D>; 3],
    load: CouplerLoad,
    geometry: Geometry,
    branch: Branch,
}

/// The four-bar with D generalised coordinates (3 + the coupler's elastic ones, + the
/// rocker's with a flexible rocker, `body`) and state size S = 2 D; `B` its bodies.
#[derive(Debug, Clone)]
pub struct FourBarModel<const D: usize, const S: usize, B = Augmented<D, S>> {
    body: B,
    links: Links,
    /// Coupler first moments a, b (elastic part of int rho A (s + u, v) ds), embedded.
    a: SVector<f64, D>,
    b: SVector<f64, D>,
    s2: f64,
    geometric: Option<Stiffening<D>>,
    projection: Option<f64>,
}

/// The coupler's axial-load data of a four-bar body model.
pub(crate) fn coupler_load(body: &Mechanism, links: &Links) -> CouplerLoad {
    CouplerLoad {
        l1: links.l1,
        l2: links.l2,
        l3: links.l3,
        rho_a: body.rho_a,
        j2: body.j2,
        s2: body.s2,
        m3: links.m3,
        j3: links.j3,
        g: links.gravity,
    }
}

impl<const D: usize, const S: usize> FourBarModel<D, S> {
    /// A rigid rocker: `body` must have `m3` = the rocker's inertia J3, and D =
    /// body.dofs(); `branch` is the assembly branch (for the rigid motion of the
    /// `"rigid"` stiffening model).
    pub fn new(body: &Mechanism, links: Links, branch: Branch) -> Self {
        Self::with_bodies(body, links, branch, Augmented::new)
    }
}

impl<const D: usize, const S: usize, B: Bodies<D>> FourBarModel<D, S, B> {
    /// The model on the bodies `make` builds from the crank-coupler body `body` (with
    /// the slider crank's own K_g switched off where the four-bar's applies); the
    /// coupler's coordinates are 3.. of p, any rocker coordinates follow them.
    pub fn with_bodies(
        body: &Mechanism,
        links: Links,
        branch: Branch,
        make: impl FnOnce(&Mechanism) -> B,
    ) -> Self {
        let rigid_kg = body.geometric_stiffening && !body.nonlinear();
        let geometric = rigid_kg.then(|| {
            let g = &body.shape.geometric;
            Stiffening {
                g: [embed(&g[0]), embed(&g[1]), embed(&g[2])],
                load: coupler_load(body, &links),
                geometry: Geometry {
                    l0: links.l0,
                    l1: links.l1,
                    l2: links.l2,
                    l3: links.l3,
                },
                branch,
            }
        });
        // the slider crank's own K_g (its slider's kinematics) must not act
        let mut plain = body.clone();
        if rigid_kg {
            plain.geometric_stiffening = false;
        }
        Self {
            body: make(&plain),
            links,
            a: embed_vec(&body.shape.a),
            b: embed_vec(&body.shape.b),
            s2: body.s2,
            geometric,
            projection: None,
        }
    }

    /// Geometric stiffness K_g(t) of the `"rigid"` model, if enabled (zero where the
    /// rigid four-bar cannot assemble).
    pub fn geometric_stiffness(&self, t: f64) -> Option<SMatrix<f64, D, D>> {
        let st = self.geometric.as_ref()?;
        let l = &self.links;
        let th1 = l.theta0 + l.omega * t;
        let Some(k) = st.geometry.state(th1, l.omega, 0.0, st.branch) else {
            return Some(SMatrix::zeros());
        };
        let [n0, n1, n2] = st.load.coefficients(&k);
        Some(st.g[0] * n0 + st.g[1] * n1 + st.g[2] * n2)
    }

    /// Project onto phi = 0 after a step whose drift exceeds `tolerance`.
    pub fn with_projection(mut self, tolerance: Option<f64>) -> Self {
        self.projection = tolerance;
        self
    }

    pub fn links(&self) -> &Links {
        &self.links
    }

    /// Mass matrix M(p).
    pub fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        self.body.mass_matrix(p)
    }

    /// Generalised forces f(t, p, v) without the constraint forces.
    pub fn forces(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        let mut f = self.body.forces(t, p, v);
        let l = &self.links;
        f[2] -= l.gravity * l.m3 * 0.5 * l.l3 * p[2].cos();
        if let Some(kg) = self.geometric_stiffness(t) {
            f -= kg * p;
        }
        f
    }

    /// Constraint Jacobian G (3 x D).
    pub fn jacobian(&self, p: &SVector<f64, D>) -> SMatrix<f64, 3, D> {
        let l = &self.links;
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (s3, c3) = p[2].sin_cos();
        let len = self.body.chord(p);
        let mut g = SMatrix::<f64, 3, D>::zeros();
        if !self.body.chord_is_rigid() {
            let grad = self.body.chord_gradient(p);
            g.row_mut(0).copy_from(&(grad * c2).transpose());
            g.row_mut(1).copy_from(&(grad * s2).transpose());
        }
        let len3 = match self.body.rocker_chord(p) {
            Some((len3, grad3)) => {
                for k in 3..D {
                    g[(0, k)] -= c3 * grad3[k];
                    g[(1, k)] -= s3 * grad3[k];
                }
                len3
            }
            None => l.l3,
        };
        g[(0, 0)] = -l.l1 * s1;
        g[(0, 1)] = -len * s2;
        g[(0, 2)] = len3 * s3;
        g[(1, 0)] = l.l1 * c1;
        g[(1, 1)] = len * c2;
        g[(1, 2)] = -len3 * c3;
        g[(2, 0)] = 1.0;
        g
    }

    /// gamma of G p'' = gamma.
    pub fn gamma(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64> {
        let l = &self.links;
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (s3, c3) = p[2].sin_cos();
        let (w1, w2, w3) = (v[0] * v[0], v[1] * v[1], v[2] * v[2]);
        let len = self.body.chord(p);
        // a foreshortening rocker: L3 for l3 and its rates' terms (-L3 c3, -L3 s3 in phi)
        let (len3, rocker) = match self.body.rocker_chord_length(p) {
            Some(len3) => {
                let (ld3, ldd3) = self.body.rocker_chord_rates(p, v);
                let cor3 = 2.0 * ld3 * v[2];
                (len3, Some([c3 * ldd3 - cor3 * s3, s3 * ldd3 + cor3 * c3]))
            }
            None => (l.l3, None),
        };
        let mut gamma = if self.body.chord_is_rigid() {
            Vector3::new(
                l.l1 * c1 * w1 + len * c2 * w2 - len3 * c3 * w3,
                l.l1 * s1 * w1 + len * s2 * w2 - len3 * s3 * w3,
                0.0,
            )
        } else {
            let (ld, ldd) = self.body.chord_rates(p, v);
            let cor = 2.0 * ld * v[1];
            Vector3::new(
                l.l1 * c1 * w1 + len * c2 * w2 + cor * s2 - c2 * ldd - len3 * c3 * w3,
                l.l1 * s1 * w1 + len * s2 * w2 - cor * c2 - s2 * ldd - len3 * s3 * w3,
                0.0,
            )
        };
        if let Some([x, y]) = rocker {
            gamma[0] += x;
            gamma[1] += y;
        }
        gamma
    }

    /// Position constraints phi(t, p).
    pub fn constraints(&self, t: f64, p: &SVector<f64, D>) -> Vector3<f64> {
        let l = &self.links;
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (s3, c3) = p[2].sin_cos();
        let len = self.body.chord(p);
        let len3 = self.body.rocker_chord_length(p).unwrap_or(l.l3);
        Vector3::new(
            l.l1 * c1 + len * c2 - l.l0 - len3 * c3,
            l.l1 * s1 + len * s2 - len3 * s3,
            p[0] - l.theta0 - l.omega * t,
        )
    }

    /// Kinetic energy 1/2 v^T M v and potential energy (strain + gravity of all links).
    pub fn energy(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        let (kin, pot) = self.body.energy(p, v);
        let l = &self.links;
        (kin, pot + l.gravity * l.m3 * 0.5 * l.l3 * p[2].sin())
    }

    /// Coupler midpoint deflection from its chord (positive to the chord's left).
    pub fn w_mid(&self, p: &SVector<f64, D>) -> f64 {
        self.body.w_mid(p)
    }

    /// Rocker midpoint deflection from its chord O4 -> B (positive to its left);
    /// `None` for a rigid rocker.
    pub fn rocker_w_mid(&self, p: &SVector<f64, D>) -> Option<f64> {
        self.body.rocker_w_mid(p)
    }

    /// Elastic coordinates of the coupler and of the rocker.
    pub fn elastic(&self) -> (usize, usize) {
        self.body.elastic()
    }

    /// Joint forces from the accelerations and multipliers at (p, v). The constraint
    /// force -G^T lambda puts -(lambda_1, lambda_2) on the coupler at B and +(lambda_1,
    /// lambda_2) on the rocker; the rest is Newton's law per body:
    /// - rocker: m3 a_G3 = F_O4 + (lambda_1, lambda_2) + m3 g_vec;
    /// - coupler: dP/dt = F_A + F_B + m2 g_vec with the momentum P = d/dt (m2 r_A +
    ///   R(th2) (S2 + a.q, b.q)) (the first moments of the floating frame, `shape`);
    /// - crank: m1 a_G1 = F_O2 - F_A + m1 g_vec.
    pub fn joint_forces(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        sol: &Solved<D>,
    ) -> JointForces {
        let l = &self.links;
        let (acc, lam) = (&sol.acc, &sol.lambda);
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (s3, c3) = p[2].sin_cos();
        let (w1, a1) = (v[0], acc[0]);
        let (w2, a2) = (v[1], acc[1]);
        let (w3, a3) = (v[2], acc[2]);
        // rocker: centre of mass at l3 / 2 along e3
        let h3 = 0.5 * l.l3;
        let ag3 = [
            h3 * (-s3 * a3 - c3 * w3 * w3),
            h3 * (c3 * a3 - s3 * w3 * w3),
        ];
        // a flexible rocker: its momentum rate d/dt R(th3) (S3, c.r), as the coupler's
        let dp3 = match self.body.rocker_moment_rates(p, v, acc) {
            Some(m) => momentum_rate([-0.0; 2], (s3, c3), w3, a3, m),
            None => [l.m3 * ag3[0], l.m3 * ag3[1]],
        };
        let o4 = [dp3[0] - lam[0], dp3[1] - lam[1] + l.m3 * l.gravity];
        let b = [-lam[0], -lam[1]];
        // coupler momentum rate: m2 r_A'' + d^2/dt^2 (R c), c = (S2 + a.q, b.q)
        let ra = [
            l.l1 * (-s1 * a1 - c1 * w1 * w1),
            l.l1 * (c1 * a1 - s1 * w1 * w1),
        ];
        let mom = self.first_moment_rates(p, v, acc);
        let dp = momentum_rate([l.m2 * ra[0], l.m2 * ra[1]], (s2, c2), w2, a2, mom);
        let a = [dp[0] - b[0], dp[1] - b[1] + l.m2 * l.gravity];
        // crank: centre of mass at l1 / 2
        let o2 = [
            0.5 * l.m1 * ra[0] + a[0],
            0.5 * l.m1 * ra[1] + a[1] + l.m1 * l.gravity,
        ];
        JointForces {
            o2,
            a,
            b,
            o4,
            drive_torque: -lam[2],
        }
    }

    /// (c, c', c'') with c = (S2 + a.q, b.q) (a = 0 without an axial field). Under the
    /// nonlinear stiffening model c = int rho A (s + u, v) ds by quadrature.
    #[allow(clippy::type_complexity)]
    fn first_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> ([f64; 2], [f64; 2], [f64; 2]) {
        if let Some(m) = self.body.exact_moment_rates(p, v, acc) {
            return m;
        }
        (
            [self.s2 + self.a.dot(p), self.b.dot(p)],
            [self.a.dot(v), self.b.dot(v)],
            [self.a.dot(acc), self.b.dot(acc)],
        )
    }
}

impl<const D: usize, const S: usize, B: Bodies<D>> Index1<D> for FourBarModel<D, S, B> {
    fn drift(&self, t: f64, p: &SVector<f64, D>) -> Vector3<f64> {
        self.constraints(t, p)
    }

    /// G v - nu, nu = (0, 0, omega).
    fn velocity_constraints(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64> {
        self.jacobian(p) * v - Vector3::new(0.0, 0.0, self.links.omega)
    }

    fn system(&self, p: &SVector<f64, D>) -> (SMatrix<f64, D, D>, SMatrix<f64, 3, D>, bool) {
        let g = self.jacobian(p);
        (self.mass_matrix(p), g, true)
    }

    fn solve(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Solved<D> {
        self.solve_with(p, &self.forces(t, p, v), &self.gamma(p, v))
    }
}

impl<const D: usize, const S: usize, B: Bodies<D>> OdeSystem<S> for FourBarModel<D, S, B> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        self.first_order_rhs(t, y)
    }

    fn project(&self, t: f64, y: &mut SVector<f64, S>) -> bool {
        self.first_order_project(self.projection, t, y)
    }
}

/// `base` plus d/dt of R(th) c for a body turning at rate w and acceleration a, with
/// (c, c', c'') its first moment of mass in its frame: R c'' + 2 w R J c' + (a R J - w^2
/// R) c, J = [[0, -1], [1, 0]], summed left to right after `base` (-0.0 for none: -0.0 + x
/// is x to the bit).
fn momentum_rate(
    base: [f64; 2],
    (s, c): (f64, f64),
    w: f64,
    a: f64,
    (m, dm, ddm): super::body::MomentRates,
) -> [f64; 2] {
    let rot = |x: [f64; 2]| [c * x[0] - s * x[1], s * x[0] + c * x[1]];
    let perp = |x: [f64; 2]| [-x[1], x[0]];
    let (t1, t2, t3, t4) = (rot(ddm), rot(perp(dm)), rot(perp(m)), rot(m));
    [
        base[0] + t1[0] + 2.0 * w * t2[0] + a * t3[0] - w * w * t4[0],
        base[1] + t1[1] + 2.0 * w * t2[1] + a * t3[1] - w * w * t4[1],
    ]
}
