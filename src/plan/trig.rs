//! The range reduction of warp and noise angles to [−π, π] before sine and cosine: its constants,
//! shared by the CPU reference (`cpu::trig`) and the kernel (`shaders/lib/trig_reduce.glsl`).
//!
//! GPU sin/cos are only specified on [−π, π] (Vulkan's precision table: absolute error 2⁻¹¹
//! there, nothing said outside), but a twist angle `rate · y` on a tall column, a bend angle on a
//! long plank or a noise phase `frequency · x` far from the origin leaves that range quickly. So
//! every backend reduces the angle itself, with the same operations in the same order (the GLSL
//! is `shaders/lib/trig_reduce.glsl`), and the driver's sin/cos only ever see [−π, π]:
//!
//! `k = floor(x / 2π + 1/2)`, `r = (x − k · HI) − k · LO`, with `HI + LO = 2π` and `HI` = 6.28125
//! (8 significant bits, so `k · HI` is exact for |k| < 2¹⁶ in f32 and far beyond in f64, and
//! `x − k · HI` is exact near the multiple). The reduced angle is then within a few ulp of the
//! exact `x mod 2π` — an error no larger than the rounding of `x` itself.

use std::collections::BTreeSet;

use glam::DVec3;

use super::march::{MarchPlan, Rest, Shape};
use crate::scene::{Aabb, Node, Scene};

/// The high part of 2π (exactly representable in 8 bits).
pub const TWO_PI_HI: f64 = 6.28125;
/// The low part of 2π: `2π − TWO_PI_HI` (rounded to the marcher's precision on use).
pub const TWO_PI_LO: f64 = std::f64::consts::TAU - TWO_PI_HI;
/// 1 / 2π (rounded to the marcher's precision on use).
pub const INV_TWO_PI: f64 = 1.0 / std::f64::consts::TAU;

/// The largest |angle| a kernel hands to sin/cos without the reduction: below π by a margin for
/// the rounding of the angle and of the bounds that prove it. On `[−3, 3]` the reduction is the
/// identity bit for bit (`x / 2π + 1/2` lies in (0, 1), so `k = 0` and `r = (x − 0) − 0 = x`),
/// so leaving it out changes no result; the CPU reference keeps it.
pub const UNREDUCED_MAX: f64 = 3.0;

/// A world-space box holding every point at which a kernel of `plan` evaluates a distance
/// field (unbounded axes infinite): the march's, inside the box of what it marches (grown by
/// its hit reach); the normals', within the normal offset of a marched hit; ambient
/// occlusion's, within its reach of any hit, exact ones included (on an exact plane's surface,
/// on an exact sphere or box). Shadow rays march toward the lights, beyond any box: a scene
/// with soft shadows gets [`Aabb::INFINITE`].
pub fn evaluation_box(scene: &Scene, plan: &MarchPlan) -> Aabb {
    let s = &scene.settings;
    if s.shadows.is_some() {
        return Aabb::INFINITE;
    }
    let eps = s.hit_epsilon_floor.max(s.hit_epsilon * s.far).abs();
    let mut surfaces: Option<Aabb> = None;
    let mut add = |b: Aabb| surfaces = Some(surfaces.map_or(b, |s| s.union(b)));
    if !matches!(plan.rest, Rest::Empty) {
        let Some(b) = plan.rest_bounds else {
            return Aabb::INFINITE;
        };
        add(b.expand(2.0 * eps * plan.rest_lipschitz.max(1.0)));
    }
    plan.analytic
        .iter()
        .for_each(|a| add(surface_box(&a.shape)));
    for ball in plan.spheres.iter().flat_map(|s| &s.balls) {
        add(Aabb::centred(DVec3::splat(ball.radius.abs())).translated(ball.centre));
    }
    let ao =
        s.ao.as_ref()
            .map_or(0.0, |ao| ao.spacing.abs() * f64::from(ao.samples));
    let reach = ao + s.normal_epsilon.abs().max(eps) + eps;
    surfaces.map_or(Aabb::INFINITE, |b| b.expand(reach * 1.01 + 1e-6))
}

