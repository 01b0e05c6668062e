//! Frame comparison metrics, shared by the tests and the `compare` command.
//!
//! Sphere tracing is discontinuous at silhouettes (one ulp can turn a hit into a miss), so pixels
//! are classified first: a *flip* is a pixel whose hit/miss state or material differs between the
//! frames; every other pixel is *interior* (both hit the same material, or both missed) and its
//! colour difference is measured against a tolerance. Flips are further checked for being next
//! to an edge (a pixel whose 8-neighbourhood, in either frame, holds another hit/material state).

use image::{ImageBuffer, Rgb};
use serde::Serialize;

use crate::frame::{Frame, Outcome};

/// Errors of the diff layer.
#[derive(Debug, thiserror::Error)]
pub enum DiffError {
    /// The frames have different sizes.
    #[error("frame sizes differ: {0}x{1} against {2}x{3}")]
    SizeMismatch(u32, u32, u32, u32),
    /// A frame has no surface channels ([`Frame::has_surface`]): the diff compares depths,
    /// normals and materials too.
    #[error(
        "frame {0} has no depth, normal or material (it was rendered for colour only): a diff \
         compares every channel"
    )]
    NoSurface(char),
}

/// Result of the diff layer.
pub type Result<T, E = DiffError> = std::result::Result<T, E>;

/// The worst pixel of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorstPixel {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// Linear RGBA in frame A.
    pub a: [f32; 4],
    /// Linear RGBA in frame B.
    pub b: [f32; 4],
    /// Largest absolute channel difference.
    pub abs: f32,
}

/// A rectangle of pixels: the bounding box of where two frames differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Region {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Region {
    /// Grows the region (or starts one) to hold pixel (x, y).
    fn include(r: Option<Region>, x: u32, y: u32) -> Region {
        match r {
            None => Region {
                x,
                y,
                width: 1,
                height: 1,
            },
            Some(r) => {
                let (x0, y0) = (r.x.min(x), r.y.min(y));
                let (x1, y1) = ((r.x + r.width).max(x + 1), (r.y + r.height).max(y + 1));
                Region {
                    x: x0,
                    y: y0,
                    width: x1 - x0,
                    height: y1 - y0,
                }
            }
        }
    }
}

/// Metrics of the comparison of two frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiffStats {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// The interior tolerance used (max abs per linear RGB channel).
    pub tolerance: f32,
    /// Largest absolute linear RGB difference over all pixels.
    pub max_abs: f32,
    /// Largest absolute linear RGB difference over interior pixels.
    pub max_abs_interior: f32,
    /// Root mean square linear RGB difference over all pixels and channels.
    pub rmse: f64,
    /// PSNR in dB with peak 1.0 (infinite for identical frames).
    pub psnr: f64,
    /// Pixels whose RGBA values are bit-identical.
    pub identical: usize,
    /// Interior pixels within the tolerance (identical ones included).
    pub agree: usize,
    /// Interior pixels beyond the tolerance.
    pub interior_differ: usize,
    /// Pixels whose hit/miss state or material differs.
    pub flips: usize,
    /// Flips with no edge in their 8-neighbourhood in either frame.
    pub flips_off_edge: usize,
    /// The pixel with the largest difference.
    pub worst: Option<WorstPixel>,
    /// Largest depth difference in f32 ulps over pixels where both hit the same material.
    pub max_depth_ulps: u64,
    /// Mean depth difference in ulps over those pixels.
    pub mean_depth_ulps: f64,
    /// Largest absolute difference of a normal component ([`Frame::normal`]) over pixels where
    /// both hit the same material; informative, in no verdict of its own (a frame file of
    /// format 2, without normals, reads its normals as zeros).
    pub max_normal_diff: f32,
    /// Largest step-count difference.
    pub max_step_diff: u32,
    /// Mean absolute step-count difference.
    pub mean_step_diff: f64,
    /// Pixels with different step counts.
    pub step_differ: usize,
    /// Bounding box of the pixels that differ beyond the tolerance or flip (`None` when there
    /// are none).
    pub region: Option<Region>,
}

