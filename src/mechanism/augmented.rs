//! Index-1 augmented equations of motion (paper eqs. 1-5):
//!
//! ```text
//! [ M(p)  G(p)^T ] [ p''    ]   [ f(t, p, p') ]
//! [ G(p)  0      ] [ lambda ] = [ gamma(p, p') ]
//! ```
//!
//! from the Lagrangian of the crank (inertia J1 about the pivot), the rod (continuum
//! kinetic energy 1/2 int rho A |r_dot|^2 ds with r = r_A + R(theta2) (s + u, v), plus
//! strain energy 1/2 q^T K q) and the slider (1/2 m3 x'^2). Constraints, in the order of
//! the Simeon benchmark: phi_1 = l1 sin th1 + (l2 + u_e) sin th2, phi_2 = x - l1 cos th1
//! - (l2 + u_e) cos th2, phi_3 = th1 - theta0 - omega t (driven crank only).
//!
//! With c = cos(th1 - th2), s = sin(th1 - th2), P = S2 + a.q, the mass matrix is
//! M11 = J1 + m2 l1^2, M12 = l1 (c P + s b.q), M1q = l1 (-s a + c b), M22 = J2 + 2 su.q +
//! q^T Me q, M2q = sv + B^T q, M33 = m3, Mqq = Me; and the forces are
//! f1 = l1 th2'^2 (-s P + c b.q) - 2 l1 th2' (c a.q' + s b.q'),
//! f2 = l1 th1'^2 (s P - c b.q) - 2 th2' (su.q' + q'^T Me q),
//! fq = l1 th1'^2 (c a + s b) + th2'^2 (su + Me q) + 2 th2' B q' - (K + K_g) q - D q',
//! plus gravity. These reproduce the Simeon test set's equations term by term.
//!
//! With `rod.stiffening = "nonlinear"` the rod's kinematics carry the foreshortening
//! u(s) = -1/2 q^T G(s) q of the inextensible rod and the loop constraints the chord
//! l2 - c(q); mass matrix, velocity and gravity forces then come from the exact
//! kinematics by quadrature (`nonlinear::ExactKinematics`), and no K_g is added: the
//! stiffening follows from the kinematics.
//!
//! The system is solved by a Cholesky factorisation of M and the 3x3 Schur complement
//! G M^-1 G^T (`schur_solve`), on fixed-size nalgebra types: no heap allocation per
//! right-hand side. The coordinate projection and the first-order form are [`Index1`]'s,
//! shared with the four-bar's model.

use super::axial_force::AxialLoad;
use super::kinematics::SliderCrank;
use super::nonlinear::ExactKinematics;
use super::Mechanism;
use crate::integrate::{join, split, OdeSystem};
use crate::linalg::cholesky_solve;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Augmented model with D generalised coordinates and state size S = 2 D.
#[derive(Debug, Clone)]
pub struct Augmented<const D: usize, const S: usize> {
    l1: f64,
    l2: f64,
    m1: f64,
    s2: f64,
    j2: f64,
    gravity: f64,
    driven: bool,
    omega: f64,
    theta0: f64,
    /// Constant part of M (M11, M33 and the elastic block).
    m_const: SMatrix<f64, D, D>,
    /// Elastic mass block embedded in D x D (zero rigid rows/columns).
    me: SMatrix<f64, D, D>,
    k: SMatrix<f64, D, D>,
    damp: SMatrix<f64, D, D>,
    coupling: SMatrix<f64, D, D>,
    geometric: Option<([SMatrix<f64, D, D>; 3], AxialLoad, SliderCrank)>,
    /// Exact inextensible-rod kinematics of the nonlinear stiffening model.
    exact: Option<ExactKinematics<D>>,
    a: SVector<f64, D>,
    b: SVector<f64, D>,
    su: SVector<f64, D>,
    sv: SVector<f64, D>,
    mid: SVector<f64, D>,
    axial_end: Option<usize>,
    /// Project onto the constraint manifold after a step when |phi - phi0| or |G v - nu|
    /// exceeds this; `None` disables projection.
    projection: Option<f64>,
    /// Position residual the projection preserves (the initial one: the index-1 system
    /// with consistent velocities keeps phi constant, as an index-2 solver does).
    phi0: Vector3<f64>,
}

