//! A Rust builder API for scenes: free functions make primitives and operators, methods on
//! [`Node`] wrap a node in a transform, warp or material, and methods on [`Scene`] set the rest.
//!
//! ```
//! use sdfmarch::scene::builder::*;
//! use sdfmarch::scene::{Axis, Material, Scene};
//!
//! let column = cuboid([0.3, 1.0, 0.3]).twist(Axis::Y, 1.2).translate([0.0, 1.0, 0.0]);
//! let scene = Scene::new(union([column, sphere(0.5).translate([1.0, 0.5, 0.0])]))
//!     .with_camera([0.0, 1.5, -5.0], [0.0, 0.7, 0.0], 45.0);
//! assert!(scene.validate().is_ok());
//! ```

use glam::DVec3;

use super::{Axis, Camera, Light, Material, Node, Scene, Settings};

/// A sphere.
pub fn sphere(radius: f64) -> Node {
    Node::Sphere { radius }
}
/// A box of half extents.
pub fn cuboid(half: impl Into<DVec3>) -> Node {
    Node::Cuboid {
        half: half.into(),
        rounding: 0.0,
    }
}
/// A box with rounded edges.
pub fn rounded_box(half: impl Into<DVec3>, rounding: f64) -> Node {
    Node::Cuboid {
        half: half.into(),
        rounding,
    }
}
/// The half space `dot(p, normal) + offset ≤ 0`.
pub fn plane(normal: impl Into<DVec3>, offset: f64) -> Node {
    Node::Plane {
        normal: normal.into(),
        offset,
    }
}
/// A torus about y.
pub fn torus(major: f64, minor: f64) -> Node {
    Node::Torus { major, minor }
}
/// A capped cylinder along y.
pub fn cylinder(radius: f64, half_height: f64) -> Node {
    Node::Cylinder {
        radius,
        half_height,
    }
}
/// A capsule along y.
pub fn capsule(radius: f64, half_height: f64) -> Node {
    Node::Capsule {
        radius,
        half_height,
    }
}
/// Union of nodes (nearest material wins).
pub fn union(children: impl IntoIterator<Item = Node>) -> Node {
    Node::Union(children.into_iter().collect())
}
/// Intersection of nodes.
pub fn intersection(children: impl IntoIterator<Item = Node>) -> Node {
    Node::Intersection(children.into_iter().collect())
}
/// Smooth union with blend radius k.
pub fn smooth_union(k: f64, children: impl IntoIterator<Item = Node>) -> Node {
    Node::SmoothUnion {
        k,
        children: children.into_iter().collect(),
    }
}
/// Smooth intersection with blend radius k.
pub fn smooth_intersection(k: f64, children: impl IntoIterator<Item = Node>) -> Node {
    Node::SmoothIntersection {
        k,
        children: children.into_iter().collect(),
    }
}

impl Node {
    /// `self` minus `cut`.
    pub fn subtract(self, cut: Node) -> Node {
        Node::Subtract {
            base: Box::new(self),
            cut: Box::new(cut),
        }
    }
    /// `self` minus `cut`, blended with radius k.
    pub fn smooth_subtract(self, k: f64, cut: Node) -> Node {
        Node::SmoothSubtract {
            k,
            base: Box::new(self),
            cut: Box::new(cut),
        }
    }
    /// Moved by an offset.
    pub fn translate(self, offset: impl Into<DVec3>) -> Node {
        Node::Translate {
            offset: offset.into(),
            child: Box::new(self),
        }
    }
    /// Rotated about an axis by degrees.
    pub fn rotate(self, axis: impl Into<DVec3>, degrees: f64) -> Node {
        Node::Rotate {
            axis: axis.into(),
            degrees,
            child: Box::new(self),
        }
    }
    /// Uniformly scaled.
    pub fn scale(self, factor: f64) -> Node {
        Node::Scale {
            factor,
            child: Box::new(self),
        }
    }
    /// Twisted about an axis by `rate` radians per unit.
    pub fn twist(self, axis: Axis, rate: f64) -> Node {
        Node::Twist {
            axis,
            rate,
            child: Box::new(self),
        }
    }
    /// Bent along x by `rate` radians per unit.
    pub fn bend(self, rate: f64) -> Node {
        Node::Bend {
            rate,
            child: Box::new(self),
        }
    }
    /// Repeated infinitely with a period per axis (0 = not on that axis).
    pub fn repeat(self, period: impl Into<DVec3>) -> Node {
        Node::Repeat {
            period: period.into(),
            count: None,
            child: Box::new(self),
        }
    }
    /// Repeated `count` times per axis, centred.
    pub fn repeat_n(self, period: impl Into<DVec3>, count: [u32; 3]) -> Node {
        Node::Repeat {
            period: period.into(),
            count: Some(count),
            child: Box::new(self),
        }
    }
    /// Mirrored across the plane `axis = 0`.
    pub fn mirror(self, axis: Axis) -> Node {
        Node::Mirror {
            axis,
            child: Box::new(self),
        }
    }
    /// Inflated by a radius.
    pub fn round(self, radius: f64) -> Node {
        Node::Round {
            radius,
            child: Box::new(self),
        }
    }
    /// Hollowed into a shell.
    pub fn onion(self, thickness: f64) -> Node {
        Node::Onion {
            thickness,
            child: Box::new(self),
        }
    }
    /// Displaced by smooth noise.
    pub fn displace(self, amplitude: f64, frequency: f64) -> Node {
        Node::Displace {
            amplitude,
            frequency,
            child: Box::new(self),
        }
    }
    /// Coloured with a material.
    pub fn material(self, material: Material) -> Node {
        Node::Material {
            material,
            child: Box::new(self),
        }
    }
}

impl Scene {
    /// Sets the camera (vertical field of view in degrees, y up).
    pub fn with_camera(
        mut self,
        eye: impl Into<DVec3>,
        target: impl Into<DVec3>,
        fov: f64,
    ) -> Scene {
        self.camera = Camera {
            eye: eye.into(),
            target: target.into(),
            up: DVec3::Y,
            fov,
        };
        self
    }
    /// Replaces the lights with one light.
    pub fn with_light(mut self, light: Light) -> Scene {
        self.lights = vec![light];
        self
    }
    /// Adds a light.
    pub fn add_light(mut self, light: Light) -> Scene {
        self.lights.push(light);
        self
    }
    /// Sets the marcher settings.
    pub fn with_settings(mut self, settings: Settings) -> Scene {
        self.settings = settings;
        self
    }
}
