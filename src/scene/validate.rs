//! Validation: every value is checked and a bad one is reported with its node path, for example
//! `root.union[2].twist.rate: must be finite`.

use glam::DVec3;

use super::checks::{bad, finite, finite3, non_negative, nonzero3, positive};
use super::{Background, Light, Material, Node, Result, Scene};

/// Deepest scene tree accepted, the one depth limit: the RON reader's recursion limit
/// ([`super::RON_RECURSION_LIMIT`]) is far above what a tree this deep needs, so a deeper tree
/// is refused here, by its path.
pub const MAX_DEPTH: usize = 200;

fn colour(path: &str, field: &str, v: DVec3) -> Result<DVec3> {
    finite3(path, field, v)?;
    if v.min_element() >= 0.0 {
        Ok(v)
    } else {
        Err(bad(path, field, "colour components must be >= 0"))
    }
}

fn material(path: &str, m: &Material) -> Result<()> {
    colour(path, "color", m.color)?;
    non_negative(path, "specular_power", m.specular_power)?;
    non_negative(path, "gloss", m.gloss)?;
    if let Some(c) = &m.checker {
        let p = format!("{path}.checker");
        colour(&p, "color", c.color)?;
        positive(&p, "cell", c.cell)?;
    }
    Ok(())
}

fn node(n: &Node, path: &str, depth: usize) -> Result<()> {
    if depth > MAX_DEPTH {
        return Err(bad(
            path,
            "",
            format!(
                "the tree is deeper than {MAX_DEPTH} levels, the most sdfmarch renders: flatten \
                 it (one Union of many children instead of nested Unions, one Translate of the \
                 summed offsets instead of a chain)"
            ),
        ));
    }
    let p = format!("{path}.{}", n.kind());
    let p = p.as_str();
    match n {
        crate::scene::any_primitive!() => super::primitive::check(n, p)?,
        Node::Union(c) | Node::Intersection(c) => {
            if c.is_empty() {
                return Err(bad(p, "", "must have at least one child"));
            }
        }
        Node::SmoothUnion { k, children } | Node::SmoothIntersection { k, children } => {
            positive(p, "k", *k)?;
            if children.is_empty() {
                return Err(bad(p, "children", "must have at least one child"));
            }
        }
        Node::Subtract { .. } => {}
        Node::SmoothSubtract { k, .. } => {
            positive(p, "k", *k)?;
        }
        Node::Translate { offset, .. } => {
            finite3(p, "offset", *offset)?;
        }
        Node::Rotate { axis, degrees, .. } => {
            nonzero3(p, "axis", *axis)?;
            finite(p, "degrees", *degrees)?;
        }
        Node::Scale { factor, .. } => {
            positive(p, "factor", *factor)?;
        }
        Node::Twist { rate, .. } | Node::Bend { rate, .. } => {
            finite(p, "rate", *rate)?;
        }
        Node::Repeat { period, count, .. } => {
            finite3(p, "period", *period)?;
            if period.min_element() < 0.0 {
                return Err(bad(p, "period", "must be >= 0 on every axis"));
            }
            if let Some(c) = count {
                if c.contains(&0) {
                    return Err(bad(p, "count", "must be >= 1 on every axis (got 0)"));
                }
                if c.iter().any(|&n| n > 1_000_000) {
                    return Err(bad(p, "count", "must be <= 1000000 on every axis"));
                }
            }
        }
        Node::Mirror { .. } => {}
        Node::Round { radius, .. } => {
            non_negative(p, "radius", *radius)?;
        }
        Node::Onion { thickness, .. } => {
            positive(p, "thickness", *thickness)?;
        }
        Node::Displace {
            amplitude,
            frequency,
            ..
        } => {
            finite(p, "amplitude", *amplitude)?;
            non_negative(p, "frequency", *frequency)?;
        }
        Node::Material { material: m, .. } => material(&format!("{p}.material"), m)?,
    }
    for (seg, child) in n.children() {
        node(child, &format!("{p}{seg}"), depth + 1)?;
    }
    Ok(())
}

/// The content keys ([`Scene::content_key`]) of the scenes that passed [`Scene::validate`] in
/// this process: a scene read from a file is validated as it is read, and again by the renderer
/// that compiles it (a scene made with the builder reaches only the second); the second is then
/// its key, 1 ms at 16384 spheres instead of 45.
static VALIDATED: std::sync::Mutex<std::collections::BTreeSet<crate::files::sealed::Key>> =
    std::sync::Mutex::new(std::collections::BTreeSet::new());

impl Scene {
    /// Checks every value of the scene. The error names the first bad field by its path. A
    /// scene that passed once in this process passes again at the cost of its key.
    pub fn validate(&self) -> Result<()> {
        let key = self.content_key();
        let seen = || VALIDATED.lock().unwrap_or_else(|e| e.into_inner());
        if seen().contains(&key) {
            return Ok(());
        }
        self.validate_uncached()?;
        seen().insert(key);
        Ok(())
    }

