//! Scene-aware marching: how primary rays are traced, decided once per scene for both backends
//! (the CPU reference's `Shader` and the GLSL kernel's `march_primary` follow this plan).
//!
//! The *top* of the tree is the root seen through unions, translations, rotations, uniform
//! scales, materials and roundings by 0; the subtrees below it are the top *children*. The plan
//! ([`MarchPlan::new`]) decides:
//!
//! - **exact intersections** ([`Analytic`]) for the top children that are a plane, a sphere or a
//!   sharp box (through translations, rotations, scales, materials, one-child unions, rounding of
//!   a sphere or a plane, and mirrors of a centred sphere or box): each primary ray intersects
//!   them in closed form (`cpu/analytic.rs`, `shaders/lib/analytic_*.glsl`) and is marched only
//!   against the rest, up to the nearest exact hit; a top of more than [`MAX_TOP`] children of
//!   which all but at most [`MAX_TOP`] are spheres (a wall of spheres) gets its spheres in a BVH
//!   that each ray walks ([`super::spheres`]) instead of unrolled;
//! - **the rest's bounds** ([`MarchPlan::rest_bounds`]): the march starts where the ray enters
//!   the box of what remains (grown by the marcher's hit reach) and ends where it leaves it; a ray
//!   that misses it costs only the exact intersections; where what remains is one twist or bend,
//!   also the cylinder about its axis that holds it ([`MarchPlan::rest_cylinder`],
//!   [`super::cylinder`]);
//! - **per-child Lipschitz scaling** ([`MarchChild::inv_lipschitz`]): each top child's distance
//!   is divided by its own Lipschitz bound, not by the scene's largest (a sphere beside a twisted
//!   column steps by its own distance);
//! - **skipping costly children by their bounds** ([`MarchChild::guard`]): a top child that is
//!   not a single primitive is evaluated only where its lower bound, scaled by its Lipschitz
//!   bound, is below the best distance so far (cheap children first), with the culling margin of
//!   [`super::cull`] and ties to the smaller pre-order index, so the value is the minimum whatever
//!   the order.
//!
//! A hit on an exact child is shaded with that surface's own normal (`Shader::exact_normal`: a
//! plane's normal, a sphere's `(p − c)/|p − c|`, a box's face normal), the limit of the field's
//! differences, which are then not taken at all where every hit is exact (a kernel without
//! marched children has no `calc_normal`); a marched hit takes the field's differences.
//! Ambient occlusion and soft shadows evaluate the whole scene's field, as the naive
//! algorithm does, with the values the documented lighting model defines (over a field that is
//! one group of a culled union, the kernel's ambient occlusion walks the group once for all its
//! samples, codegen/map/ao.rs, with the same values): ambient occlusion
//! reads the model's field without the warps' far fields (`Shader::model_map`), and the soft
//! shadow's penumbra takes the distance undivided by the Lipschitz bound (its steps are); a
//! shadow ray ends where the plan of [`super::shadow`] shows that no later sample can lower its
//! penumbra (the same result). [`Algorithm::Naive`] (`--kernel naive`) keeps the algorithm before
//! this plan: every primary ray marched through the whole field divided by the scene's
//! Lipschitz bound. Scenes with over-relaxation, more than [`MAX_TOP`] top children besides a
//! wall of spheres, or nothing to gain are marched naively either way (`MarchPlan::new` returns
//! `None`).

use std::collections::BTreeMap;

use glam::DVec3;

use super::cull::{self, LowerBound};
use super::cylinder::Cylinder;
use super::inverse_rotation_rows;
use super::spheres::{BVH_MIN, Ball, SphereBvh};
use crate::scene::{Aabb, Analysis, Node, Scene};

/// How primary rays are traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Algorithm {
    /// The scene-aware plan of this module (the default).
    #[default]
    SceneAware,
    /// The algorithm before it: the whole field, one scene-wide Lipschitz divisor, no exact
    /// intersections.
    Naive,
}

/// At most this many top children (exact or marched) get a plan; larger top unions (walls of
/// primitives) are left to the culling of [`super::cull`].
pub const MAX_TOP: usize = 16;

/// The largest sphere radius or box half-extent intersected exactly: the closed forms subtract
/// squares of the shape's size (`r² − |h|²`), which f32 resolves only to `ε·r²`, where a march
/// near the surface sees the distance to `ε·r` (a planet of radius 1e5 seen from 2 units above
/// it was hit 0.34 units too far at t = 90 in f32). Larger shapes are marched.
pub const MAX_EXACT_SIZE: f64 = 1e3;

