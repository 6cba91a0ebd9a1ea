//! Acceptance test 5 of issue 2: the augmented model's mass matrix M(p), velocity-dependent
//! forces, strain energy and kinetic energy equal those of an independent continuum
//! reference, at random states and for several mode counts, with and without the axial
//! field.
//!
//! The reference knows nothing of `shape.rs` or `augmented.rs`: it is built only from the
//! rod's position field
//!
//!   r(s) = r_A + R(th2) (s + u(s), v(s)),   r_A = l1 (cos th1, sin th1),
//!   v(s) = sum_i q_i sin(i pi s / l2),
//!   u(s) = q_m 4 xi (1 - xi) + q_e xi (2 xi - 1),   xi = s / l2   (when `rod.axial`),
//!
//! with the coordinate order (th1, th2, x, lateral q_1..q_N, q_m, q_e), and
//!
//!   T = 1/2 J1 th1'^2 + 1/2 int rho A |r_dot|^2 ds + 1/2 m3 x'^2,
//!   U = 1/2 int E I v''^2 ds + 1/2 int E A u'^2 ds.
//!
//! r_dot = d/de r(p + e v) and the s-derivatives v'', u' are taken by forward-mode
//! automatic differentiation (a second-order Taylor jet) of that one position formula, so
//! no derivative is written by hand; the integrals use a composite Gauss-Legendre rule
//! (20 panels x 10 points, nodes computed here by Newton's method). From T and U:
//!
//! 1. M_ref = Hessian of T in v, by polarisation (T is exactly quadratic in v);
//! 2. f_ref = dT/dp - (d/dp (dT/dv)) v (Lagrange), with dT/dv = rho A int r_dot . dr/dp_k
//!    (+ J1 th1', m3 x') from the jets and both derivatives in p by a fourth-order central
//!    difference stencil (dT/dp per coordinate, d/dp (dT/dv) v as the directional
//!    derivative along v); compared with forces(t, p, v) - forces(t, p, 0), i.e. the
//!    model's forces with the elastic force -K q removed (no damping, no gravity, no
//!    geometric stiffening);
//! 3. K q = grad U (central differences, exact for the quadratic U) against
//!    -forces(t, p, 0), and 1/2 q^T K q = energy(p, 0).1 against U;
//! 4. energy(p, v).0 against T.
//!
//! A negative control (the crank-pin velocity dropped from r, and a wrong bending
//! stiffness) shows every comparison can fail.
use flexcrank::mechanism::augmented::Augmented;
use flexcrank::mechanism::Mechanism;
use flexcrank::rig::Rig;
use nalgebra::{DMatrix, DVector, SVector};
use std::f64::consts::PI;
use std::ops::{Add, Mul, Sub};

/// A preset of `experiments/rigs/` with `--set`-style overrides (as `tests/common`, which
/// is not imported here: its reference constants trip clippy::excessive_precision).
fn rig(name: &str, overrides: &[&str]) -> Rig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/rigs")
        .join(name);
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Rig::load(&path, &o).expect("preset loads")
}

// ---------------------------------------------------------------------------------------
// Second-order Taylor jet: f(e) = c0 + c1 e + c2 e^2 + O(e^3).

#[derive(Debug, Clone, Copy)]
struct Jet {
    c0: f64,
    c1: f64,
    c2: f64,
}

