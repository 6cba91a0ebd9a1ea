//! Numerov's method for undamped linear second-order systems
//! q'' = f(t) - S(t) q with coefficients tabulated on a uniform grid t_k = k h
//! (Numerov 1924; Hairer, Norsett & Wanner, *Solving ODEs I*, sec. III.10):
//!
//! q_{n+1} - 2 q_n + q_{n-1} = h^2 / 12 (a_{n+1} + 10 a_n + a_{n-1}),  a = f - S q,
//!
//! order 4, one linear N x N solve per step (implicit in q_{n+1}) and one table point per
//! step, against two for RK4. The start value q_1 comes from two RK4 steps of h / 2 on
//! coefficients evaluated directly by the caller's closure.
//!
//! [`integrate_perturbed`] adds a small state-dependent perturbation g(t, q, q') (the
//! second-order terms of the nonlinear stiffening model): the linear part stays implicit
//! as above; g enters explicitly, g_{n+1} extrapolated from g_n .. g_{n-3} (cubic,
//! error O(h^4); a local error e of the two-step recurrence becomes a global one of
//! e / h^2, so quadratic extrapolation would give order 3, measured), with the rates q'_n
//! it needs from the 5-point backward difference of the grid values (O(h^4)). One evaluation of g per step, against four right-hand sides per RK4 step.
//! The weights are fitted per component to a frequency w_i (exponential fitting, Ixaru &
//! Rizea, Comput. Phys. Commun. 19, 1980; Ixaru & Vanden Berghe, *Exponential Fitting*,
//! 2004, sec. 3.4):
//!
//! q_{n+1} - 2 q_n + q_{n-1} = h^2 (b_i (a_{n+1} + a_{n-1}) + (1 - 2 b_i) a_n),
//! b_i = (H^2 - 2 (1 - cos H)) / (2 H^2 (1 - cos H)), H = w_i h (`fitted_weight`),
//!
//! exact for cos(w_i t), sin(w_i t) and still of order 4 (b_i = 1/12 + H^2/240 + ...).
//! Fitted to the mean natural frequencies of the elastic modes, the free vibrations of
//! the high modes keep their phase over the run: plain Numerov's phase error there
//! (relative H^4 / 480 per radian) is what limits its step on 3 or 4 modes.
//! The scheme is an implicit-explicit (IMEX) Stormer-Cowell method in the sense of
//! Hairer, Norsett & Wanner, sec. III.10, with an explicit part of Adams-Bashforth type.

use super::{Linear, LinearCoefficients as Linear2};
use crate::lanes::{gather_array, Real};
use nalgebra::{SMatrix, SVector};

/// One RK4 step of q'' = f - S q (first-order form) over [t, t + h] given coefficients
/// at t, t + h/2, t + h.
fn rk4_step<const N: usize>(
    c: [&Linear2<N>; 3],
    q: SVector<f64, N>,
    v: SVector<f64, N>,
    h: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let a1 = c[0].accel(&q);
    let (q2, v2) = (q + v * (0.5 * h), v + a1 * (0.5 * h));
    let a2 = c[1].accel(&q2);
    let (q3, v3) = (q + v2 * (0.5 * h), v + a2 * (0.5 * h));
    let a3 = c[1].accel(&q3);
    let (q4, v4) = (q + v3 * h, v + a3 * h);
    let a4 = c[2].accel(&q4);
    (
        q + (v + (v2 + v3) * 2.0 + v4) * (h / 6.0),
        v + (a1 + (a2 + a3) * 2.0 + a4) * (h / 6.0),
    )
}

/// Integrate over the grid of `table` (spacing `h`, `table[k]` at t = k h) from
/// (q0, v0) at t = 0, calling `out(k, q_k)` every `stride` grid points (k = 0 included).
/// `at(t)` evaluates the coefficients off the grid (for the start step only).
/// Returns false if a step matrix I + h^2/12 S is singular.
pub fn integrate<const N: usize>(
    table: &[Linear2<N>],
    h: f64,
    q0: SVector<f64, N>,
    v0: SVector<f64, N>,
    at: impl Fn(f64) -> Linear2<N>,
    stride: usize,
    mut out: impl FnMut(usize, &SVector<f64, N>),
) -> bool {
    let stride = stride.max(1);
    out(0, &q0);
    if table.len() < 2 {
        return true;
    }
    // start: two RK4 steps of h/2
    let (qa, va) = rk4_step([&table[0], &at(0.25 * h), &at(0.5 * h)], q0, v0, 0.5 * h);
    let (q1, _) = rk4_step([&at(0.5 * h), &at(0.75 * h), &table[1]], qa, va, 0.5 * h);
    if stride == 1 {
        out(1, &q1);
    }
    let c = h * h / 12.0;
    let (mut q_prev, mut q) = (q0, q1);
    let (mut a_prev, mut a) = (table[0].accel(&q0), table[1].accel(&q1));
    let identity = SMatrix::<f64, N, N>::identity();
    for k in 1..table.len() - 1 {
        let next = &table[k + 1];
        let rhs = q * 2.0 - q_prev + (next.force + a * 10.0 + a_prev) * c;
        let Some(lu) = (identity + next.stiffness * c).try_inverse() else {
            return false;
        };
        let q_next = lu * rhs;
        (q_prev, q) = (q, q_next);
        (a_prev, a) = (a, next.accel(&q));
        if (k + 1) % stride == 0 {
            out(k + 1, &q);
        }
    }
    true
}

