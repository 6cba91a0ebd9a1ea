//! Geometric stiffening of the inextensible rod, consistent to second order in the
//! deflection (`rod.stiffening = "nonlinear"`).
//!
//! # Model
//!
//! In the floating frame (origin at the crank pin A, x-axis along the chord A -> B) the
//! material point at arclength s sits at (s + u(s), v(s)), v = sum_i q_i phi_i,
//! phi_i = sin(i pi s / l2). The rod is inextensible, (1 + u')^2 + v'^2 = 1, so to second
//! order the axial displacement is the foreshortening
//!
//!   u(s) = -1/2 int_0^s v'^2 = -1/2 q^T G(s) q,   G_ij(s) = int_0^s phi_i' phi_j',
//!
//! and the chord is l2 - c(q), c = 1/2 q^T G0 q, G0 = G(l2) = diag(k_i^2 l2 / 2),
//! k_i = i pi / l2. The chord enters the loop closure,
//! l1 sin th1 + (l2 - c) sin th2 = 0, x = l1 cos th1 + (l2 - c) cos th2,
//! and the bending energy uses the curvature of the inextensible rod,
//! kappa = v'' / sqrt(1 - v'^2), to fourth order: U = 1/2 EI int v''^2 (1 + v'^2).
//! This is the "consistent" route to geometric stiffening in which the stiffening is not
//! added as a separate K_g but follows from the second-order kinematics (Kane, Ryan &
//! Banerjee, J. Guid. Control Dyn. 10, 1987; Simo & Vu-Quoc, J. Sound Vib. 119, 1987;
//! Sharf, Multibody Syst. Dyn. 3, 1999); the curvature expansion is that of inextensional
//! beams (Crespo da Silva & Glynn, J. Struct. Mech. 6, 1978).
//!
//! # Augmented formulation ([`ExactKinematics`])
//!
//! Lagrange's equations with the kinematics above taken exactly (no further expansion):
//! with the local position rho = (s + u, v) and r = r_A(th1) + R(th2) rho, the mass matrix
//! is M = int rho A J^T J ds (J = dr/dp) plus the crank and slider, and the velocity terms
//! are -int rho A J^T (J' p'), both by Gauss quadrature; the constraints carry l2 - c(q).
//!
//! # Reduced formulation ([`SecondOrder`])
//!
//! The elastic rows, after the multipliers are eliminated with the slider's horizontal
//! balance and the rod's moment balance about A, read (virtual work, exact in the ansatz)
//!
//!   int rho A a_2 phi_i ds + int N v' phi_i' ds + dU/dq_i = 0,
//!
//! a_1, a_2: acceleration of the material point along and across the chord;
//! N(s) = N(l2) - int_s^l2 rho A a_1: axial force; N(l2) cos th2 - V sin th2 = -m3 x'';
//! (l2 - c) V = int rho A ((s + u) a_2 - v a_1): pin shear. Expanded about the closed-form
//! rigid motion (`kinematics`, with th2 the rigid angle):
//!
//! - the foreshortening moves the rigid coordinates: th2 -> th2 + d_th, x -> x + d_x with
//!   d_th = tan(th2) c / l2 and d_x = -c / cos(th2) (first order in c);
//! - a_2 = A_2 - d_th A_1 + (th2'' + d_th'') s + th2'' u + 2 th2' u' - th2'^2 v + v''
//!   (A = crank-pin acceleration plus gravity, A_1, A_2 its components along and across
//!   the rigid chord), exact to second order;
//! - N = N_0 + N_1 + N_2: N_0 the rigid-body force of `axial_force`; N_1 (first order)
//!   the elastic inertia, rho A int_s^l2 (th2'' v + 2 th2' v') along the rod and
//!   tan(th2) (sv.q'' - A_1 b.q) / l2 at the slider, from the pin shear; N_2 the inertia
//!   of the foreshortening motion, -rho A int_s^l2 u'' along the rod and
//!   -m3 d_x'' / cos(th2) + tan(th2) J2 d_th'' / l2 at the slider. Of the second-order
//!   changes of N only these are kept: they carry the elastic accelerations, i.e. the
//!   bending frequency squared, about 10 x the crank speed squared at 300 rad/s; the
//!   others are O((q / l2)^2) ~ 2e-4 relative and dropped;
//! - the terms linear in q'' (sv.q'' in V_1, (G0 q).q'' in d_th'' and d_x'', (G q).q''
//!   in u'') stay implicit: they form a symmetric mass correction dM(t, q), the
//!   fourth-order kinetic energy of the foreshortening, and q'' is solved for at every
//!   evaluation. (Substituting the accelerations of the stiffened linear model is
//!   consistent too, but at 300 rad/s it leaves 0.02 % RMS between the two formulations,
//!   against 0.002 % implicit.)
//!
//! Collecting, (Me + dM) q'' = Me [linear model with K_g(N_0)] + f with
//!
//!   f_i = d_th A_1 b_i - d_th''* sv_i - N_end* g_i
//!         - th2'' q^T A^i q - th2' q^T B^i q' - sum_j q_j (q^T E^ij q + q'^T Q^ij q'),
//!   dM  = tan(th2) / l2 (sv g^T + g sv^T) + (J2 tan(th2)^2 / l2^2 + m3 / cos(th2)^2) g g^T
//!         + rho A int (G q) (G q)^T ds,
//!
//! g = G0 q, N_end = tan(th2) (sv.q'' - A_1 b.q + J2 d_th'') / l2 - m3 d_x'' / cos(th2)
//! (the end value of N_1 + N_2), a star marking the value
//! without its q'' part, and the tensors A^i_jk = rho A (H_ijk + H_ikj - H_jki) / 2,
//! B^i_jk = 2 rho A (H_ijk - H_jki) (elastic axial inertia and foreshortening in the
//! transverse inertia; H_ijk = int phi_i' phi_j' Phi_k, Phi_k(s) = int_s^l2 phi_k),
//! E^ij_kl = EI int (phi_i'' phi_j'' phi_k' phi_l' + phi_k'' phi_l'' phi_i' phi_j')
//! (curvature) and Q^ij_kl = rho A int G_ij G_kl (axial inertia of the foreshortening).
//! The tensors are integrated once, by Gauss quadrature, when the model is built.
//!
//! Everything that depends only on time is tabulated ([`Frame`]); the state-dependent
//! part costs O(N^4) per evaluation (about 200 floating-point operations for N = 2).

use super::kinematics::RigidState;
use super::Mechanism;
use crate::lanes::{gather, gather_array, Real};
use nalgebra::{SMatrix, SVector};

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
pub(crate) fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let legendre = |z: f64| {
        let (mut p1, mut p2) = (1.0, 0.0);
        for j in 0..n {
            let p3 = p2;
            p2 = p1;
            p1 = ((2 * j + 1) as f64 * z * p2 - j as f64 * p3) / (j + 1) as f64;
        }
        (p1, n as f64 * (z * p1 - p2) / (z * z - 1.0))
    };
    (0..n)
        .map(|i| {
            let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(z);
                let dz = p / dp;
                z -= dz;
                if dz.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(z);
            (z, 2.0 / ((1.0 - z * z) * dp * dp))
        })
        .collect()
}

/// Composite Gauss-Legendre rule on [0, l]: (node, weight) pairs.
pub(crate) fn composite_rule(l: f64, panels: usize, order: usize) -> Vec<(f64, f64)> {
    let base = gauss_legendre(order);
    let h = l / panels as f64;
    (0..panels)
        .flat_map(|p| {
            let m = (p as f64 + 0.5) * h;
            base.iter()
                .map(move |&(x, w)| (m + 0.5 * h * x, 0.5 * h * w))
        })
        .collect()
}

