//! The metamorphic relations: transformations of a scene or of how it is rendered that must not
//! change the picture, each with the comparison it is held to (`docs/correctness.md` explains
//! every tolerance).

use glam::DVec3;
use sdfmarch::codegen::Variant;
use sdfmarch::frame::Frame;
use sdfmarch::oracle::generate::rng as oracle_rng;
use sdfmarch::oracle::relate::{self, GeometryTolerance, RelationReport};
use sdfmarch::oracle::{Oracle, OracleImage};
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::rng::Rng;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::numerics::effective_epsilons;
use sdfmarch::scene::{Axis, Light, Material, Node, Scene};

use super::{Backend, H, W, render, tolerance};

/// How the two pictures of a relation are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// Bit for bit: the transformation leaves every evaluated distance unchanged
    /// ([`relate::identical`]).
    Identical,
    /// The same surfaces within the stop tolerance of both renders ([`relate::geometry`]).
    Geometry,
}

/// One side of a relation: a scene and how it is rendered.
#[derive(Debug, Clone)]
pub struct Side {
    /// The scene.
    pub scene: Scene,
    /// The backend.
    pub backend: Backend,
    /// Dispatch settings (Vulkan only).
    pub vk: VulkanSettings,
}

/// One instance of a relation: two sides that must show the same picture.
#[derive(Debug, Clone)]
pub struct Case {
    /// The relation.
    pub relation: &'static str,
    /// What was done (e.g. which node was wrapped).
    pub label: String,
    /// The original.
    pub a: Side,
    /// The transformed.
    pub b: Side,
    /// The comparison.
    pub expect: Expect,
}

fn side(scene: &Scene, backend: Backend) -> Side {
    Side {
        scene: scene.clone(),
        backend,
        vk: VulkanSettings {
            tile: [32, 32],
            ..VulkanSettings::default()
        },
    }
}

fn case(relation: &'static str, label: String, a: Side, b: Side, expect: Expect) -> Case {
    Case {
        relation,
        label,
        a,
        b,
        expect,
    }
}

/// The material in effect at each pre-order node index (the default where none is assigned).
fn materials_in_effect(root: &Node) -> Vec<Material> {
    fn walk(n: &Node, m: &Material, out: &mut Vec<Material>) {
        out.push(m.clone());
        let inner = match n {
            Node::Material { material, .. } => material,
            _ => m,
        };
        for (_, c) in n.children() {
            walk(c, inner, out);
        }
    }
    let mut out = Vec::new();
    walk(root, &Material::default(), &mut out);
    out
}

