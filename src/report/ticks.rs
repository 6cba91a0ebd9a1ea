//! Axis tick placement and tick-label formatting.
//!
//! Everything here is pure arithmetic on `f64`, so the figures do not depend on
//! plotters' own (locale-free but quirky) key-point heuristics. Logarithmic
//! axes are handled in log10 space: the caller transforms the data with
//! `log10` and gets ticks whose values are exponents.

/// Tick positions for one axis, with labels for the major ones.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ticks {
    /// Labelled tick positions (axis coordinates; log10 values on a log axis).
    pub major: Vec<f64>,
    /// Unlabelled minor positions (light grid lines).
    pub minor: Vec<f64>,
    /// One label per major tick.
    pub labels: Vec<String>,
    /// Common factor of a linear axis, e.g. `×10⁻³`, shown once next to it.
    pub offset: Option<String>,
}

impl Ticks {
    /// Label of the major tick nearest to `v` (plotters hands back the very
    /// values it was given, so the nearest one is the one).
    pub fn label_for(&self, v: f64) -> String {
        self.major
            .iter()
            .zip(&self.labels)
            .min_by(|a, b| (a.0 - v).abs().total_cmp(&(b.0 - v).abs()))
            .map(|(_, l)| l.clone())
            .unwrap_or_default()
    }
}

/// Upper bound on generated ticks, a guard against precision corner cases.
const MAX_TICKS: usize = 60;

/// A "nice" step (1, 2, 2.5 or 5 times a power of ten) giving at most about
/// `target` intervals over `span`. Returns `(step, mantissa, exponent)`.
fn nice_step(span: f64, target: usize) -> (f64, f64, i32) {
    let raw = span / target.max(1) as f64;
    let mut e = raw.log10().floor() as i32;
    let norm = raw / 10f64.powi(e);
    let m = if norm <= 1.0 + 1e-9 {
        1.0
    } else if norm <= 2.0 + 1e-9 {
        2.0
    } else if norm <= 2.5 + 1e-9 {
        2.5
    } else if norm <= 5.0 + 1e-9 {
        5.0
    } else {
        e += 1;
        1.0
    };
    (m * 10f64.powi(e), m, e)
}

/// Linear ticks inside `[lo, hi]` (requires `lo < hi`, both finite).
pub(crate) fn linear(lo: f64, hi: f64, target: usize) -> Ticks {
    let (step, m, e) = nice_step(hi - lo, target);
    let first = (lo / step - 1e-9).ceil();
    let mut major = Vec::new();
    let mut k = first;
    while major.len() < MAX_TICKS {
        let mut v = k * step;
        if v > hi + step * 1e-9 {
            break;
        }
        if v.abs() < step * 1e-9 {
            v = 0.0;
        }
        major.push(v);
        let next = k + 1.0;
        if next == k {
            break;
        }
        k = next;
    }

    let max_abs = major.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let sci = max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3);
    let shift = if sci {
        max_abs.log10().floor() as i32
    } else {
        0
    };
    // Decimals needed to show the step exactly, in the shifted unit.
    let e_shown = e - shift;
    let extra = if m == 2.5 { 1 } else { 0 };
    let decimals = (extra - e_shown).max(0) as usize;
    let scale = 10f64.powi(shift);
    let labels = major
        .iter()
        .map(|v| minus(&format!("{:.*}", decimals, v / scale)))
        .collect();
    let offset = sci.then(|| format!("×10{}", superscript(shift)));
    Ticks {
        major,
        minor: Vec::new(),
        labels,
        offset,
    }
}

