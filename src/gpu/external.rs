//! [`BareDevice`]: a minimal caller-owned Vulkan device made with plain ash, independent of
//! [`super::Context`]. It plays the application in tests and examples of
//! [`super::Context::from_external`] (the crate keeps all `unsafe` in `src/gpu`, so tests
//! cannot call ash themselves).

use std::ffi::c_char;

use ash::vk;

use super::error::{GpuError, Result, VkContext};
use super::instance::{self, VALIDATION_LAYER, ValidationLog};

/// An instance and device owned by "the application": created and destroyed here, never by a
/// context. With validation, its own messenger records into its own [`ValidationLog`], so leaks
/// of objects a context made on this device show up when the device is destroyed.
pub struct BareDevice {
    entry: ash::Entry,
    instance: ash::Instance,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    physical: vk::PhysicalDevice,
    device: ash::Device,
    queue_family: u32,
    log: ValidationLog,
}

impl std::fmt::Debug for BareDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BareDevice")
            .field("queue_family", &self.queue_family)
            .finish_non_exhaustive()
    }
}

impl BareDevice {
    /// Creates a Vulkan 1.1 instance (with the validation layer and a recording messenger when
    /// `validation`), and a device with one queue of the first compute queue family of the
    /// first device that has one. No features are enabled.
    pub fn new(validation: bool) -> Result<BareDevice> {
        let entry = instance::load_entry()?;
        let log = ValidationLog::default();
        let app = vk::ApplicationInfo::default()
            .application_name(c"sdfmarch-bare-device")
            .api_version(vk::API_VERSION_1_1);
        let layers: Vec<*const c_char> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let exts: Vec<*const c_char> = if validation {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            vec![]
        };
        let info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts);
        // SAFETY: valid create info whose pointers outlive the call. (A missing layer makes
        // the call fail with ERROR_LAYER_NOT_PRESENT, which is returned.)
        let instance = unsafe { entry.create_instance(&info, None) }
            .map_err(super::error::create_instance_error)?;
        match Self::finish(&entry, &instance, validation, &log) {
            Ok((messenger, physical, device, queue_family)) => Ok(BareDevice {
                entry,
                instance,
                messenger,
                physical,
                device,
                queue_family,
                log,
            }),
            Err(e) => {
                // SAFETY: `finish` destroyed whatever it created before failing; the instance
                // has no children left.
                unsafe { instance.destroy_instance(None) };
                Err(e)
            }
        }
    }

    #[allow(clippy::type_complexity)]
    fn finish(
        entry: &ash::Entry,
        instance: &ash::Instance,
        validation: bool,
        log: &ValidationLog,
    ) -> Result<(
        Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
        vk::PhysicalDevice,
        ash::Device,
        u32,
    )> {
        let messenger = if validation {
            let loader = ash::ext::debug_utils::Instance::new(entry, instance);
            // SAFETY: debug utils is enabled; the log outlives the messenger (both owned by
            // the `BareDevice`, the messenger destroyed first).
            let m = unsafe {
                loader.create_debug_utils_messenger(&instance::messenger_info(log), None)
            }
            .vk("vkCreateDebugUtilsMessengerEXT")?;
            Some((loader, m))
        } else {
            None
        };
        let destroy_messenger =
            |messenger: &Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>| {
                if let Some((loader, m)) = messenger {
                    // SAFETY: created above, destroyed once on this error path.
                    unsafe { loader.destroy_debug_utils_messenger(*m, None) };
                }
            };
        let found = (|| {
            // SAFETY: the instance is alive.
            let physicals = unsafe { instance.enumerate_physical_devices() }
                .vk("vkEnumeratePhysicalDevices")?;
            for p in physicals {
                // SAFETY: `p` was enumerated from the live instance.
                let families = unsafe { instance.get_physical_device_queue_family_properties(p) };
                if let Some(f) = families.iter().position(|f| {
                    f.queue_count > 0 && f.queue_flags.contains(vk::QueueFlags::COMPUTE)
                }) {
                    return Ok((p, f as u32));
                }
            }
            Err(GpuError::NoPhysicalDevice)
        })();
        let (physical, family) = match found {
            Ok(x) => x,
            Err(e) => {
                destroy_messenger(&messenger);
                return Err(e);
            }
        };
        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let info = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        // SAFETY: the family exists and has a queue; the create info outlives the call.
        match unsafe { instance.create_device(physical, &info, None) } {
            Ok(device) => Ok((messenger, physical, device, family)),
            Err(result) => {
                destroy_messenger(&messenger);
                Err(GpuError::Vk {
                    call: "vkCreateDevice",
                    result,
                })
            }
        }
    }

    /// The loader (a clone: function tables are cheap to copy; the library stays loaded as long
    /// as this `BareDevice` lives).
    pub fn entry(&self) -> ash::Entry {
        self.entry.clone()
    }

    /// The instance (a clone of the function table; the handle stays owned here).
    pub fn instance(&self) -> ash::Instance {
        self.instance.clone()
    }

    /// The physical device.
    pub fn physical(&self) -> vk::PhysicalDevice {
        self.physical
    }

    /// The device (a clone of the function table; the handle stays owned here).
    pub fn device(&self) -> ash::Device {
        self.device.clone()
    }

    /// The compute queue family (queue 0 of it exists).
    pub fn queue_family(&self) -> u32 {
        self.queue_family
    }

    /// This instance's own validation messages.
    pub fn validation_log(&self) -> ValidationLog {
        self.log.clone()
    }

    /// Uses the device as an application would: creates a command pool, a command buffer and a
    /// fence, submits an empty command buffer on queue 0, waits for it and destroys the objects.
    pub fn exercise(&self) -> Result<()> {
        let d = &self.device;
        let pool_info = vk::CommandPoolCreateInfo::default().queue_family_index(self.queue_family);
        // SAFETY: valid create info on the live device.
        let pool = unsafe { d.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        // SAFETY: the pool, command buffer and fence are created, used and destroyed here; the
        // queue is not used by anyone else meanwhile (the caller's contract); we wait for the
        // fence before destroying anything.
        let result = unsafe {
            (|| -> Result<()> {
                let cmd = d
                    .allocate_command_buffers(
                        &vk::CommandBufferAllocateInfo::default()
                            .command_pool(pool)
                            .level(vk::CommandBufferLevel::PRIMARY)
                            .command_buffer_count(1),
                    )
                    .vk("vkAllocateCommandBuffers")?[0];
                d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
                    .vk("vkBeginCommandBuffer")?;
                d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
                let fence = d
                    .create_fence(&vk::FenceCreateInfo::default(), None)
                    .vk("vkCreateFence")?;
                let queue = d.get_device_queue(self.queue_family, 0);
                let cmds = [cmd];
                let r = d
                    .queue_submit(
                        queue,
                        &[vk::SubmitInfo::default().command_buffers(&cmds)],
                        fence,
                    )
                    .vk("vkQueueSubmit")
                    .and_then(|_| {
                        d.wait_for_fences(&[fence], true, 10_000_000_000)
                            .vk("vkWaitForFences")
                    });
                if r.is_err() {
                    let _ = d.queue_wait_idle(queue);
                }
                d.destroy_fence(fence, None);
                r
            })()
        };
        // SAFETY: nothing allocated from the pool is pending (waited above).
        unsafe { d.destroy_command_pool(pool, None) };
        result
    }

    /// Destroys the device, the messenger and the instance (the same as dropping it).
    pub fn destroy(self) {
        drop(self);
    }
}

impl Drop for BareDevice {
    fn drop(&mut self) {
        // SAFETY: the device, messenger and instance were created by `new` and are destroyed
        // once, children first. Contexts made from this device must be dropped before (their
        // objects would otherwise be reported by the validation layer at vkDestroyDevice).
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
            let validated = self.messenger.is_some();
            if let Some((loader, m)) = self.messenger.take() {
                loader.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
            if validated {
                self.log.append_summary();
            }
        }
    }
}
