//! A random scene-tree generator that covers the grammar: every node kind at every position (the
//! root included), operators with one to many children (three and more often for the smooth
//! ones), nested warps, compositions of repetitions and mirrors, and extreme but valid
//! parameters (large twist and bend rates, blend radii, rotation angles of many turns, scales of
//! 10⁻⁵ to 10⁵ undone by an inner scale, translations far out and back, children wider than their
//! repetition cell or off its centre, zero roundings, rounding up to the smallest half extent).
//!
//! Coverage is tied to [`Node`]: [`Kind::of`] and [`Generator::make`] match every variant without
//! a wildcard, so a new node kind without generator support does not compile. Scenes around the
//! trees (camera, lights, settings, scales): [`super::scenes::random_scene`].

use glam::DVec3;

use crate::scene::builder::*;
use crate::scene::{Axis, CheckerAxes, Material, Node};

use crate::rng::Rng;

/// The salt of the generator's sequences (the seeds of tests/oracle-regressions name them).
pub const SALT: u64 = 0x6A09_E667_F3BC_C909;

/// The generator's source of randomness for a seed: [`Rng`] with [`SALT`].
pub fn rng(seed: u64) -> Rng {
    Rng::with_salt(seed, SALT)
}

/// The kinds of [`Node`], one per variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs)]
pub enum Kind {
    Sphere,
    Cuboid,
    Plane,
    Torus,
    Cylinder,
    Capsule,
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
    Mirror,
    Round,
    Onion,
    Displace,
    Material,
}

impl Kind {
    /// Every kind.
    pub const ALL: [Kind; 23] = [
        Kind::Sphere,
        Kind::Cuboid,
        Kind::Plane,
        Kind::Torus,
        Kind::Cylinder,
        Kind::Capsule,
        Kind::Union,
        Kind::Intersection,
        Kind::Subtract,
        Kind::SmoothUnion,
        Kind::SmoothIntersection,
        Kind::SmoothSubtract,
        Kind::Translate,
        Kind::Rotate,
        Kind::Scale,
        Kind::Twist,
        Kind::Bend,
        Kind::Repeat,
        Kind::Mirror,
        Kind::Round,
        Kind::Onion,
        Kind::Displace,
        Kind::Material,
    ];

    /// The kind of a node (every variant named: a new one does not compile without a kind).
    pub fn of(n: &Node) -> Kind {
        match n {
            Node::Sphere { .. } => Kind::Sphere,
            Node::Cuboid { .. } => Kind::Cuboid,
            Node::Plane { .. } => Kind::Plane,
            Node::Torus { .. } => Kind::Torus,
            Node::Cylinder { .. } => Kind::Cylinder,
            Node::Capsule { .. } => Kind::Capsule,
            Node::Union(_) => Kind::Union,
            Node::Intersection(_) => Kind::Intersection,
            Node::Subtract { .. } => Kind::Subtract,
            Node::SmoothUnion { .. } => Kind::SmoothUnion,
            Node::SmoothIntersection { .. } => Kind::SmoothIntersection,
            Node::SmoothSubtract { .. } => Kind::SmoothSubtract,
            Node::Translate { .. } => Kind::Translate,
            Node::Rotate { .. } => Kind::Rotate,
            Node::Scale { .. } => Kind::Scale,
            Node::Twist { .. } => Kind::Twist,
            Node::Bend { .. } => Kind::Bend,
            Node::Repeat { .. } => Kind::Repeat,
            Node::Mirror { .. } => Kind::Mirror,
            Node::Round { .. } => Kind::Round,
            Node::Onion { .. } => Kind::Onion,
            Node::Displace { .. } => Kind::Displace,
            Node::Material { .. } => Kind::Material,
        }
    }

    /// True for the primitives (leaves).
    pub fn is_primitive(self) -> bool {
        matches!(
            self,
            Kind::Sphere
                | Kind::Cuboid
                | Kind::Plane
                | Kind::Torus
                | Kind::Cylinder
                | Kind::Capsule
        )
    }
}

/// How wild the generated parameters are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Operator levels at most.
    pub max_depth: u32,
    /// Most children of a union or smooth union.
    pub max_children: u32,
    /// Probability that a node takes an extreme (but valid) parameter set.
    pub extreme: f64,
}

