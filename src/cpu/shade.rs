//! Marching, normals, ambient occlusion, soft shadows and shading of the CPU reference. The GLSL
//! kernel (`shaders/lib/march.glsl`, `shaders/shade.glsl`) follows these in the same order.

use super::analytic::{ExactHit, Surface};
use super::program::{CRest, Program};
use super::sdf::{Sample, eval};
use crate::frame::Outcome;
use crate::plan::march::Algorithm;
use crate::plan::view::View;
use crate::precision::Precision;
use crate::precision::real::{Real, clamp};
use crate::precision::vec3::V3;
use crate::scene::numerics::{effective_epsilons, normal_noise};
use crate::scene::{Analysis, Background, CheckerAxes, Light, NormalMethod, Scene};

/// A material in the marcher's precision.
#[derive(Debug, Clone)]
pub struct CMaterial<T> {
    color: V3<T>,
    specular_power: T,
    gloss: T,
    checker: Option<(V3<T>, T, CheckerAxes)>,
}

/// A light in the marcher's precision: position or (for directional lights) the unit direction
/// towards the light.
#[derive(Debug, Clone)]
struct CLight<T> {
    directional: bool,
    pos_or_dir: V3<T>,
    radiance: V3<T>,
}

/// Everything the per-pixel code needs, converted once per render.
#[derive(Debug, Clone)]
pub struct Shader<T> {
    program: Program<T>,
    materials: Vec<CMaterial<T>>,
    lights: Vec<CLight<T>>,
    background: (V3<T>, V3<T>),
    ambient: V3<T>,
    eye: V3<T>,
    forward: V3<T>,
    right: V3<T>,
    up: V3<T>,
    u_scale: T,
    v_scale: T,
    inv_width: T,
    inv_height: T,
    max_steps: u32,
    eps_rel: T,
    eps_floor: T,
    far: T,
    normal_eps: T,
    normal_noise_abs: T,
    normal_noise_rel: T,
    normals: NormalMethod,
    ao: Option<(u32, T, T)>,
    shadows: Option<(T, u32)>,
    inv_lipschitz: T,
    relaxation: T,
}

/// How the march of one ray ended, with what the stability report counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchEnd<T> {
    /// Distance along the ray where the march ended.
    pub t: T,
    /// Steps taken.
    pub steps: u32,
    /// How the ray ended.
    pub outcome: Outcome,
    /// Material id of the last sample.
    pub mat: u32,
    /// Overshoots: samples after a step (not the first, at the ray origin) whose scaled distance
    /// is below `-epsilon(t)`, i.e. the step landed inside a surface by more than the hit
    /// epsilon. A Lipschitz-safe march has none.
    pub overshoots: u32,
    /// The exact surface of a hit the scene-aware plan found in closed form (`None` for a hit
    /// of the march, and for every other end): shaded with that surface's own normal.
    pub exact: Option<Surface>,
}

/// Per-pixel diagnostics of the stability report (also produced by the diagnostic GPU kernel,
/// [`crate::codegen::Kernel::with_diagnostics`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PixelDiagnostics {
    /// Overshooting steps of the primary ray ([`MarchEnd::overshoots`]).
    pub overshoots: u32,
    /// True when the normal estimate was degenerate (zero, infinite or NaN gradient) and the
    /// fallback normal was used.
    pub normal_fallback: bool,
}

/// The result of one primary ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelResult {
    /// Linear RGB.
    pub rgb: [f32; 3],
    /// Distance along the ray where the march ended.
    pub t: f32,
    /// World-space unit normal of the shaded hit (zeros on a miss).
    pub normal: [f32; 3],
    /// Marching steps taken.
    pub steps: u32,
    /// Material id of the hit (or [`crate::frame::NO_MATERIAL`]).
    pub material: u32,
    /// How the ray ended.
    pub outcome: Outcome,
}

impl<T: Real> Shader<T> {
    /// Prepares a scene for rendering at a size, primary rays traced by
    /// [`Algorithm::SceneAware`].
    pub fn new(scene: &Scene, analysis: &Analysis, width: u32, height: u32) -> Self {
        Self::with_algorithm(scene, analysis, width, height, Algorithm::SceneAware)
    }

