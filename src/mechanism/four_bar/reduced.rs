//! Reduced (embedded) equations of the four-bar whose coupler has no axial field
//! (`simulation.formulation = "reduced"`).
//!
//! **Constant chord** (no geometric stiffening). The coupler's lateral modes vanish at
//! both pins, so B stays on the frame's x axis at distance l2 from A and the loop
//! constraints (`model`) do not involve the elastic coordinates: the crank, the chord and
//! the rocker move as the rigid four-bar (closed-form `kinematics` on the rig's branch),
//! whatever the coupler's deflection. The elastic rows of the index-1 system then
//! decouple from the multipliers, and they are the slider crank's rod rows with the
//! chord's motion substituted (the coupler is that rod in a floating frame at the crank
//! pin, `model` docs):
//!
//! Me q'' = l1 omega^2 sin(th1 - th2) b - th2'' sv + th2'^2 Me q - K q - D q' - g cos(th2) b
//!
//! with th2, th2', th2'' the chord's rigid angle, rate and acceleration
//! (`crate::mechanism::reduced`, whose coefficients are computed from them). The rocker
//! enters only through the chord's motion. The joint forces, multipliers, drive torque
//! and energies of a trajectory are then those of the index-1 model at the reduced
//! states (`simulate`), so every output column is available.
//!
//! **Stiffened** (`coupler.geometric_stiffening = true`; `"auto"` keeps such a coupler
//! on the index-1 model). `"rigid"`: the same rows plus K_g(t) of the rigid-motion axial
//! load (`axial::CouplerLoad`), the index-1 model's ODE. `"nonlinear"` (the consistent
//! model): the chord foreshortens by c = 1/2 q^T G0 q, and the rows gain the second-order
//! terms of `crate::mechanism::nonlinear` (module docs there, the slider crank's reduced
//! rod equations), whose only mechanism-specific part is how the far end B moves
//! (`nonlinear::EndPath`). For the slider crank B slides along x; here it turns about O4
//! on the rocker. Differentiating the loop closure l1 e1 + (l2 - c) e2 - l0 ex - l3 e3 = 0
//! (e_i the unit vectors of th_i) at fixed th1 and projecting on e3 and e2:
//!
//!   d_th2 = -cot(th2 - th3) c / l2 = tan(phi) c / l2,  d_th3 = -c / (l3 sin(th2 - th3)),
//!
//! phi = th2 - th3 - pi/2 the chord's angle from the normal of B's path (the slider
//! crank's th2), so B moves along the rocker's tangent by -c / cos(phi) (the slider's
//! d_x = -c / cos(th2)). The rocker's moment balance about O4,
//! l3 (N sin(th2 - th3) + V cos(th2 - th3)) = -(J3 th3'' + g m3 l3 / 2 cos th3) for the
//! coupler's end force N e2 + V e2', gives N = tan(phi) V - (J3 / l3) sec(phi) th3'' + ..,
//! the slider's N = tan(th2) V - m3 sec(th2) x'' with m3 read as J3 / l3^2 and x as
//! l3 th3: the frame of the second-order terms is the slider crank's with th2 -> phi
//! (its rates th2' - th3', th2'' - th3'') and m3 -> J3 / l3^2. As there, the changes of
//! the rigid-motion loads by the geometry's shift (O(c) times a rigid load) are dropped.
//! The outputs' angles close the loop with the foreshortened chord l2 - c and its rate
//! ([`FourBarReduced::rigid_foreshortened`]). Undamped, these run on the slider crank's
//! fitted IMEX Numerov (`numerov::integrate_perturbed`) from tabulated coefficients and
//! frames, four designs at a time in vector lanes ([`perturbed_grids`]).

use super::axial::{CouplerLoad, Motion};
use super::kinematics::{Branch, Geometry};
use super::model::coupler_load;
use super::rig::FourBarRig;
use super::simulate::{links, FourBarError};
use crate::integrate::{join, numerov, split, IntegrateError, Linear, OdeSystem, Stats};
use crate::lanes::{gather_array, Real};
use crate::mechanism::kinematics::RigidState;
use crate::mechanism::nonlinear::{EndPath, Frame, SecondOrder};
use crate::mechanism::reduced::{Coefficients, CrankGrid, Reduced};
use crate::mechanism::simulate::{integrate_first_order, MEAN_STRIDE, START_SUBSTEPS};
use crate::mechanism::Mechanism;
use crate::rig::IntegratorKind;
use nalgebra::SVector;

