//! Rendering the sides: here (CPU, Vulkan, saved frames) or in a child process, and the whole
//! comparison.

use std::time::Instant;

use crate::frame::Frame;
use crate::precision::Precision;
use crate::render::{DeviceSelector, GpuOptions, Severity, VulkanRenderer, render_cpu, teardown};
use crate::report::common::schema::Device;
use crate::scene::Scene;

use super::*;

/// A side's frame with what it rendered on.
#[derive(Debug, Clone)]
pub struct SideRender {
    /// The frame.
    pub frame: Frame,
    /// The side's description.
    pub info: SideInfo,
    /// The oracle, when the side is the oracle (to judge the other sides by).
    pub oracle: Option<std::sync::Arc<OracleRender>>,
}

impl SideRender {
    /// A side whose frame comes from elsewhere (a file, a test), with backend `frame`.
    pub fn from_frame(index: usize, label: &str, frame: Frame) -> SideRender {
        SideRender {
            info: SideInfo {
                index,
                label: label.to_string(),
                spec: "frame".into(),
                backend: "frame".into(),
                precision: Precision::F32,
                device: Device {
                    name: "given frame".into(),
                    ..Device::default()
                },
                child_pid: None,
                env: Vec::new(),
                wall_s: 0.0,
                compile_s: 0.0,
                gpu_s: None,
                validation: None,
                teardown_clean: None,
                frame: None,
                builtins: Vec::new(),
            },
            frame,
            oracle: None,
        }
    }
}

/// Renders a side in this process (its `env:`/`icd:` parts, if any, are ignored: the caller is
/// the child that has them).
pub(super) fn render_here(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let (w, h) = (settings.width, settings.height);
    let blank = SideRender::from_frame(index, &side.label, Frame::new(0, 0)).info;
    match &side.target {
        Target::File { path } => {
            frames::read_side(path, side, ("the compared scene", scene), settings)
        }
        Target::Oracle => oracle::render_oracle(side, scene, settings),
        Target::Cpu { precision } => {
            let precision = precision.unwrap_or(settings.precision);
            let r = render_cpu(scene, w, h, precision, &|_| {}).map_err(|e| e.to_string())?;
            let threads = rayon::current_num_threads();
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "cpu".into(),
                    precision,
                    device: Device::cpu_reference(format!(
                        "{} ({threads} rayon thread{})",
                        crate::report::common::machine::cpu_model()
                            .unwrap_or_else(|| "host CPU".into()),
                        if threads == 1 { "" } else { "s" }
                    )),
                    wall_s: r.wall.as_secs_f64(),
                    ..blank
                },
                oracle: None,
            })
        }
        Target::Vulkan { device } => {
            let selector = device
                .as_deref()
                .map(str::parse::<DeviceSelector>)
                .transpose()?;
            let renderer = VulkanRenderer::new(&GpuOptions {
                device: selector,
                validation: settings.validation,
                ..GpuOptions::default()
            })
            .map_err(|e| format!("opening the Vulkan device: {e}"))?;
            let dev = renderer.context().info().clone();
            let result = renderer.render(scene, w, h, &settings.vulkan(), &mut |_, _| {});
            let report = teardown(renderer.into_context());
            let r = result.map_err(|e| format!("rendering on {}: {e}", dev.name))?;
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "vulkan".into(),
                    precision: settings.precision,
                    device: Device::from(&dev),
                    wall_s: r.wall.as_secs_f64(),
                    compile_s: (r.compile + r.pipeline).as_secs_f64(),
                    gpu_s: r
                        .timing
                        .as_ref()
                        .and_then(|t| t.gpu_sum_ns)
                        .map(|ns| ns * 1e-9),
                    validation: settings.validation.then(|| ValidationSummary {
                        messages: report.messages,
                        problems: report
                            .problems
                            .iter()
                            .filter(|m| m.severity >= Severity::Warning)
                            .map(|m| m.to_string())
                            .collect(),
                    }),
                    teardown_clean: Some(report.leaked.is_empty()),
                    ..blank
                },
                oracle: None,
            })
        }
    }
}

/// Renders one side (`index` is its 1-based position), in this process or in a child; errors
/// name the side.
pub fn render_side(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> Result<SideRender> {
    let start = Instant::now();
    let result = if side.in_child() {
        render_in_child(index, side, scene, settings)
    } else {
        render_here(index, side, scene, settings)
    };
    let mut r = result.map_err(|message| CompareError::Side {
        index,
        label: side.label.clone(),
        spec: side.spec.clone(),
        message,
    })?;
    r.info.index = index;
    r.info.label = side.label.clone();
    if side.in_child() {
        // The child's own time excludes process start and loading; report what the user waited.
        r.info.wall_s = start.elapsed().as_secs_f64();
    }
    Ok(r)
}

/// Probes the builtins `--explain` swaps on a Vulkan side's device (in a child for `icd:` and
/// `env:` sides); errors name the side.
pub fn probe_side(
    index: usize,
    side: &Side,
    settings: &CompareSettings,
) -> Result<Vec<BuiltinPrecision>> {
    let named = |message: String| CompareError::Side {
        index,
        label: side.label.clone(),
        spec: side.spec.clone(),
        message,
    };
    if side.in_child() {
        probe_in_child(index, side, &Scene::seed(), settings).map_err(named)
    } else {
        probe_here(side, settings).map_err(|e| named(e.to_string()))
    }
}

/// Renders every side (in order; `progress` hears of each before it starts) and builds the
/// report of the chosen pairs. The first error names its side.
#[allow(clippy::too_many_arguments)]
pub fn compare(
    scene_name: &str,
    scene: &Scene,
    sides: &[Side],
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    pairs: &PairChoice,
    progress: &mut dyn FnMut(usize, &Side),
) -> Result<(CompareReport, Vec<SideRender>)> {
    if sides.len() < 2 {
        return Err(CompareError::TooFewSides(sides.len()));
    }
    // Bad pairs and thresholds fail before any render.
    thresholds.check_pairs(&pairs.pairs(sides.len())?)?;
    let mut renders = Vec::with_capacity(sides.len());
    for (i, side) in sides.iter().enumerate() {
        progress(i + 1, side);
        let r = match &side.target {
            // A saved frame's refusal names the scene it should have been of.
            Target::File { path } => frames::read_side(path, side, (scene_name, scene), settings)
                .map(|mut r| {
                    r.info.index = i + 1;
                    r
                })
                .map_err(|message| CompareError::Side {
                    index: i + 1,
                    label: side.label.clone(),
                    spec: side.spec.clone(),
                    message,
                })?,
            _ => render_side(i + 1, side, scene, settings)?,
        };
        renders.push(r);
    }
    let report = build_report(
        scene_name, scene, settings, tolerance, thresholds, pairs, &renders,
    )?;
    Ok((report, renders))
}

pub(super) fn side_of(renders: &[SideRender], index: usize) -> &SideRender {
    renders
        .iter()
        .find(|r| r.info.index == index)
        .expect("every pair's sides are among the renders")
}
