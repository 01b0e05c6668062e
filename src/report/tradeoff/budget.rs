//! Error-budgeted rendering (`sdfmarch render --max-error E`): a small study of the marcher's
//! configurations, each measured against the oracle on a sample of the image's pixels, and the
//! fastest one whose error is within the budget.
//!
//! The study ([`run_study`]) renders every configuration of a [`BudgetSweep`] — a grid of max
//! steps × hit epsilon × over-relaxation, and around the scene's own settings one at a time
//! Lipschitz division, the normal method, AO samples, precision, kernel variant and workgroup —
//! at the full size on the device (GPU time: median of timestamp sums), and measures its
//! [`Errors`] against the oracle on a stratified sample of the pixels ([`sample_pixels`], 3072
//! by default: the oracle is f64 per pixel). The sample's errors estimate those of the whole
//! image at its own resolution; each comes with an upper bound ([`upper_bounds`]) that the
//! choice ([`choose`]) compares with the budget. The study does not depend on the budget, so it
//! is kept in the tuning cache ([`crate::render::tuning::StudyEntry`], keyed like the dispatch
//! entries) and any later budget or metric for the same scene, size class and device is
//! answered from it.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::precision::Precision;
use crate::render::tuning::{StudyEntry, TuningCache, TuningKey};
use crate::render::{Variant, VulkanRenderer, VulkanSettings};
use crate::report::common::stats::median;
use crate::scene::{NormalMethod, Scene};

use super::*;

/// Version of the study's definition; a cached study of another version is measured again.
pub const STUDY_VERSION: u32 = 2;

/// Pixels the oracle computes for a study by default (about 1.5 s on 2 cores).
pub const SAMPLES: usize = 16384;

/// The squared error (mean over RGB) assumed for a pixel the sample did not see, in the RMSE
/// bound: that of a pixel off by 0.5 in every channel, about what a flipped pixel costs.
pub const UNSEEN_SQUARED_ERROR: f64 = 0.25;

/// The z of the upper bounds ([`upper_bounds`]): 3 standard errors.
pub const BOUND_Z: f64 = 3.0;