/// The reduced four-bar with N lateral modes of the coupler, state size S = 2 N.
#[derive(Debug, Clone)]
pub struct FourBarReduced<const N: usize, const S: usize> {
    /// The coupler's elastic rows (the slider crank's rod equations).
    coupler: Reduced<N, S>,
    geometry: Geometry,
    branch: Branch,
    omega: f64,
    theta0: f64,
    /// 1 / (2 l2), 1 / l2, 1 / l3.
    inv_2l2: f64,
    inv_l2: f64,
    inv_l3: f64,
    /// The coupler's axial load in the rigid motion, with geometric stiffening.
    load: Option<CouplerLoad>,
    /// J3 / l3^2: the rocker's inertia as a mass at B along its path (`stiffened`).
    end_mass: f64,
    gravity: f64,
}

/// The rigid four-bar at one instant: the crank angle, the rocker's direction, the
/// rates, and the chord's state as the rod equations read it.
#[derive(Debug, Clone, Copy)]
pub struct Rigid {
    th1: f64,
    /// (sin th3, cos th3).
    rocker: (f64, f64),
    /// (th1', th2', th3').
    pub rates: [f64; 3],
    /// th3'' (NaN in [`FourBarReduced::rigid_foreshortened`], whose states give only
    /// positions and rates).
    pub ddth3: f64,
    /// The crank and chord state of the coupler's equations; the slider's fields
    /// (`x`, `dx`, `ddx`) are NaN: no term of the reduced coupler reads them.
    pub chord: RigidState,
}

impl Rigid {
    /// The motion as the coupler's axial load reads it (th1'' = 0).
    #[inline(always)]
    pub fn motion(&self) -> Motion {
        let k = &self.chord;
        Motion {
            sin: [k.sin1, k.sin2, self.rocker.0],
            cos: [k.cos1, k.cos2, self.rocker.1],
            rate: self.rates,
            acceleration: [k.ddth1, k.ddth2, self.ddth3],
        }
    }
}

/// The angles (th1, th2, th3) of successive samples of a run, continuous as the index-1
/// model's integrated angles are: the first from the closed-form assembly
/// (`Geometry::position`, the index-1 model's initial state), each later one the
/// algebraic angle (atan2 of its sine and cosine) moved by the whole turns that bring it
/// nearest the previous sample's. This assumes th2 and th3 move by less than pi between
/// samples: always for a crank-rocker (whose coupler and rocker rock), and for a
/// double crank sampled at least a few times per turn.
#[derive(Debug, Clone, Default)]
pub struct Angles {
    last: Option<[f64; 2]>,
}

impl Angles {
    /// The angles of the next sample, `k` at time t on `geometry`'s `branch`.
    pub fn next(&mut self, k: &Rigid, geometry: &Geometry, branch: Branch) -> [f64; 3] {
        let (s3, c3) = k.rocker;
        let raw = [k.chord.th2(), s3.atan2(c3)];
        let [th2, th3] = match self.last {
            None => geometry
                .position(k.th1, branch)
                .map_or(raw, |(a, b)| [a, b]),
            Some(last) => [0, 1].map(|i| nearest_turn(raw[i], last[i])),
        };
        self.last = Some([th2, th3]);
        [k.th1, th2, th3]
    }
}

/// `raw` plus the whole turns that bring it nearest `last` (`raw` itself, to the bit,
/// when none do).
fn nearest_turn(raw: f64, last: f64) -> f64 {
    let turns = ((last - raw) / std::f64::consts::TAU).round();
    if turns == 0.0 {
        raw
    } else {
        raw + turns * std::f64::consts::TAU
    }
}

/// Whether the rig runs on the reduced equations when asked: its coupler has no axial
/// field, its rocker is rigid and its crank is driven. The coupler keeps its chord
/// length without geometric stiffening; with it, its chord foreshortens (the
/// `"nonlinear"` model, `stiffened`) or it is stiffened by its rigid-motion axial force
/// alone (`"rigid"`).
pub(crate) fn reduced_allowed(rig: &FourBarRig) -> bool {
    !rig.coupler.axial
        && rig.rocker.flexible.is_none()
        && rig.drive.mode == crate::rig::DriveMode::Driven
}

