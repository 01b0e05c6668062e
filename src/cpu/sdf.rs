//! Distance evaluation of the lowered scene: the formulas every backend implements. The GLSL
//! library in `shaders/` follows these line by line, in the same order of operations.

use super::trig;
use crate::plan::tree::{
    Bound, CulledUnion, GroupNode, Item, LNode, MarchUnion, Op, Reach, UnionPart,
};
use crate::precision::real::{Real, clamp};
use crate::precision::vec3::V3;
use crate::scene::Prim;

pub use super::sample::{Sample, box_d2};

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

/// The warp's distance `d` at p (radius r from its axis) in the far field: beyond the reach R,
/// `max(d · stretch(R) / stretch(r), |p − box|)`, box the warp's bounds. Both are lower bounds of
/// the true distance (the second because the warp's surface lies in its box), so their maximum
/// is one too; the box distance keeps the field at least the distance to the node's box, as
/// every other node's is, so a warp inside a warp, a displacement or a smooth blend sees a
/// distance that grows away from the surface instead of one shrunk towards zero (which drew
/// phantom surfaces far from displaced twists). Within R, `d` unchanged.
pub fn far_field<T: Real>(reach: &Reach<T>, rate: T, r: T, twist: bool, d: T, p: V3<T>) -> T {
    if r > reach.radius {
        (d * far_scale(reach, rate, r, twist)).max(box_d2(p, reach.lo, reach.hi).sqrt())
    } else {
        d
    }
}

/// Smooth periodic noise `sin(fx)·sin(fy)·sin(fz)` (angles range-reduced, [`trig`]); its
/// gradient norm is at most `f`.
pub fn noise<T: Real>(p: V3<T>, f: T) -> T {
    trig::sin(p.x * f) * trig::sin(p.y * f) * trig::sin(p.z * f)
}

/// Evaluates a node at a point of its local space.
pub fn eval<T: Real>(n: &LNode<T>, p: V3<T>) -> Sample<T> {
    match &n.op {
        Op::Prim { prim, mat } => s(eval_primitive(prim, p), *mat),
        Op::Union(children) => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                if b.d < acc.d {
                    acc = b;
                }
            }
            acc
        }
        Op::CulledUnion(u) => culled_union(u, p),
        Op::MarchUnion(u) => march_union(u, p),
        Op::Intersection(children) => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                if b.d > acc.d {
                    acc = b;
                }
            }
            acc
        }
        Op::Subtract(base, cut) => {
            let a = eval(base, p);
            let b = eval(cut, p);
            s(a.d.max(-b.d), a.mat)
        }
        Op::SmoothUnion { k, children } => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                acc = smooth_min(acc, b, *k);
            }
            acc
        }
        Op::SmoothIntersection { k, children } => {
            let mut acc = eval(&children[0], p);
            for c in &children[1..] {
                let b = eval(c, p);
                acc = smooth_max(acc, b, *k);
            }
            acc
        }
        Op::SmoothSubtract { k, base, cut } => {
            let a = eval(base, p);
            let b = eval(cut, p);
            let r = smooth_max(a, s(-b.d, a.mat), *k);
            s(r.d, a.mat)
        }
        Op::Translate { offset, child } => eval(child, p - *offset),
        Op::Rotate { rows, child } => eval(
            child,
            V3::new(rows[0].dot(p), rows[1].dot(p), rows[2].dot(p)),
        ),
        Op::Scale { s: f, inv, child } => {
            let r = eval(child, p * *inv);
            s(r.d * *f, r.mat)
        }
        Op::Twist { .. } | Op::Bend { .. } | Op::Repeat { .. } => eval_warp(&n.op, p),
        Op::Mirror { axis, child } => {
            let mut q = p;
            q[*axis] = q[*axis].abs();
            eval(child, q)
        }
        Op::Round { r, child } => {
            let c = eval(child, p);
            s(c.d - *r, c.mat)
        }
        Op::Onion { t, child } => {
            let c = eval(child, p);
            s(c.d.abs() - *t, c.mat)
        }
        Op::Displace { amp, freq, child } => {
            let c = eval(child, p);
            s(c.d + *amp * noise(p, *freq), c.mat)
        }
    }
}

