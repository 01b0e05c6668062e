//! Physical devices (enumeration, [`DeviceInfo`], selection) and the logical device with its
//! compute queue and memory allocator.

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::str::FromStr;
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use serde::Serialize;

use super::error::{GpuError, Result, VkContext};
use super::instance::InstanceShared;
use super::tracking::{LiveObjects, ObjectKind};

/// What the backend knows about a physical device.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceInfo {
    /// Index in the loader's enumeration order (what [`DeviceSelector::Index`] refers to).
    pub index: usize,
    /// Device name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// `discrete-gpu`, `integrated-gpu`, `virtual-gpu`, `cpu` or `other`.
    pub device_type: String,
    /// PCI vendor id (or a Khronos vendor id such as 0x10005 for Mesa); JSON: hex, `"0x10005"`.
    #[serde(serialize_with = "hex_u32")]
    pub vendor_id: u32,
    /// Vendor-specific device id; JSON: hex.
    #[serde(serialize_with = "hex_u32")]
    pub device_id: u32,
    /// `driverID` (`VkDriverId`) by its Vulkan name without the prefix, e.g. `MESA_LLVMPIPE`;
    /// empty when the device cannot say.
    pub driver_id: String,
    /// Driver name (`VkPhysicalDeviceDriverProperties`), empty when the device cannot say.
    pub driver_name: String,
    /// Driver information, e.g. `Mesa 22.3.6 (LLVM 15.0.6)`, empty when the device cannot say.
    pub driver_info: String,
    /// The raw `driverVersion`.
    pub driver_version_raw: u32,
    /// `driverVersion` decoded with the vendor's scheme ([`decode_driver_version`]).
    pub driver_version: String,
    /// Vulkan API version of the device, e.g. `1.3.230`.
    pub api_version: String,
    /// The Vulkan conformance test suite version the driver passed, e.g. `1.3.1.1`; empty when
    /// the device cannot say.
    pub conformance_version: String,
    /// `deviceUUID` as 8-4-4-4-12 hex digits.
    pub device_uuid: String,
    /// `driverUUID` as 8-4-4-4-12 hex digits.
    pub driver_uuid: String,
    /// Whether the device supports `shaderFloat64`.
    pub shader_float64: bool,
    /// Whether the device supports `shaderInt64`.
    pub shader_int64: bool,
    /// Default subgroup size (`VkPhysicalDeviceSubgroupProperties`), 0 when unknown.
    pub subgroup_size: u32,
    /// Smallest subgroup size (`minSubgroupSize`, Vulkan 1.3 or `VK_EXT_subgroup_size_control`);
    /// the default size when the device cannot say.
    pub subgroup_size_min: u32,
    /// Largest subgroup size (`maxSubgroupSize`); the default size when the device cannot say.
    pub subgroup_size_max: u32,
    /// Whether compute shaders may use subgroup ballot operations (`subgroupSupportedStages`
    /// has compute and `subgroupSupportedOperations` has ballot), which the generated kernels
    /// use (`shaders/lib/driver_limits.glsl`).
    pub subgroup_ballot: bool,
    /// The compute queue family the backend uses, `None` when the device has none.
    pub queue_family: Option<u32>,
    /// Whether timestamps can be written on that queue family (`timestampValidBits > 0`).
    pub timestamps: bool,
    /// The `timestampComputeAndGraphics` limit (timestamps on every compute queue).
    pub timestamp_compute_and_graphics: bool,
    /// `timestampValidBits` of the compute queue family.
    pub timestamp_valid_bits: u32,
    /// Nanoseconds per timestamp tick (`timestampPeriod`); JSON `timestamp_period_s`, seconds.
    #[serde(rename = "timestamp_period_s", serialize_with = "ns_as_s")]
    pub timestamp_period_ns: f32,
    /// `maxComputeWorkGroupSize`.
    pub max_compute_work_group_size: [u32; 3],
    /// `maxComputeWorkGroupInvocations`.
    pub max_compute_work_group_invocations: u32,
    /// `maxComputeWorkGroupCount`.
    pub max_compute_work_group_count: [u32; 3],
    /// `maxStorageBufferRange` in bytes.
    pub max_storage_buffer_range: u32,
    /// `minStorageBufferOffsetAlignment` in bytes.
    pub min_storage_buffer_offset_alignment: u64,
    /// Total bytes of the device-local memory heaps.
    pub device_local_heap_bytes: u64,
}

