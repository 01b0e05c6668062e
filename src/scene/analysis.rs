//! Scene analysis: the material table, a bounding box and a Lipschitz bound per node, the
//! far-field reach of warps, and the set of features a scene uses. The boxes are clipped to the
//! radii that rotations and warps keep (`scene/radii.rs`).

use std::collections::BTreeSet;

use glam::{DQuat, DVec3};
use serde::Serialize;

use super::radii::{ACROSS, Radii};
use super::{Axis, Background, Light, Material, Node, Scene};

/// An axis-aligned box; components may be infinite (unbounded), e.g. for planes and repetition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aabb {
    /// Minimum corner.
    pub min: DVec3,
    /// Maximum corner.
    pub max: DVec3,
}

impl Aabb {
    /// Everything.
    pub const INFINITE: Aabb = Aabb {
        min: DVec3::splat(f64::NEG_INFINITY),
        max: DVec3::splat(f64::INFINITY),
    };

    /// A box centred at the origin with half extents.
    pub fn centred(half: DVec3) -> Aabb {
        Aabb {
            min: -half,
            max: half,
        }
    }
    /// The smallest box holding both.
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    /// The overlap of both (may be empty: min > max).
    pub fn intersection(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        }
    }
    /// Grown by `r` on every side.
    pub fn expand(self, r: f64) -> Aabb {
        Aabb {
            min: self.min - DVec3::splat(r),
            max: self.max + DVec3::splat(r),
        }
    }
    /// True when every extent is finite.
    pub fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }
    /// The largest absolute coordinate of either corner.
    pub fn max_abs(&self) -> f64 {
        self.min.abs().max(self.max.abs()).max_element()
    }
    /// The centre (finite boxes only).
    pub fn centre(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }
    /// Largest distance of a box point from the origin along the plane of `axis`'s two others.
    pub fn radial_extent(&self, plane: (usize, usize)) -> f64 {
        let a = self.min[plane.0].abs().max(self.max[plane.0].abs());
        let b = self.min[plane.1].abs().max(self.max[plane.1].abs());
        (a * a + b * b).sqrt()
    }
    /// The box moved by `o`.
    pub fn translated(self, o: DVec3) -> Aabb {
        Aabb {
            min: self.min + o,
            max: self.max + o,
        }
    }
    /// The box scaled by `factor` about the origin (`factor > 0`).
    pub fn scaled(self, factor: f64) -> Aabb {
        Aabb {
            min: self.min * factor,
            max: self.max * factor,
        }
    }
    /// The bounding box of the box rotated by `degrees` about `axis` (infinite boxes stay
    /// infinite).
    pub fn rotated(self, axis: DVec3, degrees: f64) -> Aabb {
        let q = DQuat::from_axis_angle(axis.normalize(), degrees.to_radians());
        self.map_corners(|c| q * c)
    }
    /// The box of a [`Node::Repeat`]: unbounded along the axes repeated without a count, grown
    /// by the copies' spread along the others with a period.
    pub fn repeated(self, period: DVec3, count: Option<[u32; 3]>) -> Aabb {
        let mut b = self;
        for i in 0..3 {
            if period[i] > 0.0 {
                match count {
                    None => {
                        b.min[i] = f64::NEG_INFINITY;
                        b.max[i] = f64::INFINITY;
                    }
                    Some(c) => {
                        let ext = period[i] * f64::from(c[i] - 1) * 0.5;
                        b.min[i] -= ext;
                        b.max[i] += ext;
                    }
                }
            }
        }
        b
    }
    /// The box of a [`Node::Mirror`] along axis `i`: symmetric about 0, as far as the box's
    /// positive side reaches.
    pub fn mirrored(self, i: usize) -> Aabb {
        let m = self.max[i].max(0.0);
        let mut b = self;
        b.min[i] = -m;
        b.max[i] = m;
        b
    }
    /// The box of a twist or bend about the axis across `plane`: round about that axis, out to
    /// the box's [`Aabb::radial_extent`].
    pub fn swept(self, plane: (usize, usize)) -> Aabb {
        self.swept_to(plane, self.radial_extent(plane))
    }
    /// [`Aabb::swept`] out to `r` (at most the box's radial extent: a tighter bound on the
    /// solid's distance from the axis, from `scene/radii.rs`).
    pub fn swept_to(self, plane: (usize, usize), r: f64) -> Aabb {
        let mut b = self;
        for i in [plane.0, plane.1] {
            b.min[i] = -r;
            b.max[i] = r;
        }
        b
    }
    /// What the box says of its solid's radii ([`Radii`]): its farthest corner from the origin,
    /// from each axis.
    pub(crate) fn radii(&self) -> Radii {
        let far = self.min.abs().max(self.max.abs());
        Radii {
            ball: far.length(),
            axis: ACROSS.map(|(i, j)| far[i].hypot(far[j])),
        }
    }
    /// The box with every coordinate within `r.ball` and the two across each axis within that
    /// axis's radius (a corner beyond them holds nothing of the solid).
    pub(crate) fn clipped_to(self, r: Radii) -> Aabb {
        let mut lim = DVec3::splat(r.ball);
        for (i, &(j, k)) in ACROSS.iter().enumerate() {
            lim[j] = lim[j].min(r.axis[i]);
            lim[k] = lim[k].min(r.axis[i]);
        }
        Aabb {
            min: self.min.max(-lim),
            max: self.max.min(lim),
        }
    }
    /// The eight corners (finite boxes only).
    fn corners(&self) -> [DVec3; 8] {
        let mut out = [DVec3::ZERO; 8];
        for (i, c) in out.iter_mut().enumerate() {
            *c = DVec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
        }
        out
    }
    /// The bounding box of this box after a map applied to its corners (finite boxes only;
    /// infinite boxes stay infinite).
    fn map_corners(&self, f: impl Fn(DVec3) -> DVec3) -> Aabb {
        if !self.is_finite() {
            return Aabb::INFINITE;
        }
        let cs = self.corners().map(f);
        let mut b = Aabb {
            min: cs[0],
            max: cs[0],
        };
        for c in &cs[1..] {
            b.min = b.min.min(*c);
            b.max = b.max.max(*c);
        }
        b
    }
}

