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
//!
//! With `rod.stiffening = "nonlinear"` the second-order terms of `nonlinear` are added:
//! (Me + dM(t, q)) q'' = Me [right-hand side above] + f(t, q, q')
//! (`SecondOrder::acceleration`); their time-dependent scalars are tabulated with the
//! coefficients (`nonlinear::Frame`).

use super::axial_force::AxialLoad;
use super::kinematics::{RigidState, SliderCrank};
use super::nonlinear::{Frame, SecondOrder};
use super::Mechanism;
use crate::integrate::{join, split, Linear, LinearCoefficients, OdeSystem};
use crate::lanes::{gather, gather_array, Real};
use nalgebra::{SMatrix, SVector};

/// Reduced model with N lateral modes and state size S = 2 N.
#[derive(Debug, Clone)]
pub struct Reduced<const N: usize, const S: usize> {
    /// The time-dependent coefficients (undamped part).
    rod: Driven<N>,
    /// Me^-1 D, `None` without damping.
    damp: Option<SMatrix<f64, N, N>>,
    mid: SVector<f64, N>,
}

/// What the undamped reduced equations need at a time: the driven slider-crank and the
/// rod's coefficients, everything pre-multiplied by Me^-1 (the accelerations need
/// nothing else). Generic over the number type (`crate::lanes`): `Driven<N>` is one
/// design, `Driven<N, F64x4>` four in lanes ([`Driven::gather`]), computed by the same
/// code to the same bits.
#[derive(Debug, Clone)]
pub struct Driven<const N: usize, R = f64> {
    sc: SliderCrank<R>,
    omega: R,
    theta0: R,
    gravity: R,
    /// Me^-1 K, row-major.
    k: [[R; N]; N],
    b: [R; N],
    sv: [R; N],
    /// With geometric stiffening.
    geometric: Option<Geometric<N, R>>,
    /// Second-order terms of the nonlinear stiffening model.
    nonlinear: Option<SecondOrder<N, R>>,
}

/// Me^-1 G^j, j = 0, 1, 2 (row-major), and the axial load N(s) = n0 + n1 s + n2 s^2
/// they multiply (geometric stiffening).
type Geometric<const N: usize, R> = ([[[R; N]; N]; 3], AxialLoad<R>);