/// Wavenumbers k_i = i pi / l2 of the lateral modes.
fn wavenumbers(mech: &Mechanism) -> Vec<f64> {
    (1..=mech.shape.lateral)
        .map(|i| i as f64 * mech.pi / mech.l2)
        .collect()
}

/// G_ij(s) = int_0^s phi_i' phi_j' for the sine modes with wavenumbers `k`.
pub(crate) fn foreshortening_matrix(k: &[f64], s: f64) -> Vec<f64> {
    let n = k.len();
    let mut g = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let (a, b) = (k[i], k[j]);
            g[i * n + j] = if i == j {
                a * a * (0.5 * s + (2.0 * a * s).sin() / (4.0 * a))
            } else {
                0.5 * a * b * (((a - b) * s).sin() / (a - b) + ((a + b) * s).sin() / (a + b))
            };
        }
    }
    g
}

/// Diagonal of G0 = G(l2): k_i^2 l2 / 2, so that the chord shortening is
/// c = 1/2 sum_i G0_ii q_i^2.
fn chord_diagonal(mech: &Mechanism) -> Vec<f64> {
    wavenumbers(mech)
        .iter()
        .map(|k| k * k * mech.l2 / 2.0)
        .collect()
}

/// Uniform grid s_p = p l2 / P, P = 2 N + 1, with trapezoidal weights: exact for the
/// curvature integrands, which are cosine polynomials of degree <= 4 N in pi s / l2.
fn curvature_grid(mech: &Mechanism) -> Vec<(f64, f64)> {
    let p = 2 * mech.shape.lateral + 1;
    let h = mech.l2 / p as f64;
    (0..=p)
        .map(|i| (i as f64 * h, if i == 0 || i == p { 0.5 * h } else { h }))
        .collect()
}

/// Time-dependent scalars of the second-order terms, from the rigid state: with the
/// chord shortening c and its rates,
/// d_th'' = th_c c + th_cd c' + t c'', A_1 d_th = b_c c and
/// N_end = n_c c + n_cd c' + gg c'' + n_bq b.q (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Frame<R = f64> {
    pub dth2: R,
    pub ddth2: R,
    pub th_c: R,
    pub th_cd: R,
    /// tan(th2) / l2.
    pub t: R,
    pub b_c: R,
    pub n_c: R,
    pub n_cd: R,
    /// J2 t^2 + m3 / cos(th2)^2.
    pub gg: R,
    pub n_bq: R,
}

/// How the chord's far end B moves, as the second-order terms need it: the angle phi
/// of the chord from the normal of B's path (sine, cosine, rate, acceleration) and the
/// mass that resists B's motion along that path. For the slider crank phi = th2 and the
/// mass is the slider's m3; for the four-bar B turns about O4 on the rocker, phi =
/// th2 - th3 - pi/2 and the mass is J3 / l3^2 (J3 the rocker's inertia about O4): the
/// foreshortening c moves B along the rocker's tangent by -c / cos(phi), and the
/// rocker's moment balance gives the chord's end force as the slider's horizontal
/// balance gives it (`crate::mechanism::four_bar::reduced`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EndPath<R = f64> {
    pub sin: R,
    pub cos: R,
    pub rate: R,
    pub acceleration: R,
    pub mass: R,
}

/// The tensors of [`SecondOrder`] for the unit rod (l2 = 1, rho A = 1, EI = 1, modes
/// sin(i pi s)). With s = l2 sigma, k_i = i pi / l2: phi' scales as 1 / l2, phi'' as
/// 1 / l2^2, Phi and ds as l2, G(s) as 1 / l2, so H is scale-free, C as l2^-5 and
/// G4 = int G G as l2^-1: A = rho A A^, B = rho A B^, E = EI / l2^5 E^,
/// Q = rho A / l2 Q^ (and the mass-correction coefficients likewise). They depend only
/// on the mode count (and the rig's value of pi): built once per process for pi = PI.
#[derive(Debug, Clone)]
struct Tensors<const N: usize> {
    a: [[[f64; N]; N]; N],
    bt: [[[f64; N]; N]; N],
    e: [[[[f64; N]; N]; N]; N],
    q4: [[[[f64; N]; N]; N]; N],
    r4: [[[[f64; N]; N]; N]; N],
}

/// Mode counts with a cached [`Tensors`] (`rod.lateral_modes` is at most 8).
const CACHED_MODES: usize = 8;

// The index loops follow the tensor notation of the module docs.
#[allow(clippy::needless_range_loop)]
impl<const N: usize> Tensors<N> {
    /// The unit-rod tensors for the value `pi` of pi (cached for pi = PI) scaled to a
    /// rod: A, B by rho A = `ra`, E by EI / l2^5 = `es`, Q and dM by rho A / l2 = `gs`.
    fn scaled(pi: f64, ra: f64, es: f64, gs: f64) -> Self {
        use std::any::Any;
        use std::sync::OnceLock;
        type Slot = OnceLock<Box<dyn Any + Send + Sync>>;
        static CACHE: [Slot; CACHED_MODES + 1] = [const { OnceLock::new() }; CACHED_MODES + 1];
        let mut t = if pi.to_bits() != std::f64::consts::PI.to_bits() || N > CACHED_MODES {
            Self::unit(pi)
        } else {
            CACHE[N]
                .get_or_init(|| Box::new(Self::unit(pi)))
                .downcast_ref::<Self>()
                .expect("one tensor type per mode count")
                .clone()
        };
        let scale = |x: &mut [f64], s: f64| x.iter_mut().for_each(|v| *v *= s);
        scale(t.a.as_flattened_mut().as_flattened_mut(), ra);
        scale(t.bt.as_flattened_mut().as_flattened_mut(), ra);
        let quartic = |x: &mut [[[[f64; N]; N]; N]; N], s: f64| {
            scale(
                x.as_flattened_mut().as_flattened_mut().as_flattened_mut(),
                s,
            )
        };
        quartic(&mut t.e, es);
        quartic(&mut t.q4, gs);
        quartic(&mut t.r4, gs);
        t
    }

    /// Gauss quadrature of the unit-rod integrals and their assembly (module docs).
    fn unit(pi: f64) -> Self {
        let (h, c4, g4) = Self::integrals(pi);
        Self::assemble(&h, &c4, &g4)
    }

    /// The unit-rod integrals H, C, G4 (module docs) by composite Gauss quadrature.
    #[allow(clippy::type_complexity)]
    fn integrals(
        pi: f64,
    ) -> (
        [[[f64; N]; N]; N],
        [[[[f64; N]; N]; N]; N],
        [[[[f64; N]; N]; N]; N],
    ) {
        let k: Vec<f64> = (1..=N).map(|i| i as f64 * pi).collect();
        let l = 1.0;
        // H_ijm = int phi_i' phi_j' Phi_m, C_ijmn = int phi_i'' phi_j'' phi_m' phi_n',
        // G4_ijmn = int G_ij G_mn
        let mut h = [[[0.0; N]; N]; N];
        let mut c4 = [[[[0.0; N]; N]; N]; N];
        let mut g4 = [[[[0.0; N]; N]; N]; N];
        for (s, w) in composite_rule(l, 2 * (N + 1), 8) {
            let d1: [f64; N] = std::array::from_fn(|i| k[i] * (k[i] * s).cos());
            let d2: [f64; N] = std::array::from_fn(|i| -k[i] * k[i] * (k[i] * s).sin());
            let big: [f64; N] =
                std::array::from_fn(|i| ((k[i] * s).cos() - (k[i] * l).cos()) / k[i]);
            let g = foreshortening_matrix(&k, s);
            for i in 0..N {
                for j in 0..N {
                    for m in 0..N {
                        h[i][j][m] += w * d1[i] * d1[j] * big[m];
                        for n in 0..N {
                            c4[i][j][m][n] += w * d2[i] * d2[j] * d1[m] * d1[n];
                            g4[i][j][m][n] += w * g[i * N + j] * g[m * N + n];
                        }
                    }
                }
            }
        }
        (h, c4, g4)
    }