/// Ticks for a log10 axis spanning exponents `[lo, hi]` (requires `lo < hi`).
/// Positions are exponents; labels are the values they stand for.
pub(crate) fn log10(lo: f64, hi: f64, max_labels: usize) -> Ticks {
    let eps = 1e-9;
    let k0 = (lo - eps).ceil() as i64;
    let k1 = (hi + eps).floor() as i64;
    let d0 = lo.floor() as i64;
    let d1 = hi.ceil() as i64;
    let inside = |v: f64| v >= lo - eps && v <= hi + eps;
    let mut major = Vec::new();
    let mut labels = Vec::new();
    let mut minor = Vec::new();

    if k1 - k0 + 1 >= 2 {
        // At least two powers of ten visible: label (every stride-th) power.
        let decades = (k1 - k0 + 1) as usize;
        let stride = decades.div_ceil(max_labels.max(2)).max(1) as i64;
        for k in k0..=k1 {
            if k.rem_euclid(stride) == 0 {
                major.push(k as f64);
                labels.push(format!("10{}", superscript(k as i32)));
            } else {
                minor.push(k as f64);
            }
        }
        if stride == 1 && decades <= 12 {
            for d in d0..=d1 {
                for mult in 2..=9 {
                    let v = d as f64 + (mult as f64).log10();
                    if inside(v) {
                        minor.push(v);
                    }
                }
            }
        }
    } else {
        // Less than two powers of ten: label 1-2-5 (or all) multiples.
        let sets: [&[u32]; 2] = [&[1, 2, 5], &[1, 2, 3, 4, 5, 6, 7, 8, 9]];
        for set in sets {
            major.clear();
            labels.clear();
            for d in d0..=d1 {
                for &mult in set {
                    let v = d as f64 + f64::from(mult).log10();
                    if inside(v) && major.len() < MAX_TICKS {
                        major.push(v);
                        labels.push(log_value_label(mult, d as i32));
                    }
                }
            }
            if major.len() >= 3 {
                break;
            }
        }
        for d in d0..=d1 {
            for mult in 1..=9u32 {
                let v = d as f64 + f64::from(mult).log10();
                if inside(v) && !major.iter().any(|m| (m - v).abs() < eps) {
                    minor.push(v);
                }
            }
        }
    }
    Ticks {
        major,
        minor,
        labels,
        offset: None,
    }
}

/// `mult × 10^d` written plainly when short, otherwise as `m×10ᵈ`.
fn log_value_label(mult: u32, d: i32) -> String {
    if (-4..=4).contains(&d) {
        let v = f64::from(mult) * 10f64.powi(d);
        let decimals = (-d).max(0) as usize;
        format!("{:.*}", decimals, v)
    } else if mult == 1 {
        format!("10{}", superscript(d))
    } else {
        format!("{mult}×10{}", superscript(d))
    }
}

/// Replace ASCII hyphen-minus by the typographic minus sign.
pub(crate) fn minus(s: &str) -> String {
    let s = if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        &s[1..]
    } else {
        s
    };
    s.replace('-', "\u{2212}")
}

/// An integer in Unicode superscript digits.
pub(crate) fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut out = String::new();
    if n < 0 {
        out.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        out.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_nice_and_inside() {
        let t = linear(-0.07, 1.03, 6);
        assert_eq!(t.major, vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert_eq!(t.labels, vec!["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(t.offset, None);
    }

    #[test]
    fn linear_ticks_negative_use_minus_sign() {
        let t = linear(-2.2, 2.2, 5);
        assert_eq!(t.labels, vec!["−2", "−1", "0", "1", "2"]);
    }

    #[test]
    fn tiny_values_get_common_factor() {
        let t = linear(0.0, 4.2e-5, 5);
        assert_eq!(t.offset.as_deref(), Some("×10⁻⁵"));
        assert_eq!(t.labels, vec!["0", "1", "2", "3", "4"]);
    }

    #[test]
    fn log_ticks_powers_of_ten() {
        let t = log10(-6.2, -0.8, 10);
        assert_eq!(t.major, vec![-6.0, -5.0, -4.0, -3.0, -2.0, -1.0]);
        assert_eq!(t.labels[0], "10⁻⁶");
        assert!(t.minor.len() > 30);
    }

    #[test]
    fn log_ticks_within_one_decade() {
        let t = log10(0.1, 0.9, 10);
        assert_eq!(t.labels, vec!["2", "3", "4", "5", "6", "7"]);
        let t = log10(-3.5, -2.2, 10);
        assert_eq!(t.labels, vec!["0.0005", "0.001", "0.002", "0.005"]);
    }
}