/// A nalgebra matrix as row-major arrays.
fn rows<const N: usize>(m: &SMatrix<f64, N, N>) -> [[f64; N]; N] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl<const N: usize, R: Real> Driven<N, R> {
    /// The designs `parts` (`R::LANES` of them, of one structure: all with or all
    /// without geometric stiffening and the nonlinear terms) in lanes; `None` if their
    /// structures differ.
    pub fn gather(parts: &[&Driven<N>]) -> Option<Self> {
        let geometric = parts[0].geometric.is_some();
        let nonlinear = parts[0].nonlinear.is_some();
        let same = |p: &&Driven<N>| {
            p.geometric.is_some() == geometric && p.nonlinear.is_some() == nonlinear
        };
        if !parts.iter().all(same) {
            return None;
        }
        fn geo<const N: usize>(p: &Driven<N>) -> &Geometric<N, f64> {
            p.geometric.as_ref().expect("same structure")
        }
        fn nl<'a, const N: usize>(p: &&'a Driven<N>) -> &'a SecondOrder<N> {
            p.nonlinear.as_ref().expect("same structure")
        }
        Some(Self {
            sc: SliderCrank {
                l1: gather(parts, |p| p.sc.l1),
                l2: gather(parts, |p| p.sc.l2),
            },
            omega: gather(parts, |p| p.omega),
            theta0: gather(parts, |p| p.theta0),
            gravity: gather(parts, |p| p.gravity),
            k: std::array::from_fn(|i| gather_array(parts, |p| p.k[i])),
            b: gather_array(parts, |p| p.b),
            sv: gather_array(parts, |p| p.sv),
            geometric: geometric.then(|| {
                let g = std::array::from_fn(|j| {
                    std::array::from_fn(|i| gather_array(parts, |p| geo(p).0[j][i]))
                });
                let loads: Vec<&AxialLoad> = parts.iter().map(|p| &geo(p).1).collect();
                (g, AxialLoad::gather(&loads))
            }),
            nonlinear: nonlinear.then(|| {
                let nls: Vec<&SecondOrder<N>> = parts.iter().map(nl).collect();
                SecondOrder::gather(&nls)
            }),
        })
    }

    /// The second-order terms, if the nonlinear stiffening model is active.
    pub fn nonlinear(&self) -> Option<&SecondOrder<N, R>> {
        self.nonlinear.as_ref()
    }

    /// Time-dependent coefficients of q'' = force - stiffness q - damping q' for the
    /// rigid state `kin` (Me^-1 applied). The same operations as nalgebra's
    /// `K - diag(th2'^2) + (G0 n0 + G1 n1) + G2 n2` entry by entry (an off-diagonal
    /// entry minus 0 is itself, signed zeros included).
    #[inline(always)]
    pub fn coefficients(&self, kin: &RigidState<R>) -> Linear<N, R> {
        let load = if let Some((_, load)) = &self.geometric {
            Some(load.coefficients(kin))
        } else {
            None
        };
        self.coefficients_with(kin, load)
    }

    /// [`Driven::coefficients`] with the axial load N(s) = n0 + n1 s + n2 s^2 of the
    /// geometric stiffening given (`[n0, n1, n2]`) instead of the slider crank's: the
    /// four-bar's coupler, whose load comes from the rocker (`four_bar::axial`). The
    /// load is used only with geometric stiffening.
    #[inline(always)]
    pub fn coefficients_with(&self, kin: &RigidState<R>, load: Option<[R; 3]>) -> Linear<N, R> {
        // sin(th1 - th2) = s1 c2 - c1 s2
        let s12 = kin.sin1 * kin.cos2 - kin.cos1 * kin.sin2;
        let mut k = self.k;
        let d = kin.dth2 * kin.dth2;
        for (i, row) in k.iter_mut().enumerate() {
            row[i] -= d;
        }
        if let (Some((g, _)), Some([n0, n1, n2])) = (&self.geometric, load) {
            for (i, row) in k.iter_mut().enumerate() {
                for (j, kij) in row.iter_mut().enumerate() {
                    *kij += g[0][i][j] * n0 + g[1][i][j] * n1 + g[2][i][j] * n2;
                }
            }
        }
        let drive = self.sc.l1 * kin.dth1 * kin.dth1 * s12 - self.gravity * kin.cos2;
        let mut force = self.b;
        for (f, sv) in force.iter_mut().zip(&self.sv) {
            *f = *f * drive - *sv * kin.ddth2;
        }
        Linear {
            force,
            stiffness: k,
        }
    }

    /// Time-dependent scalars of the second-order terms for the rigid state `kin`
    /// (zeros without the nonlinear model).
    #[inline(always)]
    pub fn frame(&self, kin: &RigidState<R>) -> Frame<R> {
        // `if let`, not `map_or_else`: the combinator can stay out of line, where it
        // misses the caller's AVX2
        if let Some(nl) = &self.nonlinear {
            nl.frame(kin, self.sc.l1, self.gravity)
        } else {
            Frame::default()
        }
    }

    /// The rigid states on the grid t_k = k dt, k = 0, 1, ... ([`Grid`]).
    #[inline(always)]
    pub(crate) fn grid(&self, dt: f64) -> Grid<R> {
        Grid {
            sc: self.sc,
            crank: CrankGrid::new(self.theta0, self.omega, dt),
        }
    }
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
        let me_inv = fixed::<N>(&sh.mass)
            .try_inverse()
            .expect("lateral mass matrix is diagonal positive");
        let geometric = mech.geometric_stiffening.then(|| {
            (
                [0, 1, 2].map(|j| me_inv * fixed::<N>(&sh.geometric[j])),
                mech.axial_load(),
            )
        });
        let nonlinear = mech.nonlinear().then(|| SecondOrder::new(mech));
        let damp = me_inv * fixed::<N>(&mech.damping);
        let rod = Driven {
            sc: mech.slider_crank(),
            omega: mech.omega,
            theta0: mech.theta0,
            gravity: mech.gravity,
            k: rows(&(me_inv * fixed::<N>(&sh.stiffness))),
            b: (me_inv * fixed_vec::<N>(&sh.b)).into(),
            sv: (me_inv * fixed_vec::<N>(&sh.sv)).into(),
            geometric: geometric.map(|(g, load)| (g.map(|m| rows(&m)), load)),
            nonlinear,
        };
        Self {
            rod,
            damp: (damp.amax() > 0.0).then_some(damp),
            mid: fixed_vec::<N>(&sh.mid_weights),
        }
    }

    /// The undamped coefficients of the model (one design).
    pub fn driven(&self) -> &Driven<N> {
        &self.rod
    }

    /// The second-order terms, if the nonlinear stiffening model is active.
    pub fn nonlinear(&self) -> Option<&SecondOrder<N>> {
        self.rod.nonlinear()
    }

    /// Time-dependent scalars of the second-order terms for the rigid state `kin`
    /// (zeros without the nonlinear model).
    #[inline]
    pub fn frame(&self, kin: &RigidState) -> Frame {
        self.rod.frame(kin)
    }

    /// Rigid coordinates (theta1, theta2, x) and their rates for the elastic state
    /// (q, q'): the closed-form kinematics, with the chord shortened by
    /// c(q) = 1/2 q^T G0 q under the nonlinear stiffening model (exact loop closure).
    pub fn rigid_coordinates(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> ([f64; 3], [f64; 3]) {
        let k = self.rigid(t);
        let sc = &self.rod.sc;
        let Some(nl) = &self.rod.nonlinear else {
            return ([k.th1, k.th2(), k.x], [k.dth1, k.dth2, k.dx]);
        };
        let (c, cd) = nl.chord_shortening(q, qd);
        let (len, dlen) = (sc.l2 - c, -cd);
        let (s1, c1) = (k.sin1, k.cos1);
        let s2 = -sc.l1 * s1 / len;
        let c2 = (1.0 - s2 * s2).sqrt();
        // d/dt: l1 c1 th1' + len' s2 + len c2 th2' = 0
        let dth2 = -(sc.l1 * c1 * k.dth1 + dlen * s2) / (len * c2);
        let x = sc.l1 * c1 + len * c2;
        let dx = -sc.l1 * s1 * k.dth1 + dlen * c2 - len * s2 * dth2;
        ([k.th1, s2.atan2(c2), x], [k.dth1, dth2, dx])
    }

    /// Closed-form rigid motion at time t.
    #[inline]
    pub fn rigid(&self, t: f64) -> RigidState {
        let r = &self.rod;
        r.sc.driven(r.theta0, r.omega, t)
    }

    /// Time-dependent coefficients of q'' = force - stiffness q - damping q' for the
    /// rigid state `kin` (Me^-1 applied).
    #[inline(always)]
    pub fn coefficients(&self, kin: &RigidState) -> Coefficients<N> {
        self.rod.coefficients(kin).into()
    }

    /// Elastic accelerations for coefficients `c` and elastic state (q, q').
    #[inline]
    pub fn acceleration(
        &self,
        c: &Coefficients<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        match &self.damp {
            Some(d) => c.accel(q) - d * qd,
            None => c.accel(q),
        }
    }

    /// Coefficients on the uniform grid t_k = k dt, k = 0..=count, with the crank angle's
    /// sine and cosine advanced by exact rotation (angle addition) and re-synchronised
    /// with `sin_cos` every 64 points (rounding drift below 1e-14).
    /// The frames of the second-order terms are tabulated alongside when the nonlinear
    /// stiffening model is active (empty otherwise).
    pub fn table(&self, dt: f64, count: usize) -> (Vec<Coefficients<N>>, Vec<Frame>) {
        if self.rod.nonlinear.is_some() {
            self.fill_table::<true>(dt, count)
        } else {
            self.fill_table::<false>(dt, count)
        }
    }

    /// [`Reduced::table`] with or without the frames; always inlined, so that a caller
    /// compiled for wider vectors (`simulate`) gets the table loop compiled likewise.
    #[inline(always)]
    pub(crate) fn fill_table<const FRAMES: bool>(
        &self,
        dt: f64,
        count: usize,
    ) -> (Vec<Coefficients<N>>, Vec<Frame>) {
        let mut out = Vec::with_capacity(count + 1);
        let mut frames = Vec::with_capacity(if FRAMES { count + 1 } else { 0 });
        let mut grid = self.grid(dt);
        for _ in 0..=count {
            let kin = grid.next_state();
            out.push(self.coefficients(&kin));
            if FRAMES {
                frames.push(self.frame(&kin));
            }
        }
        (out, frames)
    }

    /// The rigid states on the grid t_k = k dt, k = 0, 1, ... ([`Grid`]).
    #[inline(always)]
    pub(crate) fn grid(&self, dt: f64) -> Grid {
        self.rod.grid(dt)
    }

    /// Mean of the diagonal of the stiffness coefficients over the grid t_k = k dt,
    /// k = 0..=count, estimated from every `stride`-th point (the rigid motion is smooth:
    /// the estimate is for fitting the Numerov weights, `numerov::fitted_weight`).
    pub(crate) fn mean_stiffness_diagonal(
        &self,
        dt: f64,
        count: usize,
        stride: usize,
    ) -> SVector<f64, N> {
        let stride = stride.max(1);
        let points = count / stride + 1;
        let mut grid = self.grid(dt * stride as f64);
        (0..points).fold(SVector::<f64, N>::zeros(), |m, _| {
            m + self.coefficients(&grid.next_state()).stiffness.diagonal()
        }) / points as f64
    }

    /// Whether the equations are undamped (linear, or with the second-order terms that
    /// Numerov takes as a perturbation, `numerov::integrate_perturbed`).
    pub fn undamped(&self) -> bool {
        self.damp.is_none()
    }

    pub fn w_mid(&self, q: &SVector<f64, N>) -> f64 {
        self.mid.dot(q)
    }
}

