//! The oracle's field: an f64 evaluation of the scene tree straight from [`crate::scene::Node`],
//! written from the scene model's definitions and nothing else (no lowering, bounds, culling,
//! Lipschitz scaling, far-field rescaling or precision guards of the plan).
//!
//! Only the *sign* of this field defines the geometry the oracle reports (a point is inside a
//! solid where the field is ≤ 0); its magnitude is used for shading (ambient occlusion, soft
//! shadows) and for tolerances, never to decide where a surface is.
//!
//! Definitions, node by node (the scene model's documentation, made explicit where it is silent):
//! - primitives are the exact distances of their shapes (centred at the origin);
//! - `Union`: the minimum, the material of the first child attaining it; `Intersection`: the
//!   maximum, the material of the first child attaining it; `Subtract`: `max(a, −b)` with the
//!   base's material (a cut face belongs to the carved solid);
//! - the smooth operators: the polynomial smooth minimum / maximum with blend radius `k`, folded
//!   left to right over the children (`h ≥ ½` keeps the accumulated side's material);
//! - `Translate`, `Rotate` (right-handed, about an axis through the origin), `Scale` (`s·f(p/s)`):
//!   the child seen through the inverse map;
//! - `Twist` about an axis: the child evaluated at `p` with the plane across the axis (in the
//!   order of [`crate::scene::Axis::plane`]) rotated by `rate · p[axis]` radians; `Bend`: the
//!   child at `p` with its (x, y) rotated by `rate · p.x`;
//! - `Repeat`: **the union of the copies** `child(p − period ∘ c)` over every cell `c` (every
//!   integer on an infinitely repeated axis; `−h..=h`, `h = (count − 1)/2`, on a counted one), so a
//!   child wider than its cell overlaps its neighbours as the union of the copies would; its value
//!   is the minimum over the copies that can be lowest (those whose ball comes within the nearest
//!   copy's value), within [`REPEAT_CELLS_MAX`] cells of the point's own — a smooth blend above
//!   sees the union's value, not the nearest cell's;
//! - `Mirror`: the child at `p` with `p[axis]` replaced by `|p[axis]|`;
//! - `Round`: `f − r`; `Onion`: `|f| − t`; `Displace`: `f + a · sin(fx)·sin(fy)·sin(fz)` (f64
//!   `sin`, no range reduction);
//! - `Material`: the material of every leaf below that no deeper `Material` overrides; leaves
//!   outside every `Material` have material 0, [`Material::default`].
//!
//! Material ids are the oracle's own: interned in pre-order by value with id 0 the default, so
//! two equal materials share an id ([`Field::material`] gives the value back).

use glam::{DQuat, DVec3};

use crate::scene::{Material, Node};

/// A field sample: value and material id (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The field value (≤ 0 inside).
    pub d: f64,
    /// The oracle's material id.
    pub mat: u32,
}

/// Per axis of a repetition: the period (0 = not repeated) and the cell range (`None`: every
/// integer; `Some(h)`: the cells `−h..=h`, half-integers for an even count).
#[derive(Debug, Clone, Copy)]
struct RepeatAxis {
    period: f64,
    half: Option<f64>,
}

/// The oracle's own tree: the scene's nodes with rotations as quaternions, materials as ids
/// and, under a repetition, the radius that decides which copies can matter.
#[derive(Debug, Clone)]
enum F {
    Sphere(f64),
    Cuboid(DVec3, f64),
    Plane(DVec3, f64),
    Torus(f64, f64),
    Cylinder(f64, f64),
    Capsule(f64, f64),
    Union(Vec<F>),
    Intersection(Vec<F>),
    Subtract(Box<F>, Box<F>),
    SmoothUnion(f64, Vec<F>),
    SmoothIntersection(f64, Vec<F>),
    SmoothSubtract(f64, Box<F>, Box<F>),
    Translate(DVec3, Box<F>),
    /// The inverse rotation.
    Rotate(DQuat, Box<F>),
    Scale(f64, Box<F>),
    Twist(usize, (usize, usize), f64, Box<F>),
    Bend(f64, Box<F>),
    /// Axes, the child's ball radius ([`ball_radius`]; infinite when unbounded), the child.
    Repeat([RepeatAxis; 3], f64, Box<F>),
    Mirror(usize, Box<F>),
    Round(f64, Box<F>),
    Onion(f64, Box<F>),
    Displace(f64, f64, Box<F>),
    Leaf(u32, Box<F>),
}