/// Numerov weight b fitted to the frequency w for the step h (module docs); 1/12 (plain
/// Numerov) for w^2 <= 0, the series 1/12 + u/240 + u^2/6048 (u = H^2) for small H.
pub(crate) fn fitted_weight(w2: f64, h: f64) -> f64 {
    let u = w2 * h * h;
    if u <= 0.0 || u.is_nan() {
        1.0 / 12.0
    } else if u < 1e-2 {
        1.0 / 12.0 + u / 240.0 + u * u / 6048.0
    } else {
        let one_minus_cos = 1.0 - u.sqrt().cos();
        (u - 2.0 * one_minus_cos) / (2.0 * u * one_minus_cos)
    }
}

/// Solve (I + diag(c) S) x = r by Gaussian elimination without pivoting: the step
/// matrix is the identity plus h^2 b S, whose entries are below 1 in magnitude for the
/// steps in use (h^2 b w_max^2 ~ 0.2), so it is diagonally dominant. A zero or
/// non-finite pivot gives a non-finite x (the caller checks the grid values).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the elimination's index notation
fn solve_step<const N: usize, R: Real>(c: &[R; N], s: &[[R; N]; N], r: [R; N]) -> [R; N] {
    // the identity added to every entry (+ 0.0 off the diagonal, as written: the same
    // signed zeros as the scalar code had)
    let mut m = *s;
    for i in 0..N {
        for j in 0..N {
            m[i][j] = c[i] * s[i][j] + if i == j { 1.0 } else { 0.0 };
        }
    }
    let mut x = r;
    // triangular loops over 0..N with guards, so that they unroll completely for a
    // constant N; one division per pivot
    let mut inv = [R::splat(0.0); N];
    for j in 0..N {
        inv[j] = R::splat(1.0) / m[j][j];
        for i in 0..N {
            if i <= j {
                continue;
            }
            let f = m[i][j] * inv[j];
            for k in 0..N {
                if k > j {
                    let mjk = m[j][k];
                    m[i][k] -= f * mjk;
                }
            }
            let xj = x[j];
            x[i] -= f * xj;
        }
    }
    for i in (0..N).rev() {
        let mut v = x[i];
        for k in 0..N {
            if k > i {
                v -= m[i][k] * x[k];
            }
        }
        x[i] = v * inv[i];
    }
    x
}

/// a + b, element by element.
#[inline(always)]
fn sum<const N: usize, R: Real>(a: &[R; N], b: &[R; N]) -> [R; N] {
    let mut s = *a;
    for i in 0..N {
        s[i] += b[i];
    }
    s
}

/// Grid values the perturbed scheme starts from: q_k, q'_k at t = k h, k = 0..START.
pub(crate) const START: usize = 4;

/// Start values of [`integrate_perturbed`]: (q_k, q'_k), k = 0..START.
pub type Start<const N: usize, R> = [([R; N], [R; N]); START];

/// The start values `start(p)` of the `R::LANES` systems `parts` in lanes.
pub(crate) fn gather_start<T, const N: usize, R: Real>(
    parts: &[&T],
    start: impl Fn(&T) -> &Start<N, f64>,
) -> Start<N, R> {
    std::array::from_fn(|k| {
        let at = |p: &T| start(p)[k];
        (
            gather_array(parts, |p| at(p).0),
            gather_array(parts, |p| at(p).1),
        )
    })
}

/// Start values of [`integrate_perturbed`] for a system at rest at t = 0 (q = q' = 0):
/// the first-order system `sys` (state (q, q'), S = 2 N) by RK4 with `substeps` steps
/// per grid interval h up to t = (START - 1) h; `None` if a step failed.
pub(crate) fn rk4_start<const N: usize, const S: usize>(
    sys: &impl super::OdeSystem<S>,
    h: f64,
    substeps: usize,
) -> Option<Start<N, f64>> {
    let zero = [0.0; N];
    let mut start = [(zero, zero); START];
    let times: [f64; START] = std::array::from_fn(|k| k as f64 * h);
    super::rk4::integrate(
        sys,
        SVector::<f64, S>::zeros(),
        &times,
        substeps,
        |k, _, y| {
            start[k] = (
                std::array::from_fn(|i| y[i]),
                std::array::from_fn(|i| y[N + i]),
            );
        },
    )
    .ok()?;
    Some(start)
}