/// A stratified sample of about `n` pixels (row-major indices, ascending) of a `width`×`height`
/// image: the image cut into about n cells of equal size, one pixel drawn in each (a fixed
/// hash of the cell, so a study is reproducible); every pixel when n ≥ width·height.
pub fn sample_pixels(width: u32, height: u32, n: usize) -> Vec<usize> {
    let total = width as usize * height as usize;
    if n >= total {
        return (0..total).collect();
    }
    let side = ((total as f64) / n.max(1) as f64).sqrt();
    let nx = ((f64::from(width) / side).round() as u32).clamp(1, width);
    let ny = ((n as f64 / f64::from(nx)).round() as u32).clamp(1, height);
    let mut out = Vec::with_capacity((nx * ny) as usize);
    for cy in 0..ny {
        for cx in 0..nx {
            let (x0, x1) = (cx * width / nx, (cx + 1) * width / nx);
            let (y0, y1) = (cy * height / ny, (cy + 1) * height / ny);
            let hash = crate::fnv::fnv1a(&[cx.to_le_bytes(), cy.to_le_bytes()].concat());
            let x = x0 + (hash as u32) % (x1 - x0).max(1);
            let y = y0 + ((hash >> 32) as u32) % (y1 - y0).max(1);
            out.push(y as usize * width as usize + x as usize);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Upper bounds of a whole image's errors from those of a sample of n of its `total` pixels
/// (`reference` and `frame` gathered at the sample, [`gather`]; `e` their errors): RMSE from the
/// mean m and spread of the per-pixel squared error, `√(m + f·(z·sd/√n + z²·cap/n))` (cap the
/// larger of the largest squared error seen and [`UNSEEN_SQUARED_ERROR`]: the last term is
/// what a few bad pixels the sample missed may add, as the Wilson bound's `z²/n` does for a
/// rate); wrong and hole
/// percentages by the Wilson score bound; max-abs the sample's, which is a bound (the exact
/// maximum) only for a sample of every pixel ([`choose`] refuses it otherwise). The margins are
/// scaled by `f = √((N − n)/(N − 1))`, the finite-population correction: a sample of every
/// pixel is exact.
pub fn upper_bounds(reference: &Frame, frame: &Frame, e: &Errors, total: usize, z: f64) -> Errors {
    let n = reference.len().max(1) as f64;
    let big_n = (total.max(2) as f64).max(n);
    let f = ((big_n - n) / (big_n - 1.0)).sqrt();
    let sq: Vec<f64> = (0..reference.len())
        .map(|i| {
            (0..3)
                .map(|k| {
                    let d = f64::from(reference.color[i][k] - frame.color[i][k]);
                    if d.is_nan() { f64::INFINITY } else { d * d }
                })
                .sum::<f64>()
                / 3.0
        })
        .collect();
    let mean = sq.iter().sum::<f64>() / n;
    let var = sq.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let cap = sq.iter().copied().fold(UNSEEN_SQUARED_ERROR, f64::max);
    let wilson = |k: usize| {
        let p = k as f64 / n;
        let root = (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
        let up = (p + z * z / (2.0 * n) + z * root) / (1.0 + z * z / n);
        100.0 * (p + (up - p).max(0.0) * f)
    };
    Errors {
        rmse: (mean + f * (z * (var / n).sqrt() + z * z * cap / n)).sqrt(),
        wrong_percent: wilson(e.wrong),
        hole_percent: wilson(e.holes),
        ..e.clone()
    }
}

/// The configurations a budget study measures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetSweep {
    /// Max steps (grid).
    pub max_steps: Vec<u32>,
    /// Relative hit epsilons (grid).
    pub hit_epsilon: Vec<f64>,
    /// Over-relaxation factors (grid).
    pub relaxation: Vec<f64>,
    /// Workgroup sizes tried on the scene's own settings (the first is the default).
    pub workgroups: Vec<[u32; 2]>,
    /// Tile sizes tried on the scene's own settings (the first is the default).
    pub tiles: Vec<[u32; 2]>,
    /// Also the scene's own settings with Lipschitz division switched, tetrahedron normals, no
    /// AO and half the AO samples, f64 and the all-features kernel.
    pub one_at_a_time: bool,
}

impl Default for BudgetSweep {
    /// Steps 64–1024 × epsilon 1e-3, 2e-4, 5e-5, 2e-5 × ω 1, 1.5; workgroups 8×8, 16×8, 8×4;
    /// tiles 256×256, 128×128, 512×512; the one-at-a-time variations (51 configurations for
    /// the seed).
    fn default() -> Self {
        BudgetSweep {
            max_steps: vec![64, 128, 256, 512, 1024],
            hit_epsilon: vec![1e-3, 2e-4, 5e-5, 2e-5],
            relaxation: vec![1.0, 1.5],
            workgroups: vec![[8, 8], [16, 8], [8, 4]],
            tiles: vec![[256, 256], [128, 128], [512, 512]],
            one_at_a_time: true,
        }
    }
}

/// One configuration of a study: marcher settings and dispatch shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The marcher's settings.
    pub config: Config,
    /// The workgroup size.
    pub workgroup: [u32; 2],
    /// The tile size.
    pub tile: [u32; 2],
}

impl BudgetSweep {
    /// The candidates around `baseline` (the scene's own settings at the user's precision and
    /// variant, first, on the first workgroup and tile); duplicates removed. The marcher's
    /// settings are varied on the first workgroup and tile, the dispatch shapes on the
    /// baseline (the picture does not depend on them: tests/relations.rs).
    pub fn candidates(&self, baseline: &Config, scene: &Scene) -> Vec<Candidate> {
        let wg = self.workgroups.first().copied().unwrap_or([8, 8]);
        let tile = self.tiles.first().copied().unwrap_or(DEFAULT_TILE);
        let mut out = vec![Candidate {
            config: baseline.clone(),
            workgroup: wg,
            tile,
        }];
        let mut push = |config: Config, workgroup, tile| {
            let c = Candidate {
                config,
                workgroup,
                tile,
            };
            if !out.contains(&c) {
                out.push(c);
            }
        };
        for &max_steps in &self.max_steps {
            for &hit_epsilon in &self.hit_epsilon {
                for &relaxation in &self.relaxation {
                    let c = Config {
                        max_steps,
                        hit_epsilon,
                        relaxation,
                        ..baseline.clone()
                    };
                    push(c, wg, tile);
                }
            }
        }
        for &w in self.workgroups.iter().skip(1) {
            push(baseline.clone(), w, tile);
        }
        for &t in self.tiles.iter().skip(1) {
            push(baseline.clone(), wg, t);
        }
        if self.one_at_a_time {
            let mut vary = |f: &dyn Fn(&mut Config)| {
                let mut c = baseline.clone();
                f(&mut c);
                push(c, wg, tile);
            };
            if scene.analyse().lipschitz() > 1.0 {
                vary(&|c| c.lipschitz = !c.lipschitz);
            }
            vary(&|c| c.normals = NormalMethod::Tetrahedron);
            vary(&|c| c.ao_samples = 0);
            vary(&|c| c.ao_samples /= 2);
            vary(&|c| c.precision = Precision::F64);
            vary(&|c| c.variant = Variant::AllFeatures);
        }
        out
    }
}

/// One measured candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPoint {
    /// What was rendered.
    pub candidate: Candidate,
    /// What differs from the scene's own settings.
    pub label: String,
    /// Median GPU time in milliseconds at the full size.
    pub gpu_ms: f64,
    /// The errors against the oracle over the sampled pixels (estimates of the whole image's;
    /// the split's boundary parts are not computed: a sample has no neighbourhoods).
    pub errors: Errors,
    /// Upper bounds of the whole image's errors ([`upper_bounds`]): what the choice compares.
    pub upper: Errors,
}

/// A budget study: every candidate measured at the study size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetStudy {
    /// [`STUDY_VERSION`].
    pub version: u32,
    /// The image size it rendered.
    pub size: [u32; 2],
    /// The pixels the oracle computed.
    pub samples: usize,
    /// The z of the upper bounds.
    pub z: f64,
    /// The wrong-pixel tolerance of the errors.
    pub tolerance: f32,
    /// Timed repeats per candidate.
    pub repeats: usize,
    /// The configurations it measured.
    pub sweep: BudgetSweep,
    /// Seconds the study took (oracle and renders).
    pub seconds: f64,
    /// The candidates; the first is the scene's own settings.
    pub points: Vec<StudyPoint>,
    /// Candidates the device could not run (f64 without shaderFloat64).
    pub skipped: Vec<String>,
}