/// The distance of a primitive ([`Prim`]; `shaders/lib/sdf_NAME.glsl` follows each formula).
pub fn eval_primitive<T: Real>(prim: &Prim<T>, p: V3<T>) -> T {
    let zero = T::zero();
    match *prim {
        Prim::Sphere { r } => p.length() - r,
        Prim::Cuboid { b, r } => {
            let q = p.abs() - b;
            let outside = q.max_s(zero).length();
            let inside = q.max_element().min(zero);
            outside + inside - r
        }
        Prim::Plane { n, offset } => p.dot(n) + offset,
        Prim::Torus { major, minor } => {
            let qx = (p.x * p.x + p.z * p.z).sqrt() - major;
            (qx * qx + p.y * p.y).sqrt() - minor
        }
        Prim::Cylinder { r, h } => {
            let dx = (p.x * p.x + p.z * p.z).sqrt() - r;
            let dy = p.y.abs() - h;
            let inside = dx.max(dy).min(zero);
            let ox = dx.max(zero);
            let oy = dy.max(zero);
            inside + (ox * ox + oy * oy).sqrt()
        }
        Prim::Capsule { r, h } => {
            let y = p.y - clamp(p.y, -h, h);
            V3::new(p.x, y, p.z).length() - r
        }
    }
}

/// Evaluates a twist, bend or repetition: its child at the warped point.
fn eval_warp<T: Real>(n: &Op<T>, p: V3<T>) -> Sample<T> {
    let zero = T::zero();
    let half = T::of(0.5);
    match n {
        Op::Twist {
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
                    s(far_field(reach, *rate, rad, true, r.d, p), r.mat)
                }
            }
        }
        Op::Bend { rate, reach, child } => {
            let angle = *rate * p.x;
            let (sn, c) = trig::sin_cos(angle);
            let q = V3::new(c * p.x - sn * p.y, sn * p.x + c * p.y, p.z);
            let r = eval(child, q);
            match reach {
                None => r,
                Some(reach) => {
                    let rad = (p.x * p.x + p.y * p.y).sqrt();
                    s(far_field(reach, *rate, rad, false, r.d, p), r.mat)
                }
            }
        }
        Op::Repeat {
            period,
            inv,
            half: limit,
            near,
            child,
        } => {
            let mut q = p;
            let mut cell = V3::splat(zero);
            for i in 0..3 {
                if period[i] > zero {
                    cell[i] = match limit {
                        None => (p[i] * inv[i] + half).floor(),
                        Some(h) => {
                            clamp((p[i] * inv[i] + h[i] + half).floor(), zero, h[i] + h[i]) - h[i]
                        }
                    };
                    q[i] = p[i] - period[i] * cell[i];
                }
            }
            let own = eval(child, q);
            match near {
                None => own,
                Some(near) => super::repeat::union_of_copies(
                    near,
                    *period,
                    *inv,
                    limit.as_ref(),
                    cell,
                    p,
                    own,
                    |q| eval(child, q),
                ),
            }
        }
        other => unreachable!("not a warp: {other:?}"),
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

/// The absolute culling margin at p: `rel · (|p.x| + |p.y| + |p.z| + scale)` (`cull_margin` in
/// `shaders/lib/cull.glsl`).
pub fn cull_margin<T: Real>(p: V3<T>, scale: T, rel: T) -> T {
    rel * (p.x.abs() + p.y.abs() + p.z.abs() + scale)
}

/// The distance a lower bound must exceed for its subtree to be skipped:
/// `max(best, 0) · (1 + rel) + margin` (`cull_threshold`).
pub fn cull_threshold<T: Real>(best: T, margin: T, rel: T) -> T {
    best.max(T::zero()) * (T::one() + rel) + margin
}

/// True when the lower bound at p exceeds `thr`, so the subtree cannot be the nearest
/// (`cull_box`, `cull_radial`).
pub fn culls<T: Real>(b: &Bound<T>, p: V3<T>, thr: T) -> bool {
    let d2 = box_d2(p, b.lo, b.hi);
    match &b.radial {
        None => d2 > thr * thr,
        Some(r) => {
            let w = p - r.centre;
            let a = w[r.plane.0];
            let c = w[r.plane.1];
            let rad = (a * a + c * c).sqrt();
            let f = (r.stretch / (T::one() + r.rate * rad)).min(T::one());
            d2.sqrt() * f > thr
        }
    }
}

/// The running minimum of a culled union.
struct Nearest<T> {
    d: T,
    mat: u32,
    child: u32,
    thr: T,
    margin: T,
    rel: T,
}

impl<T: Real> Nearest<T> {
    /// Takes `b` (of child position `child`) when it is nearer, or as near and earlier.
    fn offer(&mut self, b: Sample<T>, child: u32) {
        if b.d < self.d || (b.d == self.d && child < self.child) {
            self.d = b.d;
            self.mat = b.mat;
            self.child = child;
            self.thr = cull_threshold(self.d, self.margin, self.rel);
        }
    }

