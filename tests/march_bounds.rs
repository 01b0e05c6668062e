//! The bounds the scene-aware march is clipped to hold what they bound: a twisted or bent rest's
//! cylinder (`src/plan/cylinder.rs`) holds every point inside its surface, and the marches
//! clipped to it pass the oracle on the CPU reference and on Vulkan.

use glam::DVec3;
use sdfmarch::Precision;
use sdfmarch::oracle::Oracle;
use sdfmarch::plan::march::{Algorithm, MarchPlan};
use sdfmarch::render::VulkanSettings;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Axis, Node, Scene};
use sdfmarch::vec3::V3;

mod common;
mod oracle_support;
use oracle_support::{Backend, judge, passes};

const W: u32 = 64;
const H: u32 = 48;

/// Warped rests on the seed's floor, each with a cylinder: a bend, a twist about x turned
/// about its own axis (the centre moves, the axis stays), a scaled twist, and the seed.
fn warped_scenes() -> Vec<(&'static str, Scene)> {
    let on_floor = |rest: Node| {
        let mut s = Scene::seed();
        s.root = union([plane([0.0, 1.0, 0.0], 0.0), rest]);
        s
    };
    vec![
        ("seed", Scene::seed()),
        (
            "bent box",
            on_floor(
                rounded_box([0.9, 0.2, 0.3], 0.05)
                    .bend(0.8)
                    .translate([0.3, 1.0, 0.0]),
            ),
        ),
        (
            "twisted bar turned about its axis",
            on_floor(
                rounded_box([1.0, 0.3, 0.1], 0.02)
                    .twist(Axis::X, 2.5)
                    .translate([0.0, 0.2, 0.1])
                    .rotate([1.0, 0.0, 0.0], 37.0)
                    .translate([0.5, 1.0, -1.0]),
            ),
        ),
        (
            "scaled column",
            on_floor(
                rounded_box([0.4, 1.45, 0.4], 0.05)
                    .twist(Axis::Y, 1.0)
                    .scale(0.8)
                    .translate([0.4, 1.2, 0.0]),
            ),
        ),
    ]
}

fn plan(scene: &Scene) -> MarchPlan {
    MarchPlan::new(scene, &scene.analyse(), Algorithm::SceneAware).expect("a plan")
}

/// Every point of a grid through the rest's box where the field is at most 0 lies inside the
/// cylinder, 1e-3 inside its grown radius; the grid finds such points in every scene.
#[test]
fn warped_surfaces_lie_in_their_cylinders() {
    for (name, scene) in warped_scenes() {
        let plan = plan(&scene);
        let c = plan
            .rest_cylinder
            .unwrap_or_else(|| panic!("{name}: no cylinder"));
        let b = plan.rest_bounds.expect("a box");
        let shader = sdfmarch::cpu::Shader::<f64>::new(&scene, &scene.analyse(), 1, 1);
        let n = 40;
        let mut inside = 0;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let f = DVec3::new(f64::from(i), f64::from(j), f64::from(k)) / f64::from(n);
                    let p = b.min + (b.max - b.min) * f;
                    if p.y > 0.01 && shader.map(V3::of(p)).d <= 0.0 {
                        inside += 1;
                        let r = c.radial2(p).sqrt();
                        assert!(
                            r < c.radius - 1e-3,
                            "{name}: {p} is {r} from the axis, {c:?}"
                        );
                    }
                }
            }
        }
        assert!(inside > 50, "{name}: {inside} points inside");
    }
}

/// The clipped marches pass the oracle: the CPU reference's and Vulkan's pictures of the warped
/// scenes, each judged against the oracle's image.
#[test]
fn marches_clipped_to_a_cylinder_pass_the_oracle() {
    let vk = common::renderer();
    for (name, scene) in warped_scenes() {
        let oracle = Oracle::new(&scene).unwrap();
        let image = oracle.render(W, H, false);
        let b = Backend::Cpu(Precision::F32);
        let cpu = sdfmarch::cpu::render_with(
            &scene,
            W,
            H,
            Precision::F32,
            Algorithm::SceneAware,
            &|_| {},
        );
        let gpu = vk
            .render(&scene, W, H, &VulkanSettings::default(), &mut |_, _| {})
            .unwrap()
            .frame;
        for (what, frame) in [("cpu", &cpu), ("vulkan", &gpu)] {
            let r = judge(&oracle, &image, frame, b);
            assert!(passes(&r), "{name} {what}: {r}");
        }
    }
}