/// What [`choose`] picked.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The fastest candidate within the budget.
    pub chosen: StudyPoint,
    /// The scene's own settings.
    pub baseline: StudyPoint,
    /// The upper bound of the chosen candidate's error in the metric: the prediction.
    pub predicted: f64,
    /// The chosen candidate's error over the sample (the estimate the bound is built on).
    pub estimate: f64,
    /// The baseline's time over the chosen one's.
    pub speedup: f64,
}

/// How to run or reuse a study.
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetOptions {
    /// The full image the render will have.
    pub width: u32,
    /// Its height.
    pub height: u32,
    /// Pixels the oracle computes ([`SAMPLES`] by default).
    pub samples: usize,
    /// Precision of the scene's own settings (the baseline).
    pub precision: Precision,
    /// Kernel variant of the baseline.
    pub variant: Variant,
    /// Timed renders per candidate.
    pub repeats: usize,
    /// Wrong-pixel tolerance.
    pub tolerance: f32,
    /// The configurations.
    pub sweep: BudgetSweep,
    /// The tuning cache file (`None`: the study is neither read nor kept).
    pub tuning_cache: Option<std::path::PathBuf>,
}

impl BudgetOptions {
    /// Options for a `width`×`height` render: the default samples and sweep, 3 repeats,
    /// tolerance 0.01, f32, specialised, the user's tuning cache.
    pub fn new(width: u32, height: u32) -> BudgetOptions {
        BudgetOptions {
            width,
            height,
            samples: SAMPLES,
            precision: Precision::F32,
            variant: Variant::Specialised,
            repeats: 3,
            tolerance: 0.01,
            sweep: BudgetSweep::default(),
            tuning_cache: crate::render::tuning::default_path().ok(),
        }
    }

    /// The baseline: the scene's own settings at the options' precision and variant.
    pub fn baseline(&self, scene: &Scene) -> Config {
        Config {
            precision: self.precision,
            variant: self.variant,
            ..Config::of_scene(scene)
        }
    }
}

/// The tile of a candidate on the scene's own dispatch: that of [`VulkanSettings::default`].
pub const DEFAULT_TILE: [u32; 2] = [256, 256];