/// The driven crank's angle th1 = theta0 + omega k dt on the uniform grid k = 0, 1, ...,
/// its sine and cosine advanced by exact rotation (angle addition) and re-synchronised
/// with `sin_cos` every 64 points (rounding drift below 1e-14).
#[derive(Debug, Clone)]
pub(crate) struct CrankGrid<R = f64> {
    theta0: R,
    omega: R,
    dt: f64,
    sd: R,
    cd: R,
    s1: R,
    c1: R,
    k: usize,
}

impl<R: Real> CrankGrid<R> {
    #[inline(always)]
    pub(crate) fn new(theta0: R, omega: R, dt: f64) -> Self {
        let (sd, cd) = (omega * dt).sin_cos();
        Self {
            theta0,
            omega,
            dt,
            sd,
            cd,
            s1: R::splat(0.0),
            c1: R::splat(1.0),
            k: 0,
        }
    }

    /// (th1, sin th1, cos th1) at the next grid point (t_0 first).
    #[inline(always)]
    pub(crate) fn next_angle(&mut self) -> (R, R, R) {
        let k = self.k;
        let th1 = self.theta0 + self.omega * (k as f64 * self.dt);
        if k % 64 == 0 {
            (self.s1, self.c1) = th1.sin_cos();
        }
        let (s1, c1) = (self.s1, self.c1);
        (self.s1, self.c1) = (s1 * self.cd + c1 * self.sd, c1 * self.cd - s1 * self.sd);
        self.k = k + 1;
        (th1, s1, c1)
    }
}

