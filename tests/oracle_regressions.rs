//! Every defect the oracle found, kept: the scenes of `tests/oracle-regressions/` (each file says
//! what was wrong, with its seed where a random scene found it) must pass the oracle on the CPU
//! reference and on Vulkan, f32 and f64; and each defect has a test of the mechanism that was
//! wrong. Each of these failed before its fix.

use std::path::{Path, PathBuf};

use sdfmarch::Precision;
use sdfmarch::oracle::Oracle;
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::scene::analysis::smooth_union_depth;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::numerics::effective_epsilons;
use sdfmarch::scene::{Axis, Scene};

mod common;
mod oracle_support;
use oracle_support::*;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/oracle-regressions")
}

/// The regression scenes whose file name starts with `prefix` ("" for all).
fn regressions(prefix: &str) -> Vec<(String, Scene)> {
    let all = common::scenes_in(&corpus());
    let some: Vec<_> = all
        .into_iter()
        .filter(|(name, _)| name.starts_with(prefix))
        .collect();
    assert!(!some.is_empty(), "no regression scene named {prefix}*");
    some
}

/// The oracle's verdicts on a scene for every backend (Vulkan when `vk`), as failure texts.
fn check(vk: Option<&VulkanRenderer>, name: &str, scene: &Scene) -> Vec<String> {
    let oracle = Oracle::new(scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let image = oracle.render(W, H, false);
    let mut backends = vec![Backend::Cpu(Precision::F32), Backend::Cpu(Precision::F64)];
    if vk.is_some() {
        backends.extend([
            Backend::Vulkan(Precision::F32),
            Backend::Vulkan(Precision::F64),
        ]);
    }
    let mut out = Vec::new();
    for b in backends {
        let settings = VulkanSettings {
            tile: [32, 32],
            ..VulkanSettings::default()
        };
        match render(vk, b, scene, W, H, &settings) {
            Err(e) => out.push(format!("{name} {b}: {e}")),
            Ok(frame) => {
                let r = judge(&oracle, &image, &frame, b);
                if !passes(&r) {
                    out.push(format!("{name} {b}: {r}"));
                }
            }
        }
    }
    out
}

fn assert_passes(prefix: &str, vk: Option<&VulkanRenderer>) {
    let failures: Vec<String> = regressions(prefix)
        .iter()
        .flat_map(|(name, scene)| check(vk, name, scene))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_regression_scene_passes_the_oracle_on_cpu_and_vulkan() {
    let vk = common::renderer();
    assert_passes("", Some(&vk));
    let report = sdfmarch::gpu::teardown(vk.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

/// Node bounds: a smooth union of n children lies up to `smooth_union_depth(k, n)` below its
/// smallest child, which is more than k/4 from three children on; n equal spheres blend into a
/// sphere of radius exactly r + depth.
#[test]
fn smooth_unions_of_many_children_are_bounded_by_their_fold() {
    assert_passes("smooth-union-of-three", None);
    let k = 1.5;
    assert_eq!(smooth_union_depth(k, 1), 0.0);
    assert_eq!(smooth_union_depth(k, 2), k / 4.0);
    for n in 2..8 {
        let depth = smooth_union_depth(k, n);
        assert!(depth < k, "n = {n}: {depth}");
        let blob = smooth_union(k, (0..n).map(|_| sphere(0.5)));
        let field = sdfmarch::oracle::Field::new(&blob);
        let surface = 0.5 + depth;
        let d = field.d(glam::DVec3::new(surface, 0.0, 0.0));
        assert!(d.abs() < 1e-12, "n = {n}: field {d} at radius {surface}");
        let scene = Scene::new(blob);
        let b = scene.analyse().root().bounds;
        assert!(
            b.max.x >= surface,
            "n = {n}: bound {} < surface {surface}",
            b.max.x
        );
    }
}

/// Precision guards: the f32 guard counts coordinates in world units, so a scale down with its
/// inverse inside keeps the settings' epsilon, and a translation far out and back (whose
/// intermediate coordinates are large in world units too) still raises it.
#[test]
fn the_f32_guard_counts_coordinates_in_world_units() {
    assert_passes("guard-under-scale-down", None);
    let down = Scene::new(union([sphere(1.0).scale(1e5).scale(1e-5)]));
    let e = effective_epsilons(&down, &down.analyse(), Precision::F32);
    assert!(!e.guarded, "{e:?}");
    let far = Scene::new(union([sphere(1.0)
        .translate([1e5, 0.0, 0.0])
        .translate([-1e5, 0.0, 0.0])]));
    let e = effective_epsilons(&far, &far.analyse(), Precision::F32);
    assert!(e.guarded && e.floor > 1e-2, "{e:?}");
}

/// Warps: the far field of a twist or bend starts beyond the child's extent plus the largest of
/// its values a blend, rounding, shell or displacement above can turn into a surface, and never
/// falls below the distance to the warp's box.
#[test]
fn warp_far_fields_move_no_surface() {
    assert_passes("warp-under-smooth-union", None);
    assert_passes("nested-warps", None);
    let twisted = || sphere(0.3).translate([0.2, 0.0, 0.0]).twist(Axis::Y, 3.0);
    let plain = Scene::new(union([twisted(), sphere(0.2)]));
    let rounded = Scene::new(union([twisted().round(0.25), sphere(0.2)]));
    let blended = Scene::new(smooth_union(
        0.4,
        [twisted(), sphere(0.2), cuboid([0.1; 3])],
    ));
    let reach = |s: &Scene| {
        s.analyse()
            .nodes
            .iter()
            .find_map(|n| n.reach)
            .expect("a twist")
    };
    // Under a union the reach is the child's radial extent, sqrt(0.5² + 0.3²); a rounding adds
    // its radius, a smooth union of three (n − 1)·k.
    let extent = 0.5f64.hypot(0.3);
    assert!((reach(&plain) - extent).abs() < 1e-12, "{}", reach(&plain));
    assert!(
        (reach(&rounded) - (extent + 0.25)).abs() < 1e-12,
        "{}",
        reach(&rounded)
    );
    assert!(
        (reach(&blended) - (extent + 0.8)).abs() < 1e-12,
        "{}",
        reach(&blended)
    );
}

/// Domain operators: a repetition is the union of its copies, whatever the child's place and
/// size in its cell.
#[test]
fn repetitions_are_the_union_of_their_copies() {
    assert_passes("repeat-", None);
    assert_passes("bend-of-bounded-repeat", None);
}

/// A repetition of a child unbounded along an axis it repeats on is refused, naming the node and
/// the axis: the union of such copies is the outermost one or all of space, and the renderers
/// drew the own copy only (a counted repetition of a tilted plane differed from the union of its
/// copies in 4641 of 6912 pixels). A bounded child, however wide, still renders.
#[test]
fn repetitions_of_unbounded_children_are_refused_by_name() {
    let tilted = || plane([1.0, 1.0, 0.0], 0.0);
    let counted = Scene::new(tilted().repeat_n([2.0, 0.0, 0.0], [5, 1, 1]));
    let e = counted.validate().unwrap_err().to_string();
    assert!(
        e.contains("root.repeat") && e.contains("unbounded along x"),
        "{e}"
    );
    let deep = Scene::new(union([
        sphere(1.0),
        union([tilted(), sphere(0.5)]).repeat([0.0, 3.0, 0.0]),
    ]));
    let e = deep.validate().unwrap_err().to_string();
    assert!(
        e.contains("root.union[1].repeat") && e.contains("unbounded along y"),
        "{e}"
    );
    let bounded = Scene::new(intersection([tilted(), cuboid([1.0; 3])]).repeat([0.5, 0.0, 0.0]));
    bounded.validate().unwrap();
}

/// Warps of a child unbounded across their axis have no finite Lipschitz bound: the scenes of
/// `tests/oracle-regressions/refused/` are refused, naming the warp.
#[test]
fn warps_of_unbounded_children_are_refused_by_name() {
    let dir = corpus().join("refused");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let err = Scene::from_ron_file(&path).expect_err("an unbounded warp is refused");
        let text = err.to_string();
        assert!(
            text.contains("root.bend") && text.contains("unbounded across the warp axis"),
            "{}: {text}",
            path.display()
        );
        n += 1;
    }
    assert!(n > 0);
    let twisted_plane = Scene::new(union([plane([1.0, 0.0, 0.0], 0.5).twist(Axis::Y, 1.0)]));
    let err = twisted_plane.validate().expect_err("refused").to_string();
    assert!(err.contains("root.union[0].twist"), "{err}");
}