    /// The tensors of [`SecondOrder`] from the unit-rod integrals.
    fn assemble(
        h: &[[[f64; N]; N]; N],
        c4: &[[[[f64; N]; N]; N]; N],
        g4: &[[[[f64; N]; N]; N]; N],
    ) -> Self {
        let ra = 1.0;
        // full tensors: f_i -= th2'' A^i_jm q_j q_m + th2' B^i_jm q_j q'_m
        //   + E^ij_mn q_j q_m q_n + Q^ij_mn q_j q'_m q'_n
        let a_full =
            |i: usize, j: usize, m: usize| 0.5 * ra * (h[i][j][m] + h[i][m][j] - h[j][m][i]);
        let e_full = |i: usize, j: usize, m: usize, n: usize| c4[i][j][m][n] + c4[m][n][i][j];
        let mut a = [[[0.0; N]; N]; N];
        let mut bt = [[[0.0; N]; N]; N];
        let mut e = [[[[0.0; N]; N]; N]; N];
        let mut q4 = [[[[0.0; N]; N]; N]; N];
        let mut r4 = [[[[0.0; N]; N]; N]; N];
        for j in 0..N {
            for m in 0..N {
                for i in 0..N {
                    bt[j][m][i] = 2.0 * ra * (h[i][j][m] - h[j][m][i]);
                    if m >= j {
                        a[j][m][i] = a_full(i, j, m) + if m > j { a_full(i, m, j) } else { 0.0 };
                    }
                }
                for n in m..N {
                    let pair = if n > m { 2.0 } else { 1.0 };
                    for i in 0..N {
                        q4[j][m][n][i] = pair * ra * g4[i][j][m][n];
                    }
                    if m >= j {
                        let mut perms = [
                            (j, m, n),
                            (j, n, m),
                            (m, j, n),
                            (m, n, j),
                            (n, j, m),
                            (n, m, j),
                        ];
                        perms.sort_unstable();
                        let mut last = None;
                        for &(x, y, z) in &perms {
                            if last != Some((x, y, z)) {
                                for i in 0..N {
                                    e[j][m][n][i] += e_full(i, x, y, z);
                                }
                                last = Some((x, y, z));
                            }
                        }
                    }
                }
                if m >= j {
                    for i in 0..N {
                        for n in 0..N {
                            r4[j][m][i][n] =
                                ra * (g4[i][j][m][n] + if m > j { g4[i][m][j][n] } else { 0.0 });
                        }
                    }
                }
            }
        }
        Self { a, bt, e, q4, r4 }
    }
}

/// Second-order terms of the reduced formulation (module docs).
///
/// The polynomial parts are stored as coefficient columns over the output row i, for
/// the monomials with non-decreasing indices only (q_j q_m with j <= m, q_j q_m q_n
/// with j <= m <= n, q_j q'_m q'_n with m <= n), in plain nested arrays: for the small
/// mode counts in use the loops unroll and the column updates vectorise.
///
/// Generic over the number type (`crate::lanes`): `SecondOrder<N>` is one design,
/// `SecondOrder<N, F64x4>` four designs in lanes ([`SecondOrder::gather`]).
#[derive(Debug, Clone)]
pub struct SecondOrder<const N: usize, R = f64> {
    /// 1 / l2.
    inv_l2: R,
    j2: R,
    m3: R,
    /// Diagonal of the (diagonal) lateral mass matrix Me.
    me: [R; N],
    g0: [R; N],
    b: [R; N],
    sv: [R; N],
    /// [j][m][i]: A^i_jm (j <= m, the pair counted once) and B^i_jm.
    a: [[[R; N]; N]; N],
    bt: [[[R; N]; N]; N],
    /// [j][m][n][i]: E^ij_mn summed over the distinct orderings of (j, m, n), j <= m <= n.
    e: [[[[R; N]; N]; N]; N],
    /// [j][m][n][i]: Q^ij_mn for m <= n (the pair counted once).
    q4: [[[[R; N]; N]; N]; N],
    /// [j][m][i][n]: coefficient of q_j q_m (j <= m) in dM_in = sum_jm Q^ij_mn q_j q_m.
    r4: [[[[R; N]; N]; N]; N],
}

/// `from_fn` over a nested array of lanes: `lanes3(|j, m, i| f(j, m, i))`.
fn lanes3<R: Real, const N: usize>(f: impl Fn(usize, usize, usize) -> R) -> [[[R; N]; N]; N] {
    std::array::from_fn(|a| std::array::from_fn(|b| std::array::from_fn(|c| f(a, b, c))))
}

/// [`lanes3`] with four indices.
fn lanes4<R: Real, const N: usize>(
    f: impl Fn(usize, usize, usize, usize) -> R,
) -> [[[[R; N]; N]; N]; N] {
    std::array::from_fn(|a| lanes3(|b, c, d| f(a, b, c, d)))
}

impl<const N: usize, R: Real> SecondOrder<N, R> {
    /// The designs `parts` (`R::LANES` of them) in lanes.
    pub fn gather(parts: &[&SecondOrder<N>]) -> Self {
        Self {
            inv_l2: gather(parts, |p| p.inv_l2),
            j2: gather(parts, |p| p.j2),
            m3: gather(parts, |p| p.m3),
            me: gather_array(parts, |p| p.me),
            g0: gather_array(parts, |p| p.g0),
            b: gather_array(parts, |p| p.b),
            sv: gather_array(parts, |p| p.sv),
            a: lanes3(|j, m, i| gather(parts, |p| p.a[j][m][i])),
            bt: lanes3(|j, m, i| gather(parts, |p| p.bt[j][m][i])),
            e: lanes4(|j, m, n, i| gather(parts, |p| p.e[j][m][n][i])),
            q4: lanes4(|j, m, n, i| gather(parts, |p| p.q4[j][m][n][i])),
            r4: lanes4(|j, m, i, n| gather(parts, |p| p.r4[j][m][i][n])),
        }
    }
}

impl<const N: usize> SecondOrder<N> {
    pub fn new(mech: &Mechanism) -> Self {
        assert_eq!(mech.shape.lateral, N, "mode count");
        assert!(!mech.shape.axial, "the nonlinear model has no axial field");
        let l = mech.l2;
        // scaling of the unit-rod integrals (module docs of `Tensors`)
        let (ra, e_scale, g_scale) = (mech.rho_a, mech.ei / l.powi(5), mech.rho_a / l);
        let t = Tensors::<N>::scaled(mech.pi, ra, e_scale, g_scale);
        let g0 = chord_diagonal(mech);
        Self {
            inv_l2: 1.0 / l,
            j2: mech.j2,
            m3: mech.m3,
            me: std::array::from_fn(|i| mech.shape.mass[(i, i)]),
            g0: std::array::from_fn(|i| g0[i]),
            b: std::array::from_fn(|i| mech.shape.b[i]),
            sv: std::array::from_fn(|i| mech.shape.sv[i]),
            a: t.a,
            bt: t.bt,
            e: t.e,
            q4: t.q4,
            r4: t.r4,
        }
    }

    /// Elastic accelerations of the nonlinear model from those of the stiffened linear
    /// model ([`SecondOrder::accelerate`] on nalgebra vectors).
    #[inline(always)]
    pub fn acceleration(
        &self,
        f: &Frame,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        acc_lin: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        SVector::from(self.accelerate(f, &(*q).into(), &(*qd).into(), &(*acc_lin).into()))
    }

