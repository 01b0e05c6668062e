//! Soft shadows that have left the scene: where a shadow ray's later samples can no longer lower
//! its penumbra estimate, its march ends there, with the same result (planned once per scene
//! for both backends: `Shader::soft_shadow` in `src/cpu/shade.rs`, `shadow_clear` in the kernel,
//! [`crate::codegen`]).
//!
//! The soft shadow from `p` along the unit `l` keeps `res = min(res, hardness · d(q) / t)` over
//! its samples `q = p + l·t`, `t` increasing, and returns `clamp(res, 0, 1)`. If every later
//! sample has `hardness · d / t ≥ res`, the minimum is `res` already, so ending the march there
//! returns the same bits. The plan proves that from lower bounds of the field that are *convex
//! along the ray*: the top's exact planes (their fields, affine) and one box holding every other
//! top child ([`MarchPlan::beside_planes`], from [`crate::plan::cull::lower_bounds`]: the field
//! is at least the distance to it).
//! A convex lower bound `g` with slope `s` at the sample `t` gives `g(t + u) ≥ g(t) + s·u`, and
//! `(a + b·u) / (t + u)` over `u ≥ 0` is never below `min(a / t, b)`; so the march may end when,
//! for every bound, `hardness · (g − m) ≥ res · t · (1 + rel)` and `hardness · (s − 2·rel) ≥
//! res · (1 + rel)`, `m = rel · (|q|₁ + scale)` and `rel` the culling margin
//! ([`crate::plan::cull::margin_rel`], covering the rounding of the field, of the samples and of
//! the bounds, which only decide whether to stop: the result is the same bits either way).
//!
//! A scene whose top holds a child without such a bound (a twist or a bend, whose field far away
//! stays bounded, or an unbounded child other than a plane) gets no plan: its shadows march to
//! the end as before. So does the naive algorithm (`--kernel naive`).

use glam::DVec3;

use super::march::{Beside, MarchPlan, Shape};
use crate::scene::Aabb;

/// The bounds a shadow ray is tested against (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowPlan {
    /// The top's exact planes in world space: unit normal and offset (the field
    /// `dot(q, normal) + offset`).
    pub planes: Vec<(DVec3, f64)>,
    /// The box every other top child's field is at least the distance to (`None`: the top has
    /// only planes).
    pub hull: Option<Aabb>,
    /// Scale of the margin: the largest coordinate of the hull or offset of a plane.
    pub scale: f64,
}

impl ShadowPlan {
    /// The plan of a scene whose primary rays follow `march`, or `None` where a shadow ray
    /// cannot be shown to have left the scene.
    pub fn new(march: &MarchPlan) -> Option<ShadowPlan> {
        let planes: Vec<(DVec3, f64)> = march
            .analytic
            .iter()
            .filter_map(|a| match a.shape {
                Shape::Plane { normal, offset } => Some((normal, offset)),
                _ => None,
            })
            .collect();
        let hull = match march.beside_planes {
            Beside::Nothing => None,
            Beside::Within(b) => Some(b),
            Beside::Unbounded => return None,
        };
        let mut scale = planes.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        if let Some(h) = hull {
            scale = scale.max(h.max_abs());
        }
        Some(ShadowPlan {
            planes,
            hull,
            scale,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::march::Algorithm;
    use crate::scene::Scene;

    fn plan_of(scene: &Scene) -> Option<ShadowPlan> {
        let march = MarchPlan::new(scene, &scene.analyse(), Algorithm::SceneAware)?;
        ShadowPlan::new(&march)
    }

    #[test]
    fn primitives_on_a_floor_have_a_plane_and_a_box() {
        let text = include_str!("../../scenes/primitives.ron");
        let scene = Scene::from_ron_str(text, "primitives.ron").expect("shipped scene");
        let plan = plan_of(&scene).expect("planned");
        assert_eq!(plan.planes, vec![(DVec3::Y, 0.0)]);
        let h = plan.hull.expect("a box");
        // The objects' boxes (the capsule's and the rotated boxes' a little loose).
        assert!(h.min.y > -0.05 && h.max.y < 2.0, "{h:?}");
        assert!(
            h.min.x > -3.1 && h.max.x < 3.2 && h.min.z > -0.8 && h.max.z < 3.0,
            "{h:?}"
        );
    }

    #[test]
    fn a_twisted_top_child_has_no_plan() {
        // The seed's column is twisted: its field far away stays bounded.
        assert_eq!(plan_of(&Scene::seed()), None);
    }
}
