//! One suite for every backend, written against [`RenderBackend`] only (the way fidget stamps
//! one evaluator suite out per backend): `tests/backends.rs` stamps it out for the CPU
//! reference and the system's Vulkan device, `tests/drivers.rs` runs it on every other
//! installed driver. Its cases hold whatever the implementation: awkward image sizes, the AOVs
//! agreeing with each other, the same ray giving the same pixel at any image size, an empty view
//! drawing only the background, a render repeating itself bit for bit, and a scene no file
//! could hold (made with the builder) refused by its node path. Each case returns
//! `Err` with where and by how much it failed.
#![allow(dead_code)]

use sdfmarch::frame::{Frame, NO_MATERIAL, Outcome};
use sdfmarch::render::{RenderBackend, VulkanSettings};
use sdfmarch::scene::builder::{smooth_union, sphere, union};
use sdfmarch::scene::{Background, Scene};

/// A case of the suite: its name and the check.
pub type Case = (
    &'static str,
    fn(&dyn RenderBackend) -> Result<String, String>,
);

/// Every case, in order.
pub const CASES: &[Case] = &[
    ("awkward_sizes_render_whole_frames", awkward_sizes),
    ("the_aovs_agree_with_each_other", aovs_agree),
    (
        "the_centre_ray_is_the_same_pixel_at_any_odd_size",
        centre_ray,
    ),
    ("a_view_of_nothing_draws_only_the_background", empty_view),
    ("a_render_repeats_itself_bit_for_bit", repeats),
    (
        "a_scene_no_file_could_hold_is_refused_by_its_node_path",
        invalid_scenes,
    ),
];

/// The scenes of the suite: the seed and every shipped example scene.
fn scenes() -> Vec<(String, Scene)> {
    let mut out = vec![("seed (built in)".to_string(), Scene::seed())];
    out.extend(crate::common::example_scenes());
    out
}

fn render(b: &dyn RenderBackend, scene: &Scene, w: u32, h: u32) -> Result<Frame, String> {
    b.render_scene(scene, w, h, &VulkanSettings::default())
        .map(|r| r.frame)
        .map_err(|e| format!("{} at {w}x{h}: {e}", b.device_name()))
}

/// Every pixel's AOVs agree: a hit has alpha 1, a material, a finite depth ≥ 0 and a unit normal
/// (within 1e-4 of length 1); a miss has alpha 0, no material and a zero normal; colours are
/// finite; no pixel is left uncomputed. Tolerance: exact but for the normal's length.
fn check_aovs(what: &str, f: &Frame) -> Result<(), String> {
    for i in 0..f.len() {
        let (x, y) = (i as u32 % f.width, i as u32 / f.width);
        let c = f.color[i];
        let hit = f.is_hit(i);
        let bad = if f.outcome[i] == Outcome::LoopLimit {
            Some("not computed (loop limit)".to_string())
        } else if c.iter().any(|v| !v.is_finite()) {
            Some(format!("colour {c:?} not finite"))
        } else if hit && (c[3] != 1.0 || f.material[i] == NO_MATERIAL) {
            Some(format!(
                "a hit with alpha {} material {}",
                c[3], f.material[i]
            ))
        } else if hit && !(f.depth[i].is_finite() && f.depth[i] >= 0.0) {
            Some(format!("a hit at depth {}", f.depth[i]))
        } else if hit && (length(f.normal[i]) - 1.0).abs() > 1e-4 {
            Some(format!(
                "a hit with normal {:?} (not unit length)",
                f.normal[i]
            ))
        } else if !hit && f.normal[i] != [0.0; 3] {
            Some(format!("a miss with normal {:?} (not zero)", f.normal[i]))
        } else if !hit && (c[3] != 0.0 || f.material[i] != NO_MATERIAL) {
            let o = f.outcome[i];
            Some(format!(
                "{o:?} with alpha {} material {}",
                c[3], f.material[i]
            ))
        } else {
            None
        };
        if let Some(bad) = bad {
            return Err(format!("{what}: pixel ({x}, {y}): {bad}"));
        }
    }
    Ok(())
}

