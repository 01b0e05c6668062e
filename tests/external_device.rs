//! Bring your own device: this test plays the application. It creates its own Vulkan instance
//! and device with ash (the crate's re-export), with the validation layer and a messenger of its
//! own when the suite asks for validation, hands them to the `unsafe` `Context::from_external`,
//! renders to host memory and into a buffer it allocated itself, and checks what a context
//! refuses: a queue the device does not have, a feature the device supports but was not created
//! with, a target buffer that is too small or of another device. Its own messenger sees every
//! object the context leaves on the device when the application destroys it.

use sdfmarch::ash::{self, vk};
use sdfmarch::gpu::{
    Context, DeviceFeature, DispatchConfig, EnabledFeatures, ExternalDevice, GpuError, Kernel,
    ObjectKind, Severity, TargetBuffer, ValidationLog, teardown,
};
use sdfmarch::render::{
    KernelSource, PIXEL_RECORD_BYTES, PixelRecord, RenderError, VulkanRenderer, VulkanSettings,
};
use sdfmarch::{Precision, Scene};

/// The test kernel: every pixel's record is a function of its coordinates.
const TEST_PATTERN: &str = include_str!("../shaders/test/test_pattern.comp");

/// The byte the test fills its buffers with, to see what a render wrote and what it did not.
const SENTINEL: u8 = 0xAB;