/// The render settings of a candidate.
pub fn candidate_settings(c: &Candidate) -> VulkanSettings {
    let base = VulkanSettings {
        workgroup: c.workgroup,
        tile: c.tile,
        ..VulkanSettings::default()
    };
    c.config.vulkan_settings(&base)
}

/// Runs a study: the oracle at the sampled pixels, then every candidate rendered at the full
/// size once (compiled, compared at the sample) and `repeats` times timed, round-robin.
pub fn run_study(
    renderer: &VulkanRenderer,
    scene: &Scene,
    options: &BudgetOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BudgetStudy> {
    let start = Instant::now();
    let (w, h) = (options.width, options.height);
    if w == 0 || h == 0 || options.repeats == 0 || options.samples == 0 {
        return Err(invalid(
            "--max-error",
            "size, samples and repeats must be at least 1",
        ));
    }
    let baseline = options.baseline(scene);
    let mut candidates = options.sweep.candidates(&baseline, scene);
    let mut skipped = Vec::new();
    if !renderer.context().info().shader_float64 {
        candidates.retain(|c| c.config.precision != Precision::F64);
        skipped.push("f64 (the device lacks shaderFloat64)".to_string());
    }
    let pixels = sample_pixels(w, h, options.samples);
    let reference = oracle_pixels(scene, w, h, &pixels, &|_| {})?;
    let none = vec![false; pixels.len()];
    let scenes = configured_scenes(scene, &candidates, &baseline)?;
    let n = candidates.len();
    let total = n * (1 + options.repeats);
    let render = |i: usize| -> Result<(Frame, f64)> {
        time_render(renderer, &scenes[i], &candidates[i], &baseline, w, h)
    };
    let mut points = Vec::with_capacity(n);
    for (i, c) in candidates.iter().enumerate() {
        progress(i, total);
        let frame = gather(&render(i)?.0, &pixels);
        let errors = errors(&reference, &frame, &none, options.tolerance)?;
        points.push(StudyPoint {
            candidate: c.clone(),
            label: label_of(c, &baseline),
            gpu_ms: 0.0,
            upper: upper_bounds(
                &reference,
                &frame,
                &errors,
                w as usize * h as usize,
                BOUND_Z,
            ),
            errors,
        });
    }
    let mut runs = vec![Vec::with_capacity(options.repeats); n];
    for round in 0..options.repeats {
        for (i, r) in runs.iter_mut().enumerate() {
            progress(n * (1 + round) + i, total);
            r.push(render(i)?.1);
        }
    }
    for (p, r) in points.iter_mut().zip(&runs) {
        p.gpu_ms = median(r);
    }
    Ok(BudgetStudy {
        version: STUDY_VERSION,
        size: [w, h],
        samples: pixels.len(),
        z: BOUND_Z,
        tolerance: options.tolerance,
        repeats: options.repeats,
        sweep: options.sweep.clone(),
        seconds: start.elapsed().as_secs_f64(),
        points,
        skipped,
    })
}

fn configured_scenes(scene: &Scene, c: &[Candidate], baseline: &Config) -> Result<Vec<Scene>> {
    c.iter()
        .map(|c| {
            let s = c.config.apply(scene);
            s.validate()
                .map_err(|source| TradeoffError::InvalidConfig {
                    label: c.config.label(baseline),
                    source: Box::new(source),
                })?;
            Ok(s)
        })
        .collect()
}

/// A candidate's label: its configuration's, and the workgroup and tile where they are not
/// the defaults.
fn label_of(c: &Candidate, baseline: &Config) -> String {
    let mut parts = Vec::new();
    let label = c.config.label(baseline);
    if label != "baseline" {
        parts.push(label);
    }
    if c.workgroup != [8, 8] {
        parts.push(format!("workgroup {}x{}", c.workgroup[0], c.workgroup[1]));
    }
    if c.tile != DEFAULT_TILE {
        parts.push(format!("tile {}x{}", c.tile[0], c.tile[1]));
    }
    if parts.is_empty() {
        "baseline".to_string()
    } else {
        parts.join(", ")
    }
}

fn time_render(
    renderer: &VulkanRenderer,
    scene: &Scene,
    c: &Candidate,
    baseline: &Config,
    w: u32,
    h: u32,
) -> Result<(Frame, f64)> {
    let r = renderer
        .render(scene, w, h, &candidate_settings(c), &mut |_, _| {})
        .map_err(|source| TradeoffError::Render {
            label: label_of(c, baseline),
            source: Box::new(source),
        })?;
    let ns = r
        .timing
        .as_ref()
        .and_then(|t| t.gpu_sum_ns)
        .ok_or_else(|| TradeoffError::NoTimestamps {
            device: renderer.context().info().name.clone(),
        })?;
    Ok((r.frame, ns * 1e-6))
}

/// The fastest candidate of a study whose error in `metric` is at most `max_error`; when none
/// is, [`TradeoffError::Unreachable`] with the smallest error of the study. Max-abs is only
/// chosen from a study of every pixel ([`TradeoffError::SampledMaximum`] otherwise): a sample
/// bounds no maximum.
pub fn choose(study: &BudgetStudy, metric: Metric, max_error: f64) -> Result<Choice> {
    let total = study.size[0] as usize * study.size[1] as usize;
    if metric == Metric::MaxAbs && study.samples < total {
        return Err(TradeoffError::SampledMaximum {
            samples: study.samples,
            total,
        });
    }
    let baseline = study
        .points
        .first()
        .cloned()
        .ok_or_else(|| invalid("study", "the study has no configurations"))?;
    let chosen = study
        .points
        .iter()
        .filter(|p| metric.of(&p.upper) <= max_error)
        .min_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    match chosen {
        Some(p) => Ok(Choice {
            predicted: metric.of(&p.upper),
            estimate: metric.of(&p.errors),
            speedup: baseline.gpu_ms / p.gpu_ms.max(1e-9),
            chosen: p.clone(),
            baseline,
        }),
        None => {
            let best = study
                .points
                .iter()
                .min_by(|a, b| metric.of(&a.upper).total_cmp(&metric.of(&b.upper)))
                .expect("a study with a baseline has a point");
            Err(TradeoffError::Unreachable {
                metric: metric.name().into(),
                max_error,
                best: metric.of(&best.upper),
                best_label: best.label.clone(),
            })
        }
    }
}

/// Where a study came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudySource {
    /// Measured now (and kept in the tuning cache when there is one).
    Measured,
    /// Read from the tuning cache.
    Cached,
}