impl Default for Profile {
    fn default() -> Self {
        Profile {
            max_depth: 4,
            max_children: 6,
            extreme: 0.3,
        }
    }
}

/// The tree generator.
#[derive(Debug, Clone)]
pub struct Generator {
    /// Its randomness.
    pub rng: Rng,
    /// Its profile.
    pub profile: Profile,
}

/// The node with its first child replaced.
pub fn with_first_child(mut n: Node, c: Node) -> Node {
    match &mut n {
        Node::Union(k) | Node::Intersection(k) => k[0] = c,
        Node::SmoothUnion { children, .. } | Node::SmoothIntersection { children, .. } => {
            children[0] = c
        }
        Node::Subtract { base, .. } | Node::SmoothSubtract { base, .. } => **base = c,
        Node::Translate { child, .. }
        | Node::Rotate { child, .. }
        | Node::Scale { child, .. }
        | Node::Twist { child, .. }
        | Node::Bend { child, .. }
        | Node::Repeat { child, .. }
        | Node::Mirror { child, .. }
        | Node::Round { child, .. }
        | Node::Onion { child, .. }
        | Node::Displace { child, .. }
        | Node::Material { child, .. } => **child = c,
        Node::Sphere { .. }
        | Node::Cuboid { .. }
        | Node::Plane { .. }
        | Node::Torus { .. }
        | Node::Cylinder { .. }
        | Node::Capsule { .. } => {}
    }
    n
}

/// Every (parent, child) pair of kinds with `parent` an operator or wrapper, in a fixed order.
pub fn kind_pairs() -> Vec<(Kind, Kind)> {
    Kind::ALL
        .iter()
        .filter(|p| !p.is_primitive())
        .flat_map(|&p| Kind::ALL.iter().map(move |&c| (p, c)))
        .collect()
}

/// A random material.
pub fn material(rng: &mut Rng) -> Material {
    let gloss = if rng.chance(0.6) {
        rng.range(0.0, 0.8)
    } else {
        0.0
    };
    let mut m = Material::new(rng.vec(0.1, 1.0), rng.range(2.0, 60.0), gloss);
    if rng.chance(0.25) {
        let axes = rng.pick(&[
            CheckerAxes::XZ,
            CheckerAxes::XY,
            CheckerAxes::YZ,
            CheckerAxes::XYZ,
        ]);
        m = m.with_checker(rng.vec(0.0, 1.0), rng.range(0.15, 0.6), axes);
    }
    m
}

impl Generator {
    /// A generator of a seed and profile.
    pub fn new(seed: u64, profile: Profile) -> Generator {
        Generator {
            rng: rng(seed),
            profile,
        }
    }

    fn wild(&mut self) -> bool {
        let p = self.profile.extreme;
        self.rng.chance(p)
    }

    /// A random tree of at most `depth` operator levels whose root is of kind `root`.
    pub fn tree(&mut self, root: Kind, depth: u32) -> Node {
        self.make(root, depth)
    }

    /// A node of kind `parent` whose first child is a node of kind `child` (so that a run of
    /// seeds can cover every pair, see [`super::scenes::random_scene`]); `parent` must have
    /// children.
    pub fn pair(&mut self, parent: Kind, child: Kind, depth: u32) -> Node {
        let d = depth.max(2);
        let n = self.make_kind(parent, d);
        let c = self.make_kind(child, d - 1);
        with_first_child(n, c)
    }

    /// A node of `kind`: a repetition may come wrapped in an intersection that bounds it, so
    /// the first of up to 16 draws of the kind asked for (the parent and the child of a forced
    /// pair alike: with the child drawn once, whether a pair with a repetition below was ever
    /// generated was luck).
    fn make_kind(&mut self, kind: Kind, depth: u32) -> Node {
        (0..16)
            .map(|_| self.make(kind, depth))
            .find(|n| Kind::of(n) == kind)
            .unwrap_or_else(|| self.make(kind, depth))
    }

    /// A random subtree of at most `depth` levels (a primitive at depth 0).
    pub fn node(&mut self, depth: u32) -> Node {
        let kind = if depth == 0 || self.rng.chance(0.2) {
            self.rng.pick(&[
                Kind::Sphere,
                Kind::Cuboid,
                Kind::Torus,
                Kind::Cylinder,
                Kind::Capsule,
                Kind::Cuboid,
                Kind::Sphere,
            ])
        } else {
            // Planes are rare inside trees: an unbounded half space swallows the camera.
            loop {
                let k = self.rng.pick(&Kind::ALL);
                if k != Kind::Plane || self.rng.chance(0.6) {
                    break k;
                }
            }
        };
        self.make(kind, depth)
    }