/// The box of a shape's surface: an axis-aligned plane's is flat along its normal's axis (and
/// unbounded along the others), another plane's is everything.
fn surface_box(shape: &Shape) -> Aabb {
    match *shape {
        Shape::Plane { normal, offset } => {
            let mut b = Aabb::INFINITE;
            for i in 0..3 {
                if (normal[i].abs() - 1.0).abs() < 1e-12 {
                    let at = -offset / normal[i];
                    b.min[i] = at;
                    b.max[i] = at;
                }
            }
            b
        }
        Shape::Sphere { centre, radius } => {
            Aabb::centred(DVec3::splat(radius.abs())).translated(centre)
        }
        Shape::Cuboid { centre, rows, half } => {
            // p = centre + Σ rows[i] q_i with |q_i| ≤ half_i.
            let ext = rows
                .iter()
                .zip(half.to_array())
                .fold(DVec3::ZERO, |e, (r, h)| e + r.abs() * h.abs());
            Aabb::centred(ext).translated(centre)
        }
    }
}

/// The twists (pre-order indices) of `scene` whose angle stays within ±[`UNREDUCED_MAX`]
/// wherever a kernel of `plan` evaluates them: [`twists_within_range`] of the scene's root over
/// its [`evaluation_box`]. Their range reduction, the identity there, may be left out.
pub fn near_twists(scene: &Scene, plan: &MarchPlan) -> BTreeSet<usize> {
    twists_within_range(&scene.root, evaluation_box(scene, plan))
}

/// The twists of the tree at `root` (pre-order indices, as the lowering numbers its nodes) whose
/// angle `rate · p[axis]` stays within ±[`UNREDUCED_MAX`] at every point of `region` (world
/// space), followed into each node's own space through translations, rotations, scalings,
/// mirrors and the twists above it; below a bend or a repetition, or an angle not bounded so,
/// the twist keeps its reduction.
pub fn twists_within_range(root: &Node, region: Aabb) -> BTreeSet<usize> {
    let mut out = BTreeSet::new();
    visit(root, region, &mut 0, &mut out);
    out
}

fn visit(n: &Node, b: Aabb, index: &mut usize, out: &mut BTreeSet<usize>) {
    let me = *index;
    *index += 1;
    let inner = match n {
        Node::Translate { offset, .. } => b.translated(-*offset),
        Node::Scale { factor, .. } => ordered(b.scaled(1.0 / *factor)),
        Node::Rotate { axis, degrees, .. } => b.rotated(*axis, -*degrees),
        Node::Mirror { axis, .. } => mirrored(b, axis.index()),
        Node::Twist { axis, rate, .. } => {
            let i = axis.index();
            let angle = b.min[i].abs().max(b.max[i].abs()) * rate.abs();
            if angle <= UNREDUCED_MAX {
                out.insert(me);
            }
            // The plane across the axis turns by an angle: only its radius stays.
            let (pa, pb) = axis.plane();
            let r = b.radial_extent((pa, pb));
            let mut t = b;
            for k in [pa, pb] {
                t.min[k] = -r;
                t.max[k] = r;
            }
            t
        }
        Node::Bend { .. } | Node::Repeat { .. } => Aabb::INFINITE,
        _ => b,
    };
    let inner = without_nan(inner);
    n.for_each_child(|c| visit(c, inner, index, out));
}

/// A box whose corners a negative factor swapped, put back in order.
fn ordered(b: Aabb) -> Aabb {
    Aabb {
        min: b.min.min(b.max),
        max: b.min.max(b.max),
    }
}

/// The box of `|p[i]|` over a box of `p`.
fn mirrored(b: Aabb, i: usize) -> Aabb {
    let mut m = b;
    let (lo, hi) = (b.min[i], b.max[i]);
    (m.min[i], m.max[i]) = if lo >= 0.0 {
        (lo, hi)
    } else if hi <= 0.0 {
        (-hi, -lo)
    } else {
        (0.0, hi.max(-lo))
    };
    m
}

