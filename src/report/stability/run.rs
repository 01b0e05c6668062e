//! Running the suite: each case on the CPU (f64 reference, f32) and the GPU (f32, f64), with
//! and without Lipschitz handling, measured against the reference; the trig study.

use std::time::Instant;

use crate::frame::Frame;
use crate::frame::diff;
use crate::oracle::check::{self, IssueKind, Tolerance};
use crate::oracle::{Oracle, OracleImage};
use crate::precision::Precision;
use crate::render::diagnostics::{Diagnostics, TrigOptions, cpu_diagnostics};
use crate::render::{Backend, VulkanRenderer};
use crate::scene::numerics;
use crate::scene::{Analysis, Scene};

use super::*;

/// Runs the trig study on a case (normally [`TRIG_CASE`]).
pub fn trig_study(case: &Case, options: &Options, renderer: &VulkanRenderer) -> Result<TrigStudy> {
    let (w, h) = (options.width, options.height);
    let scene = &case.scene;
    let (cpu, _) = cpu_diagnostics(scene, w, h, Precision::F32);
    let bounds = AgreementBounds::of(Precision::F32);
    let mut rows = Vec::new();
    for spec_min in [false, true] {
        for reduced in [true, false] {
            let (frame, _) = render_gpu_with_diagnostics(
                renderer,
                scene,
                w,
                h,
                Precision::F32,
                options.workgroup,
                TrigOptions {
                    spec_minimum: spec_min,
                    reduced,
                },
            )
            .map_err(|e| match e {
                StabilityError::Render { source, .. } => StabilityError::Render {
                    case: case.id(),
                    source,
                },
                other => other,
            })?;
            let bounds = if spec_min {
                AgreementBounds {
                    interior: SPEC_MIN_INTERIOR,
                    ..bounds
                }
            } else {
                bounds
            };
            let d = diff::diff(&cpu, &frame, bounds.interior)?;
            rows.push(TrigRow {
                trig: if spec_min { "spec-minimum" } else { "driver" }.to_string(),
                reduced,
                max_abs_interior: d.max_abs_interior,
                rmse: d.rmse,
                flips: d.flips,
                non_finite: frame.non_finite_count(),
                within_bounds: bounds.accept(&d) && frame.non_finite_count() == 0,
            });
        }
    }
    let analysis = scene.analyse();
    Ok(TrigStudy {
        case: case.id(),
        max_angle: numerics::max_trig_angle(scene, &analysis),
        rows,
    })
}

/// Renders a scene with its diagnostic kernel on the renderer's device
/// ([`VulkanRenderer::render_diagnostics`]) and returns the frame (alpha restored) and the
/// diagnostics; errors name the case `scene` (callers put theirs).
pub fn render_gpu_with_diagnostics(
    renderer: &VulkanRenderer,
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    workgroup: [u32; 2],
    trig: TrigOptions,
) -> Result<(Frame, Diagnostics)> {
    let ctx = renderer.context();
    let case = "scene".to_string();
    if precision == Precision::F64 && !ctx.info().shader_float64 {
        return Err(StabilityError::NoFloat64 {
            device: ctx.info().name.clone(),
            case,
        });
    }
    renderer
        .render_diagnostics(scene, width, height, precision, workgroup, trig)
        .map_err(|source| StabilityError::Render {
            case,
            source: Box::new(source),
        })
}

/// True when every in-image neighbour of pixel i (8-neighbourhood) is a hit in `f`.
pub(super) fn inside_coverage(f: &Frame, i: usize) -> bool {
    let (w, h) = (i64::from(f.width), i64::from(f.height));
    let (x, y) = ((i as i64) % w, (i as i64) / w);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            if !f.is_hit((ny * w + nx) as usize) {
                return false;
            }
        }
    }
    true
}

/// Measures one render against the reference.
#[allow(clippy::too_many_arguments)]
pub fn run_stats(
    label: &str,
    backend: Backend,
    precision: Precision,
    lipschitz: bool,
    frame: &Frame,
    diag: &Diagnostics,
    reference: &Frame,
    wall_ms: f64,
) -> Result<RunStats> {
    let d = diff::diff(reference, frame, 0.0)?;
    let (mut holes, mut edge_misses, mut ghosts) = (0, 0, 0);
    let mut max_rel_depth = 0.0f64;
    for i in 0..frame.len() {
        match (reference.is_hit(i), frame.is_hit(i)) {
            (true, false) => {
                if inside_coverage(reference, i) {
                    holes += 1;
                } else {
                    edge_misses += 1;
                }
            }
            (false, true) => ghosts += 1,
            (true, true) if reference.material[i] == frame.material[i] => {
                let (a, b) = (f64::from(reference.depth[i]), f64::from(frame.depth[i]));
                let rel = (a - b).abs() / a.abs().max(f64::MIN_POSITIVE);
                max_rel_depth = max_rel_depth.max(if rel.is_nan() { f64::INFINITY } else { rel });
            }
            _ => {}
        }
    }
    let [hits, _, out_of_steps, _] = frame.outcome_counts();
    Ok(RunStats {
        label: label.to_string(),
        backend,
        precision,
        lipschitz,
        non_finite: frame.non_finite_count(),
        holes,
        edge_misses,
        ghosts,
        out_of_steps,
        overshoot_rays: diag.overshooting_pixels(),
        overshoot_steps: diag.overshoot_steps(),
        normal_fallbacks: diag.fallback_pixels(),
        hits,
        mean_steps: frame.mean_steps(),
        max_steps: frame.steps.iter().copied().max().unwrap_or(0),
        max_abs_vs_ref: d.max_abs_interior,
        rmse_vs_ref: d.rmse,
        max_rel_depth_vs_ref: max_rel_depth,
        wall_ms,
        oracle: None,
    })
}

