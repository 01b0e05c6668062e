//! First surfaces from the sign of the field: the oracle samples the field along a ray at a
//! spacing that grows with the distance ([`Spacing`]), and where a sample outside (> 0) is
//! followed by one inside (≤ 0) it bisects that interval down to rounding. A distance that is
//! wrong in magnitude cannot move the result: only signs are compared.
//!
//! What it can miss: an excursion of the ray into a solid shorter than the spacing (a feature
//! thinner than the spacing crossed head-on, or a corner clipped by less). The spacing is stated
//! per scene; the generated test scenes keep every feature several spacings thick
//! (`docs/correctness.md`), and `tests/oracle.rs` checks that halving the spacing changes no
//! pixel of them.

use glam::DVec3;

use super::field::{Field, Sample, is_inside};
use crate::scene::Scene;

/// The sample spacing along a ray at distance t: `max(near, rel · t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spacing {
    /// The spacing near the eye (world units).
    pub near: f64,
    /// The spacing per unit of distance further out.
    pub rel: f64,
}

/// Spacing near the eye as a share of the distance from the eye to the camera's target.
pub const NEAR_SHARE: f64 = 1e-3;

/// Spacing per unit of distance travelled.
pub const REL_SPACING: f64 = 2e-3;

impl Spacing {
    /// The default spacing of a scene: `near` = [`NEAR_SHARE`] × |target − eye| (the scene's
    /// scale as framed by its camera), `rel` = [`REL_SPACING`].
    pub fn for_scene(scene: &Scene) -> Spacing {
        let framing = (scene.camera.target - scene.camera.eye).length();
        Spacing {
            near: NEAR_SHARE * framing,
            rel: REL_SPACING,
        }
    }

    /// The spacing at distance t.
    pub fn at(&self, t: f64) -> f64 {
        self.near.max(self.rel * t)
    }

    /// The same spacing scaled by `f` (for convergence checks).
    pub fn scaled(&self, f: f64) -> Spacing {
        Spacing {
            near: self.near * f,
            rel: self.rel * f,
        }
    }
}

/// Where a ray first enters a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Distance along the ray of the surface (midpoint of the final bracket).
    pub t: f64,
    /// Width of the final bracket (the uncertainty of `t`).
    pub bracket: f64,
    /// The sample just outside the surface (its material is the surface's, as the renderers
    /// report the material of their last sample, which lies outside).
    pub outside: Sample,
    /// Samples taken (sampling and bisection).
    pub samples: u32,
}

/// Bisection steps at most (the bracket is also stopped at a few ulps of t).
const BISECTIONS: u32 = 80;

/// The first point of `ro + t·rd`, `t ∈ [t0, t1]`, where the field is ≤ 0; `None` when every
/// sample is > 0. A ray starting inside (field ≤ 0 at t0) crosses at t0.
pub fn first_crossing(
    field: &Field,
    ro: DVec3,
    rd: DVec3,
    t0: f64,
    t1: f64,
    spacing: &Spacing,
) -> Option<Crossing> {
    let at = |t: f64| field.eval(ro + rd * t);
    let mut lo = t0;
    let mut lo_s = at(t0);
    let mut samples = 1;
    if is_inside(lo_s.d) {
        return Some(Crossing {
            t: t0,
            bracket: 0.0,
            outside: lo_s,
            samples,
        });
    }
    while lo < t1 {
        let hi = (lo + spacing.at(lo)).min(t1);
        let hi_s = at(hi);
        samples += 1;
        if is_inside(hi_s.d) {
            return Some(bisect(&at, lo, lo_s, hi, samples));
        }
        lo = hi;
        lo_s = hi_s;
    }
    None
}

fn bisect(at: &impl Fn(f64) -> Sample, lo: f64, lo_s: Sample, hi: f64, samples: u32) -> Crossing {
    let (mut lo, mut lo_s, mut hi, mut samples) = (lo, lo_s, hi, samples);
    for _ in 0..BISECTIONS {
        if hi - lo <= 4.0 * f64::EPSILON * hi.abs().max(f64::MIN_POSITIVE) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        let s = at(mid);
        samples += 1;
        if s.d > 0.0 {
            lo = mid;
            lo_s = s;
        } else {
            hi = mid;
        }
    }
    Crossing {
        t: 0.5 * (lo + hi),
        bracket: hi - lo,
        outside: lo_s,
        samples,
    }
}

/// The field's gradient at p by central differences of step `e`.
pub fn gradient(field: &Field, p: DVec3, e: f64) -> DVec3 {
    let d = |o: DVec3| field.d(p + o) - field.d(p - o);
    DVec3::new(
        d(DVec3::new(e, 0.0, 0.0)),
        d(DVec3::new(0.0, e, 0.0)),
        d(DVec3::new(0.0, 0.0, e)),
    ) / (2.0 * e)
}

/// The directions of a [`surface_within`] probe: the 26 of the 3×3×3 cube about a point.
fn probe_directions() -> impl Iterator<Item = DVec3> {
    (0..27)
        .filter(|&i| i != 13)
        .map(|i| {
            DVec3::new(
                (i % 3) as f64 - 1.0,
                ((i / 3) % 3) as f64 - 1.0,
                (i / 9) as f64 - 1.0,
            )
        })
        .map(DVec3::normalize)
}

/// True when a solid reaches within `r` of `p`, judged by signs: `p` itself or one of the points
/// at `r/4`, `r/2`, `3r/4` and `r` along 26 directions lies inside (field ≤ 0). A surface closer
/// than `r · cos 35°` to `p` across a face wider than the probe's gaps is always found.
pub fn surface_within(field: &Field, p: DVec3, r: f64) -> bool {
    if is_inside(field.d(p)) {
        return true;
    }
    probe_directions().any(|u| {
        [0.25, 0.5, 0.75, 1.0]
            .iter()
            .any(|f| is_inside(field.d(p + u * (r * f))))
    })
}

/// The materials the field reports within `r` of `p` (at the probe points of
/// [`surface_within`]), for telling a material boundary from a wrong material.
pub fn materials_within(field: &Field, p: DVec3, r: f64) -> Vec<u32> {
    let mut out = vec![field.eval(p).mat];
    for u in probe_directions() {
        for f in [0.5, 1.0] {
            let m = field.eval(p + u * (r * f)).mat;
            if !out.contains(&m) {
                out.push(m);
            }
        }
    }
    out
}