    fn children(&mut self, lo: u32, depth: u32) -> Vec<Node> {
        let hi = self.profile.max_children.max(lo);
        let n = if self.rng.chance(0.5) {
            self.rng.int(lo, lo.max(3).min(hi))
        } else {
            self.rng.int(lo, hi)
        };
        (0..n)
            .map(|_| {
                let c = self.node(depth);
                if self.rng.chance(0.6) {
                    let o = self.rng.vec(-0.6, 0.6);
                    c.translate(o)
                } else {
                    c
                }
            })
            .collect()
    }

    /// A node of a kind (every kind has a rule: a new one does not compile without one).
    pub fn make(&mut self, kind: Kind, depth: u32) -> Node {
        let d = depth.saturating_sub(1);
        match kind {
            Kind::Sphere => sphere(self.rng.range(0.15, 0.8)),
            Kind::Cuboid => {
                let half = self.rng.vec(0.12, 0.7);
                let rounding = match self.rng.int(0, 3) {
                    0 => 0.0,
                    // The largest valid rounding: every edge fully round.
                    1 => half.min_element(),
                    _ => self.rng.range(0.0, half.min_element()),
                };
                rounded_box(half, rounding)
            }
            Kind::Plane => {
                let n = self.rng.unit_vec();
                let o = self.rng.range(-0.3, 0.3);
                plane(n, o)
            }
            Kind::Torus => {
                let major = self.rng.range(0.2, 0.7);
                torus(major, self.rng.range(0.05, major.min(0.3)))
            }
            Kind::Cylinder => cylinder(self.rng.range(0.1, 0.6), self.rng.range(0.1, 0.8)),
            Kind::Capsule => capsule(self.rng.range(0.08, 0.4), self.rng.range(0.0, 0.6)),
            Kind::Union => union(self.children(1, d)),
            Kind::Intersection => {
                let n = self.rng.int(1, 4);
                intersection((0..n).map(|_| self.node(d)))
            }
            Kind::Subtract => {
                let base = self.node(d);
                let cut = self.node(d).scale(self.rng.range(0.4, 0.9));
                let o = self.rng.vec(-0.5, 0.5);
                base.subtract(cut.translate(o))
            }
            Kind::SmoothUnion | Kind::SmoothIntersection | Kind::SmoothSubtract => {
                self.smooth(kind, d)
            }
            Kind::Translate => self.translate(d),
            Kind::Rotate => {
                let axis = self.rng.unit_vec();
                let degrees = if self.wild() {
                    // Many turns: the angle's rounding at large values.
                    360.0 * f64::from(self.rng.int(1, 40)) + self.rng.range(-180.0, 180.0)
                } else {
                    self.rng.range(-180.0, 180.0)
                };
                self.node(d).rotate(axis, degrees)
            }
            Kind::Scale => self.scale(d),
            Kind::Twist => {
                let rate = if self.wild() {
                    self.rng.range(-12.0, 12.0)
                } else {
                    self.rng.range(-4.0, 4.0)
                };
                let axis = self.rng.pick(&Axis::ALL);
                self.node(d).twist(axis, rate)
            }
            Kind::Bend => {
                let rate = if self.wild() {
                    self.rng.range(-5.0, 5.0)
                } else {
                    self.rng.range(-2.0, 2.0)
                };
                self.node(d).bend(rate)
            }
            Kind::Repeat => self.repeat(d),
            Kind::Mirror => {
                let axis = self.rng.pick(&Axis::ALL);
                let child = self.node(d);
                if self.rng.chance(0.4) {
                    child.mirror(axis)
                } else {
                    let mut off = DVec3::ZERO;
                    off[axis.index()] = self.rng.range(-0.5, 0.7);
                    child.translate(off).mirror(axis)
                }
            }
            Kind::Round => {
                let r = if self.rng.chance(0.2) {
                    0.0
                } else {
                    self.rng.range(0.0, 0.15)
                };
                self.node(d).round(r)
            }
            Kind::Onion => {
                let t = self.rng.range(0.03, 0.12);
                self.node(d).onion(t)
            }
            Kind::Displace => {
                let (amp, freq) = if self.wild() {
                    (self.rng.range(-0.03, 0.03), self.rng.range(12.0, 30.0))
                } else {
                    (self.rng.range(-0.08, 0.08), self.rng.range(2.0, 12.0))
                };
                self.node(d).displace(amp, freq)
            }
            Kind::Material => {
                let m = material(&mut self.rng);
                self.node(d).material(m)
            }
        }
    }

