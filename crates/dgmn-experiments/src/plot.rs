//! Figure helpers: the embedded font, colours, log-scale panels.

use std::sync::Once;

static FONT: Once = Once::new();

/// Register the embedded DejaVu Sans (`assets/fonts/DejaVuSans.ttf`) as
/// plotters' `sans-serif` font (once per process). Figures never depend on
/// system fonts.
pub fn register_font() {
    FONT.call_once(|| {
        // The font is embedded at compile time; registration only fails for
        // an invalid font file, which the tests would catch.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            include_bytes!("../../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

/// A colour-blind-friendly palette (Okabe–Ito), then black.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (213, 94, 0),    // vermillion
    (0, 114, 178),   // blue
    (0, 158, 115),   // bluish green
    (204, 121, 167), // reddish purple
    (230, 159, 0),   // orange
    (86, 180, 233),  // sky blue
    (0, 0, 0),       // black
    (240, 228, 66),  // yellow
];

/// `log10(max(v, floor))`.
pub fn log10_floored(v: f64, floor: f64) -> f64 {
    v.max(floor).log10()
}

/// Tick label `1E-100` for a power of ten given as its exponent.
pub fn pow10_label(e: f64) -> String {
    format!("1E{:+}", e.round() as i64).replace('+', "+")
}

/// Integer exponent ticks for a log10 range: at most `max_ticks`, at a step
/// of 1, 2, 5, 10, 20, 50, 100, … decades.
pub fn decade_ticks(lo: f64, hi: f64, max_ticks: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-9);
    let mut step = 1.0;
    for s in [1.0, 2.0, 5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 500.0] {
        step = s;
        if span / s <= max_ticks as f64 {
            break;
        }
    }
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_labels() {
        assert_eq!(
            decade_ticks(-3.5, 1.2, 10),
            vec![-3.0, -2.0, -1.0, 0.0, 1.0]
        );
        let t = decade_ticks(-308.0, 5.0, 8);
        assert!(t.len() <= 8 && t.len() >= 3, "{t:?}");
        assert_eq!(pow10_label(-100.0), "1E-100");
        assert_eq!(pow10_label(3.0), "1E+3");
        assert_eq!(log10_floored(0.0, 1e-300), -300.0);
    }
}