    /// Chord shortening c = 1/2 q^T G0 q and its rate.
    pub fn chord_shortening(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> (f64, f64) {
        let (mut c, mut cd) = (0.0, 0.0);
        for i in 0..N {
            c += 0.5 * self.g0[i] * q[i] * q[i];
            cd += self.g0[i] * q[i] * qd[i];
        }
        (c, cd)
    }
}

// The index loops follow the tensor notation of the module docs.
#[allow(clippy::needless_range_loop)]
impl<const N: usize, R: Real> SecondOrder<N, R> {
    /// Time-dependent scalars at the rigid state `k` (crank length `l1`, gravity `g`)
    /// of the slider crank: B slides along the x axis, so the chord's angle from the
    /// normal of B's path is th2, and the mass at B is the slider's.
    #[inline(always)]
    pub fn frame(&self, k: &RigidState<R>, l1: R, g: R) -> Frame<R> {
        let end = EndPath {
            sin: k.sin2,
            cos: k.cos2,
            rate: k.dth2,
            acceleration: k.ddth2,
            mass: self.m3,
        };
        self.frame_at(k, l1, g, &end)
    }

    /// Time-dependent scalars at the chord's rigid state `k` (crank length `l1`, gravity
    /// `g`) for a far end B that moves along the path `end` (the module docs' frame with
    /// th2 there read as `end`'s angle phi, and m3 as `end.mass`).
    #[inline(always)]
    pub fn frame_at(&self, k: &RigidState<R>, l1: R, g: R, end: &EndPath<R>) -> Frame<R> {
        let w2 = k.dth1 * k.dth1;
        let ax = -l1 * (w2 * k.cos1 + k.ddth1 * k.sin1);
        let ay = -l1 * (w2 * k.sin1 - k.ddth1 * k.cos1);
        // A_1: crank-pin acceleration plus gravity along the chord
        let a1 = ax * k.cos2 + (ay + g) * k.sin2;
        // tan phi, sec phi and their time derivatives
        let (dphi, ddphi) = (end.rate, end.acceleration);
        let sec = R::splat(1.0) / end.cos;
        let tan = end.sin * sec;
        let sec2 = sec * sec;
        let dtan = dphi * sec2;
        let ddtan = (ddphi + dphi * 2.0 * dphi * tan) * sec2;
        let dsec = sec * tan * dphi;
        let ddsec = dsec * tan * dphi + sec * (dtan * dphi + tan * ddphi);
        let inv_l = self.inv_l2;
        let t = tan * inv_l;
        // d_th = t c; d_x = -sec c
        let (th_c, th_cd) = (ddtan * inv_l, dtan * 2.0 * inv_l);
        // N_end = t (J2 d_th'' - A_1 b.q) - m3 sec d_x''
        let j = self.j2 * t;
        Frame {
            dth2: k.dth2,
            ddth2: k.ddth2,
            th_c,
            th_cd,
            t,
            b_c: a1 * t,
            n_c: j * th_c + end.mass * sec * ddsec,
            n_cd: j * th_cd + end.mass * 2.0 * sec * dsec,
            gg: j * t + end.mass * sec2,
            n_bq: -a1 * t,
        }
    }

    /// The second-order terms at the rigid frame `f` and elastic state (q, q'):
    /// the force f_2 without its part in q'', and the mass correction dM with
    /// f_2 = f - dM q'' (module docs).
    #[inline(always)]
    pub fn terms(&self, f: &Frame<R>, q: &[R; N], qd: &[R; N]) -> ([R; N], [[R; N]; N]) {
        let mut gq = *q;
        for i in 0..N {
            gq[i] = self.g0[i] * q[i];
        }
        let zero = R::splat(0.0);
        let (mut c, mut cd, mut cdd, mut bq) = (zero, zero, zero, zero);
        for i in 0..N {
            c += gq[i] * 0.5 * q[i];
            cd += gq[i] * qd[i];
            // c'' = q'^T G0 q' + (G0 q) . q''; the q'' part goes into dM
            cdd += self.g0[i] * qd[i] * qd[i];
            bq += self.b[i] * q[i];
        }
        let d_thdd = f.th_c * c + f.th_cd * cd + f.t * cdd;
        let n_end = f.n_c * c + f.n_cd * cd + f.gg * cdd + f.n_bq * bq;
        let sb = f.b_c * c;
        let mut force = gq;
        for i in 0..N {
            force[i] = self.b[i] * sb - self.sv[i] * d_thdd - gq[i] * n_end;
        }
        // sv.q'' in the shear and (G0 q).q'' in d_th'', d_x'': symmetric rank-2 terms,
        // upper triangle (n >= i) only, mirrored below. Triangular loops run over 0..N
        // with guards (`continue`), so that they unroll completely for a constant N
        // (4 modes: -8 % instructions).
        let mut dm = [[zero; N]; N];
        for i in 0..N {
            for n in 0..N {
                if n < i {
                    continue;
                }
                dm[i][n] = f.t * (self.sv[i] * gq[n] + gq[i] * self.sv[n]) + f.gg * gq[i] * gq[n];
            }
        }
        self.polynomial(f, q, qd, &mut force, &mut dm);
        for i in 0..N {
            for n in 0..i {
                dm[i][n] = dm[n][i];
            }
        }
        (force, dm)
    }

    /// The polynomial parts of [`SecondOrder::terms`] (the tensors A, B, E, Q and the
    /// q-quadratic part of dM, upper triangle), added to `force` and `dm`.
    #[inline(always)]
    fn polynomial(
        &self,
        f: &Frame<R>,
        q: &[R; N],
        qd: &[R; N],
        force: &mut [R; N],
        dm: &mut [[R; N]; N],
    ) {
        let zero = R::splat(0.0);
        let mut vv = [[zero; N]; N];
        for m in 0..N {
            for n in 0..N {
                if n < m {
                    continue;
                }
                vv[m][n] = qd[m] * qd[n];
            }
        }
        for j in 0..N {
            // f_i += q_j col_i, col summing the columns over the remaining indices
            let mut col = [zero; N];
            for m in 0..N {
                let w = -f.dth2 * qd[m];
                for i in 0..N {
                    col[i] += w * self.bt[j][m][i];
                }
                for n in 0..N {
                    if n < m {
                        continue;
                    }
                    let w = -vv[m][n];
                    for i in 0..N {
                        col[i] += w * self.q4[j][m][n][i];
                    }
                }
            }
            for m in 0..N {
                if m < j {
                    continue;
                }
                let mut inner = [zero; N];
                for i in 0..N {
                    inner[i] = -f.ddth2 * self.a[j][m][i];
                }
                for n in 0..N {
                    if n < m {
                        continue;
                    }
                    for i in 0..N {
                        // E^ij_mn vanishes for odd i + j + m + n (integrals of products
                        // of sines and cosines of integer multiples of pi s / l2 over
                        // [0, l2]): skipped below 4 modes, a compile-time condition once
                        // unrolled (from 4 modes on the whole columns vectorise, which
                        // is faster: measured, scripts/perf/README.md)
                        if N >= 4 || (i + j + m + n) % 2 == 0 {
                            inner[i] -= q[n] * self.e[j][m][n][i];
                        }
                    }
                }
                for i in 0..N {
                    col[i] += q[m] * inner[i];
                }
                let qq = q[j] * q[m];
                for i in 0..N {
                    for n in 0..N {
                        if n < i {
                            continue;
                        }
                        dm[i][n] += qq * self.r4[j][m][i][n];
                    }
                }
            }
            for i in 0..N {
                force[i] += q[j] * col[i];
            }
        }
    }