impl DeviceInfo {
    /// The driver's name and information, space-separated, without the information when the
    /// device gives none (SwiftShader's is empty): `llvmpipe Mesa 22.3.6 (LLVM 15.0.6)`,
    /// `SwiftShader driver`.
    pub fn driver(&self) -> String {
        driver_words(&self.driver_name, &self.driver_info)
    }
}

/// `name info`, or `name` alone when `info` is empty.
pub fn driver_words(name: &str, info: &str) -> String {
    [name, info]
        .iter()
        .filter(|w| !w.trim().is_empty())
        .map(|w| w.trim())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Decodes a `driverVersion`: NVIDIA packs 10.8.8.6 bits, Intel on Windows 18.14, everyone
/// else (Mesa, AMD, ...) like Vulkan's `VK_MAKE_VERSION` (10.10.12 bits).
pub fn decode_driver_version(vendor_id: u32, v: u32) -> String {
    match vendor_id {
        0x10DE => format!(
            "{}.{}.{}.{}",
            v >> 22,
            (v >> 14) & 0xff,
            (v >> 6) & 0xff,
            v & 0x3f
        ),
        0x8086 if cfg!(windows) => format!("{}.{}", v >> 14, v & 0x3fff),
        _ => format!("{}.{}.{}", v >> 22, (v >> 12) & 0x3ff, v & 0xfff),
    }
}

/// Serialises a Vulkan id as `0x` and hex digits (as the specification and vendors write them).
pub(crate) fn hex_u32<S: serde::Serializer>(v: &u32, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:#06x}"))
}

/// Serialises nanoseconds as seconds (every report's unit).
fn ns_as_s<S: serde::Serializer>(v: &f32, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_f64(f64::from(*v) * 1e-9)
}

/// The driver's ID and conformance version, when the device has driver properties (`have`);
/// empty strings when it does not.
fn driver_ids(have: bool, d: &vk::PhysicalDeviceDriverProperties) -> (String, String) {
    if have {
        (
            driver_id_name(d.driver_id),
            conformance(d.conformance_version),
        )
    } else {
        Default::default()
    }
}

/// `major.minor.subminor.patch` of a conformance version.
fn conformance(c: vk::ConformanceVersion) -> String {
    format!("{}.{}.{}.{}", c.major, c.minor, c.subminor, c.patch)
}

/// A `VkDriverId` by its name without `VK_DRIVER_ID_` (ash's spelling), its number when unnamed.
fn driver_id_name(id: vk::DriverId) -> String {
    let name = format!("{id:?}");
    if name.chars().all(|c| c.is_ascii_digit()) {
        format!("{}", id.as_raw())
    } else {
        name
    }
}

fn uuid_string(u: &[u8; 16]) -> String {
    let hex =
        |r: std::ops::Range<usize>| u[r].iter().map(|b| format!("{b:02x}")).collect::<String>();
    format!(
        "{}-{}-{}-{}-{}",
        hex(0..4),
        hex(4..6),
        hex(6..8),
        hex(8..10),
        hex(10..16)
    )
}

fn device_type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete-gpu",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated-gpu",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual-gpu",
        vk::PhysicalDeviceType::CPU => "cpu",
        _ => "other",
    }
}

/// Preference when no selector is given: discrete, integrated, virtual, CPU, other.
fn type_rank(t: &str) -> u8 {
    match t {
        "discrete-gpu" => 0,
        "integrated-gpu" => 1,
        "virtual-gpu" => 2,
        "cpu" => 3,
        _ => 4,
    }
}

