//! The scene data's limits: a group beyond them refused, a small one inlined.

use super::*;
use crate::scene::Scene;
use crate::scene::builder::{sphere, union};

fn spheres(n: usize) -> Scene {
    Scene::new(union(
        (0..n).map(|i| sphere(0.1).translate([i as f64, 0.0, 0.0])),
    ))
}

fn map_within(scene: &Scene, limits: DataLimits) -> MapCode {
    let a = scene.analyse();
    let lit = Lit(Precision::F32);
    generate_map_within(
        (&scene.root, &a),
        (lit, false, true),
        &[],
        (None, &BTreeSet::new()),
        limits,
    )
}

#[test]
fn a_group_beyond_the_scene_data_is_refused_naming_the_limit_and_a_small_one_inlined() {
    let tight = DataLimits {
        chunk_bytes: 1024,
        chunks: 1,
        ..DataLimits::VULKAN
    };
    // 300 spheres: a group of 300 (BVH and items, some 10 KiB) cannot fit in 1 KiB.
    let m = map_within(&spheres(300), tight);
    let why = m.too_large.expect("refused");
    assert!(why.contains("a sphere group of 300 primitives"), "{why}");
    assert!(
        why.contains("at most 1 storage buffers of 0.0009765625 MiB"),
        "{why}"
    );
    // 100: evaluated one by one in the code instead, no refusal.
    let m = map_within(&spheres(100), tight);
    assert!(m.too_large.is_none());
    assert!(m.code.matches("sd_sphere(").count() >= 100, "inlined");
    // Within the real limits both fit, the group's data in a buffer.
    let m = map_within(&spheres(300), DataLimits::VULKAN);
    assert!(m.too_large.is_none() && !m.data.is_empty());
}

#[test]
fn a_distance_function_beyond_its_code_limit_is_refused_naming_it() {
    // 40 rotated boxes cannot be grouped: code each, some 27 KiB of GLSL.
    let boxes = Scene::new(union((0..40).map(|i| {
        crate::scene::builder::cuboid([0.2, 0.2, 0.2])
            .rotate([0.0, 1.0, 0.0], f64::from(i))
            .translate([f64::from(i), 0.0, 0.0])
    })));
    let m = map_within(&boxes, DataLimits::VULKAN);
    assert!(m.too_large.is_none(), "{:?}", m.too_large);
    let tight = DataLimits {
        code_bytes: m.code.len() - 1,
        ..DataLimits::VULKAN
    };
    let why = map_within(&boxes, tight).too_large.expect("refused");
    assert!(
        why.contains("KiB of GLSL") && why.contains("cannot be grouped"),
        "{why}"
    );
    // The same number of translated spheres is one group: far below the limit.
    let m = map_within(&spheres(40), tight);
    assert!(m.too_large.is_none());
}