pub(super) fn agreement(
    precision: Precision,
    lipschitz: bool,
    cpu: &(Frame, Diagnostics),
    gpu: &(Frame, Diagnostics),
) -> Result<Agreement> {
    let mut bounds = AgreementBounds::of(precision);
    if !lipschitz && precision == Precision::F32 {
        bounds.interior = super::model::LIPSCHITZ_OFF_INTERIOR_F32;
    }
    let d = diff::diff(&cpu.0, &gpu.0, bounds.interior)?;
    Ok(Agreement {
        precision,
        lipschitz,
        max_abs_interior: d.max_abs_interior,
        flips: d.flips,
        flips_off_edge: d.flips_off_edge,
        identical: d.identical,
        pixels: d.pixels(),
        overshoot_rays_diff: gpu.1.overshooting_pixels() as i64
            - cpu.1.overshooting_pixels() as i64,
        within_bounds: bounds.accept(&d) && gpu.0.non_finite_count() == 0,
    })
}

/// Runs one case: the CPU f64 reference, CPU f32, and with a renderer GPU f32 and f64; with
/// [`Options::lipschitz_off`] and a Lipschitz bound above 1, CPU (and GPU) f32 with Lipschitz
/// handling off.
pub fn run_case(
    case: &Case,
    options: &Options,
    renderer: Option<&VulkanRenderer>,
) -> Result<CaseReport> {
    run_case_judged(case, options, renderer, &case.scene)
}

/// [`run_case`] with the oracle judging against `truth` instead of the case's scene: **fault
/// injection** for the tests of the ghost check. A case whose renders draw what `truth` lacks
/// stands for a defect of the shared plan (e.g. the precision guard that once inflated the f32
/// hit epsilon under a scale-down and drew objects 2.4 % too large), which the converged
/// reference, marched by the same plan, cannot see.
#[cfg(feature = "testing")]
pub fn run_case_with_truth(
    case: &Case,
    options: &Options,
    renderer: Option<&VulkanRenderer>,
    truth: &Scene,
) -> Result<CaseReport> {
    run_case_judged(case, options, renderer, truth)
}

fn run_case_judged(
    case: &Case,
    options: &Options,
    renderer: Option<&VulkanRenderer>,
    truth: &Scene,
) -> Result<CaseReport> {
    let (w, h) = (options.width, options.height);
    let scene = &case.scene;
    let judge = judge_of(options, truth)?;
    let analysis = scene.analyse();
    let timed_cpu = |s: &Scene, p| {
        let start = Instant::now();
        let r = cpu_diagnostics(s, w, h, p);
        (r, start.elapsed().as_secs_f64() * 1e3)
    };
    let with_case = |e: StabilityError| match e {
        StabilityError::Render { source, .. } => StabilityError::Render {
            case: case.id(),
            source,
        },
        StabilityError::NoFloat64 { device, .. } => StabilityError::NoFloat64 {
            device,
            case: case.id(),
        },
        other => other,
    };
    let timed_gpu = |r: &VulkanRenderer, s: &Scene, p| -> Result<_> {
        let start = Instant::now();
        let out =
            render_gpu_with_diagnostics(r, s, w, h, p, options.workgroup, TrigOptions::default())
                .map_err(with_case)?;
        Ok((out, start.elapsed().as_secs_f64() * 1e3))
    };

    let (reference, ref_ms) = timed_cpu(scene, Precision::F64);
    let mut runs = Vec::new();
    let mut agreements = Vec::new();
    let push = |label: &str, backend, p, lipschitz, r: &(Frame, Diagnostics), ms| {
        let mut stats = run_stats(label, backend, p, lipschitz, &r.0, &r.1, &reference.0, ms)?;
        stats.oracle = judge.as_ref().map(|j| j.counts(scene, lipschitz, p, &r.0));
        Ok::<_, StabilityError>(stats)
    };
    runs.push(push(
        label::REFERENCE,
        Backend::Cpu,
        Precision::F64,
        scene.settings.lipschitz,
        &reference,
        ref_ms,
    )?);
    let (cpu32, ms) = timed_cpu(scene, Precision::F32);
    runs.push(push(
        label::CPU_F32,
        Backend::Cpu,
        Precision::F32,
        scene.settings.lipschitz,
        &cpu32,
        ms,
    )?);
    if let Some(r) = renderer {
        let (gpu32, ms) = timed_gpu(r, scene, Precision::F32)?;
        runs.push(push(
            label::GPU_F32,
            Backend::Vulkan,
            Precision::F32,
            scene.settings.lipschitz,
            &gpu32,
            ms,
        )?);
        agreements.push(agreement(
            Precision::F32,
            scene.settings.lipschitz,
            &cpu32,
            &gpu32,
        )?);
        let (gpu64, ms) = timed_gpu(r, scene, Precision::F64)?;
        runs.push(push(
            label::GPU_F64,
            Backend::Vulkan,
            Precision::F64,
            scene.settings.lipschitz,
            &gpu64,
            ms,
        )?);
        agreements.push(agreement(
            Precision::F64,
            scene.settings.lipschitz,
            &reference,
            &gpu64,
        )?);
    }
    if options.lipschitz_off && scene.settings.lipschitz && analysis.lipschitz() > 1.0 {
        let mut off = scene.clone();
        off.settings.lipschitz = false;
        let (cpu_off, ms) = timed_cpu(&off, Precision::F32);
        runs.push(push(
            label::CPU_F32_LOFF,
            Backend::Cpu,
            Precision::F32,
            false,
            &cpu_off,
            ms,
        )?);
        if let Some(r) = renderer {
            let (gpu_off, ms) = timed_gpu(r, &off, Precision::F32)?;
            runs.push(push(
                label::GPU_F32_LOFF,
                Backend::Vulkan,
                Precision::F32,
                false,
                &gpu_off,
                ms,
            )?);
            agreements.push(agreement(Precision::F32, false, &cpu_off, &gpu_off)?);
        }
    }
    Ok(case_report(case, &analysis, runs, agreements))
}