/// The stretch of a twist at `a = |rate| · r`: the largest singular value of the shear
/// `[[1, a], [0, 1]]`, `(a + sqrt(a² + 4)) / 2`. (`sqrt(1 + a²)` is smaller: at a = 1 it is
/// 1.414 against the true 1.618, so it under-bounds the gradient.)
pub fn shear_norm(a: f64) -> f64 {
    (a + (a * a + 4.0).sqrt()) * 0.5
}

/// The stretch of a bend at `a = |rate| · r`: `1 + a` (its Jacobian is a rotation times
/// `I + a·v·xᵀ` with unit v, whose norm reaches 1 + a where v = x).
pub fn bend_stretch(a: f64) -> f64 {
    1.0 + a
}

/// How far below its smallest child the left fold of polynomial smooth minima of a smooth union
/// of `n` children with blend radius `k` can lie: `δ₁ = 0`, `δᵢ₊₁ = δᵢ·h + k·h·(1 − h)` with
/// `h = ½ + ½·δᵢ/k`. The smooth minimum is non-decreasing in both arguments, so the fold is at
/// least the fold of all children at the minimum m, and `smin(m − δ, m) = m − δᵢ₊₁`: k/4 for two
/// children, 0.39·k for three, approaching k for many. (k/4, the bound of one smooth minimum, is
/// too small from three children on: their blended surface reaches beyond it.)
pub fn smooth_union_depth(k: f64, n: usize) -> f64 {
    let mut depth = 0.0f64;
    for _ in 1..n {
        let h = (0.5 + 0.5 * depth / k).min(1.0);
        depth = depth * h + k * h * (1.0 - h);
    }
    depth
}