/// The oracle's field of a scene tree.
#[derive(Debug, Clone)]
pub struct Field {
    root: F,
    materials: Vec<Material>,
    approximate: bool,
}

/// How many cells either side of the nearest one an infinite repetition of an *unbounded* child
/// evaluates (its copies cannot be limited by a radius; see [`Field::is_approximate`]).
pub const UNBOUNDED_REPEAT_CELLS: i64 = 2;

/// Most cells either side of the nearest one a repetition evaluates on one axis (a child wider
/// than this many periods makes the field approximate, see [`Field::is_approximate`]).
pub const REPEAT_CELLS_MAX: i64 = 8;

impl Field {
    /// The field of a scene tree.
    pub fn new(root: &Node) -> Field {
        let mut f = Field {
            root: F::Sphere(1.0),
            materials: vec![Material::default()],
            approximate: false,
        };
        f.root = f.build(root);
        f
    }

    /// True when the tree repeats an unbounded child infinitely (the oracle then takes the union
    /// of only [`UNBOUNDED_REPEAT_CELLS`] cells either side of the nearest) or repeats a child
    /// wider than [`REPEAT_CELLS_MAX`] periods (only that many cells either side are taken): a
    /// far copy reaching into the point's cell may be missed. The test scenes never do this.
    pub fn is_approximate(&self) -> bool {
        self.approximate
    }

    /// The material of an id.
    pub fn material(&self, id: u32) -> &Material {
        &self.materials[id as usize]
    }

    /// The oracle's material table (id 0 = the default material).
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The field at a world point.
    pub fn eval(&self, p: DVec3) -> Sample {
        eval(&self.root, p, 0)
    }

    /// The field value at a world point.
    pub fn d(&self, p: DVec3) -> f64 {
        self.eval(p).d
    }

    /// The largest magnitude, in world units, of the coordinates an evaluation at `p` computes
    /// with: every node's input point (and a plane's offset), times the scales above the node.
    /// A renderer rounding to a machine epsilon ε carries errors of about ε times this.
    pub fn magnitude(&self, p: DVec3) -> f64 {
        magnitude(&self.root, p, 1.0)
    }

    fn intern(&mut self, m: &Material) -> u32 {
        if let Some(i) = self.materials.iter().position(|x| x == m) {
            return i as u32;
        }
        self.materials.push(m.clone());
        (self.materials.len() - 1) as u32
    }

