//! The bench's hand-written CPU ports: the bench's scenes written by hand in plain scalar f32
//! Rust, the way a performance-minded engineer would port the hand-written GLSL kernels — the
//! seed as `shaders/bench/optimised_seed.comp` (the floor and the two spheres intersected
//! analytically, only the twisted column marched, within its box and cylinder, by its own
//! Lipschitz bound; the column evaluated in normals and AO only where its box is nearer than
//! the rest), the scaled scenes as `shaders/bench/baseline_spheres.comp` (every sphere in a
//! loop, or from [`super::SPHERE_BVH_FROM`] spheres up the walk of the kernel's [`SphereBvh`];
//! marched only within the wall's box). No tree, no interpretation: constants and straight-line
//! code. The same shading as the CPU reference (`crate::cpu::shade`): ambient, one point light
//! with diffuse and Phong specular, the seed's five-sample ambient occlusion on the model's
//! field, the checker floor, the gradient background; exposure and tone mapping are the
//! frame's, as for every runner. Parallel over rows with rayon, one task a row
//! ([`CpuPort::dispatch`]).

use glam::Vec3;
use rayon::prelude::*;

use crate::frame::{Frame, NO_MATERIAL, Outcome};

use super::{SPHERE_BVH_FROM, SphereBvh, hand_written_spheres};

/// A hand-written scalar CPU port of one of the bench's scenes.
#[derive(Debug, Clone, PartialEq)]
pub enum CpuPort {
    /// The seed scene (`scenes/seed.ron`), as `shaders/bench/optimised_seed.comp`.
    Seed,
    /// A scaled scene ([`super::scaled_scene`]), as `shaders/bench/baseline_spheres.comp`.
    Spheres {
        /// Centre and radius of every sphere.
        spheres: Vec<[f32; 4]>,
        /// The tree the distance walks, as the GLSL kernel's (`None`: every sphere in a loop).
        bvh: Option<SphereBvh>,
        /// Half the wall's depth (the spheres' radius): the box the rays are marched in.
        half_depth: f32,
    },
}

/// The hit epsilon's relative part (the scenes' default settings).
const EPS_REL: f32 = 5e-4;
/// The hit epsilon's floor.
const EPS_FLOOR: f32 = 1e-4;
/// The normals' smallest finite-difference offset.
const NORMAL_EPS: f32 = 1e-3;
/// Steps per ray.
const MAX_STEPS: u32 = 256;
/// The light of both scenes.
const LIGHT_POS: Vec3 = Vec3::new(-4.0, 7.0, -6.0);
/// Ambient light of both scenes.
const AMBIENT: Vec3 = Vec3::splat(0.25);
/// The background gradient's top.
const BG_TOP: Vec3 = Vec3::new(0.35, 0.45, 0.7);
/// The background gradient's bottom.
const BG_BOTTOM: Vec3 = Vec3::new(0.05, 0.05, 0.08);

/// The hit epsilon at distance `t`.
fn epsilon(t: f32) -> f32 {
    EPS_FLOOR.max(EPS_REL * t)
}

/// One pixel's result, as the hand-written kernels write their records.
#[derive(Debug, Clone, Copy)]
struct Px {
    rgb: Vec3,
    t: f32,
    normal: Vec3,
    steps: u32,
    material: u32,
    outcome: Outcome,
}

impl Px {
    /// A ray that hit nothing: the background, as the kernels' miss.
    fn miss(rd: Vec3, t: f32, steps: u32) -> Px {
        Px {
            rgb: BG_BOTTOM.lerp(BG_TOP, 0.5 + 0.5 * rd.y),
            t,
            normal: Vec3::ZERO,
            steps,
            material: NO_MATERIAL,
            outcome: Outcome::Far,
        }
    }
}

/// The pinhole camera of a scene at an image size, as the kernels compute it.
#[derive(Debug, Clone, Copy)]
struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    tan_half: f32,
    size: (f32, f32),
}

