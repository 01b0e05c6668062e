//! Values a render precision cannot hold: [`Scene::check_precision`] refuses, by node path, a
//! value that overflows the precision (infinite there) and a scale-like value (a radius, a
//! smoothing `k`, a scale factor, a rate, an epsilon, ...) that vanishes in it (below its
//! smallest normal number, which GPUs flush to zero), and a product of nested scales that does
//! either. `SmoothUnion(k: 1e-308)` is valid f64 arithmetic but 0 in f32: the kernel divides by
//! it and every pixel runs out of steps, while the f32 CPU reference draws plain spheres.
//!
//! The walk is generic: every number of the scene's serde form is checked under its field
//! name, so a new node kind or setting is covered without being listed here. Fields that only
//! move or colour things (positions, offsets, directions, colours, angles) are checked for
//! overflow only: a vanishing offset is just no offset.

use serde_json::Value;

use super::{Node, Result, Scene, SceneError};
use crate::precision::Precision;

/// Fields whose vanishing changes nothing that matters (a zero offset, a zero colour
/// component): checked for overflow only.
const ADDITIVE: &[&str] = &[
    "offset",
    "position",
    "eye",
    "target",
    "up",
    "direction",
    "normal",
    "axis",
    "degrees",
    "color",
    "top",
    "bottom",
    "ambient",
    "intensity",
    "gloss",
    "specular_power",
    "strength",
    "relaxation",
];

/// Keys under which a node's children are serialised.
const CHILD_KEYS: &[&str] = &["child", "children", "base", "cut"];

/// The smallest normal and the largest finite number of a precision.
fn range(p: Precision) -> (f64, f64) {
    match p {
        Precision::F32 => (f64::from(f32::MIN_POSITIVE), f64::from(f32::MAX)),
        Precision::F64 => (f64::MIN_POSITIVE, f64::MAX),
    }
}

/// Why `v` cannot be held in `p` (`scale_like`: whether vanishing matters), or `None`.
fn problem(v: f64, p: Precision, scale_like: bool) -> Option<String> {
    let (min, max) = range(p);
    if v.abs() > max {
        Some(format!(
            "{v:e} overflows {p} (its largest number is {max:.3e}): the render would compute \
             with infinity; use a smaller value"
        ))
    } else if scale_like && v != 0.0 && v.abs() < min {
        let other = match p {
            Precision::F32 => " or render in f64",
            Precision::F64 => "",
        };
        Some(format!(
            "{v:e} vanishes in {p} (below its smallest normal number {min:.3e}, which devices \
             flush to 0): use a value of at least {min:.3e}{other}"
        ))
    } else {
        None
    }
}

fn invalid(path: &str, message: String) -> SceneError {
    SceneError::Invalid {
        path: path.to_string(),
        message,
    }
}

/// A path built only when an error names it (a scene of a million nodes is checked without
/// writing a million paths).
type Path<'a> = &'a dyn Fn() -> String;