    fn take_item(&mut self, item: &Item<T>, p: V3<T>) {
        self.offer(eval(&item.prim, p - item.offset), item.child);
    }

    fn take_items(&mut self, items: &[Item<T>], p: V3<T>) {
        for item in items {
            self.take_item(item, p);
        }
    }
}

/// A culled union (see [`crate::plan::cull`]): the children in the planned order, each skipped when
/// its bound exceeds the threshold; a group first takes the items its grid lists for p's cell
/// (enough when p is inside the grid and the threshold falls below the grid's reach), else walks
/// its BVH depth-first with culling (without a grid, the leaf nearer to p at every level first);
/// the nearest by (distance, child position), which is what the plain left-to-right fold
/// returns.
fn culled_union<T: Real>(u: &CulledUnion<T>, p: V3<T>) -> Sample<T> {
    let big = T::of(crate::plan::BIG);
    let margin = cull_margin(p, u.scale, u.rel);
    let mut near = Nearest {
        d: big,
        mat: u.first_mat,
        child: u32::MAX,
        thr: cull_threshold(big, margin, u.rel),
        margin,
        rel: u.rel,
    };
    for part in &u.parts {
        match part {
            UnionPart::Child { child, guard, node } => {
                if guard.as_ref().is_some_and(|g| culls(g, p, near.thr)) {
                    continue;
                }
                near.offer(eval(node, p), *child);
            }
            UnionPart::Group(g) => {
                let root = &g.nodes[0];
                if box_d2(p, root.lo, root.hi) > near.thr * near.thr {
                    continue;
                }
                let items = |n: &GroupNode<T>| &g.items[n.start as usize..n.end as usize];
                let mut descend = true;
                if let Some(grid) = &g.grid {
                    // The cell lists: the list of the cell holding p (or of the grid's cell
                    // nearest to it) gives the first threshold; inside the grid and below the
                    // reach every unlisted item is culled and the BVH has nothing to add.
                    let (entries, inside) = grid.lookup(p);
                    for &e in entries {
                        near.take_item(&g.items[e as usize], p);
                    }
                    if inside && near.thr < grid.reach {
                        continue;
                    }
                    descend = entries.is_empty();
                }
                let mut first = usize::MAX;
                if descend {
                    // Near-first: the leaf nearer to p at every level, taken first.
                    first = 0;
                    while !g.nodes[first].is_leaf() {
                        let l = first + 1;
                        let r = g.nodes[l].skip as usize;
                        let (nl, nr) = (&g.nodes[l], &g.nodes[r]);
                        first = if box_d2(p, nl.lo, nl.hi) <= box_d2(p, nr.lo, nr.hi) {
                            l
                        } else {
                            r
                        };
                    }
                    near.take_items(items(&g.nodes[first]), p);
                }
                // Then every node depth-first, skipping culled subtrees.
                let mut i = 0;
                while i < g.nodes.len() {
                    if i == first {
                        i += 1;
                        continue;
                    }
                    let n = &g.nodes[i];
                    if box_d2(p, n.lo, n.hi) > near.thr * near.thr {
                        i = n.skip as usize;
                        continue;
                    }
                    near.take_items(items(n), p);
                    i = if n.is_leaf() { n.skip as usize } else { i + 1 };
                }
            }
        }
    }
    s(near.d, near.mat)
}

/// A top union of the march ([`crate::plan::march`]): the minimum by (distance, pre-order
/// index) of the children's distances each times its `1 / L`; a guarded child is skipped where
/// its bound exceeds the threshold times its `L`.
fn march_union<T: Real>(u: &MarchUnion<T>, p: V3<T>) -> Sample<T> {
    let big = T::of(crate::plan::BIG);
    let margin = cull_margin(p, u.scale, u.rel);
    let mut best = big;
    let mut mat = u.first_mat;
    let mut order = u32::MAX;
    let mut thr = cull_threshold(best, margin, u.rel);
    for part in &u.parts {
        if let Some(g) = &part.guard {
            if culls(g, p, thr * part.lipschitz) {
                continue;
            }
        }
        let c = eval(&part.node, p);
        let d = c.d * part.inv_lipschitz;
        if d < best || (d == best && part.order < order) {
            best = d;
            mat = c.mat;
            order = part.order;
            thr = cull_threshold(best, margin, u.rel);
        }
    }
    s(best, mat)
}