/// The tree with the node at pre-order `target` replaced by `f(node)`.
pub fn map_node(root: &Node, target: usize, f: &dyn Fn(&Node) -> Node) -> Node {
    fn walk(n: &Node, i: &mut usize, target: usize, f: &dyn Fn(&Node) -> Node) -> Node {
        if *i == target {
            *i += n.node_count();
            return f(n);
        }
        *i += 1;
        let mut out = n.clone();
        let mut kids: Vec<Node> = n
            .children()
            .into_iter()
            .map(|(_, c)| walk(c, i, target, f))
            .collect();
        let mut take = || Box::new(kids.remove(0));
        match &mut out {
            Node::Union(c) | Node::Intersection(c) => *c = std::mem::take(&mut kids),
            Node::SmoothUnion { children, .. } | Node::SmoothIntersection { children, .. } => {
                *children = std::mem::take(&mut kids)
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
        out
    }
    walk(root, &mut 0, target, f)
}

fn nodes(root: &Node) -> Vec<Node> {
    fn walk(n: &Node, out: &mut Vec<Node>) {
        out.push(n.clone());
        for (_, c) in n.children() {
            walk(c, out);
        }
    }
    let mut out = Vec::new();
    walk(root, &mut out);
    out
}

/// The identity wrappers of a node: (name, wrapped node, comparison).
fn identity_wrappers(n: &Node, m: &Material, rng: &mut Rng) -> Vec<(&'static str, Node, Expect)> {
    let axis = rng.unit_vec();
    let mut out = vec![
        (
            "translate 0",
            n.clone().translate(DVec3::ZERO),
            Expect::Identical,
        ),
        ("rotate 0°", n.clone().rotate(axis, 0.0), Expect::Identical),
        (
            "rotate 360°",
            n.clone().rotate(axis, 360.0),
            Expect::Geometry,
        ),
        ("scale 1", n.clone().scale(1.0), Expect::Identical),
        ("round 0", n.clone().round(0.0), Expect::Identical),
        ("one-child union", union([n.clone()]), Expect::Identical),
        (
            "material in effect",
            n.clone().material(m.clone()),
            Expect::Identical,
        ),
    ];
    let rate = rng.range(-6.0, 6.0);
    match n {
        // Centred primitives are symmetric about every coordinate plane.
        Node::Sphere { .. }
        | Node::Cuboid { .. }
        | Node::Torus { .. }
        | Node::Cylinder { .. }
        | Node::Capsule { .. } => {
            let mirror_axis = rng.pick(&Axis::ALL);
            out.push((
                "mirror of a symmetric shape",
                n.clone().mirror(mirror_axis),
                Expect::Identical,
            ));
        }
        _ => {}
    }
    match n {
        // Round about y: invariant under a twist about y.
        Node::Sphere { .. } | Node::Torus { .. } | Node::Cylinder { .. } | Node::Capsule { .. } => {
            out.push((
                "twist about the symmetry axis",
                n.clone().twist(Axis::Y, rate),
                Expect::Geometry,
            ));
        }
        _ => {}
    }
    if let Node::Sphere { .. } = n {
        let axis = rng.pick(&Axis::ALL);
        out.push((
            "twist of a sphere",
            n.clone().twist(axis, rate),
            Expect::Geometry,
        ));
        out.push((
            "bend of a sphere",
            n.clone().bend(rate * 0.5),
            Expect::Geometry,
        ));
    }
    out
}

/// Repeat against the explicit union of its copies: the first `Repeat` with at most 16 copies in
/// the tree replaced by the union of translated copies (64 copies of a deep child made a kernel
/// that ran past lavapipe's 60 s fence timeout on one 32 × 32 tile: soak seed 20084).
fn explicit_copies(root: &Node) -> Option<(usize, Node)> {
    let all = nodes(root);
    let (index, n) = all.iter().enumerate().find(|(_, n)| {
        matches!(n, Node::Repeat { count: Some(c), .. } if c.iter().product::<u32>() <= 16)
    })?;
    let Node::Repeat {
        period,
        count: Some(c),
        child,
    } = n
    else {
        return None;
    };
    let mut copies = Vec::new();
    let half = |i: usize| f64::from(c[i] - 1) * 0.5;
    for z in 0..c[2] {
        for y in 0..c[1] {
            for x in 0..c[0] {
                let k = DVec3::new(
                    f64::from(x) - half(0),
                    f64::from(y) - half(1),
                    f64::from(z) - half(2),
                );
                let o = DVec3::new(
                    if period.x > 0.0 { k.x } else { 0.0 },
                    if period.y > 0.0 { k.y } else { 0.0 },
                    if period.z > 0.0 { k.z } else { 0.0 },
                ) * *period;
                copies.push(child.as_ref().clone().translate(o));
            }
        }
    }
    Some((index, union(copies)))
}

/// Lights and camera moved by `o`.
fn moved(scene: &Scene, o: DVec3) -> Scene {
    let mut s = scene.clone();
    s.root = scene.root.clone().translate(o);
    s.camera.eye += o;
    s.camera.target += o;
    for l in &mut s.lights {
        if let Light::Point { position, .. } = l {
            *position += o;
        }
    }
    s
}

/// An object no ray can reach: a sphere behind the camera, farther from the eye than the far
/// plane plus the farthest point light, so that neither primary rays (forward, at most `far`),
/// shadow rays (at most `far` or up to their light) nor AO samples (along normals, near
/// surfaces) come near it.
fn with_unreachable(scene: &Scene) -> Scene {
    let c = &scene.camera;
    let forward = (c.target - c.eye).normalize();
    let lights = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Point { position, .. } => (*position - c.eye).length(),
            Light::Directional { .. } => 0.0,
        })
        .fold(0.0, f64::max);
    let d = 2.0 * scene.settings.far + 2.0 * lights + 4.0;
    let mut s = scene.clone();
    s.root = union([
        scene.root.clone(),
        sphere(1.0).translate(c.eye - forward * d),
    ]);
    s
}