/// Whether `"auto"` takes the reduced equations: [`reduced_allowed`] and a coupler of
/// constant chord length (no geometric stiffening). A stiffened coupler stays on the
/// index-1 model unless `"reduced"` is asked for.
pub(crate) fn reduced_by_default(rig: &FourBarRig) -> bool {
    reduced_allowed(rig) && !rig.coupler.geometric_stiffening
}

impl<const N: usize, const S: usize> FourBarReduced<N, S> {
    /// `rig` must be valid and `reduced_allowed`, with N lateral modes; `body` its
    /// crank-coupler body (`simulate::body_mechanism`).
    pub fn new(rig: &FourBarRig, body: &Mechanism) -> Self {
        assert!(
            reduced_allowed(rig) && rig.coupler.lateral_modes == N,
            "reduced four-bar misuse"
        );
        let (_, j3) = rig.rocker_mass_inertia();
        let l3 = rig.rocker.length;
        Self {
            coupler: Reduced::new(body),
            geometry: rig.geometry(),
            branch: rig.initial.branch,
            omega: rig.drive.omega,
            theta0: rig.drive.theta0,
            inv_2l2: 0.5 / rig.coupler.length,
            inv_l2: 1.0 / rig.coupler.length,
            inv_l3: 1.0 / l3,
            load: rig
                .coupler
                .geometric_stiffening
                .then(|| coupler_load(body, &links(rig, body))),
            end_mass: j3 / (l3 * l3),
            gravity: body.gravity,
        }
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    pub fn branch(&self) -> Branch {
        self.branch
    }

    /// The rigid four-bar at time t (driven crank, th1'' = 0); `None` where the loop
    /// cannot close. Algebraic, one sine and cosine per call (the angles th2 and th3 only
    /// in [`Angles`]): with A = l1 (c1, s1) and d = O4 - A, the chord is d / |d|
    /// turned by the branch's angle alpha of the triangle A B O4 (law of cosines,
    /// `kinematics::Geometry::position`), the rocker (B - O4) / l3; the rates and
    /// accelerations are `Geometry::velocity` and `Geometry::acceleration` with the sines
    /// of the angle differences from these cosines and sines.
    pub fn rigid(&self, t: f64) -> Option<Rigid> {
        let th1 = self.theta0 + self.omega * t;
        let (s1, c1) = th1.sin_cos();
        self.rigid_at(th1, s1, c1)
    }

    /// [`Self::rigid`] at crank angle `th1` with its sine and cosine given.
    #[inline(always)]
    fn rigid_at(&self, th1: f64, s1: f64, c1: f64) -> Option<Rigid> {
        let g = &self.geometry;
        let (l1, l2, l3, w) = (g.l1, g.l2, g.l3, self.omega);
        let (ax, ay) = (l1 * c1, l1 * s1);
        let (dx, dy) = (g.l0 - ax, -ay);
        let r2 = dx * dx + dy * dy;
        let inv_r = 1.0 / r2.sqrt();
        let ca = (l2 * l2 + r2 - l3 * l3) * inv_r * self.inv_2l2;
        if !ca.is_finite() || ca.abs() > 1.0 {
            return None;
        }
        let sa = self.branch.sign() * (1.0 - ca * ca).sqrt();
        let (ex, ey) = (dx * inv_r, dy * inv_r);
        let (c2, s2) = (ex * ca - ey * sa, ey * ca + ex * sa);
        let (c3, s3) = (
            (ax + l2 * c2 - g.l0) * self.inv_l3,
            (ay + l2 * s2) * self.inv_l3,
        );
        // sin(th2 - th3), sin(th3 - th1), sin(th2 - th1)
        let inv_s23 = 1.0 / (s2 * c3 - c2 * s3);
        let (s31, s21) = (s3 * c1 - c3 * s1, s2 * c1 - c2 * s1);
        let (dth2, dth3) = (
            l1 * w * s31 * inv_s23 * self.inv_l2,
            l1 * w * s21 * inv_s23 * self.inv_l3,
        );
        // the loop's second derivative with th1'' = 0 (Geometry::acceleration)
        let rx = l1 * c1 * w * w + l2 * c2 * dth2 * dth2 - l3 * c3 * dth3 * dth3;
        let ry = l1 * s1 * w * w + l2 * s2 * dth2 * dth2 - l3 * s3 * dth3 * dth3;
        let ddth2 = -(c3 * rx + s3 * ry) * inv_s23 * self.inv_l2;
        let ddth3 = -(c2 * rx + s2 * ry) * inv_s23 * self.inv_l3;
        Some(Rigid {
            th1,
            rocker: (s3, c3),
            rates: [w, dth2, dth3],
            ddth3,
            chord: chord_state(th1, (s1, c1), (s2, c2), [w, dth2, ddth2]),
        })
    }

    /// The coefficients of q'' = force - stiffness q at time t (NaN where the loop cannot
    /// close, so that the integration reports a non-finite state).
    fn coefficients(&self, t: f64) -> Coefficients<N> {
        self.coefficients_of(self.rigid(t))
    }

    /// The coefficients of a rigid state (NaN for none).
    #[inline(always)]
    fn coefficients_of(&self, rigid: Option<Rigid>) -> Coefficients<N> {
        match rigid {
            Some(k) => self.linear_of(&k).into(),
            None => Coefficients {
                force: SVector::repeat(f64::NAN),
                stiffness: nalgebra::SMatrix::repeat(f64::NAN),
            },
        }
    }

    /// The coefficients of the rigid state `k`, with the geometric stiffness of the
    /// coupler's rigid-motion axial load ([`CouplerLoad`]) where the rig has it.
    #[inline(always)]
    fn linear_of(&self, k: &Rigid) -> Linear<N, f64> {
        let load = self.load.as_ref().map(|l| l.coefficients_of(&k.motion()));
        self.coupler.driven().coefficients_with(&k.chord, load)
    }

    /// The second-order terms of the consistent stiffening model, if the rig has it.
    pub fn nonlinear(&self) -> Option<&SecondOrder<N>> {
        self.coupler.nonlinear()
    }

    /// The time-dependent scalars of the second-order terms at the rigid state `k`
    /// (`stiffened`): B moves on the rocker's circle, so the chord's angle from the normal
    /// of B's path is phi = th2 - th3 - pi/2 (cos phi = sin(th2 - th3),
    /// sin phi = -cos(th2 - th3)), and the rocker resists as a mass J3 / l3^2 at B.
    #[inline(always)]
    fn frame_of(&self, nl: &SecondOrder<N>, k: &Rigid) -> Frame {
        let (s2, c2) = (k.chord.sin2, k.chord.cos2);
        let (s3, c3) = k.rocker;
        let end = EndPath {
            sin: -(c2 * c3 + s2 * s3),
            cos: s2 * c3 - c2 * s3,
            rate: k.rates[1] - k.rates[2],
            acceleration: k.chord.ddth2 - k.ddth3,
            mass: self.end_mass,
        };
        nl.frame_at(&k.chord, self.geometry.l1, self.gravity, &end)
    }

    /// The rigid four-bar at time t with the coupler's chord foreshortened by
    /// c(q) = 1/2 q^T G0 q (the consistent stiffening model; the chord l2 without it):
    /// the exact loop closure with the chord l2 - c and its rate -c', as the index-1
    /// model's coordinates satisfy it. Positions and rates only (`ddth3` and the chord's
    /// accelerations are NaN); `None` where the loop cannot close.
    pub fn rigid_foreshortened(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> Option<Rigid> {
        let Some(nl) = self.nonlinear() else {
            return self.rigid(t);
        };
        let (c, cd) = nl.chord_shortening(q, qd);
        let th1 = self.theta0 + self.omega * t;
        let (s1, c1) = th1.sin_cos();
        let g = &self.geometry;
        let (l1, l3, w) = (g.l1, g.l3, self.omega);
        let (len, dlen) = (g.l2 - c, -cd);
        let (ax, ay) = (l1 * c1, l1 * s1);
        let (dx, dy) = (g.l0 - ax, -ay);
        let r2 = dx * dx + dy * dy;
        let inv_r = 1.0 / r2.sqrt();
        let ca = (len * len + r2 - l3 * l3) * inv_r / (2.0 * len);
        if !ca.is_finite() || ca.abs() > 1.0 {
            return None;
        }
        let sa = self.branch.sign() * (1.0 - ca * ca).sqrt();
        let (ex, ey) = (dx * inv_r, dy * inv_r);
        let (c2, s2) = (ex * ca - ey * sa, ey * ca + ex * sa);
        let (c3, s3) = ((ax + len * c2 - g.l0) / l3, (ay + len * s2) / l3);
        // the loop's rate, l1 w e1' + len' e2 + len th2' e2' - l3 th3' e3' = 0, dotted
        // with e3 and e2 (e' the unit vector turned by +90 degrees)
        let s23 = s2 * c3 - c2 * s3;
        let c23 = c2 * c3 + s2 * s3;
        let (s31, s21) = (s3 * c1 - c3 * s1, s2 * c1 - c2 * s1);
        let dth2 = (l1 * w * s31 + dlen * c23) / (len * s23);
        let dth3 = (l1 * w * s21 + dlen) / (l3 * s23);
        Some(Rigid {
            th1,
            rocker: (s3, c3),
            rates: [w, dth2, dth3],
            ddth3: f64::NAN,
            chord: chord_state(th1, (s1, c1), (s2, c2), [w, dth2, f64::NAN]),
        })
    }

    /// Integrate from rest (q = q' = 0 at t = 0) and call `out(i, t_i, q_i, q'_i)` at
    /// every sample time of `times` (uniform, from 0): Numerov on `substeps` steps per
    /// sample without damping (rates from 4th-order differences of the grid values, or
    /// zeros when `rates` is false), else RK4 or DOPRI5 on the first-order form.
    pub fn integrate(
        &self,
        rig: &FourBarRig,
        times: &[f64],
        rates: bool,
        mut out: impl FnMut(usize, f64, &SVector<f64, N>, &SVector<f64, N>),
    ) -> Result<Stats, FourBarError> {
        let s = &rig.simulation;
        if s.integrator == IntegratorKind::Numerov && self.coupler.undamped() {
            return self.numerov(times, s.substeps, rates, out);
        }
        let first_order = |i: usize, t: f64, y: &SVector<f64, S>| {
            let (q, qd) = split::<N, S>(y);
            out(i, t, &q, &qd);
        };
        let y0 = SVector::<f64, S>::zeros();
        Ok(integrate_first_order(s, self, y0, times, first_order)?)
    }

    /// The coefficients at t_k = k h, k = 0..=count: the crank's sine and cosine by a
    /// rotation from grid point to grid point, fresh every 64 points ([`CrankGrid`]).
    fn table(&self, h: f64, count: usize) -> Vec<Coefficients<N>> {
        let mut crank = CrankGrid::new(self.theta0, self.omega, h);
        (0..=count)
            .map(|_| {
                let (th1, s1, c1) = crank.next_angle();
                self.coefficients_of(self.rigid_at(th1, s1, c1))
            })
            .collect()
    }

    /// What the perturbed Numerov scheme needs of one design (the consistent stiffening
    /// model): the linear coefficients and the frames on the grid t_k = k h,
    /// k = 0..=count (the crank's sine and cosine as in `table`; NaN where the
    /// loop cannot close), start values by RK4 on the model itself
    /// (`START_SUBSTEPS`, 2, steps per grid interval) and the Numerov weights fitted to the
    /// mean of each mode's diagonal stiffness (every 16th point), as the
    /// slider crank's fast path has them. `None` if the start failed.
    pub fn perturbed_setup(
        &self,
        nl: &SecondOrder<N>,
        h: f64,
        count: usize,
    ) -> Option<PerturbedSetup<N>> {
        let mut crank = CrankGrid::new(self.theta0, self.omega, h);
        let nan = Linear {
            force: [f64::NAN; N],
            stiffness: [[f64::NAN; N]; N],
        };
        let table: Vec<(Linear<N>, Frame)> = (0..=count)
            .map(|_| {
                let (th1, s1, c1) = crank.next_angle();
                match self.rigid_at(th1, s1, c1) {
                    Some(r) => (self.linear_of(&r), self.frame_of(nl, &r)),
                    None => (nan, nan_frame()),
                }
            })
            .collect();
        let start = numerov::rk4_start::<N, S>(self, h, START_SUBSTEPS)?;
        let points = table.iter().step_by(MEAN_STRIDE);
        let n = points.len() as f64;
        let mean: [f64; N] = std::array::from_fn(|i| {
            table
                .iter()
                .step_by(MEAN_STRIDE)
                .map(|r| r.0.stiffness[i][i])
                .sum::<f64>()
                / n
        });
        Some(PerturbedSetup {
            table,
            start,
            b: mean.map(|w2| numerov::fitted_weight(w2, h)),
        })
    }

    /// Numerov on the grid t_k = k h, h the sample spacing over `substeps`.
    fn numerov(
        &self,
        times: &[f64],
        substeps: usize,
        rates: bool,
        out: impl FnMut(usize, f64, &SVector<f64, N>, &SVector<f64, N>),
    ) -> Result<Stats, FourBarError> {
        let (h, count, stride) = grid_shape(times, substeps, rates);
        let (grid, solved) = match self.nonlinear() {
            Some(nl) => match self.perturbed_setup(nl, h, count) {
                Some(setup) => (
                    perturbed_grids(&[&setup], &[nl], h, count, stride).remove(0),
                    true,
                ),
                None => (Vec::new(), false),
            },
            None => {
                let table = self.table(h, count);
                let zero = SVector::<f64, N>::zeros();
                let mut grid = Vec::with_capacity(count / stride + 1);
                let solved = numerov::integrate(
                    &table,
                    h,
                    zero,
                    zero,
                    |t| self.coefficients(t),
                    stride,
                    |_, q| grid.push(*q),
                );
                (grid, solved)
            }
        };
        emit_grid(grid, solved, times, substeps, rates, out)
    }
}

/// The Numerov grid of a run sampled at `times` with `substeps` steps per sample: its
/// step h, its step count and the stride of the grid values kept (every one with
/// `rates`, for the finite differences; else every `substeps`-th, the samples').
pub(crate) fn grid_shape(times: &[f64], substeps: usize, rates: bool) -> (f64, usize, usize) {
    let t_end = times.last().copied().unwrap_or(0.0);
    let count = (times.len() - 1) * substeps;
    (
        t_end / count.max(1) as f64,
        count,
        if rates { 1 } else { substeps },
    )
}

/// Call `out(i, t_i, q_i, q'_i)` at every sample of `times` from the Numerov grid values
/// `grid` ([`grid_shape`]; `solved` false if the start or a step failed), the rates from
/// 4th-order differences of the grid values with `rates`, else zeros. A grid value that
/// is not finite (where the loop stopped closing) is an error at its time.
pub(crate) fn emit_grid<const N: usize>(
    grid: Vec<SVector<f64, N>>,
    solved: bool,
    times: &[f64],
    substeps: usize,
    rates: bool,
    mut out: impl FnMut(usize, f64, &SVector<f64, N>, &SVector<f64, N>),
) -> Result<Stats, FourBarError> {
    let (h, count, stride) = grid_shape(times, substeps, rates);
    let t_end = times.last().copied().unwrap_or(0.0);
    let bad = grid.iter().position(|q| !q.iter().all(|x| x.is_finite()));
    if let Some(k) = bad {
        // the first grid point that is not finite (where the loop stopped closing)
        return Err(IntegrateError::NonFinite {
            t: (k * stride) as f64 * h,
        }
        .into());
    }
    if !solved || grid.len() != count / stride + 1 {
        return Err(IntegrateError::NonFinite { t: t_end }.into());
    }
    let zero = SVector::<f64, N>::zeros();
    for (i, &t) in times.iter().enumerate() {
        let k = i * substeps / stride;
        let rate = if rates && k > 0 {
            crate::mechanism::simulate::finite_difference_rate(&grid, k, h)
        } else {
            zero
        };
        out(i, t, &grid[k], &rate);
    }
    Ok(Stats {
        accepted: count,
        rejected: 0,
        rhs_evaluations: count + 5, // the table and the start's four off-grid points
        projections: 0,
    })
}

/// The Numerov grid values of several designs on the stiffened reduced equations
/// (every one with [`FourBarReduced::nonlinear`] and undamped, on one grid), four at a
/// time in the vector lanes ([`perturbed_grids`]); `None` for a design whose start
/// failed. Each is to the bit what the design's own run gives.
pub(crate) fn stiffened_grids<const N: usize, const S: usize>(
    models: &[&FourBarReduced<N, S>],
    h: f64,
    count: usize,
    stride: usize,
) -> Vec<Option<Vec<SVector<f64, N>>>> {
    let nls: Vec<&SecondOrder<N>> = models
        .iter()
        .map(|m| m.nonlinear().expect("a stiffened design"))
        .collect();
    let setups: Vec<Option<PerturbedSetup<N>>> = models
        .iter()
        .zip(&nls)
        .map(|(m, nl)| m.perturbed_setup(nl, h, count))
        .collect();
    let started: Vec<usize> = (0..models.len()).filter(|&i| setups[i].is_some()).collect();
    let mut out: Vec<Option<Vec<SVector<f64, N>>>> = vec![None; models.len()];
    for chunk in started.chunks(4) {
        let parts: Vec<&PerturbedSetup<N>> = chunk
            .iter()
            .map(|&i| setups[i].as_ref().expect("started"))
            .collect();
        let chunk_nls: Vec<&SecondOrder<N>> = chunk.iter().map(|&i| nls[i]).collect();
        let grids = perturbed_grids(&parts, &chunk_nls, h, count, stride);
        for (&i, g) in chunk.iter().zip(grids) {
            out[i] = Some(g);
        }
    }
    out
}

/// The crank and chord state of the coupler's equations (driven crank, th1'' = 0) from
/// the crank angle, the sines and cosines of th1 and th2, and (th1', th2', th2''); the
/// slider's fields are NaN: no term of the reduced coupler reads them.
#[inline(always)]
fn chord_state(
    th1: f64,
    (s1, c1): (f64, f64),
    (s2, c2): (f64, f64),
    rates: [f64; 3],
) -> RigidState {
    RigidState {
        th1,
        dth1: rates[0],
        ddth1: 0.0,
        dth2: rates[1],
        ddth2: rates[2],
        x: f64::NAN,
        dx: f64::NAN,
        ddx: f64::NAN,
        sin1: s1,
        cos1: c1,
        sin2: s2,
        cos2: c2,
    }
}

/// A frame of NaN: the second-order terms where the loop cannot close.
fn nan_frame() -> Frame {
    let n = f64::NAN;
    Frame {
        dth2: n,
        ddth2: n,
        th_c: n,
        th_cd: n,
        t: n,
        b_c: n,
        n_c: n,
        n_cd: n,
        gg: n,
        n_bq: n,
    }
}

/// One design's table, start values and fitted weights for the perturbed Numerov scheme
/// ([`FourBarReduced::perturbed_setup`]).
#[derive(Debug, Clone)]
pub struct PerturbedSetup<const N: usize> {
    table: Vec<(Linear<N>, Frame)>,
    start: numerov::Start<N, f64>,
    b: [f64; N],
}

/// The grid values (every `stride`-th, t_0 first) of the designs `setups` with their
/// second-order terms `nls` (one design, or up to four in the vector lanes of
/// `crate::lanes::F64x4` where the processor has AVX2; the same bits either way).
pub fn perturbed_grids<const N: usize>(
    setups: &[&PerturbedSetup<N>],
    nls: &[&SecondOrder<N>],
    h: f64,
    count: usize,
    stride: usize,
) -> Vec<Vec<SVector<f64, N>>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        use crate::lanes::F64x4;
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe {
            if setups.len() == 1 {
                run_avx2::<N, f64>(setups, nls, h, count, stride)
            } else {
                let lane: [usize; 4] = std::array::from_fn(|l| l.min(setups.len() - 1));
                let mut out = run_avx2::<N, F64x4>(
                    &lane.map(|l| setups[l]),
                    &lane.map(|l| nls[l]),
                    h,
                    count,
                    stride,
                );
                out.truncate(setups.len());
                out
            }
        };
    }
    setups
        .iter()
        .zip(nls)
        .flat_map(|(s, nl)| run_setups::<N, f64>(&[*s], &[*nl], h, count, stride))
        .collect()
}