fn c_chars(chars: &[std::ffi::c_char]) -> String {
    let bytes: Vec<u8> = chars
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// The compute queue family to use: a compute-only family (async compute) if there is one,
/// else the first family with compute.
fn pick_queue_family(families: &[vk::QueueFamilyProperties]) -> Option<u32> {
    let compute = |f: &vk::QueueFamilyProperties| {
        f.queue_count > 0 && f.queue_flags.contains(vk::QueueFlags::COMPUTE)
    };
    families
        .iter()
        .position(|f| compute(f) && !f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
        .or_else(|| families.iter().position(compute))
        .map(|i| i as u32)
}

fn has_device_extension(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    name: &CStr,
) -> Result<bool> {
    // SAFETY: `physical` was enumerated from `instance`, which is alive.
    let exts = unsafe { instance.enumerate_device_extension_properties(physical) }
        .vk("vkEnumerateDeviceExtensionProperties")?;
    Ok(exts
        .iter()
        .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name)))
}

/// Queries everything [`DeviceInfo`] holds. `queue_family` overrides the family the backend
/// would pick (for external devices).
pub(crate) fn query_info(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    index: usize,
    queue_family: Option<u32>,
) -> Result<DeviceInfo> {
    // SAFETY: `physical` was enumerated from `instance`, which is alive.
    let (props, features, memory, families) = unsafe {
        (
            instance.get_physical_device_properties(physical),
            instance.get_physical_device_features(physical),
            instance.get_physical_device_memory_properties(physical),
            instance.get_physical_device_queue_family_properties(physical),
        )
    };
    let device_api = props.api_version;
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut ids = vk::PhysicalDeviceIDProperties::default();
    let mut sizes = vk::PhysicalDeviceSubgroupSizeControlProperties::default();
    let mut have_driver = false;
    let mut have_sizes = false;
    if vk::api_version_minor(device_api) >= 1 || vk::api_version_major(device_api) > 1 {
        have_driver = vk::api_version_minor(device_api) >= 2
            || vk::api_version_major(device_api) > 1
            || has_device_extension(instance, physical, ash::khr::driver_properties::NAME)?;
        let mut props2 = vk::PhysicalDeviceProperties2::default()
            .push_next(&mut subgroup)
            .push_next(&mut ids);
        if have_driver {
            props2 = props2.push_next(&mut driver);
        }
        have_sizes = vk::api_version_minor(device_api) >= 3
            || vk::api_version_major(device_api) > 1
            || has_device_extension(instance, physical, ash::ext::subgroup_size_control::NAME)?;
        if have_sizes {
            props2 = props2.push_next(&mut sizes);
        }
        // SAFETY: the instance is Vulkan 1.1+ (checked at creation), the device is 1.1+ and
        // the chained structures are core 1.1 (subgroup, ids) or supported (driver: 1.2 or
        // the extension; subgroup sizes: 1.3 or the extension).
        unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    }
    let (driver_id, conformance_version) = driver_ids(have_driver, &driver);
    let family = queue_family.or_else(|| pick_queue_family(&families));
    let valid_bits = family
        .and_then(|f| families.get(f as usize))
        .map_or(0, |f| f.timestamp_valid_bits);
    let limits = &props.limits;
    let device_local_heap_bytes = memory
        .memory_heaps_as_slice()
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .sum();
    Ok(DeviceInfo {
        index,
        name: props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        device_type: device_type_name(props.device_type).to_string(),
        vendor_id: props.vendor_id,
        device_id: props.device_id,
        driver_name: if have_driver {
            c_chars(&driver.driver_name)
        } else {
            String::new()
        },
        driver_info: if have_driver {
            c_chars(&driver.driver_info)
        } else {
            String::new()
        },
        driver_id,
        conformance_version,
        driver_version_raw: props.driver_version,
        driver_version: decode_driver_version(props.vendor_id, props.driver_version),
        api_version: version_string(device_api),
        device_uuid: uuid_string(&ids.device_uuid),
        driver_uuid: uuid_string(&ids.driver_uuid),
        shader_float64: features.shader_float64 == vk::TRUE,
        shader_int64: features.shader_int64 == vk::TRUE,
        subgroup_size: subgroup.subgroup_size,
        subgroup_size_min: if have_sizes {
            sizes.min_subgroup_size
        } else {
            subgroup.subgroup_size
        },
        subgroup_size_max: if have_sizes {
            sizes.max_subgroup_size
        } else {
            subgroup.subgroup_size
        },
        subgroup_ballot: subgroup
            .supported_stages
            .contains(vk::ShaderStageFlags::COMPUTE)
            && subgroup
                .supported_operations
                .contains(vk::SubgroupFeatureFlags::BALLOT),
        queue_family: family,
        timestamps: valid_bits > 0,
        timestamp_compute_and_graphics: limits.timestamp_compute_and_graphics == vk::TRUE,
        timestamp_valid_bits: valid_bits,
        timestamp_period_ns: limits.timestamp_period,
        max_compute_work_group_size: limits.max_compute_work_group_size,
        max_compute_work_group_invocations: limits.max_compute_work_group_invocations,
        max_compute_work_group_count: limits.max_compute_work_group_count,
        max_storage_buffer_range: limits.max_storage_buffer_range,
        min_storage_buffer_offset_alignment: limits.min_storage_buffer_offset_alignment,
        device_local_heap_bytes,
    })
}