    /// [`Shader::new`] with primary rays traced by `algorithm` ([`crate::plan::march`]).
    pub fn with_algorithm(
        scene: &Scene,
        analysis: &Analysis,
        width: u32,
        height: u32,
        algorithm: Algorithm,
    ) -> Self {
        let view = View::new(&scene.camera, width, height);
        let s = &scene.settings;
        let precision = if std::mem::size_of::<T>() == 4 {
            Precision::F32
        } else {
            Precision::F64
        };
        // The settings' epsilons, raised to what this precision resolves (scene::numerics).
        let eps = effective_epsilons(scene, analysis, precision);
        let (noise_abs, noise_rel) = normal_noise(scene, analysis, precision);
        let materials = analysis
            .materials
            .materials
            .iter()
            .map(|m| CMaterial {
                color: V3::of(m.color),
                specular_power: T::of(m.specular_power),
                gloss: T::of(m.gloss),
                checker: m
                    .checker
                    .as_ref()
                    .map(|c| (V3::of(c.color), T::of(1.0 / c.cell), c.axes)),
            })
            .collect();
        let lights = scene
            .lights
            .iter()
            .map(|l| match l {
                Light::Point {
                    position,
                    color,
                    intensity,
                } => CLight {
                    directional: false,
                    pos_or_dir: V3::of(*position),
                    radiance: V3::of(*color * *intensity),
                },
                Light::Directional {
                    direction,
                    color,
                    intensity,
                } => CLight {
                    directional: true,
                    pos_or_dir: V3::of(-direction.normalize()),
                    radiance: V3::of(*color * *intensity),
                },
            })
            .collect();
        let background = match &scene.background {
            Background::Color(c) => (V3::of(*c), V3::of(*c)),
            Background::Gradient { top, bottom } => (V3::of(*top), V3::of(*bottom)),
        };
        Shader {
            program: Program::with_algorithm(scene, analysis, algorithm),
            materials,
            lights,
            background,
            ambient: V3::of(scene.ambient),
            eye: V3::of(view.eye),
            forward: V3::of(view.forward),
            right: V3::of(view.right),
            up: V3::of(view.up),
            // Computed in T from the image size, as the kernel does from its push constants.
            u_scale: T::of(view.tan_half) * T::of(f64::from(width)) / T::of(f64::from(height)),
            v_scale: T::of(view.tan_half),
            inv_width: T::one() / T::of(f64::from(width)),
            inv_height: T::one() / T::of(f64::from(height)),
            max_steps: s.max_steps,
            eps_rel: T::of(eps.rel),
            eps_floor: T::of(eps.floor),
            far: T::of(s.far),
            normal_eps: T::of(s.normal_epsilon),
            normal_noise_abs: T::of(noise_abs),
            normal_noise_rel: T::of(noise_rel),
            normals: s.normals,
            ao: s
                .ao
                .as_ref()
                .map(|a| (a.samples, T::of(a.spacing), T::of(a.strength))),
            shadows: s
                .shadows
                .as_ref()
                .map(|sh| (T::of(sh.hardness), sh.max_steps)),
            inv_lipschitz: if s.lipschitz {
                T::of(1.0 / analysis.lipschitz())
            } else {
                T::one()
            },
            relaxation: T::of(s.relaxation),
        }
    }

    /// The scene's distance at a world point.
    pub fn map(&self, p: V3<T>) -> Sample<T> {
        eval(&self.program.root, p)
    }

    /// The scene model's field at a world point: [`Shader::map`] without the warps' far fields
    /// (which bound the distance for marching but rescale the values away from the surfaces),
    /// the `f` of the documented lighting model (`oracle::shade`) that ambient occlusion reads.
    pub fn model_map(&self, p: V3<T>) -> Sample<T> {
        eval(self.program.model.as_ref().unwrap_or(&self.program.root), p)
    }

    /// The hit epsilon at distance t: `max(floor, rel · t)`.
    pub fn epsilon(&self, t: T) -> T {
        self.eps_floor.max(self.eps_rel * t)
    }

