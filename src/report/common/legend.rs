//! A heat map's legend: a strip under the image with the colour ramp ([`crate::frame::output::heat`],
//! viridis), what the colours measure, and the values at both ends of the range. Used for the
//! AOV heat maps of `render --aov` and the difference maps of `compare` (feature `plots`; a build
//! without it writes the maps without the strip).

use image::{Rgb, RgbImage};

use crate::frame::Frame;
use crate::frame::output::{Aov, aov_image};

/// Height of the legend strip in pixels.
pub const STRIP: u32 = 36;

/// `img` with the legend strip below it: the ramp from `lo` (left, the ramp's dark end) to `hi`
/// (right), `caption` above the ramp's middle, and `extra` (e.g. the colours outside the ramp)
/// under it. With `lo` and `hi` both empty (a categorical map) there is no ramp.
#[cfg(feature = "plots")]
pub fn with_legend(img: &RgbImage, caption: &str, lo: &str, hi: &str, extra: &str) -> RgbImage {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};

    use super::plot::{FAMILY, Glyphs, ensure_font};
    use crate::frame::output::heat;

    ensure_font();
    let (w, h) = (img.width().max(160), img.height() + STRIP);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = Glyphs(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
        let _ = root.fill(&WHITE);
        let bar_y = img.height() as i32 + 16;
        let (x0, x1) = (4i32, w as i32 - 4);
        // A categorical map (no range) has no ramp, only its caption and colours.
        let ramp = !(lo.is_empty() && hi.is_empty());
        for x in (x0..x1).filter(|_| ramp) {
            let [r, g, b] = heat((x - x0) as f32 / (x1 - x0 - 1).max(1) as f32);
            let _ = root.draw(&PathElement::new(
                vec![(x, bar_y), (x, bar_y + 8)],
                RGBColor(r, g, b),
            ));
        }
        let font = |anchor: Pos| (FAMILY, 11).into_font().color(&BLACK).pos(anchor);
        let top = img.height() as i32 + 2;
        let _ = root.draw(&Text::new(
            lo.to_string(),
            (x0, top),
            font(Pos::new(HPos::Left, VPos::Top)),
        ));
        let _ = root.draw(&Text::new(
            hi.to_string(),
            (x1, top),
            font(Pos::new(HPos::Right, VPos::Top)),
        ));
        let _ = root.draw(&Text::new(
            caption.to_string(),
            (w as i32 / 2, top),
            font(Pos::new(HPos::Center, VPos::Top)),
        ));
        if !extra.is_empty() {
            let _ = root.draw(&Text::new(
                extra.to_string(),
                (w as i32 / 2, bar_y + 9),
                font(Pos::new(HPos::Center, VPos::Top)),
            ));
        }
        let _ = root.present();
    }
    let mut out = RgbImage::from_raw(w, h, buf).unwrap_or_else(|| RgbImage::new(w, h));
    image::imageops::replace(&mut out, img, 0, 0);
    out
}

/// Without the feature `plots`: the image as it is.
#[cfg(not(feature = "plots"))]
pub fn with_legend(img: &RgbImage, _: &str, _: &str, _: &str, _: &str) -> RgbImage {
    img.clone()
}

/// The heat map of an AOV with its legend: depth (near bright, far dark; misses black) and
/// steps (0 dark to the most bright) on the ramp with their range; normal, material and outcome
/// have their own colours and a legend line naming them.
pub fn aov_heat_map(frame: &Frame, aov: Aov) -> RgbImage {
    let img: RgbImage = aov_image(frame, aov);
    let n = frame.len();
    match aov {
        Aov::Depth => {
            let (lo, hi) = (0..n)
                .filter(|&i| frame.is_hit(i))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), i| {
                    (lo.min(frame.depth[i]), hi.max(frame.depth[i]))
                });
            if lo > hi {
                return with_legend(&img, "depth: no pixel hit", "", "", "");
            }
            with_legend(
                &img,
                "depth (distance along the ray)",
                &format!("far {hi:.4}"),
                &format!("near {lo:.4}"),
                "black: missed",
            )
        }
        Aov::Normal => with_legend(&img, "normal: rgb = (n + 1) / 2", "", "", "black: missed"),
        Aov::Steps => {
            let hi = frame.steps.iter().copied().max().unwrap_or(0);
            with_legend(&img, "marching steps", "0", &hi.to_string(), "")
        }
        Aov::Material => with_legend(
            &img,
            "material (one colour per id)",
            "",
            "",
            "black: missed",
        ),
        Aov::Outcome => with_legend(
            &img,
            "outcome",
            "",
            "",
            "grey hit, dark blue missed, red out of steps, magenta not computed",
        ),
    }
}

/// The legend's colours, for tests: the ramp's first and last pixels of the bar.
pub fn ramp_ends(img: &RgbImage, height: u32) -> Option<(Rgb<u8>, Rgb<u8>)> {
    let y = height + 20;
    (y < img.height()).then(|| (*img.get_pixel(4, y), *img.get_pixel(img.width() - 5, y)))
}

#[cfg(all(test, feature = "plots"))]
mod tests {
    use super::*;
    use crate::frame::output::heat;

    #[test]
    fn the_strip_holds_the_ramp_and_the_range_labels() {
        let img = RgbImage::from_pixel(64, 48, Rgb([10, 10, 10]));
        let out = with_legend(&img, "depth", "far 9.5", "near 1.0", "black: missed");
        assert_eq!(out.width(), 160, "at least 160 px wide for the labels");
        assert_eq!(out.height(), 48 + STRIP);
        assert_eq!(
            *out.get_pixel(10, 10),
            Rgb([10, 10, 10]),
            "the image is kept"
        );
        let (lo, hi) = ramp_ends(&out, 48).unwrap();
        assert_eq!(lo.0, heat(0.0), "the ramp starts at the dark end");
        assert_eq!(hi.0, heat(1.0), "and ends at the bright end");
        // Labels: dark text pixels in the strip left of the bar, above it.
        let dark = (0..40).any(|x| (48..60).any(|y| out.get_pixel(x, y).0[0] < 100));
        assert!(dark, "no label text at the strip's left");
    }
}