    fn build(&mut self, n: &Node) -> F {
        let one = |f: &mut Field, c: &Node| Box::new(f.build(c));
        match n {
            Node::Sphere { radius } => F::Sphere(*radius),
            Node::Cuboid { half, rounding } => F::Cuboid(*half, *rounding),
            Node::Plane { normal, offset } => F::Plane(normal.normalize(), *offset),
            Node::Torus { major, minor } => F::Torus(*major, *minor),
            Node::Cylinder {
                radius,
                half_height,
            } => F::Cylinder(*radius, *half_height),
            Node::Capsule {
                radius,
                half_height,
            } => F::Capsule(*radius, *half_height),
            Node::Union(c) => F::Union(c.iter().map(|c| self.build(c)).collect()),
            Node::Intersection(c) => F::Intersection(c.iter().map(|c| self.build(c)).collect()),
            Node::Subtract { base, cut } => F::Subtract(one(self, base), one(self, cut)),
            Node::SmoothUnion { k, children } => {
                F::SmoothUnion(*k, children.iter().map(|c| self.build(c)).collect())
            }
            Node::SmoothIntersection { k, children } => {
                F::SmoothIntersection(*k, children.iter().map(|c| self.build(c)).collect())
            }
            Node::SmoothSubtract { k, base, cut } => {
                F::SmoothSubtract(*k, one(self, base), one(self, cut))
            }
            Node::Translate { offset, child } => F::Translate(*offset, one(self, child)),
            Node::Rotate {
                axis,
                degrees,
                child,
            } => {
                let q = DQuat::from_axis_angle(axis.normalize(), degrees.to_radians());
                F::Rotate(q.inverse(), one(self, child))
            }
            Node::Scale { factor, child } => F::Scale(*factor, one(self, child)),
            Node::Twist { axis, rate, child } => {
                F::Twist(axis.index(), axis.plane(), *rate, one(self, child))
            }
            Node::Bend { rate, child } => F::Bend(*rate, one(self, child)),
            Node::Repeat {
                period,
                count,
                child,
            } => {
                let axes = [0, 1, 2].map(|i| RepeatAxis {
                    period: period[i],
                    half: count.map(|c| f64::from(c[i] - 1) * 0.5),
                });
                let radius = ball_radius(child);
                let unbounded = !radius.is_finite() && count.is_none();
                let too_many = (0..3)
                    .any(|i| period[i] > 0.0 && radius / period[i] > REPEAT_CELLS_MAX as f64 - 1.0);
                if period.max_element() > 0.0 && (unbounded || too_many) {
                    self.approximate = true;
                }
                F::Repeat(axes, radius, one(self, child))
            }
            Node::Mirror { axis, child } => F::Mirror(axis.index(), one(self, child)),
            Node::Round { radius, child } => F::Round(*radius, one(self, child)),
            Node::Onion { thickness, child } => F::Onion(*thickness, one(self, child)),
            Node::Displace {
                amplitude,
                frequency,
                child,
            } => F::Displace(*amplitude, *frequency, one(self, child)),
            Node::Material { material, child } => {
                let id = self.intern(material);
                F::Leaf(id, Box::new(self.build(child)))
            }
        }
    }
}

/// A radius ρ such that the node's field at `p` is at least `|p| − ρ` everywhere (so it is
/// positive outside the ball of radius ρ about the node's origin); infinite for unbounded nodes.
/// Exact distances satisfy this with their shapes' bounding radii, and every operator keeps it
/// with the rules below; the oracle uses it only to pick the copies of a repetition that can
/// reach a point.
pub fn ball_radius(n: &Node) -> f64 {
    fn kids(c: &[Node]) -> impl Iterator<Item = f64> + '_ {
        c.iter().map(ball_radius)
    }
    match n {
        Node::Sphere { radius } => *radius,
        Node::Cuboid { half, .. } => half.length(),
        Node::Plane { .. } => f64::INFINITY,
        Node::Torus { major, minor } => major + minor,
        Node::Cylinder {
            radius,
            half_height,
        } => radius.hypot(*half_height),
        Node::Capsule {
            radius,
            half_height,
        } => radius + half_height,
        Node::Union(c) => kids(c).fold(0.0, f64::max),
        Node::Intersection(c) => kids(c).fold(f64::INFINITY, f64::min),
        Node::Subtract { base, .. } => ball_radius(base),
        // The left fold of polynomial smooth minima lies less than k below the minimum.
        Node::SmoothUnion { k, children } => kids(children).fold(0.0, f64::max) + k,
        Node::SmoothIntersection { children, .. } => kids(children).fold(f64::INFINITY, f64::min),
        Node::SmoothSubtract { base, .. } => ball_radius(base),
        Node::Translate { offset, child } => offset.length() + ball_radius(child),
        Node::Scale { factor, child } => factor * ball_radius(child),
        // Rotations, twists, bends and mirrors keep |p|.
        Node::Rotate { child, .. }
        | Node::Twist { child, .. }
        | Node::Bend { child, .. }
        | Node::Mirror { child, .. }
        | Node::Material { child, .. } => ball_radius(child),
        Node::Repeat {
            period,
            count,
            child,
        } => match count {
            Some(c) => {
                let spread = DVec3::new(
                    period.x * f64::from(c[0] - 1),
                    period.y * f64::from(c[1] - 1),
                    period.z * f64::from(c[2] - 1),
                ) * 0.5;
                spread.length() + ball_radius(child)
            }
            None if period.max_element() > 0.0 => f64::INFINITY,
            None => ball_radius(child),
        },
        Node::Round { radius, child } => ball_radius(child) + radius,
        Node::Onion { thickness, child } => ball_radius(child) + thickness,
        Node::Displace {
            amplitude, child, ..
        } => ball_radius(child) + amplitude.abs(),
    }
}

