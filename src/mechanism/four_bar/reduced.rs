//! Reduced (embedded) equations of the four-bar whose coupler keeps its chord length:
//! no axial field and no geometric stiffening (`simulation.formulation = "reduced"`).
//!
//! The coupler's lateral modes vanish at both pins, so B stays on the frame's x axis at
//! distance l2 from A and the loop constraints (`model`) do not involve the elastic
//! coordinates: the crank, the chord and the rocker move as the rigid four-bar
//! (closed-form `kinematics` on the rig's branch), whatever the coupler's deflection.
//! The elastic rows of the index-1 system then decouple from the multipliers, and they
//! are the slider crank's rod rows with the chord's motion substituted (the coupler is
//! that rod in a floating frame at the crank pin, `model` docs):
//!
//! Me q'' = l1 omega^2 sin(th1 - th2) b - th2'' sv + th2'^2 Me q - K q - D q' - g cos(th2) b
//!
//! with th2, th2', th2'' the chord's rigid angle, rate and acceleration
//! (`crate::mechanism::reduced`, whose coefficients are computed from them). The rocker
//! enters only through the chord's motion. The joint forces, multipliers, drive torque
//! and energies of a trajectory are then those of the index-1 model at the reduced
//! states (`simulate`), so every output column is available.

use super::kinematics::{Branch, Geometry};
use super::rig::FourBarRig;
use super::simulate::FourBarError;
use crate::integrate::{dopri5, numerov, rk4, IntegrateError, OdeSystem, Stats};
use crate::mechanism::kinematics::RigidState;
use crate::mechanism::reduced::{Coefficients, Reduced};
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
}

/// Grid points between fresh sines and cosines of the crank angle in [`FourBarReduced`]'s
/// table (between them a rotation by omega h: the error grows by ~1e-16 per step).
const ANCHOR: usize = 64;

/// The rigid four-bar at one instant: the crank angle, the rocker's direction, the
/// rates, and the chord's state as the rod equations read it.
#[derive(Debug, Clone, Copy)]
pub struct Rigid {
    th1: f64,
    /// (sin th3, cos th3).
    rocker: (f64, f64),
    /// (th1', th2', th3').
    pub rates: [f64; 3],
    /// The crank and chord state of the coupler's equations; the slider's fields
    /// (`x`, `dx`, `ddx`) are NaN: no term of the reduced coupler reads them.
    pub chord: RigidState,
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

/// Whether the rig's coupler keeps its chord length (no axial field, no geometric
/// stiffening), its rocker is rigid and its crank is driven: the conditions of the
/// reduced equations.
pub fn reduced_allowed(rig: &FourBarRig) -> bool {
    !rig.coupler.axial
        && !rig.coupler.geometric_stiffening
        && rig.rocker.flexible.is_none()
        && rig.drive.mode == crate::rig::DriveMode::Driven
}

impl<const N: usize, const S: usize> FourBarReduced<N, S> {
    /// `rig` must be valid and [`reduced_allowed`], with N lateral modes; `body` its
    /// crank-coupler body (`simulate::body_mechanism`).
    pub fn new(rig: &FourBarRig, body: &Mechanism) -> Self {
        assert!(
            reduced_allowed(rig) && rig.coupler.lateral_modes == N,
            "reduced four-bar misuse"
        );
        Self {
            coupler: Reduced::new(body),
            geometry: rig.geometry(),
            branch: rig.initial.branch,
            omega: rig.drive.omega,
            theta0: rig.drive.theta0,
            inv_2l2: 0.5 / rig.coupler.length,
            inv_l2: 1.0 / rig.coupler.length,
            inv_l3: 1.0 / rig.rocker.length,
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
        Some(Rigid {
            th1,
            rocker: (s3, c3),
            rates: [w, dth2, dth3],
            chord: RigidState {
                th1,
                dth1: w,
                ddth1: 0.0,
                dth2,
                ddth2,
                x: f64::NAN,
                dx: f64::NAN,
                ddx: f64::NAN,
                sin1: s1,
                cos1: c1,
                sin2: s2,
                cos2: c2,
            },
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
            Some(k) => self.coupler.coefficients(&k.chord),
            None => Coefficients {
                force: SVector::repeat(f64::NAN),
                stiffness: nalgebra::SMatrix::repeat(f64::NAN),
            },
        }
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
        let y0 = SVector::<f64, S>::zeros();
        let mut first_order = |i: usize, t: f64, y: &SVector<f64, S>| {
            let (q, qd) = Reduced::<N, S>::split(y);
            out(i, t, &q, &qd);
        };
        let stats = match s.integrator {
            IntegratorKind::Numerov if self.coupler.undamped() => {
                return self.numerov(times, s.substeps, rates, out)
            }
            IntegratorKind::Numerov | IntegratorKind::Rk4 => {
                rk4::integrate(self, y0, times, s.substeps, &mut first_order)?
            }
            IntegratorKind::Dopri5 => {
                let opts = dopri5::Options {
                    rtol: s.rtol,
                    atol: s.atol,
                    ..Default::default()
                };
                dopri5::integrate(self, y0, times, &opts, &mut first_order)?
            }
        };
        Ok(stats)
    }

    /// The coefficients at t_k = k h, k = 0..=count: the crank's sine and cosine by a
    /// rotation from grid point to grid point, fresh every [`ANCHOR`] points.
    fn table(&self, h: f64, count: usize) -> Vec<Coefficients<N>> {
        let (sd, cd) = (self.omega * h).sin_cos();
        let (mut s1, mut c1) = (0.0, 1.0);
        (0..=count)
            .map(|k| {
                let th1 = self.theta0 + self.omega * (k as f64 * h);
                if k % ANCHOR == 0 {
                    (s1, c1) = th1.sin_cos();
                }
                let c = self.coefficients_of(self.rigid_at(th1, s1, c1));
                (s1, c1) = (s1 * cd + c1 * sd, c1 * cd - s1 * sd);
                c
            })
            .collect()
    }

    /// Numerov on the grid t_k = k h, h the sample spacing over `substeps`.
    fn numerov(
        &self,
        times: &[f64],
        substeps: usize,
        rates: bool,
        mut out: impl FnMut(usize, f64, &SVector<f64, N>, &SVector<f64, N>),
    ) -> Result<Stats, FourBarError> {
        let t_end = times.last().copied().unwrap_or(0.0);
        let count = (times.len() - 1) * substeps;
        let h = t_end / count.max(1) as f64;
        let table = self.table(h, count);
        let zero = SVector::<f64, N>::zeros();
        let mut grid = Vec::with_capacity(if rates { count + 1 } else { times.len() });
        let stride = if rates { 1 } else { substeps };
        let solved = numerov::integrate(
            &table,
            h,
            zero,
            zero,
            |t| self.coefficients(t),
            stride,
            |_, q| grid.push(*q),
        );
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
}

impl<const N: usize, const S: usize> OdeSystem<S> for FourBarReduced<N, S> {
    fn rhs(&self, t: f64, y: &SVector<f64, S>) -> SVector<f64, S> {
        let c = self.coefficients(t);
        let (q, qd) = Reduced::<N, S>::split(y);
        let acc = self.coupler.acceleration(&c, &q, &qd);
        let mut dy = SVector::<f64, S>::zeros();
        dy.fixed_rows_mut::<N>(0).copy_from(&qd);
        dy.fixed_rows_mut::<N>(N).copy_from(&acc);
        dy
    }
}