    /// [`Scene::validate`] without the memo.
    fn validate_uncached(&self) -> Result<()> {
        let c = &self.camera;
        finite3("camera", "eye", c.eye)?;
        finite3("camera", "target", c.target)?;
        nonzero3("camera", "up", c.up)?;
        finite("camera", "fov", c.fov)?;
        if !(c.fov > 0.0 && c.fov < 180.0) {
            return Err(bad("camera", "fov", "must be in (0, 180) degrees"));
        }
        let view = c.target - c.eye;
        if view.length() <= 1e-12 * c.eye.length().max(1.0) {
            return Err(bad("camera", "target", "must differ from camera.eye"));
        }
        if view.normalize().cross(c.up.normalize()).length() < 1e-9 {
            return Err(bad(
                "camera",
                "up",
                "must not be parallel to the view direction",
            ));
        }
        if self.lights.is_empty() {
            return Err(bad("lights", "", "at least one light is needed"));
        }
        for (i, l) in self.lights.iter().enumerate() {
            let p = format!("lights[{i}]");
            let (color, intensity) = match l {
                Light::Point {
                    position,
                    color,
                    intensity,
                } => {
                    finite3(&p, "position", *position)?;
                    (color, intensity)
                }
                Light::Directional {
                    direction,
                    color,
                    intensity,
                } => {
                    nonzero3(&p, "direction", *direction)?;
                    (color, intensity)
                }
            };
            colour(&p, "color", *color)?;
            non_negative(&p, "intensity", *intensity)?;
        }
        match &self.background {
            Background::Color(c) => {
                colour("background", "color", *c)?;
            }
            Background::Gradient { top, bottom } => {
                colour("background", "top", *top)?;
                colour("background", "bottom", *bottom)?;
            }
        }
        colour("scene", "ambient", self.ambient)?;
        positive("scene", "exposure", self.exposure)?;

        let s = &self.settings;
        let sp = "settings";
        if s.max_steps == 0 || s.max_steps > 1_000_000 {
            return Err(bad(sp, "max_steps", "must be in 1..=1000000"));
        }
        non_negative(sp, "hit_epsilon", s.hit_epsilon)?;
        positive(sp, "hit_epsilon_floor", s.hit_epsilon_floor)?;
        positive(sp, "far", s.far)?;
        positive(sp, "normal_epsilon", s.normal_epsilon)?;
        finite(sp, "relaxation", s.relaxation)?;
        if !(1.0..2.0).contains(&s.relaxation) {
            return Err(bad(sp, "relaxation", "must be in [1, 2)"));
        }
        if let Some(ao) = &s.ao {
            if ao.samples == 0 || ao.samples > 64 {
                return Err(bad("settings.ao", "samples", "must be in 1..=64"));
            }
            positive("settings.ao", "spacing", ao.spacing)?;
            non_negative("settings.ao", "strength", ao.strength)?;
        }
        if let Some(sh) = &s.shadows {
            positive("settings.shadows", "hardness", sh.hardness)?;
            if sh.max_steps == 0 || sh.max_steps > 100_000 {
                return Err(bad(
                    "settings.shadows",
                    "max_steps",
                    "must be in 1..=100000",
                ));
            }
        }
        node(&self.root, "root", 0)?;
        // Warps whose Lipschitz bound depends on the child's extent need a bounded child.
        // The infinite bound propagates to every ancestor: name the warp itself (the last
        // infinite twist or bend in pre-order is one whose child is finite or unbounded).
        let analysis = self.analyse();
        let unbounded = analysis
            .nodes
            .iter()
            .rev()
            .find(|n| !n.lipschitz.is_finite() && matches!(n.kind, "twist" | "bend"));
        if let Some(info) = unbounded {
            return Err(bad(
                &info.path,
                "child",
                "is unbounded across the warp axis, so its Lipschitz bound is infinite \
                 (bound the child, e.g. intersect it with a box)",
            ));
        }
        repeated_children_are_bounded(&self.root, &analysis)
    }
}

/// A repetition is the union of its copies, and the renderers find the copies that can reach a
/// point by the child's box: a child unbounded along an axis it repeats on (a plane, or a union
/// holding one) is refused, naming the axis. Its union is its outermost copy or all of space
/// (parallel half-spaces), or the copies coincide; the renderers drew its own copy only, a
/// picture unlike the union's (a counted repetition of a tilted plane differed from the union of
/// its copies in two thirds of its pixels).
fn repeated_children_are_bounded(root: &Node, analysis: &super::Analysis) -> Result<()> {
    let mut order = Vec::with_capacity(analysis.nodes.len());
    preorder(root, &mut order);
    for (i, n) in order.iter().enumerate() {
        let Node::Repeat { period, .. } = n else {
            continue;
        };
        let child = &analysis.nodes[i + 1];
        if let Some(axis) = (0..3).find(|&a| {
            period[a] > 0.0 && !(child.bounds.min[a].is_finite() && child.bounds.max[a].is_finite())
        }) {
            return Err(bad(
                &analysis.nodes[i].path,
                "child",
                format!(
                    "is unbounded along {}, an axis it repeats on: the union of its copies is \
                     its outermost copy or all of space, which no renderer here draws (repeat a \
                     bounded shape, e.g. intersect the child with a box, or keep the plane \
                     outside the repetition)",
                    ["x", "y", "z"][axis]
                ),
            ));
        }
    }
    Ok(())
}

/// The nodes of a tree in pre-order, the order of [`super::Analysis::nodes`].
fn preorder<'a>(n: &'a Node, out: &mut Vec<&'a Node>) {
    out.push(n);
    for (_, c) in n.children() {
        preorder(c, out);
    }
}
