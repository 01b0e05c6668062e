//! The scene tree: primitives, operators, transforms/warps and material assignments.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A coordinate axis, used by twist and mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// The three axes, x first.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// Index of the axis in a vector (x = 0, y = 1, z = 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
    /// The two other axes, in the order (a, b) such that a twist about `self` rotates the (a, b)
    /// plane: x → (y, z), y → (z, x), z → (x, y).
    pub fn plane(self) -> (usize, usize) {
        match self {
            Axis::X => (1, 2),
            Axis::Y => (2, 0),
            Axis::Z => (0, 1),
        }
    }
}

/// Which world coordinates a checker pattern alternates over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum CheckerAxes {
    /// Cells on the xz plane (a floor), as the seed's checker on x and z.
    #[default]
    XZ,
    /// Cells on the xy plane (a wall facing z).
    XY,
    /// Cells on the yz plane (a wall facing x).
    YZ,
    /// A solid 3D checker (cubes).
    XYZ,
}

/// A checker pattern: the material colour alternates with `color` in cells of size `cell`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checker {
    /// The second colour (linear RGB).
    pub color: DVec3,
    /// Edge length of a cell in world units.
    pub cell: f64,
    /// The coordinates the pattern alternates over.
    #[serde(default)]
    pub axes: CheckerAxes,
}

/// A surface material: the seed's (colour, specular power, gloss) triple plus an optional checker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Diffuse colour (linear RGB).
    pub color: DVec3,
    /// Phong specular exponent.
    #[serde(default = "Material::default_specular_power")]
    pub specular_power: f64,
    /// Weight of the specular highlight (0 = none).
    #[serde(default)]
    pub gloss: f64,
    /// Optional checker pattern.
    #[serde(default)]
    pub checker: Option<Checker>,
}

impl Material {
    fn default_specular_power() -> f64 {
        8.0
    }
    /// A plain material of a colour, specular power and gloss.
    pub fn new(color: impl Into<DVec3>, specular_power: f64, gloss: f64) -> Self {
        Material {
            color: color.into(),
            specular_power,
            gloss,
            checker: None,
        }
    }
    /// The same material with a checker pattern.
    pub fn with_checker(mut self, color: impl Into<DVec3>, cell: f64, axes: CheckerAxes) -> Self {
        self.checker = Some(Checker {
            color: color.into(),
            cell,
            axes,
        });
        self
    }
}

impl Default for Material {
    /// Material 0, used where no `Material` node assigns one: light grey, a soft highlight.
    fn default() -> Self {
        Material::new(DVec3::splat(0.8), 8.0, 0.2)
    }
}

