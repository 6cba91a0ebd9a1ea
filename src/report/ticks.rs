//! Tick-label text: numbers at the precision of the tick spacing, powers of ten on log
//! axes, typographic minus signs and superscript exponents. Tick positions are
//! plotters' own (`RangedCoordf64` and `LogCoord` key points).

/// `v` at the precision of the tick spacing `step`: plain decimals, or `m×10ⁿ` for
/// values of 10⁵ and above or below 10⁻³.
pub(crate) fn number_label(v: f64, step: f64) -> String {
    let step = step.abs().max(f64::MIN_POSITIVE);
    let e_step = (step.log10() + 1e-9).floor() as i32;
    if v.abs() < step * 1e-6 {
        // Zero as its neighbours are written (no decimals beside m×10ⁿ labels).
        let d = decimals(step);
        return if e_step < -3 {
            "0".into()
        } else {
            format!("{:.d$}", 0.0)
        };
    }
    let e = v.abs().log10().floor() as i32;
    if !(-3..5).contains(&e) {
        let (m, d) = (v / 10f64.powi(e), decimals(step / 10f64.powi(e)));
        return minus(&format!("{m:.d$}×10{}", superscript(e)));
    }
    let d = decimals(step);
    minus(&format!("{v:.d$}"))
}

/// The fewest decimals (at most 9) that write multiples of `step` exactly.
fn decimals(step: f64) -> usize {
    (0..9)
        .find(|&d| {
            let x = step * 10f64.powi(d as i32);
            (x - x.round()).abs() < 1e-6 * x.max(1.0)
        })
        .unwrap_or(9)
}

/// A key point of a log axis: `10ⁿ`, or `m×10ⁿ` (plain below 10³ and from 10⁻²).
pub(crate) fn log_label(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let e = (v.log10() + 1e-9).floor() as i32;
    let m = (v / 10f64.powi(e) * 1e6).round() / 1e6;
    if m == 1.0 {
        format!("10{}", superscript(e))
    } else if (-2..3).contains(&e) {
        let d = (-e).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{m}×10{}", superscript(e))
    }
}

/// Replace ASCII hyphen-minus by the typographic minus sign ("-0" becomes "0").
pub(crate) fn minus(s: &str) -> String {
    let zero = s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.');
    if zero { &s[1..] } else { s }.replace('-', "\u{2212}")
}

/// An integer in Unicode superscript digits.
pub(crate) fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let sign = if n < 0 { "⁻" } else { "" };
    let digits = n.unsigned_abs().to_string();
    let digits = digits
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    sign.chars().chain(digits).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_at_the_precision_of_the_step() {
        assert_eq!(number_label(0.6000000000000001, 0.2), "0.6");
        assert_eq!(number_label(-2.0, 1.0), "−2");
        assert_eq!(number_label(357.5, 2.5), "357.5");
        assert_eq!(number_label(1e-17, 0.02), "0.00");
        assert_eq!(number_label(0.0, 1e-5), "0");
        assert_eq!(number_label(350.0, 10.0), "350");
        assert_eq!(number_label(4e-5, 1e-5), "4×10⁻⁵");
        assert_eq!(number_label(2.5e-4, 5e-5), "2.5×10⁻⁴");
    }

    #[test]
    fn log_labels() {
        assert_eq!(log_label(1e-4), "10⁻⁴");
        assert_eq!(log_label(1000.0), "10³");
        assert_eq!(log_label(0.05), "0.05");
        assert_eq!(log_label(2e-4), "2×10⁻⁴");
        assert_eq!(log_label(1.0), "10⁰");
    }
}