    /// Elastic accelerations of the nonlinear model from those of the stiffened linear
    /// model, `acc_lin` = Me^-1 (linear right-hand side):
    /// q'' = (Me + dM)^-1 (Me acc_lin + f), by an LDL^T factorisation (Me + dM is the
    /// positive definite elastic mass matrix of the second-order kinetic energy).
    #[inline(always)]
    pub fn accelerate(&self, f: &Frame<R>, q: &[R; N], qd: &[R; N], acc_lin: &[R; N]) -> [R; N] {
        let (force, mut m) = self.terms(f, q, qd);
        let mut x = force;
        for i in 0..N {
            x[i] = self.me[i] * acc_lin[i] + force[i];
        }
        for i in 0..N {
            m[i][i] += self.me[i];
        }
        // LDL^T in place: m[i][j] (j < i) holds L, m[i][i] holds D. The triangular loops
        // run over 0..N with guards, so that they unroll completely for a constant N.
        // one division per pivot: inv[j] = 1 / D_j
        let mut inv = [R::splat(0.0); N];
        for j in 0..N {
            for k in 0..N {
                if k < j {
                    let ljk = m[j][k];
                    m[j][j] -= ljk * ljk * m[k][k];
                }
            }
            inv[j] = R::splat(1.0) / m[j][j];
            for i in 0..N {
                if i > j {
                    let mut v = m[i][j];
                    for k in 0..N {
                        if k < j {
                            v -= m[i][k] * m[j][k] * m[k][k];
                        }
                    }
                    m[i][j] = v * inv[j];
                }
            }
        }
        for i in 0..N {
            for k in 0..N {
                if k < i {
                    x[i] -= m[i][k] * x[k];
                }
            }
        }
        for i in (0..N).rev() {
            x[i] *= inv[i];
            for k in 0..N {
                if k > i {
                    x[i] -= m[k][i] * x[k];
                }
            }
        }
        x
    }
}

/// One Gauss point of the exact kinematics, elastic quantities embedded in the
/// generalised coordinates (zero on theta1, theta2, x).
#[derive(Debug, Clone)]
struct ExactPoint<const D: usize> {
    s: f64,
    /// Quadrature weight times rho A.
    w: f64,
    phi: SVector<f64, D>,
    /// Axial shape functions (zero without an axial field).
    psi: SVector<f64, D>,
    g: SMatrix<f64, D, D>,
}

/// Exact inextensible-rod kinematics for the augmented formulation (module docs):
/// mass matrix, velocity and gravity forces by Gauss quadrature, nonlinear curvature on
/// the uniform grid, and the chord l2 - c(q) of the loop constraints.
///
/// With the rod's optional axial field (`shape`: the quadratic ansatz u_a = q_m N_m +
/// q_e N_e) the material point sits at (s + u_a(s) - 1/2 q^T G(s) q, v(s)): the axial
/// coordinates are the stretch beyond the foreshortening, the axial strain is u_a' to
/// second order (e = u' + 1/2 v'^2 with u = u_a - 1/2 int v'^2), so the strain energy
/// 1/2 EA int u_a'^2 of the linear stiffness is consistent, and the chord is
/// l2 + q_e - c(q). (Used by the four-bar's coupler; the slider crank's nonlinear model
/// keeps the inextensible rod.)
#[derive(Debug, Clone)]
pub struct ExactKinematics<const D: usize> {
    l1: f64,
    l2: f64,
    ei: f64,
    /// Index of the axial far-end coordinate q_e, if any.
    axial_end: Option<usize>,
    points: Vec<ExactPoint<D>>,
    /// (weight, phi', phi'') on the uniform curvature grid.
    grid: Vec<(f64, SVector<f64, D>, SVector<f64, D>)>,
    /// Diagonal of G0, embedded.
    g0: SVector<f64, D>,
    /// Constant part of M: crank inertia about the pivot, the difference between the
    /// rig's J2 and the continuum value, slider mass (the tests' definition of M).
    #[cfg(test)]
    m_rigid: SMatrix<f64, D, D>,
    /// Gravity factor of the crank, g m1 l1 / 2.
    crank_weight: f64,
    gravity: f64,
    /// Number of lateral modes (coordinates 3..3 + lateral).
    lateral: usize,
    moments: Moments<D>,
}

/// The parts of the mass matrix that do not depend on the state, by the same quadrature.
#[derive(Debug, Clone)]
struct Moments<const D: usize> {
    /// int rho A ds.
    mass: f64,
    /// int rho A phi_i ds (lateral modes).
    phi: [f64; D],
    /// int rho A psi ds (the axial field's two shape functions).
    psi: [f64; 2],
    /// m_rigid plus int rho A (phi phi^T + psi psi^T) ds, embedded.
    constant: SMatrix<f64, D, D>,
}

impl<const D: usize> Moments<D> {
    fn new(
        points: &[ExactPoint<D>],
        m_rigid: SMatrix<f64, D, D>,
        lateral: usize,
        axial_end: Option<usize>,
    ) -> Self {
        let mut mo = Self {
            mass: 0.0,
            phi: [0.0; D],
            psi: [0.0; 2],
            constant: m_rigid,
        };
        for pt in points {
            mo.mass += pt.w;
            for i in 0..lateral {
                mo.phi[i] += pt.w * pt.phi[3 + i];
            }
            if let Some(e) = axial_end {
                mo.psi[0] += pt.w * pt.psi[e - 1];
                mo.psi[1] += pt.w * pt.psi[e];
            }
            mo.constant += (pt.phi * pt.phi.transpose() + pt.psi * pt.psi.transpose()) * pt.w;
        }
        mo
    }
}

impl<const D: usize> ExactKinematics<D> {
    pub fn new(mech: &Mechanism) -> Self {
        let n = mech.shape.lateral;
        assert!(D == 3 + mech.shape.dofs(), "exact kinematics: state size");
        let axial_end = mech.shape.axial_end().map(|i| 3 + i);
        let k = wavenumbers(mech);
        let embed = |f: &dyn Fn(f64) -> f64| {
            let mut out = SVector::<f64, D>::zeros();
            for (i, ki) in k.iter().enumerate() {
                out[3 + i] = f(*ki);
            }
            out
        };
        let points: Vec<ExactPoint<D>> = composite_rule(mech.l2, 2 * (n + 1), 8)
            .into_iter()
            .map(|(s, w)| {
                let g = foreshortening_matrix(&k, s);
                let mut gm = SMatrix::<f64, D, D>::zeros();
                for i in 0..n {
                    for j in 0..n {
                        gm[(3 + i, 3 + j)] = g[i * n + j];
                    }
                }
                let mut psi = SVector::<f64, D>::zeros();
                if let Some(e) = axial_end {
                    let xi = s / mech.l2;
                    psi[e - 1] = 4.0 * xi * (1.0 - xi);
                    psi[e] = xi * (2.0 * xi - 1.0);
                }
                ExactPoint {
                    s,
                    w: w * mech.rho_a,
                    phi: embed(&|k| (k * s).sin()),
                    psi,
                    g: gm,
                }
            })
            .collect();
        let grid = curvature_grid(mech)
            .into_iter()
            .map(|(s, w)| {
                (
                    w,
                    embed(&|k| k * (k * s).cos()),
                    embed(&|k| -k * k * (k * s).sin()),
                )
            })
            .collect();
        let mut g0 = SVector::<f64, D>::zeros();
        for (i, v) in chord_diagonal(mech).into_iter().enumerate() {
            g0[3 + i] = v;
        }
        let mut m_rigid = SMatrix::<f64, D, D>::zeros();
        m_rigid[(0, 0)] = mech.j1;
        m_rigid[(1, 1)] = mech.j2 - mech.m2 * mech.l2 * mech.l2 / 3.0;
        m_rigid[(2, 2)] = mech.m3;
        let moments = Moments::new(&points, m_rigid, n, axial_end);
        Self {
            l1: mech.l1,
            l2: mech.l2,
            ei: mech.ei,
            axial_end,
            points,
            grid,
            g0,
            #[cfg(test)]
            m_rigid,
            crank_weight: 0.5 * mech.gravity * mech.m1 * mech.l1,
            gravity: mech.gravity,
            lateral: n,
            moments,
        }
    }