impl Camera {
    fn new(eye: Vec3, target: Vec3, fov_degrees: f32, (w, h): (u32, u32)) -> Camera {
        let forward = (target - eye).normalize();
        let right = Vec3::Y.cross(forward).normalize();
        Camera {
            eye,
            forward,
            right,
            up: forward.cross(right),
            tan_half: (fov_degrees.to_radians() * 0.5).tan(),
            size: (w as f32, h as f32),
        }
    }

    /// The unit direction through the centre of pixel (x, y).
    fn ray(&self, x: u32, y: u32) -> Vec3 {
        let (w, h) = self.size;
        let u = (2.0 * (x as f32 + 0.5) / w - 1.0) * self.tan_half * w / h;
        let v = (1.0 - 2.0 * (y as f32 + 0.5) / h) * self.tan_half;
        (self.forward + self.right * u + self.up * v).normalize()
    }
}

/// The span `[t0, t1]` of the ray inside the box `lo..hi` (grown by `grow`), `t1` at most
/// `limit`; `None` when the ray misses it.
fn box_span(
    eye: Vec3,
    rd: Vec3,
    (lo, hi): (Vec3, Vec3),
    grow: f32,
    limit: f32,
) -> Option<(f32, f32)> {
    let inv = rd.recip();
    let ta = (lo - grow - eye) * inv;
    let tb = (hi + grow - eye) * inv;
    let tmin = ta.min(tb);
    let tmax = ta.max(tb);
    let t0 = tmin.x.max(tmin.y).max(tmin.z.max(0.0));
    let t1 = tmax.x.min(tmax.y).min(tmax.z.min(limit));
    (t0 <= t1).then_some((t0, t1))
}

/// Central-difference normal of `map` at `p` with offset `e` (the reversed ray where the
/// gradient is degenerate).
fn normal(map: &dyn Fn(Vec3) -> f32, p: Vec3, e: f32, rd: Vec3) -> Vec3 {
    let (ex, ey, ez) = (Vec3::X * e, Vec3::Y * e, Vec3::Z * e);
    Vec3::new(
        map(p + ex) - map(p - ex),
        map(p + ey) - map(p - ey),
        map(p + ez) - map(p - ez),
    )
    .normalize_or(-rd)
}

/// The seed's ambient occlusion on the field `map`: five samples 0.1 apart along the normal,
/// strength 3.
fn ambient_occlusion(map: &dyn Fn(Vec3) -> f32, p: Vec3, n: Vec3) -> f32 {
    let mut occ = 0.0;
    let mut w = 1.0;
    for i in 1..=5 {
        let h = 0.1 * i as f32;
        occ += (h - map(p + n * h)) * w;
        w *= 0.5;
    }
    (1.0 - 3.0 * occ).clamp(0.0, 1.0)
}

/// Ambient plus the light's diffuse and Phong specular of a material at `p`, before AO.
fn lit(p: Vec3, n: Vec3, rd: Vec3, (albedo, power, gloss): (Vec3, f32, f32)) -> Vec3 {
    let mut col = AMBIENT * albedo;
    let l = (LIGHT_POS - p).normalize();
    let ndl = n.dot(l);
    if ndl > 0.0 {
        let r = n * (2.0 * ndl) - l;
        let spec = r.dot(-rd).max(0.0).powf(power) * gloss;
        col += albedo * ndl + Vec3::splat(spec);
    }
    col
}

impl CpuPort {
    /// The port of a scaled scene of `primitives` spheres (`None` unless a positive square).
    pub fn spheres(primitives: u32) -> Option<CpuPort> {
        let (spheres, half_depth, bvh) =
            hand_written_spheres(primitives, primitives >= SPHERE_BVH_FROM)?;
        Some(CpuPort::Spheres {
            spheres,
            bvh,
            half_depth: half_depth as f32,
        })
    }

    /// How it is dispatched.
    pub fn dispatch() -> String {
        match rayon::current_num_threads() {
            1 => "rayon, one task a row, 1 thread".into(),
            n => format!("rayon, one task a row, {n} threads"),
        }
    }