/// The study of a scene for a render: from the tuning cache when it holds one for exactly this
/// device, driver, scene, size class, precision, variant and sample count (of this
/// [`STUDY_VERSION`]), else measured ([`run_study`]) and kept there.
pub fn study(
    renderer: &VulkanRenderer,
    scene: &Scene,
    options: &BudgetOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(BudgetStudy, StudySource)> {
    let info = renderer.context().info();
    let key = TuningKey::new(
        info,
        scene,
        options.width,
        options.height,
        options.precision,
        options.variant,
    );
    let path = options.tuning_cache.as_deref();
    if let Some(cached) = path.and_then(|p| cached_study(p, &key, options)) {
        return Ok((cached, StudySource::Cached));
    }
    let s = run_study(renderer, scene, options, progress)?;
    if let Some(p) = path {
        keep_study(p, key, &s, options)?;
    }
    Ok((s, StudySource::Measured))
}

fn cached_study(path: &Path, key: &TuningKey, options: &BudgetOptions) -> Option<BudgetStudy> {
    let cache = TuningCache::load(path).ok()?;
    let entry = cache.lookup_study(key, options.samples as u64)?;
    let s: BudgetStudy = serde_json::from_value(entry.study.clone()).ok()?;
    (s.version == STUDY_VERSION
        && s.tolerance == options.tolerance
        && s.sweep == options.sweep
        && !s.points.is_empty())
    .then_some(s)
}

fn keep_study(path: &Path, key: TuningKey, s: &BudgetStudy, options: &BudgetOptions) -> Result<()> {
    let cache_err = |message: String| TradeoffError::Cache {
        path: path.to_path_buf(),
        message,
    };
    let entry = StudyEntry {
        key,
        samples: options.samples as u64,
        study: serde_json::to_value(s).map_err(|e| cache_err(e.to_string()))?,
        saved_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
    };
    // Under the cache's file lock, so that a concurrent `profile --save` loses nothing.
    TuningCache::update(path, |cache| cache.insert_study(entry))
        .map_err(|e| cache_err(e.to_string()))
}