/// One node of the scene tree. In RON files each variant is written by its name, for example
/// `Sphere(radius: 1.0)` or `Union([ ... ])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Node {
    // ---- primitives (centred at the origin) ----
    /// A sphere of a radius.
    Sphere {
        /// Radius (> 0).
        radius: f64,
    },
    /// An axis-aligned box of half extents, optionally with rounded edges.
    #[serde(rename = "Box")]
    Cuboid {
        /// Half the edge lengths (each > 0).
        half: DVec3,
        /// Edge rounding radius (0 ≤ rounding ≤ the smallest half extent).
        #[serde(default)]
        rounding: f64,
    },
    /// The half space below a plane: `dot(p, normal) + offset` (normal is normalised).
    Plane {
        /// Plane normal (non-zero; normalised on use).
        normal: DVec3,
        /// Signed offset: the plane is `dot(p, n) = -offset`.
        #[serde(default)]
        offset: f64,
    },
    /// A torus about the y axis.
    Torus {
        /// Distance from the centre to the tube centre (> 0).
        major: f64,
        /// Tube radius (> 0).
        minor: f64,
    },
    /// A capped cylinder along the y axis (the seed's column).
    Cylinder {
        /// Radius (> 0).
        radius: f64,
        /// Half the height (> 0).
        half_height: f64,
    },
    /// A capsule: the points within `radius` of the segment from (0,-h,0) to (0,h,0).
    Capsule {
        /// Radius (> 0).
        radius: f64,
        /// Half the length of the core segment (≥ 0).
        half_height: f64,
    },

    // ---- operators ----
    /// Union of one or more children; the nearer surface's material wins.
    Union(Vec<Node>),
    /// Intersection of one or more children (material of the farthest, i.e. the bounding one).
    Intersection(Vec<Node>),
    /// `base` minus `cut`.
    Subtract {
        /// The solid cut from.
        base: Box<Node>,
        /// The solid removed.
        cut: Box<Node>,
    },
    /// Polynomial smooth union with blend radius `k`.
    SmoothUnion {
        /// Blend radius (> 0).
        k: f64,
        /// The children (at least one).
        children: Vec<Node>,
    },
    /// Polynomial smooth intersection with blend radius `k`.
    SmoothIntersection {
        /// Blend radius (> 0).
        k: f64,
        /// The children (at least one).
        children: Vec<Node>,
    },
    /// Polynomial smooth subtraction with blend radius `k`.
    SmoothSubtract {
        /// Blend radius (> 0).
        k: f64,
        /// The solid cut from.
        base: Box<Node>,
        /// The solid removed.
        cut: Box<Node>,
    },

    // ---- transforms and warps ----
    /// Moves the child by an offset.
    Translate {
        /// The offset.
        offset: DVec3,
        /// The moved node.
        child: Box<Node>,
    },
    /// Rotates the child about an axis through the origin.
    Rotate {
        /// Rotation axis (non-zero).
        axis: DVec3,
        /// Angle in degrees (right-handed).
        degrees: f64,
        /// The rotated node.
        child: Box<Node>,
    },
    /// Uniform scale (the distance is rescaled, so the field stays a distance).
    Scale {
        /// Scale factor (> 0).
        factor: f64,
        /// The scaled node.
        child: Box<Node>,
    },
    /// Twist about an axis: the plane across the axis is rotated by `rate` radians per unit along it.
    Twist {
        /// The twist axis.
        axis: Axis,
        /// Radians per unit length.
        rate: f64,
        /// The twisted node.
        child: Box<Node>,
    },
    /// Bend: the (x, y) plane is rotated by `rate · x` radians, bending the x axis.
    Bend {
        /// Radians per unit length along x.
        rate: f64,
        /// The bent node.
        child: Box<Node>,
    },
    /// Domain repetition with a period per axis (0 = no repetition on that axis), infinite or
    /// limited to `count` copies per axis (centred on the origin).
    Repeat {
        /// Cell size per axis (≥ 0; 0 leaves the axis alone).
        period: DVec3,
        /// Number of copies per axis (each ≥ 1); absent = infinite.
        #[serde(default)]
        count: Option<[u32; 3]>,
        /// The repeated node.
        child: Box<Node>,
    },
    /// Mirror across the plane `axis = 0`: the child is seen on both sides.
    Mirror {
        /// Normal axis of the mirror plane.
        axis: Axis,
        /// The mirrored node.
        child: Box<Node>,
    },
    /// Inflates the child by a radius (rounds its edges).
    Round {
        /// Offset (≥ 0).
        radius: f64,
        /// The rounded node.
        child: Box<Node>,
    },
    /// A shell of a thickness around the child's surface.
    Onion {
        /// Half the shell thickness (> 0).
        thickness: f64,
        /// The hollowed node.
        child: Box<Node>,
    },
    /// Adds smooth periodic noise `amplitude · sin(fx)·sin(fy)·sin(fz)` (f = frequency) to the
    /// distance: the seed's "bumpy surfaces". The noise's gradient norm is at most 1.
    Displace {
        /// Noise amplitude.
        amplitude: f64,
        /// Noise frequency in radians per unit.
        frequency: f64,
        /// The displaced node.
        child: Box<Node>,
    },

    // ---- materials ----
    /// Assigns a material to every surface of a subtree (the seed's `colorize`), unless a
    /// `Material` node deeper down overrides it.
    Material {
        /// The material.
        material: Material,
        /// The coloured subtree.
        child: Box<Node>,
    },
}