    /// Renders the scene at `width × height`: rows in parallel, one rayon task a row.
    pub fn render(&self, width: u32, height: u32) -> Frame {
        let rows: Vec<Vec<Px>> = (0..height)
            .into_par_iter()
            .map(|y| match self {
                CpuPort::Seed => {
                    let cam = seed::camera((width, height));
                    (0..width)
                        .map(|x| seed::pixel(&cam, cam.ray(x, y)))
                        .collect()
                }
                CpuPort::Spheres {
                    spheres,
                    bvh,
                    half_depth,
                } => {
                    let cam = spheres::camera((width, height));
                    let wall = spheres::Wall::new(spheres, bvh.as_ref(), *half_depth);
                    (0..width)
                        .map(|x| wall.pixel(&cam, cam.ray(x, y)))
                        .collect()
                }
            })
            .collect();
        let mut frame = Frame::new(width, height);
        for (i, p) in rows.iter().flatten().enumerate() {
            let alpha = if p.outcome == Outcome::Hit { 1.0 } else { 0.0 };
            frame.color[i] = [p.rgb.x, p.rgb.y, p.rgb.z, alpha];
            frame.depth[i] = p.t;
            frame.normal[i] = p.normal.to_array();
            frame.steps[i] = p.steps;
            frame.material[i] = p.material;
            frame.outcome[i] = p.outcome;
        }
        frame
    }
}

/// The seed scene, as `shaders/bench/optimised_seed.comp`.
mod seed {
    use super::*;

    const EYE: Vec3 = Vec3::new(0.0, 2.2, -6.5);
    const FAR: f32 = 100.0;
    const RED: (Vec3, f32) = (Vec3::new(-1.6, 0.7, -0.4), 0.7);
    const GREEN: (Vec3, f32) = (Vec3::new(1.5, 0.55, -0.9), 0.55);
    /// The column's steps scaled by 1 / the twist's Lipschitz bound within its radius.
    const STEP_SCALE: f32 = 0.731_206_54;
    /// The column's box (its radius about the y axis, y from 0 to 3).
    const COLUMN: (Vec3, Vec3) = (
        Vec3::new(-0.6364, 0.0, -0.6364),
        Vec3::new(0.6364, 3.0, 0.6364),
    );
    const TWIST_REACH: f32 = 0.636_396_1;
    const TWIST_REACH_STRETCH: f32 = 1.367_602_6;
    /// The column's cylinder about the y axis, grown by the hit reach as its box is.
    const COLUMN_RADIUS: f32 = TWIST_REACH + 0.05;
    /// Material ids of the scene's table: column, red sphere, green sphere, floor.
    const COLUMN_ID: u32 = 1;
    const RED_ID: u32 = 2;
    const GREEN_ID: u32 = 3;
    const FLOOR_ID: u32 = 4;

    pub(super) fn camera(size: (u32, u32)) -> Camera {
        Camera::new(EYE, Vec3::new(0.0, 1.0, 0.0), 40.0, size)
    }

    /// The twisted rounded box; beyond the twist's reach (when `far_field`) scaled down so the
    /// step bound keeps holding.
    fn column(p: Vec3, far_field: bool) -> f32 {
        let q = p - Vec3::new(0.0, 1.5, 0.0);
        let (s, c) = q.y.sin_cos();
        let tq = Vec3::new(s * q.z + c * q.x, q.y, c * q.z - s * q.x);
        let b = Vec3::new(0.4, 1.45, 0.4);
        let k = tq.abs() - b;
        let mut d = k.max(Vec3::ZERO).length() + k.max_element().min(0.0) - 0.05;
        let r = (q.z * q.z + q.x * q.x).sqrt();
        if far_field && r > TWIST_REACH {
            d *= TWIST_REACH_STRETCH / ((r + (r * r + 4.0).sqrt()) * 0.5);
        }
        d
    }

