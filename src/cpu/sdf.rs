//! Distance evaluation of the lowered scene: the formulas every backend implements. The GLSL
//! library in `shaders/` follows these line by line, in the same order of operations.

use super::program::{CNode, Reach};
use super::real::{Real, clamp};
use super::trig;
use super::vec3::V3;

/// A distance sample: signed distance and the material id of the nearest surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<T> {
    /// Signed distance (negative inside).
    pub d: T,
    /// Material id.
    pub mat: u32,
}

fn s<T>(d: T, mat: u32) -> Sample<T> {
    Sample { d, mat }
}

/// Far-field rescaling of a warp at radius r from its axis: `stretch(R) / stretch(r)` beyond R.
/// `twist` selects the twist stretch `(a + sqrt(a² + 4)) / 2`, else the bend's `1 + a`.
pub fn far_scale<T: Real>(reach: &Reach<T>, rate: T, r: T, twist: bool) -> T {
    if r > reach.radius {
        let a = rate.abs() * r;
        let s = if twist {
            (a + (a * a + T::of(4.0)).sqrt()) * T::of(0.5)
        } else {
            T::one() + a
        };
        reach.stretch / s
    } else {
        T::one()
    }
}

/// Smooth periodic noise `sin(fx)·sin(fy)·sin(fz)` (angles range-reduced, [`trig`]); its
/// gradient norm is at most `f`.
pub fn noise<T: Real>(p: V3<T>, f: T) -> T {
    trig::sin(p.x * f) * trig::sin(p.y * f) * trig::sin(p.z * f)
}

/// Evaluates a node at a point of its local space.
pub fn eval<T: Real>(n: &CNode<T>, p: V3<T>) -> Sample<T> {
    let zero = T::zero();
    let half = T::of(0.5);
    match n {
        CNode::Sphere { r, mat } => s(p.length() - *r, *mat),
        CNode::Cuboid { b, r, mat } => {
            let q = p.abs() - *b;
            let outside = q.max_s(zero).length();
            let inside = q.max_element().min(zero);
            s(outside + inside - *r, *mat)
        }
        CNode::Plane { n, offset, mat } => s(p.dot(*n) + *offset, *mat),
        CNode::Torus { major, minor, mat } => {
            let qx = (p.x * p.x + p.z * p.z).sqrt() - *major;
            s((qx * qx + p.y * p.y).sqrt() - *minor, *mat)
        }
        CNode::Cylinder { r, h, mat } => {
            let dx = (p.x * p.x + p.z * p.z).sqrt() - *r;
            let dy = p.y.abs() - *h;
            let inside = dx.max(dy).min(zero);
            let ox = dx.max(zero);
            let oy = dy.max(zero);
            s(inside + (ox * ox + oy * oy).sqrt(), *mat)
        }
        CNode::Capsule { r, h, mat } => {
            let y = p.y - clamp(p.y, -*h, *h);
            s(V3::new(p.x, y, p.z).length() - *r, *mat)
        }
        CNode::Union(children) => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                if b.d < acc.d {
                    acc = b;
                }
            }
            acc
        }
        CNode::Intersection(children) => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                if b.d > acc.d {
                    acc = b;
                }
            }
            acc
        }
        CNode::Subtract(base, cut) => {
            let a = eval(base, p);
            let b = eval(cut, p);
            s(a.d.max(-b.d), a.mat)
        }
        CNode::SmoothUnion { k, children } => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                acc = smooth_min(acc, b, *k);
            }
            acc
        }
        CNode::SmoothIntersection { k, children } => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                acc = smooth_max(acc, b, *k);
            }
            acc
        }
        CNode::SmoothSubtract { k, base, cut } => {
            let a = eval(base, p);
            let b = eval(cut, p);
            let r = smooth_max(a, s(-b.d, a.mat), *k);
            s(r.d, a.mat)
        }
        CNode::Translate { offset, child } => eval(child, p - *offset),
        CNode::Rotate { rows, child } => eval(
            child,
            V3::new(rows[0].dot(p), rows[1].dot(p), rows[2].dot(p)),
        ),
        CNode::Scale { s: f, inv, child } => {
            let r = eval(child, p * *inv);
            s(r.d * *f, r.mat)
        }
        CNode::Twist {
            axis,
            plane,
            rate,
            reach,
            child,
        } => {
            let angle = *rate * p[*axis];
            let (sn, c) = trig::sin_cos(angle);
            let a = p[plane.0];
            let b = p[plane.1];
            let mut q = p;
            q[plane.0] = c * a - sn * b;
            q[plane.1] = sn * a + c * b;
            let r = eval(child, q);
            match reach {
                None => r,
                Some(reach) => {
                    let rad = (a * a + b * b).sqrt();
                    s(r.d * far_scale(reach, *rate, rad, true), r.mat)
                }
            }
        }
        CNode::Bend { rate, reach, child } => {
            let angle = *rate * p.x;
            let (sn, c) = trig::sin_cos(angle);
            let q = V3::new(c * p.x - sn * p.y, sn * p.x + c * p.y, p.z);
            let r = eval(child, q);
            match reach {
                None => r,
                Some(reach) => {
                    let rad = (p.x * p.x + p.y * p.y).sqrt();
                    s(r.d * far_scale(reach, *rate, rad, false), r.mat)
                }
            }
        }
        CNode::Repeat {
            period,
            inv,
            half: limit,
            child,
        } => {
            let mut q = p;
            for i in 0..3 {
                if period[i] > zero {
                    let cell = match limit {
                        None => (p[i] * inv[i] + half).floor(),
                        Some(h) => {
                            clamp((p[i] * inv[i] + h[i] + half).floor(), zero, h[i] + h[i]) - h[i]
                        }
                    };
                    q[i] = p[i] - period[i] * cell;
                }
            }
            eval(child, q)
        }
        CNode::Mirror { axis, child } => {
            let mut q = p;
            q[*axis] = q[*axis].abs();
            eval(child, q)
        }
        CNode::Round { r, child } => {
            let c = eval(child, p);
            s(c.d - *r, c.mat)
        }
        CNode::Onion { t, child } => {
            let c = eval(child, p);
            s(c.d.abs() - *t, c.mat)
        }
        CNode::Displace { amp, freq, child } => {
            let c = eval(child, p);
            s(c.d + *amp * noise(p, *freq), c.mat)
        }
    }
}

/// Polynomial smooth minimum of two samples with blend radius k; the material of the nearer.
pub fn smooth_min<T: Real>(a: Sample<T>, b: Sample<T>, k: T) -> Sample<T> {
    let half = T::of(0.5);
    let one = T::one();
    let h = clamp(half + half * (b.d - a.d) / k, T::zero(), one);
    let d = b.d * (one - h) + a.d * h - k * h * (one - h);
    s(d, if h >= half { a.mat } else { b.mat })
}

/// Polynomial smooth maximum of two samples with blend radius k; the material of the farther.
pub fn smooth_max<T: Real>(a: Sample<T>, b: Sample<T>, k: T) -> Sample<T> {
    let half = T::of(0.5);
    let one = T::one();
    let h = clamp(half - half * (b.d - a.d) / k, T::zero(), one);
    let d = b.d * (one - h) + a.d * h + k * h * (one - h);
    s(d, if h >= half { a.mat } else { b.mat })
}
