//! Culling must not change the image: scenes rendered with `settings.culling` on and off agree,
//! on the CPU reference (f32 and f64) and on the Vulkan backend.

use sdfmarch::frame::{Frame, Outcome};
use sdfmarch::gpu::{GpuOptions, teardown};
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::scene::Scene;
use sdfmarch::{Precision, cpu};

fn unculled(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.settings.culling = false;
    s
}

/// Every pixel the culled render marched (steps > 0) is identical to the unculled render's;
/// pixels it did not march (rays that miss the scene's bounds) missed in the unculled render too
/// and show the same background.
fn assert_same_image(name: &str, culled: &Frame, plain: &Frame) -> usize {
    assert_eq!(culled.len(), plain.len());
    let mut skipped = 0;
    for i in 0..culled.len() {
        if culled.steps[i] == 0 {
            skipped += 1;
            assert_eq!(culled.outcome[i], Outcome::Far, "{name}: pixel {i}");
            assert_ne!(
                plain.outcome[i],
                Outcome::Hit,
                "{name}: skipped pixel {i} hits"
            );
            assert_eq!(culled.color[i], plain.color[i], "{name}: pixel {i} colour");
            assert_eq!(culled.material[i], plain.material[i], "{name}: pixel {i}");
        } else {
            let same = culled.color[i] == plain.color[i]
                && culled.depth[i].to_bits() == plain.depth[i].to_bits()
                && culled.steps[i] == plain.steps[i]
                && culled.material[i] == plain.material[i]
                && culled.outcome[i] == plain.outcome[i];
            assert!(
                same,
                "{name}: pixel {i} differs: culled {:?} {} {} {} {:?}, plain {:?} {} {} {} {:?}",
                culled.color[i],
                culled.depth[i],
                culled.steps[i],
                culled.material[i],
                culled.outcome[i],
                plain.color[i],
                plain.depth[i],
                plain.steps[i],
                plain.material[i],
                plain.outcome[i]
            );
        }
    }
    skipped
}

/// A union of ten twisted, coloured columns (guarded children: culling planned without a group)
/// on a floor plane (an unbounded child, evaluated first and unguarded).
fn columns() -> Scene {
    use sdfmarch::scene::builder::{cuboid, plane, union};
    use sdfmarch::scene::{Axis, Material};
    let mut children = vec![plane([0.0, 1.0, 0.0], 0.0)];
    for i in 0..10 {
        let x = -2.7 + 0.6 * f64::from(i);
        let color = [0.2 + 0.08 * f64::from(i), 0.5, 0.9 - 0.08 * f64::from(i)];
        children.push(
            cuboid([0.15, 0.8, 0.15])
                .twist(Axis::Y, 1.5)
                .translate([x, 0.8, 0.3 * f64::from(i % 3)])
                .material(Material::new(color, 8.0, 0.3)),
        );
    }
    Scene::new(union(children)).with_camera([0.0, 1.6, -5.0], [0.0, 0.7, 0.0], 50.0)
}

fn cpu_check(name: &str, scene: &Scene, w: u32, h: u32, p: Precision) -> usize {
    let a = cpu::render(scene, w, h, p, &|_| {});
    let b = cpu::render(&unculled(scene), w, h, p, &|_| {});
    assert_same_image(name, &a, &b)
}