/// [`run_setups`] compiled for AVX2 (the same arithmetic, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<const N: usize, R: Real>(
    setups: &[&PerturbedSetup<N>],
    nls: &[&SecondOrder<N>],
    h: f64,
    count: usize,
    stride: usize,
) -> Vec<Vec<SVector<f64, N>>> {
    run_setups::<N, R>(setups, nls, h, count, stride)
}

/// The perturbed Numerov run of `R::LANES` designs (`numerov::integrate_perturbed`).
#[inline(always)]
fn run_setups<const N: usize, R: Real>(
    setups: &[&PerturbedSetup<N>],
    nls: &[&SecondOrder<N>],
    h: f64,
    count: usize,
    stride: usize,
) -> Vec<Vec<SVector<f64, N>>> {
    let stride = stride.max(1);
    let nl = SecondOrder::<N, R>::gather(nls);
    let b: [R; N] = gather_array(setups, |s| s.b);
    let start = numerov::gather_start(setups, |s| &s.start);
    let mut out = vec![Vec::with_capacity(count / stride + 1); R::LANES];
    let mut sys = Tables {
        setups,
        nl: &nl,
        frame: Frame::default(),
    };
    numerov::integrate_perturbed(count, h, &b, &start, &mut sys, |k, q| {
        if k % stride == 0 {
            for (l, o) in out.iter_mut().enumerate() {
                o.push(SVector::from_fn(|j, _| q[j].lane(l)));
            }
        }
    });
    out
}