/// The system of [`integrate_perturbed`]: its linear coefficients on the grid, generated
/// in order (so that nothing need be tabulated), and the perturbation g at the grid point
/// of the last coefficients, given q, q' and the linear acceleration a_lin = f_k - S_k q
/// (a trait rather than closures, so that an implementation marked `#[inline(always)]` is
/// compiled with its caller's target features). Generic over the number type, so that
/// one implementation runs one system or several in lanes (`crate::lanes`).
pub trait Perturbed<const N: usize, R: Real> {
    /// Coefficients at grid point k; called for k = 0, 1, 2, ... in order, once each.
    fn coefficients(&mut self, k: usize) -> Linear<N, R>;
    /// g(t_k, q, q') at the grid point k of the last [`Perturbed::coefficients`] call.
    fn perturbation(&self, q: &[R; N], v: &[R; N], lin: &[R; N]) -> [R; N];
}

/// Integrate q'' = f(t) - S(t) q + g(k, q, q', f - S q) over the grid t_k = k h,
/// k = 0..=count, of the system `sys` ([`Perturbed`]) with the fitted weights `b`
/// (`fitted_weight`; 1/12 is plain Numerov), from the `START` grid states `start`
/// (q_k, q'_k, k = 0..START, e.g. by a fine RK4 run), calling `out(k, q_k)` at every grid
/// point (the start ones included). A singular step matrix I + h^2 b S makes the
/// values from there on non-finite.
#[inline(always)]
pub fn integrate_perturbed<const N: usize, R: Real>(
    count: usize,
    h: f64,
    b: &[R; N],
    start: &Start<N, R>,
    sys: &mut impl Perturbed<N, R>,
    mut out: impl FnMut(usize, &[R; N]),
) {
    let n_start = START.min(count + 1);
    let zero = [R::splat(0.0); N];
    // history (oldest first): q_{n-3}..q_n, g_{n-3}..g_n, a_{n-1}, a_n (full accelerations)
    let mut qs = [zero; START];
    let mut gs = [zero; START];
    let mut acc = [zero; 2];
    for (k, (q, v)) in start.iter().enumerate().take(n_start) {
        out(k, q);
        let lin = sys.coefficients(k).accel(q);
        let gk = sys.perturbation(q, v, &lin);
        qs = [qs[1], qs[2], qs[3], *q];
        gs = [gs[1], gs[2], gs[3], gk];
        acc = [acc[1], sum(&lin, &gk)];
    }
    let h2 = h * h;
    let outer: [R; N] = b.map(|bi| bi * h2);
    let centre: [R; N] = b.map(|bi| (R::splat(1.0) - bi * 2.0) * h2);
    let w = 1.0 / (12.0 * h);
    for k in START..count + 1 {
        let next = sys.coefficients(k);
        let [q3, q2, q1, q0] = qs;
        // plain loops, not closures: they stay inlined (and compiled for AVX2)
        let mut rhs = zero;
        for i in 0..N {
            let g_pred = (gs[3][i] + gs[1][i]) * 4.0 - gs[2][i] * 6.0 - gs[0][i];
            rhs[i] = q0[i] * 2.0 - q1[i]
                + (next.force[i] + g_pred + acc[0][i]) * outer[i]
                + acc[1][i] * centre[i];
        }
        let q = solve_step(&outer, &next.stiffness, rhs);
        let mut v = zero;
        for i in 0..N {
            v[i] = (q[i] * 25.0 - q0[i] * 48.0 + q1[i] * 36.0 - q2[i] * 16.0 + q3[i] * 3.0) * w;
        }
        let lin = next.accel(&q);
        let gk = sys.perturbation(&q, &v, &lin);
        qs = [q2, q1, q0, q];
        gs = [gs[1], gs[2], gs[3], gk];
        acc = [acc[1], sum(&lin, &gk)];
        out(k, &q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// q'' = -w(t)^2 q + sin t with slowly varying w: order 4 against a fine reference.
    fn run(n: usize) -> f64 {
        let h = 2.0 / n as f64;
        let coeff = |t: f64| Linear2::<1> {
            force: SVector::<f64, 1>::new(t.sin()),
            stiffness: SMatrix::<f64, 1, 1>::new(25.0 * (1.0 + 0.3 * t.cos())),
        };
        let table: Vec<_> = (0..=n).map(|k| coeff(k as f64 * h)).collect();
        let mut last = 0.0;
        assert!(integrate(
            &table,
            h,
            SVector::<f64, 1>::new(1.0),
            SVector::<f64, 1>::new(0.0),
            coeff,
            1,
            |_, q| last = q[0]
        ));
        last
    }

    #[test]
    fn order_four() {
        let reference = run(32768);
        let (e1, e2) = ((run(256) - reference).abs(), (run(512) - reference).abs());
        let ratio = e1 / e2;
        assert!(
            (13.0..19.0).contains(&ratio),
            "ratio {ratio} ({e1:e}, {e2:e})"
        );
    }
}