/// The radius R a warp's Lipschitz bound is computed at: the child's radial extent grown by the
/// largest field value of the warp that can still move a surface of the scene (`margin`, see
/// [`value_window`]). Infinite when the child is unbounded across the axis: its surface then
/// reaches radii of any stretch, so no finite bound exists, and validation refuses the scene.
/// (A finite R of 1/|rate| with the far-field rescaling beyond it was used before: the rescaled
/// field of a surface far from the axis is `stretch(r)/stretch(R)` times too small, so rays
/// stopped that much before it — surfaces drawn up to 7 units in front of a bent, infinitely
/// repeated row of tori 15 units away.)
fn warp_reach(radial_extent: f64, margin: f64) -> f64 {
    radial_extent + margin.max(0.0)
}

/// The window `(lo, hi)` of a child's field values that can move a surface of the scene, from
/// its parent's window (the root's is `(0, 0)`: only the sign of the scene's field makes the
/// picture). Values above `hi` may change to other values above `hi` (and below `lo` to below
/// `lo`) without moving any surface. Unions, intersections, transforms, warps and materials pass
/// the window on; a scale divides it by its factor; a cut takes it negated; `Round(r)` shifts it
/// by r, `Displace(a)` widens it by |a|, `Onion(t)` makes it `±(hi + t)`; a smooth union of n
/// children widens `hi` by `(n − 1)·k` (`smin(x, y)` does not depend on x once `x ≥ y + k`, and
/// is at least `y` … `T − k` for `x ≥ T`), a smooth intersection `lo` likewise, a smooth
/// subtraction both sides by k.
pub fn value_window(n: &Node, (lo, hi): (f64, f64), child: usize) -> (f64, f64) {
    let many = |k: f64, c: &[Node]| k * c.len().saturating_sub(1) as f64;
    match n {
        Node::Scale { factor, .. } => (lo / factor, hi / factor),
        Node::Subtract { .. } if child == 1 => (-hi, -lo),
        Node::SmoothUnion { k, children } => (lo, hi + many(*k, children)),
        Node::SmoothIntersection { k, children } => (lo - many(*k, children), hi),
        Node::SmoothSubtract { k, .. } if child == 0 => (lo - k, hi),
        Node::SmoothSubtract { k, .. } => (-hi, k - lo),
        Node::Round { radius, .. } => (lo + radius, hi + radius),
        Node::Onion { thickness, .. } => (-(hi + thickness), hi + thickness),
        Node::Displace { amplitude, .. } => (lo - amplitude.abs(), hi + amplitude.abs()),
        _ => (lo, hi),
    }
}

/// What the analysis knows of one node.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeInfo {
    /// The node's path, as in error messages (`root.union[2].twist`).
    pub path: String,
    /// The node kind.
    pub kind: &'static str,
    /// A box holding the node's surface, in the node's parent space.
    pub bounds: Aabb,
    /// A bound of the gradient norm of the node's distance field (≥ 1 for distances).
    pub lipschitz: f64,
    /// Material id in effect at this node (index in [`MaterialTable`]).
    pub material: u32,
    /// For twist and bend, whose stretch grows with the distance r from the warp axis: the radius
    /// R up to which `lipschitz` holds. Beyond it the warp scales its distance by
    /// `stretch(R) / stretch(r)`, which keeps `d / lipschitz` a lower bound of the true distance
    /// everywhere (along the segment to the nearest surface point, r never exceeds the larger of
    /// the two end points' radii) and keeps the field continuous. R is the child's radial extent
    /// plus the upper end `hi` of the warp's [`value_window`]: beyond it the child's distance
    /// exceeds `hi` and so does the rescaled one (`(r − R₀) · stretch(R) / stretch(r)` grows with
    /// r), so no smooth blend, rounding, shell or displacement above sees the rescaling.
    pub reach: Option<f64>,
    /// The node's [`value_window`]: the range of its field values that can move a surface of
    /// the scene (`(0, 0)` at the root and under unions, transforms and warps).
    pub value_window: (f64, f64),
}

