//! Statistics behind the verdicts: medians and quartiles, geometric means, the
//! two-sided Mann-Whitney U test (normal approximation with tie and continuity
//! corrections) and Spearman's rank correlation. Pure functions of plain samples.

use serde::Serialize;

/// Median, quartiles of a sorted sample (linear interpolation between order statistics).
pub(crate) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// Median (linear interpolation between order statistics; NaN for an empty sample).
pub(crate) fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

/// Geometric mean of positive values (NaN if empty or any value is not positive).
pub(crate) fn geometric_mean(values: &[f64]) -> f64 {
    if values.is_empty() || values.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return f64::NAN;
    }
    (values.iter().map(|v| v.ln()).sum::<f64>() / values.len() as f64).exp()
}

/// Ranks 1..n of `values`, ties sharing the average rank. Also returns the tie
/// correction sum over tie groups of (t^3 - t).
fn ranks(values: &[f64]) -> (Vec<f64>, f64) {
    let n = values.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut r = vec![0.0; n];
    let mut ties = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = avg;
        }
        let t = (j - i + 1) as f64;
        ties += t * t * t - t;
        i = j + 1;
    }
    (r, ties)
}

/// Complementary error function (Numerical Recipes `erfcc`, fractional error < 1.2e-7).
pub(crate) fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Result of a two-sided Mann-Whitney U test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct MannWhitney {
    /// U of the first sample: the number of pairs (a, b) with a > b, ties counting 1/2.
    pub u: f64,
    /// Standard score of U (tie-corrected variance, continuity correction 1/2).
    pub z: f64,
    /// Two-sided p value from the normal approximation.
    pub p: f64,
}

/// Two-sided Mann-Whitney U test of `a` against `b`: normal approximation with tie
/// correction and continuity correction,
/// `z = (|U - n1 n2 / 2| - 1/2) / sigma`,
/// `sigma^2 = n1 n2 / 12 * ((n + 1) - sum(t^3 - t) / (n (n - 1)))`, `p = erfc(z / sqrt 2)`.
/// `p = 1` when every value is tied; NaN values for an empty sample.
pub(crate) fn mann_whitney(a: &[f64], b: &[f64]) -> MannWhitney {
    let (n1, n2) = (a.len() as f64, b.len() as f64);
    if a.is_empty() || b.is_empty() {
        return MannWhitney {
            u: f64::NAN,
            z: f64::NAN,
            p: f64::NAN,
        };
    }
    let all: Vec<f64> = a.iter().chain(b).copied().collect();
    let (r, ties) = ranks(&all);
    let r1: f64 = r[..a.len()].iter().sum();
    let u = r1 - n1 * (n1 + 1.0) / 2.0;
    let n = n1 + n2;
    let var = n1 * n2 / 12.0 * ((n + 1.0) - ties / (n * (n - 1.0)));
    if var.is_nan() || var <= 0.0 {
        return MannWhitney { u, z: 0.0, p: 1.0 };
    }
    let z = ((u - n1 * n2 / 2.0).abs() - 0.5).max(0.0) / var.sqrt();
    MannWhitney {
        u,
        z,
        p: erfc(z / std::f64::consts::SQRT_2).min(1.0),
    }
}

/// Spearman's rank correlation (Pearson correlation of average ranks); NaN for fewer
/// than 2 pairs or a constant sample.
pub(crate) fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    if n < 2 {
        return f64::NAN;
    }
    let (rx, _) = ranks(&x[..n]);
    let (ry, _) = ranks(&y[..n]);
    let mean = (n as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mean) * (b - mean);
        sxx += (a - mean) * (a - mean);
        syy += (b - mean) * (b - mean);
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mann_whitney_matches_hand_computation_with_ties() {
        // Pooled ranks: 1 -> 1, the three 2s -> 3, 3 -> 5, 5 -> 6, 6 -> 7, 7 -> 8, 8 -> 9.
        // R_a = 1 + 3 + 3 + 6 = 13, U_a = 13 - 4 * 5 / 2 = 3, mean 10,
        // var = 20 / 12 * (10 - 24 / 72) = 16.1111, z = (7 - 0.5) / 4.01386 = 1.61939,
        // p = erfc(z / sqrt 2) = 0.105364.
        let t = mann_whitney(&[1.0, 2.0, 2.0, 5.0], &[2.0, 3.0, 6.0, 7.0, 8.0]);
        assert_eq!(t.u, 3.0);
        assert!((t.z - 1.619_387).abs() < 1e-5, "z = {}", t.z);
        assert!((t.p - 0.105_364).abs() < 1e-5, "p = {}", t.p);
        // Symmetric in the samples (U becomes n1 n2 - U).
        let s = mann_whitney(&[2.0, 3.0, 6.0, 7.0, 8.0], &[1.0, 2.0, 2.0, 5.0]);
        assert_eq!(s.u, 17.0);
        assert!((s.p - t.p).abs() < 1e-12);
    }

    #[test]
    fn mann_whitney_without_ties_and_degenerate_cases() {
        // Complete separation: U = 0, var = 9 / 12 * 7 = 5.25, z = 4 / 2.29129 = 1.74574,
        // p = 0.080856.
        let t = mann_whitney(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
        assert_eq!(t.u, 0.0);
        assert!((t.p - 0.080_856).abs() < 1e-5, "p = {}", t.p);
        assert_eq!(mann_whitney(&[1.0, 1.0], &[1.0, 1.0]).p, 1.0);
        assert!(mann_whitney(&[], &[1.0]).p.is_nan());
    }

    #[test]
    fn erfc_is_accurate() {
        for (x, want) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (2.0, 0.004_677_734_981_047_266),
            (-1.0, 1.842_700_792_949_715),
        ] {
            assert!((erfc(x) - want).abs() <= 2e-7 * want, "erfc({x})");
        }
    }

    #[test]
    fn spearman_and_geometric_mean() {
        assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // Ties: ranks x = (1, 2.5, 2.5, 4), y = (1, 2, 3, 4): rho = 4.5 / sqrt(4.5 * 5).
        let rho = spearman(&[1.0, 2.0, 2.0, 3.0], &[1.0, 2.0, 3.0, 4.0]);
        assert!((rho - 4.5 / (4.5f64 * 5.0).sqrt()).abs() < 1e-12);
        assert!(spearman(&[1.0], &[1.0]).is_nan());
        assert!(spearman(&[1.0, 1.0], &[1.0, 2.0]).is_nan());
        assert!((geometric_mean(&[0.5, 2.0]) - 1.0).abs() < 1e-12);
        assert!((geometric_mean(&[1.0, 4.0, 16.0]) - 4.0).abs() < 1e-12);
        assert!(geometric_mean(&[1.0, 0.0]).is_nan());
    }
}