fn spirv() -> Vec<u32> {
    sdfmarch::codegen::compile_glsl("test_pattern.comp", TEST_PATTERN)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `spirv()` declaring `OpCapability Float64`, as an f64 kernel does.
fn f64_spirv() -> Vec<u32> {
    let mut words = spirv();
    words.splice(5..5, [(2 << 16) | 17, 10]);
    words
}

fn expected(x: u32, y: u32) -> PixelRecord {
    PixelRecord {
        rgba: [x as f32, y as f32, ((x * y) % 7) as f32, 1.0],
        t: (x + y * 1000) as f32,
        steps: x ^ y,
        material: y,
        outcome: (x + y) % 3,
        normal: [x as f32 * 0.5, -(y as f32), 0.25],
        pad: 0.0,
    }
}

/// The application's instance, with the validation layer and its own messenger (the suite's
/// GPU tests all run validated), and the physical device and compute queue family it picked.
struct App {
    entry: ash::Entry,
    instance: ash::Instance,
    messenger: (ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT),
    log: ValidationLog,
    physical: vk::PhysicalDevice,
    family: u32,
    /// Queues the family offers.
    queues: u32,
    /// The physical device supports `shaderFloat64`.
    supports_f64: bool,
}

impl App {
    fn new() -> App {
        // SAFETY: loads the system's Vulkan loader, kept alive by the entry for the test.
        let entry = unsafe { ash::Entry::load() }
            .unwrap_or_else(|e| panic!("this test needs a Vulkan loader: {e}"));
        let app_info = vk::ApplicationInfo::default()
            .application_name(c"sdfmarch external-device test")
            .api_version(vk::API_VERSION_1_1);
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
        let info = vk::InstanceCreateInfo::default()
            .application_info(&app_info)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        // SAFETY: the create info and the strings it points to outlive the call.
        let instance = unsafe { entry.create_instance(&info, None) }.unwrap_or_else(|e| {
            panic!(
                "vkCreateInstance with VK_LAYER_KHRONOS_validation (scripts/install-deps.sh): {e}"
            )
        });
        let log = ValidationLog::default();
        let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
        // SAFETY: debug utils is enabled; the log lives in `App`, which destroys the messenger
        // before dropping it.
        let m = unsafe { loader.create_debug_utils_messenger(&log.messenger_info(), None) }
            .expect("vkCreateDebugUtilsMessengerEXT");
        let messenger = (loader, m);
        // SAFETY: the instance is alive.
        let physicals = unsafe { instance.enumerate_physical_devices() }.unwrap();
        let (physical, family, queues) = physicals
            .iter()
            .find_map(|&p| {
                // SAFETY: `p` was enumerated from the live instance.
                let families = unsafe { instance.get_physical_device_queue_family_properties(p) };
                families
                    .iter()
                    .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
                    .map(|f| (p, f as u32, families[f].queue_count))
            })
            .expect("a physical device with a compute queue");
        // SAFETY: as above.
        let features = unsafe { instance.get_physical_device_features(physical) };
        App {
            entry,
            instance,
            messenger,
            log,
            physical,
            family,
            queues,
            supports_f64: features.shader_float64 == vk::TRUE,
        }
    }

    /// A device with every queue of the family, `shaderFloat64` enabled when `f64`.
    fn device(&self, f64: bool) -> ash::Device {
        let priorities = vec![1.0f32; self.queues as usize];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(self.family)
            .queue_priorities(&priorities)];
        let features = vk::PhysicalDeviceFeatures::default().shader_float64(f64);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&features);
        // SAFETY: the family exists with this many queues; the feature is only asked for
        // where the callers checked `supports_f64`; the create info outlives the call.
        unsafe { self.instance.create_device(self.physical, &info, None) }.expect("vkCreateDevice")
    }

    /// The device as `from_external` takes it: the family's last queue.
    fn external(&self, device: &ash::Device, enabled: EnabledFeatures) -> ExternalDevice {
        ExternalDevice {
            entry: self.entry.clone(),
            instance: self.instance.clone(),
            physical: self.physical,
            device: device.clone(),
            queue_family: self.family,
            queue_index: self.queues - 1,
            enabled,
        }
    }

    /// A context on `device`, which was created by `self.device(enabled.shader_float64)`.
    fn context(&self, device: &ash::Device, enabled: EnabledFeatures) -> Context {
        // SAFETY: the instance, physical device and device are this app's, alive until after
        // the context is dropped (each test drops it before destroying them); the queue exists
        // (`device` creates every queue of the family) and nothing else uses it; `enabled`
        // is what the device was created with.
        unsafe { Context::from_external(self.external(device, enabled)) }.unwrap()
    }

    /// A host-visible, coherent buffer of `size` bytes filled with [`SENTINEL`], mapped.
    fn buffer(&self, device: &ash::Device, size: u64) -> AppBuffer {
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(vk::BufferUsageFlags::TRANSFER_DST | vk::BufferUsageFlags::STORAGE_BUFFER)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on the live device.
        let buffer = unsafe { device.create_buffer(&info, None) }.expect("vkCreateBuffer");
        // SAFETY: the buffer and physical device are live.
        let (needs, props) = unsafe {
            (
                device.get_buffer_memory_requirements(buffer),
                self.instance
                    .get_physical_device_memory_properties(self.physical),
            )
        };
        let wanted = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let type_index = (0..props.memory_type_count)
            .find(|&i| {
                needs.memory_type_bits & (1 << i) != 0
                    && props.memory_types[i as usize]
                        .property_flags
                        .contains(wanted)
            })
            .expect("host-visible coherent memory");
        let alloc = vk::MemoryAllocateInfo::default()
            .allocation_size(needs.size)
            .memory_type_index(type_index);
        // SAFETY: a memory type the buffer accepts; the memory is bound to it at once, mapped
        // whole, filled, and freed after the buffer is destroyed (`AppBuffer::destroy`).
        unsafe {
            let memory = device
                .allocate_memory(&alloc, None)
                .expect("vkAllocateMemory");
            device.bind_buffer_memory(buffer, memory, 0).unwrap();
            let ptr = device
                .map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty())
                .expect("vkMapMemory") as *mut u8;
            std::ptr::write_bytes(ptr, SENTINEL, size as usize);
            AppBuffer {
                buffer,
                memory,
                ptr,
                size,
            }
        }
    }
}

impl Drop for App {
    fn drop(&mut self) {
        // SAFETY: every device of the app is destroyed by the tests before the app goes; the
        // messenger then the instance are destroyed once.
        unsafe {
            let (loader, m) = &self.messenger;
            loader.destroy_debug_utils_messenger(*m, None);
            self.instance.destroy_instance(None);
        }
        self.log.append_summary();
    }
}

/// A buffer of the application's, mapped into host memory.
struct AppBuffer {
    buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    ptr: *mut u8,
    size: u64,
}

impl AppBuffer {
    /// The buffer's bytes (coherent memory: what the device wrote once its work is done).
    fn bytes(&self) -> &[u8] {
        // SAFETY: the whole buffer is mapped and stays so until `destroy`; reads happen after
        // the renders into it returned (their fences were waited for).
        unsafe { std::slice::from_raw_parts(self.ptr, self.size as usize) }
    }

