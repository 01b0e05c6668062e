//! Culling must not change the image: scenes rendered with `settings.culling` on and off agree,
//! on the CPU reference (f32 and f64) and on the Vulkan backend.

use sdfmarch::frame::{Frame, Outcome};
use sdfmarch::gpu::teardown;
use sdfmarch::plan::march::Algorithm;
use sdfmarch::render::{Variant, VulkanRenderer, VulkanSettings};
use sdfmarch::scene::Scene;
use sdfmarch::{Precision, cpu};

mod common;
use common::renderer;

fn unculled(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.settings.culling = false;
    s
}

/// Every pixel is identical in the culled and the unculled render, but for the depth and step
/// count of rays the culled render did not march (rays that miss the scene's bounds: 0 steps) or
/// stopped marching where they left the bounds: those missed (`Far`) in the culled render, did
/// not hit in the unculled one, and show the same background. Returns the numbers of rays not
/// marched and of rays ended early.
fn assert_same_image(name: &str, culled: &Frame, plain: &Frame) -> (usize, usize) {
    assert_eq!(culled.len(), plain.len());
    let mut skipped = 0;
    let mut ended = 0;
    for i in 0..culled.len() {
        let ended_early = culled.outcome[i] == Outcome::Far
            && (culled.steps[i] != plain.steps[i]
                || culled.depth[i].to_bits() != plain.depth[i].to_bits());
        if culled.steps[i] == 0 || ended_early {
            skipped += usize::from(culled.steps[i] == 0);
            ended += usize::from(culled.steps[i] != 0);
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
    (skipped, ended)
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

/// A wall of 12 × 12 boxes of two sizes at three depths with ambient occlusion: one group whose
/// items carry a second element (the half extents), so its ambient occlusion walks the group
/// once for all samples (codegen/map/ao.rs).
fn box_wall() -> Scene {
    use sdfmarch::scene::builder::{cuboid, union};
    use sdfmarch::scene::{AoSettings, Material};
    let mut children = Vec::new();
    for j in 0..12 {
        for i in 0..12 {
            let (x, y) = (-1.8 + 0.33 * f64::from(i), -1.8 + 0.33 * f64::from(j));
            let half = if (i + j) % 3 == 0 {
                [0.1; 3]
            } else {
                [0.12, 0.08, 0.1]
            };
            let z = 0.1 * f64::from((i * 7 + j) % 5) - 0.2;
            children.push(cuboid(half).translate([x, y, z]));
        }
    }
    let mut scene = Scene::new(union(children).material(Material::new([0.5, 0.6, 0.7], 8.0, 0.3)))
        .with_camera([1.0, 1.5, -6.0], [0.0, 0.0, 0.0], 45.0);
    scene.settings.ao = Some(AoSettings {
        samples: 4,
        spacing: 0.08,
        strength: 2.5,
    });
    scene
}

fn cpu_check(name: &str, scene: &Scene, w: u32, h: u32, p: Precision) -> (usize, usize) {
    cpu_check_with(name, scene, (w, h), p, Algorithm::SceneAware)
}

/// [`cpu_check`] with primary rays traced by `algorithm` (the naive march still walks a wall of
/// spheres through the culled union and the ray bounds; the scene-aware plan intersects it
/// exactly, `plan::spheres`).
fn cpu_check_with(
    name: &str,
    scene: &Scene,
    (w, h): (u32, u32),
    p: Precision,
    algorithm: Algorithm,
) -> (usize, usize) {
    let a = cpu::render_with(scene, w, h, p, algorithm, &|_| {});
    let b = cpu::render_with(&unculled(scene), w, h, p, algorithm, &|_| {});
    assert_same_image(name, &a, &b)
}

#[test]
fn culling_is_planned_where_it_pays() {
    use sdfmarch::plan::cull;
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
    // ... and cell lists over it, short ones, reaching one cell: a thin group's cells are
    // coarser (twice the share of an item's side), so its lists reach its AO's samples'
    // nearest items (tests below).
    let grid = groups[0].grid.as_ref().expect("a grid over the wall");
    let mean = grid.entries.len() as f64 / grid.cells.len() as f64;
    assert!(mean < 12.0, "{mean} entries per cell");
    assert!(grid.reach > 0.0 && grid.reach == grid.cell);
    let side = 2.0 * sdfmarch::report::bench::RADIUS_SHARE * sdfmarch::report::bench::WALL / 64.0;
    let thin = cull::GRID_CELL_THIN * cull::GRID_CELL_SHARE * side;
    assert!(
        (grid.cell - thin).abs() <= 1e-9 * thin,
        "{} against {thin}",
        grid.cell
    );
    // A cloud as deep as it is wide is not thin (and dense enough that its cell is not grown
    // to keep the cells within 32 an item).
    let p = plan(&cloud(4000, 1.0)).expect("a group");
    let cull::Part::Group(g) = &p.parts[0] else {
        panic!("no group first")
    };
    let grid = g.grid.as_ref().expect("a grid");
    // The share of the median side (at most 0.05: radii up to 0.025), not twice it.
    let most = cull::GRID_CELL_SHARE * 0.05;
    assert!(
        grid.reach == grid.cell && grid.cell <= most,
        "{}",
        grid.cell
    );
}

/// `n` spheres of random radii at random places in a box `1 × 1 × depth`.
fn cloud(n: usize, depth: f64) -> Scene {
    use sdfmarch::scene::builder::{sphere, union};
    let mut rng = sdfmarch::testing::random::Rng::new(0x9e37_79b9_7f4a_7c15 ^ n as u64);
    let children: Vec<_> = (0..n)
        .map(|_| {
            let c = [
                rng.unit() - 0.5,
                rng.unit() - 0.5,
                (rng.unit() - 0.5) * depth,
            ];
            sphere(0.005 + 0.02 * rng.unit()).translate(c)
        })
        .collect();
    Scene::new(union(children))
}

/// The grid's promise anywhere, the ambient occlusion's samples above a wall included: for a
/// point clamped into the group's box, every item the clamped point's cell does not list is
/// farther than `√(reach² + h²)` from the point, `h` its distance from the box.
#[test]
fn unlisted_items_are_farther_than_the_reach_and_the_height() {
    use sdfmarch::plan::cull;
    let mut rng = sdfmarch::testing::random::Rng::new(0x5851_f42d_4c95_7f2d);
    let scenes = [
        sdfmarch::report::bench::scaled_scene(1024).unwrap(),
        cloud(400, 0.02),
        cloud(200, 1.0),
    ];
    for (case, scene) in scenes.iter().enumerate() {
        let a = scene.analyse();
        let bounds = cull::lower_bounds(&scene.root, &a);
        let children = match &scene.root {
            sdfmarch::scene::Node::Union(c) => (c, 0),
            sdfmarch::scene::Node::Material { child, .. } => match child.as_ref() {
                sdfmarch::scene::Node::Union(c) => (c, 1),
                _ => unreachable!(),
            },
            _ => unreachable!(),
        };
        let plan = cull::plan_union(children.0, children.1, &bounds).expect("a group");
        let cull::Part::Group(g) = &plan.parts[0] else {
            panic!("case {case}: no group first");
        };
        let grid = g.grid.as_ref().expect("a grid");
        let indices = cull::child_indices(children.0, children.1);
        let item_box = |k: usize| bounds[indices[g.items[k].child]].unwrap().aabb;
        let root = g.nodes[0].aabb;
        let [nx, ny, nz] = grid.dims;
        let span = root.max - root.min;
        for _ in 0..1500 {
            // Points in and around the box, up to its size beyond it.
            let u = glam::DVec3::new(rng.unit(), rng.unit(), rng.unit()) * 3.0 - 1.0;
            let p = root.min + u * span.max(glam::DVec3::splat(span.max_element() * 0.25));
            let c = p.clamp(root.min, root.max);
            let h = (p - c).length();
            let cell = ((c - grid.origin) / grid.cell).floor();
            let ix = [cell.x, cell.y, cell.z].map(|v| v.max(0.0) as u32);
            let (x, y, z) = (ix[0].min(nx - 1), ix[1].min(ny - 1), ix[2].min(nz - 1));
            let (first, count) = grid.cells[((z * ny + y) * nx + x) as usize];
            let listed = &grid.entries[first as usize..(first + count) as usize];
            let bound = (grid.reach * grid.reach + h * h).sqrt();
            for k in 0..g.items.len() {
                if listed.binary_search(&(k as u32)).is_ok() {
                    continue;
                }
                let b = item_box(k);
                let d = (b.min - p).max(p - b.max).max(glam::DVec3::ZERO).length();
                assert!(
                    d > bound,
                    "case {case}: item {k} unlisted at {d} from {p} (reach {}, h {h})",
                    grid.reach
                );
            }
        }
    }
}

/// The grid's promise, checked at random points of random groups: every item a cell does not
/// list is farther than the reach from every point of the cell (its box is), and the lists are
/// ascending, so the lists plus the threshold test return what the full union returns.
#[test]
fn grid_cells_list_every_item_within_their_reach() {
    use sdfmarch::plan::cull;
    use sdfmarch::scene::builder::{sphere, union};
    let mut rng = sdfmarch::testing::random::Rng::new(0x2545_f491_4f6c_dd1d);
    let mut next = move || rng.unit();
    for case in 0..4 {
        let n = 64 + 100 * case;
        let spread = [1.0, 10.0, 0.01, 1e3][case];
        let children: Vec<_> = (0..n)
            .map(|_| {
                let c = [next() - 0.5, next() - 0.5, (next() - 0.5) * 0.3].map(|v| v * spread);
                sphere(spread * (0.002 + 0.03 * next())).translate(c)
            })
            .collect();
        let scene = Scene::new(union(children));
        let a = scene.analyse();
        let bounds = cull::lower_bounds(&scene.root, &a);
        let sdfmarch::scene::Node::Union(c) = &scene.root else {
            unreachable!()
        };
        let plan = cull::plan_union(c, 0, &bounds).expect("a group");
        let cull::Part::Group(g) = &plan.parts[0] else {
            panic!("case {case}: no group first: {:?}", plan.parts[0]);
        };
        let grid = g.grid.as_ref().expect("a grid");
        let indices = cull::child_indices(c, 0);
        let item_box = |k: usize| bounds[indices[g.items[k].child]].unwrap().aabb;
        let [nx, ny, nz] = grid.dims;
        for _ in 0..2000 {
            let cell = [nx, ny, nz].map(|d| (next() * f64::from(d)).floor().min(f64::from(d - 1)));
            let u = [next(), next(), next()];
            let p = grid.origin
                + glam::DVec3::new(cell[0] + u[0], cell[1] + u[1], cell[2] + u[2]) * grid.cell;
            let index = ((cell[2] as u32 * ny + cell[1] as u32) * nx + cell[0] as u32) as usize;
            let (first, count) = grid.cells[index];
            let listed = &grid.entries[first as usize..(first + count) as usize];
            assert!(listed.windows(2).all(|w| w[0] < w[1]), "ascending");
            for k in 0..g.items.len() {
                if listed.contains(&(k as u32)) {
                    continue;
                }
                let b = item_box(k);
                let q = (b.min - p).max(p - b.max).max(glam::DVec3::ZERO);
                assert!(
                    q.length() > grid.reach,
                    "case {case}: item {k} unlisted at {} from {p} (reach {})",
                    q.length(),
                    grid.reach
                );
            }
        }
    }
}

#[test]
fn cpu_culling_keeps_the_image_of_scaled_and_random_scenes() {
    for n in [1, 16, 256] {
        let scene = sdfmarch::report::bench::scaled_scene(n).unwrap();
        cpu_check(&format!("scaled-{n}"), &scene, 97, 61, Precision::F32);
        let (skipped, ended) = cpu_check_with(
            &format!("scaled-{n}-naive"),
            &scene,
            (97, 61),
            Precision::F32,
            Algorithm::Naive,
        );
        eprintln!("scaled-{n}: {skipped} rays skipped, {ended} ended where they left the bounds");
        if n == 256 {
            assert!(skipped > 0 && ended > 0, "rays miss the wall or pass it");
        }
    }
    for seed in 0..32 {
        let scene = sdfmarch::testing::random::random_scene(seed, 4);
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

fn gpu_check(
    r: &VulkanRenderer,
    name: &str,
    scene: &Scene,
    w: u32,
    h: u32,
    s: &VulkanSettings,
) -> (usize, usize) {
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
        let scene = sdfmarch::testing::random::random_scene(seed, 4);
        gpu_check(&r, &format!("random-{seed}"), &scene, 41, 29, &s);
    }
    gpu_check(&r, "columns", &columns(), 97, 61, &s);
    // One group of 100 spheres walked through its BVH (scene data in a storage buffer); the
    // unculled kernel evaluates them one after the other.
    // (In the naive march: the scene-aware plan intersects a wall of spheres exactly.)
    // Its ambient occlusion walks the group once for all samples, the unculled kernel's
    // evaluates the field once per sample: the same picture (spheres, and boxes, whose items
    // carry a second element).
    let big = sdfmarch::report::bench::scaled_scene(100).unwrap();
    gpu_check(&r, "scaled-100", &big, 61, 41, &s);
    gpu_check(&r, "box-wall", &box_wall(), 61, 41, &s);
    // A thin wall's grid reaches two cells: its AO samples take the lists of the cells under
    // them and walk the BVH only where a list does not settle them.
    let wall = sdfmarch::report::bench::scaled_scene(1024).unwrap();
    gpu_check(&r, "scaled-1024", &wall, 41, 29, &s);
    let naive = VulkanSettings {
        variant: Variant::Naive,
        ..s
    };
    let (skipped, ended) = gpu_check(&r, "scaled-100-naive", &big, 61, 41, &naive);
    assert!(skipped > 0, "rays that miss the wall are not marched");
    assert!(
        ended > 0,
        "rays that pass the wall end where they leave its bounds"
    );
    let f64s = VulkanSettings {
        precision: Precision::F64,
        ..s
    };
    gpu_check(&r, "columns-f64", &columns(), 41, 29, &f64s);
    gpu_check(&r, "box-wall-f64", &box_wall(), 41, 29, &f64s);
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