/// Enumerates the physical devices of an instance with their [`DeviceInfo`].
pub(crate) fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: the instance is alive.
    let physicals = unsafe { instance.enumerate_physical_devices() };
    let physicals = physicals.vk("vkEnumeratePhysicalDevices")?;
    physicals
        .into_iter()
        .enumerate()
        .map(|(i, p)| Ok((p, query_info(instance, p, i, None)?)))
        .collect()
}

/// Lists the Vulkan devices of this machine (creates and destroys a temporary instance).
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let instance = InstanceShared::create(false, &LiveObjects::default())?;
    Ok(enumerate(&instance.raw)?
        .into_iter()
        .map(|(_, info)| info)
        .collect())
}

/// Which device to render on.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum DeviceSelector {
    /// The device at this index of [`list_devices`].
    Index(usize),
    /// The first (best-ranked) device whose name contains this, case-insensitively.
    Name(String),
}

impl FromStr for DeviceSelector {
    type Err = String;

    /// A number selects by index, anything else by case-insensitive name substring.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let s = s.trim();
        if s.is_empty() {
            return Err("empty device selector (expected an index or part of a name)".into());
        }
        Ok(match s.parse::<usize>() {
            Ok(i) => DeviceSelector::Index(i),
            Err(_) => DeviceSelector::Name(s.to_string()),
        })
    }
}

impl std::fmt::Display for DeviceSelector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSelector::Index(i) => write!(f, "index {i}"),
            DeviceSelector::Name(n) => write!(f, "name or driver containing '{n}'"),
        }
    }
}

impl DeviceSelector {
    /// Whether a device matches.
    pub fn matches(&self, info: &DeviceInfo) -> bool {
        match self {
            DeviceSelector::Index(i) => info.index == *i,
            // The driver too: two lavapipes (Mesa 22.3 and 25.0) share one device name.
            DeviceSelector::Name(n) => format!("{} {}", info.name, info.driver())
                .to_lowercase()
                .contains(&n.to_lowercase()),
        }
    }
}

/// Picks a device: the best-ranked match of the selector, or the best-ranked device with a
/// compute queue when there is none.
pub(crate) fn select(
    devices: &[(vk::PhysicalDevice, DeviceInfo)],
    selector: Option<&DeviceSelector>,
) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
    if devices.is_empty() {
        return Err(GpuError::NoPhysicalDevice);
    }
    let candidates: Vec<&(vk::PhysicalDevice, DeviceInfo)> = devices
        .iter()
        .filter(|(_, d)| selector.is_none_or(|s| s.matches(d)))
        .collect();
    if candidates.is_empty() {
        let available = devices
            .iter()
            .map(|(_, d)| {
                format!(
                    "{}: {} ({}) [{}]",
                    d.index,
                    d.name,
                    d.driver(),
                    d.device_type
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        return Err(GpuError::NoMatchingDevice {
            selector: selector.map(|s| s.to_string()).unwrap_or_default(),
            available,
        });
    }
    let best = candidates
        .iter()
        .filter(|(_, d)| d.queue_family.is_some())
        .min_by_key(|(_, d)| type_rank(&d.device_type))
        .ok_or_else(|| GpuError::NoComputeQueue {
            device: candidates[0].1.name.clone(),
        })?;
    Ok((best.0, best.1.clone()))
}

/// Device features the context enabled (or, for an external device, was told are enabled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EnabledFeatures {
    /// `shaderFloat64` is enabled.
    pub shader_float64: bool,
    /// `shaderInt64` is enabled.
    pub shader_int64: bool,
}

/// A shader feature that kernels may need and that a device must both support and have
/// enabled ([`crate::gpu::Context::require`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceFeature {
    /// `shaderFloat64`: f64 kernels.
    ShaderFloat64,
    /// `shaderInt64`.
    ShaderInt64,
}