/// Accelerations and multipliers at one state.
#[derive(Debug, Clone, Copy)]
pub struct Solved<const D: usize> {
    pub acc: SVector<f64, D>,
    pub lambda: Vector3<f64>,
}

/// Sines and cosines of the rigid angles, computed once per evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Trig {
    pub s1: f64,
    pub c1: f64,
    pub s2: f64,
    pub c2: f64,
    /// sin(th1 - th2), cos(th1 - th2).
    pub s12: f64,
    pub c12: f64,
}

impl Trig {
    #[inline]
    pub fn new<const D: usize>(p: &SVector<f64, D>) -> Self {
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        Self {
            s1,
            c1,
            s2,
            c2,
            s12: s1 * c2 - c1 * s2,
            c12: c1 * c2 + s1 * s2,
        }
    }
}

/// An elastic block (of the rod's coordinates) embedded in D x D from row and column 3 on.
pub(crate) fn embed<const D: usize>(m: &nalgebra::DMatrix<f64>) -> SMatrix<f64, D, D> {
    let mut out = SMatrix::<f64, D, D>::zeros();
    out.view_mut((3, 3), (m.nrows(), m.ncols())).copy_from(m);
    out
}

/// An elastic vector embedded in D from row 3 on.
pub(crate) fn embed_vec<const D: usize>(v: &nalgebra::DVector<f64>) -> SVector<f64, D> {
    let mut out = SVector::<f64, D>::zeros();
    out.rows_mut(3, v.len()).copy_from(v);
    out
}

impl<const D: usize, const S: usize> Augmented<D, S> {
    pub fn new(mech: &Mechanism) -> Self {
        assert!(S == 2 * D && D == mech.dofs(), "state size mismatch");
        let sh = &mech.shape;
        let me = embed::<D>(&sh.mass);
        let mut m_const = me;
        m_const[(0, 0)] = mech.j1 + mech.m2 * mech.l1 * mech.l1;
        m_const[(2, 2)] = mech.m3;
        let exact = mech.nonlinear().then(|| ExactKinematics::new(mech));
        let geometric = (mech.geometric_stiffening && exact.is_none()).then(|| {
            (
                [
                    embed::<D>(&sh.geometric[0]),
                    embed::<D>(&sh.geometric[1]),
                    embed::<D>(&sh.geometric[2]),
                ],
                mech.axial_load(),
                mech.slider_crank(),
            )
        });
        Self {
            l1: mech.l1,
            l2: mech.l2,
            m1: mech.m1,
            s2: mech.s2,
            j2: mech.j2,
            gravity: mech.gravity,
            driven: mech.driven,
            omega: mech.omega,
            theta0: mech.theta0,
            m_const,
            me,
            k: embed::<D>(&sh.stiffness),
            damp: embed::<D>(&mech.damping),
            coupling: embed::<D>(&sh.coupling),
            geometric,
            exact,
            a: embed_vec::<D>(&sh.a),
            b: embed_vec::<D>(&sh.b),
            su: embed_vec::<D>(&sh.su),
            sv: embed_vec::<D>(&sh.sv),
            mid: embed_vec::<D>(&sh.mid_weights),
            axial_end: sh.axial_end().map(|i| 3 + i),
            projection: None,
            phi0: Vector3::zeros(),
        }
    }

    /// Enable coordinate projection with the given residual threshold, onto
    /// phi(t, p) = phi0.
    pub fn with_projection(mut self, tolerance: Option<f64>, phi0: Vector3<f64>) -> Self {
        self.projection = tolerance;
        self.phi0 = phi0;
        self
    }

    /// The rod's end-to-end chord, crank pin -> slider pin (or the four-bar's rocker
    /// pin): l2 plus the axial far-end displacement, or l2 - c(q) of the inextensible rod.
    #[inline]
    pub fn chord(&self, p: &SVector<f64, D>) -> f64 {
        match &self.exact {
            Some(e) => e.chord(p),
            None => self.l2 + self.axial_end.map_or(0.0, |i| p[i]),
        }
    }