/// Rigid states of the slider crank on the uniform grid of a [`CrankGrid`].
#[derive(Debug, Clone)]
pub(crate) struct Grid<R = f64> {
    sc: SliderCrank<R>,
    crank: CrankGrid<R>,
}

impl<R: Real> Grid<R> {
    /// The state at the next grid point (t_0 first).
    #[inline(always)]
    pub(crate) fn next_state(&mut self) -> RigidState<R> {
        let (th1, s1, c1) = self.crank.next_angle();
        let omega = self.crank.omega;
        self.sc.state_from(th1, s1, c1, omega, R::splat(0.0))
    }
}

impl<const N: usize, const S: usize> OdeSystem<S> for Reduced<N, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        let kin = self.rigid(t);
        let c = self.coefficients(&kin);
        let frame = self.rod.nonlinear.is_some().then(|| self.frame(&kin));
        derivative(self, &c, frame.as_ref(), y)
    }
}

/// Time-dependent coefficients of the reduced equations (without damping).
pub type Coefficients<const N: usize> = LinearCoefficients<N>;

#[inline(always)]
fn derivative<const N: usize, const S: usize>(
    m: &Reduced<N, S>,
    c: &Coefficients<N>,
    frame: Option<&Frame>,
    y: &SVector<f64, S>,
) -> SVector<f64, S> {
    let (q, qd) = split::<N, S>(y);
    let mut acc = m.acceleration(c, &q, &qd);
    if let (Some(nl), Some(f)) = (&m.rod.nonlinear, frame) {
        acc = nonlinear_acceleration(nl, f, &q, &qd, &acc);
    }
    join(&qd, &acc)
}

/// Out of line, so that the linear path of [`derivative`] stays inlined in the
/// integrator.
#[inline(never)]
fn nonlinear_acceleration<const N: usize>(
    nl: &SecondOrder<N>,
    f: &Frame,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    acc: &SVector<f64, N>,
) -> SVector<f64, N> {
    nl.acceleration(f, q, qd, acc)
}

/// The reduced model with its coefficients tabulated on a uniform time grid, for
/// fixed-step integrators whose stage times all lie on that grid (RK4 with the grid at
/// half the step). Equal to [`Reduced`] up to the rounding of the angle recurrence.
pub struct Tabulated<'a, const N: usize, const S: usize> {
    model: &'a Reduced<N, S>,
    dt: f64,
    table: Vec<Coefficients<N>>,
    frames: Vec<Frame>,
}

impl<'a, const N: usize, const S: usize> Tabulated<'a, N, S> {
    /// Grid t_k = k dt covering [0, t_end].
    pub fn new(model: &'a Reduced<N, S>, dt: f64, t_end: f64) -> Self {
        let count = (t_end / dt).round() as usize + 1;
        let (table, frames) = model.table(dt, count);
        Self {
            model,
            dt,
            table,
            frames,
        }
    }
}

impl<const N: usize, const S: usize> OdeSystem<S> for Tabulated<'_, N, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        // t >= 0 lies within rounding of a grid point: truncating t/dt + 0.5 rounds it.
        let k = ((t / self.dt + 0.5) as usize).min(self.table.len() - 1);
        derivative(self.model, &self.table[k], self.frames.get(k), y)
    }
}
