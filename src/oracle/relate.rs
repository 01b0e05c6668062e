//! Two frames that a metamorphic relation says must show the same picture, compared: exactly
//! ([`identical`]) or in geometry within a tolerance ([`geometry`]).
//!
//! **Geometry.** Two sphere tracers of the same surfaces stop within their hit epsilons before
//! them, so their depths differ by up to about `L · ε(t)` divided by the cosine of incidence,
//! and at silhouettes a ray may hit in one and pass in the other. A pixel is
//! - a *flip* when one frame hits and the other does not; a flip must lie on an *edge* (a pixel
//!   whose 8-neighbourhood holds a pixel of the other hit state in either frame), and the flips
//!   must be at most a share of the edge pixels;
//! - a *depth difference* when both hit and `t_b` lies outside the depths of frame a's 3 × 3
//!   neighbourhood (its hitting pixels) widened by `A · (L_a·ε_a(t) + L_b·ε_b(t)) / max(|s|, Σ)`,
//!   ε the settings' epsilon plus rounding ([`Oracle::stop_epsilon`]), s the field's slope along
//!   the ray at the oracle's surface (1 where the oracle sees none) and Σ its floor
//!   ([`super::check::SLOPE_FLOOR`]): at an occlusion edge or on a grazing surface a stop a little
//!   earlier or later moves a pixel's depth to its neighbour's, a stop distance ε along the normal
//!   is ε/|s| along the ray;
//! - pixels the oracle excuses in either frame ([`super::check::OracleReport::excused`]: a near
//!   miss, a material edge or a ray out of steps, each judged legitimate against the scene's
//!   surfaces) are not compared: there the two renders may differ by what the oracle allows
//!   each, which is more than a neighbourhood shows (a render with a larger Lipschitz bound stops
//!   a grazing ray on a bump the other passes).

use super::Oracle;
use crate::frame::{Frame, Outcome};

/// Where two frames differ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDiff {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// What differs.
    pub what: &'static str,
    /// Value in frame a (depth, or the first differing colour channel).
    pub a: f64,
    /// Value in frame b.
    pub b: f64,
    /// The tolerance it exceeds.
    pub tolerance: f64,
}

/// The comparison of two frames under a relation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RelationReport {
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels where one frame hits and the other does not.
    pub flips: usize,
    /// Flips not on an edge.
    pub flips_off_edge: usize,
    /// Edge pixels (see the module documentation).
    pub edge_pixels: usize,
    /// Largest |depth difference| where both hit.
    pub max_depth_diff: f64,
    /// The flips allowed on edges.
    pub flips_allowed: usize,
    /// Pixels not compared (excused by the oracle in either frame).
    pub excused: usize,
    /// Every difference beyond the relation's tolerance (flips off edges included).
    pub diffs: Vec<FrameDiff>,
}

impl RelationReport {
    /// True when the frames agree within the relation's tolerance.
    pub fn passes(&self) -> bool {
        self.diffs.is_empty() && self.flips <= self.flips_allowed
    }
}

impl std::fmt::Display for RelationReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} pixels ({} excused): {} flips ({} allowed, {} off an edge, {} edge pixels), \
             largest depth difference {:.3e}, {} differences beyond tolerance",
            self.pixels,
            self.excused,
            self.flips,
            self.flips_allowed,
            self.flips_off_edge,
            self.edge_pixels,
            self.max_depth_diff,
            self.diffs.len()
        )?;
        for d in self.diffs.iter().take(12) {
            writeln!(
                f,
                "  pixel ({}, {}): {} {:.7e} against {:.7e} (tolerance {:.3e})",
                d.x, d.y, d.what, d.a, d.b, d.tolerance
            )?;
        }
        Ok(())
    }
}

fn hit(f: &Frame, i: usize) -> bool {
    f.outcome[i] == Outcome::Hit
}

/// Frames that must be the same picture bit for bit: the same hit state, material and colour
/// (all four channels) at every pixel, and the same depth where they hit (a miss's depth and
/// step count are free: a ray proven to miss may end early).
pub fn identical(a: &Frame, b: &Frame) -> RelationReport {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut r = RelationReport {
        pixels: a.len(),
        ..RelationReport::default()
    };
    for y in 0..a.height {
        for x in 0..a.width {
            let i = a.index(x, y);
            let mut push = |what, va: f64, vb: f64| {
                r.diffs.push(FrameDiff {
                    x,
                    y,
                    what,
                    a: va,
                    b: vb,
                    tolerance: 0.0,
                })
            };
            if hit(a, i) != hit(b, i) {
                r.flips += 1;
                r.flips_off_edge += 1;
                push(
                    "hit",
                    f64::from(u8::from(hit(a, i))),
                    f64::from(u8::from(hit(b, i))),
                );
                continue;
            }
            if let Some(c) = (0..4).find(|&c| a.color[i][c].to_bits() != b.color[i][c].to_bits()) {
                push("colour", f64::from(a.color[i][c]), f64::from(b.color[i][c]));
            } else if hit(a, i) && a.material[i] != b.material[i] {
                push(
                    "material",
                    f64::from(a.material[i]),
                    f64::from(b.material[i]),
                );
            } else if hit(a, i) && a.depth[i].to_bits() != b.depth[i].to_bits() {
                push("depth", f64::from(a.depth[i]), f64::from(b.depth[i]));
            }
            if hit(a, i) {
                let dd = f64::from((a.depth[i] - b.depth[i]).abs());
                r.max_depth_diff = r.max_depth_diff.max(dd);
            }
        }
    }
    r
}

