//! `render`'s summary: the line it prints and the JSON of `--json` (schema `sdfmarch-render`,
//! `docs/schema/render.schema.json`).

use std::path::Path;

use serde::Serialize;

use sdfmarch::Precision;
use sdfmarch::frame::codec::FrameMeta;
use sdfmarch::frame::stream::Stats;
use sdfmarch::render::{
    Backend, DeviceInfo, DeviceShare, KernelSource, RenderError, VulkanSettings,
};
use sdfmarch::report::common::schema::{Device, Ready};

/// What `render --json` writes (after the schema header).
#[derive(Debug, Serialize)]
pub struct RenderReport {
    /// The scene file, or `built-in seed scene`.
    pub scene: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// `vulkan` or `cpu`.
    pub backend: Backend,
    /// `f32` or `f64`.
    pub precision: Precision,
    /// The image written (`-`: the standard output).
    pub output: String,
    /// Wall time from opening the device (or starting the CPU render) to the frame in memory,
    /// compilation included.
    pub wall_s: f64,
    /// Scene to pipeline ready (codegen, shaderc, pipeline), 0 on the CPU backend.
    pub compile_s: f64,
    /// The render itself, compilation excluded: what `mrays_per_s` divides by.
    pub render_s: f64,
    /// Million rays (pixels) per second of [`RenderReport::render_s`].
    pub mrays_per_s: f64,
    /// Where the kernel came from (`compiled`, `memory`, `disk`); `null` on the CPU backend.
    pub kernel_source: Option<KernelSource>,
    /// [`RenderReport::compile_s`] in its parts, on one Vulkan device; `null` on the CPU
    /// backend and for a multi-device render (its `devices` say each device's).
    pub ready: Option<Ready>,
    /// Summed GPU time of the tiles (timestamps), when the device has them.
    pub gpu_s: Option<f64>,
    /// Tiles dispatched (Vulkan).
    pub tiles: Option<usize>,
    /// Workgroup size (Vulkan).
    pub workgroup: Option<[u32; 2]>,
    /// Tile size (Vulkan).
    pub tile: Option<[u32; 2]>,
    /// `specialised` or `all-features` (Vulkan).
    pub kernel: Option<sdfmarch::Variant>,
    /// Pixels whose ray hit a surface.
    pub hit_pixels: usize,
    /// Pixels whose ray missed.
    pub missed_pixels: usize,
    /// Pixels whose ray ran out of steps.
    pub out_of_steps_pixels: usize,
    /// Pixels the driver did not let the kernel finish (its loop limit).
    pub not_computed_pixels: usize,
    /// The Vulkan device; `null` on the CPU backend. The first device of a multi-device
    /// render.
    pub device: Option<Device>,
    /// A multi-device render's devices (`--device all`, `--device 0,2`), each with its share
    /// of the tiles; absent for one device.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub devices: Option<Vec<ShareReport>>,
}

/// One device of a multi-device render, in `render --json`'s `devices`.
#[derive(Debug, Serialize)]
pub struct ShareReport {
    /// The device.
    pub device: Device,
    /// Tiles it rendered.
    pub tiles: usize,
    /// Which: indices into the image's tiles, row-major over the grid of `tile`, sorted.
    pub tile_indices: Vec<usize>,
    /// Pixels of its tiles.
    pub pixels: u64,
    /// Summed GPU time of its tiles (timestamps), when the device has them.
    pub gpu_s: Option<f64>,
    /// Host time it spent rendering its tiles.
    pub busy_s: f64,
    /// Million rays (pixels) per second of `busy_s`.
    pub mrays_per_s: f64,
    /// Scene to pipeline ready on this device.
    pub compile_s: f64,
    /// Where its kernel came from.
    pub kernel_source: KernelSource,
}

impl From<&DeviceShare> for ShareReport {
    fn from(s: &DeviceShare) -> ShareReport {
        let mut tile_indices = s.tiles.clone();
        tile_indices.sort_unstable();
        ShareReport {
            device: Device::from(&s.device),
            tiles: s.tiles.len(),
            tile_indices,
            pixels: s.pixels,
            gpu_s: s.gpu_ns.map(|g| g * 1e-9),
            busy_s: s.busy.as_secs_f64(),
            mrays_per_s: s.mrays_per_s(),
            compile_s: (s.compile + s.pipeline + s.warmup).as_secs_f64(),
            kernel_source: s.kernel_source,
        }
    }
}