impl DeviceFeature {
    /// The Vulkan name of the feature, e.g. `shaderFloat64`.
    pub fn name(self) -> &'static str {
        match self {
            DeviceFeature::ShaderFloat64 => "shaderFloat64",
            DeviceFeature::ShaderInt64 => "shaderInt64",
        }
    }
}

/// Creates a logical device with one compute queue, enabling `shaderFloat64` and
/// `shaderInt64` where supported.
pub(crate) fn create_logical_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    info: &DeviceInfo,
) -> Result<(ash::Device, EnabledFeatures)> {
    let family = info.queue_family.ok_or_else(|| GpuError::NoComputeQueue {
        device: info.name.clone(),
    })?;
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    let enabled = EnabledFeatures {
        shader_float64: info.shader_float64,
        shader_int64: info.shader_int64,
    };
    let features = vk::PhysicalDeviceFeatures::default()
        .shader_float64(enabled.shader_float64)
        .shader_int64(enabled.shader_int64);
    let mut extensions = Vec::new();
    // A portability (e.g. MoltenVK) device requires this extension to be enabled.
    if has_device_extension(instance, physical, ash::khr::portability_subset::NAME)? {
        extensions.push(ash::khr::portability_subset::NAME.as_ptr());
    }
    let create = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_features(&features)
        .enabled_extension_names(&extensions);
    // SAFETY: `physical` belongs to `instance`; the queue family exists and supports compute;
    // only supported features and extensions are enabled; the create info outlives the call.
    let device = unsafe { instance.create_device(physical, &create, None) }.vk("vkCreateDevice")?;
    Ok((device, enabled))
}

/// The logical device, shared by every object made from it. On drop it drops the allocator
/// first, then (when it created the device) waits for the device and destroys it.
pub(crate) struct DeviceShared {
    /// The device.
    pub raw: ash::Device,
    /// Its physical device.
    pub physical: vk::PhysicalDevice,
    /// The compute queue. Locked for submission (queue access must be externally synchronised).
    pub queue: Mutex<vk::Queue>,
    /// Its family.
    pub queue_family: u32,
    /// What we know about the device.
    pub info: DeviceInfo,
    /// Enabled shader features.
    pub enabled: EnabledFeatures,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    /// `VK_EXT_debug_utils`' device functions, when the instance enabled the extension.
    names: Option<ash::ext::debug_utils::Device>,
    owned: bool,
    /// Object counters.
    pub live: LiveObjects,
    /// The instance, kept alive as long as the device.
    pub instance: Arc<InstanceShared>,
}