    /// Chord l2 - c(q) (plus q_e with an axial field).
    pub fn chord(&self, p: &SVector<f64, D>) -> f64 {
        let c = self.l2 - 0.5 * self.g0.component_mul(p).dot(p);
        self.axial_end.map_or(c, |e| c + p[e])
    }

    /// Gradient of the chord with respect to p.
    pub fn chord_gradient(&self, p: &SVector<f64, D>) -> SVector<f64, D> {
        let mut g = -self.g0.component_mul(p);
        if let Some(e) = self.axial_end {
            g[e] = 1.0;
        }
        g
    }

    /// Chord rate and the part of its second derivative not in the gradient times p'':
    /// (d/dt chord, -q'^T G0 q').
    pub fn chord_rates(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> (f64, f64) {
        let gv = self.g0.component_mul(v);
        let rate = -gv.dot(p);
        (self.axial_end.map_or(rate, |e| rate + v[e]), -gv.dot(v))
    }

    /// First moment of the rod's mass in its floating frame, c = int rho A (s + u, v) ds,
    /// and its first and second time derivatives for rates `v` and accelerations `acc`.
    #[allow(clippy::type_complexity)]
    pub fn first_moment_rates(
        &self,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
        acc: &SVector<f64, D>,
    ) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (mut c, mut dc, mut ddc) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for pt in &self.points {
            let (gq, gv) = (pt.g * p, pt.g * v);
            c[0] += pt.w * (pt.s - 0.5 * gq.dot(p) + pt.psi.dot(p));
            c[1] += pt.w * pt.phi.dot(p);
            dc[0] += pt.w * (pt.psi.dot(v) - gq.dot(v));
            dc[1] += pt.w * pt.phi.dot(v);
            ddc[0] += pt.w * (pt.psi.dot(acc) - gv.dot(v) - gq.dot(acc));
            ddc[1] += pt.w * pt.phi.dot(acc);
        }
        (c, dc, ddc)
    }

    /// Local rows of the Jacobian dr/dp at one point (along, across the chord), the
    /// local position (s + u, v) and the elastic G(s) q.
    #[cfg(test)]
    #[inline]
    fn jacobian_rows(
        &self,
        pt: &ExactPoint<D>,
        p: &SVector<f64, D>,
        sc: (f64, f64),
    ) -> (SVector<f64, D>, SVector<f64, D>, f64, f64, SVector<f64, D>) {
        let gq = pt.g * p;
        let u = pt.psi.dot(p) - 0.5 * gq.dot(p);
        let v = pt.phi.dot(p);
        let (s, c) = sc;
        let mut r1 = pt.psi - gq;
        let mut r2 = pt.phi;
        r1[0] = -self.l1 * s;
        r2[0] = self.l1 * c;
        r1[1] = -v;
        r2[1] = pt.s + u;
        (r1, r2, pt.s + u, v, gq)
    }

    /// Mass matrix M(p) = m_rigid + int rho A (r1 r1^T + r2 r2^T) ds, with the local
    /// Jacobian rows r1 = (-l1 sin(th1 - th2), -v, -G q, psi) and
    /// r2 = (l1 cos(th1 - th2), s + u, phi, 0) (`jacobian_rows`). The crank's entries of
    /// the rows do not depend on s, and the constant products are tabulated
    /// (`Moments`): each quadrature point adds only the terms in q.
    pub fn mass_matrix(&self, p: &SVector<f64, D>) -> SMatrix<f64, D, D> {
        let (n, mo) = (self.lateral, &self.moments);
        let (sd, cd) = (p[0] - p[1]).sin_cos();
        let q = &p.as_slice()[3..3 + n];
        let mut gq = [0.0; D];
        let (mut sum_v, mut sum_x, mut m11) = (0.0, 0.0, 0.0);
        let mut sum_gq = [0.0; D];
        let mut m1l = [0.0; D];
        let mut mll = [[0.0; D]; D];
        let mut vpsi = [0.0; 2];
        let mut gpsi = [[0.0; 2]; D];
        for pt in &self.points {
            let (v, x) = self.lateral_point(pt, p, q, &mut gq);
            let w = pt.w;
            sum_v += w * v;
            sum_x += w * x;
            m11 += w * (v * v + x * x);
            for i in 0..n {
                let wg = w * gq[i];
                sum_gq[i] += wg;
                m1l[i] += wg * v + w * x * pt.phi[3 + i];
                for j in i..n {
                    mll[i][j] += wg * gq[j];
                }
            }
            if let Some((_, psi)) = self.axial(pt) {
                for a in 0..2 {
                    vpsi[a] += w * v * psi[a];
                    for i in 0..n {
                        gpsi[i][a] += w * gq[i] * psi[a];
                    }
                }
            }
        }
        let l1 = self.l1;
        let mut m = mo.constant;
        m[(0, 0)] += l1 * l1 * mo.mass;
        m[(0, 1)] = l1 * (sd * sum_v + cd * sum_x);
        m[(1, 1)] += m11;
        for i in 0..n {
            m[(0, 3 + i)] = l1 * (sd * sum_gq[i] + cd * mo.phi[i]);
            m[(1, 3 + i)] = m1l[i];
            for j in i..n {
                m[(3 + i, 3 + j)] += mll[i][j];
            }
        }
        if let Some(e) = self.axial_end {
            for a in 0..2 {
                let k = e - 1 + a;
                m[(0, k)] = -l1 * sd * mo.psi[a];
                m[(1, k)] = -vpsi[a];
                for i in 0..n {
                    m[(3 + i, k)] = -gpsi[i][a];
                }
            }
        }
        m.fill_lower_triangle_with_upper_triangle();
        m
    }

    /// At one quadrature point: G(s) q into `gq` (lateral entries), and v, s + u.
    #[inline]
    fn lateral_point(
        &self,
        pt: &ExactPoint<D>,
        p: &SVector<f64, D>,
        q: &[f64],
        gq: &mut [f64; D],
    ) -> (f64, f64) {
        let n = q.len();
        let (mut v, mut qgq) = (0.0, 0.0);
        for i in 0..n {
            let s = Self::g_row_dot(pt, i, q);
            gq[i] = s;
            qgq += s * q[i];
            v += pt.phi[3 + i] * q[i];
        }
        let ua = self
            .axial(pt)
            .map_or(0.0, |(e, psi)| psi[0] * p[e - 1] + psi[1] * p[e]);
        (v, pt.s + ua - 0.5 * qgq)
    }

    /// Row i of the lateral block of G(s) times the lateral vector x: (G x)_i.
    #[inline]
    fn g_row_dot(pt: &ExactPoint<D>, i: usize, x: &[f64]) -> f64 {
        x.iter()
            .enumerate()
            .map(|(j, xj)| pt.g[(3 + i, 3 + j)] * xj)
            .sum()
    }

    /// With an axial field: the index of its far-end coordinate q_e and the point's two
    /// axial shape functions (of q_e - 1 and q_e).
    #[inline]
    fn axial(&self, pt: &ExactPoint<D>) -> Option<(usize, [f64; 2])> {
        self.axial_end.map(|e| (e, [pt.psi[e - 1], pt.psi[e]]))
    }