    /// The records at `offset`, `n` of them.
    fn records(&self, offset: u64, n: usize) -> Vec<PixelRecord> {
        let bytes = &self.bytes()[offset as usize..offset as usize + n * 48];
        bytes
            .chunks_exact(48)
            .map(|c| {
                let w = |i: usize| u32::from_le_bytes(c[i * 4..i * 4 + 4].try_into().unwrap());
                PixelRecord {
                    rgba: [0, 1, 2, 3].map(|i| f32::from_bits(w(i))),
                    t: f32::from_bits(w(4)),
                    steps: w(5),
                    material: w(6),
                    outcome: w(7),
                    normal: [8, 9, 10].map(|i| f32::from_bits(w(i))),
                    pad: f32::from_bits(w(11)),
                }
            })
            .collect()
    }

    /// Bytes outside `[offset, offset + len)` that are not [`SENTINEL`] any more.
    fn touched_outside(&self, offset: u64, len: u64) -> usize {
        let bytes = self.bytes();
        let (a, b) = (offset as usize, (offset + len) as usize);
        bytes[..a]
            .iter()
            .chain(&bytes[b..])
            .filter(|&&x| x != SENTINEL)
            .count()
    }

    fn destroy(self, device: &ash::Device) {
        // SAFETY: no render into the buffer is pending (they all returned); the buffer is
        // destroyed before its memory is freed.
        unsafe {
            device.destroy_buffer(self.buffer, None);
            device.free_memory(self.memory, None);
        }
    }
}

/// Destroys an application's device, after every context on it was dropped.
fn destroy(device: ash::Device) {
    // SAFETY: contexts and kernels on the device are gone; nothing is pending.
    unsafe {
        device.device_wait_idle().unwrap();
        device.destroy_device(None);
    }
}

fn config() -> DispatchConfig {
    DispatchConfig {
        tile: [16, 16],
        tiles_per_batch: 2,
        in_flight: 2,
        flags: 0,
    }
}

/// Renders the pattern into `buffer` at `offset` and checks every record and that nothing
/// outside the image's bytes was written.
fn check_render_to_buffer(ctx: &Context, kernel: &Kernel, buffer: &AppBuffer, offset: u64) {
    let (w, h) = (27u32, 51u32);
    let len = u64::from(w * h) * PIXEL_RECORD_BYTES;
    // SAFETY: the buffer is the app's, of this context's device, with transfer-destination
    // usage, exclusive to the one queue family the device has queues of, `offset + len` bytes
    // long at least (checked by the caller), and nothing else touches it during the render.
    let target = unsafe { ctx.target_buffer(buffer.buffer, offset, len) };
    let timing = ctx
        .render_to_buffer(kernel, w, h, &config(), &target, &mut |_, _| {})
        .unwrap();
    assert_eq!(timing.tiles, 8, "27x51 in tiles of 16x16");
    let records = buffer.records(offset, (w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let got = records[(y * w + x) as usize];
            assert_eq!(
                got,
                expected(x, y),
                "buffer at offset {offset}: pixel ({x}, {y})"
            );
        }
    }
    assert_eq!(
        buffer.touched_outside(offset, len),
        0,
        "bytes outside the image's {len} bytes from offset {offset} were written"
    );
}