    /// The primary ray direction through the centre of pixel (x, y).
    pub fn ray_dir(&self, x: u32, y: u32) -> V3<T> {
        let two = T::of(2.0);
        let half = T::of(0.5);
        let u = (two * (T::of(f64::from(x)) + half) * self.inv_width - T::one()) * self.u_scale;
        let v = (T::one() - two * (T::of(f64::from(y)) + half) * self.inv_height) * self.v_scale;
        (self.forward + self.right * u + self.up * v).normalize()
    }

    /// Sphere-traces a ray; returns (t, steps, outcome, material of the last sample).
    /// With relaxation ω > 1 this is Keinert et al.'s over-relaxed tracing with its fallback.
    pub fn march(&self, ro: V3<T>, rd: V3<T>) -> (T, u32, Outcome, u32) {
        let m = self.march_diagnostic(ro, rd);
        (m.t, m.steps, m.outcome, m.mat)
    }

    /// [`Shader::march`], also counting overshooting steps ([`MarchEnd::overshoots`]).
    pub fn march_diagnostic(&self, ro: V3<T>, rd: V3<T>) -> MarchEnd<T> {
        self.march_within(ro, rd, self.far)
    }

    /// [`Shader::march_diagnostic`] that ends the ray as a miss (`Far`) once `t` passes `limit`
    /// (at most the far plane): where a primary ray leaves the scene's bounds
    /// ([`super::program::Program::ray_limit`]).
    pub fn march_within(&self, ro: V3<T>, rd: V3<T>, limit: T) -> MarchEnd<T> {
        self.march_span(
            ro,
            rd,
            T::zero(),
            limit,
            &|q| self.map(q),
            self.inv_lipschitz,
        )
    }

    /// The march of `march_within` from `t0`, sampling `field` scaled by `scale`.
    fn march_span(
        &self,
        ro: V3<T>,
        rd: V3<T>,
        t0: T,
        limit: T,
        field: &dyn Fn(V3<T>) -> Sample<T>,
        scale: T,
    ) -> MarchEnd<T> {
        let zero = T::zero();
        let mut t = t0;
        let mut omega = self.relaxation;
        let mut prev_radius = zero;
        let mut step = zero;
        let mut overshoots = 0;
        let end = |t, steps, outcome, mat, overshoots| MarchEnd {
            t,
            steps,
            outcome,
            mat,
            overshoots,
            exact: None,
        };
        for i in 0..self.max_steps {
            let sample = field(ro + rd * t);
            let d = sample.d * scale;
            let eps = self.epsilon(t);
            if i > 0 && d < -eps {
                overshoots += 1;
            }
            let radius = d.abs();
            let fail = omega > T::one() && radius + prev_radius < step;
            if fail {
                step = step - omega * step;
                omega = T::one();
            } else {
                if d < eps {
                    return end(t, i + 1, Outcome::Hit, sample.mat, overshoots);
                }
                step = d * omega;
                // A relaxed step that passes the limit may have jumped over a surface, and no
                // sample beyond the limit checks it: take the plain step d instead (what ω = 1
                // takes from here), so the ray ends as a miss only when that one passes it too.
                if omega > T::one() && t + step > limit {
                    step = d;
                }
            }
            prev_radius = radius;
            t = t + step;
            if t > limit {
                return end(t, i + 1, Outcome::Far, sample.mat, overshoots);
            }
            if t.is_nan() {
                // A NaN distance: stop with a defined result.
                return end(zero, i + 1, Outcome::MaxSteps, sample.mat, overshoots);
            }
        }
        end(t, self.max_steps, Outcome::MaxSteps, 0, overshoots)
    }