/// The materials of a scene; id 0 is [`Material::default`], used where none is assigned.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaterialTable {
    /// Materials by id.
    pub materials: Vec<Material>,
}

impl MaterialTable {
    fn intern(&mut self, m: &Material) -> u32 {
        if let Some(i) = self.materials.iter().position(|x| x == m) {
            return i as u32;
        }
        self.materials.push(m.clone());
        (self.materials.len() - 1) as u32
    }
}

/// A feature a scene uses; the generated kernel holds the code of exactly these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[allow(missing_docs)]
pub enum Feature {
    /// A primitive (shown by its RON name).
    Primitive(super::PrimKind),
    Union,
    Intersection,
    Subtract,
    SmoothUnion,
    SmoothIntersection,
    SmoothSubtract,
    Translate,
    Rotate,
    Scale,
    Twist,
    Bend,
    Repeat,
    RepeatLimited,
    Mirror,
    Round,
    Onion,
    Displace,
    /// More than one material reaches a surface: material selection is needed.
    Materials,
    Checker,
    Specular,
    AmbientOcclusion,
    SoftShadows,
    PointLight,
    DirectionalLight,
    GradientBackground,
}

impl std::fmt::Display for Feature {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Feature::Primitive(k) => write!(f, "{}", k.node_name()),
            _ => write!(f, "{self:?}"),
        }
    }
}

/// The result of analysing a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// Per-node facts in pre-order (the root first, then each child's subtree in order).
    pub nodes: Vec<NodeInfo>,
    /// The material table.
    pub materials: MaterialTable,
    /// Features used.
    pub features: BTreeSet<Feature>,
}

impl Analysis {
    /// Analyses a scene.
    pub fn of(scene: &Scene) -> Analysis {
        let mut a = Analysis {
            nodes: Vec::new(),
            materials: MaterialTable {
                materials: vec![Material::default()],
            },
            features: BTreeSet::new(),
        };
        let mut leaf_materials = BTreeSet::new();
        a.visit(&scene.root, "root", 0, &mut leaf_materials, (0.0, 0.0));
        if leaf_materials.len() > 1 {
            a.features.insert(Feature::Materials);
        }
        for id in &leaf_materials {
            let m = &a.materials.materials[*id as usize];
            if m.gloss > 0.0 {
                a.features.insert(Feature::Specular);
            }
            if m.checker.is_some() {
                a.features.insert(Feature::Checker);
            }
        }
        if scene.settings.ao.is_some() {
            a.features.insert(Feature::AmbientOcclusion);
        }
        if scene.settings.shadows.is_some() {
            a.features.insert(Feature::SoftShadows);
        }
        for l in &scene.lights {
            a.features.insert(match l {
                Light::Point { .. } => Feature::PointLight,
                Light::Directional { .. } => Feature::DirectionalLight,
            });
        }
        if matches!(scene.background, Background::Gradient { .. }) {
            a.features.insert(Feature::GradientBackground);
        }
        a
    }

    /// The root node's facts.
    pub fn root(&self) -> &NodeInfo {
        &self.nodes[0]
    }

    /// The scene's Lipschitz bound (the root's).
    pub fn lipschitz(&self) -> f64 {
        self.root().lipschitz
    }

    /// True when the scene uses a feature.
    pub fn uses(&self, f: Feature) -> bool {
        self.features.contains(&f)
    }

    /// Appends the (yet unbounded) NodeInfo of a node; returns its index.
    fn push_node(&mut self, path: String, n: &Node, material: u32, window: (f64, f64)) -> usize {
        self.nodes.push(NodeInfo {
            path,
            kind: n.kind(),
            bounds: Aabb::INFINITE,
            lipschitz: 1.0,
            material,
            reach: None,
            value_window: window,
        });
        self.nodes.len() - 1
    }

