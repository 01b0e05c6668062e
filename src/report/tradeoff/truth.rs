//! The independent oracle as a study's reference, and the split of a configuration's error into
//! geometry and shading, and into pixels next to an edge or a checker boundary and the rest.
//!
//! The oracle ([`crate::oracle`]) finds each ray's first surface from the sign of its own f64
//! field of the scene model, so a mistake of the plan the renderers share (bounds, warps,
//! guards) shows as error against it, where the converged CPU reference draws the same mistake.
//! Its image is written as a [`Frame`] whose material ids are the renderers' (the scene's
//! material table), so that every metric of [`super::errors`] applies unchanged.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::frame::{Frame, NO_MATERIAL, Outcome};
use crate::oracle::{Oracle, OracleImage};
use crate::scene::{CheckerAxes, Material, Scene};

use super::*;

/// Version of the oracle reference's cache files; bumping it invalidates them.
pub(super) const ORACLE_VERSION: u32 = 1;

/// What a study measures its configurations against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Reference {
    /// The independent oracle ([`crate::oracle`]): f64, first surfaces from the field's sign,
    /// the documented shading.
    #[default]
    Oracle,
    /// The CPU reference in f64 with tight marching ([`ReferenceSettings`]): the same plan as
    /// the renderers, converged.
    Converged,
}

impl Reference {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Oracle => "oracle",
            Reference::Converged => "converged",
        }
    }
}

impl std::str::FromStr for Reference {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "oracle" => Ok(Reference::Oracle),
            "converged" => Ok(Reference::Converged),
            o => Err(format!(
                "unknown reference '{o}' (expected oracle or converged)"
            )),
        }
    }
}

/// The cache key of the oracle's image of a scene at a size.
pub fn oracle_cache_key(scene: &Scene, width: u32, height: u32) -> String {
    format!(
        "v{ORACLE_VERSION}-{:016x}-{width}x{height}",
        scene.content_hash()
    )
}

/// The file of a cached oracle image in a cache folder.
pub fn oracle_cache_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("tradeoff-oracle-{key}.bin"))
}

