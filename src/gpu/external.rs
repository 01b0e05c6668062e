//! Bring your own device: a Vulkan device the caller created and owns ([`ExternalDevice`],
//! [`Context::from_external`]), and a buffer of theirs that renders write their records into
//! ([`TargetBuffer`], [`Context::target_buffer`]).

use std::sync::Arc;

use ash::vk;

use super::context::{Context, GpuOptions};
use super::device::{self, DeviceShared, EnabledFeatures};
use super::error::{GpuError, Result, VkContext};
use super::instance::InstanceShared;
use super::target::TargetBuffer;
use super::tracking::LiveObjects;

/// A Vulkan device the caller created and keeps owning, as [`Context::from_external`] takes
/// it: the loader, instance, physical and logical device, the queue renders submit to, and the
/// 64-bit shader features the caller enabled when creating the device.
#[derive(Clone)]
pub struct ExternalDevice {
    /// The loader the instance was created with.
    pub entry: ash::Entry,
    /// The instance (Vulkan 1.1 or newer).
    pub instance: ash::Instance,
    /// The physical device of `device`, one of `instance`'s.
    pub physical: vk::PhysicalDevice,
    /// The logical device.
    pub device: ash::Device,
    /// The family of the queue renders use; it must support compute.
    pub queue_family: u32,
    /// The index of that queue within its family (it was created with the device).
    pub queue_index: u32,
    /// The features enabled at `vkCreateDevice` among those kernels may need
    /// (`shaderFloat64` for f64 kernels, `shaderInt64`). Vulkan cannot be asked which features
    /// a device was created with, so the caller says it.
    pub enabled: EnabledFeatures,
}

impl std::fmt::Debug for ExternalDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalDevice")
            .field("physical", &self.physical)
            .field("device", &self.device.handle())
            .field("queue_family", &self.queue_family)
            .field("queue_index", &self.queue_index)
            .field("enabled", &self.enabled)
            .finish_non_exhaustive()
    }
}

impl Context {
    /// A context on a device the caller owns. It creates and destroys only its own objects
    /// (allocator, buffers, pools, pipelines, pipeline cache, query pools); the entry, instance
    /// and device stay the caller's. What can be checked is checked and refused with an error
    /// naming the device: that `physical` is one of the instance's and Vulkan 1.1+, that the
    /// queue family exists and supports compute and has a queue `queue_index`, and that the
    /// features claimed enabled are supported. Validation messages are the caller's (install
    /// a messenger on your instance, e.g. with [`super::ValidationLog::messenger_info`]).
    ///
    /// # Safety
    ///
    /// The caller guarantees, for as long as the context or any [`super::Kernel`] made from it
    /// lives:
    /// - `instance` was created from `entry` with `apiVersion` 1.1 or newer; `physical` is one
    ///   of its physical devices and `device` was created from `physical`; none of them is
    ///   destroyed before the context and its kernels are dropped;
    /// - `device` was created with at least `queue_index + 1` queues of `queue_family`;
    /// - that queue is not used by anyone else while a method of the context runs (Vulkan
    ///   requires queue submissions to be externally synchronised; the context locks it only
    ///   against itself);
    /// - `enabled` names only features that were enabled at `vkCreateDevice` (claiming one
    ///   that was not makes kernels that use it undefined behaviour);
    /// - objects the context creates are not destroyed or used by the caller.
    pub unsafe fn from_external(external: ExternalDevice) -> Result<Context> {
        let ExternalDevice {
            entry,
            instance,
            physical,
            device,
            queue_family,
            queue_index,
            enabled,
        } = external;
        let live = LiveObjects::default();
        let info = check_external(&instance, physical, queue_family, queue_index, enabled)?;
        let instance = Arc::new(InstanceShared::external(entry, instance, &live));
        let log = instance.log.clone();
        let device = Arc::new(DeviceShared::new(
            instance,
            physical,
            device,
            (queue_family, queue_index),
            info,
            enabled,
            false,
            &live,
        )?);
        Self::finish(device, &GpuOptions::default(), log, live)
    }

    /// A buffer of the caller's that renders write records into
    /// ([`crate::render::VulkanRenderer::render_to_buffer`]): the `size` bytes from `offset`
    /// of `buffer`.
    ///
    /// # Safety
    ///
    /// The caller guarantees, for as long as the returned value (or a copy) is used:
    /// - `buffer` is a live buffer of this context's device, bound to memory, created with
    ///   `VK_BUFFER_USAGE_TRANSFER_DST_BIT`, at least `offset + size` bytes long, and either
    ///   `VK_SHARING_MODE_CONCURRENT` over a set of families that includes the context's queue
    ///   family, or exclusive and owned by that family;
    /// - while a render into it runs, nothing else reads or writes those bytes (host or device).
    pub unsafe fn target_buffer(&self, buffer: vk::Buffer, offset: u64, size: u64) -> TargetBuffer {
        TargetBuffer {
            buffer,
            offset,
            size,
            device: self.device_handle(),
        }
    }
}

/// Checks what can be checked of an external device (see [`Context::from_external`]) and
/// returns what the backend knows of it.
fn check_external(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    queue_family: u32,
    queue_index: u32,
    enabled: EnabledFeatures,
) -> Result<device::DeviceInfo> {
    // SAFETY: the caller's instance is alive (the contract of `from_external`).
    let physicals = unsafe { instance.enumerate_physical_devices() };
    let Some(index) = physicals
        .vk("vkEnumeratePhysicalDevices")?
        .iter()
        .position(|&p| p == physical)
    else {
        return Err(GpuError::InvalidExternalDevice(
            "its physical device is not one of the instance's physical devices".into(),
        ));
    };
    // SAFETY: `physical` is one of the live instance's physical devices (checked above).
    let (api, families) = unsafe {
        (
            instance
                .get_physical_device_properties(physical)
                .api_version,
            instance.get_physical_device_queue_family_properties(physical),
        )
    };
    if vk::api_version_major(api) == 1 && vk::api_version_minor(api) == 0 {
        return Err(GpuError::InvalidExternalDevice(format!(
            "its physical device offers Vulkan 1.0.{}; 1.1 or newer is required",
            vk::api_version_patch(api)
        )));
    }
    let info = device::query_info(instance, physical, index, Some(queue_family))?;
    let bad = |reason: String| GpuError::InvalidQueueFamily {
        device: info.name.clone(),
        family: queue_family,
        reason,
    };
    let Some(family) = families.get(queue_family as usize) else {
        return Err(bad(format!(
            "the device has {} queue families",
            families.len()
        )));
    };
    if !family.queue_flags.contains(vk::QueueFlags::COMPUTE) {
        return Err(bad("it does not support compute".into()));
    }
    if queue_index >= family.queue_count {
        return Err(bad(format!(
            "queue index {queue_index} is out of range: the family has {} queues",
            family.queue_count
        )));
    }
    for (on, supported, feature) in [
        (enabled.shader_float64, info.shader_float64, "shaderFloat64"),
        (enabled.shader_int64, info.shader_int64, "shaderInt64"),
    ] {
        if on && !supported {
            return Err(GpuError::MissingFeature {
                device: info.name.clone(),
                feature,
            });
        }
    }
    Ok(info)
}
