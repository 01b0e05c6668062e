//! RAII ownership of plain Vulkan device objects: [`Owned`] destroys its handle on drop and
//! keeps the device alive until then.

use std::sync::Arc;

use ash::vk;

use super::device::DeviceShared;
use super::tracking::ObjectKind;

/// A Vulkan handle that is destroyed with one `vkDestroy*` call.
pub(crate) trait DeviceObject: Copy + vk::Handle {
    /// The counter this kind of object is tracked under.
    const KIND: ObjectKind;

    /// Destroys the object.
    ///
    /// # Safety
    /// The object was created from `device`, is destroyed once, and no pending GPU work uses it.
    unsafe fn destroy(self, device: &ash::Device);
}

macro_rules! device_object {
    ($ty:ty, $kind:ident, $destroy:ident) => {
        impl DeviceObject for $ty {
            const KIND: ObjectKind = ObjectKind::$kind;
            unsafe fn destroy(self, device: &ash::Device) {
                // SAFETY: forwarded from the caller (see `DeviceObject::destroy`).
                unsafe { device.$destroy(self, None) }
            }
        }
    };
}

device_object!(vk::ShaderModule, ShaderModule, destroy_shader_module);
device_object!(
    vk::DescriptorSetLayout,
    DescriptorSetLayout,
    destroy_descriptor_set_layout
);
device_object!(vk::PipelineLayout, PipelineLayout, destroy_pipeline_layout);
device_object!(vk::Pipeline, Pipeline, destroy_pipeline);
device_object!(vk::PipelineCache, PipelineCache, destroy_pipeline_cache);
device_object!(vk::DescriptorPool, DescriptorPool, destroy_descriptor_pool);
device_object!(vk::CommandPool, CommandPool, destroy_command_pool);
device_object!(vk::Fence, Fence, destroy_fence);
device_object!(vk::QueryPool, QueryPool, destroy_query_pool);

/// An owned device object: destroyed on drop, before the device (it holds an `Arc` to it).
///
/// Users must make sure no GPU work that uses the object is pending when it is dropped; the
/// dispatcher does this by waiting for the fences of all its batches (also on error paths).
pub(crate) struct Owned<H: DeviceObject> {
    raw: H,
    device: Arc<DeviceShared>,
}

impl<H: DeviceObject> Owned<H> {
    /// Takes ownership of a handle just created from `device`.
    pub fn new(device: &Arc<DeviceShared>, raw: H) -> Owned<H> {
        device.live.add(H::KIND);
        let n = device.live.created(H::KIND);
        device.name_object(raw, &format!("sdfmarch {:?} {n}", H::KIND));
        Owned {
            raw,
            device: device.clone(),
        }
    }

    /// The raw handle.
    pub fn raw(&self) -> H {
        self.raw
    }
}

impl<H: DeviceObject> Drop for Owned<H> {
    fn drop(&mut self) {
        // SAFETY: the handle was created from this device (see `new`), is destroyed only here,
        // and its users guarantee no pending GPU work uses it (see the type's docs).
        unsafe { self.raw.destroy(&self.device.raw) };
        self.device.live.sub(H::KIND);
    }
}