/// A shape with a closed-form ray intersection, in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `dot(p, normal) + offset` (normal of unit length).
    Plane {
        /// Unit normal.
        normal: DVec3,
        /// Offset.
        offset: f64,
    },
    /// `|p − centre| − radius`.
    Sphere {
        /// Centre.
        centre: DVec3,
        /// Radius.
        radius: f64,
    },
    /// A sharp box: `box(rows · (p − centre), half)`.
    Cuboid {
        /// Centre.
        centre: DVec3,
        /// Rows of the world-to-box rotation.
        rows: [DVec3; 3],
        /// Half extents.
        half: DVec3,
    },
}

impl Shape {
    /// The radius or largest half-extent (0 for a plane).
    pub fn size(&self) -> f64 {
        match self {
            Shape::Plane { .. } => 0.0,
            Shape::Sphere { radius, .. } => radius.abs(),
            Shape::Cuboid { half, .. } => half.abs().max_element(),
        }
    }

    fn translated(self, o: DVec3) -> Shape {
        match self {
            Shape::Plane { normal, offset } => Shape::Plane {
                normal,
                offset: offset - normal.dot(o),
            },
            Shape::Sphere { centre, radius } => Shape::Sphere {
                centre: centre + o,
                radius,
            },
            Shape::Cuboid { centre, rows, half } => Shape::Cuboid {
                centre: centre + o,
                rows,
                half,
            },
        }
    }

    /// The shape seen from the parent of a rotation whose inverse has rows `r` (the child sees
    /// `r · p`).
    fn rotated(self, r: [DVec3; 3]) -> Shape {
        // rᵀ · v
        let t = |v: DVec3| r[0] * v.x + r[1] * v.y + r[2] * v.z;
        match self {
            Shape::Plane { normal, offset } => Shape::Plane {
                normal: t(normal),
                offset,
            },
            Shape::Sphere { centre, radius } => Shape::Sphere {
                centre: t(centre),
                radius,
            },
            Shape::Cuboid { centre, rows, half } => {
                // box(Q (r p − c)) = box(Q r (p − rᵀ c))
                let qr =
                    rows.map(|q| DVec3::new(q.dot(col(r, 0)), q.dot(col(r, 1)), q.dot(col(r, 2))));
                Shape::Cuboid {
                    centre: t(centre),
                    rows: qr,
                    half,
                }
            }
        }
    }

    fn scaled(self, f: f64) -> Shape {
        match self {
            Shape::Plane { normal, offset } => Shape::Plane {
                normal,
                offset: offset * f,
            },
            Shape::Sphere { centre, radius } => Shape::Sphere {
                centre: centre * f,
                radius: radius * f,
            },
            Shape::Cuboid { centre, rows, half } => Shape::Cuboid {
                centre: centre * f,
                rows,
                half: half * f,
            },
        }
    }
}

/// Column `j` of a matrix given by rows.
fn col(r: [DVec3; 3], j: usize) -> DVec3 {
    DVec3::new(r[0][j], r[1][j], r[2][j])
}

/// A top child intersected exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Analytic {
    /// The shape in world space.
    pub shape: Shape,
    /// The material id of its surface.
    pub material: u32,
}

/// A child of a top union in the march's distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchChild {
    /// Position among the union's children.
    pub position: usize,
    /// Pre-order index of the child (ties go to the smaller).
    pub node: usize,
    /// `1 / L` of the child (1 for a nested top union, whose own children are scaled, and
    /// without `settings.lipschitz`).
    pub inv_lipschitz: f64,
    /// `L` of the child (the guard's scale).
    pub lipschitz: f64,
    /// The lower bound it is skipped behind (costly children only).
    pub guard: Option<LowerBound>,
}

/// A union of the top: the children the march evaluates, in evaluation order.
#[derive(Debug, Clone, PartialEq)]
pub struct TopUnion {
    /// Evaluated children (exact ones and unions with nothing left to march are left out).
    pub children: Vec<MarchChild>,
    /// Scale of the culling margin (the guards' largest coordinate).
    pub scale: f64,
    /// Material id before any child is taken.
    pub first_mat: u32,
}