    /// How a primary ray from `ro` ends: with the scene-aware plan ([`crate::plan::march`]) the
    /// nearest exact intersection and a march of the rest within its bounds up to it, else the
    /// naive march: rays that miss the scene's bounds are not marched, the others only until
    /// they leave them (`cull::ray_bounds`). `march_primary` in the kernel.
    pub fn march_primary(&self, ro: V3<T>, rd: V3<T>) -> MarchEnd<T> {
        let miss = MarchEnd {
            t: self.far,
            steps: 0,
            outcome: Outcome::Far,
            mat: 0,
            overshoots: 0,
            exact: None,
        };
        let widen = T::of(1.001);
        let Some(plan) = &self.program.march else {
            let reach = self.epsilon(self.far) / self.inv_lipschitz;
            return match self.program.ray_limit(ro, rd, self.far, reach) {
                None => miss,
                Some(limit) => self.march_within(ro, rd, limit),
            };
        };
        let eps0 = self.epsilon(T::zero());
        let mut exact: Option<ExactHit<T>> = None;
        for (i, (shape, mat)) in plan.analytic.iter().enumerate() {
            if let Some(t) = super::analytic::intersect(shape, ro, rd, eps0) {
                if t <= self.far && exact.is_none_or(|h| t < h.t) {
                    exact = Some(ExactHit {
                        t,
                        mat: *mat,
                        surface: Surface::Analytic(i),
                    });
                }
            }
        }
        if let Some(s) = &plan.spheres {
            exact = s.nearest(ro, rd, eps0, self.far, exact);
        }
        // An exact hit counts its intersection as one step (so 0 steps means not marched).
        let hit = |h: ExactHit<T>, steps: u32| MarchEnd {
            t: h.t,
            steps: steps + 1,
            outcome: Outcome::Hit,
            mat: h.mat,
            overshoots: 0,
            exact: Some(h.surface),
        };
        let limit = exact.map_or(self.far, |h| h.t);
        let (field, scale): (&dyn Fn(V3<T>) -> Sample<T>, T) = match &plan.rest {
            CRest::Empty => return exact.map_or(miss, |e| hit(e, 0)),
            CRest::Field(inv) => (&|q| self.map(q), *inv),
            CRest::Tree(root) => (&|q| eval(root, q), T::one()),
        };
        let (t0, t1) = match plan.bounds {
            None => (T::zero(), limit),
            Some((lo, hi)) => {
                let reach = self.epsilon(self.far) * plan.lipschitz;
                let span = super::slab::ray_box_span(ro, rd, lo, hi, limit * widen, reach * widen);
                let clipped = match (&plan.cylinder, span) {
                    (Some(c), Some(s)) => {
                        super::slab::ray_cylinder_clip(ro, rd, c, reach * widen, s)
                    }
                    _ => span,
                };
                match clipped {
                    None => return exact.map_or(miss, |e| hit(e, 0)),
                    Some((t0, t1)) => (t0, t1.min(limit)),
                }
            }
        };
        let m = self.march_span(ro, rd, t0, t1, field, scale);
        match exact {
            Some(e) if m.outcome == Outcome::Far => MarchEnd {
                overshoots: m.overshoots,
                ..hit(e, m.steps)
            },
            _ => m,
        }
    }

    /// The normal of an exact surface at its point `p` ([`super::analytic::CShape::normal`]; a
    /// wall sphere's `(p − c) / |p − c|`), `None` where that is degenerate.
    pub fn exact_normal(&self, surface: Surface, p: V3<T>) -> Option<V3<T>> {
        let plan = self.program.march.as_ref()?;
        match surface {
            Surface::Analytic(i) => plan.analytic.get(i)?.0.normal(p),
            Surface::Ball(i) => {
                let b = plan.spheres.as_ref()?.balls.get(i)?;
                super::analytic::sphere_normal(p, b.c)
            }
        }
    }

    /// The surface normal at p (finite differences with offset e); degenerate gradients fall back
    /// to `fallback` (the reversed ray direction): zero, infinite or NaN ones, and those within
    /// rounding noise (length not above `noise_abs + noise_rel · m`, m the largest sampled
    /// |distance|; [`crate::scene::numerics::normal_noise`]).
    pub fn normal(&self, p: V3<T>, e: T, fallback: V3<T>) -> V3<T> {
        self.normal_checked(p, e, fallback).0
    }

