//! The lowered scene for the CPU reference: the tree of [`crate::plan::lower`] in the marcher's
//! precision (and, where a warp has a far field, the model's field without it), the ray bounds
//! and the scene-aware plan of primary rays. Built once per render.

use super::analytic::CShape;
use super::shadow::ShadowExit;
use super::slab::CCylinder;
use super::spheres::Spheres;
use crate::plan::cull;
use crate::plan::lower::Lowering;
use crate::plan::march::{Algorithm, MarchPlan, Rest};
use crate::plan::shadow::ShadowPlan;
use crate::plan::tree::LNode;
use crate::precision::real::Real;
use crate::precision::vec3::V3;
use crate::scene::{Analysis, Scene};

/// What the march of a primary ray evaluates besides the exact intersections.
#[derive(Debug, Clone)]
pub enum CRest<T> {
    /// Nothing.
    Empty,
    /// The whole field times `1 / L`.
    Field(T),
    /// The tree with [`crate::plan::tree::Op::MarchUnion`]s at its top.
    Tree(LNode<T>),
}

/// The scene-aware plan of primary rays ([`crate::plan::march::MarchPlan`]) lowered.
#[derive(Debug, Clone)]
pub struct MarchProgram<T> {
    /// Exact intersections with their material ids (unrolled).
    pub analytic: Vec<(CShape<T>, u32)>,
    /// The exact spheres walked through their BVH after them.
    pub spheres: Option<Spheres<T>>,
    /// What is marched.
    pub rest: CRest<T>,
    /// The rest's box, capped at [`crate::plan::BIG`].
    pub bounds: Option<(V3<T>, V3<T>)>,
    /// The cylinder of a twisted or bent rest ([`MarchPlan::rest_cylinder`]).
    pub cylinder: Option<CCylinder<T>>,
    /// The largest Lipschitz bound of the rest.
    pub lipschitz: T,
    /// Where a soft shadow that has left the scene ends ([`crate::plan::shadow`]).
    pub shadow: Option<ShadowExit<T>>,
}

/// The lowered scene tree.
#[derive(Debug, Clone)]
pub struct Program<T> {
    /// Root node.
    pub root: LNode<T>,
    /// The tree without the warps' far fields: the scene model's field, which ambient
    /// occlusion reads (`None`: the same as `root`).
    pub model: Option<LNode<T>>,
    /// The box primary rays must touch to be marched ([`cull::ray_bounds`]), capped at
    /// [`crate::plan::BIG`].
    pub ray_bounds: Option<(V3<T>, V3<T>)>,
    /// The scene-aware plan of primary rays; `None`: they are marched naively.
    pub march: Option<MarchProgram<T>>,
}

impl<T: Real> Program<T> {
    /// Lowers a scene with its analysis (culled unions when `scene.settings.culling`), primary
    /// rays planned by [`Algorithm::SceneAware`].
    pub fn new(scene: &Scene, analysis: &Analysis) -> Self {
        Self::with_algorithm(scene, analysis, Algorithm::SceneAware)
    }

    /// [`Program::new`] with primary rays traced by `algorithm`.
    pub fn with_algorithm(scene: &Scene, analysis: &Analysis, algorithm: Algorithm) -> Self {
        let bounds = if scene.settings.culling {
            Some(cull::lower_bounds(&scene.root, analysis))
        } else {
            None
        };
        let lowering = Lowering {
            analysis,
            bounds: bounds.as_deref(),
            top: None,
            far_fields: true,
            precision: T::PRECISION,
        };
        let root = lowering.lower(&scene.root);
        // The model's field for shading, where a warp has a far field to leave out.
        let model = analysis.nodes.iter().any(|n| n.reach.is_some()).then(|| {
            Lowering {
                far_fields: false,
                ..lowering
            }
            .lower(&scene.root)
        });
        let march = MarchPlan::new(scene, analysis, algorithm).map(|plan| {
            let rest = match &plan.rest {
                Rest::Empty => CRest::Empty,
                Rest::Field { inv_lipschitz } => CRest::Field(T::of(*inv_lipschitz)),
                Rest::Unions(unions) => CRest::Tree(
                    Lowering {
                        top: Some(unions),
                        ..lowering
                    }
                    .lower(&scene.root),
                ),
            };
            MarchProgram {
                analytic: plan
                    .analytic
                    .iter()
                    .map(|a| (CShape::of(&a.shape), a.material))
                    .collect(),
                spheres: plan.spheres.as_ref().map(Spheres::of),
                rest,
                bounds: plan
                    .rest_bounds
                    .map(|b| (V3::of(cull::capped(b.min)), V3::of(cull::capped(b.max)))),
                cylinder: plan.rest_cylinder.as_ref().map(CCylinder::of),
                lipschitz: T::of(plan.rest_lipschitz),
                shadow: ShadowPlan::new(&plan).map(|s| ShadowExit::of(&s)),
            }
        });
        Program {
            root,
            model,
            ray_bounds: bounds
                .as_deref()
                .and_then(|b| cull::ray_bounds(scene, b))
                .map(|b| (V3::of(cull::capped(b.min)), V3::of(cull::capped(b.max)))),
            march,
        }
    }

    /// How far the ray `ro + t·rd` is marched: `None` when its segment `[0, far]` misses the
    /// ray bounds grown by `reach` (the largest distance at which the marcher reports a hit:
    /// `epsilon(far) · L`), so it cannot hit anything and is not marched; else the smaller of
    /// `far` and where it leaves them, beyond which it cannot hit anything either
    /// ([`super::slab::ray_box_exit`]; the box and the far end are widened by 0.1 % of `reach`
    /// and `far`, and the box by [`cull::ray_bounds`]'s margin, against rounding).
    pub fn ray_limit(&self, ro: V3<T>, rd: V3<T>, far: T, reach: T) -> Option<T> {
        let widen = T::of(1.001);
        match &self.ray_bounds {
            None => Some(far),
            Some((lo, hi)) => {
                super::slab::ray_box_exit(ro, rd, *lo, *hi, far * widen, reach * widen)
                    .map(|exit| exit.min(far))
            }
        }
    }
}
