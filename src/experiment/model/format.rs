//! Number formats of the report, in one place: REPORT.md's template uses them
//! as filters and the figure captions and claim summaries call them directly, so a
//! number reads the same everywhere. Every formatter writes "n/a" for a value that is not
//! finite.

fn finite(x: f64, f: impl Fn(f64) -> String) -> String {
    if x.is_finite() {
        f(x)
    } else {
        "n/a".into()
    }
}

/// A length in mm: 2 decimals ("49.98").
pub(crate) fn mm(x: f64) -> String {
    finite(x, |x| format!("{x:.2}"))
}

/// An error in m (paper eq. 7): 3 significant digits ("2.54e-5").
pub(crate) fn error_m(x: f64) -> String {
    finite(x, |x| format!("{x:.2e}"))
}

/// A ratio: 3 decimals, or 3 significant digits outside [0.01, 100).
pub(crate) fn ratio(x: f64) -> String {
    finite(x, |x| {
        if (0.01..100.0).contains(&x) {
            format!("{x:.3}")
        } else {
            format!("{x:.2e}")
        }
    })
}

/// A p value: 3 decimals, or 2 significant digits below 0.001.
pub(crate) fn p_value(p: f64) -> String {
    finite(p, |p| {
        if p < 1e-3 {
            format!("{p:.1e}")
        } else {
            format!("{p:.3}")
        }
    })
}

/// A fraction or a z score: 2 decimals ("0.83").
pub(crate) fn fraction(x: f64) -> String {
    finite(x, |x| format!("{x:.2}"))
}

/// A factor between two medians: 3 decimals ("0.169").
pub(crate) fn factor(x: f64) -> String {
    finite(x, |x| format!("{x:.3}"))
}

/// A fixed number of decimals ("12.34" for `fixed(12.3449, 2)`), e.g. CPU seconds per
/// generation.
pub(crate) fn fixed(x: f64, decimals: usize) -> String {
    finite(x, |x| format!("{x:.decimals$}"))
}

/// A time step in s: 3 significant digits ("2.50e-5").
pub(crate) fn seconds(x: f64) -> String {
    finite(x, |x| format!("{x:.2e}"))
}

/// A number as written in the paper or an experiment file (shortest round-trip form).
pub(crate) fn num(x: f64) -> String {
    format!("{x}")
}

/// A grid coordinate rounded to 1e-6 ("55", not "55.00000000000001").
pub(crate) fn short(x: f64) -> String {
    num((x * 1e6).round() / 1e6)
}

/// A paper error as written, in exponent form ("1.40904e-3").
pub(crate) fn paper_error(x: f64) -> String {
    format!("{x:e}")
}

/// A design (l1, l2) in mm as the paper writes it: "(50, 350)".
pub(crate) fn mm_pair(l: [f64; 2]) -> String {
    format!("({}, {})", num(l[0]), num(l[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(mm(49.984), "49.98");
        assert_eq!(error_m(2.5449e-5), "2.54e-5");
        assert_eq!(ratio(0.33706), "0.337");
        assert_eq!(ratio(250.0), "2.50e2");
        assert_eq!(p_value(7.8e-6), "7.8e-6");
        assert_eq!(p_value(0.1054), "0.105");
        assert_eq!(short(55.000_000_000_01), "55");
        assert_eq!(paper_error(0.00140904), "1.40904e-3");
        assert_eq!(mm(f64::NAN), "n/a");
    }
}