/// What a geometry relation allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometryTolerance {
    /// L of frame a's renderer (its step divisor).
    pub lipschitz_a: f64,
    /// L of frame b's renderer.
    pub lipschitz_b: f64,
    /// Machine epsilon of frame a's precision.
    pub eps_a: f64,
    /// Machine epsilon of frame b's precision.
    pub eps_b: f64,
    /// A: multiple of the stop distances allowed.
    pub stop_multiple: f64,
    /// Flips allowed as a share of the edge pixels (at least 2 are always allowed).
    pub flip_share: f64,
}

impl GeometryTolerance {
    /// The default tolerance between renderers with step divisors `la`, `lb` and machine
    /// epsilons `ea`, `eb`: A = 4, flips on at most 15 % of the edge pixels.
    pub fn new(la: f64, lb: f64, ea: f64, eb: f64) -> GeometryTolerance {
        GeometryTolerance {
            lipschitz_a: la,
            lipschitz_b: lb,
            eps_a: ea,
            eps_b: eb,
            stop_multiple: 4.0,
            flip_share: 0.15,
        }
    }
}

/// Frames of the same geometry (of the oracle's scene, or of scenes that must look alike; the
/// oracle's scene gives the epsilons, [`Oracle::stop_epsilon`]), compared as the module
/// documentation says; `image` is the oracle's image of the geometry, `excused` (per pixel,
/// from the oracle's checks of both frames) marks the pixels not compared.
pub fn geometry(
    oracle: &Oracle,
    image: &super::OracleImage,
    a: &Frame,
    b: &Frame,
    tol: &GeometryTolerance,
    excused: &[bool],
) -> RelationReport {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let rays = oracle.rays(a.width, a.height);
    let eye = oracle.scene().camera.eye;
    let (w, h) = (a.width as i64, a.height as i64);
    let mut r = RelationReport {
        pixels: a.len(),
        ..RelationReport::default()
    };
    let at = |x: i64, y: i64| (y * w + x) as usize;
    for y in 0..h {
        for x in 0..w {
            let i = at(x, y);
            let mut edge = false;
            let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
            for (dx, dy) in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))) {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w || ny >= h {
                    continue;
                }
                let j = at(nx, ny);
                edge |= hit(a, j) != hit(a, i) || hit(b, j) != hit(b, i);
                if hit(a, j) {
                    near = near.min(f64::from(a.depth[j]));
                    far = far.max(f64::from(a.depth[j]));
                }
            }
            r.edge_pixels += usize::from(edge);
            let (ux, uy) = (x as u32, y as u32);
            if excused.get(i).copied().unwrap_or(false) {
                r.excused += 1;
                continue;
            }
            if hit(a, i) != hit(b, i) {
                r.flips += 1;
                if !edge {
                    r.flips_off_edge += 1;
                    r.diffs.push(FrameDiff {
                        x: ux,
                        y: uy,
                        what: "hit off an edge",
                        a: f64::from(u8::from(hit(a, i))),
                        b: f64::from(u8::from(hit(b, i))),
                        tolerance: 0.0,
                    });
                }
                continue;
            }
            if !hit(a, i) {
                continue;
            }
            let (ta, tb) = (f64::from(a.depth[i]), f64::from(b.depth[i]));
            let dir = rays.dir(ux, uy);
            let stop = tol.lipschitz_a * oracle.stop_epsilon(ta, eye + dir * ta, tol.eps_a)
                + tol.lipschitz_b * oracle.stop_epsilon(tb, eye + dir * tb, tol.eps_b);
            let slope = image
                .at(ux, uy)
                .hit
                .map_or(1.0, |h| (-h.slope).max(super::check::SLOPE_FLOOR));
            let allowed = tol.stop_multiple * stop / slope;
            let dd = (ta - tb).abs();
            r.max_depth_diff = r.max_depth_diff.max(dd);
            let outside = (near - tb).max(tb - far);
            if outside.is_nan() || outside > allowed {
                r.diffs.push(FrameDiff {
                    x: ux,
                    y: uy,
                    what: "depth (beyond its neighbourhood's)",
                    a: ta,
                    b: tb,
                    tolerance: allowed,
                });
            }
        }
    }
    r.flips_allowed = ((r.edge_pixels as f64 * tol.flip_share) as usize).max(2);
    r
}