impl DeviceShared {
    /// Wraps a device, creating its allocator; `queue` is the (family, index) of the queue
    /// renders use. When the allocator cannot be created and `owned` is set, the device is
    /// destroyed before returning the error.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        instance: Arc<InstanceShared>,
        physical: vk::PhysicalDevice,
        raw: ash::Device,
        (queue_family, queue_index): (u32, u32),
        info: DeviceInfo,
        enabled: EnabledFeatures,
        owned: bool,
        live: &LiveObjects,
    ) -> Result<DeviceShared> {
        if owned {
            live.add(ObjectKind::Device);
        }
        let desc = AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        };
        let allocator = match Allocator::new(&desc) {
            Ok(a) => a,
            Err(source) => {
                if owned {
                    // SAFETY: the device was just created by us and nothing was made from it.
                    unsafe { raw.destroy_device(None) };
                    live.sub(ObjectKind::Device);
                }
                return Err(GpuError::Allocation {
                    what: "the allocator".into(),
                    source,
                });
            }
        };
        live.add(ObjectKind::Allocator);
        // SAFETY: the device was created with this queue (ours: queue 0 of the family; external:
        // the contract of `Context::from_external`).
        let queue = unsafe { raw.get_device_queue(queue_family, queue_index) };
        let names = instance
            .debug_utils
            .then(|| ash::ext::debug_utils::Device::new(&instance.raw, &raw));
        let shared = DeviceShared {
            raw,
            physical,
            queue: Mutex::new(queue),
            queue_family,
            info,
            enabled,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            names,
            owned,
            live: live.clone(),
            instance,
        };
        if owned {
            shared.name_object(shared.raw.handle(), "sdfmarch device");
        }
        shared.name_object(queue, "sdfmarch compute queue");
        Ok(shared)
    }

    /// Gives `object` (created from this device) a debug name through `VK_EXT_debug_utils`,
    /// shown by the validation layer's messages and by debuggers; nothing without the
    /// extension. A name that cannot be set is no error (names are for people).
    pub fn name_object<H: vk::Handle>(&self, object: H, name: &str) {
        let Some(names) = &self.names else {
            return;
        };
        let Ok(name) = std::ffi::CString::new(name) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(object)
            .object_name(&name);
        // SAFETY: the instance enabled VK_EXT_debug_utils (`names` exists only then), `object`
        // is a live handle of this device (the caller's contract: it was just created from it)
        // and the info with its name outlives the call.
        if unsafe { names.set_debug_utils_object_name(&info) }.is_ok() {
            self.live.add_named();
        }
    }

    /// The allocator (poisoning is ignored: the allocator stays consistent across a panic in
    /// our code, which never panics while holding it in the middle of an update).
    pub fn allocator(&self) -> MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `Ok` when `feature` is enabled on the device; else [`GpuError::FeatureNotEnabled`] when
    /// the physical device supports it, [`GpuError::MissingFeature`] when it does not.
    pub fn require(&self, feature: DeviceFeature) -> Result<()> {
        let (enabled, supported) = match feature {
            DeviceFeature::ShaderFloat64 => (self.enabled.shader_float64, self.info.shader_float64),
            DeviceFeature::ShaderInt64 => (self.enabled.shader_int64, self.info.shader_int64),
        };
        let device = self.info.name.clone();
        let feature = feature.name();
        match (enabled, supported) {
            (true, _) => Ok(()),
            (false, true) => Err(GpuError::FeatureNotEnabled { device, feature }),
            (false, false) => Err(GpuError::MissingFeature { device, feature }),
        }
    }

    /// The queue, locked.
    pub fn queue(&self) -> MutexGuard<'_, vk::Queue> {
        self.queue.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for DeviceShared {
    fn drop(&mut self) {
        // SAFETY: the allocator is dropped exactly once, here, and not used afterwards. Every
        // allocation was freed by its buffer (buffers hold an `Arc` to this struct). The
        // allocator frees its memory blocks, so this must happen before the device goes.
        unsafe { ManuallyDrop::drop(&mut self.allocator) };
        self.live.sub(ObjectKind::Allocator);
        if self.owned {
            // SAFETY: teardown: every object made from the device holds an `Arc` to this struct
            // and is already destroyed; waiting for idle first makes sure no work is pending.
            unsafe {
                // Nothing can be done about an error here (e.g. device lost): destroy anyway.
                let _ = self.raw.device_wait_idle();
                self.raw.destroy_device(None);
            }
            self.live.sub(ObjectKind::Device);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driver_versions_and_uuids() {
        // Mesa and most drivers: VK_MAKE_VERSION.
        assert_eq!(decode_driver_version(0x10005, 1), "0.0.1");
        assert_eq!(
            decode_driver_version(0x1002, (2 << 22) | (3 << 12) | 4),
            "2.3.4"
        );
        // NVIDIA 535.113.1.0
        let nv = (535 << 22) | (113 << 14) | (1 << 6);
        assert_eq!(decode_driver_version(0x10DE, nv), "535.113.1.0");
        let u: [u8; 16] = core::array::from_fn(|i| i as u8);
        assert_eq!(uuid_string(&u), "00010203-0405-0607-0809-0a0b0c0d0e0f");
    }

    #[test]
    fn selectors_parse() {
        assert_eq!("2".parse(), Ok(DeviceSelector::Index(2)));
        assert_eq!(
            " NVIDIA ".parse(),
            Ok(DeviceSelector::Name("NVIDIA".into()))
        );
        assert!("".parse::<DeviceSelector>().is_err());
    }
}