    /// Gradient of [`Augmented::chord`] (zero without the nonlinear stiffening model or
    /// an axial field).
    pub fn chord_gradient(&self, p: &SVector<f64, D>) -> SVector<f64, D> {
        match &self.exact {
            Some(e) => e.chord_gradient(p),
            None => {
                let mut g = SVector::zeros();
                if let Some(i) = self.axial_end {
                    g[i] = 1.0;
                }
                g
            }
        }
    }

    /// Rate of [`Augmented::chord`] and the part of its second derivative that is not
    /// its gradient times p''.
    #[inline]
    pub fn chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        match &self.exact {
            Some(e) => e.chord_rates(p, v),
            None => (self.axial_end.map_or(0.0, |i| v[i]), 0.0),
        }
    }

    /// Whether the chord is the constant l2 (no foreshortening, no axial field).
    pub fn chord_is_rigid(&self) -> bool {
        self.exact.is_none() && self.axial_end.is_none()
    }

    /// The inextensible rod's exact kinematics, under the nonlinear stiffening model.
    pub fn exact(&self) -> Option<&ExactKinematics<D>> {
        self.exact.as_ref()
    }

    /// Mass matrix M(p).
    pub fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        self.mass_matrix_with(&Trig::new(p), p)
    }

    fn mass_matrix_with(&self, tr: &Trig, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        if let Some(e) = &self.exact {
            return e.mass_matrix(p);
        }
        let (s, c) = (tr.s12, tr.c12);
        let aq = self.a.dot(p);
        let bq = self.b.dot(p);
        let mut m = self.m_const;
        let row1 = (self.a * (-s) + self.b * c) * self.l1;
        let row2 = self.sv + self.coupling.tr_mul(p);
        for k in 3..D {
            m[(0, k)] = row1[k];
            m[(k, 0)] = row1[k];
            m[(1, k)] = row2[k];
            m[(k, 1)] = row2[k];
        }
        let m12 = self.l1 * (c * (self.s2 + aq) + s * bq);
        m[(0, 1)] = m12;
        m[(1, 0)] = m12;
        m[(1, 1)] = self.j2 + 2.0 * self.su.dot(p) + p.dot(&(self.me * p));
        m
    }

    /// Geometric stiffness K_g(t) from the driven rigid motion (`axial_force`), if enabled.
    pub fn geometric_stiffness(&self, t: f64) -> Option<SMatrix<f64, D, D>> {
        self.geometric.as_ref().map(|(g, load, sc)| {
            let kin = sc.driven(self.theta0, self.omega, t);
            let [n0, n1, n2] = load.coefficients(&kin);
            g[0] * n0 + g[1] * n1 + g[2] * n2
        })
    }

    /// Generalised forces f(t, p, v): velocity-dependent inertia terms, elastic, damping,
    /// geometric stiffening and gravity (everything but the constraint forces).
    pub fn forces(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        self.forces_with(&Trig::new(p), t, p, v)
    }

    fn forces_with(
        &self,
        tr: &Trig,
        t: f64,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        if let Some(e) = &self.exact {
            let mut f = e.inertia_forces(p, v) + e.curvature_force(p);
            f -= self.k * p + self.damp * v;
            return f;
        }
        let (s, c) = (tr.s12, tr.c12);
        let (s2, c2) = (tr.s2, tr.c2);
        let (w1, w2) = (v[0], v[1]);
        let aq = self.a.dot(p);
        let bq = self.b.dot(p);
        let aqd = self.a.dot(v);
        let bqd = self.b.dot(v);
        let big_p = self.s2 + aq;
        let me_q = self.me * p;
        let g = self.gravity;
        let mut stiff = self.k * p + self.damp * v;
        if let Some(kg) = self.geometric_stiffness(t) {
            stiff += kg * p;
        }
        let mut f = (self.a * c + self.b * s) * (self.l1 * w1 * w1)
            + (self.su + me_q) * (w2 * w2)
            + self.coupling * v * (2.0 * w2)
            - stiff
            - (self.a * s2 + self.b * c2) * g;
        f[0] = self.l1 * w2 * w2 * (-s * big_p + c * bq)
            - 2.0 * self.l1 * w2 * (c * aqd + s * bqd)
            - g * (0.5 * self.m1 + self.m2()) * self.l1 * tr.c1;
        f[1] = self.l1 * w1 * w1 * (s * big_p - c * bq)
            - 2.0 * w2 * (self.su.dot(v) + v.dot(&me_q))
            - g * (c2 * big_p - s2 * bq);
        f[2] = 0.0;
        f
    }

    fn m2(&self) -> f64 {
        2.0 * self.s2 / self.l2
    }

    /// Constraint Jacobian G (3 x D; the third row is zero for a free crank).
    pub fn jacobian(&self, p: &SVector<f64, D>) -> SMatrix<f64, 3, D> {
        self.jacobian_with(&Trig::new(p), p)
    }

    fn jacobian_with(&self, tr: &Trig, p: &SVector<f64, D>) -> SMatrix<f64, 3, D> {
        let (s1, c1, s2, c2) = (tr.s1, tr.c1, tr.s2, tr.c2);
        let len = self.chord(p);
        let mut g = SMatrix::<f64, 3, D>::zeros();
        if let Some(e) = &self.exact {
            let grad = e.chord_gradient(p);
            g.row_mut(0).copy_from(&(grad * s2).transpose());
            g.row_mut(1).copy_from(&(grad * (-c2)).transpose());
        }
        g[(0, 0)] = self.l1 * c1;
        g[(0, 1)] = len * c2;
        g[(1, 0)] = self.l1 * s1;
        g[(1, 1)] = len * s2;
        g[(1, 2)] = 1.0;
        if let Some(i) = self.axial_end {
            g[(0, i)] = s2;
            g[(1, i)] = -c2;
        }
        if self.driven {
            g[(2, 0)] = 1.0;
        }
        g
    }

    /// Right-hand side gamma of the acceleration-level constraints G p'' = gamma.
    pub fn gamma(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64> {
        self.gamma_with(&Trig::new(p), p, v)
    }

    fn gamma_with(&self, tr: &Trig, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64> {
        let (s1, c1, s2, c2) = (tr.s1, tr.c1, tr.s2, tr.c2);
        let len = self.chord(p);
        let (ud, udd) = self.chord_rates(p, v);
        let (w1, w2) = (v[0], v[1]);
        Vector3::new(
            self.l1 * s1 * w1 * w1 + len * s2 * w2 * w2 - 2.0 * w2 * c2 * ud - s2 * udd,
            -self.l1 * c1 * w1 * w1 - len * c2 * w2 * w2 - 2.0 * w2 * s2 * ud + c2 * udd,
            0.0,
        )
    }

    /// Position constraints phi(t, p) (paper eq. 5 and the drive).
    pub fn constraints(&self, t: f64, p: &SVector<f64, D>) -> Vector3<f64> {
        let (s1, c1) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let len = self.chord(p);
        let drive = if self.driven {
            p[0] - self.theta0 - self.omega * t
        } else {
            0.0
        };
        Vector3::new(
            self.l1 * s1 + len * s2,
            p[2] - self.l1 * c1 - len * c2,
            drive,
        )
    }

    /// Kinetic energy 1/2 v^T M v and potential energy (strain + gravity).
    pub fn energy(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        let kin = 0.5 * v.dot(&(self.mass_matrix(p) * v));
        if let Some(e) = &self.exact {
            return (kin, 0.5 * p.dot(&(self.k * p)) + e.potential(p));
        }
        let (s2, c2) = p[1].sin_cos();
        let grav = self.gravity
            * ((0.5 * self.m1 + self.m2()) * self.l1 * p[0].sin()
                + s2 * (self.s2 + self.a.dot(p))
                + c2 * self.b.dot(p));
        (kin, 0.5 * p.dot(&(self.k * p)) + grav)
    }

    /// Midpoint deflection perpendicular to the chord crank pin -> slider pin, which is the
    /// floating x-axis, positive to its left: w_mid = v(l2 / 2).
    pub fn w_mid(&self, p: &SVector<f64, D>) -> f64 {
        self.mid.dot(p)
    }
}

/// The index-1 systems of the slider crank ([`Augmented`]) and of the four-bar
/// (`four_bar::model::FourBarModel`): their constraint residuals and solve, from which
/// the coordinate projection and the first-order form follow, written once here.
pub trait Index1<const D: usize> {
    /// Position constraints minus the residual the projection preserves.
    fn drift(&self, t: f64, p: &SVector<f64, D>) -> Vector3<f64>;

    /// Velocity constraints G v - nu.
    fn velocity_constraints(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64>;

    /// The mass matrix M and the constraint Jacobian G at p, and whether the drive
    /// constraint (G's third row) acts.
    fn system(&self, p: &SVector<f64, D>) -> (SMatrix<f64, D, D>, SMatrix<f64, 3, D>, bool);

    /// The system at p solved with the right-hand sides `f`, `gamma` (`schur_solve`).
    fn solve_with(
        &self,
        p: &SVector<f64, D>,
        f: &SVector<f64, D>,
        gamma: &Vector3<f64>,
    ) -> Solved<D> {
        let (m, g, driven) = self.system(p);
        schur_solve(|| m, &g, f, gamma, driven)
    }

    /// Accelerations and multipliers at (t, p, v).
    fn solve(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Solved<D>;

    /// Positions moved onto drift = 0 along M^-1 G^T (simplified Newton, at most 3
    /// iterations, minimal change in the mass metric), then velocities onto G v = nu.
    fn project_state(
        &self,
        t: f64,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
    ) -> (SVector<f64, D>, SVector<f64, D>) {
        let mut p = *p;
        for _ in 0..3 {
            let phi = self.drift(t, &p);
            if phi.amax() < 1e-15 {
                break;
            }
            p += self.solve_with(&p, &SVector::zeros(), &(-phi)).acc;
        }
        let v = self.project_velocity(&p, v);
        (p, v)
    }

    /// Velocities corrected by an impulse in the mass metric so that G v = nu:
    /// dv = -M^-1 G^T (G M^-1 G^T)^-1 (G v - nu); positions are left as given.
    fn project_velocity(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        let viol = self.velocity_constraints(p, v);
        // the solve returns acc = -M^-1 G^T (G M^-1 G^T)^-1 (viol): exactly dv
        v + self.solve_with(p, &SVector::zeros(), &(-viol)).acc
    }

    /// [`OdeSystem::rhs`] of the first-order form y = (p, v).
    #[inline]
    fn first_order_rhs<const S: usize>(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        let (p, v) = split::<D, S>(y);
        join(&v, &self.solve(t, &p, &v).acc)
    }

    /// [`OdeSystem::project`] of the first-order form: [`Index1::project_state`] when the
    /// drift or the velocity residual exceeds `tolerance` (`None`: never). A non-finite
    /// state is left as it is, for the integrator to report.
    fn first_order_project<const S: usize>(
        &self,
        tolerance: Option<f64>,
        t: f64,
        y: &mut SVector<f64, S>,
    ) -> bool {
        let Some(tol) = tolerance else {
            return false;
        };
        let (p, v) = split::<D, S>(y);
        let drift = self
            .drift(t, &p)
            .amax()
            .max(self.velocity_constraints(&p, &v).amax());
        if drift <= tol || !drift.is_finite() {
            return false;
        }
        let (p, v) = self.project_state(t, &p, &v);
        *y = join(&p, &v);
        true
    }
}

/// The augmented system [M G^T; G 0] (p'', lambda) = (f, gamma) by a Cholesky
/// factorisation of M and the 3 x 3 Schur complement G M^-1 G^T; without a drive
/// (`driven` false, the third row of G zero) lambda_3 = 0. NaNs where M or the Schur
/// complement is not positive definite (the integrator then reports a non-finite state).
///
/// M is built where the inlined `cholesky_solve` starts (`mass` is called there): an M
/// passed by value was copied once more per solve (a 392-byte memcpy for D = 7, +2 %
/// instructions in the Simeon run).
pub(crate) fn schur_solve<const D: usize>(
    mass: impl FnOnce() -> SMatrix<f64, D, D>,
    g: &SMatrix<f64, 3, D>,
    f: &SVector<f64, D>,
    gamma: &Vector3<f64>,
    driven: bool,
) -> Solved<D> {
    // One factorisation and solve for [G^T | f]: columns 0..3 become M^-1 G^T, column 3
    // M^-1 f.
    let mut rhs = SMatrix::<f64, D, 4>::zeros();
    rhs.fixed_columns_mut::<3>(0).copy_from(&g.transpose());
    rhs.set_column(3, f);
    if !cholesky_solve(mass(), &mut rhs) {
        return Solved {
            acc: SVector::from_element(f64::NAN),
            lambda: Vector3::from_element(f64::NAN),
        };
    }
    let y = rhs.fixed_columns::<3>(0);
    let z = rhs.column(3);
    let mut schur: Matrix3<f64> = g * y;
    let mut b = g * z - gamma;
    if !driven {
        schur[(2, 2)] = 1.0;
        b[2] = 0.0;
    }
    let lambda = schur
        .cholesky()
        .map_or(Vector3::from_element(f64::NAN), |c| c.solve(&b));
    Solved {
        acc: z - y * lambda,
        lambda,
    }
}

impl<const D: usize, const S: usize> Index1<D> for Augmented<D, S> {
    fn drift(&self, t: f64, p: &SVector<f64, D>) -> Vector3<f64> {
        self.constraints(t, p) - self.phi0
    }

    /// G v - nu, nu = (0, 0, omega) for a driven crank.
    fn velocity_constraints(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Vector3<f64> {
        let omega = if self.driven { self.omega } else { 0.0 };
        self.jacobian(p) * v - Vector3::new(0.0, 0.0, omega)
    }

    fn system(&self, p: &SVector<f64, D>) -> (SMatrix<f64, D, D>, SMatrix<f64, 3, D>, bool) {
        let tr = Trig::new(p);
        let g = self.jacobian_with(&tr, p);
        (self.mass_matrix_with(&tr, p), g, self.driven)
    }

    fn solve(&self, t: f64, p: &SVector<f64, D>, v: &SVector<f64, D>) -> Solved<D> {
        let tr = Trig::new(p);
        let f = self.forces_with(&tr, t, p, v);
        let gamma = self.gamma_with(&tr, p, v);
        let g = self.jacobian_with(&tr, p);
        schur_solve(
            || self.mass_matrix_with(&tr, p),
            &g,
            &f,
            &gamma,
            self.driven,
        )
    }
}

impl<const D: usize, const S: usize> OdeSystem<S> for Augmented<D, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        self.first_order_rhs(t, y)
    }

    fn project(&self, t: f64, y: &mut SVector<f64, S>) -> bool {
        self.first_order_project(self.projection, t, y)
    }
}

#[cfg(test)]
mod tests {
    use crate::mechanism::{SimError, Simulator};
    use crate::rig::Rig;

    /// A run that blows up (RK4 far beyond its stability limit, not refused here since
    /// `Simulator::run` skips `health::check_run`) ends in the integrator's report of
    /// the non-finite state, projection on: the projection leaves a non-finite state
    /// alone for that report.
    #[test]
    fn a_diverging_run_is_reported_as_a_non_finite_state() {
        let overrides = [
            "simulation.formulation=augmented",
            "simulation.integrator=rk4",
            "simulation.substeps=1",
            "simulation.samples=101",
        ]
        .map(String::from);
        let path = std::path::Path::new("experiments/rigs/paper-rig.toml");
        let rig = Rig::load(path, &overrides).unwrap();
        assert!(rig.simulation.projection_tolerance >= 0.0);
        let err = Simulator::new(&rig).run().unwrap_err();
        assert!(matches!(err, SimError::Integrate(_)), "{err:?}");
        assert_eq!(
            err.to_string(),
            "integration failed: non-finite state at t = 6.000000000000001e-3: the motion \
             diverged (the drive, drive.omega, loads the links beyond what the model can \
             follow, or a fixed step is too coarse for the motion: simulation.substeps, \
             simulation.integrator)"
        );
    }
}
