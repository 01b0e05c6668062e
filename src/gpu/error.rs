//! Errors of the Vulkan backend.

use std::path::PathBuf;
use std::time::Duration;

use ash::vk;

use super::rect::TileRect;

/// What the no-driver errors suggest when no loader variable explains them.
const INSTALL_DRIVER: &str = ": install a driver, e.g. `apt-get install libvulkan1 \
                              mesa-vulkan-drivers` (lavapipe runs on the CPU)";

/// The Vulkan loader's variables that choose drivers and libraries.
pub const LOADER_VARIABLES: [&str; 6] = [
    "VK_ICD_FILENAMES",
    "VK_DRIVER_FILES",
    "VK_ADD_DRIVER_FILES",
    "VK_LOADER_DRIVERS_SELECT",
    "VK_LOADER_DRIVERS_DISABLE",
    "LD_LIBRARY_PATH",
];

/// The loader variables that are set, each with its value, and the manifests they name that
/// do not exist: `; the loader's environment decides: VK_ICD_FILENAMES=/nope.json (no such
/// file)...`; empty when none is set.
pub fn loader_note() -> String {
    let set: Vec<String> = LOADER_VARIABLES
        .iter()
        .filter_map(|k| std::env::var_os(k).map(|v| (k, v)))
        .filter(|(_, v)| !v.is_empty())
        .map(|(k, v)| {
            let v = v.to_string_lossy().into_owned();
            let missing: Vec<&str> = if k.ends_with("_FILES") || k.ends_with("FILENAMES") {
                v.split(':')
                    .filter(|f| !f.is_empty() && !std::path::Path::new(f).exists())
                    .collect()
            } else {
                Vec::new()
            };
            if missing.is_empty() {
                format!("{k}={v}")
            } else {
                format!("{k}={v} (no such file: {})", missing.join(", "))
            }
        })
        .collect();
    if set.is_empty() {
        String::new()
    } else {
        format!(
            "; the Vulkan loader was told where to look by {}: unset or correct {}",
            set.join(", "),
            if set.len() == 1 { "it" } else { "them" }
        )
    }
}

fn loader_note_or(otherwise: &str) -> String {
    let note = loader_note();
    if note.is_empty() {
        otherwise.into()
    } else {
        note
    }
}

/// Result of the Vulkan backend.
pub type Result<T, E = GpuError> = std::result::Result<T, E>;

