//! The one interface over the backends: [`RenderBackend`], implemented by the CPU reference
//! ([`CpuReference`]) and by a Vulkan device ([`VulkanRenderer`]), so that a caller, a report or
//! a test suite renders through either without knowing which (the way fidget stamps one
//! evaluator suite out per backend: `tests/backends.rs`).

use super::{Backend, Rendered, Result, VulkanRenderer, VulkanSettings, render_cpu_with};
use crate::scene::Scene;

/// Something that renders scenes into frames: the CPU reference or a Vulkan device.
///
/// Both take the same [`VulkanSettings`]: its precision and kernel variant mean the same on
/// both (on the CPU the variant picks how primary rays are traced,
/// [`crate::codegen::Variant::algorithm`]); the dispatch fields (workgroup, tile, batches,
/// builtins) are the Vulkan device's alone and change nothing on the CPU.
///
/// ```
/// use sdfmarch::render::{CpuReference, RenderBackend, VulkanSettings};
/// use sdfmarch::scene::Scene;
///
/// fn hits(backend: &dyn RenderBackend) -> usize {
///     let r = backend.render_scene(&Scene::seed(), 32, 24, &VulkanSettings::default()).unwrap();
///     (0..r.frame.len()).filter(|&i| r.frame.is_hit(i)).count()
/// }
/// assert!(hits(&CpuReference) > 0);
/// ```
pub trait RenderBackend: Sync {
    /// Which kind of backend this is.
    fn backend(&self) -> Backend;

    /// What renders, for messages and reports: the Vulkan device's name and driver, or
    /// `CPU reference`.
    fn device_name(&self) -> String;

    /// Renders a scene at `width`×`height` with `settings` (no progress reported).
    fn render_scene(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
    ) -> Result<Rendered>;
}

/// The CPU reference as a [`RenderBackend`] (rayon over rows; [`render_cpu_with`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CpuReference;

impl RenderBackend for CpuReference {
    fn backend(&self) -> Backend {
        Backend::Cpu
    }

    fn device_name(&self) -> String {
        "CPU reference".to_string()
    }

    fn render_scene(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
    ) -> Result<Rendered> {
        super::check_frame_fits(width, height, None)?;
        let (p, v) = (settings.precision, settings.variant);
        render_cpu_with(scene, width, height, p, v, &|_| {})
    }
}

impl RenderBackend for VulkanRenderer {
    fn backend(&self) -> Backend {
        Backend::Vulkan
    }

    fn device_name(&self) -> String {
        let info = self.context().info();
        format!("{} ({})", info.name, info.driver_name)
    }

    fn render_scene(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
    ) -> Result<Rendered> {
        self.render(scene, width, height, settings, &mut |_, _| {})
    }
}