fn length(n: [f32; 3]) -> f32 {
    (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// 1×1, a column, a row, sizes prime to every tile and workgroup: the frame has w·h pixels and
/// its AOVs agree ([`check_aovs`]).
fn awkward_sizes(b: &dyn RenderBackend) -> Result<String, String> {
    let sizes = [(1, 1), (1, 13), (13, 1), (7, 5), (37, 3)];
    for (w, h) in sizes {
        let f = render(b, &Scene::seed(), w, h)?;
        if (f.width, f.height, f.len()) != (w, h, (w * h) as usize) {
            let got = (f.width, f.height, f.len());
            return Err(format!(
                "{w}x{h}: a frame of {got:?} (width, height, pixels)"
            ));
        }
        check_aovs(&format!("seed at {w}x{h}"), &f)?;
    }
    Ok(format!("seed at {sizes:?}"))
}

/// The AOVs of every suite scene at 40×30 agree with each other ([`check_aovs`]).
fn aovs_agree(b: &dyn RenderBackend) -> Result<String, String> {
    let all = scenes();
    for (name, scene) in &all {
        check_aovs(name, &render(b, scene, 40, 30)?)?;
    }
    Ok(format!("{} scenes at 40x30", all.len()))
}

/// The centre pixel of an odd square image is the ray through the centre of the view at any
/// size ((x + ½) / w = ½ exactly for x = (w − 1) / 2): colour, normal, depth, steps, material
/// and outcome are the same at 1×1, 3×3 and 9×9. Tolerance: exact (the same ray through the same
/// code), but steps and colour only where culling cannot differ per tile (it cannot: the bounds
/// are per ray).
fn centre_ray(b: &dyn RenderBackend) -> Result<String, String> {
    let all = scenes();
    for (name, scene) in &all {
        let one = render(b, scene, 1, 1)?;
        for n in [3u32, 9] {
            let f = render(b, scene, n, n)?;
            let i = f.index(n / 2, n / 2);
            let got = pixel(&f, i);
            let want = pixel(&one, 0);
            if got != want {
                return Err(format!(
                    "{name}: the centre pixel at {n}x{n} is {got:?}, at 1x1 {want:?} \
                     (colour, normal, depth, steps, material, outcome)"
                ));
            }
        }
    }
    Ok(format!("{} scenes at 1x1, 3x3, 9x9", all.len()))
}

type Pixel = ([u32; 4], [u32; 3], u32, u32, u32, Outcome);

fn pixel(f: &Frame, i: usize) -> Pixel {
    let c = f.color[i].map(f32::to_bits);
    (
        c,
        f.normal[i].map(f32::to_bits),
        f.depth[i].to_bits(),
        f.steps[i],
        f.material[i],
        f.outcome[i],
    )
}

/// A sphere behind the camera: every pixel misses, with no material and alpha 0, and a uniform
/// background is drawn as its colour. Tolerance: the background within 1e-6 (f32 rounding of
/// the scene's colour).
fn empty_view(b: &dyn RenderBackend) -> Result<String, String> {
    let colour = glam::DVec3::new(0.2, 0.4, 0.6);
    let mut scene = Scene::new(sphere(1.0)).with_camera([0.0, 0.0, 5.0], [0.0, 0.0, 10.0], 40.0);
    scene.background = Background::Color(colour);
    let f = render(b, &scene, 23, 17)?;
    check_aovs("a sphere behind the camera", &f)?;
    for i in 0..f.len() {
        let c = f.color[i];
        let off = (0..3)
            .map(|k| (f64::from(c[k]) - colour[k]).abs())
            .fold(0.0, f64::max);
        if f.is_hit(i) || off > 1e-6 {
            let (x, y) = (i as u32 % f.width, i as u32 / f.width);
            return Err(format!(
                "pixel ({x}, {y}): {:?} colour {c:?}, the background is {colour} ({off:.2e} off)",
                f.outcome[i]
            ));
        }
    }
    Ok("23x17, every pixel the background".to_string())
}

/// Two renders of the seed at 64×48 are the same frame, bit for bit.
fn repeats(b: &dyn RenderBackend) -> Result<String, String> {
    let a = render(b, &Scene::seed(), 64, 48)?;
    let again = render(b, &Scene::seed(), 64, 48)?;
    match (0..a.len()).find(|&i| pixel(&a, i) != pixel(&again, i)) {
        None => Ok("seed at 64x48".to_string()),
        Some(i) => Err(format!(
            "pixel ({}, {}): {:?} then {:?}",
            i as u32 % a.width,
            i as u32 / a.width,
            pixel(&a, i),
            pixel(&again, i)
        )),
    }
}

/// Scenes the builder can make but no file could hold (a file's scene is validated when it is
/// read): each render is an error naming where the scene is wrong, never a panic or a frame.
fn invalid_scenes(b: &dyn RenderBackend) -> Result<String, String> {
    let ok = Scene::new(sphere(1.0));
    let mut no_light = ok.clone();
    no_light.lights.clear();
    let cases = [
        ("an empty union", Scene::new(union([])), "root.union"),
        (
            "a NaN offset",
            Scene::new(sphere(1.0).translate([f64::NAN, 0.0, 0.0])),
            "root.translate",
        ),
        (
            "a smooth union of k = 0",
            Scene::new(smooth_union(0.0, [sphere(1.0), sphere(0.5)])),
            "root.smooth_union",
        ),
        ("no light", no_light, "lights"),
        (
            "a camera looking at itself",
            ok.with_camera([0.0, 0.0, -4.0], [0.0, 0.0, -4.0], 40.0),
            "camera",
        ),
    ];
    for (what, scene, path) in &cases {
        if scene.validate().is_ok() {
            return Err(format!("{what}: the scene validates"));
        }
        let settings = VulkanSettings::default();
        let e = match b.render_scene(scene, 8, 6, &settings) {
            Ok(_) => return Err(format!("{what}: rendered")),
            Err(e) => e.to_string(),
        };
        if !e.contains(path) {
            return Err(format!("{what}: the error does not name {path}: {e}"));
        }
    }
    Ok(format!("{} scenes refused by path", cases.len()))
}
