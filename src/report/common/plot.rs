//! Shared plotting setup: the embedded font that plotters' text uses (no system font lookup).

use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/DejaVu-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The font family name to use in plotters text styles.
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters (once per process). Call before drawing text.
pub fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded and known to parse; a failure would only lose text, not panic.
        let _ = plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, FONT);
    });
}

#[cfg(test)]
mod tests {
    use plotters::prelude::*;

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
