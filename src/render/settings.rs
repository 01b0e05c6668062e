//! The one backend type, the one kernel variant and the settings of a Vulkan render.

use serde::Serialize;

use super::{DispatchConfig, SoftBuiltins, Variant};
use crate::abi::RecordLayout;
use crate::precision::Precision;

/// Where a render runs: the one backend type of the crate (command line `--backend`, reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A Vulkan device (compute shader generated for the scene).
    Vulkan,
    /// The CPU reference (rayon).
    Cpu,
}

impl Backend {
    /// The name of the backend on the command line and in reports: `vulkan` or `cpu`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Vulkan => "vulkan",
            Backend::Cpu => "cpu",
        }
    }
}

/// How to dispatch a Vulkan render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VulkanSettings {
    /// Precision of the kernel.
    pub precision: Precision,
    /// Specialised or all-features kernel.
    pub variant: Variant,
    /// Workgroup size (x, y).
    pub workgroup: [u32; 2],
    /// Tile size (clamped to the image).
    pub tile: [u32; 2],
    /// Tiles per command buffer.
    pub tiles_per_batch: u32,
    /// Command buffers in flight.
    pub in_flight: u32,
    /// Builtins the f32 kernel computes with its own software functions instead of the
    /// driver's ([`SoftBuiltins`]; none by default).
    pub soft_builtins: SoftBuiltins,
    /// The record the kernel writes per pixel: [`RecordLayout::Full`] (every channel of the
    /// frame; the default), or [`RecordLayout::Colour`] for a render whose outputs need only
    /// colour, steps and outcome (a PNG and its statistics): a third of the bytes, and frames
    /// without surface channels ([`crate::frame::Frame::colour_only`]).
    pub record: RecordLayout,
}

impl Default for VulkanSettings {
    /// f32, specialised, workgroup 8×8, the driver's builtins, the full record and the
    /// dispatch defaults of [`DispatchConfig`].
    fn default() -> Self {
        let dispatch = DispatchConfig::default();
        VulkanSettings {
            precision: Precision::F32,
            variant: Variant::Specialised,
            workgroup: [8, 8],
            tile: dispatch.tile,
            tiles_per_batch: dispatch.tiles_per_batch,
            in_flight: dispatch.in_flight,
            soft_builtins: SoftBuiltins::NONE,
            record: RecordLayout::Full,
        }
    }
}

impl VulkanSettings {
    /// How the tiles of a render with these settings are dispatched, the kernel run with
    /// `flags` (`pc.flags`).
    pub fn dispatch(&self, flags: u32) -> DispatchConfig {
        DispatchConfig {
            tile: self.tile,
            tiles_per_batch: self.tiles_per_batch,
            in_flight: self.in_flight,
            flags,
        }
    }
}

/// A note for a workgroup that leaves SIMD lanes idle on a device whose subgroups hold
/// `subgroup_size` invocations: one whose invocations are not a multiple of it, or, on a CPU
/// device (llvmpipe vectorises each workgroup row on its own), whose width is not. Such lanes
/// used to run the kernel on llvmpipe and spoil the picture; the kernel now keeps them out
/// (`shaders/lib/driver_limits.glsl`), so the note is about speed only. `None` when no lane
/// idles.
pub fn workgroup_note(
    device_type: &str,
    subgroup_size: u32,
    workgroup: [u32; 2],
) -> Option<String> {
    let [w, h] = workgroup;
    let s = subgroup_size;
    let idle = if device_type == "cpu" {
        s > 1 && w % s != 0
    } else {
        s > 1 && (w * h) % s != 0
    };
    idle.then(|| {
        format!(
            "workgroup {w}x{h} leaves SIMD lanes idle on this device (subgroups of {s}{}): \
             the kernel keeps them out of its work, so the image is the same, only slower",
            if device_type == "cpu" {
                ", one row at a time"
            } else {
                ""
            }
        )
    })
}