/// NaN sides (from infinities meeting) as unbounded ones.
fn without_nan(mut b: Aabb) -> Aabb {
    for i in 0..3 {
        if b.min[i].is_nan() {
            b.min[i] = f64::NEG_INFINITY;
        }
        if b.max[i].is_nan() {
            b.max[i] = f64::INFINITY;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::march::Algorithm;
    use crate::scene::ShadowSettings;

    fn near(scene: &Scene) -> BTreeSet<usize> {
        MarchPlan::new(scene, &scene.analyse(), Algorithm::SceneAware)
            .map(|p| near_twists(scene, &p))
            .unwrap_or_default()
    }

    /// The seed's column (root union → material → translate → twist, node 3) is evaluated
    /// within y ∈ [−0.76, 3.76] (its box, the floor's surface and the spheres, grown by the AO
    /// reach and the hit and normal offsets): angles within ±2.3, no reduction needed. With shadows, a faster twist, a taller
    /// column or a repetition above it, the reduction stays.
    #[test]
    fn the_seed_twist_needs_no_reduction_and_others_keep_it() {
        let seed = Scene::seed();
        assert_eq!(near(&seed), BTreeSet::from([3]));
        let region = evaluation_box(
            &seed,
            &MarchPlan::new(&seed, &seed.analyse(), Algorithm::SceneAware).unwrap(),
        );
        assert!(region.min.y > -0.8 && region.max.y < 3.8, "{region:?}");
        assert!(
            region.min.x.is_infinite() && region.max.z.is_infinite(),
            "the floor's extent"
        );

        let mut shadows = Scene::seed();
        shadows.settings.shadows = Some(ShadowSettings::default());
        assert!(near(&shadows).is_empty());

        let twisted = |rate: f64, height: f64, wrap: fn(Node) -> Node| {
            let mut s = Scene::seed();
            let Node::Union(children) = &mut s.root else {
                unreachable!()
            };
            let column = crate::scene::builder::cuboid([0.45, height, 0.45])
                .twist(crate::scene::Axis::Y, rate)
                .translate([0.0, height, 0.0]);
            children[0] = wrap(column);
            s
        };
        assert_eq!(near(&twisted(1.0, 1.5, |n| n)), BTreeSet::from([2]));
        assert!(near(&twisted(2.0, 1.5, |n| n)).is_empty(), "angles to ±4");
        assert!(
            near(&twisted(1.0, 3.0, |n| n)).is_empty(),
            "a column 6 high"
        );
        assert!(near(&twisted(1.0, 1.5, |n| n.repeat([4.0, 0.0, 4.0]))).is_empty());
        // Rate 1.5 reaches ±3.4 on the seed's column; scaled up 2× the column's own
        // coordinates reach only ±1.9 (y from −0.75 to 6.75 in the world): ±2.8.
        assert!(near(&twisted(1.5, 1.5, |n| n)).is_empty());
        assert_eq!(
            near(&twisted(1.5, 1.5, |n| n.scale(2.0))),
            BTreeSet::from([3])
        );
    }

    #[test]
    fn a_mirror_folds_and_a_negative_scale_keeps_the_box_in_order() {
        let b = Aabb {
            min: DVec3::new(-3.0, 1.0, -2.0),
            max: DVec3::new(2.0, 4.0, -1.0),
        };
        assert_eq!((mirrored(b, 0).min.x, mirrored(b, 0).max.x), (0.0, 3.0));
        assert_eq!((mirrored(b, 1).min.y, mirrored(b, 1).max.y), (1.0, 4.0));
        assert_eq!((mirrored(b, 2).min.z, mirrored(b, 2).max.z), (1.0, 2.0));
        let s = ordered(b.scaled(-2.0));
        assert_eq!(
            (s.min, s.max),
            (DVec3::new(-4.0, -8.0, 2.0), DVec3::new(6.0, -2.0, 4.0))
        );
        let inf = Aabb::INFINITE.scaled(0.0);
        assert!(without_nan(inf).min.x == f64::NEG_INFINITY);
    }
}