/// The pattern of every primitive variant of [`Node`] — a new primitive is added here, beside
/// its variant — so that matches on nodes stay exhaustive without listing the primitives (their
/// parameters are handled in `scene/primitive.rs`).
macro_rules! any_primitive {
    () => {
        $crate::scene::Node::Sphere { .. }
            | $crate::scene::Node::Cuboid { .. }
            | $crate::scene::Node::Plane { .. }
            | $crate::scene::Node::Torus { .. }
            | $crate::scene::Node::Cylinder { .. }
            | $crate::scene::Node::Capsule { .. }
    };
}
pub(crate) use any_primitive;

impl Node {
    /// The lower-case name of the node kind, used in node paths (`root.union[2].twist.rate`).
    pub fn kind(&self) -> &'static str {
        match self {
            Node::Sphere { .. } => "sphere",
            Node::Cuboid { .. } => "box",
            Node::Plane { .. } => "plane",
            Node::Torus { .. } => "torus",
            Node::Cylinder { .. } => "cylinder",
            Node::Capsule { .. } => "capsule",
            Node::Union(_) => "union",
            Node::Intersection(_) => "intersection",
            Node::Subtract { .. } => "subtract",
            Node::SmoothUnion { .. } => "smooth_union",
            Node::SmoothIntersection { .. } => "smooth_intersection",
            Node::SmoothSubtract { .. } => "smooth_subtract",
            Node::Translate { .. } => "translate",
            Node::Rotate { .. } => "rotate",
            Node::Scale { .. } => "scale",
            Node::Twist { .. } => "twist",
            Node::Bend { .. } => "bend",
            Node::Repeat { .. } => "repeat",
            Node::Mirror { .. } => "mirror",
            Node::Round { .. } => "round",
            Node::Onion { .. } => "onion",
            Node::Displace { .. } => "displace",
            Node::Material { .. } => "material",
        }
    }

    /// The children of this node with the path segment that names each (`[2]`, `.base`, …
    /// relative to this node's path; unary nodes use an empty segment).
    pub fn children(&self) -> Vec<(String, &Node)> {
        let mut out = Vec::new();
        self.for_each_child(|c| out.push((self.child_segment(out.len()), c)));
        out
    }

    /// The path segment of this node's `i`-th child ([`Node::children`]).
    fn child_segment(&self, i: usize) -> String {
        match self {
            Node::Union(_)
            | Node::Intersection(_)
            | Node::SmoothUnion { .. }
            | Node::SmoothIntersection { .. } => format!("[{i}]"),
            Node::Subtract { .. } | Node::SmoothSubtract { .. } if i == 0 => ".base".into(),
            Node::Subtract { .. } | Node::SmoothSubtract { .. } => ".cut".into(),
            _ => String::new(),
        }
    }

    /// Calls `f` on each child of this node, in [`Node::children`]'s order, without naming them.
    pub fn for_each_child<'a>(&'a self, mut f: impl FnMut(&'a Node)) {
        match self {
            any_primitive!() => {}
            Node::Union(c)
            | Node::Intersection(c)
            | Node::SmoothUnion { children: c, .. }
            | Node::SmoothIntersection { children: c, .. } => c.iter().for_each(f),
            Node::Subtract { base, cut } | Node::SmoothSubtract { base, cut, .. } => {
                f(base);
                f(cut);
            }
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
            | Node::Material { child, .. } => f(child),
        }
    }

    /// Whether this subtree is more than `levels` nodes deep (this one is the first level),
    /// found without recursion, so any tree can be asked.
    pub fn deeper_than(&self, levels: usize) -> bool {
        let mut stack = vec![(self, 1usize)];
        while let Some((n, depth)) = stack.pop() {
            if depth > levels {
                return true;
            }
            n.for_each_child(|c| stack.push((c, depth + 1)));
        }
        false
    }

    /// Number of nodes in this subtree, this one included.
    pub fn node_count(&self) -> usize {
        1 + self
            .children()
            .iter()
            .map(|(_, c)| c.node_count())
            .sum::<usize>()
    }

    /// Number of primitive leaves in this subtree.
    pub fn primitive_count(&self) -> usize {
        let kids = self.children();
        if kids.is_empty() {
            1
        } else {
            kids.iter().map(|(_, c)| c.primitive_count()).sum()
        }
    }
}