impl Jet {
    fn constant(c0: f64) -> Self {
        Self {
            c0,
            c1: 0.0,
            c2: 0.0,
        }
    }
    /// The variable itself: c0 + 1 e.
    fn variable(c0: f64, rate: f64) -> Self {
        Self {
            c0,
            c1: rate,
            c2: 0.0,
        }
    }
    fn sin(self) -> Self {
        let (s, c) = self.c0.sin_cos();
        Self {
            c0: s,
            c1: c * self.c1,
            c2: c * self.c2 - 0.5 * s * self.c1 * self.c1,
        }
    }
    fn cos(self) -> Self {
        let (s, c) = self.c0.sin_cos();
        Self {
            c0: c,
            c1: -s * self.c1,
            c2: -s * self.c2 - 0.5 * c * self.c1 * self.c1,
        }
    }
    fn scale(self, k: f64) -> Self {
        Self {
            c0: k * self.c0,
            c1: k * self.c1,
            c2: k * self.c2,
        }
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet {
            c0: self.c0 + o.c0,
            c1: self.c1 + o.c1,
            c2: self.c2 + o.c2,
        }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet {
            c0: self.c0 - o.c0,
            c1: self.c1 - o.c1,
            c2: self.c2 - o.c2,
        }
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            c0: self.c0 * o.c0,
            c1: self.c0 * o.c1 + self.c1 * o.c0,
            c2: self.c0 * o.c2 + self.c1 * o.c1 + self.c2 * o.c0,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Quadrature.

/// n-point Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Composite rule on [0, l]: `panels` panels of an n-point Gauss-Legendre rule.
fn composite_rule(l: f64, panels: usize, n: usize) -> Vec<(f64, f64)> {
    let base = gauss_legendre(n);
    let h = l / panels as f64;
    (0..panels)
        .flat_map(|k| {
            let mid = (k as f64 + 0.5) * h;
            base.iter()
                .map(move |&(x, w)| (mid + 0.5 * h * x, 0.5 * h * w))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Continuum reference.

#[derive(Debug, Clone)]
struct Continuum {
    l1: f64,
    l2: f64,
    rho_a: f64,
    ei: f64,
    ea: f64,
    j1: f64,
    m3: f64,
    lateral: usize,
    axial: bool,
    /// Include the crank pin r_A in r (false only in the negative control).
    crank_pin: bool,
    rule: Vec<(f64, f64)>,
}

impl Continuum {
    /// Physical data straight from the rig, with the preset's rules for what it leaves
    /// open (J1 = m1 l1^2 / 3, m1 = mass_per_length l1, m3 = mass_ratio rho A l2).
    fn from_rig(r: &Rig) -> Self {
        assert!(r.crank.inertia.is_none() && r.rod.inertia.is_none());
        assert!(r.slider.mass.is_none());
        assert_eq!(r.rod.axial_mass_scale, 1.0);
        assert_eq!(r.rod.pi, PI);
        assert_eq!(r.gravity, 0.0);
        assert_eq!(r.rod.damping_ratio, 0.0);
        assert!(!r.rod.geometric_stiffening);
        let (b, h) = (r.rod.width, r.rod.height);
        let area = b * h;
        let rho_a = r.rod.density * area;
        let l1 = r.crank.length;
        let l2 = r.rod.length;
        let m1 = r.crank.mass_per_length * l1;
        Self {
            l1,
            l2,
            rho_a,
            ei: r.rod.youngs_modulus * b * h.powi(3) / 12.0,
            ea: r.rod.youngs_modulus * area,
            j1: m1 * l1 * l1 / 3.0,
            m3: r.slider.mass_ratio * rho_a * l2,
            lateral: r.rod.lateral_modes,
            axial: r.rod.axial,
            crank_pin: true,
            rule: composite_rule(l2, 20, 10),
        }
    }

    fn dofs(&self) -> usize {
        3 + self.lateral + if self.axial { 2 } else { 0 }
    }

    /// Local displacement (u(s), v(s)) in the floating frame.
    fn local_field(&self, s: Jet, q: &[Jet]) -> (Jet, Jet) {
        let mut v = Jet::constant(0.0);
        for (k, qk) in q.iter().take(self.lateral).enumerate() {
            v = v + *qk * s.scale((k + 1) as f64 * PI / self.l2).sin();
        }
        let mut u = Jet::constant(0.0);
        if self.axial {
            let xi = s.scale(1.0 / self.l2);
            let one = Jet::constant(1.0);
            let n_mid = (xi * (one - xi)).scale(4.0);
            let n_end = xi * (xi.scale(2.0) - one);
            u = q[self.lateral] * n_mid + q[self.lateral + 1] * n_end;
        }
        (u, v)
    }

    /// Inertial position of the material point at arclength s.
    fn position(&self, s: Jet, p: &[Jet]) -> (Jet, Jet) {
        let (th1, th2) = (p[0], p[1]);
        let (u, v) = self.local_field(s, &p[3..]);
        let (x, y) = (s + u, v);
        let (c2, s2) = (th2.cos(), th2.sin());
        let mut rx = c2 * x - s2 * y;
        let mut ry = s2 * x + c2 * y;
        if self.crank_pin {
            rx = rx + th1.cos().scale(self.l1);
            ry = ry + th1.sin().scale(self.l1);
        }
        (rx, ry)
    }

    /// Position at plain values (no derivative).
    fn position_at(&self, s: f64, p: &[f64]) -> (f64, f64) {
        let pj: Vec<Jet> = p.iter().map(|&x| Jet::constant(x)).collect();
        let (x, y) = self.position(Jet::constant(s), &pj);
        (x.c0, y.c0)
    }

    /// r_dot(s) = d/de r(s; p + e v) at e = 0.
    fn velocity_at(&self, s: f64, p: &[f64], v: &[f64]) -> (f64, f64) {
        let pj: Vec<Jet> = p
            .iter()
            .zip(v)
            .map(|(&x, &dx)| Jet::variable(x, dx))
            .collect();
        let (x, y) = self.position(Jet::constant(s), &pj);
        (x.c1, y.c1)
    }

    fn kinetic(&self, p: &[f64], v: &[f64]) -> f64 {
        let rod: f64 = self
            .rule
            .iter()
            .map(|&(s, w)| {
                let (vx, vy) = self.velocity_at(s, p, v);
                w * (vx * vx + vy * vy)
            })
            .sum();
        0.5 * self.j1 * v[0] * v[0] + 0.5 * self.rho_a * rod + 0.5 * self.m3 * v[2] * v[2]
    }

    /// Strain energy; `q` are the elastic coordinates only.
    fn strain(&self, q: &[f64]) -> f64 {
        let qj: Vec<Jet> = q.iter().map(|&x| Jet::constant(x)).collect();
        self.rule
            .iter()
            .map(|&(s, w)| {
                let (u, v) = self.local_field(Jet::variable(s, 1.0), &qj);
                let (du, d2v) = (u.c1, 2.0 * v.c2);
                w * 0.5 * (self.ei * d2v * d2v + self.ea * du * du)
            })
            .sum()
    }

    /// Momentum dT/dv = M_ref v, evaluated as rho A int r_dot . J_k ds plus J1 th1' and
    /// m3 x', with J_k = dr/dp_k (the jet's derivative along e_k): the same continuum,
    /// without the cancellation of the polarisation formula.
    fn momentum(&self, p: &[f64], v: &[f64]) -> DVector<f64> {
        let d = self.dofs();
        let mut out = DVector::zeros(d);
        for &(s, w) in &self.rule {
            let (vx, vy) = self.velocity_at(s, p, v);
            for k in 0..d {
                let mut e = vec![0.0; d];
                e[k] = 1.0;
                let (jx, jy) = self.velocity_at(s, p, &e);
                out[k] += w * self.rho_a * (vx * jx + vy * jy);
            }
        }
        out[0] += self.j1 * v[0];
        out[2] += self.m3 * v[2];
        out
    }

    /// Hessian of T in v by polarisation: M_kl = T(e_k + e_l) - T(e_k) - T(e_l).
    fn mass(&self, p: &[f64]) -> DMatrix<f64> {
        let d = self.dofs();
        let unit = |k: usize| {
            let mut e = vec![0.0; d];
            e[k] = 1.0;
            e
        };
        let diag: Vec<f64> = (0..d).map(|k| self.kinetic(p, &unit(k))).collect();
        let mut m = DMatrix::zeros(d, d);
        for k in 0..d {
            m[(k, k)] = 2.0 * diag[k];
            for l in 0..k {
                let mut e = unit(k);
                e[l] = 1.0;
                let mkl = self.kinetic(p, &e) - diag[k] - diag[l];
                m[(k, l)] = mkl;
                m[(l, k)] = mkl;
            }
        }
        m
    }
}

/// Fourth-order central difference of g at h = 0 with step h.
fn d4<T, F>(g: F, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    (g(-2.0 * h) - g(2.0 * h) + (g(h) - g(-h)) * 8.0) * (1.0 / (12.0 * h))
}

fn axpy(p: &[f64], h: f64, dir: &[f64]) -> Vec<f64> {
    p.iter().zip(dir).map(|(a, b)| a + h * b).collect()
}

// ---------------------------------------------------------------------------------------
// Random states.

struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    /// Random sign times a log-uniform magnitude in [lo, hi].
    fn magnitude(&mut self, lo: f64, hi: f64) -> f64 {
        let m = lo * (hi / lo).powf(self.uniform());
        if self.uniform() < 0.5 {
            -m
        } else {
            m
        }
    }
}

/// Angles in (-pi, pi), slider at 0.2..0.4 m, elastic amplitudes up to 1e-3 m; angular
/// rates 10..300 rad/s, slider and elastic rates 1..30 m/s (so that the q' terms, e.g.
/// 2 l1 th2' a.q', are as large as the th'^2 terms).
fn random_states(d: usize, seed: u64, count: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = Lcg(seed);
    (0..count)
        .map(|_| {
            let mut p = vec![rng.range(-PI, PI), rng.range(-PI, PI), rng.range(0.2, 0.4)];
            let mut v = vec![
                rng.magnitude(10.0, 300.0),
                rng.magnitude(10.0, 300.0),
                rng.magnitude(1.0, 30.0),
            ];
            for _ in 3..d {
                p.push(rng.range(-1e-3, 1e-3));
                v.push(rng.magnitude(1.0, 30.0));
            }
            (p, v)
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Comparison.

/// Worst relative deviations over a set of states (the rigid rows of forces(t, p, 0) are
/// asserted to be exactly zero inside `compare`).
#[derive(Debug, Default, Clone, Copy)]
struct Deviations {
    /// max_kl |M_kl - M_ref_kl| / sqrt(M_ref_kk M_ref_ll).
    mass: f64,
    /// max_k |f_k - f_ref_k| / max(|dT/dp_k| + |(M_ref' v)_k|, 1e-3 N_k): relative to the
    /// two terms Lagrange combines, with a floor at 1e-3 of the natural force scale
    /// N_k = sqrt(M_kk 2 T) max(|th1'|, |th2'|) for rows where both (nearly) vanish: the
    /// slider row, exactly zero, where the reference's difference quotient holds only
    /// rounding noise, and the rows of even lateral modes without the axial field, whose
    /// (M' v)_k is exactly zero.
    force: f64,
    /// max over elastic rows |(K q)_k - (grad U)_k| / sqrt(K_ref_kk 2 U) (Cauchy-Schwarz
    /// bound of (K q)_k), with K q = -forces(t, p, 0).
    stiffness: f64,
    /// |1/2 q^T K q - U| / U.
    strain: f64,
    /// |1/2 v^T M v - T| / T.
    kinetic: f64,
}

impl std::fmt::Display for Deviations {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "mass {:.1e}, force {:.1e}, stiffness {:.1e}, strain {:.1e}, kinetic {:.1e}",
            self.mass, self.force, self.stiffness, self.strain, self.kinetic
        )
    }
}

impl Deviations {
    fn max(self, o: Deviations) -> Deviations {
        Deviations {
            mass: self.mass.max(o.mass),
            force: self.force.max(o.force),
            stiffness: self.stiffness.max(o.stiffness),
            strain: self.strain.max(o.strain),
            kinetic: self.kinetic.max(o.kinetic),
        }
    }
}

/// Finite-difference steps. Angles: 1e-3 rad (the directional derivative along v uses
/// 1e-3 / max(|th1'|, |th2'|)), so the fourth-order stencil's truncation ~h^4 / 30 ~ 3e-14
/// and its rounding ~eps / h ~ 1e-13 (times the quadrature's summation). T and dT/dv are
/// polynomials of degree <= 2 in q (r is affine in q), for which the stencil is exact at
/// any step: the q step (0.05 m, comparable to l2 so as not to amplify rounding) and the
/// strain step only set the rounding level.
const ANGLE_STEP: f64 = 1e-3;
const Q_STEP: f64 = 5e-2;
const STRAIN_STEP: f64 = 1e-3;

fn compare<const D: usize, const S: usize>(
    mech: &Mechanism,
    cont: &Continuum,
    states: &[(Vec<f64>, Vec<f64>)],
) -> Deviations {
    assert_eq!(cont.dofs(), D);
    let model = Augmented::<D, S>::new(mech);
    let t = 0.037; // no explicit time dependence without geometric stiffening
    let zero = SVector::<f64, D>::zeros();
    let mut worst = Deviations::default();
    for (p, v) in states {
        let (pv, vv) = (
            SVector::<f64, D>::from_column_slice(p),
            SVector::<f64, D>::from_column_slice(v),
        );
        let mut dev = Deviations::default();

        // 1. mass matrix
        let m_ref = cont.mass(p);
        let m_mod = model.mass_matrix(&pv);
        for k in 0..D {
            for l in 0..D {
                let scale = (m_ref[(k, k)] * m_ref[(l, l)]).sqrt();
                dev.mass = dev.mass.max((m_mod[(k, l)] - m_ref[(k, l)]).abs() / scale);
            }
        }

        // 4. kinetic energy, 3. strain energy
        let t_ref = cont.kinetic(p, v);
        let q = &p[3..];
        let u_ref = cont.strain(q);
        let (t_mod, u_mod) = model.energy(&pv, &vv);
        dev.kinetic = (t_mod - t_ref).abs() / t_ref;
        dev.strain = (u_mod - u_ref).abs() / u_ref;

        // 3. K q = grad U, against -forces(t, p, 0)
        let f0 = model.forces(t, &pv, &zero);
        // at rest, without gravity, the rigid rows carry no force at all
        assert!(f0.fixed_rows::<3>(0).iter().all(|&x| x == 0.0), "{f0}");
        for k in 3..D {
            let mut e = vec![0.0; D - 3];
            e[k - 3] = 1.0;
            let grad = d4(|h| cont.strain(&axpy(q, h, &e)), STRAIN_STEP);
            let k_kk = 2.0 * cont.strain(&e);
            let scale = (k_kk * 2.0 * u_ref).sqrt();
            dev.stiffness = dev.stiffness.max((-f0[k] - grad).abs() / scale);
        }

        // 2. velocity-dependent forces: dT/dp - (d/dp (M v)) v
        let f_mod = model.forces(t, &pv, &vv) - f0;
        let dt_dp: Vec<f64> = (0..D)
            .map(|k| {
                let mut e = vec![0.0; D];
                e[k] = 1.0;
                let h = if k < 3 { ANGLE_STEP } else { Q_STEP };
                d4(|h| cont.kinetic(&axpy(p, h, &e), v), h)
            })
            .collect();
        let rate = v[0].abs().max(v[1].abs());
        let mdot_v = d4(|h| cont.momentum(&axpy(p, h, v), v), ANGLE_STEP / rate);
        for k in 0..D {
            let f_ref = dt_dp[k] - mdot_v[k];
            let natural = (m_ref[(k, k)] * 2.0 * t_ref).sqrt() * rate;
            let scale = (dt_dp[k].abs() + mdot_v[k].abs()).max(1e-2 * natural);
            dev.force = dev.force.max((f_mod[k] - f_ref).abs() / scale);
        }
        worst = worst.max(dev);
    }
    worst
}

fn setup(lateral: usize, axial: bool, extra: &[&str]) -> (Rig, Mechanism, Continuum) {
    let modes = format!("rod.lateral_modes={lateral}");
    let ax = format!("rod.axial={axial}");
    let mut set = vec![
        modes.as_str(),
        ax.as_str(),
        "rod.geometric_stiffening=false",
        "rod.damping_ratio=0.0",
        "gravity=0.0",
    ];
    set.extend_from_slice(extra);
    let r = rig("paper-rig.toml", &set);
    let mech = Mechanism::from_rig(&r);
    let cont = Continuum::from_rig(&r);
    (r, mech, cont)
}

fn compare_dyn(mech: &Mechanism, cont: &Continuum, states: &[(Vec<f64>, Vec<f64>)]) -> Deviations {
    macro_rules! run {
        ($d:literal, $s:literal) => {
            compare::<$d, $s>(mech, cont, states)
        };
    }
    match cont.dofs() {
        4 => run!(4, 8),
        5 => run!(5, 10),
        6 => run!(6, 12),
        7 => run!(7, 14),
        8 => run!(8, 16),
        10 => run!(10, 20),
        n => panic!("no instance for {n} coordinates"),
    }
}

/// The configurations: lateral_modes 1, 2, 3, 5, axial off and on; plus a non-square
/// section (b != h) so that a width/height mix-up in E I would show.
fn configurations() -> Vec<(usize, bool, Vec<&'static str>)> {
    let mut c = Vec::new();
    for lateral in [1, 2, 3, 5] {
        for axial in [false, true] {
            c.push((lateral, axial, vec![]));
        }
    }
    c.push((3, true, vec!["rod.width=0.005", "rod.height=0.011"]));
    c
}

// Tolerances, 10x (forces) to 60..500x (the rest) above the achieved agreement (printed by
// the test) and many orders below the negative control's deviations:
// - mass, kinetic and strain energy: closed forms vs quadrature and polarisation, both
//   accurate to rounding (the Gauss rule's truncation is below 1e-15 for these integrands,
//   see `reference_tools_are_accurate`);
// - forces: the difference stencil's rounding and truncation (~1e-12 of the natural scale
//   N_k), which the term-wise measure amplifies where the two Lagrange terms are small or
//   cancel, up to 100x at the 1% floor: achieved <= 1.0e-10, tolerance 1e-9;
// - stiffness: U quadratic, stencil exact up to rounding.
// Measured (6 states per configuration): mass <= 1.2e-14, force <= 1.0e-10, stiffness
// <= 1.7e-14, strain <= 1.1e-15, kinetic <= 2.0e-15.
const TOL_MASS: f64 = 1e-12;
const TOL_FORCE: f64 = 1e-9;
const TOL_STIFF: f64 = 1e-12;
const TOL_ENERGY: f64 = 1e-12;

#[test]
fn model_equals_continuum_reference() {
    let mut overall = Deviations::default();
    for (i, (lateral, axial, extra)) in configurations().into_iter().enumerate() {
        let (_, mech, cont) = setup(lateral, axial, &extra);
        let states = random_states(cont.dofs(), 0x5eed_0000 + i as u64, 6);
        let dev = compare_dyn(&mech, &cont, &states);
        eprintln!("lateral={lateral} axial={axial} {extra:?}: {dev}");
        overall = overall.max(dev);
        assert!(dev.mass <= TOL_MASS, "mass matrix: {dev:?}");
        assert!(dev.force <= TOL_FORCE, "forces: {dev:?}");
        assert!(dev.stiffness <= TOL_STIFF, "stiffness: {dev:?}");
        assert!(dev.strain <= TOL_ENERGY, "strain energy: {dev:?}");
        assert!(dev.kinetic <= TOL_ENERGY, "kinetic energy: {dev:?}");
    }
    eprintln!("overall worst: {overall}");
}

/// The reference can fail: without the crank-pin velocity in r, M, the forces and T
/// disagree by far more than the tolerances; with E I from h^2 b / 12 (b and h swapped)
/// on a non-square section, K and U do.
#[test]
fn negative_control_detects_a_wrong_reference() {
    for axial in [false, true] {
        let (_, mech, mut cont) = setup(2, axial, &[]);
        cont.crank_pin = false;
        let states = random_states(cont.dofs(), 0xbad, 4);
        let dev = compare_dyn(&mech, &cont, &states);
        eprintln!("no crank pin, axial={axial}: {dev}");
        assert!(dev.mass > 1e3 * TOL_MASS, "{dev:?}");
        assert!(dev.force > 1e3 * TOL_FORCE, "{dev:?}");
        assert!(dev.kinetic > 1e3 * TOL_ENERGY, "{dev:?}");
        // the elastic part does not involve the crank pin
        assert!(dev.stiffness <= TOL_STIFF && dev.strain <= TOL_ENERGY);
    }
    let (r, mech, mut cont) = setup(3, true, &["rod.width=0.005", "rod.height=0.011"]);
    cont.ei = r.rod.youngs_modulus * r.rod.height * r.rod.width.powi(3) / 12.0;
    let dev = compare_dyn(&mech, &cont, &random_states(cont.dofs(), 0xbad, 4));
    eprintln!("E I with b, h swapped: {dev}");
    assert!(dev.stiffness > 1e3 * TOL_STIFF, "{dev:?}");
    assert!(dev.strain > 1e3 * TOL_ENERGY, "{dev:?}");
    assert!(dev.mass <= TOL_MASS && dev.force <= TOL_FORCE && dev.kinetic <= TOL_ENERGY);
}

/// The tools of the reference: the Gauss rule integrates what the integrands contain
/// (sin^2 of the highest product frequency, polynomials), and the jet's r_dot equals a
/// central difference of the position r(p + e v).
#[test]
fn reference_tools_are_accurate() {
    let l = 0.35;
    let rule = composite_rule(l, 20, 10);
    let integrate = |f: &dyn Fn(f64) -> f64| rule.iter().map(|&(s, w)| w * f(s)).sum::<f64>();
    let sin2 = integrate(&|s: f64| (10.0 * PI * s / l).sin().powi(2));
    assert!((sin2 - l / 2.0).abs() < 1e-15, "{sin2}");
    let s4 = integrate(&|s: f64| s.powi(4) * (5.0 * PI * s / l).sin());
    // int_0^l s^4 sin(a s / l) ds, a = 5 pi, by parts: l^5 (1/a - 12/a^3 + 48/a^5)
    let a = 5.0 * PI;
    let exact = l.powi(5) * (1.0 / a - 12.0 / a.powi(3) + 48.0 / a.powi(5));
    assert!((s4 - exact).abs() < 1e-14, "{s4} vs {exact}");

    let (_, _, cont) = setup(3, true, &[]);
    for (p, v) in random_states(cont.dofs(), 7, 3) {
        for s in [0.0, 0.1, 0.35] {
            let (vx, vy) = cont.velocity_at(s, &p, &v);
            let h = 1e-7;
            let (xp, yp) = cont.position_at(s, &axpy(&p, h, &v));
            let (xm, ym) = cont.position_at(s, &axpy(&p, -h, &v));
            let (fx, fy) = ((xp - xm) / (2.0 * h), (yp - ym) / (2.0 * h));
            let scale = vx.hypot(vy);
            assert!(
                (fx - vx).abs().max((fy - vy).abs()) < 1e-6 * scale,
                "s={s}: jet ({vx}, {vy}) vs difference ({fx}, {fy})"
            );
        }
    }
}