/// Checks every number under `value` at `path` (`field`: the name it was found under).
fn walk(value: &Value, path: Path, field: &str, p: Precision) -> Result<()> {
    match value {
        Value::Number(n) => match n.as_f64() {
            Some(v) => match problem(v, p, !ADDITIVE.contains(&field)) {
                Some(m) => Err(invalid(&path(), m)),
                None => Ok(()),
            },
            None => Ok(()),
        },
        Value::Array(items) => {
            // A vector's components keep the vector's name; a list's items get their index.
            let vector = items.iter().all(Value::is_number);
            for (i, v) in items.iter().enumerate() {
                let here = || {
                    if vector {
                        path()
                    } else {
                        format!("{}[{i}]", path())
                    }
                };
                walk(v, &here, field, p)?;
            }
            Ok(())
        }
        Value::Object(map) => {
            // An enum variant (`{"Point": {...}}`) adds nothing to the path.
            if map.len() == 1
                && let Some((k, v)) = map.iter().next()
                && k.starts_with(|c: char| c.is_ascii_uppercase())
            {
                return walk(v, path, field, p);
            }
            for (k, v) in map {
                walk(v, &|| format!("{}.{k}", path()), k, p)?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The serde body of a node's variant (`{"Sphere": {...}}` → `{...}`).
fn body(json: &Value) -> &Value {
    match json {
        Value::Object(m) if m.len() == 1 => m.values().next().expect("one entry"),
        other => other,
    }
}

/// The node with its children left out (empty lists, a unit sphere for a boxed child): what
/// is serialised of each node, so that a scene of a million nodes is never one JSON value.
fn shallow(n: &Node) -> Node {
    let leaf = || Box::new(Node::Sphere { radius: 1.0 });
    match n {
        Node::Union(_) => Node::Union(Vec::new()),
        Node::Intersection(_) => Node::Intersection(Vec::new()),
        Node::SmoothUnion { k, .. } => Node::SmoothUnion {
            k: *k,
            children: Vec::new(),
        },
        Node::SmoothIntersection { k, .. } => Node::SmoothIntersection {
            k: *k,
            children: Vec::new(),
        },
        Node::Subtract { .. } => Node::Subtract {
            base: leaf(),
            cut: leaf(),
        },
        Node::SmoothSubtract { k, .. } => Node::SmoothSubtract {
            k: *k,
            base: leaf(),
            cut: leaf(),
        },
        Node::Translate { offset, .. } => Node::Translate {
            offset: *offset,
            child: leaf(),
        },
        Node::Rotate { axis, degrees, .. } => Node::Rotate {
            axis: *axis,
            degrees: *degrees,
            child: leaf(),
        },
        Node::Scale { factor, .. } => Node::Scale {
            factor: *factor,
            child: leaf(),
        },
        Node::Twist { axis, rate, .. } => Node::Twist {
            axis: *axis,
            rate: *rate,
            child: leaf(),
        },
        Node::Bend { rate, .. } => Node::Bend {
            rate: *rate,
            child: leaf(),
        },
        Node::Repeat { period, count, .. } => Node::Repeat {
            period: *period,
            count: *count,
            child: leaf(),
        },
        Node::Mirror { axis, .. } => Node::Mirror {
            axis: *axis,
            child: leaf(),
        },
        Node::Round { radius, .. } => Node::Round {
            radius: *radius,
            child: leaf(),
        },
        Node::Onion { thickness, .. } => Node::Onion {
            thickness: *thickness,
            child: leaf(),
        },
        Node::Displace {
            amplitude,
            frequency,
            ..
        } => Node::Displace {
            amplitude: *amplitude,
            frequency: *frequency,
            child: leaf(),
        },
        Node::Material { material, .. } => Node::Material {
            material: material.clone(),
            child: leaf(),
        },
        leaf @ (crate::scene::any_primitive!()) => leaf.clone(),
    }
}

/// Checks a node's own values (its serde form without its children, [`shallow`]), then its
/// children's, with the product of the scales above (`scale`).
fn walk_node(n: &Node, path: Path, scale: f64, p: Precision) -> Result<()> {
    let here = || format!("{}.{}", path(), n.kind());
    let json = serde_json::to_value(shallow(n)).map_err(|e| invalid(&here(), e.to_string()))?;
    if let Value::Object(map) = body(&json) {
        for (k, v) in map
            .iter()
            .filter(|(k, _)| !CHILD_KEYS.contains(&k.as_str()))
        {
            walk(v, &|| format!("{}.{k}", here()), k, p)?;
        }
    }
    let scale = match n {
        Node::Scale { factor, .. } => {
            let s = scale * factor;
            if let Some(m) = problem(s, p, true) {
                return Err(invalid(
                    &format!("{}.factor", here()),
                    format!("with the scales above it, the scale here is {m}"),
                ));
            }
            s
        }
        _ => scale,
    };
    for (seg, child) in n.children() {
        walk_node(child, &|| format!("{}{seg}", here()), scale, p)?;
    }
    Ok(())
}

impl Scene {
    /// Checks that every value of the scene can be held in `precision`: none overflows it, and no
    /// scale-like value (a radius, a smoothing `k`, a scale factor or a product of nested ones, a
    /// rate, an epsilon) vanishes in it (below its smallest normal number, which devices flush to
    /// zero); offsets, positions, directions and colours are checked for overflow only. The
    /// error names the first value that cannot be held, by its path.
    pub fn check_precision(&self, precision: Precision) -> Result<()> {
        // Everything but the tree as one value (the root a leaf), then the tree node by node.
        let top = self.clone_without_root();
        let json = serde_json::to_value(&top).map_err(|e| invalid("scene", e.to_string()))?;
        if let Value::Object(map) = &json {
            for (k, v) in map.iter().filter(|(k, _)| k.as_str() != "root") {
                walk(v, &|| k.clone(), k, precision)?;
            }
        }
        walk_node(&self.root, &|| "root".into(), 1.0, precision)
    }

    /// The scene with a leaf for its tree (the rest cloned, the tree not).
    fn clone_without_root(&self) -> Scene {
        Scene {
            camera: self.camera.clone(),
            lights: self.lights.clone(),
            background: self.background.clone(),
            ambient: self.ambient,
            exposure: self.exposure,
            settings: self.settings.clone(),
            root: Node::Sphere { radius: 1.0 },
        }
    }

    /// [`Scene::validate`] and [`Scene::check_precision`] for each of `precisions`.
    pub fn validate_for(&self, precisions: &[Precision]) -> Result<()> {
        self.validate()?;
        for &p in precisions {
            self.check_precision(p)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::*;

    #[test]
    fn values_that_vanish_or_overflow_are_refused_by_path_for_their_precision() {
        let tiny_k = Scene::new(smooth_union(1e-308, [sphere(1.0), sphere(0.5)]));
        let e = tiny_k.check_precision(Precision::F32).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("root.smooth_union.k: 1e-308 vanishes in f32"),
            "{e}"
        );
        // 1e-308 is subnormal in f64 too; 1e-300 is not.
        assert!(tiny_k.check_precision(Precision::F64).is_err());
        let k = Scene::new(smooth_union(1e-300, [sphere(1.0), sphere(0.5)]));
        k.check_precision(Precision::F64).unwrap();
        let big = Scene::new(union([
            sphere(1.0),
            sphere(1e39).translate([0.0, 0.0, 5.0]),
        ]));
        let e = big.check_precision(Precision::F32).unwrap_err().to_string();
        assert!(
            e.starts_with("root.union[1].translate.sphere.radius: 1e39 overflows f32"),
            "{e}"
        );
        big.check_precision(Precision::F64).unwrap();
        // A tiny offset is no problem; a product of scales is.
        let offset = Scene::new(sphere(1.0).translate([1e-40, 0.0, 0.0]));
        offset.check_precision(Precision::F32).unwrap();
        let scales = Scene::new(sphere(1.0).scale(1e-20).scale(1e-20));
        let e = scales
            .check_precision(Precision::F32)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("root.scale.scale.factor: with the scales"),
            "{e}"
        );
        // Every shipped setting of the seed passes in both precisions.
        for p in [Precision::F32, Precision::F64] {
            Scene::seed().check_precision(p).unwrap();
        }
    }
}