/// Every case of every relation for one scene on one backend.
pub fn cases(scene: &Scene, backend: Backend, seed: u64) -> Vec<Case> {
    let mut rng = oracle_rng(seed ^ 0xC0FFEE);
    let mut out = plan_cases(scene, backend, &mut rng);
    out.extend(identity_cases(scene, backend, &mut rng));
    out.extend(scene_cases(scene, backend, &mut rng));
    if let Backend::Vulkan(_) = backend {
        out.extend(dispatch_cases(scene, backend));
    }
    out
}

/// Culling on/off (a culled union returns the plain fold bit for bit) and over-relaxation
/// against plain sphere tracing (the same surfaces), with the scene's culling.
fn plan_cases(scene: &Scene, backend: Backend, rng: &mut Rng) -> Vec<Case> {
    let base = side(scene, backend);
    let mut off = scene.clone();
    off.settings.culling = !scene.settings.culling;
    let omega = rng.pick(&[1.2, 1.5, 1.9]);
    let mut relaxed = scene.clone();
    relaxed.settings.relaxation = omega;
    vec![
        case(
            "culling on/off",
            String::new(),
            base.clone(),
            side(&off, backend),
            Expect::Identical,
        ),
        case(
            "over-relaxation",
            format!("ω = {omega}"),
            base,
            side(&relaxed, backend),
            Expect::Geometry,
        ),
    ]
}

/// Identity transforms and wrappers at the root and at a random node; twist, bend and mirror of
/// a symmetric shape at a random primitive leaf; a repetition against its copies.
fn identity_cases(scene: &Scene, backend: Backend, rng: &mut Rng) -> Vec<Case> {
    let base = side(scene, backend);
    let in_effect = materials_in_effect(&scene.root);
    let all = nodes(&scene.root);
    let mut out = Vec::new();
    let mut wrap = |target: usize, label: &str, only_warps: bool, rng: &mut Rng| {
        for (name, wrapped, expect) in identity_wrappers(&all[target], &in_effect[target], rng) {
            let warp = name.contains("twist") || name.contains("bend") || name.contains("mirror");
            if only_warps && !warp {
                continue;
            }
            let mut s = scene.clone();
            s.root = map_node(&scene.root, target, &|_| wrapped.clone());
            out.push(case(
                name,
                format!("{label} {target}"),
                base.clone(),
                side(&s, backend),
                expect,
            ));
        }
    };
    for target in [0, rng.int(0, all.len() as u32 - 1) as usize] {
        wrap(target, "node", false, rng);
    }
    let leaves: Vec<usize> = (0..all.len())
        .filter(|&i| all[i].children().is_empty() && !matches!(all[i], Node::Plane { .. }))
        .collect();
    if !leaves.is_empty() {
        let leaf = leaves[rng.int(0, leaves.len() as u32 - 1) as usize];
        wrap(leaf, "leaf", true, rng);
    }
    if let Some((index, copies)) = explicit_copies(&scene.root) {
        let mut s = scene.clone();
        s.root = map_node(&scene.root, index, &|_| copies.clone());
        out.push(case(
            "repeat against its copies",
            format!("node {index}"),
            base,
            side(&s, backend),
            Expect::Geometry,
        ));
    }
    out
}