/// The tabulated designs as the perturbed system of the Numerov scheme: the
/// coefficients and the frame of grid point k gathered into lanes, and the second-order
/// terms (the nonlinear acceleration minus the linear one) at that frame.
struct Tables<'a, const N: usize, R> {
    setups: &'a [&'a PerturbedSetup<N>],
    nl: &'a SecondOrder<N, R>,
    frame: Frame<R>,
}

impl<const N: usize, R: Real> numerov::Perturbed<N, R> for Tables<'_, N, R> {
    #[inline(always)]
    fn coefficients(&mut self, k: usize) -> Linear<N, R> {
        let row = |l: usize| &self.setups[l].table[k];
        let f = |get: fn(&Frame) -> f64| R::from_lanes(|l| get(&row(l).1));
        self.frame = Frame {
            dth2: f(|x| x.dth2),
            ddth2: f(|x| x.ddth2),
            th_c: f(|x| x.th_c),
            th_cd: f(|x| x.th_cd),
            t: f(|x| x.t),
            b_c: f(|x| x.b_c),
            n_c: f(|x| x.n_c),
            n_cd: f(|x| x.n_cd),
            gg: f(|x| x.gg),
            n_bq: f(|x| x.n_bq),
        };
        Linear {
            force: std::array::from_fn(|i| R::from_lanes(|l| row(l).0.force[i])),
            stiffness: std::array::from_fn(|i| {
                std::array::from_fn(|j| R::from_lanes(|l| row(l).0.stiffness[i][j]))
            }),
        }
    }

    #[inline(always)]
    fn perturbation(&self, q: &[R; N], v: &[R; N], lin: &[R; N]) -> [R; N] {
        let mut acc = self.nl.accelerate(&self.frame, q, v, lin);
        for (a, l) in acc.iter_mut().zip(lin) {
            *a -= *l;
        }
        acc
    }
}

impl<const N: usize, const S: usize> OdeSystem<S> for FourBarReduced<N, S> {
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        let rigid = self.rigid(t);
        let c = self.coefficients_of(rigid);
        let (q, qd) = split::<N, S>(y);
        let mut acc = self.coupler.acceleration(&c, &q, &qd);
        if let Some(nl) = self.nonlinear() {
            acc = match rigid {
                Some(k) => nl.acceleration(&self.frame_of(nl, &k), &q, &qd, &acc),
                None => SVector::repeat(f64::NAN),
            };
        }
        join(&qd, &acc)
    }
}