#[test]
fn culling_is_planned_where_it_pays() {
    use sdfmarch::cpu::cull;
    let plan = |scene: &Scene| {
        let a = scene.analyse();
        let bounds = cull::lower_bounds(&scene.root, &a);
        match &scene.root {
            sdfmarch::scene::Node::Union(c) => cull::plan_union(c, 0, &bounds),
            sdfmarch::scene::Node::Material { child, .. } => match child.as_ref() {
                sdfmarch::scene::Node::Union(c) => cull::plan_union(c, 1, &bounds),
                _ => None,
            },
            _ => None,
        }
    };
    // The seed: four children, one costly: not worth it (measured 1.5× slower culled).
    assert!(plan(&Scene::seed()).is_none());
    // Ten guarded columns and a plane: planned, the plane first and unguarded.
    let p = plan(&columns()).expect("columns are culled");
    assert!(matches!(
        p.parts[0],
        cull::Part::Child {
            child: 0,
            guard: None,
            ..
        }
    ));
    assert_eq!(p.parts.len(), 11);
    // 16 spheres: evaluated in line; 4096: one group with a BVH over all of them.
    assert!(plan(&sdfmarch::report::bench::scaled_scene(16).unwrap()).is_none());
    let p = plan(&sdfmarch::report::bench::scaled_scene(4096).unwrap()).expect("a group");
    let groups: Vec<&cull::GroupPlan> = p
        .parts
        .iter()
        .filter_map(|x| match x {
            cull::Part::Group(g) => Some(g),
            cull::Part::Child { .. } => None,
        })
        .collect();
    assert_eq!(groups.len(), 1);
    assert_eq!(groups[0].items.len(), 4096);
    assert!(groups[0].depth() <= 11, "depth {}", groups[0].depth());
}

#[test]
fn cpu_culling_keeps_the_image_of_scaled_and_random_scenes() {
    for n in [1, 16, 256] {
        let scene = sdfmarch::report::bench::scaled_scene(n).unwrap();
        let skipped = cpu_check(&format!("scaled-{n}"), &scene, 97, 61, Precision::F32);
        eprintln!("scaled-{n}: {skipped} rays skipped");
    }
    for seed in 0..32 {
        let scene = sdfmarch::scene::random::random_scene(seed, 4);
        cpu_check(&format!("random-{seed}"), &scene, 41, 29, Precision::F32);
    }
    cpu_check("columns", &columns(), 97, 61, Precision::F32);
    cpu_check("columns-f64", &columns(), 61, 41, Precision::F64);
    cpu_check(
        "scaled-1024",
        &sdfmarch::report::bench::scaled_scene(1024).unwrap(),
        61,
        41,
        Precision::F32,
    );
    cpu_check("seed", &Scene::seed(), 97, 61, Precision::F32);
    cpu_check("seed-f64", &Scene::seed(), 97, 61, Precision::F64);
}

fn renderer() -> VulkanRenderer {
    VulkanRenderer::new(&GpuOptions {
        validation: true,
        ..GpuOptions::default()
    })
    .unwrap_or_else(|e| {
        panic!(
            "no Vulkan device for the GPU tests ({e}); install Mesa's lavapipe and the loader: \
             scripts/install-deps.sh"
        )
    })
}

fn gpu_check(
    r: &VulkanRenderer,
    name: &str,
    scene: &Scene,
    w: u32,
    h: u32,
    s: &VulkanSettings,
) -> usize {
    let a = r
        .render(scene, w, h, s, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let b = r
        .render(&unculled(scene), w, h, s, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_same_image(name, &a.frame, &b.frame)
}

#[test]
fn gpu_culling_keeps_the_image() {
    let r = renderer();
    let s = VulkanSettings {
        tile: [64, 64],
        ..VulkanSettings::default()
    };
    let scene = sdfmarch::report::bench::scaled_scene(16).unwrap();
    gpu_check(&r, "scaled-16", &scene, 97, 61, &s);
    for seed in 0..16 {
        let scene = sdfmarch::scene::random::random_scene(seed, 4);
        gpu_check(&r, &format!("random-{seed}"), &scene, 41, 29, &s);
    }
    gpu_check(&r, "columns", &columns(), 97, 61, &s);
    // One group of 100 spheres walked through its BVH (scene data in a storage buffer); the
    // unculled kernel evaluates them one after the other.
    let big = sdfmarch::report::bench::scaled_scene(100).unwrap();
    let skipped = gpu_check(&r, "scaled-100", &big, 61, 41, &s);
    assert!(skipped > 0, "rays that miss the wall are not marched");
    let f64s = VulkanSettings {
        precision: Precision::F64,
        ..s
    };
    gpu_check(&r, "columns-f64", &columns(), 41, 29, &f64s);
    gpu_check(
        &r,
        "scaled-256-f64",
        &sdfmarch::report::bench::scaled_scene(256).unwrap(),
        41,
        29,
        &f64s,
    );
    gpu_check(&r, "seed", &Scene::seed(), 97, 61, &s);
    let report = teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}
