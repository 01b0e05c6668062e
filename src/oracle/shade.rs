//! The oracle's shading: the scene model's lighting, written from its documentation and
//! evaluated on the oracle's field in f64. Kept apart from the geometry so that a comparison can
//! tell a wrong surface from a wrong colour.
//!
//! - albedo: the material colour, or with a checker the second colour in the odd cells
//!   (`floor(x/cell)` summed over the checker's axes);
//! - `ambient · albedo`, plus for each light facing the surface (`n·l > 0`)
//!   `radiance · (albedo · n·l + gloss · max(r·v, 0)^power) · shadow` (r the light reflected
//!   about n, v towards the eye; radiance = colour × intensity; lights do not fall off);
//! - everything times the ambient occlusion `clamp(1 − strength · Σᵢ (hᵢ − f(p + n·hᵢ)) / 2^(i−1),
//!   0, 1)`, `hᵢ = i · spacing`, i = 1..samples;
//! - the soft shadow `clamp(min hardness · f(p + l·s) / s, 0, 1)` over the shadow ray from
//!   `s = 10 · ε(t)` (ε the settings' hit epsilon at the hit distance) to the light (point
//!   lights) or to `far` (directional lights): the oracle takes that minimum over dense samples
//!   and is 0 where the shadow ray enters a solid, where a sphere-traced shadow samples it only
//!   at its step points;
//! - misses: the background, `mix(bottom, top, ½ + ½·dir.y)` for a gradient.
//!
//! Colours are linear; [`tone_map`] is the output's `1 − exp(−exposure · c)`.

use glam::DVec3;

use super::field::{Field, is_inside};
use super::trace::Spacing;
use crate::scene::{Background, CheckerAxes, Light, Scene};

/// The tone map of the output images: `1 − exp(−exposure · c)` per channel.
pub fn tone_map(c: DVec3, exposure: f64) -> DVec3 {
    DVec3::ONE - (-c * exposure).exp()
}

/// The background radiance of a ray direction.
pub fn background(scene: &Scene, dir: DVec3) -> DVec3 {
    match &scene.background {
        Background::Color(c) => *c,
        Background::Gradient { top, bottom } => {
            let h = 0.5 + 0.5 * dir.y;
            *bottom * (1.0 - h) + *top * h
        }
    }
}

/// The albedo of material `mat` at world point p.
pub fn albedo(field: &Field, mat: u32, p: DVec3) -> DVec3 {
    let m = field.material(mat);
    let Some(c) = &m.checker else {
        return m.color;
    };
    let f = (p / c.cell).floor();
    let sum = match c.axes {
        CheckerAxes::XZ => f.x + f.z,
        CheckerAxes::XY => f.x + f.y,
        CheckerAxes::YZ => f.y + f.z,
        CheckerAxes::XYZ => f.x + f.y + f.z,
    };
    if sum.rem_euclid(2.0) == 1.0 {
        c.color
    } else {
        m.color
    }
}

/// The ambient occlusion factor at p with unit normal n.
pub fn ambient_occlusion(scene: &Scene, field: &Field, p: DVec3, n: DVec3) -> f64 {
    let Some(ao) = &scene.settings.ao else {
        return 1.0;
    };
    let mut occ = 0.0;
    for i in 1..=ao.samples {
        let h = ao.spacing * f64::from(i);
        occ += (h - field.d(p + n * h)) / 2f64.powi(i as i32 - 1);
    }
    (1.0 - ao.strength * occ).clamp(0.0, 1.0)
}

/// The soft shadow factor from p towards unit direction l, from `start` to `end`.
pub fn soft_shadow(
    scene: &Scene,
    field: &Field,
    spacing: &Spacing,
    p: DVec3,
    l: DVec3,
    start: f64,
    end: f64,
) -> f64 {
    let Some(sh) = &scene.settings.shadows else {
        return 1.0;
    };
    let mut res: f64 = 1.0;
    let mut s = start;
    while s <= end {
        let d = field.d(p + l * s);
        if is_inside(d) {
            return 0.0;
        }
        res = res.min(sh.hardness * d / s);
        s += spacing.at(s);
    }
    res.clamp(0.0, 1.0)
}

/// The settings' hit epsilon at distance t (no precision guard): `max(floor, rel · t)`.
pub fn settings_epsilon(scene: &Scene, t: f64) -> f64 {
    let s = &scene.settings;
    s.hit_epsilon_floor.max(s.hit_epsilon * t)
}

/// The linear colour of a surface point p (unit normal n, material mat) seen along unit ray
/// direction rd at distance t.
#[allow(clippy::too_many_arguments)]
pub fn surface(
    scene: &Scene,
    field: &Field,
    spacing: &Spacing,
    p: DVec3,
    n: DVec3,
    rd: DVec3,
    mat: u32,
    t: f64,
) -> DVec3 {
    let m = field.material(mat);
    let a = albedo(field, mat, p);
    let mut col = scene.ambient * a;
    let start = 10.0 * settings_epsilon(scene, t);
    for light in &scene.lights {
        let (l, end, radiance) = match light {
            Light::Point {
                position,
                color,
                intensity,
            } => {
                let to = *position - p;
                (to.normalize(), to.length(), *color * *intensity)
            }
            Light::Directional {
                direction,
                color,
                intensity,
            } => (
                -direction.normalize(),
                scene.settings.far,
                *color * *intensity,
            ),
        };
        let ndl = n.dot(l);
        if ndl > 0.0 {
            let shadow = soft_shadow(scene, field, spacing, p, l, start, end);
            let r = n * (2.0 * ndl) - l;
            let spec = r.dot(-rd).max(0.0).powf(m.specular_power) * m.gloss;
            col += radiance * (a * ndl + DVec3::splat(spec)) * shadow;
        }
    }
    col * ambient_occlusion(scene, field, p, n)
}