    /// Visits a node; returns its (bounds, lipschitz). Pushes NodeInfo in pre-order.
    fn visit(
        &mut self,
        n: &Node,
        parent_path: &str,
        material: u32,
        leaf_materials: &mut BTreeSet<u32>,
        window: (f64, f64),
    ) -> (Aabb, f64, Radii) {
        let path = format!("{parent_path}.{}", n.kind());
        let index = self.push_node(path.clone(), n, material, window);
        let child_material = match n {
            Node::Material { material: m, .. } => self.materials.intern(m),
            _ => material,
        };
        let mut kids = Vec::new();
        for (i, (seg, c)) in n.children().into_iter().enumerate() {
            let path = format!("{path}{seg}");
            let w = value_window(n, window, i);
            kids.push(self.visit(c, &path, child_material, leaf_materials, w));
        }
        let max_l = kids.iter().map(|k| k.1).fold(1.0f64, f64::max);
        let first = kids.first().map(|k| k.0).unwrap_or(Aabb::INFINITE);
        let mut reach = None;
        let f = &mut self.features;
        let (bounds, lipschitz) = match n {
            crate::scene::any_primitive!() => {
                let bounds = super::primitive::bounds(n);
                f.insert(Feature::Primitive(
                    super::Prim::<f64>::of(n).expect("a primitive").kind(),
                ));
                (bounds, 1.0)
            }
            Node::Union(_) => {
                f.insert(Feature::Union);
                (kids.iter().fold(first, |b, k| b.union(k.0)), max_l)
            }
            Node::Intersection(_) => {
                f.insert(Feature::Intersection);
                (kids.iter().fold(first, |b, k| b.intersection(k.0)), max_l)
            }
            Node::Subtract { .. } => {
                f.insert(Feature::Subtract);
                (first, max_l)
            }
            Node::SmoothUnion { k, children } => {
                f.insert(Feature::SmoothUnion);
                (
                    kids.iter()
                        .fold(first, |b, c| b.union(c.0))
                        .expand(smooth_union_depth(*k, children.len())),
                    max_l,
                )
            }
            Node::SmoothIntersection { .. } => {
                f.insert(Feature::SmoothIntersection);
                (kids.iter().fold(first, |b, c| b.intersection(c.0)), max_l)
            }
            Node::SmoothSubtract { .. } => {
                f.insert(Feature::SmoothSubtract);
                (first, max_l)
            }
            Node::Translate { offset, .. } => {
                f.insert(Feature::Translate);
                (first.translated(*offset), max_l)
            }
            Node::Rotate { axis, degrees, .. } => {
                f.insert(Feature::Rotate);
                (first.rotated(*axis, *degrees), max_l)
            }
            Node::Scale { factor, .. } => {
                f.insert(Feature::Scale);
                (first.scaled(*factor), max_l)
            }
            Node::Twist { .. } | Node::Bend { .. } => {
                warp_bounds(n, (first, kids[0].2), (max_l, window.1), f, &mut reach)
            }
            Node::Repeat { period, count, .. } => {
                f.insert(if count.is_some() {
                    Feature::RepeatLimited
                } else {
                    Feature::Repeat
                });
                (first.repeated(*period, *count), max_l)
            }
            Node::Mirror { axis, .. } => {
                f.insert(Feature::Mirror);
                (first.mirrored(axis.index()), max_l)
            }
            Node::Round { radius, .. } => {
                f.insert(Feature::Round);
                (first.expand(*radius), max_l)
            }
            Node::Onion { thickness, .. } => {
                f.insert(Feature::Onion);
                (first.expand(*thickness), max_l)
            }
            Node::Displace {
                amplitude,
                frequency,
                ..
            } => {
                f.insert(Feature::Displace);
                (
                    first.expand(amplitude.abs()),
                    max_l + amplitude.abs() * frequency,
                )
            }
            Node::Material { .. } => (first, max_l),
        };
        if n.children().is_empty() {
            leaf_materials.insert(material);
        }
        let (bounds, kept) = kept_radii(n, &kids, bounds);
        let info = &mut self.nodes[index];
        info.bounds = bounds;
        info.lipschitz = lipschitz;
        info.reach = reach;
        (bounds, lipschitz, kept)
    }
}

