//! Numerical facts of a scene that the marcher and `sdfmarch info` need: the magnitude of the
//! coordinates it computes with, the hit epsilons actually used in a precision (the settings
//! raised to what that precision can resolve), estimates of the steps a ray needs, and the
//! [`warnings`] for stiff (high Lipschitz bound) and extreme-scale scenes.
//!
//! ## The precision guard of the hit epsilon
//!
//! The hit test is `d < max(floor, rel · t)`. A float of magnitude S carries an error of about
//! `ε·S` (ε the machine epsilon: 2⁻²³ in f32, 2⁻⁵² in f64), and the sample point
//! `eye + dir · t` is computed from numbers as large as `|eye|` and `t`, while the distance
//! function works with the scene's own coordinates. When the epsilon falls below a few ulps of
//! those magnitudes, `t + d` stops moving before `d` gets under the epsilon: the ray stalls and
//! runs out of steps, and the finite differences of the normal cancel to a zero gradient. So each
//! backend uses, in its precision,
//!
//! `rel_eff = max(hit_epsilon, G·ε)` and `floor_eff = max(hit_epsilon_floor, G·ε·S)`,
//!
//! with G = [`PRECISION_GUARD`] and S = [`coordinate_scale`]. For ordinary scenes in either
//! precision both are the settings unchanged; in f32 far from the origin (camera 10⁵ units away,
//! objects of radius 10⁵) they are what keeps the march converging. In f64 the guard is ~10⁹
//! times smaller, which is how f64 removes the far-distance error f32 shows.
//!
//! ## Degenerate normals
//!
//! The normal is a finite-difference gradient; where the true gradient vanishes (the centre of
//! a sphere, a point of symmetry) the differences are pure rounding noise, of about
//! `ε·(S + m)` with m the largest sampled distance, and would give an arbitrary direction that
//! differs between precisions. [`normal_noise`] gives that level; a gradient not above it is
//! degenerate and the normal falls back to the reversed ray direction, in every precision.

use serde::Serialize;

use super::{Analysis, Scene};
use crate::precision::Precision;

/// G: the hit epsilon is kept at least G machine epsilons of the magnitudes involved.
pub const PRECISION_GUARD: f64 = 2.0;

/// The machine epsilon (one ulp at 1) of a precision.
pub fn machine_epsilon(precision: Precision) -> f64 {
    match precision {
        Precision::F32 => f64::from(f32::EPSILON),
        Precision::F64 => f64::EPSILON,
    }
}

/// S: the largest magnitude, in world units, of a coordinate the march of this scene computes
/// with — the largest finite component of the eye and of any node's bounds, each no larger than
/// the points the node is evaluated at can be. A node's bounds are in its parent's space, whose
/// units are the world's divided by the `Scale` factors above the node, so they count times
/// those factors: a large translation, plane offset or scale-up shows in S, a scale-down does not
/// inflate it (inside `Scale(1e-5, …)` coordinates are 10⁵ times the world's, and so are their
/// rounding errors in those units, but not in the world's).
///
/// The points: every ray, shadow ray and probe stays within `|eye| + 2·far + |light|` of the
/// origin (a shadow ray leaves a hit at most `far` out, towards a light), and each node sees them through the transforms above it (a translation adds its
/// length, a scale divides, a rotation or warp keeps the length, a repetition's copy is within
/// twice the point plus nine periods of the origin: the point's own cell and up to eight
/// neighbours either side). So a repetition of 10⁶ copies inside a small intersection counts the
/// copies a ray can reach, not the 2.5·10⁴ units the whole row would span (that raised the f32
/// epsilon above the gaps between the copies, and the oracle found 1056 phantom pixels). A
/// plane's offset counts whatever the points: its distance subtracts it.
pub fn coordinate_scale(scene: &Scene, analysis: &Analysis) -> f64 {
    use super::Node;
    struct Walk<'a> {
        analysis: &'a Analysis,
        index: usize,
        out: f64,
    }
    fn walk(n: &Node, scale: f64, region: f64, w: &mut Walk<'_>) {
        let bounds = w.analysis.nodes[w.index].bounds;
        w.index += 1;
        for c in [bounds.min, bounds.max].iter().flat_map(|v| v.to_array()) {
            if c.is_finite() {
                let reach = if matches!(n, Node::Plane { .. }) {
                    c.abs()
                } else {
                    c.abs().min(region)
                };
                w.out = w.out.max(reach * scale);
            }
        }
        let (inner, region) = match n {
            Node::Scale { factor, .. } => (scale * factor, region / factor),
            Node::Translate { offset, .. } => (scale, region + offset.length()),
            Node::Repeat { period, .. } => (scale, 2.0 * region + 9.0 * period.length()),
            _ => (scale, region),
        };
        for (_, c) in n.children() {
            walk(c, inner, region, w);
        }
    }
    let eye = scene.camera.eye;
    let lights = scene
        .lights
        .iter()
        .map(|l| match l {
            super::Light::Point { position, .. } => position.length(),
            super::Light::Directional { .. } => 0.0,
        })
        .fold(0.0, f64::max);
    let region = eye.length() + 2.0 * scene.settings.far + lights;
    let mut w = Walk {
        analysis,
        index: 0,
        out: eye.abs().max_element(),
    };
    walk(&scene.root, 1.0, region, &mut w);
    w.out
}