    fn box_distance(p: Vec3, (lo, hi): (Vec3, Vec3)) -> f32 {
        (lo - p).max(p - hi).max(Vec3::ZERO).length()
    }

    /// The scene's distance at `p`; the column only where its box is nearer than the rest.
    fn map(p: Vec3, far_field: bool) -> f32 {
        let mut d = p.y;
        d = d.min((p - RED.0).length() - RED.1);
        d = d.min((p - GREEN.0).length() - GREEN.1);
        if box_distance(p, COLUMN) < d {
            d = d.min(column(p, far_field));
        }
        d
    }

    /// The ray's first entry into a sphere.
    fn ray_sphere(rd: Vec3, (c, r): (Vec3, f32)) -> Option<f32> {
        let oc = EYE - c;
        let b = oc.dot(rd);
        let h = oc - rd * b;
        let disc = r * r - h.dot(h);
        (disc >= 0.0 && b <= 0.0).then(|| -b - disc.sqrt())
    }

    /// The nearest exact hit: the floor y = 0 and the two spheres.
    fn exact(rd: Vec3) -> Option<(f32, u32)> {
        let mut best = (rd.y < 0.0 && -EYE.y / rd.y <= FAR).then(|| (-EYE.y / rd.y, FLOOR_ID));
        for (sphere, id) in [(RED, RED_ID), (GREEN, GREEN_ID)] {
            if let Some(t) = ray_sphere(rd, sphere).filter(|&t| t >= 0.0) {
                if best.is_none_or(|(b, _)| t < b) {
                    best = Some((t, id));
                }
            }
        }
        best
    }

    /// `[t0, t1]` clipped to where the ray is inside the column's cylinder; `None` when it
    /// never is; left alone for a ray nearly along the axis.
    fn cylinder_clip(rd: Vec3, (t0, t1): (f32, f32)) -> Option<(f32, f32)> {
        let a = rd.x * rd.x + rd.z * rd.z;
        if a < 1e-6 {
            return Some((t0, t1));
        }
        let b = EYE.x * rd.x + EYE.z * rd.z;
        let c = EYE.x * EYE.x + EYE.z * EYE.z - COLUMN_RADIUS * COLUMN_RADIUS;
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let h = disc.sqrt();
        let (t0, t1) = (t0.max((-b - h) / a), t1.min((-b + h) / a));
        (t0 <= t1).then_some((t0, t1))
    }

    /// The column marched within its box and cylinder, before `limit`: its hit and the steps
    /// taken.
    fn march_column(rd: Vec3, limit: f32) -> (Option<f32>, u32) {
        let Some((t0, t1)) =
            box_span(EYE, rd, COLUMN, 0.05, limit).and_then(|span| cylinder_clip(rd, span))
        else {
            return (None, 0);
        };
        let mut t = t0;
        for i in 0..MAX_STEPS {
            let d = column(EYE + rd * t, true) * STEP_SCALE;
            if d < epsilon(t) {
                return (Some(t), i + 1);
            }
            t += d;
            if t > t1 {
                return (None, i + 1);
            }
        }
        (None, MAX_STEPS)
    }

    fn albedo(id: u32, p: Vec3) -> (Vec3, f32, f32) {
        match id {
            COLUMN_ID => (Vec3::new(0.4, 0.7, 1.0), 2.0, 0.5),
            RED_ID => (Vec3::new(1.0, 0.15, 0.1), 20.0, 0.8),
            GREEN_ID => (Vec3::new(0.15, 0.9, 0.2), 20.0, 0.8),
            _ => {
                let sum = p.x.floor() + p.z.floor();
                let odd = sum.rem_euclid(2.0) > 0.5;
                (Vec3::splat(if odd { 0.15 } else { 0.9 }), 8.0, 0.1)
            }
        }
    }

