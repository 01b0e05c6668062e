//! Lavapipe against the CPU reference: every example scene, every primitive/operator/warp alone,
//! and many seeded random scenes, diffed on the float frames. Validation is on throughout and must
//! stay silent; teardown must free every object.
//!
//! Without a Vulkan driver these tests fail, saying what to install; they never skip.

use sdfmarch::codegen::Variant;
use sdfmarch::frame::diff::{DiffStats, diff};
use sdfmarch::gpu::teardown;
use sdfmarch::render::{RecordLayout, VulkanRenderer, VulkanSettings};
use sdfmarch::scene::{Node, Scene, builder};
use sdfmarch::testing::catalog;
use sdfmarch::{Precision, cpu};

mod common;
use common::bounds::{F32, F64, IDENTICAL, check};
use common::renderer;

fn compare_scene(
    r: &VulkanRenderer,
    name: &str,
    scene: &Scene,
    w: u32,
    h: u32,
    precision: Precision,
) -> DiffStats {
    let settings = VulkanSettings {
        precision,
        tile: [32, 32],
        ..VulkanSettings::default()
    };
    let gpu = r
        .render(scene, w, h, &settings, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let cpu = cpu::render(scene, w, h, precision, &|_| {});
    let bounds = if precision == Precision::F32 {
        &F32
    } else {
        &F64
    };
    check(
        &format!("{name}-{precision}"),
        &cpu,
        &gpu.frame,
        bounds,
        scene.exposure as f32,
    )
}

fn assert_clean_teardown(r: VulkanRenderer) {
    let report = teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

#[test]
fn example_scenes_match_the_reference_in_f32_and_f64() {
    let r = renderer();
    for (name, scene) in common::example_scenes() {
        for p in [Precision::F32, Precision::F64] {
            let d = compare_scene(&r, &name, &scene, 97, 61, p);
            eprintln!("{name} {p}: {}", d.summary());
        }
    }
    assert_clean_teardown(r);
}

#[test]
fn each_primitive_operator_and_warp_alone_matches_the_reference() {
    let r = renderer();
    for (name, scene) in sdfmarch::testing::catalog::single_feature_scenes() {
        let d = compare_scene(&r, name, &scene, 97, 61, Precision::F32);
        eprintln!("{name}: {}", d.summary());
    }
    assert_clean_teardown(r);
}

/// Regression (issue 14): a transform at the root (node 0) named its point `p0`, the name of
/// `map`'s parameter, so the kernel did not compile (`'p0' : redefinition`); every shipped and
/// random scene starts with a Union or a Material, so nothing caught it. Each single-feature
/// scene with its framing Material taken off puts its node kind at the root (the checker scene
/// keeps a Material there); both precisions, both kernels, culling on and off.
#[test]
fn every_node_kind_at_the_root_matches_the_reference() {
    let r = renderer();
    let mut covered = [false; catalog::NODE_KINDS];
    let mut scenes = catalog::single_feature_scenes();
    // The kinds whose catalogue scene has another node above them, framed like the sphere.
    let framed = scenes[0].1.clone();
    for (name, root) in [
        ("torus", builder::torus(0.6, 0.2)),
        ("capsule", builder::capsule(0.35, 0.5)),
        ("onion", builder::sphere(0.8).onion(0.06)),
    ] {
        scenes.push((
            name,
            Scene {
                root,
                ..framed.clone()
            },
        ));
    }
    for (name, mut scene) in scenes {
        if let Node::Material { child, .. } = scene.root {
            scene.root = *child;
        }
        covered[catalog::kind_slot(&scene.root)] = true;
        for culling in [true, false] {
            scene.settings.culling = culling;
            for p in [Precision::F32, Precision::F64] {
                let what = format!("{name} at the root, culling {culling}");
                compare_scene(&r, &what, &scene, 31, 23, p);
            }
            let all = VulkanSettings {
                variant: Variant::AllFeatures,
                ..VulkanSettings::default()
            };
            let gpu = r.render(&scene, 31, 23, &all, &mut |_, _| {});
            let gpu = gpu.unwrap_or_else(|e| panic!("{name} at the root, all-features: {e}"));
            let cpu = cpu::render(&scene, 31, 23, Precision::F32, &|_| {});
            let what = format!("{name}-root-all-features");
            check(&what, &cpu, &gpu.frame, &F32, scene.exposure as f32);
        }
    }
    let missing: Vec<usize> = (0..covered.len()).filter(|&k| !covered[k]).collect();
    assert!(
        missing.is_empty(),
        "node kinds never at the root (kind_slot): {missing:?}"
    );
    assert_clean_teardown(r);
}

#[test]
fn random_scenes_match_the_reference() {
    let r = renderer();
    let (mut worst, mut worst_normal) = (0.0f32, 0.0f32);
    for seed in 0..48 {
        let scene = sdfmarch::testing::random::random_scene(seed, 4);
        let d = compare_scene(
            &r,
            &format!("random-{seed}"),
            &scene,
            41,
            29,
            Precision::F32,
        );
        worst = worst.max(d.max_abs_interior);
        worst_normal = worst_normal.max(d.max_normal_diff);
    }
    eprintln!(
        "random scenes: worst interior difference {worst:.3e}, worst normal difference \
         {worst_normal:.3e}"
    );
    assert_clean_teardown(r);
}

#[test]
fn all_features_kernel_renders_what_the_specialised_kernel_renders() {
    let r = renderer();
    for (name, scene) in common::example_scenes() {
        let render = |variant| {
            let s = VulkanSettings {
                variant,
                ..VulkanSettings::default()
            };
            r.render(&scene, 64, 48, &s, &mut |_, _| {}).unwrap().frame
        };
        let special = render(Variant::Specialised);
        let all = render(Variant::AllFeatures);
        let d = check(
            &format!("{name}-variants"),
            &special,
            &all,
            &IDENTICAL,
            scene.exposure as f32,
        );
        eprintln!("{name} specialised vs all-features: {}", d.summary());
    }
    assert_clean_teardown(r);
}

#[test]
fn tile_and_workgroup_sizes_do_not_change_the_image() {
    let r = renderer();
    let scene = Scene::seed();
    let base = r
        .render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {})
        .unwrap()
        .frame;
    for (tile, wg) in [
        ([97, 61], [1, 1]),
        ([16, 16], [16, 16]),
        ([13, 7], [32, 8]),
        ([64, 64], [64, 1]),
    ] {
        let s = VulkanSettings {
            tile,
            workgroup: wg,
            ..VulkanSettings::default()
        };
        let f = r.render(&scene, 97, 61, &s, &mut |_, _| {}).unwrap().frame;
        assert!(
            f == base,
            "tile {tile:?} workgroup {wg:?} changed the image: {}",
            diff(&base, &f, 0.0).unwrap().summary()
        );
    }
    assert_clean_teardown(r);
}

/// The colour record (what `sdfmarch render` of a PNG writes: a third of the bytes) draws the
/// full record's picture bit for bit — colour, steps, outcome — for every example scene (f32,
/// and the seed in f64 and in the other two variants) and for a grid of spheres the kernel culls
/// through its scene data; its frames hold no surface channels.
#[test]
fn the_colour_record_draws_the_full_records_picture_without_its_surface() {
    let r = renderer();
    let grid = Scene::from_ron_str(&common::sphere_grid(300), "grid.ron").unwrap();
    let mut cases: Vec<(String, Scene, Precision, Variant)> = common::example_scenes()
        .into_iter()
        .map(|(name, scene)| (name, scene, Precision::F32, Variant::Specialised))
        .collect();
    cases.push((
        "sphere grid".into(),
        grid,
        Precision::F32,
        Variant::Specialised,
    ));
    for (p, v) in [
        (Precision::F64, Variant::Specialised),
        (Precision::F32, Variant::AllFeatures),
        (Precision::F32, Variant::Naive),
    ] {
        cases.push(("seed".into(), Scene::seed(), p, v));
    }
    for (name, scene, precision, variant) in cases {
        let render = |record| {
            let s = VulkanSettings {
                precision,
                variant,
                record,
                tile: [32, 16],
                ..VulkanSettings::default()
            };
            r.render(&scene, 61, 37, &s, &mut |_, _| {}).unwrap().frame
        };
        let full = render(RecordLayout::Full);
        let colour = render(RecordLayout::Colour);
        let what = format!("{name} {precision} {variant:?}");
        assert!(full.has_surface() && !colour.has_surface(), "{what}");
        assert!(
            colour.depth.is_empty() && colour.material.is_empty(),
            "{what}"
        );
        for i in 0..full.len() {
            let same = full.color[i].map(f32::to_bits) == colour.color[i].map(f32::to_bits)
                && full.steps[i] == colour.steps[i]
                && full.outcome[i] == colour.outcome[i];
            assert!(
                same,
                "{what}: pixel ({}, {}): full {:?} {} {:?}, colour {:?} {} {:?}",
                i % 61,
                i / 61,
                full.color[i],
                full.steps[i],
                full.outcome[i],
                colour.color[i],
                colour.steps[i],
                colour.outcome[i]
            );
        }
        assert!(full.outcome_counts()[0] > 0, "{what}: something is hit");
    }
    assert_clean_teardown(r);
}

/// A twist whose angles the plan bounds within ±3 skips its range reduction in the specialised
/// kernel (the seed's column at rate 1.3: angles to ±2.9 where the kernel evaluates it) and
/// draws, bit for bit, what the all-features kernel (which keeps the reduction) draws.
#[test]
fn a_twist_without_its_range_reduction_draws_the_same_bits() {
    let r = renderer();
    let mut scene = Scene::seed();
    let Node::Union(children) = &mut scene.root else {
        unreachable!("the seed's root is a union")
    };
    children[0] = builder::cuboid([0.45, 1.5, 0.45])
        .twist(sdfmarch::scene::Axis::Y, 1.3)
        .translate([0.0, 1.5, 0.0]);
    let analysis = scene.analyse();
    let plan =
        sdfmarch::plan::march::MarchPlan::new(&scene, &analysis, Default::default()).unwrap();
    let near = sdfmarch::plan::trig::near_twists(&scene, &plan);
    assert_eq!(near.len(), 1, "the column's twist is near");
    let kernel =
        sdfmarch::codegen::generate(&scene, &analysis, Precision::F32, Variant::Specialised);
    assert!(kernel.expanded_source().contains("= twist_point_near("));
    let render = |variant| {
        let s = VulkanSettings {
            variant,
            ..VulkanSettings::default()
        };
        r.render(&scene, 160, 120, &s, &mut |_, _| {})
            .unwrap()
            .frame
    };
    let d = check(
        "near-twist",
        &render(Variant::Specialised),
        &render(Variant::AllFeatures),
        &IDENTICAL,
        scene.exposure as f32,
    );
    eprintln!("near twist, specialised vs all-features: {}", d.summary());
    assert_clean_teardown(r);
}