/// The hit epsilon a backend uses in a precision: `max(floor, rel · t)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Epsilons {
    /// The relative part, `max(hit_epsilon, G·ε)`.
    pub rel: f64,
    /// The floor, `max(hit_epsilon_floor, G·ε·S)`.
    pub floor: f64,
    /// True when the guard raised either above the scene's settings.
    pub guarded: bool,
}

/// The effective hit epsilons of a scene in a precision (see the [module documentation](self)).
/// The CPU reference and the generated kernel both use these.
pub fn effective_epsilons(scene: &Scene, analysis: &Analysis, precision: Precision) -> Epsilons {
    let g = PRECISION_GUARD * machine_epsilon(precision);
    let s = &scene.settings;
    let rel = s.hit_epsilon.max(g);
    let floor = s
        .hit_epsilon_floor
        .max(g * coordinate_scale(scene, analysis));
    Epsilons {
        rel,
        floor,
        guarded: rel > s.hit_epsilon || floor > s.hit_epsilon_floor,
    }
}

/// The rounding-noise level of the finite-difference gradient in a precision, as
/// `(abs, rel)`: a gradient whose length is not above `abs + rel · m` (m the largest sampled
/// |distance|) is degenerate. `abs = G·ε·S`, `rel = G·ε` (see the [module documentation](self)).
pub fn normal_noise(scene: &Scene, analysis: &Analysis, precision: Precision) -> (f64, f64) {
    let g = PRECISION_GUARD * machine_epsilon(precision);
    (g * coordinate_scale(scene, analysis), g)
}

/// A Lipschitz bound at or above this is reported as high by [`warnings`].
pub const HIGH_LIPSCHITZ: f64 = 2.0;

/// Steps a ray needs to close a gap `gap` head-on down to `eps` when every step is divided by a
/// Lipschitz bound `l`: each step covers `1/l` of what is left, so `ln(gap/eps) / -ln(1 - 1/l)`
/// (about `l · ln(gap/eps)`); 1 for `l ≤ 1` (an exact distance closes the gap in one step).
pub fn steps_to_close(gap: f64, eps: f64, l: f64) -> f64 {
    if l <= 1.0 || gap <= eps {
        return 1.0;
    }
    // ln_1p: at l = 10²⁹, 1 − 1/l is 1 in f64 and the count came out as −∞.
    ((gap / eps).ln() / -(-1.0 / l).ln_1p()).ceil()
}

/// The smallest feature of a subtree: the least radius, half extent, tube radius or shell
/// thickness of its primitives and shells, times the scales above them.
pub fn smallest_feature(n: &super::Node) -> f64 {
    use super::Node;
    fn walk(n: &Node, scale: f64, out: &mut f64) {
        let mut here = |v: f64| *out = out.min(v * scale);
        match n {
            crate::scene::any_primitive!() => {
                if let Some(v) = super::primitive::smallest_feature(n) {
                    here(v);
                }
            }
            Node::Onion { thickness, .. } => here(*thickness),
            _ => {}
        }
        let s = match n {
            Node::Scale { factor, .. } => scale * factor,
            _ => scale,
        };
        for (_, c) in n.children() {
            walk(c, s, out);
        }
    }
    let mut out = f64::INFINITY;
    walk(n, 1.0, &mut out);
    out
}

/// What a [`Warning`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum WarningKind {
    /// The Lipschitz bound is at least [`HIGH_LIPSCHITZ`]: steps are divided by it.
    HighLipschitz,
    /// Lipschitz handling is off although the bound exceeds 1: steps overshoot.
    LipschitzOff,
    /// The estimated steps exceed `max_steps`.
    StepBudget,
    /// Features are not much larger than the absolute epsilons (hit floor, normal offset).
    TinyFeatures,
    /// f32 cannot resolve the scene's epsilons at its coordinates: they are raised in f32.
    CoarseF32,
    /// The camera is far from the scene compared with its size.
    FarCamera,
    /// The far plane is nearer than the scene.
    FarPlane,
}

/// A warning about a stiff or extreme scene, with what it costs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    /// What it is about.
    pub kind: WarningKind,
    /// The estimated steps per ray the condition costs, where it costs steps.
    pub steps: Option<f64>,
    /// One line for people.
    pub message: String,
}

