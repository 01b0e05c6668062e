//! Exact ray intersections for scenes made only of spheres, planes and sharp boxes under unions,
//! translations and materials: the closed-form first surface of each ray, to check the oracle's
//! sampled search against (`tests/oracle.rs`).

use glam::DVec3;

use crate::scene::{Material, Node, Scene};

/// An analytic primitive placed in the world.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    Sphere {
        centre: DVec3,
        radius: f64,
    },
    /// The half space `n·x + offset ≤ 0` (unit n).
    Plane {
        normal: DVec3,
        offset: f64,
    },
    Cuboid {
        centre: DVec3,
        half: DVec3,
    },
}

/// An exact first surface.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactHit {
    /// Distance along the ray.
    pub t: f64,
    /// Unit outward normal.
    pub normal: DVec3,
    /// The material of the primitive hit.
    pub material: Material,
}

/// A scene reduced to its analytic primitives.
#[derive(Debug, Clone, PartialEq)]
pub struct Analytic {
    shapes: Vec<(Shape, Material)>,
    far: f64,
}

impl Analytic {
    /// The analytic form of a scene, or `None` when its tree holds anything but spheres, planes,
    /// boxes without rounding, unions, translations and materials.
    pub fn of(scene: &Scene) -> Option<Analytic> {
        let mut shapes = Vec::new();
        collect(&scene.root, DVec3::ZERO, &Material::default(), &mut shapes)?;
        Some(Analytic {
            shapes,
            far: scene.settings.far,
        })
    }

    /// The first surface of the ray `ro + t·rd` (unit rd) within `[0, far]`: the nearest entry
    /// over the primitives, `t = 0` when `ro` is inside one. Ties go to the earlier primitive in
    /// the tree's order, as a union's do.
    pub fn first_hit(&self, ro: DVec3, rd: DVec3) -> Option<ExactHit> {
        let mut best: Option<(f64, DVec3, &Material)> = None;
        for (shape, material) in &self.shapes {
            if let Some((t, n)) = entry(shape, ro, rd) {
                if t <= self.far && best.is_none_or(|b| t < b.0) {
                    best = Some((t, n, material));
                }
            }
        }
        best.map(|(t, normal, m)| ExactHit {
            t,
            normal,
            material: m.clone(),
        })
    }
}

fn collect(n: &Node, offset: DVec3, m: &Material, out: &mut Vec<(Shape, Material)>) -> Option<()> {
    match n {
        Node::Sphere { radius } => out.push((
            Shape::Sphere {
                centre: offset,
                radius: *radius,
            },
            m.clone(),
        )),
        Node::Plane { normal, offset: o } => {
            let normal = normal.normalize();
            // n·(x − offset) + o ≤ 0.
            out.push((
                Shape::Plane {
                    normal,
                    offset: o - normal.dot(offset),
                },
                m.clone(),
            ));
        }
        Node::Cuboid { half, rounding } if *rounding == 0.0 => out.push((
            Shape::Cuboid {
                centre: offset,
                half: *half,
            },
            m.clone(),
        )),
        Node::Union(children) => {
            for c in children {
                collect(c, offset, m, out)?;
            }
        }
        Node::Translate { offset: o, child } => collect(child, offset + *o, m, out)?,
        Node::Material { material, child } => collect(child, offset, material, out)?,
        _ => return None,
    }
    Some(())
}

/// Where the ray enters the shape (t ≥ 0) and the normal there; `(0, −rd)` from inside.
fn entry(shape: &Shape, ro: DVec3, rd: DVec3) -> Option<(f64, DVec3)> {
    match shape {
        Shape::Sphere { centre, radius } => {
            let oc = ro - *centre;
            let c = oc.length_squared() - radius * radius;
            if c <= 0.0 {
                return Some((0.0, -rd));
            }
            let b = oc.dot(rd);
            let disc = b * b - c;
            if disc < 0.0 || b > 0.0 {
                return None;
            }
            // The smaller root, in the form that does not cancel: c / (−b + √disc).
            let t = c / (-b + disc.sqrt());
            Some((t, (oc + rd * t) / *radius))
        }
        Shape::Plane { normal, offset } => {
            let f = normal.dot(ro) + offset;
            if f <= 0.0 {
                return Some((0.0, -rd));
            }
            let den = normal.dot(rd);
            (den < 0.0).then(|| (-f / den, *normal))
        }
        Shape::Cuboid { centre, half } => {
            let o = ro - *centre;
            if (o.abs() - *half).max_element() <= 0.0 {
                return Some((0.0, -rd));
            }
            let (mut t0, mut t1, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0);
            for i in 0..3 {
                if rd[i] == 0.0 {
                    if o[i].abs() > half[i] {
                        return None;
                    }
                    continue;
                }
                let a = (-half[i] - o[i]) / rd[i];
                let b = (half[i] - o[i]) / rd[i];
                let (near, far) = (a.min(b), a.max(b));
                if near > t0 {
                    t0 = near;
                    axis = i;
                }
                t1 = t1.min(far);
            }
            if t0 > t1 || t0 < 0.0 {
                return None;
            }
            let mut n = DVec3::ZERO;
            n[axis] = -rd[axis].signum();
            Some((t0, n))
        }
    }
}
