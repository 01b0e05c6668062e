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

/// A bitmap backend whose text is laid out glyph by glyph at its own left side bearing: plotters'
/// `ab_glyph` text (0.3.7) places each glyph's outline at the pen position without the
/// bearing, so narrow glyphs drift left and leave gaps ("steps 1 28", "RMSE 2. 49e-6"). Every
/// other call goes to the wrapped backend. Wrap a `BitMapBackend` in it and draw as usual.
#[cfg(feature = "plots")]
pub struct Glyphs<B>(pub B);

#[cfg(feature = "plots")]
mod glyphs {
    use ab_glyph::{Font as _, FontRef, ScaleFont as _};
    use plotters_backend::text_anchor::{HPos, VPos};
    use plotters_backend::{
        BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend,
        DrawingErrorKind,
    };

    use super::{FONT, Glyphs};

    type Res<B> = Result<(), DrawingErrorKind<<B as DrawingBackend>::ErrorType>>;

    /// Where each glyph's coverage goes, relative to the text's origin with the baseline at
    /// `baseline` below it: `(x, y, coverage)`; returns the text's advance width.
    pub(super) fn rasterise(
        size: f32,
        baseline: f32,
        text: &str,
        mut put: impl FnMut(i32, i32, f32),
    ) -> f32 {
        let Ok(font) = FontRef::try_from_slice(FONT) else {
            return 0.0;
        };
        let font = font.as_scaled(size);
        let mut pen = 0.0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(size, ab_glyph::point(pen, baseline));
            if let Some(outline) = font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                outline
                    .draw(|x, y, v| put(b.min.x as i32 + x as i32, b.min.y as i32 + y as i32, v));
            }
            pen += font.h_advance(id);
        }
        pen
    }

    impl<B: DrawingBackend> DrawingBackend for Glyphs<B> {
        type ErrorType = B::ErrorType;

        fn get_size(&self) -> (u32, u32) {
            self.0.get_size()
        }
        fn ensure_prepared(&mut self) -> Res<B> {
            self.0.ensure_prepared()
        }
        fn present(&mut self) -> Res<B> {
            self.0.present()
        }
        fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Res<B> {
            self.0.draw_pixel(p, c)
        }
        fn draw_line<S: BackendStyle>(
            &mut self,
            a: BackendCoord,
            b: BackendCoord,
            s: &S,
        ) -> Res<B> {
            self.0.draw_line(a, b, s)
        }
        fn draw_rect<S: BackendStyle>(
            &mut self,
            a: BackendCoord,
            b: BackendCoord,
            s: &S,
            fill: bool,
        ) -> Res<B> {
            self.0.draw_rect(a, b, s, fill)
        }
        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            path: I,
            s: &S,
        ) -> Res<B> {
            self.0.draw_path(path, s)
        }
        fn draw_circle<S: BackendStyle>(
            &mut self,
            c: BackendCoord,
            r: u32,
            s: &S,
            fill: bool,
        ) -> Res<B> {
            self.0.draw_circle(c, r, s, fill)
        }
        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            vert: I,
            s: &S,
        ) -> Res<B> {
            self.0.fill_polygon(vert, s)
        }
        fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Res<B> {
            self.0.blit_bitmap(pos, size, src)
        }

        /// plotters' own placement (anchor from the layout box, rotation), with the glyphs
        /// of [`rasterise`].
        fn draw_text<S: BackendTextStyle>(
            &mut self,
            text: &str,
            style: &S,
            pos: BackendCoord,
        ) -> Res<B> {
            let color = style.color();
            if color.alpha == 0.0 {
                return Ok(());
            }
            let ((x0, y0), (x1, y1)) = style
                .layout_box(text)
                .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
            let (width, height) = (x1 - x0, y1 - y0);
            let dx = match style.anchor().h_pos {
                HPos::Left => 0,
                HPos::Right => -width,
                HPos::Center => -width / 2,
            };
            let dy = match style.anchor().v_pos {
                VPos::Top => 0,
                VPos::Center => -height / 2,
                VPos::Bottom => -height,
            };
            let trans = style.transform();
            let (w, h) = self.get_size();
            // The baseline where plotters puts it: half the size below the origin.
            let size = style.size() as f32;
            let mut result = Ok(());
            rasterise(size, size / 2.0, text, |x, y, v| {
                let (x, y) = trans.transform(x + dx, y + dy);
                let (x, y) = (pos.0 + x, pos.1 + y);
                if result.is_ok() && x >= 0 && y >= 0 && x < w as i32 && y < h as i32 {
                    let c = BackendColor {
                        alpha: color.alpha * f64::from(v),
                        rgb: color.rgb,
                    };
                    result = self.0.draw_pixel((x, y), c);
                }
            });
            result
        }
    }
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

    /// The ink columns of `text` drawn at 24 px through [`super::Glyphs`]: runs of columns with
    /// dark pixels, as (first, last) column.
    fn ink_runs(text: &str) -> Vec<(usize, usize)> {
        super::ensure_font();
        let (w, h) = (200usize, 50usize);
        let mut buf = vec![255u8; w * h * 3];
        {
            let root = super::Glyphs(BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)))
                .into_drawing_area();
            root.draw(&Text::new(text, (10, 10), (super::FAMILY, 24).into_font()))
                .unwrap();
            root.present().unwrap();
        }
        let inked = |x: usize| (0..h).any(|y| buf[(y * w + x) * 3] < 160);
        let mut runs = Vec::new();
        let mut start = None;
        for x in 0..w {
            match (inked(x), start) {
                (true, None) => start = Some(x),
                (false, Some(s)) => {
                    runs.push((s, x - 1));
                    start = None;
                }
                _ => {}
            }
        }
        runs
    }

    /// Where the font puts each glyph's first ink column when `text` starts at x = `x0`: the
    /// pen position plus the glyph's left side bearing.
    fn expected_starts(text: &str, x0: f32, size: f32) -> Vec<i32> {
        use ab_glyph::{Font as _, FontRef, ScaleFont as _};
        let font = FontRef::try_from_slice(super::FONT).unwrap();
        let font = font.as_scaled(size);
        let mut pen = x0;
        text.chars()
            .map(|c| {
                let id = font.glyph_id(c);
                let g = id.with_scale_and_position(size, ab_glyph::point(pen, 0.0));
                pen += font.h_advance(id);
                font.outline_glyph(g).unwrap().px_bounds().min.x as i32
            })
            .collect()
    }

    #[test]
    fn glyphs_start_where_the_font_puts_them() {
        // plotters' own ab_glyph text drops each glyph's left side bearing: "1" (a wide
        // bearing) drifted left of its advance and "128" read "1 28". Each glyph's first ink
        // column must be where the font's advances and bearings put it, within 1 px.
        for text in ["128", "2.49", "0.05"] {
            let runs = ink_runs(text);
            let want = expected_starts(text, 10.0, 24.0);
            let got: Vec<i32> = runs.iter().map(|r| r.0 as i32).collect();
            assert_eq!(
                got.len(),
                want.len(),
                "{text:?}: ink runs {runs:?}, want {want:?}"
            );
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1,
                    "{text:?}: glyphs start at {got:?}, want {want:?} (±1 px)"
                );
            }
        }
    }
}