/// The oracle's own upper bound on the Lipschitz constant of a node's field where its warps'
/// children lie (within their [`ball_radius`]), from the definitions above and the triangle
/// inequality: exact distances 1; the min, max and smooth folds, transforms, mirrors, copies,
/// rounding and shells keep their children's largest; a twist or bend turns its child's frame
/// by `rate` per unit along a coordinate, which adds at most `|rate| · ρ` (ρ the distance from
/// the turning axis, at most the child's ball radius) to the child's stretch; a displacement
/// `a · sin(fx)·sin(fy)·sin(fz)` adds at most `|a| · f`. A renderer's divisor far above this
/// is a looser bound than the scene needs ([`super::check::LIPSCHITZ_SLACK`]).
pub fn lipschitz_bound(n: &Node) -> f64 {
    let most = |c: &[Node]| c.iter().map(lipschitz_bound).fold(1.0, f64::max);
    match n {
        Node::Union(c) | Node::Intersection(c) => most(c),
        Node::SmoothUnion { children, .. } | Node::SmoothIntersection { children, .. } => {
            most(children)
        }
        Node::Subtract { base, cut } | Node::SmoothSubtract { base, cut, .. } => {
            lipschitz_bound(base).max(lipschitz_bound(cut))
        }
        Node::Translate { child, .. }
        | Node::Rotate { child, .. }
        | Node::Scale { child, .. }
        | Node::Mirror { child, .. }
        | Node::Repeat { child, .. }
        | Node::Round { child, .. }
        | Node::Onion { child, .. }
        | Node::Material { child, .. } => lipschitz_bound(child),
        Node::Twist { rate, child, .. } | Node::Bend { rate, child } => {
            lipschitz_bound(child) * (1.0 + rate.abs() * ball_radius(child))
        }
        Node::Displace {
            amplitude,
            frequency,
            child,
        } => lipschitz_bound(child) + amplitude.abs() * frequency.abs(),
        _ => 1.0,
    }
}

fn magnitude(n: &F, p: DVec3, scale: f64) -> f64 {
    let here = p.abs().max_element() * scale;
    let below = match n {
        F::Plane(_, offset) => offset.abs() * scale,
        F::Union(c) | F::Intersection(c) | F::SmoothUnion(_, c) | F::SmoothIntersection(_, c) => {
            c.iter().map(|c| magnitude(c, p, scale)).fold(0.0, f64::max)
        }
        F::Subtract(a, b) | F::SmoothSubtract(_, a, b) => {
            magnitude(a, p, scale).max(magnitude(b, p, scale))
        }
        F::Translate(o, c) => magnitude(c, p - *o, scale).max(o.abs().max_element() * scale),
        F::Rotate(inv, c) => magnitude(c, *inv * p, scale),
        F::Scale(f, c) => magnitude(c, p / *f, scale * f),
        F::Twist(_, _, _, c) | F::Bend(_, c) | F::Mirror(_, c) => magnitude(c, p, scale),
        // The copies' points are smaller than p; p itself is counted above.
        F::Repeat(_, _, c) | F::Round(_, c) | F::Onion(_, c) | F::Displace(_, _, c) => {
            magnitude(c, p, scale)
        }
        F::Leaf(_, c) => magnitude(c, p, scale),
        _ => 0.0,
    };
    here.max(below)
}

/// True where a field value says "inside or on the surface" (≤ 0; NaN counts as inside, so a
/// broken evaluation shows as a surface instead of vanishing).
pub fn is_inside(d: f64) -> bool {
    d <= 0.0 || d.is_nan()
}

