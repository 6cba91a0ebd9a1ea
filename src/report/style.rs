//! Fonts, colours and the colour map shared by all figures.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

/// Font family name under which the embedded DejaVu Sans is registered.
pub(crate) const FONT_FAMILY: &str = "flexcrank-dejavu-sans";

/// Register the embedded fonts with plotters exactly once (thread-safe).
///
/// The TTF bytes come from the `dejavu` crate (DejaVu Sans 2.37, Bitstream
/// Vera licence), so rendering never touches the system's font configuration.
pub(crate) fn ensure_fonts() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT_FAMILY, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "embedded DejaVu Sans regular is not a valid font".to_string())?;
            register_font(FONT_FAMILY, FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "embedded DejaVu Sans bold is not a valid font".to_string())?;
            Ok(())
        })
        .clone()
}

/// The one palette of every figure: Okabe–Ito's colour-blind-safe colours (Okabe and
/// Ito 2008), ordered for use on white: blue, vermillion, bluish green, reddish purple,
/// orange, sky blue, black, yellow, then a neutral grey (baselines).
/// `SeriesStyle::color` indexes it (modulo its length).
///
/// Line-style rule of every figure: solid for the curves a figure is about, dashed for a
/// curve drawn over another (ours over the target) and for reference levels and
/// baselines (the paper's numbers, random search); markers only where a point stands
/// for one design.
pub(crate) const PALETTE: [(u8, u8, u8); 9] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (0, 0, 0),
    (240, 228, 66),
    (120, 120, 120),
];

/// Colour `index` of [`PALETTE`], wrapping around.
pub(crate) fn palette_color(index: usize) -> (u8, u8, u8) {
    PALETTE[index % PALETTE.len()]
}

/// Viridis sampled at 11 equidistant points (matplotlib / viridisLite values).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 37, 118),
    (65, 68, 135),
    (53, 96, 141),
    (42, 120, 142),
    (33, 144, 140),
    (34, 168, 132),
    (67, 191, 113),
    (122, 209, 81),
    (187, 223, 39),
    (253, 231, 37),
];

/// Perceptual colour map: `t` in `[0, 1]` (clamped; NaN maps to 0) to an
/// sRGB colour, by linear interpolation in the viridis table.
pub(crate) fn viridis(t: f64) -> (u8, u8, u8) {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let pos = t * (VIRIDIS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_endpoints_and_clamping() {
        assert_eq!(viridis(0.0), (68, 1, 84));
        assert_eq!(viridis(1.0), (253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5), (33, 144, 140));
    }

    #[test]
    fn viridis_luminance_increases() {
        let lum = |(r, g, b): (u8, u8, u8)| {
            0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b)
        };
        let mut prev = -1.0;
        for i in 0..=100 {
            let l = lum(viridis(i as f64 / 100.0));
            assert!(l > prev, "luminance must increase monotonically");
            prev = l;
        }
    }

    #[test]
    fn fonts_register_once_from_many_threads() {
        let handles: Vec<_> = (0..4).map(|_| std::thread::spawn(ensure_fonts)).collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), Ok(()));
        }
    }
}
