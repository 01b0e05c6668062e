//! Shared plotting setup: whether plots are drawn at all (the feature `plots`), the embedded
//! font that plotters' text uses (no system font lookup), and the ticks and labels of log axes.

/// Whether this build draws plots: the feature `plots` (on by default). Without it the
/// commands that plot write everything else and say [`NOT_DRAWN`] in place of the plot.
pub const ENABLED: bool = cfg!(feature = "plots");

/// What the commands say in place of a plot in a build without the feature `plots`.
pub const NOT_DRAWN: &str = "not drawn: this sdfmarch was built without the feature `plots`";

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/DejaVu-LICENSE.txt`).
#[cfg(feature = "plots")]
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The font family name to use in plotters text styles.
#[cfg(feature = "plots")]
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters (once per process). Call before drawing text.
#[cfg(feature = "plots")]
pub fn ensure_font() {
    use std::sync::Once;
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded and known to parse; a failure would only lose text, not panic.
        let _ = plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, FONT);
    });
}

/// Tick positions of a log axis from `lo` to `hi`: 1, 2 and 5 times the powers of ten, or every
/// 1–9 multiple when the axis spans less than two decades.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let dense = hi / lo < 100.0;
    let mults: &[f64] = if dense {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
        for m in mults {
            let v = m * 10f64.powi(k);
            if v >= lo && v <= hi {
                out.push(v);
            }
        }
    }
    out
}

/// A tick label: two significant digits, plain decimals (no exponent) from 1e-4 to 1e5.
pub fn axis_number(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let mag = v.log10().floor();
    if !(-4.0..5.0).contains(&mag) {
        return format!("{v:.1e}");
    }
    let decimals = (1.0 - mag).max(0.0) as usize;
    let text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

#[cfg(all(test, feature = "plots"))]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn tick_labels() {
        assert_eq!(axis_number(100.0), "100");
        assert_eq!(axis_number(20.0), "20");
        assert_eq!(axis_number(0.05), "0.05");
        assert_eq!(axis_number(0.25), "0.25");
        assert_eq!(axis_number(3.0), "3");
        assert_eq!(axis_number(1e-6), "1.0e-6");
        assert_eq!(
            log_ticks(25.0, 95.0),
            vec![30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0]
        );
        assert_eq!(log_ticks(0.004, 0.6).first(), Some(&0.005));
        assert_eq!(log_ticks(1e-6, 1.0).len(), 19);
    }

    #[test]
    fn text_renders_with_the_embedded_font() {
        super::ensure_font();
        let mut buf = vec![0u8; 200 * 50 * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (200, 50)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.draw(&Text::new(
                "sdfmarch",
                (10, 10),
                (super::FAMILY, 24).into_font(),
            ))
            .unwrap();
            root.present().unwrap();
        }
        assert!(buf.iter().any(|&b| b < 128), "text drew dark pixels");
    }
}