impl DiffStats {
    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
    /// A share of the pixels in percent.
    pub fn percent(&self, n: usize) -> f64 {
        100.0 * n as f64 / self.pixels().max(1) as f64
    }
    /// A one-paragraph summary for failure messages.
    pub fn summary(&self) -> String {
        let worst = self
            .worst
            .map(|w| {
                format!(
                    "worst pixel ({}, {}): {:?} vs {:?} (|Δ| {:.3e})",
                    w.x, w.y, w.a, w.b, w.abs
                )
            })
            .unwrap_or_else(|| "no differing pixel".into());
        format!(
            "{}x{}: max|Δ| {:.3e} (interior {:.3e}, tolerance {:.1e}), RMSE {:.3e}, PSNR {:.1} dB; \
             {} agree, {} interior beyond tolerance, {} flips ({} off an edge); depth ≤ {} ulps; \
             normals ≤ {:.1e}; steps differ at {} pixels (max {}); {worst}",
            self.width,
            self.height,
            self.max_abs,
            self.max_abs_interior,
            self.tolerance,
            self.rmse,
            self.psnr,
            self.agree,
            self.interior_differ,
            self.flips,
            self.flips_off_edge,
            self.max_depth_ulps,
            self.max_normal_diff,
            self.step_differ,
            self.max_step_diff,
        )
    }
}

/// The class of a pixel for flip detection: missed, or hit with a material.
fn class(f: &Frame, i: usize) -> Option<u32> {
    if f.outcome[i] == Outcome::Hit {
        Some(f.material[i])
    } else {
        None
    }
}

/// True when pixel (x, y) has a neighbour of another class in frame f.
fn at_edge(f: &Frame, x: u32, y: u32) -> bool {
    let c = class(f, f.index(x, y));
    for dy in -1i64..=1 {
        for dx in -1i64..=1 {
            let nx = i64::from(x) + dx;
            let ny = i64::from(y) + dy;
            if nx < 0 || ny < 0 || nx >= i64::from(f.width) || ny >= i64::from(f.height) {
                continue;
            }
            if class(f, f.index(nx as u32, ny as u32)) != c {
                return true;
            }
        }
    }
    false
}

/// Distance between two f32 values in units in the last place (0 for equal values).
pub fn ulps(a: f32, b: f32) -> u64 {
    fn key(v: f32) -> i64 {
        let i = i64::from(v.to_bits() as i32);
        if i < 0 { i64::from(i32::MIN) - i } else { i }
    }
    if a.is_nan() || b.is_nan() {
        return u64::MAX;
    }
    key(a).abs_diff(key(b))
}

/// The largest absolute difference of pixel i's normal components (infinite for NaN).
fn normal_diff(a: &Frame, b: &Frame, i: usize) -> f32 {
    (0..3)
        .map(|k| (a.normal[i][k] - b.normal[i][k]).abs())
        .map(|d| if d.is_nan() { f32::INFINITY } else { d })
        .fold(0.0, f32::max)
}

/// Refuses a frame without its surface channels.
fn both_have_surfaces(a: &Frame, b: &Frame) -> Result<()> {
    match [('a', a), ('b', b)]
        .into_iter()
        .find_map(|(c, f)| (!f.has_surface()).then_some(c))
    {
        Some(which) => Err(DiffError::NoSurface(which)),
        None => Ok(()),
    }
}