/// What the march evaluates besides the exact intersections.
#[derive(Debug, Clone, PartialEq)]
pub enum Rest {
    /// Nothing: every top child is exact.
    Empty,
    /// The whole field times `1 / L` (the top has no union).
    Field {
        /// `1 / L` of the root.
        inv_lipschitz: f64,
    },
    /// The tree with its top unions replaced by [`TopUnion`]s (keyed by pre-order index).
    Unions(BTreeMap<usize, TopUnion>),
}

/// The plan of a scene's primary rays (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct MarchPlan {
    /// Exact intersections, in tree order (unrolled).
    pub analytic: Vec<Analytic>,
    /// The exact spheres of a top too wide to unroll, walked through their BVH after the
    /// unrolled ones ([`super::spheres`]).
    pub spheres: Option<SphereBvh>,
    /// What is marched.
    pub rest: Rest,
    /// The box holding the rest's surface, grown against rounding in the ray test (before the
    /// hit reach is added); `None` when it is unbounded.
    pub rest_bounds: Option<Aabb>,
    /// Where the rest is one twist or bend: the cylinder about its axis that holds its surface,
    /// grown as [`MarchPlan::rest_bounds`] is ([`super::cylinder`]); the march is clipped to it
    /// too.
    pub rest_cylinder: Option<Cylinder>,
    /// The largest Lipschitz bound of what is marched (the hit reach is `epsilon(far) · L`).
    pub rest_lipschitz: f64,
    /// The box of the top children other than the exact planes (those marched and the exact
    /// spheres and boxes), from their lower bounds: the shadow's end ([`super::shadow`]).
    pub beside_planes: Beside,
}

/// Where the top children other than the exact planes lie, by their lower bounds
/// ([`cull::lower_bounds`]: each child's field is at least the distance to its box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Beside {
    /// No such child: the top is all planes.
    Nothing,
    /// In this box (world space, finite).
    Within(Aabb),
    /// A child has no bound of a finite box alone (none at all, an infinite side, or the
    /// radial factor of a twist or bend).
    Unbounded,
}

impl Beside {
    /// With a top child whose lower bound in its parent's space is `bound`, under `chain`.
    fn with(self, bound: Option<LowerBound>, chain: &[Step]) -> Beside {
        let world = bound.filter(|b| b.radial.is_none()).map(|b| {
            chain.iter().rev().fold(b.aabb, |a, step| match *step {
                Step::Translate(o) => a.translated(o),
                Step::Rotate(_, axis, degrees) => a.rotated(axis, degrees),
                Step::Scale(f) => a.scaled(f),
            })
        });
        match (self, world) {
            (Beside::Unbounded, _) => Beside::Unbounded,
            (_, Some(b)) if !(b.is_finite() && b.max_abs() < crate::plan::BIG) => Beside::Unbounded,
            (_, None) => Beside::Unbounded,
            (Beside::Nothing, Some(b)) => Beside::Within(b),
            (Beside::Within(a), Some(b)) => Beside::Within(a.union(b)),
        }
    }
}

impl MarchPlan {
    /// The plan of a scene, or `None` where primary rays are marched naively (see the module
    /// documentation).
    pub fn new(scene: &Scene, analysis: &Analysis, algorithm: Algorithm) -> Option<MarchPlan> {
        let s = &scene.settings;
        if algorithm == Algorithm::Naive || s.relaxation != 1.0 {
            return None;
        }
        let bounds = cull::lower_bounds(&scene.root, analysis);
        let mut b = Builder {
            analysis,
            bounds: &bounds,
            lipschitz: s.lipschitz,
            analytic: Vec::new(),
            unions: BTreeMap::new(),
            top: 0,
            marched_l: 1.0f64,
            beside: Beside::Nothing,
        };
        let kept = b.visit(&scene.root, 0, Vec::new());
        let exact = std::mem::take(&mut b.analytic);
        let (spheres, analytic) = if b.top > MAX_TOP {
            // A wall of spheres: walked through a BVH, if what is left to unroll is small.
            let (spheres, others) = split_spheres(exact);
            let walled = spheres.as_ref().map_or(0, |s| s.balls.len());
            if spheres.is_none() || b.top - walled > MAX_TOP {
                return None;
            }
            (spheres, others)
        } else {
            (None, exact)
        };
        let unions = b.unions;
        let rest = if !kept {
            Rest::Empty
        } else if unions.is_empty() {
            Rest::Field {
                inv_lipschitz: inv(s.lipschitz, analysis.lipschitz()),
            }
        } else {
            Rest::Unions(unions)
        };
        let rest_lipschitz = match &rest {
            Rest::Empty => 1.0,
            Rest::Field { .. } => {
                if s.lipschitz {
                    analysis.lipschitz()
                } else {
                    1.0
                }
            }
            Rest::Unions(_) => b.marched_l,
        };
        let (rest_bounds, rest_cylinder) = match &rest {
            Rest::Empty => (None, None),
            _ => rest_box(scene).map_or((None, None), |(b, c)| (Some(b), c)),
        };
        Some(MarchPlan {
            analytic,
            spheres,
            rest,
            rest_bounds,
            rest_cylinder,
            rest_lipschitz,
            beside_planes: b.beside,
        })
    }
}