    /// [`Shader::normal`], also saying whether the fallback was used.
    pub fn normal_checked(&self, p: V3<T>, e: T, fallback: V3<T>) -> (V3<T>, bool) {
        let (g, m) = match self.normals {
            NormalMethod::Central => {
                let ex = V3::new(e, T::zero(), T::zero());
                let ey = V3::new(T::zero(), e, T::zero());
                let ez = V3::new(T::zero(), T::zero(), e);
                let (xp, xm) = (self.map(p + ex).d, self.map(p - ex).d);
                let (yp, ym) = (self.map(p + ey).d, self.map(p - ey).d);
                let (zp, zm) = (self.map(p + ez).d, self.map(p - ez).d);
                let m = xp
                    .abs()
                    .max(xm.abs())
                    .max(yp.abs())
                    .max(ym.abs())
                    .max(zp.abs())
                    .max(zm.abs());
                (V3::new(xp - xm, yp - ym, zp - zm), m)
            }
            NormalMethod::Tetrahedron => {
                let one = T::one();
                let k0 = V3::new(one, -one, -one);
                let k1 = V3::new(-one, -one, one);
                let k2 = V3::new(-one, one, -one);
                let k3 = V3::new(one, one, one);
                let d0 = self.map(p + k0 * e).d;
                let d1 = self.map(p + k1 * e).d;
                let d2 = self.map(p + k2 * e).d;
                let d3 = self.map(p + k3 * e).d;
                let m = d0.abs().max(d1.abs()).max(d2.abs()).max(d3.abs());
                (k0 * d0 + k1 * d1 + k2 * d2 + k3 * d3, m)
            }
        };
        let len2 = g.dot(g);
        let noise = self.normal_noise_abs + self.normal_noise_rel * m;
        if len2 > T::min_positive_value() && len2 > noise * noise && len2.is_finite() {
            (g * (T::one() / len2.sqrt()), false)
        } else {
            (fallback, true)
        }
    }

    /// The seed's ambient occlusion: `1 - strength · Σ (h_i - f(p + n h_i)) / 2^i`, clamped, on
    /// the model's field `f` ([`Shader::model_map`]).
    pub fn ambient_occlusion(&self, p: V3<T>, n: V3<T>) -> T {
        let Some((samples, spacing, strength)) = self.ao else {
            return T::one();
        };
        let mut occ = T::zero();
        let mut w = T::one();
        for i in 1..=samples {
            let h = spacing * T::of(f64::from(i));
            let d = self.model_map(p + n * h).d;
            occ = occ + (h - d) * w;
            w = w * T::of(0.5);
        }
        clamp(T::one() - strength * occ, T::zero(), T::one())
    }

    /// Soft shadow factor towards a light (1 = lit), marching from p along l up to `max_t`: the
    /// penumbra `hardness · d / t` on the distance itself (the model's `f`, not divided by the
    /// Lipschitz bound), each step `d / L` (at least the epsilon) on the field with its far
    /// fields, so that no step passes an occluder; ended where the scene-aware plan shows that
    /// no later sample can lower the penumbra ([`crate::plan::shadow`]).
    pub fn soft_shadow(&self, p: V3<T>, l: V3<T>, start: T, max_t: T) -> T {
        self.soft_shadow_samples(p, l, start, max_t, true).0
    }

    /// [`Shader::soft_shadow`] with the number of samples taken; with `exit` false the march
    /// goes on past the plan's end (as the naive algorithm's does), which must give the same
    /// bits.
    pub fn soft_shadow_samples(
        &self,
        p: V3<T>,
        l: V3<T>,
        start: T,
        max_t: T,
        exit: bool,
    ) -> (T, u32) {
        let Some((hardness, steps)) = self.shadows else {
            return (T::one(), 0);
        };
        let plan = self
            .program
            .march
            .as_ref()
            .and_then(|m| m.shadow.as_ref())
            .filter(|_| exit);
        let mut res = T::one();
        let mut t = start;
        let mut taken = 0;
        for _ in 0..steps {
            let q = p + l * t;
            let d = self.map(q).d;
            taken += 1;
            res = res.min(hardness * d / t);
            if res < T::of(1e-3) || t > max_t {
                break;
            }
            if plan.is_some_and(|s| s.clear(q, l, t, res, hardness)) {
                break;
            }
            t = t + (d * self.inv_lipschitz).max(self.epsilon(t));
        }
        (clamp(res, T::zero(), T::one()), taken)
    }