    /// Velocity-dependent inertia forces and gravity, -int rho A J^T (J' p' + g e_y),
    /// plus the crank's weight; no elastic forces. With the rows r1, r2 of
    /// [`Self::mass_matrix`] and the local accelerations b1, b2 (along, across the chord)
    /// this is -int rho A (r1 b1 + r2 b2) ds.
    pub fn inertia_forces(&self, p: &SVector<f64, D>, v: &SVector<f64, D>) -> SVector<f64, D> {
        let n = self.lateral;
        let (sd, cd) = (p[0] - p[1]).sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (w1, w2) = (v[0], v[1]);
        let base = self.l1 * w1 * w1;
        let (gx, gy) = (self.gravity * s2, self.gravity * c2);
        let q = &p.as_slice()[3..3 + n];
        let qd = &v.as_slice()[3..3 + n];
        let mut gq = [0.0; D];
        let (mut sb1, mut sb2, mut f1) = (0.0, 0.0, 0.0);
        let mut f = SVector::<f64, D>::zeros();
        for pt in &self.points {
            let (y, x) = self.lateral_point(pt, p, q, &mut gq);
            let (mut vd, mut qdgqd, mut qgqd) = (0.0, 0.0, 0.0);
            for i in 0..n {
                let s = Self::g_row_dot(pt, i, qd);
                qdgqd += s * qd[i];
                qgqd += s * q[i];
                vd += pt.phi[3 + i] * qd[i];
            }
            let axial = self.axial(pt);
            let uad = axial.map_or(0.0, |(e, psi)| psi[0] * v[e - 1] + psi[1] * v[e]);
            let ud = uad - qgqd;
            let b1 = -base * cd - w2 * w2 * x - 2.0 * w2 * vd - qdgqd + gx;
            let b2 = -base * sd - w2 * w2 * y + 2.0 * w2 * ud + gy;
            let (wb1, wb2) = (pt.w * b1, pt.w * b2);
            sb1 += wb1;
            sb2 += wb2;
            f1 += x * wb2 - y * wb1;
            for i in 0..n {
                f[3 + i] += gq[i] * wb1 - pt.phi[3 + i] * wb2;
            }
            if let Some((e, psi)) = axial {
                f[e - 1] -= psi[0] * wb1;
                f[e] -= psi[1] * wb1;
            }
        }
        f[0] = -self.l1 * (cd * sb2 - sd * sb1) - self.crank_weight * p[0].cos();
        f[1] = -f1;
        f
    }

    /// Generalised force of the curvature nonlinearity, -dU4/dq with
    /// U4 = 1/2 EI int v''^2 v'^2.
    pub fn curvature_force(&self, p: &SVector<f64, D>) -> SVector<f64, D> {
        let lat = 3..3 + self.lateral;
        let q = &p.as_slice()[lat.clone()];
        let mut f = SVector::<f64, D>::zeros();
        for (w, d1, d2) in &self.grid {
            let (d1, d2) = (&d1.as_slice()[lat.clone()], &d2.as_slice()[lat.clone()]);
            let (mut v1, mut v2) = (0.0, 0.0);
            for i in 0..q.len() {
                v1 += d1[i] * q[i];
                v2 += d2[i] * q[i];
            }
            let (a, b) = (w * self.ei * v2 * v1 * v1, w * self.ei * v2 * v2 * v1);
            for i in 0..q.len() {
                f[3 + i] -= d2[i] * a + d1[i] * b;
            }
        }
        f
    }