/// The exact spheres among `exact` in a BVH (each with its tree order), or `None` when they are
/// fewer than [`BVH_MIN`]; with the other exact children.
fn split_spheres(exact: Vec<Analytic>) -> (Option<SphereBvh>, Vec<Analytic>) {
    let mut balls = Vec::new();
    let mut others = Vec::new();
    for (order, a) in exact.iter().enumerate() {
        match a.shape {
            Shape::Sphere { centre, radius } => balls.push(Ball {
                centre,
                radius,
                material: a.material,
                order: order as u32,
            }),
            _ => others.push(*a),
        }
    }
    if balls.len() < BVH_MIN {
        return (None, exact);
    }
    (Some(SphereBvh::new(balls)), others)
}

fn inv(lipschitz_on: bool, l: f64) -> f64 {
    if lipschitz_on { 1.0 / l } else { 1.0 }
}

/// The box of the rest's surface: the analysis of the tree without its exact children, grown by
/// `1e-4 · (|eye| + scale + far)` as [`cull::ray_bounds`] grows the scene's; with the cylinder
/// of a rest that is one twist or bend, grown as much.
fn rest_box(scene: &Scene) -> Option<(Aabb, Option<Cylinder>)> {
    let root = rest_node(&scene.root)?;
    let mut rest = scene.clone();
    rest.root = root;
    let analysis = rest.analyse();
    let b = analysis.root().bounds;
    let finite = (0..3).any(|i| b.min[i].is_finite() || b.max[i].is_finite());
    if !finite {
        return None;
    }
    let scale = cull::capped(b.min)
        .abs()
        .max(cull::capped(b.max).abs())
        .max_element()
        .min(crate::plan::BIG);
    let magnitude = scene.camera.eye.abs().max_element() + scale + scene.settings.far;
    let grow = 1e-4 * magnitude;
    Some((
        b.expand(grow),
        Cylinder::of_rest(&rest.root, &analysis, grow),
    ))
}

/// The tree without the children the plan intersects exactly (`None` when nothing is left).
fn rest_node(n: &Node) -> Option<Node> {
    let wrap =
        |child: &Node, f: &dyn Fn(Box<Node>) -> Node| rest_node(child).map(|c| f(Box::new(c)));
    match n {
        Node::Union(children) => {
            let kept: Vec<Node> = children.iter().filter_map(rest_node).collect();
            (!kept.is_empty()).then_some(Node::Union(kept))
        }
        Node::Translate { offset, child } => wrap(child, &|c| Node::Translate {
            offset: *offset,
            child: c,
        }),
        Node::Rotate {
            axis,
            degrees,
            child,
        } => wrap(child, &|c| Node::Rotate {
            axis: *axis,
            degrees: *degrees,
            child: c,
        }),
        Node::Scale { factor, child } => wrap(child, &|c| Node::Scale {
            factor: *factor,
            child: c,
        }),
        Node::Material { material, child } => wrap(child, &|c| Node::Material {
            material: material.clone(),
            child: c,
        }),
        Node::Round { radius, child } if *radius == 0.0 => wrap(child, &|c| Node::Round {
            radius: 0.0,
            child: c,
        }),
        other => shape(other, 0)
            .is_none_or(|(s, _)| s.size() > MAX_EXACT_SIZE)
            .then(|| other.clone()),
    }
}