    /// A smooth union (k up to 1.5 in the extreme, three and more children for 60 %), smooth
    /// intersection or smooth subtraction.
    fn smooth(&mut self, kind: Kind, d: u32) -> Node {
        match kind {
            Kind::SmoothUnion => {
                let k = if self.wild() {
                    self.rng.range(0.6, 1.5)
                } else {
                    self.rng.range(0.05, 0.6)
                };
                let lo = if self.rng.chance(0.6) { 3 } else { 1 };
                smooth_union(k, self.children(lo, d))
            }
            Kind::SmoothIntersection => {
                let k = self.rng.range(0.02, 0.5);
                let n = if self.rng.chance(0.6) {
                    self.rng.int(3, 4)
                } else {
                    self.rng.int(1, 2)
                };
                smooth_intersection(k, (0..n).map(|_| self.node(d)))
            }
            _ => {
                let k = self.rng.range(0.02, 0.4);
                let base = self.node(d);
                let o = self.rng.vec(-0.5, 0.5);
                let cut = self.node(d).scale(0.7).translate(o);
                base.smooth_subtract(k, cut)
            }
        }
    }

    fn translate(&mut self, d: u32) -> Node {
        let o = self.rng.vec(-0.6, 0.6);
        if self.wild() {
            // Far out and back: large intermediate coordinates.
            let far = self.rng.unit_vec() * 10f64.powf(self.rng.range(2.0, 5.0));
            self.node(d).translate(-far).translate(far + o)
        } else {
            self.node(d).translate(o)
        }
    }

    fn scale(&mut self, d: u32) -> Node {
        let f = self.rng.range(0.5, 1.6);
        if self.wild() {
            // A scale of 1e-5..1e5 undone by the inner one: the world size is f, the child's
            // own coordinates are 1/s times the world's.
            let s = 10f64.powf(self.rng.range(-5.0, 5.0));
            self.node(d).scale(f / s).scale(s)
        } else {
            self.node(d).scale(f)
        }
    }

    fn repeat(&mut self, d: u32) -> Node {
        let mut period = DVec3::ZERO;
        let axes = self.rng.int(1, 3);
        for _ in 0..axes {
            let i = self.rng.int(0, 2) as usize;
            period[i] = self.rng.range(0.6, 1.8);
        }
        let limited = self.rng.chance(0.7);
        let count = limited.then(|| [0; 3].map(|_| self.rng.int(1, 4)));
        let smallest = (0..3)
            .filter(|&i| period[i] > 0.0)
            .map(|i| period[i])
            .fold(f64::INFINITY, f64::min);
        // Most children fit their cell, centred; some are off-centre or wider than the cell,
        // some are whatever the generator made (unit size: about a cell).
        // A third of the children are of a kind drawn from every kind but the plane (a deep
        // operator under a repetition is rare by chance alone), the others any subtree.
        let mut child = if self.rng.chance(0.35) {
            let kind = loop {
                let k = self.rng.pick(&Kind::ALL);
                if k != Kind::Plane {
                    break k;
                }
            };
            self.make(kind, d.max(1))
        } else {
            self.node(d)
        };
        if self.rng.chance(0.6) {
            let fit = match self.rng.int(0, 3) {
                0 => self.rng.range(0.7, 1.3),
                _ => self.rng.range(0.25, 0.45),
            } * smallest;
            child = child.scale(fit);
            if self.rng.chance(0.3) {
                let o = self.rng.vec(-0.4, 0.4) * smallest;
                child = child.translate(o);
            }
        }
        let node = Node::Repeat {
            period,
            count,
            child: Box::new(child),
        };
        if limited || self.rng.chance(0.3) {
            node
        } else {
            // An infinite repetition bounded by an intersection.
            let half = self.rng.vec(0.6, 1.4);
            intersection([node, cuboid(half)])
        }
    }
}
