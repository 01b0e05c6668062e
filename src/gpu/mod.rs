//! Vulkan backend (ash + gpu-allocator). All `unsafe` of the crate lives here.
//!
//! A [`Context`] owns (or, [`Context::from_external`], borrows) one device and its compute
//! queue. [`Context::pipeline`] builds a [`Kernel`] from SPIR-V that follows [`crate::abi`],
//! specialised for a workgroup size; [`Context::render`] dispatches it over an image in tiles
//! ([`DispatchConfig`], [`TilePlan`]) and returns every pixel's [`crate::abi::PixelRecord`]
//! with GPU timestamps ([`GpuRender`], [`Timing`]).
//!
//! Files, one concern each: `error` (errors), `instance` (entry, instance, validation
//! messenger), `device` (enumeration, [`DeviceInfo`], selection, logical device, queue,
//! allocator), `object` (RAII of device objects), `memory` (buffers), `pool` (the read-back
//! buffers a context keeps between renders), `records` (records read back into records or a
//! frame), `pipeline` (shader module,
//! layouts, pipeline, pipeline cache), `spirv_val` (SPIRV-Tools' validator, run on every module
//! before a driver sees it), `tiles` (the tile plan), `dispatch` (tiled rendering), `timing`
//! (timestamp queries), `tracking` (leak counters), `context` (the context), `external` (a
//! caller-owned device and buffer: [`ExternalDevice`], [`TargetBuffer`]), `loop_limit` (the
//! probe of a driver's loop limiter).

mod context;
mod device;
mod dispatch;
mod error;
mod external;
mod instance;
mod loop_limit;
mod memory;
mod object;
mod pipeline;
mod pool;
mod records;
mod rect;
mod spirv_val;
mod target;
mod tiles;
mod timing;
mod tracking;

pub use context::{Context, GpuOptions, TeardownReport, teardown, validation_from_env};
pub use device::{
    DeviceFeature, DeviceInfo, DeviceSelector, EnabledFeatures, decode_driver_version,
    driver_words, list_devices,
};
pub use dispatch::FaultInjection;
pub use error::{GpuError, Result};
pub use external::ExternalDevice;
pub use instance::{SUITE_LOG_ENV, Severity, VALIDATION_LAYER, ValidationLog, ValidationMessage};
pub use loop_limit::PROBE_ITERATIONS;
pub use pipeline::{Kernel, SceneData, spirv_hash, spirv_words, validate_workgroup};
pub use records::{FrameRender, GpuRender};
pub use rect::TileRect;
pub use spirv_val::validate_spirv;
pub use target::TargetBuffer;
pub use tiles::{
    DispatchConfig, PlanLimits, TilePlan, max_device_bytes, plan_tiles, plan_tiles_for,
};
pub use timing::{Timing, tick_delta, timestamp_mask};
pub use tracking::{LiveObjects, MemoryStats, ObjectKind};