/// A node's box clipped to the radii its rotations and warps keep, and those radii, from its
/// children's (`kids`: their boxes, Lipschitz bounds and radii) and its own box.
fn kept_radii(n: &Node, kids: &[(Aabb, f64, Radii)], bounds: Aabb) -> (Aabb, Radii) {
    let radii: Vec<Radii> = kids.iter().map(|k| k.2).collect();
    let kept = Radii::of(n, &radii, bounds.radii());
    (bounds.clipped_to(kept), kept)
}

/// The bounds and Lipschitz bound of a twist or bend, its reach into `reach`, over its child's
/// bounds `first`
/// and Lipschitz bound `max_l`, its feature recorded; `margin` is the upper end of its
/// [`value_window`] (see [`warp_reach`]).
fn warp_bounds(
    n: &Node,
    (first, radii): (Aabb, Radii),
    (max_l, margin): (f64, f64),
    f: &mut BTreeSet<Feature>,
    reach: &mut Option<f64>,
) -> (Aabb, f64) {
    let (b, l, r) = warp_bounds_reach(n, (first, radii), max_l, margin, f);
    *reach = r;
    (b, l)
}

/// [`warp_bounds`] with the reach returned.
fn warp_bounds_reach(
    n: &Node,
    (first, radii): (Aabb, Radii),
    max_l: f64,
    margin: f64,
    f: &mut BTreeSet<Feature>,
) -> (Aabb, f64, Option<f64>) {
    match n {
        Node::Twist { axis, rate, .. } => {
            f.insert(Feature::Twist);
            let plane = axis.plane();
            let r = first.radial_extent(plane).min(radii.axis[axis.index()]);
            let b = first.swept_to(plane, r);
            if *rate == 0.0 {
                (b, max_l, None)
            } else {
                let r = warp_reach(r, margin);
                (b, max_l * shear_norm(rate.abs() * r), Some(r))
            }
        }
        Node::Bend { rate, .. } => {
            f.insert(Feature::Bend);
            let r = first.radial_extent(Axis::Z.plane()).min(radii.axis[2]);
            let b = first.swept_to(Axis::Z.plane(), r);
            if *rate == 0.0 {
                (b, max_l, None)
            } else {
                let r = warp_reach(r, margin);
                (b, max_l * bend_stretch(rate.abs() * r), Some(r))
            }
        }
        other => unreachable!("not a twist or bend: {}", other.kind()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_radii_bound_a_solid_wherever_it_is_moved() {
        let b = Aabb::centred(DVec3::new(1.0, 2.0, 3.0));
        let r = b.radii().translated(DVec3::new(3.0, 0.0, 4.0));
        let moved = b.translated(DVec3::new(3.0, 0.0, 4.0));
        // Every corner of the moved box is within the moved radii.
        for c in [
            moved.min,
            moved.max,
            DVec3::new(moved.min.x, moved.max.y, moved.min.z),
        ] {
            assert!(c.length() <= r.ball + 1e-9);
            assert!(c.y.hypot(c.z) <= r.axis[0] + 1e-9);
            assert!(c.x.hypot(c.z) <= r.axis[1] + 1e-9);
            assert!(c.x.hypot(c.y) <= r.axis[2] + 1e-9);
        }
        assert_eq!(moved.clipped_to(r), moved);
        let plane = Aabb::INFINITE;
        assert_eq!(plane.clipped_to(plane.radii()), plane);
    }
}