    /// One primary ray.
    pub(super) fn pixel(cam: &Camera, rd: Vec3) -> Px {
        let exact = exact(rd);
        let (column, steps) = march_column(rd, exact.map_or(FAR, |e| e.0));
        let Some((t, id)) = column.map(|t| (t, COLUMN_ID)).or(exact) else {
            return Px::miss(rd, FAR, steps);
        };
        let p = cam.eye + rd * t;
        let n = normal(&|q| map(q, true), p, NORMAL_EPS.max(epsilon(t)), rd);
        let col = lit(p, n, rd, albedo(id, p)) * ambient_occlusion(&|q| map(q, false), p, n);
        Px {
            rgb: col,
            t,
            normal: n,
            steps,
            material: id,
            outcome: Outcome::Hit,
        }
    }
}

/// The scaled scenes, as `shaders/bench/baseline_spheres.comp`.
mod spheres {
    use super::*;

    const EYE: Vec3 = Vec3::new(0.0, 0.0, -6.0);
    const FAR: f32 = 20.0;
    const WALL: f32 = super::super::WALL as f32;
    const ALBEDO: (Vec3, f32, f32) = (Vec3::new(0.85, 0.55, 0.3), 16.0, 0.4);
    /// The wall's one material (id 0 is the default material, which the scene does not use).
    const WALL_ID: u32 = 1;

    pub(super) fn camera(size: (u32, u32)) -> Camera {
        Camera::new(EYE, Vec3::ZERO, 45.0, size)
    }

    /// The wall of spheres and its box.
    pub(super) struct Wall<'a> {
        spheres: &'a [[f32; 4]],
        bvh: Option<&'a SphereBvh>,
        bounds: (Vec3, Vec3),
    }

    impl<'a> Wall<'a> {
        pub(super) fn new(
            spheres: &'a [[f32; 4]],
            bvh: Option<&'a SphereBvh>,
            half_depth: f32,
        ) -> Wall<'a> {
            let h = 0.5 * WALL;
            Wall {
                spheres,
                bvh,
                bounds: (Vec3::new(-h, -h, -half_depth), Vec3::new(h, h, half_depth)),
            }
        }

        /// The union's distance: the tree's walk, or every sphere in turn (a union of
        /// translated spheres has Lipschitz bound 1, so steps are not scaled).
        fn map(&self, p: Vec3) -> f32 {
            if let Some(bvh) = self.bvh {
                return bvh.distance(p);
            }
            let mut d = 1e30f32;
            for s in self.spheres {
                let (x, y, z) = (p.x - s[0], p.y - s[1], p.z - s[2]);
                d = d.min((x * x + y * y + z * z).sqrt() - s[3]);
            }
            d
        }

        /// One primary ray, marched only within the wall's box.
        pub(super) fn pixel(&self, cam: &Camera, rd: Vec3) -> Px {
            let Some((t0, t1)) = box_span(EYE, rd, self.bounds, 0.02, FAR) else {
                return Px::miss(rd, FAR, 0);
            };
            let mut t = t0;
            let mut steps = 0;
            let mut hit = false;
            while steps < MAX_STEPS {
                steps += 1;
                let d = self.map(EYE + rd * t);
                if d < epsilon(t) {
                    hit = true;
                    break;
                }
                t += d;
                if t > t1 {
                    break;
                }
            }
            if !hit {
                return Px::miss(rd, t, steps);
            }
            let p = cam.eye + rd * t;
            let map = |q| self.map(q);
            let n = normal(&map, p, NORMAL_EPS.max(epsilon(t)), rd);
            Px {
                rgb: lit(p, n, rd, ALBEDO) * ambient_occlusion(&map, p, n),
                t,
                normal: n,
                steps,
                material: WALL_ID,
                outcome: Outcome::Hit,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_positive_squares_have_a_sphere_port() {
        assert!(CpuPort::spheres(15).is_none());
        let Some(CpuPort::Spheres { spheres, .. }) = CpuPort::spheres(16) else {
            panic!("16 is a square");
        };
        assert_eq!(spheres.len(), 16);
    }
}