/// The oracle's shaded image of `scene` as a frame with the renderers' material ids (an
/// oracle material that is not in the scene's table is written as [`NO_MATERIAL`], which no
/// render matches). `progress(rows)` is called as rows finish.
pub fn render_oracle(
    scene: &Scene,
    width: u32,
    height: u32,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Frame> {
    let all: Vec<usize> = (0..width as usize * height as usize).collect();
    let done = AtomicU32::new(0);
    let w = width as usize;
    let mut frame = oracle_pixels(scene, width, height, &all, &|i| {
        if (i + 1) % w == 0 {
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
        }
    })?;
    frame.width = width;
    frame.height = height;
    Ok(frame)
}

/// The oracle's shaded pixels `pixels` (row-major indices) of a `width`×`height` image of
/// `scene`, as a `pixels.len()`×1 frame with the renderers' material ids ([`render_oracle`]);
/// `done(k)` is called after the k-th pixel, in any order.
pub fn oracle_pixels(
    scene: &Scene,
    width: u32,
    height: u32,
    pixels: &[usize],
    done: &(dyn Fn(usize) + Sync),
) -> Result<Frame> {
    let oracle = Oracle::new(scene).map_err(|e| invalid("scene", e.to_string()))?;
    let rays = oracle.rays(width, height);
    let w = width as usize;
    let computed: Vec<_> = pixels
        .par_iter()
        .enumerate()
        .map(|(k, &i)| {
            let p = oracle.pixel(&rays, (i % w) as u32, (i / w) as u32, true);
            done(k);
            p
        })
        .collect();
    let image = OracleImage {
        width: pixels.len() as u32,
        height: 1,
        pixels: computed,
    };
    let materials = scene.analyse().materials.materials;
    let mut frame = image.to_frame();
    for (i, p) in image.pixels.iter().enumerate() {
        if let Some(h) = p.hit {
            let m = oracle.material(h.material);
            frame.material[i] = materials
                .iter()
                .position(|x| x == m)
                .map_or(NO_MATERIAL, |k| k as u32);
        }
    }
    Ok(frame)
}

/// The pixels `pixels` of a frame as a `pixels.len()`×1 frame.
pub fn gather(frame: &Frame, pixels: &[usize]) -> Frame {
    let mut out = Frame::new(pixels.len() as u32, 1);
    for (k, &i) in pixels.iter().enumerate() {
        out.color[k] = frame.color[i];
        out.depth[k] = frame.depth[i];
        out.normal[k] = frame.normal[i];
        out.steps[k] = frame.steps[i];
        out.material[k] = frame.material[i];
        out.outcome[k] = frame.outcome[i];
    }
    out
}

/// The oracle's frame of a scene at a size ([`render_oracle`]), read from `cache_dir` when
/// cached there, else rendered and written there ([`oracle_cache_path`]), sealed under its key
/// and the scene's content ([`crate::files::sealed`]) as the converged reference is.
pub fn oracle_reference(
    scene: &Scene,
    width: u32,
    height: u32,
    cache_dir: Option<&Path>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(Frame, ReferenceSource)> {
    let key = oracle_cache_key(scene, width, height);
    let seal = crate::files::sealed::key(&[
        b"sdfmarch tradeoff oracle",
        key.as_bytes(),
        &scene.content_key(),
    ]);
    let path = cache_dir.map(|d| oracle_cache_path(d, &key));
    if let Some(p) = &path
        && let Some(frame) = cached_frame(p, &seal, width, height)
    {
        return Ok((frame, ReferenceSource::Cached(p.clone())));
    }
    let start = Instant::now();
    let frame = render_oracle(scene, width, height, progress)?;
    let seconds = start.elapsed().as_secs_f64();
    let cached_to = path.filter(|p| store_frame(p, &seal, &frame));
    Ok((frame, ReferenceSource::Computed { seconds, cached_to }))
}

/// What a pixel of a reference shows, for finding boundaries: hit or not, material, and the
/// checker cell of the hit point (where the material has a checker).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Look {
    hit: bool,
    material: u32,
    cell: [i64; 3],
}

fn look(scene: &Scene, materials: &[Material], frame: &Frame, dir: DVec3, i: usize) -> Look {
    if !frame.is_hit(i) {
        return Look {
            hit: false,
            material: NO_MATERIAL,
            cell: [0; 3],
        };
    }
    let m = frame.material[i];
    let cell = materials
        .get(m as usize)
        .and_then(|mat| mat.checker.as_ref())
        .map_or([0; 3], |c| {
            let p = scene.camera.eye + dir * f64::from(frame.depth[i]);
            let f = (p / c.cell).floor();
            let keep = match c.axes {
                CheckerAxes::XZ => [true, false, true],
                CheckerAxes::XY => [true, true, false],
                CheckerAxes::YZ => [false, true, true],
                CheckerAxes::XYZ => [true, true, true],
            };
            let v = f.to_array();
            std::array::from_fn(|k| if keep[k] { v[k] as i64 } else { 0 })
        });
    Look {
        hit: true,
        material: m,
        cell,
    }
}

/// Per pixel (row-major): true where the reference frame shows a boundary in the pixel's
/// 8-neighbourhood — a silhouette (hit next to miss), a material edge or a checker boundary —
/// where a shift of the surface far below a pixel changes the pixel's whole colour.
pub fn boundary_mask(scene: &Scene, reference: &Frame) -> Vec<bool> {
    let (w, h) = (reference.width, reference.height);
    let rays = crate::oracle::Rays::new(&scene.camera, w, h);
    let materials = scene.analyse().materials.materials;
    let looks: Vec<Look> = (0..reference.len())
        .map(|i| {
            let (x, y) = (i as u32 % w, i as u32 / w);
            look(scene, &materials, reference, rays.dir(x, y), i)
        })
        .collect();
    (0..reference.len())
        .map(|i| {
            let (x, y) = (i64::from(i as u32 % w), i64::from(i as u32 / w));
            (-1..=1i64).any(|dy| {
                (-1..=1i64).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    nx >= 0
                        && ny >= 0
                        && nx < i64::from(w)
                        && ny < i64::from(h)
                        && looks[(ny * i64::from(w) + nx) as usize] != looks[i]
                })
            })
        })
        .collect()
}