/// Distance from the eye to the scene's finite bounds (axes on which the bounds are infinite
/// do not count), and the scene's size (largest finite edge of the bounds; NaN when none).
fn camera_distance_and_size(scene: &Scene, analysis: &Analysis) -> (f64, f64) {
    let b = analysis.root().bounds;
    let eye = scene.camera.eye;
    let mut d2 = 0.0;
    let mut size = f64::NAN;
    for i in 0..3 {
        let (lo, hi) = (b.min[i], b.max[i]);
        let c = eye[i].clamp(lo, hi);
        if c.is_finite() {
            d2 += (eye[i] - c).powi(2);
        }
        if lo.is_finite() && hi.is_finite() {
            size = if size.is_nan() {
                hi - lo
            } else {
                size.max(hi - lo)
            };
        }
    }
    (d2.sqrt(), size)
}

fn g(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-2) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// The warnings `sdfmarch info` prints: a high Lipschitz bound (and what it costs in steps), a
/// step budget below the estimate, features close to the absolute epsilons, coordinates f32
/// cannot resolve (the guard raising the f32 epsilons), a far camera and a far plane nearer than
/// the scene. Empty for ordinary scenes. (A warp's far field no longer limits steps: beyond its
/// reach it is at least the distance to its box, `cpu::sdf::far_field`.)
pub fn warnings(scene: &Scene, analysis: &Analysis) -> Vec<Warning> {
    let s = &scene.settings;
    let mut out = Vec::new();
    let l = analysis.lipschitz();
    let (dist, size) = camera_distance_and_size(scene, analysis);
    // The gap a ray closes near a surface: from the camera (at least the scene's size away).
    let gap = if size.is_finite() {
        dist.max(size * 0.5)
    } else {
        dist
    }
    .max(s.hit_epsilon_floor);
    let eps_at = |t: f64| s.hit_epsilon_floor.max(s.hit_epsilon * t);
    let eps = eps_at(gap.max(dist));
    let worst = analysis
        .nodes
        .iter()
        .rev()
        .find(|n| n.lipschitz == l && matches!(n.kind, "twist" | "bend" | "displace"))
        .map(|n| n.path.clone())
        .unwrap_or_else(|| "root".into());
    let near = steps_to_close(gap, eps, if s.lipschitz { l } else { 1.0 });
    let estimate = near;
    if l >= HIGH_LIPSCHITZ && s.lipschitz {
        out.push(Warning {
            kind: WarningKind::HighLipschitz,
            steps: Some(near),
            message: format!(
                "Lipschitz bound {l:.2} (from {worst}): every step is divided by {l:.2}, so steps \
                 scale with L: closing the {} units from the camera to the hit epsilon {} takes \
                 about {near:.0} steps (L·ln(gap/ε)) instead of 1 at L = 1",
                g(gap),
                g(eps)
            ),
        });
    }
    if l > 1.0 && !s.lipschitz {
        out.push(Warning {
            kind: WarningKind::LipschitzOff,
            steps: None,
            message: format!(
                "Lipschitz bound {l:.2} but settings.lipschitz is false: steps can be up to \
                 {l:.2}× too long, overshoot into surfaces and leave holes"
            ),
        });
    }
    if estimate > f64::from(s.max_steps) {
        out.push(Warning {
            kind: WarningKind::StepBudget,
            steps: Some(estimate),
            message: format!(
                "max_steps {} is below the ~{estimate:.0} steps estimated above: rays will run \
                 out of steps and show as misses; raise max_steps to at least {:.0}",
                s.max_steps,
                2.0 * estimate
            ),
        });
    }
    scale_warnings(scene, analysis, dist, size, &mut out);
    out
}

