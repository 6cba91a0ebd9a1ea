//! Student's t distribution for integer degrees of freedom: the two-sided probability
//! A(t | nu) = P(|T| < t) in closed form (Abramowitz and Stegun 26.7.3 for odd nu,
//! 26.7.4 for even nu) and its inverse by bisection.

use std::f64::consts::PI;

/// A(t | nu) = P(|T| < t) for t >= 0 and nu >= 1 (A&S 26.7.3, 26.7.4).
pub(crate) fn t_two_sided(t: f64, nu: usize) -> f64 {
    assert!(nu >= 1, "degrees of freedom must be at least 1");
    let theta = (t / (nu as f64).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if nu % 2 == 0 {
        // sin(theta) [1 + 1/2 c^2 + 1.3/(2.4) c^4 + ... + 1.3..(nu-3)/(2.4..(nu-2)) c^(nu-2)]
        let (mut term, mut sum) = (1.0, 1.0);
        for k in 0..(nu - 2) / 2 {
            term *= c2 * (2 * k + 1) as f64 / (2 * k + 2) as f64;
            sum += term;
        }
        s * sum
    } else if nu == 1 {
        2.0 * theta / PI
    } else {
        // 2/pi {theta + sin(theta) [c + 2/3 c^3 + ... + 2.4..(nu-3)/(1.3..(nu-2)) c^(nu-2)]}
        let (mut term, mut sum) = (c, c);
        for k in 1..=(nu - 3) / 2 {
            term *= c2 * (2 * k) as f64 / (2 * k + 1) as f64;
            sum += term;
        }
        2.0 / PI * (theta + s * sum)
    }
}

/// The t with P(|T| < t) = `level` (e.g. 0.95 gives the 0.975 quantile), by bisection
/// to the last bit.
pub(crate) fn t_quantile_two_sided(level: f64, nu: usize) -> f64 {
    assert!(level > 0.0 && level < 1.0, "level must lie in (0, 1)");
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while t_two_sided(hi, nu) < level {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if t_two_sided(mid, nu) < level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated 0.975 quantiles (e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.2).
    #[test]
    fn quantiles_match_tables() {
        for (nu, t) in [
            (1, 12.706),
            (2, 4.303),
            (3, 3.182),
            (5, 2.571),
            (8, 2.306),
            (10, 2.228),
            (30, 2.042),
            (100, 1.984),
        ] {
            let q = t_quantile_two_sided(0.95, nu);
            assert!((q - t).abs() < 6e-4, "nu = {nu}: {q} vs {t}");
        }
        // Large nu tends to the normal quantile 1.959964.
        let q = t_quantile_two_sided(0.95, 100_000);
        assert!((q - 1.959964).abs() < 1e-4, "{q}");
    }
}