impl RenderReport {
    /// The report of a finished render.
    pub fn new(
        (size, backend, precision): ((u32, u32), Backend, Precision),
        scene: &str,
        out: &Path,
        r: &Summary,
        wall_s: f64,
    ) -> RenderReport {
        let (w, h) = size;
        let [hit, far, steps, cut] = r.stats.outcomes;
        let render_s = r.render_s.max(f64::MIN_POSITIVE);
        RenderReport {
            scene: scene.to_string(),
            width: w,
            height: h,
            backend,
            precision,
            output: out.display().to_string(),
            wall_s,
            compile_s: r.compile_s,
            render_s: r.render_s,
            // The pixels this process rendered: a shard's share, not the whole image's.
            mrays_per_s: r.stats.pixels as f64 / render_s / 1e6,
            kernel_source: r.kernel_source,
            ready: r.ready,
            gpu_s: r.gpu_s,
            tiles: r.tiles,
            workgroup: r.settings.as_ref().map(|s| s.workgroup),
            tile: r.settings.as_ref().map(|s| s.tile),
            kernel: r.settings.as_ref().map(|s| s.variant),
            hit_pixels: hit,
            missed_pixels: far,
            out_of_steps_pixels: steps,
            not_computed_pixels: cut,
            device: r.device.as_ref().map(Device::from),
            devices: r
                .shares
                .as_ref()
                .map(|s| s.iter().map(ShareReport::from).collect()),
        }
    }

    /// The summary line: size, backend, precision, Mrays/s of the render time (compile
    /// excluded, and it says so), the wall time, the outcomes, the device and GPU time.
    pub fn line(&self) -> String {
        let cut = if self.not_computed_pixels > 0 {
            format!(
                ", {} NOT COMPUTED (driver loop limit)",
                self.not_computed_pixels
            )
        } else {
            String::new()
        };
        let device = match (&self.devices, &self.device) {
            (Some(list), _) if list.len() == 1 => " on 1 device".to_string(),
            (Some(list), _) => format!(" on {} devices", list.len()),
            (None, Some(d)) => format!(
                " on {} ({})",
                d.name,
                sdfmarch::gpu::driver_words(&d.driver_name, &d.driver_info)
            ),
            (None, None) => String::new(),
        };
        let gpu = match (self.gpu_s, self.tiles) {
            (Some(g), Some(t)) => format!(", GPU {g:.3} s over {t} tiles"),
            _ => String::new(),
        };
        format!(
            "{}x{} {} {}: {:.2} Mrays/s (render {:.3} s, compile excluded; wall {:.3} s) ({} hit, \
             {} missed, {} out of steps{cut}){device}{gpu} -> {}",
            self.width,
            self.height,
            self.backend.name(),
            self.precision,
            self.mrays_per_s,
            self.render_s,
            self.wall_s,
            self.hit_pixels,
            self.missed_pixels,
            self.out_of_steps_pixels,
            self.output
        )
    }
}

/// What a render gives `run`: the counts of its (streamed) frame, its times, the device, the
/// loop-limit error when pixels were not computed, and what the frame is a render of.
pub struct Summary {
    pub(super) stats: Stats,
    pub(super) meta: FrameMeta,
    /// Render time, compilation excluded.
    pub(super) render_s: f64,
    /// Scene to pipeline ready (0 on the CPU).
    pub(super) compile_s: f64,
    pub(super) kernel_source: Option<KernelSource>,
    /// `compile_s` in its parts (one Vulkan device).
    pub(super) ready: Option<Ready>,
    pub(super) gpu_s: Option<f64>,
    pub(super) tiles: Option<usize>,
    pub(super) device: Option<DeviceInfo>,
    pub(super) settings: Option<VulkanSettings>,
    /// Each device's share of a multi-device render.
    pub(super) shares: Option<Vec<DeviceShare>>,
    pub(super) not_computed: Option<RenderError>,
    /// Seconds of the error-budget study before the render (`--max-error`; 0 without).
    pub(super) studied_s: f64,
}

impl Summary {
    /// A CPU render's summary (the counts and the metadata are filled in after the render).
    pub(super) fn cpu(render_s: f64) -> Summary {
        Summary {
            stats: Stats::default(),
            meta: FrameMeta::default(),
            render_s,
            compile_s: 0.0,
            kernel_source: None,
            ready: None,
            gpu_s: None,
            tiles: None,
            device: None,
            settings: None,
            shares: None,
            not_computed: None,
            studied_s: 0.0,
        }
    }
}
