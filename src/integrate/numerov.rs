//! Numerov's method for undamped linear second-order systems
//! q'' = f(t) - S(t) q with coefficients tabulated on a uniform grid t_k = k h
//! (Numerov 1924; Hairer, Norsett & Wanner, *Solving ODEs I*, sec. III.10):
//!
//! q_{n+1} - 2 q_n + q_{n-1} = h^2 / 12 (a_{n+1} + 10 a_n + a_{n-1}),  a = f - S q,
//!
//! order 4, one linear N x N solve per step (implicit in q_{n+1}) and one table point per
//! step, against two for RK4. The start value q_1 comes from two RK4 steps of h / 2 on
//! coefficients evaluated directly by the caller's closure.

use super::LinearCoefficients as Linear2;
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
