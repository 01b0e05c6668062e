//! Shrinking a failing scene: a greedy reducer over the tree and the settings. It tries, in
//! order, smaller variants of the scene — a node replaced by one of its children, a child of an
//! n-ary operator removed, ambient occlusion, shadows, extra lights and the background dropped —
//! keeps the first that still fails and starts again, until no variant fails (a local minimum:
//! every single step of these kinds makes the failure go away).

use crate::scene::{Background, Node, Scene};

/// The children of a node, cloned, and the node rebuilt from new children.
fn kids(n: &Node) -> Vec<Node> {
    n.children().into_iter().map(|(_, c)| c.clone()).collect()
}

fn rebuild(n: &Node, mut new: Vec<Node>) -> Node {
    let mut n = n.clone();
    let mut take = || Box::new(new.remove(0));
    match &mut n {
        Node::Union(c) | Node::Intersection(c) => *c = new,
        Node::SmoothUnion { children, .. } | Node::SmoothIntersection { children, .. } => {
            *children = new
        }
        Node::Subtract { base, cut } | Node::SmoothSubtract { base, cut, .. } => {
            *base = take();
            *cut = take();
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
        | Node::Material { child, .. } => *child = take(),
        _ => {}
    }
    n
}

/// The tree with the node at pre-order `index` replaced by `f(node)`.
fn replace_at(n: &Node, index: &mut usize, target: usize, with: &Node) -> Node {
    if *index == target {
        *index += n.node_count();
        return with.clone();
    }
    *index += 1;
    let new = kids(n)
        .iter()
        .map(|c| replace_at(c, index, target, with))
        .collect();
    rebuild(n, new)
}

fn node_at(n: &Node, index: usize) -> Option<&Node> {
    let mut i = 0;
    fn walk<'a>(n: &'a Node, i: &mut usize, target: usize) -> Option<&'a Node> {
        if *i == target {
            return Some(n);
        }
        *i += 1;
        for (_, c) in n.children() {
            if let Some(found) = walk(c, i, target) {
                return Some(found);
            }
        }
        None
    }
    walk(n, &mut i, index)
}

/// The smaller variants of a tree: each node replaced by each of its children, each child of an
/// n-ary operator with more than one removed.
fn smaller_trees(root: &Node) -> Vec<Node> {
    let mut out = Vec::new();
    for index in 0..root.node_count() {
        let Some(n) = node_at(root, index) else {
            continue;
        };
        let children = kids(n);
        for c in &children {
            out.push(replace_at(root, &mut 0, index, c));
        }
        let nary = matches!(
            n,
            Node::Union(_)
                | Node::Intersection(_)
                | Node::SmoothUnion { .. }
                | Node::SmoothIntersection { .. }
        );
        if nary && children.len() > 1 {
            for drop in 0..children.len() {
                let mut fewer = children.clone();
                fewer.remove(drop);
                out.push(replace_at(root, &mut 0, index, &rebuild(n, fewer)));
            }
        }
    }
    out
}

fn smaller_settings(scene: &Scene) -> Vec<Scene> {
    let mut out = Vec::new();
    let mut s = scene.clone();
    if s.settings.ao.take().is_some() {
        out.push(s);
    }
    let mut s = scene.clone();
    if s.settings.shadows.take().is_some() {
        out.push(s);
    }
    if scene.lights.len() > 1 {
        let mut s = scene.clone();
        s.lights.truncate(1);
        out.push(s);
    }
    if scene.background != Background::Color(glam::DVec3::ZERO) {
        let mut s = scene.clone();
        s.background = Background::Color(glam::DVec3::ZERO);
        out.push(s);
    }
    out
}

/// The reduction of a failing scene: a scene for which `fails` still holds and no single step
/// of the reducer keeps it failing. At most `budget` calls of `fails`.
pub fn reduce(scene: &Scene, fails: &dyn Fn(&Scene) -> bool, budget: usize) -> Scene {
    let mut best = scene.clone();
    let mut calls = 0;
    'outer: loop {
        let trees = smaller_trees(&best.root).into_iter().map(|root| Scene {
            root,
            ..best.clone()
        });
        let candidates: Vec<Scene> = trees.chain(smaller_settings(&best)).collect();
        for c in candidates {
            if c.validate().is_err() {
                continue;
            }
            if calls >= budget {
                break 'outer;
            }
            calls += 1;
            if fails(&c) {
                best = c;
                continue 'outer;
            }
        }
        break;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::*;

    #[test]
    fn reduces_to_the_node_that_fails() {
        // "Fails" when the tree holds a torus: the reducer must strip everything else.
        let root = union([
            sphere(1.0).translate([1.0, 0.0, 0.0]),
            smooth_union(
                0.2,
                [
                    cuboid([0.3; 3]),
                    torus(0.5, 0.1).twist(crate::scene::Axis::Y, 1.0),
                ],
            ),
        ]);
        let scene = Scene::new(root);
        let has_torus = |s: &Scene| format!("{:?}", s.root).contains("Torus");
        let r = reduce(&scene, &has_torus, 1000);
        assert_eq!(r.root, torus(0.5, 0.1), "{:?}", r.root);
    }
}