/// Compares two frames with an interior tolerance (max abs per linear RGB channel).
pub fn diff(a: &Frame, b: &Frame, tolerance: f32) -> Result<DiffStats> {
    if a.width != b.width || a.height != b.height {
        return Err(DiffError::SizeMismatch(
            a.width, a.height, b.width, b.height,
        ));
    }
    both_have_surfaces(a, b)?;
    let mut s = DiffStats {
        width: a.width,
        height: a.height,
        tolerance,
        max_abs: 0.0,
        max_abs_interior: 0.0,
        rmse: 0.0,
        psnr: f64::INFINITY,
        identical: 0,
        agree: 0,
        interior_differ: 0,
        flips: 0,
        flips_off_edge: 0,
        worst: None,
        max_depth_ulps: 0,
        mean_depth_ulps: 0.0,
        max_normal_diff: 0.0,
        max_step_diff: 0,
        mean_step_diff: 0.0,
        step_differ: 0,
        region: None,
    };
    let mut sq = 0.0f64;
    let mut depth_sum = 0.0f64;
    let mut depth_n = 0usize;
    let mut step_sum = 0.0f64;
    for y in 0..a.height {
        for x in 0..a.width {
            let i = a.index(x, y);
            let (ca, cb) = (a.color[i], b.color[i]);
            let mut m = 0.0f32;
            for k in 0..3 {
                let d = (ca[k] - cb[k]).abs();
                let d = if d.is_nan() { f32::INFINITY } else { d };
                m = m.max(d);
                sq += f64::from(d) * f64::from(d);
            }
            if ca.map(f32::to_bits) == cb.map(f32::to_bits) {
                s.identical += 1;
            }
            if m > s.max_abs || (s.worst.is_none() && m > 0.0) {
                s.max_abs = m;
                s.worst = Some(WorstPixel {
                    x,
                    y,
                    a: ca,
                    b: cb,
                    abs: m,
                });
            }
            let (ka, kb) = (class(a, i), class(b, i));
            if ka == kb {
                s.max_abs_interior = s.max_abs_interior.max(m);
                if m <= tolerance {
                    s.agree += 1;
                } else {
                    s.interior_differ += 1;
                    s.region = Some(Region::include(s.region, x, y));
                }
                if ka.is_some() {
                    let u = ulps(a.depth[i], b.depth[i]);
                    s.max_depth_ulps = s.max_depth_ulps.max(u);
                    depth_sum += u.min(1 << 40) as f64;
                    depth_n += 1;
                    s.max_normal_diff = s.max_normal_diff.max(normal_diff(a, b, i));
                }
            } else {
                s.flips += 1;
                s.region = Some(Region::include(s.region, x, y));
                if !at_edge(a, x, y) && !at_edge(b, x, y) {
                    s.flips_off_edge += 1;
                }
            }
            let sd = a.steps[i].abs_diff(b.steps[i]);
            if sd > 0 {
                s.step_differ += 1;
            }
            s.max_step_diff = s.max_step_diff.max(sd);
            step_sum += f64::from(sd);
        }
    }
    let n = a.len().max(1) as f64;
    s.rmse = (sq / (3.0 * n)).sqrt();
    s.psnr = if s.rmse > 0.0 {
        -20.0 * s.rmse.log10()
    } else {
        f64::INFINITY
    };
    s.mean_depth_ulps = if depth_n > 0 {
        depth_sum / depth_n as f64
    } else {
        0.0
    };
    s.mean_step_diff = step_sum / n;
    Ok(s)
}

/// A heat map of the per-pixel difference: black = equal, the heat ramp up to `scale`
/// (differences at or above `scale` are brightest); flips are drawn in pure magenta.
pub fn difference_image(a: &Frame, b: &Frame, scale: f32) -> Result<ImageBuffer<Rgb<u8>, Vec<u8>>> {
    if a.width != b.width || a.height != b.height {
        return Err(DiffError::SizeMismatch(
            a.width, a.height, b.width, b.height,
        ));
    }
    both_have_surfaces(a, b)?;
    Ok(ImageBuffer::from_fn(a.width, a.height, |x, y| {
        let i = a.index(x, y);
        if class(a, i) != class(b, i) {
            return Rgb([255, 0, 255]);
        }
        let m = (0..3)
            .map(|k| (a.color[i][k] - b.color[i][k]).abs())
            .fold(0.0f32, f32::max);
        if m == 0.0 {
            Rgb([0, 0, 0])
        } else {
            Rgb(crate::frame::output::heat((m / scale.max(1e-30)).sqrt()))
        }
    }))
}