    /// The albedo of a material at a world point (checker pattern applied).
    pub fn albedo(&self, mat: u32, p: V3<T>) -> V3<T> {
        let m = &self.materials[mat as usize];
        match &m.checker {
            None => m.color,
            Some((c2, inv_cell, axes)) => {
                let fx = (p.x * *inv_cell).floor();
                let fy = (p.y * *inv_cell).floor();
                let fz = (p.z * *inv_cell).floor();
                let sum = match axes {
                    CheckerAxes::XZ => fx + fz,
                    CheckerAxes::XY => fx + fy,
                    CheckerAxes::YZ => fy + fz,
                    CheckerAxes::XYZ => fx + fy + fz,
                };
                let half = T::of(0.5);
                let odd = sum * half - (sum * half).floor() > T::of(0.25);
                if odd { *c2 } else { m.color }
            }
        }
    }

    /// Background radiance for a ray direction.
    pub fn background(&self, rd: V3<T>) -> V3<T> {
        let h = T::of(0.5) + T::of(0.5) * rd.y;
        self.background.1 * (T::one() - h) + self.background.0 * h
    }

    /// Shades a hit point: `(ambient · albedo + Σ lights (albedo · n·l + gloss · spec^power) ·
    /// shadow) · ao`, the seed's model with the AO factor over everything.
    pub fn shade(&self, p: V3<T>, n: V3<T>, rd: V3<T>, mat: u32, t: T) -> V3<T> {
        let zero = T::zero();
        let m = &self.materials[mat as usize];
        let albedo = self.albedo(mat, p);
        let mut col = self.ambient.mul_v(albedo);
        let shadow_start = T::of(10.0) * self.epsilon(t);
        for l in &self.lights {
            let (ldir, ldist) = if l.directional {
                (l.pos_or_dir, self.far)
            } else {
                let to = l.pos_or_dir - p;
                let dist = to.length();
                (to * (T::one() / dist), dist)
            };
            let ndl = n.dot(ldir);
            if ndl > zero {
                let sh = self.soft_shadow(p, ldir, shadow_start, ldist);
                let two = T::of(2.0);
                let r = n * (two * ndl) - ldir;
                let spec = r.dot(-rd).max(zero).powf(m.specular_power) * m.gloss;
                let lit = albedo * ndl + V3::splat(spec);
                col = col + l.radiance.mul_v(lit) * sh;
            }
        }
        col * self.ambient_occlusion(p, n)
    }

    /// Renders the pixel (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> PixelResult {
        self.pixel_diagnostic(x, y).0
    }

    /// [`Shader::pixel`] with the pixel's diagnostics.
    pub fn pixel_diagnostic(&self, x: u32, y: u32) -> (PixelResult, PixelDiagnostics) {
        let rd = self.ray_dir(x, y);
        let m = self.march_primary(self.eye, rd);
        let (t, steps, outcome, mat) = (m.t, m.steps, m.outcome, m.mat);
        let mut diag = PixelDiagnostics {
            overshoots: m.overshoots,
            normal_fallback: false,
        };
        let (rgb, material, normal) = if outcome == Outcome::Hit {
            let p = self.eye + rd * t;
            // An exact hit takes its surface's own normal; the march's, the field's.
            let (n, fell_back) = match m.exact {
                Some(surface) => self
                    .exact_normal(surface, p)
                    .map_or((-rd, true), |n| (n, false)),
                None => self.normal_checked(p, self.normal_eps.max(self.epsilon(t)), -rd),
            };
            diag.normal_fallback = fell_back;
            let normal = [n.x.f32(), n.y.f32(), n.z.f32()];
            (self.shade(p, n, rd, mat, t), mat, normal)
        } else {
            (self.background(rd), crate::frame::NO_MATERIAL, [0.0; 3])
        };
        let result = PixelResult {
            rgb: [rgb.x.f32(), rgb.y.f32(), rgb.z.f32()],
            t: t.f32(),
            normal,
            steps,
            material,
            outcome,
        };
        (result, diag)
    }
}