#[test]
fn a_device_the_application_made_renders_to_host_and_into_its_buffer() {
    let app = App::new();
    let device = app.device(false);
    let ctx = app.context(&device, EnabledFeatures::default());
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let host = ctx
        .render(&kernel, 27, 51, &config(), &mut |_, _| {})
        .unwrap();
    assert_eq!(
        host.records[51 * 27 - 1],
        expected(26, 50),
        "host read-back"
    );
    let buffer = app.buffer(&device, 96 + 27 * 51 * 48 + 64);
    check_render_to_buffer(&ctx, &kernel, &buffer, 96);
    drop(kernel);

    // A scene through the renderer: the records in the buffer are the host frame's.
    let renderer = VulkanRenderer::with_context(ctx);
    let scene = Scene::seed();
    let settings = VulkanSettings::default();
    let frame = renderer
        .render(&scene, 40, 30, &settings, &mut |_, _| {})
        .unwrap()
        .frame;
    let scene_buffer = app.buffer(&device, 40 * 30 * 48);
    // SAFETY: as in `check_render_to_buffer`, with no offset and exactly the image's size.
    let target = unsafe {
        renderer
            .context()
            .target_buffer(scene_buffer.buffer, 0, 40 * 30 * 48)
    };
    let r = renderer
        .render_to_buffer(&scene, 40, 30, &settings, &target, &mut |_, _| {})
        .unwrap();
    assert!(
        r.kernel_source == KernelSource::Memory && r.pipeline.is_zero() && r.warmup.is_zero(),
        "the kernel was cached"
    );
    let records = scene_buffer.records(0, 40 * 30);
    for (i, rec) in records.iter().enumerate() {
        let (x, y) = (i % 40, i / 40);
        assert_eq!(
            rec.rgba.map(f32::to_bits),
            frame.color[i].map(f32::to_bits),
            "colour of pixel ({x}, {y})"
        );
        assert_eq!(
            rec.t.to_bits(),
            frame.depth[i].to_bits(),
            "depth ({x}, {y})"
        );
        assert_eq!(rec.steps, frame.steps[i], "steps ({x}, {y})");
        assert_eq!(rec.outcome, frame.outcome[i] as u32, "outcome ({x}, {y})");
        assert_eq!(
            rec.normal.map(f32::to_bits),
            frame.normal[i].map(f32::to_bits),
            "normal ({x}, {y})"
        );
    }

    let ctx = renderer.into_context();
    let live = ctx.live_objects();
    let report = teardown(ctx);
    assert!(report.is_clean(), "teardown not clean: {report}");
    assert_eq!(
        live.created(ObjectKind::Device),
        0,
        "the device is not ours"
    );
    assert_eq!(
        live.created(ObjectKind::Instance),
        0,
        "the instance is not ours"
    );
    buffer.destroy(&device);
    scene_buffer.destroy(&device);
    destroy(device);
    // The layer reports objects left on a device at vkDestroyDevice: none may be.
    let problems = app.log.problems();
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn the_queue_family_and_index_are_checked() {
    let app = App::new();
    let device = app.device(false);
    let from = |family, index| {
        let external = ExternalDevice {
            queue_family: family,
            queue_index: index,
            ..app.external(&device, EnabledFeatures::default())
        };
        // SAFETY: as in `App::context`; the queue named may not exist, which is what the
        // context checks (against the family's properties) before using it.
        unsafe { Context::from_external(external) }
    };
    let err = from(99, 0).unwrap_err();
    assert!(
        matches!(err, GpuError::InvalidQueueFamily { family: 99, .. }),
        "{err}"
    );
    let err = from(app.family, app.queues).unwrap_err();
    assert!(
        matches!(err, GpuError::InvalidQueueFamily { .. })
            && err
                .to_string()
                .contains(&format!("queue index {}", app.queues)),
        "{err}"
    );
    destroy(device);
    let problems = app.log.problems();
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn a_feature_the_device_supports_but_was_not_enabled_with_is_named_so() {
    let app = App::new();
    let device = app.device(false);
    if !app.supports_f64 {
        // Claiming a feature the physical device lacks is refused as lacking.
        let external = app.external(
            &device,
            EnabledFeatures {
                shader_float64: true,
                shader_int64: false,
            },
        );
        // SAFETY: as in `App::context` (the claim is refused before anything uses it).
        let err = unsafe { Context::from_external(external) }.unwrap_err();
        assert!(
            matches!(
                err,
                GpuError::MissingFeature {
                    feature: "shaderFloat64",
                    ..
                }
            ),
            "{err}"
        );
        destroy(device);
        return;
    }
    let ctx = app.context(&device, EnabledFeatures::default());
    let err = ctx.pipeline(&f64_spirv(), [8, 8]).unwrap_err();
    assert!(
        matches!(
            err,
            GpuError::FeatureNotEnabled {
                feature: "shaderFloat64",
                ..
            }
        ),
        "an f64 kernel on a device created without shaderFloat64: {err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("supports shaderFloat64")
            && text.contains("not enabled")
            && !text.contains("lacks"),
        "{text}"
    );
    assert!(matches!(
        ctx.require(DeviceFeature::ShaderFloat64),
        Err(GpuError::FeatureNotEnabled { .. })
    ));
    let renderer = VulkanRenderer::with_context(ctx);
    let settings = VulkanSettings {
        precision: Precision::F64,
        ..VulkanSettings::default()
    };
    let err = renderer
        .render(&Scene::seed(), 8, 8, &settings, &mut |_, _| {})
        .unwrap_err();
    assert!(
        matches!(err, RenderError::Gpu(GpuError::FeatureNotEnabled { .. })),
        "an f64 render: {err}"
    );
    assert!(teardown(renderer.into_context()).is_clean());
    destroy(device);

    // The same device with the feature enabled, and said so, renders in f64.
    let device = app.device(true);
    let enabled = EnabledFeatures {
        shader_float64: true,
        shader_int64: false,
    };
    let renderer = VulkanRenderer::with_context(app.context(&device, enabled));
    let r = renderer
        .render(&Scene::seed(), 8, 8, &settings, &mut |_, _| {})
        .unwrap();
    assert_eq!(r.frame.len(), 64);
    assert!(teardown(renderer.into_context()).is_clean());
    destroy(device);
    let problems = app.log.problems();
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn a_target_buffer_too_small_or_of_another_device_is_refused() {
    let app = App::new();
    let (device, other) = (app.device(false), app.device(false));
    let ctx = app.context(&device, EnabledFeatures::default());
    let other_ctx = app.context(&other, EnabledFeatures::default());
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let buffer = app.buffer(&device, 27 * 51 * 48);
    // SAFETY: the app's buffer of `device`, with transfer-destination usage; the size given
    // is one record short of the image, which the render must refuse before writing.
    let short: TargetBuffer = unsafe { ctx.target_buffer(buffer.buffer, 0, 27 * 51 * 48 - 48) };
    let err = ctx
        .render_to_buffer(&kernel, 27, 51, &config(), &short, &mut |_, _| {})
        .unwrap_err();
    assert!(
        matches!(err, GpuError::InvalidDispatch(_)) && err.to_string().contains("66096 bytes"),
        "{err}"
    );
    assert_eq!(buffer.touched_outside(0, 0), 0, "nothing was written");
    // SAFETY: the buffer is of `device`, not of `other`'s; the render must refuse it.
    let foreign = unsafe { other_ctx.target_buffer(buffer.buffer, 0, 27 * 51 * 48) };
    let other_kernel = other_ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let err = other_ctx
        .render_to_buffer(&other_kernel, 27, 51, &config(), &short, &mut |_, _| {})
        .unwrap_err();
    assert!(err.to_string().contains("another device"), "{err}");
    let err = ctx
        .render_to_buffer(&kernel, 27, 51, &config(), &foreign, &mut |_, _| {})
        .unwrap_err();
    assert!(err.to_string().contains("another device"), "{err}");
    assert_eq!(buffer.touched_outside(0, 0), 0, "nothing was written");
    // A buffer that fits works at once.
    check_render_to_buffer(&ctx, &kernel, &buffer, 0);
    drop((kernel, other_kernel));
    assert!(teardown(ctx).is_clean());
    assert!(teardown(other_ctx).is_clean());
    buffer.destroy(&device);
    destroy(device);
    destroy(other);
    let problems = app.log.problems();
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn leaks_are_seen_by_the_counters_and_by_the_layer() {
    // Positive control of the leak checks: a kernel kept past teardown is reported by the
    // context's counters, and (forgotten) by the application's validation layer when it
    // destroys the device.
    let app = App::new();
    // The leak below is provoked: its messages are not the suite's problems (scripts/test.sh).
    app.log.expect_problems();
    let device = app.device(false);
    let ctx = app.context(&device, EnabledFeatures::default());
    let kernel = ctx.pipeline(&spirv(), [4, 4]).unwrap();
    let report = teardown(ctx);
    assert!(!report.is_clean());
    for kind in [
        ObjectKind::Pipeline,
        ObjectKind::PipelineLayout,
        ObjectKind::DescriptorSetLayout,
        ObjectKind::Allocator,
    ] {
        assert!(report.leaked.contains(&(kind, 1)), "{report}");
    }
    std::mem::forget(kernel);
    destroy(device);
    let problems = app.log.problems();
    assert!(
        problems
            .iter()
            .any(|m| m.severity == Severity::Error && m.text.contains("VkPipeline")),
        "the layer should report the leaked pipeline: {problems:#?}"
    );
}