/// The oracle's judge of a case's renders, when the options ask for it.
fn judge_of(options: &Options, truth: &Scene) -> Result<Option<OracleJudge>> {
    let (w, h) = (options.width, options.height);
    options
        .oracle
        .then(|| OracleJudge::new(truth, w, h))
        .transpose()
}

/// The oracle's image of a case, to judge its renders.
struct OracleJudge {
    oracle: Oracle,
    image: OracleImage,
}

impl OracleJudge {
    fn new(scene: &Scene, w: u32, h: u32) -> Result<OracleJudge> {
        let oracle = Oracle::new(scene).map_err(|e| StabilityError::Suite {
            path: "oracle".into(),
            message: e.to_string(),
        })?;
        let image = oracle.render(w, h, false);
        Ok(OracleJudge { oracle, image })
    }

    /// The counts of a render of `scene` (Lipschitz division as given, precision p).
    fn counts(&self, scene: &Scene, lipschitz: bool, p: Precision, frame: &Frame) -> OracleCounts {
        let tol = Tolerance::with_lipschitz(
            scene,
            lipschitz,
            match p {
                Precision::F32 => f64::from(f32::EPSILON),
                Precision::F64 => f64::EPSILON,
            },
        );
        let materials = scene.analyse().materials.materials;
        let r = check::against(&self.oracle, &self.image, frame, &materials, &tol);
        let mut c = OracleCounts {
            near_misses: r.near_miss,
            ..OracleCounts::default()
        };
        let truth = self.image.to_frame();
        for f in &r.failures {
            match f.kind {
                IssueKind::Phantom => c.ghosts += 1,
                IssueKind::Overshoot => c.overshoots += 1,
                IssueKind::Missed if inside_coverage(&truth, truth.index(f.x, f.y)) => c.holes += 1,
                IssueKind::Missed => c.silhouette += 1,
                IssueKind::Material => c.material += 1,
                _ => {}
            }
        }
        c
    }
}

/// The report of a case from its runs and agreements, with what the analysis says of it.
fn case_report(
    case: &Case,
    analysis: &Analysis,
    runs: Vec<RunStats>,
    agreement: Vec<Agreement>,
) -> CaseReport {
    let scene = &case.scene;
    CaseReport {
        group: case.group.clone(),
        name: case.name.clone(),
        lipschitz: analysis.lipschitz(),
        coordinate_scale: numerics::coordinate_scale(scene, analysis),
        epsilons_f32: numerics::effective_epsilons(scene, analysis, Precision::F32),
        epsilons_f64: numerics::effective_epsilons(scene, analysis, Precision::F64),
        warnings: numerics::warnings(scene, analysis),
        runs,
        agreement,
    }
}

/// Runs every case; `progress(i, n, case)` is called before case i of n.
pub fn run_suite(
    cases: &[Case],
    options: &Options,
    renderer: Option<&VulkanRenderer>,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<StabilityReport> {
    let mut out = Vec::new();
    let mut trig = None;
    for (i, c) in cases.iter().enumerate() {
        progress(i, cases.len(), &c.id());
        out.push(run_case(c, options, renderer)?);
        if let (Some(r), true) = (renderer, c.name == TRIG_CASE) {
            trig = Some(trig_study(c, options, r)?);
        }
    }
    Ok(StabilityReport {
        device: renderer.map(|r| r.context().info().clone()),
        width: options.width,
        height: options.height,
        cases: out,
        trig,
    })
}
