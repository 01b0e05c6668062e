//! Renders with the stability report's per-pixel diagnostics (overshooting steps, normal
//! fallbacks): on the CPU ([`cpu_diagnostics`]) and with a scene's diagnostic kernel on a Vulkan
//! device ([`VulkanRenderer::render_diagnostics`], decoded by [`decode_gpu_diagnostics`]). The
//! frames are those of the plain renders: the diagnostics only observe.

use super::{Result, VulkanRenderer};
use crate::codegen::{self, Variant};
use crate::frame::{Frame, Outcome};
use crate::precision::Precision;
use crate::scene::Scene;

pub use crate::cpu::diagnostic::Diagnostics;

/// How a diagnostic kernel takes sine and cosine (the stability report's trig study); the
/// default is what the shipped kernels do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrigOptions {
    /// sin/cos replaced by a model of the least accurate conformant device
    /// ([`codegen::Kernel::with_spec_minimum_trig`]; f32 kernels only).
    pub spec_minimum: bool,
    /// Angles range-reduced before sin/cos (off: [`codegen::Kernel::without_trig_reduction`]).
    pub reduced: bool,
}

impl Default for TrigOptions {
    fn default() -> Self {
        TrigOptions {
            spec_minimum: false,
            reduced: true,
        }
    }
}

/// A CPU render with its diagnostics ([`crate::cpu::diagnostic::render_with_diagnostics`]).
pub fn cpu_diagnostics(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
) -> (Frame, Diagnostics) {
    crate::cpu::diagnostic::render_with_diagnostics(scene, width, height, precision)
}

/// Reads the diagnostics that [`codegen::Kernel::with_diagnostics`] kernels write to the alpha
/// channel (`2 · overshoots + normal_fallback`) and restores the alpha the plain kernel writes.
pub fn decode_gpu_diagnostics(frame: &mut Frame) -> Diagnostics {
    let mut diag = Diagnostics::new(frame.len());
    for i in 0..frame.len() {
        let code = frame.color[i][3];
        let code = if code.is_finite() && code >= 0.0 {
            code as u32
        } else {
            0
        };
        diag.overshoots[i] = code / 2;
        diag.normal_fallback[i] = code % 2 == 1;
        frame.color[i][3] = if frame.outcome[i] == Outcome::Hit {
            1.0
        } else {
            0.0
        };
    }
    diag
}

impl VulkanRenderer {
    /// Renders a scene with its diagnostic kernel ([`codegen::Kernel::with_diagnostics`], the
    /// specialised variant, sin/cos as `trig` says) on the renderer's device and returns the
    /// frame (alpha restored) and the diagnostics. Compiled each time, outside the caches.
    pub fn render_diagnostics(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        precision: Precision,
        workgroup: [u32; 2],
        trig: TrigOptions,
    ) -> Result<(Frame, Diagnostics)> {
        let ctx = self.context();
        self.require_precision(precision)?;
        let analysis = scene.analyse();
        let mut kernel =
            codegen::generate(scene, &analysis, precision, Variant::Specialised).with_diagnostics();
        if trig.spec_minimum {
            kernel = kernel.with_spec_minimum_trig();
        }
        if !trig.reduced {
            kernel = kernel.without_trig_reduction();
        }
        let words = codegen::compile(&kernel)?;
        let k = ctx.pipeline(&words, workgroup)?;
        let config = super::DispatchConfig {
            flags: codegen::runtime_flags(&analysis, scene),
            ..super::DispatchConfig::default()
        };
        let out = ctx.render(&k, width, height, &config, &mut |_, _| {})?;
        drop(k);
        let mut frame = out.to_frame();
        let diag = decode_gpu_diagnostics(&mut frame);
        Ok((frame, diag))
    }
}