/// An unreachable object, camera and scene moved together, f32 against f64.
fn scene_cases(scene: &Scene, backend: Backend, rng: &mut Rng) -> Vec<Case> {
    let base = side(scene, backend);
    // The f32 hit epsilon is guarded by the largest coordinate anywhere in the scene
    // (scene::numerics): where the unreachable object raises it, the picture may move by the
    // guard's change (a design choice, not a defect): geometry is compared then.
    let far_object = with_unreachable(scene);
    let p = backend.precision();
    let guard = |s: &Scene| effective_epsilons(s, &s.analyse(), p);
    let expect = if guard(scene) == guard(&far_object) {
        Expect::Identical
    } else {
        Expect::Geometry
    };
    let o = rng.vec(-4.0, 4.0);
    let mut out = vec![
        case(
            "unreachable object",
            String::new(),
            base.clone(),
            side(&far_object, backend),
            expect,
        ),
        case(
            "camera and scene moved",
            format!("by {o:.3}"),
            base.clone(),
            side(&moved(scene, o), backend),
            Expect::Geometry,
        ),
    ];
    // f32 against f64 (the f64 side is the reference).
    let f64_side = match backend {
        Backend::Cpu(_) => Backend::Cpu(sdfmarch::Precision::F64),
        Backend::Vulkan(_) => Backend::Vulkan(sdfmarch::Precision::F64),
    };
    if p == sdfmarch::Precision::F32 {
        out.push(case(
            "f32 against f64",
            String::new(),
            base,
            side(scene, f64_side),
            Expect::Geometry,
        ));
    }
    out
}

/// The all-features kernel, and tile and workgroup sizes the device accepts (among them widths
/// that are not a multiple of lavapipe's 8 SIMD lanes).
fn dispatch_cases(scene: &Scene, backend: Backend) -> Vec<Case> {
    let base = side(scene, backend);
    let mut all = base.clone();
    all.vk.variant = Variant::AllFeatures;
    let mut out = vec![case(
        "all-features kernel",
        String::new(),
        base.clone(),
        all,
        Expect::Identical,
    )];
    for (tile, wg) in [
        ([7, 5], [8, 8]),
        ([48, 36], [16, 4]),
        ([13, 64], [4, 4]),
        ([24, 20], [12, 4]),
        ([9, 9], [6, 6]),
        ([48, 36], [9, 1]),
    ] {
        let mut t = base.clone();
        t.vk.tile = tile;
        t.vk.workgroup = wg;
        out.push(case(
            "tile and workgroup",
            format!("tile {tile:?} workgroup {wg:?}"),
            base.clone(),
            t,
            Expect::Identical,
        ));
    }
    out
}

/// The outcome of one case.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The case.
    pub case: Case,
    /// The comparison.
    pub report: RelationReport,
}

/// Renders and compares a case (`image`: the oracle's image of the case's geometry); `Err` when
/// a render failed.
pub fn run(
    vk: Option<&VulkanRenderer>,
    c: &Case,
    oracle: &Oracle,
    image: &OracleImage,
) -> Result<Outcome, String> {
    let fa = render(vk, c.a.backend, &c.a.scene, W, H, &c.a.vk)?;
    let fb = render(vk, c.b.backend, &c.b.scene, W, H, &c.b.vk)?;
    Ok(Outcome {
        report: compare(c, &fa, &fb, oracle, image),
        case: c.clone(),
    })
}

/// Compares the two frames of a case.
pub fn compare(
    c: &Case,
    fa: &Frame,
    fb: &Frame,
    oracle: &Oracle,
    image: &OracleImage,
) -> RelationReport {
    match c.expect {
        Expect::Identical => relate::identical(fa, fb),
        Expect::Geometry => {
            // Each frame judged against the oracle (with its own scene's step divisor); the
            // pixels it excuses in either are not compared.
            let ea = super::judge_as(oracle, image, fa, &c.a.scene, c.a.backend).excused;
            let eb = super::judge_as(oracle, image, fb, &c.b.scene, c.b.backend).excused;
            let excused: Vec<bool> = ea.iter().zip(&eb).map(|(a, b)| *a || *b).collect();
            let ta = tolerance(&c.a.scene, c.a.backend);
            let tb = tolerance(&c.b.scene, c.b.backend);
            let tol = GeometryTolerance::new(
                ta.lipschitz,
                tb.lipschitz,
                ta.machine_epsilon,
                tb.machine_epsilon,
            );
            relate::geometry(oracle, image, fa, fb, &tol, &excused)
        }
    }
}