/// The warnings of sizes and distances: features near the absolute epsilons, coordinates f32
/// cannot resolve, a far camera, a far plane nearer than the scene (`dist`: from the camera to
/// the scene, `size`: the scene's).
fn scale_warnings(
    scene: &Scene,
    analysis: &Analysis,
    dist: f64,
    size: f64,
    out: &mut Vec<Warning>,
) {
    let s = &scene.settings;
    let feature = smallest_feature(&scene.root);
    let absolute = s.hit_epsilon_floor.max(s.normal_epsilon);
    if feature.is_finite() && feature < 10.0 * absolute {
        out.push(Warning {
            kind: WarningKind::TinyFeatures,
            steps: None,
            message: format!(
                "features as small as {} are within 10× of hit_epsilon_floor {} / normal_epsilon \
                 {}: surfaces grow by up to the floor and normals blur over the offset; scale \
                 both (and ao.spacing, far) with the scene, e.g. to {}",
                g(feature),
                g(s.hit_epsilon_floor),
                g(s.normal_epsilon),
                g(feature * 1e-4)
            ),
        });
    }
    let e32 = effective_epsilons(scene, analysis, Precision::F32);
    if e32.guarded {
        let scale = coordinate_scale(scene, analysis);
        out.push(Warning {
            kind: WarningKind::CoarseF32,
            steps: Some(f64::from(s.max_steps)),
            message: format!(
                "f32 resolves only ~{} at coordinates up to {} (and ~{} of the distance \
                 travelled): below that a ray stalls and spends all {} steps, so in f32 the hit \
                 epsilon is raised to max({}, {} t) from max({}, {} t); f64 keeps the settings",
                g(f64::from(f32::EPSILON) * scale),
                g(scale),
                g(f64::from(f32::EPSILON)),
                s.max_steps,
                g(e32.floor),
                g(e32.rel),
                g(s.hit_epsilon_floor),
                g(s.hit_epsilon)
            ),
        });
    }
    if size.is_finite() && size > 0.0 && dist > 1e3 * size {
        out.push(Warning {
            kind: WarningKind::FarCamera,
            steps: None,
            message: format!(
                "the camera is {} from a scene {} across ({:.0e}×): in f32 the sample points \
                 carry errors of ~{} ({:.1} % of its size; f64: {})",
                g(dist),
                g(size),
                dist / size,
                g(f64::from(f32::EPSILON) * dist),
                100.0 * f64::from(f32::EPSILON) * dist / size,
                g(f64::EPSILON * dist)
            ),
        });
    }
    if dist > s.far {
        out.push(Warning {
            kind: WarningKind::FarPlane,
            steps: None,
            message: format!(
                "far {} is nearer than the scene ({} from the camera): every ray misses",
                g(s.far),
                g(dist)
            ),
        });
    }
}

/// The largest angle the scene's warps and noise pass to sin/cos (before the range reduction
/// of [`crate::plan::trig`]): `|rate|` times the child's extent along the twist axis (or x for a
/// bend), `frequency` times the displaced child's largest coordinate. 0 without trigonometry.
pub fn max_trig_angle(scene: &Scene, analysis: &Analysis) -> f64 {
    use super::Node;
    let nodes = preorder(&scene.root);
    let mut out = 0.0f64;
    for (i, n) in nodes.iter().enumerate() {
        let Some(child) = analysis.nodes.get(i + 1) else {
            continue;
        };
        let b = child.bounds;
        let extent = |axis: usize| b.min[axis].abs().max(b.max[axis].abs());
        let angle = match n {
            Node::Twist { axis, rate, .. } => rate.abs() * extent(axis.index()),
            Node::Bend { rate, .. } => rate.abs() * extent(0),
            Node::Displace { frequency, .. } => frequency * extent(0).max(extent(1)).max(extent(2)),
            _ => 0.0,
        };
        out = out.max(angle);
    }
    out
}

/// The nodes of a tree in the pre-order of [`Analysis::nodes`].
fn preorder(n: &super::Node) -> Vec<&super::Node> {
    let mut out = vec![n];
    for (_, c) in n.children() {
        out.extend(preorder(c));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::*;

    #[test]
    fn ordinary_scenes_keep_their_settings_in_both_precisions() {
        let scene = Scene::seed();
        let a = scene.analyse();
        for p in [Precision::F32, Precision::F64] {
            let e = effective_epsilons(&scene, &a, p);
            assert_eq!(e.rel, scene.settings.hit_epsilon);
            assert_eq!(e.floor, scene.settings.hit_epsilon_floor);
            assert!(!e.guarded);
        }
    }

    #[test]
    fn far_and_huge_scenes_are_guarded_in_f32_only() {
        let mut far = Scene::new(sphere(1.0)).with_camera([0.0, 0.0, -1e5], [0.0; 3], 0.01);
        far.settings.hit_epsilon = 1e-8;
        let huge = Scene::new(sphere(1e5).translate([0.0, -1e5, 0.0])).with_camera(
            [0.0, 2.0, 0.0],
            [10.0, 0.0, 10.0],
            45.0,
        );
        for scene in [far, huge] {
            let a = scene.analyse();
            let e32 = effective_epsilons(&scene, &a, Precision::F32);
            let e64 = effective_epsilons(&scene, &a, Precision::F64);
            assert!(e32.guarded, "{e32:?}");
            assert!(!e64.guarded, "{e64:?}");
            // At S = 1e5 (or 2e5) the f32 floor covers a few ulps of S.
            let s = coordinate_scale(&scene, &a);
            assert!(s >= 1e5);
            assert!(e32.floor >= PRECISION_GUARD * f64::from(f32::EPSILON) * s * 0.999);
        }
    }
}