fn s(d: f64, mat: u32) -> Sample {
    Sample { d, mat }
}

/// Polynomial smooth minimum (blend radius k); the material of `a` when `h ≥ ½`.
fn smin(a: Sample, b: Sample, k: f64) -> Sample {
    let h = (0.5 + 0.5 * (b.d - a.d) / k).clamp(0.0, 1.0);
    let d = b.d * (1.0 - h) + a.d * h - k * h * (1.0 - h);
    s(d, if h >= 0.5 { a.mat } else { b.mat })
}

/// Polynomial smooth maximum (blend radius k); the material of `a` when `h ≥ ½`.
fn smax(a: Sample, b: Sample, k: f64) -> Sample {
    let h = (0.5 - 0.5 * (b.d - a.d) / k).clamp(0.0, 1.0);
    let d = b.d * (1.0 - h) + a.d * h + k * h * (1.0 - h);
    s(d, if h >= 0.5 { a.mat } else { b.mat })
}

fn fold(children: &[F], p: DVec3, mat: u32, op: impl Fn(Sample, Sample) -> Sample) -> Sample {
    let mut acc = eval(&children[0], p, mat);
    for c in &children[1..] {
        acc = op(acc, eval(c, p, mat));
    }
    acc
}

fn primitive(n: &F, p: DVec3) -> Option<f64> {
    Some(match n {
        F::Sphere(r) => p.length() - r,
        F::Cuboid(half, r) => {
            let q = p.abs() - (*half - DVec3::splat(*r));
            q.max(DVec3::ZERO).length() + q.max_element().min(0.0) - r
        }
        F::Plane(n, offset) => p.dot(*n) + offset,
        F::Torus(major, minor) => {
            let qx = p.x.hypot(p.z) - major;
            qx.hypot(p.y) - minor
        }
        F::Cylinder(r, h) => {
            let dx = p.x.hypot(p.z) - r;
            let dy = p.y.abs() - h;
            dx.max(dy).min(0.0) + dx.max(0.0).hypot(dy.max(0.0))
        }
        F::Capsule(r, h) => DVec3::new(p.x, p.y - p.y.clamp(-h, *h), p.z).length() - r,
        _ => return None,
    })
}

fn eval(n: &F, p: DVec3, mat: u32) -> Sample {
    if let Some(d) = primitive(n, p) {
        return s(d, mat);
    }
    match n {
        F::Union(c) => fold(c, p, mat, |a, b| if b.d < a.d { b } else { a }),
        F::Intersection(c) => fold(c, p, mat, |a, b| if b.d > a.d { b } else { a }),
        F::Subtract(base, cut) => {
            let a = eval(base, p, mat);
            s(a.d.max(-eval(cut, p, mat).d), a.mat)
        }
        F::SmoothUnion(k, c) => fold(c, p, mat, |a, b| smin(a, b, *k)),
        F::SmoothIntersection(k, c) => fold(c, p, mat, |a, b| smax(a, b, *k)),
        F::SmoothSubtract(k, base, cut) => {
            let a = eval(base, p, mat);
            let b = eval(cut, p, mat);
            s(smax(a, s(-b.d, a.mat), *k).d, a.mat)
        }
        F::Translate(o, c) => eval(c, p - *o, mat),
        F::Rotate(inv, c) => eval(c, *inv * p, mat),
        F::Scale(f, c) => {
            let r = eval(c, p / *f, mat);
            s(r.d * f, r.mat)
        }
        F::Twist(axis, (ia, ib), rate, c) => {
            let (sn, cs) = (rate * p[*axis]).sin_cos();
            let mut q = p;
            q[*ia] = cs * p[*ia] - sn * p[*ib];
            q[*ib] = sn * p[*ia] + cs * p[*ib];
            eval(c, q, mat)
        }
        F::Bend(rate, c) => {
            let (sn, cs) = (rate * p.x).sin_cos();
            eval(
                c,
                DVec3::new(cs * p.x - sn * p.y, sn * p.x + cs * p.y, p.z),
                mat,
            )
        }
        F::Repeat(axes, radius, c) => repeat(axes, *radius, c, p, mat),
        F::Mirror(axis, c) => {
            let mut q = p;
            q[*axis] = q[*axis].abs();
            eval(c, q, mat)
        }
        F::Round(r, c) => {
            let e = eval(c, p, mat);
            s(e.d - r, e.mat)
        }
        F::Onion(t, c) => {
            let e = eval(c, p, mat);
            s(e.d.abs() - t, e.mat)
        }
        F::Displace(a, f, c) => {
            let e = eval(c, p, mat);
            s(
                e.d + a * (f * p.x).sin() * (f * p.y).sin() * (f * p.z).sin(),
                e.mat,
            )
        }
        F::Leaf(id, c) => eval(c, p, *id),
        _ => unreachable!("primitives are handled above"),
    }
}