/// Everything that can go wrong in the Vulkan backend.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// The Vulkan loader (`libvulkan.so.1`) could not be loaded.
    #[error(
        "no Vulkan loader found: install libvulkan1 and a driver, e.g. \
         `apt-get install libvulkan1 mesa-vulkan-drivers` ({0}){note}", note = loader_note()
    )]
    LoaderMissing(String),

    /// The loader only offers Vulkan 1.0.
    #[error("Vulkan 1.1 or newer is required, but the loader only offers Vulkan {0}")]
    ApiTooOld(String),

    /// Validation was requested but the layer or `VK_EXT_debug_utils` is not installed.
    #[error(
        "validation was requested but {0} is not available: install it, e.g. \
         `apt-get install vulkan-validationlayers`"
    )]
    ValidationUnavailable(String),

    /// The loader found no driver (vkCreateInstance failed with `ERROR_INCOMPATIBLE_DRIVER`).
    #[error("no Vulkan driver found ({0}){note}", note = loader_note_or(INSTALL_DRIVER))]
    NoDriver(vk::Result),

    /// The loader found no physical device at all.
    #[error("no Vulkan physical device found{note}", note = loader_note_or(INSTALL_DRIVER))]
    NoPhysicalDevice,

    /// A device selector matched none of the devices.
    #[error("no Vulkan device matches {selector}; available devices: {available}")]
    NoMatchingDevice {
        /// The selector, as the user wrote it.
        selector: String,
        /// The available devices, `index: name` separated by `; `.
        available: String,
    },

    /// The selected device has no queue family with compute support.
    #[error("device '{device}' has no queue family that supports compute")]
    NoComputeQueue {
        /// Device name.
        device: String,
    },

    /// A queue (family, index) given to [`super::Context::from_external`] cannot be used.
    #[error("queue family {family} of device '{device}' cannot be used: {reason}")]
    InvalidQueueFamily {
        /// Device name.
        device: String,
        /// The queue family index.
        family: u32,
        /// Why.
        reason: String,
    },

    /// The kernel needs a device feature that the physical device does not support (or an
    /// [`super::ExternalDevice`] claims enabled a feature its physical device lacks).
    #[error("device '{device}' lacks {feature}, which the kernel needs")]
    MissingFeature {
        /// Device name.
        device: String,
        /// Vulkan feature name, e.g. `shaderFloat64`.
        feature: &'static str,
    },

    /// The kernel needs a feature that the physical device supports but that is not enabled on
    /// the logical device (one given to [`super::Context::from_external`] without it).
    #[error(
        "device '{device}' supports {feature}, which the kernel needs, but it is not enabled on \
         this logical device: enable it at vkCreateDevice and say so in ExternalDevice::enabled"
    )]
    FeatureNotEnabled {
        /// Device name.
        device: String,
        /// Vulkan feature name, e.g. `shaderFloat64`.
        feature: &'static str,
    },

    /// A device given to [`super::Context::from_external`] cannot be used.
    #[error("the external Vulkan device cannot be used: {0}")]
    InvalidExternalDevice(String),

    /// The SPIR-V handed to [`super::Context::pipeline`] cannot be a kernel of this ABI.
    #[error("invalid kernel: {0}")]
    InvalidKernel(String),

    /// A workgroup size is zero or beyond the device limits.
    #[error("invalid workgroup {}×{}: {reason}", workgroup[0], workgroup[1])]
    InvalidWorkgroup {
        /// The requested workgroup (width, height).
        workgroup: [u32; 2],
        /// Which rule it breaks, with the limit.
        reason: String,
    },

    /// A tile size is zero or too large for the device.
    #[error("invalid tile {}×{}: {reason}", tile[0], tile[1])]
    InvalidTile {
        /// The requested tile (width, height).
        tile: [u32; 2],
        /// Which rule it breaks.
        reason: String,
    },

    /// Another dispatch parameter is invalid (image size, batching).
    #[error("invalid dispatch: {0}")]
    InvalidDispatch(String),

    /// A kernel of another [`super::Context`] was passed to [`super::Context::render`].
    #[error("the kernel was created by another context (another device)")]
    ForeignKernel,
    /// The sink a streamed render hands its tiles to failed (an image encoder, a file).
    #[error("the render's output failed: {0}")]
    Output(#[from] crate::frame::output::OutputError),

    /// The device ran out of device memory.
    #[error("out of device memory while rendering {tile} (batch {batch})")]
    OutOfDeviceMemory {
        /// First tile of the batch being prepared or rendered.
        tile: TileRect,
        /// Batch index.
        batch: usize,
    },

    /// The driver ran out of host memory.
    #[error("out of host memory while rendering {tile} (batch {batch})")]
    OutOfHostMemory {
        /// First tile of the batch being prepared or rendered.
        tile: TileRect,
        /// Batch index.
        batch: usize,
    },

    /// The device was lost (driver crash, watchdog reset, hang).
    #[error("device lost during {tile} (batch {batch} of {tiles_in_batch} tiles starting there)")]
    DeviceLost {
        /// First tile of the batch.
        tile: TileRect,
        /// Batch index.
        batch: usize,
        /// Tiles in that batch.
        tiles_in_batch: u32,
    },

    /// A batch did not finish within the fence timeout.
    #[error(
        "fence timeout ({timeout:?}) during {tile} (batch {batch} of {tiles_in_batch} tiles \
         starting there): raise the timeout (--fence-timeout SECONDS, or \
         GpuOptions::fence_timeout) or use smaller tiles"
    )]
    FenceTimeout {
        /// First tile of the batch.
        tile: TileRect,
        /// Batch index.
        batch: usize,
        /// Tiles in that batch.
        tiles_in_batch: u32,
        /// The timeout that passed.
        timeout: Duration,
    },

    /// gpu-allocator failed for a reason other than running out of memory.
    #[error("memory allocation for {what} failed: {source}")]
    Allocation {
        /// What was being allocated.
        what: String,
        /// The allocator's error.
        source: gpu_allocator::AllocationError,
    },

    /// Reading or writing a pipeline cache file failed.
    #[error("pipeline cache file {}: {source}", path.display())]
    PipelineCacheIo {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },

    /// Any other failed Vulkan call.
    #[error("{call} failed: {result}")]
    Vk {
        /// The Vulkan function.
        call: &'static str,
        /// Its result code.
        result: vk::Result,
    },
}

/// Attaches the name of the Vulkan call to an error code.
pub(crate) trait VkContext<T> {
    /// Maps `Err(result)` to [`GpuError::Vk`] naming `call`.
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| GpuError::Vk { call, result })
    }
}

/// Maps a failure of vkCreateInstance: no driver and missing layers get their own errors.
pub(crate) fn create_instance_error(result: vk::Result) -> GpuError {
    match result {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => GpuError::NoDriver(result),
        vk::Result::ERROR_LAYER_NOT_PRESENT => {
            GpuError::ValidationUnavailable("the layer VK_LAYER_KHRONOS_validation".into())
        }
        result => GpuError::Vk {
            call: "vkCreateInstance",
            result,
        },
    }
}

/// Where in a render an error happened, to name the tile in the error.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TileSite {
    /// First tile of the batch.
    pub tile: TileRect,
    /// Batch index.
    pub batch: usize,
    /// Tiles in the batch.
    pub tiles_in_batch: u32,
}

impl TileSite {
    /// Maps a Vulkan error code of `call` during this batch to a [`GpuError`].
    pub fn vk(self, call: &'static str, result: vk::Result, timeout: Duration) -> GpuError {
        let TileSite {
            tile,
            batch,
            tiles_in_batch,
        } = self;
        match result {
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => GpuError::OutOfDeviceMemory { tile, batch },
            vk::Result::ERROR_OUT_OF_HOST_MEMORY => GpuError::OutOfHostMemory { tile, batch },
            vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost {
                tile,
                batch,
                tiles_in_batch,
            },
            vk::Result::TIMEOUT => GpuError::FenceTimeout {
                tile,
                batch,
                tiles_in_batch,
                timeout,
            },
            result => GpuError::Vk { call, result },
        }
    }

    /// Maps an allocator error during this batch to a [`GpuError`].
    pub fn alloc(self, what: &str, source: gpu_allocator::AllocationError) -> GpuError {
        match source {
            gpu_allocator::AllocationError::OutOfMemory => GpuError::OutOfDeviceMemory {
                tile: self.tile,
                batch: self.batch,
            },
            source => GpuError::Allocation {
                what: what.to_string(),
                source,
            },
        }
    }
}