/// The exact shape of a top child in its parent's space, and the pre-order offset of its
/// primitive leaf, if it has one.
fn shape(n: &Node, index: usize) -> Option<(Shape, usize)> {
    match n {
        Node::Sphere { radius } => Some((
            Shape::Sphere {
                centre: DVec3::ZERO,
                radius: *radius,
            },
            index,
        )),
        Node::Cuboid { half, rounding } if *rounding == 0.0 => Some((
            Shape::Cuboid {
                centre: DVec3::ZERO,
                rows: [DVec3::X, DVec3::Y, DVec3::Z],
                half: *half,
            },
            index,
        )),
        Node::Plane { normal, offset } => Some((
            Shape::Plane {
                normal: normal.normalize(),
                offset: *offset,
            },
            index,
        )),
        Node::Material { child, .. } => shape(child, index + 1),
        Node::Union(c) if c.len() == 1 => shape(&c[0], index + 1),
        Node::Translate { offset, child } => {
            shape(child, index + 1).map(|(s, i)| (s.translated(*offset), i))
        }
        Node::Rotate {
            axis,
            degrees,
            child,
        } => shape(child, index + 1)
            .map(|(s, i)| (s.rotated(inverse_rotation_rows(*axis, *degrees)), i)),
        Node::Scale { factor, child } => {
            shape(child, index + 1).map(|(s, i)| (s.scaled(*factor), i))
        }
        Node::Round { radius, child } => match shape(child, index + 1)? {
            (Shape::Sphere { centre, radius: r }, i) => Some((
                Shape::Sphere {
                    centre,
                    radius: r + radius,
                },
                i,
            )),
            (Shape::Plane { normal, offset }, i) => Some((
                Shape::Plane {
                    normal,
                    offset: offset - radius,
                },
                i,
            )),
            (s @ Shape::Cuboid { .. }, i) if *radius == 0.0 => Some((s, i)),
            _ => None,
        },
        // Mirrors of centred spheres and axis-aligned boxes leave them as they are.
        Node::Mirror { child, .. } => match shape(child, index + 1)? {
            (s @ Shape::Sphere { centre, .. }, i) if centre == DVec3::ZERO => Some((s, i)),
            (s @ Shape::Cuboid { centre, rows, .. }, i)
                if centre == DVec3::ZERO && rows == [DVec3::X, DVec3::Y, DVec3::Z] =>
            {
                Some((s, i))
            }
            _ => None,
        },
        _ => None,
    }
}

/// The transforms from a top child's space to the world, innermost last.
#[derive(Debug, Clone, Copy)]
enum Step {
    Translate(DVec3),
    /// The inverse rotation's rows, with the axis and angle.
    Rotate([DVec3; 3], DVec3, f64),
    Scale(f64),
}

struct Builder<'a> {
    analysis: &'a Analysis,
    bounds: &'a [Option<LowerBound>],
    lipschitz: bool,
    analytic: Vec<Analytic>,
    unions: BTreeMap<usize, TopUnion>,
    /// Top children met.
    top: usize,
    /// The largest Lipschitz bound of a marched child.
    marched_l: f64,
    /// The box of the top children met that are not exact planes.
    beside: Beside,
}