/// The cells of one axis whose copy can reach coordinate `x`: the nearest cell always (so the
/// value is defined), and every cell whose copy's ball (radius `reach`) holds `x`.
fn cells(axis: RepeatAxis, x: f64, reach: f64) -> (i64, i64, f64) {
    if axis.period <= 0.0 {
        return (0, 0, 0.0);
    }
    let p = axis.period;
    // Cells are indexed by k; copy k sits at (k + shift) · p.
    let (shift, lo_k, hi_k) = match axis.half {
        None => (0.0, i64::MIN / 4, i64::MAX / 4),
        Some(h) => (-h, 0, (2.0 * h).round() as i64),
    };
    let nearest = ((x / p - shift).round() as i64).clamp(lo_k, hi_k);
    let (mut lo, mut hi) = if reach.is_finite() {
        (
            ((x - reach) / p - shift).ceil() as i64,
            ((x + reach) / p - shift).floor() as i64,
        )
    } else {
        (
            nearest - UNBOUNDED_REPEAT_CELLS,
            nearest + UNBOUNDED_REPEAT_CELLS,
        )
    };
    lo = lo
        .max(nearest - REPEAT_CELLS_MAX)
        .clamp(lo_k, hi_k)
        .min(nearest);
    hi = hi
        .min(nearest + REPEAT_CELLS_MAX)
        .clamp(lo_k, hi_k)
        .max(nearest);
    (lo, hi, shift)
}

fn repeat(axes: &[RepeatAxis; 3], radius: f64, c: &F, p: DVec3, mat: u32) -> Sample {
    let period = DVec3::new(axes[0].period, axes[1].period, axes[2].period);
    let copy = |cell: DVec3| eval(c, p - period * cell, mat);
    // The nearest copy first: its value d bounds which others can be lower (a copy's field is
    // at least its distance to the copy's ball), so the candidates are the copies whose ball
    // comes within d of p — all of them for the sign (d ≤ 0 needs the ball to hold p), and for
    // the value wherever it could matter to a blend above.
    let nearest = [0, 1, 2].map(|i| cells(axes[i], p[i], 0.0));
    let at = |k: [(i64, i64, f64); 3], pick: fn((i64, i64, f64)) -> i64| {
        DVec3::new(
            pick(k[0]) as f64 + k[0].2,
            pick(k[1]) as f64 + k[1].2,
            pick(k[2]) as f64 + k[2].2,
        )
    };
    let mut best = copy(at(nearest, |k| k.0));
    let reach = radius + best.d.max(0.0);
    let [(x0, x1, sx), (y0, y1, sy), (z0, z1, sz)] = [0, 1, 2].map(|i| cells(axes[i], p[i], reach));
    for kz in z0..=z1 {
        for ky in y0..=y1 {
            for kx in x0..=x1 {
                let cell = DVec3::new(kx as f64 + sx, ky as f64 + sy, kz as f64 + sz);
                // A copy whose ball is farther than the best value cannot be lower.
                if (p - period * cell).length() - radius >= best.d {
                    continue;
                }
                let e = copy(cell);
                if e.d < best.d {
                    best = e;
                }
            }
        }
    }
    best
}