/// A configuration's error against the reference, split two ways. The RMSE parts are each
/// part's share of the whole image's RMSE: `√(Σ_part |Δ|² / 3N)` over the pixels of the part,
/// N all pixels, so that `geometry² + shading² + background² = rmse²` and
/// `boundary² + rest² = rmse²`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ErrorSplit {
    /// Hit-mask flips: pixels where one frame hits and the other does not.
    pub hit_flips: usize,
    /// Pixels where both hit different materials.
    pub material_flips: usize,
    /// Largest relative depth difference where both hit the same material.
    pub depth_max_rel: f64,
    /// RMS relative depth difference where both hit the same material.
    pub depth_rms_rel: f64,
    /// RMSE share of the geometry: pixels with a hit-mask or material flip.
    pub geometry_rmse: f64,
    /// RMSE share of the shading: pixels where both hit the same material (interior colour).
    pub shading_rmse: f64,
    /// RMSE share of the pixels where both miss (the background).
    pub background_rmse: f64,
    /// Pixels next to a boundary of the reference ([`boundary_mask`]).
    pub boundary_pixels: usize,
    /// RMSE share of the boundary pixels.
    pub boundary_rmse: f64,
    /// RMSE share of the other pixels.
    pub rest_rmse: f64,
    /// Wrong pixels ([`Errors::wrong`]) next to a boundary.
    pub boundary_wrong: usize,
    /// Wrong pixels away from every boundary.
    pub rest_wrong: usize,
}

/// The split of `frame`'s error against `reference` (`boundary` from [`boundary_mask`] of the
/// reference; `tolerance` the wrong-pixel threshold of [`super::errors`]).
pub fn split(reference: &Frame, frame: &Frame, boundary: &[bool], tolerance: f32) -> ErrorSplit {
    let mut s = ErrorSplit::default();
    let [mut geo, mut shade, mut bg, mut edge, mut rest] = [0.0f64; 5];
    let (mut depth_sq, mut depth_n) = (0.0f64, 0usize);
    for (i, &on_boundary) in boundary.iter().enumerate().take(reference.len()) {
        let (a, b) = (reference.color[i], frame.color[i]);
        let mut sq = 0.0f64;
        let mut m = 0.0f32;
        for k in 0..3 {
            let d = (a[k] - b[k]).abs();
            let d = if d.is_nan() { f32::INFINITY } else { d };
            m = m.max(d);
            sq += f64::from(d) * f64::from(d);
        }
        let (ha, hb) = (reference.is_hit(i), frame.is_hit(i));
        let same_material = reference.material[i] == frame.material[i];
        let flipped = ha != hb || (ha && !same_material);
        match (ha, hb) {
            (true, true) if same_material => {
                shade += sq;
                let (ta, tb) = (f64::from(reference.depth[i]), f64::from(frame.depth[i]));
                let rel = (ta - tb).abs() / ta.abs().max(f64::MIN_POSITIVE);
                let rel = if rel.is_nan() { f64::INFINITY } else { rel };
                s.depth_max_rel = s.depth_max_rel.max(rel);
                depth_sq += rel * rel;
                depth_n += 1;
            }
            (true, true) => {
                s.material_flips += 1;
                geo += sq;
            }
            (false, false) => bg += sq,
            _ => {
                s.hit_flips += 1;
                geo += sq;
            }
        }
        let wrong = flipped || m > tolerance;
        if on_boundary {
            s.boundary_pixels += 1;
            edge += sq;
            s.boundary_wrong += usize::from(wrong);
        } else {
            rest += sq;
            s.rest_wrong += usize::from(wrong);
        }
    }
    let n = 3.0 * reference.len().max(1) as f64;
    s.geometry_rmse = (geo / n).sqrt();
    s.shading_rmse = (shade / n).sqrt();
    s.background_rmse = (bg / n).sqrt();
    s.boundary_rmse = (edge / n).sqrt();
    s.rest_rmse = (rest / n).sqrt();
    s.depth_rms_rel = (depth_sq / depth_n.max(1) as f64).sqrt();
    s
}

/// The reference of a study of `scene` at a size, of the kind `options.against` asks for.
pub fn reference_of(
    scene: &Scene,
    options: &Options,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(Frame, ReferenceSource)> {
    let (w, h) = (options.width, options.height);
    match options.against {
        Reference::Oracle => oracle_reference(scene, w, h, options.cache_dir.as_deref(), progress),
        Reference::Converged => reference(
            scene,
            w,
            h,
            &options.reference,
            options.cache_dir.as_deref(),
            progress,
        ),
    }
}

/// Counts the outcomes of a reference frame: (hits, out of steps).
pub(super) fn reference_counts(frame: &Frame) -> (usize, usize) {
    let c = frame.outcome_counts();
    (c[Outcome::Hit as usize], c[Outcome::MaxSteps as usize])
}