impl Builder<'_> {
    /// Visits the top node `n` at pre-order `index` under the transforms `chain` (outermost
    /// first); returns whether anything of it is left to march.
    fn visit(&mut self, n: &Node, index: usize, chain: Vec<Step>) -> bool {
        let push = |step: Step, child: &Node, me: &mut Self| {
            let mut c = chain.clone();
            c.push(step);
            me.visit(child, index + 1, c)
        };
        match n {
            Node::Union(children) if children.len() > 1 => self.union(children, index, &chain),
            Node::Union(children) => self.visit(&children[0], index + 1, chain),
            Node::Material { child, .. } => self.visit(child, index + 1, chain),
            // Rounding by 0 changes no distance (a relation of the oracle checks that).
            Node::Round { radius, child } if *radius == 0.0 => self.visit(child, index + 1, chain),
            Node::Translate { offset, child } => push(Step::Translate(*offset), child, self),
            Node::Rotate {
                axis,
                degrees,
                child,
            } => push(
                Step::Rotate(inverse_rotation_rows(*axis, *degrees), *axis, *degrees),
                child,
                self,
            ),
            Node::Scale { factor, child } => push(Step::Scale(*factor), child, self),
            leaf => {
                self.top += 1;
                let exact = shape(leaf, index).filter(|(s, _)| s.size() <= MAX_EXACT_SIZE);
                if !matches!(exact, Some((Shape::Plane { .. }, _))) {
                    self.beside = self.beside.with(self.bounds[index], &chain);
                }
                match exact {
                    Some((s, at)) => {
                        let world = chain.iter().rev().fold(s, |s, step| match *step {
                            Step::Translate(o) => s.translated(o),
                            Step::Rotate(r, ..) => s.rotated(r),
                            Step::Scale(f) => s.scaled(f),
                        });
                        self.analytic.push(Analytic {
                            shape: world,
                            material: self.analysis.nodes[at].material,
                        });
                        false
                    }
                    None => {
                        let l = if self.lipschitz {
                            self.analysis.nodes[index].lipschitz
                        } else {
                            1.0
                        };
                        self.marched_l = self.marched_l.max(l);
                        true
                    }
                }
            }
        }
    }

    /// A top union: its children visited, the marched ones planned.
    fn union(&mut self, children: &[Node], index: usize, chain: &[Step]) -> bool {
        let indices = cull::child_indices(children, index);
        let mut cheap = Vec::new();
        let mut costly = Vec::new();
        for (position, (child, &node)) in children.iter().zip(&indices).enumerate() {
            let nested = has_top_union(child);
            if !self.visit(child, node, chain.to_vec()) {
                continue;
            }
            let l = if self.lipschitz && !nested {
                self.analysis.nodes[node].lipschitz
            } else {
                1.0
            };
            let guard = if nested || cull::single(child, node).is_some() {
                None
            } else {
                self.bounds[node]
            };
            let c = MarchChild {
                position,
                node,
                inv_lipschitz: 1.0 / l,
                lipschitz: l,
                guard,
            };
            if guard.is_some() {
                costly.push(c);
            } else {
                cheap.push(c);
            }
        }
        if cheap.is_empty() && costly.is_empty() {
            return false;
        }
        let scale = costly
            .iter()
            .skip(usize::from(cheap.is_empty()))
            .filter_map(|c| c.guard)
            .map(|g| g.scale())
            .fold(0.0, f64::max);
        cheap.extend(costly);
        // The first child evaluated meets no best distance yet: a guard could never skip it.
        cheap[0].guard = None;
        let first_mat = self.analysis.nodes[cull::first_leaf(&children[0], index + 1)].material;
        self.unions.insert(
            index,
            TopUnion {
                children: cheap,
                scale,
                first_mat,
            },
        );
        true
    }
}

/// True when the top below `n` (through transforms and materials) reaches a union of several
/// children.
fn has_top_union(n: &Node) -> bool {
    match n {
        Node::Union(c) if c.len() > 1 => true,
        Node::Union(c) => has_top_union(&c[0]),
        Node::Material { child, .. }
        | Node::Translate { child, .. }
        | Node::Rotate { child, .. }
        | Node::Scale { child, .. } => has_top_union(child),
        Node::Round { radius, child } if *radius == 0.0 => has_top_union(child),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_intersects_its_floor_exactly_and_marches_the_rest() {
        let scene = Scene::seed();
        let plan = MarchPlan::new(&scene, &scene.analyse(), Algorithm::SceneAware).unwrap();
        assert_eq!(plan.analytic.len(), 3, "{:?}", plan.analytic);
        let Rest::Unions(unions) = &plan.rest else {
            panic!("{:?}", plan.rest)
        };
        let root = &unions[&0];
        assert_eq!(root.children.len(), 1, "{root:?}");
        assert!((root.children[0].lipschitz - scene.analyse().lipschitz()).abs() < 1e-12);
        let b = plan.rest_bounds.unwrap();
        assert!(b.min.y > -0.02 && b.max.y < 3.1, "{b:?}");
        assert_eq!(
            MarchPlan::new(&scene, &scene.analyse(), Algorithm::Naive),
            None
        );
    }

    #[test]
    fn identity_wrappers_leave_the_shapes_as_they_are() {
        let s = shape(&Node::Sphere { radius: 0.5 }, 0)
            .unwrap()
            .0
            .translated(DVec3::new(1.0, 2.0, 3.0));
        let wrapped = s
            .rotated(inverse_rotation_rows(DVec3::new(0.3, 0.4, 0.5), 0.0))
            .scaled(1.0)
            .translated(DVec3::ZERO);
        assert_eq!(s, wrapped);
    }
}