    /// Gravity potential of crank and rod plus the curvature energy U4 (the linear
    /// strain energy is added by the caller).
    pub fn potential(&self, p: &SVector<f64, D>) -> f64 {
        let (s1, _) = p[0].sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let mut grav = self.crank_weight * s1;
        for pt in &self.points {
            let u = pt.psi.dot(p) - 0.5 * (pt.g * p).dot(p);
            let v = pt.phi.dot(p);
            grav += self.gravity * pt.w * (self.l1 * s1 + (pt.s + u) * s2 + v * c2);
        }
        let mut u4 = 0.0;
        for (w, d1, d2) in &self.grid {
            let (v1, v2) = (d1.dot(p), d2.dot(p));
            u4 += 0.5 * self.ei * w * v2 * v2 * v1 * v1;
        }
        grav + u4
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{join, split};
    use crate::mechanism::augmented::{Augmented, Index1};
    use crate::mechanism::reduced::Reduced;
    use crate::rig::{Rig, Stiffening};

    /// Composite Simpson rule with 4000 intervals (independent of the Gauss rules).
    fn quad(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let n = 4000;
        let h = (b - a) / n as f64;
        let inner: f64 = (1..n)
            .map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        (f(a) + inner + f(b)) * h / 3.0
    }

    fn paper(overrides: &[&str]) -> Mechanism {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("experiments/rigs/paper-rig.toml");
        // 2 modes: the fixed sizes below (Reduced<2, 4>, Augmented<5, 10>)
        let mut set: Vec<String> = vec![
            "rod.geometric_stiffening=true".into(),
            "rod.stiffening=\"nonlinear\"".into(),
            "rod.lateral_modes=2".into(),
        ];
        set.extend(overrides.iter().map(|s| s.to_string()));
        let mech = Mechanism::from_rig(&Rig::load(&path, &set).expect("preset"));
        assert_eq!(mech.stiffening, Stiffening::Nonlinear);
        mech
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [3, 8] {
            let rule = gauss_legendre(n);
            for k in 0..2 * n {
                let q: f64 = rule.iter().map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = if k % 2 == 0 {
                    2.0 / (k as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((q - exact).abs() < 1e-14, "n {n} k {k}: {q} vs {exact}");
            }
        }
    }

    /// G(s) against its definition, and G(l2) = diag(k_i^2 l2 / 2).
    #[test]
    fn foreshortening_matrix_matches_definition() {
        let (l, pi) = (0.35, std::f64::consts::PI);
        let k: Vec<f64> = (1..=3).map(|i| i as f64 * pi / l).collect();
        for &s in &[0.1, 0.2345, l] {
            let g = foreshortening_matrix(&k, s);
            for i in 0..3 {
                for j in 0..3 {
                    let d = quad(
                        |x| k[i] * (k[i] * x).cos() * k[j] * (k[j] * x).cos(),
                        0.0,
                        s,
                    );
                    assert!((g[i * 3 + j] - d).abs() < 1e-10 * (1.0 + d.abs()));
                }
            }
        }
        let g = foreshortening_matrix(&k, l);
        for i in 0..3 {
            assert!((g[i * 4] - k[i] * k[i] * l / 2.0).abs() < 1e-12 * g[i * 4]);
        }
    }

    /// The mass matrix and inertia forces by their definitions, point by point:
    /// M = m_rigid + int rho A (r1 r1^T + r2 r2^T), f = -int rho A (r1 b1 + r2 b2).
    fn by_definition<const D: usize>(
        e: &ExactKinematics<D>,
        p: &SVector<f64, D>,
        v: &SVector<f64, D>,
    ) -> (SMatrix<f64, D, D>, SVector<f64, D>) {
        let sc = (p[0] - p[1]).sin_cos();
        let (s2, c2) = p[1].sin_cos();
        let (w1, w2) = (v[0], v[1]);
        let base = e.l1 * w1 * w1;
        let (gx, gy) = (e.gravity * s2, e.gravity * c2);
        let mut m = e.m_rigid;
        let mut f = SVector::<f64, D>::zeros();
        for pt in &e.points {
            let (r1, r2, x, y, _) = e.jacobian_rows(pt, p, sc);
            m += (r1 * r1.transpose() + r2 * r2.transpose()) * pt.w;
            let gqd = pt.g * v;
            let ud = pt.psi.dot(v) - gqd.dot(p);
            let vd = pt.phi.dot(v);
            let b1 = -base * sc.1 - w2 * w2 * x - 2.0 * w2 * vd - gqd.dot(v) + gx;
            let b2 = -base * sc.0 - w2 * w2 * y + 2.0 * w2 * ud + gy;
            f -= (r1 * b1 + r2 * b2) * pt.w;
        }
        f[0] -= e.crank_weight * p[0].cos();
        (m, f)
    }

    /// The tabulated moments and the lateral-only loops of `mass_matrix` and
    /// `inertia_forces` give the definitions' values, with and without the axial field.
    #[test]
    fn fast_mass_matrix_and_forces_equal_their_definitions() {
        fn check<const D: usize>(mech: &Mechanism) {
            let e = ExactKinematics::<D>::new(mech);
            let mut p = SVector::<f64, D>::zeros();
            let mut v = SVector::<f64, D>::zeros();
            p[0] = 0.7;
            p[1] = -0.1;
            p[2] = 0.38;
            v[0] = 300.0;
            v[1] = -40.0;
            v[2] = -12.0;
            for k in 3..D {
                p[k] = 3e-3 * (k as f64 - 2.5).sin();
                v[k] = 2.0 * (k as f64 * 1.3).cos();
            }
            let (m, f) = by_definition(&e, &p, &v);
            let dm = (e.mass_matrix(&p) - m).amax() / m.amax();
            let df = (e.inertia_forces(&p, &v) - f).amax() / f.amax();
            assert!(dm < 1e-14 && df < 1e-14, "D = {D}: {dm:e} {df:e}");
            assert_eq!(e.mass_matrix(&p), e.mass_matrix(&p).transpose());
        }
        let mech = paper(&["gravity=9.81", "rod.inertia=0.0072"]);
        check::<5>(&mech);
        let mut axial = paper(&["gravity=9.81"]);
        axial.shape.axial = true;
        check::<7>(&axial);
    }

    /// At q = 0 the exact kinematics give the closed-form mass matrix and forces of the
    /// linear floating-frame model; their difference is first order in the deflection
    /// (the foreshortening's axial displacement, dr/dq ~ -(G q) e1, meets the rigid-body
    /// accelerations: this is where the geometric stiffening comes from).
    #[test]
    fn exact_kinematics_reduce_to_the_linear_model() {
        let nl = paper(&["gravity=9.81", "rod.inertia=0.0072"]);
        let mut lin = nl.clone();
        lin.geometric_stiffening = false;
        let (e, c) = (Augmented::<5, 10>::new(&nl), Augmented::<5, 10>::new(&lin));
        let diff = |eps: f64| {
            let p = SVector::<f64, 5>::from([0.7, -0.1, 0.38, 3e-3 * eps, -1e-3 * eps]);
            let v = SVector::<f64, 5>::from([300.0, -40.0, -12.0, 2.0 * eps, 0.5 * eps]);
            let dm = (e.mass_matrix(&p) - c.mass_matrix(&p)).amax() / c.mass_matrix(&p).amax();
            let df = (e.forces(0.0, &p, &v) - c.forces(0.0, &p, &v)).amax()
                / c.forces(0.0, &p, &v).amax();
            (dm, df)
        };
        let (m0, f0) = diff(0.0);
        assert!(m0 < 1e-14 && f0 < 1e-13, "at q = 0: {m0:e} {f0:e}");
        let ((m1, f1), (m2, f2)) = (diff(1e-2), diff(5e-3));
        assert!((m1 / m2 - 2.0).abs() < 0.01, "mass ratio {}", m1 / m2);
        assert!((f1 / f2 - 2.0).abs() < 0.01, "force ratio {}", f1 / f2);
    }

    /// The reduced second-order equations against the exact-kinematics augmented system
    /// at the same state: the elastic accelerations differ at third order in the
    /// deflection or higher, and by far less than the nonlinear terms themselves.
    #[test]
    fn reduced_terms_match_exact_kinematics_to_third_order() {
        let mech = paper(&["gravity=9.81"]);
        let red = Reduced::<2, 4>::new(&mech);
        let aug = Augmented::<5, 10>::new(&mech);
        let t = 0.0123;
        let kin = red.rigid(t);
        let frame = red.frame(&kin);
        let c = red.coefficients(&kin);
        let gap = |eps: f64| {
            let q = SVector::<f64, 2>::from([4e-3, -1.5e-3]) * eps;
            let qd = SVector::<f64, 2>::from([3.0, 2.0]) * eps;
            let lin = red.acceleration(&c, &q, &qd);
            let acc = red.nonlinear().unwrap().acceleration(&frame, &q, &qd, &lin);
            let (rp, rv) = red.rigid_coordinates(t, &q, &qd);
            let p = SVector::<f64, 5>::from([rp[0], rp[1], rp[2], q[0], q[1]]);
            let v = SVector::<f64, 5>::from([rv[0], rv[1], rv[2], qd[0], qd[1]]);
            // the state satisfies the exact constraints
            assert!(aug.constraints(t, &p).amax() < 1e-15);
            assert!(aug.velocity_constraints(&p, &v).amax() < 1e-12);
            let exact = aug.solve(t, &p, &v).acc.fixed_rows::<2>(3).into_owned();
            ((exact - acc).amax(), (acc - lin).amax())
        };
        let (e1, s1) = gap(1.0);
        let (e2, s2) = gap(0.5);
        eprintln!("gap {e1:.3e} -> {e2:.3e}, nonlinear terms {s1:.3e} -> {s2:.3e} (m/s^2)");
        // at the amplitude of the 300 rad/s response the gap is 5e-4 of the second-order
        // terms and falls faster than the cube of the deflection
        assert!(e1 < 1e-3 * s1, "{e1:e} vs {s1:e}");
        assert!(e1 / e2 > 7.0, "gap ratio {}", e1 / e2);
        // second-order terms plus the cubic curvature force
        assert!((4.0..8.0).contains(&(s1 / s2)), "ratio {}", s1 / s2);
    }

    /// Free crank, no damping: the exact-kinematics equations conserve the total energy
    /// (kinetic energy of the foreshortened rod, nonlinear curvature, gravity).
    #[test]
    fn exact_kinematics_conserve_energy() {
        use crate::integrate::dopri5;
        let mut mech = paper(&["gravity=9.81"]);
        mech.driven = false;
        let model = Augmented::<5, 10>::new(&mech);
        let p0 = SVector::<f64, 5>::from([0.0, 0.0, 0.4, 4e-3, -1e-3]);
        let v0 = SVector::<f64, 5>::from([300.0, -300.0 * 0.05 / 0.35, 0.0, 0.0, 0.0]);
        let (p0, v0) = model.project_state(0.0, &p0, &v0);
        let energy = |y: &SVector<f64, 10>| {
            let (p, v) = split::<5, 10>(y);
            let (k, u) = model.energy(&p, &v);
            k + u
        };
        let y0 = join(&p0, &v0);
        let e0 = energy(&y0);
        let times: Vec<f64> = (0..=50).map(|i| i as f64 * 4e-4).collect();
        let opts = dopri5::Options {
            rtol: 1e-12,
            atol: 1e-15,
            ..Default::default()
        };
        let mut drift: f64 = 0.0;
        let mut last = y0;
        dopri5::integrate(&model, y0, &times, &opts, |_, _, y| {
            drift = drift.max((energy(y) - e0).abs() / e0);
            last = *y;
        })
        .unwrap();
        eprintln!(
            "E0 {e0:.6} J, max relative drift {drift:.2e}, q at end {:?}",
            &last.as_slice()[3..5]
        );
        assert!(drift < 1e-9, "energy drift {drift:e}");
        assert!(last[3].abs() > 1e-5, "the rod vibrates");
    }
}
