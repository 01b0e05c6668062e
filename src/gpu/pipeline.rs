//! Compute pipelines: SPIR-V checks, shader module, descriptor set layout (one storage buffer
//! at set 0, binding 0, and for kernels with scene data read-only ones from binding 1), pipeline
//! layout (the ABI's push constants), the compute pipeline with the workgroup size as
//! specialization constants, and the context's `VkPipelineCache`.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ash::vk;

use super::device::{DeviceFeature, DeviceInfo, DeviceShared};
use super::error::{GpuError, Result, VkContext};
use super::memory::ReadbackBuffer;
use super::object::Owned;
use crate::abi::{self, RecordLayout};
use crate::files::sealed::{self, Loaded};

/// A kernel's scene data chunks (chunk `c` bound at [`abi::SCENE_DATA_FIRST_BINDING`] + `c`),
/// shared: the kernel keeps them (its context's pipeline map compares them) without a copy.
pub type SceneData = Arc<[Vec<u8>]>;

/// A compiled compute kernel: a pipeline specialised for one workgroup size.
pub struct Kernel {
    pipeline: Owned<vk::Pipeline>,
    layout: Owned<vk::PipelineLayout>,
    set_layout: Owned<vk::DescriptorSetLayout>,
    workgroup: [u32; 2],
    record: RecordLayout,
    spirv: Box<[u32]>,
    spirv_hash: u64,
    creation_time: Duration,
    /// The scene data chunks (bound at [`abi::SCENE_DATA_FIRST_BINDING`]…), in one buffer at
    /// `data_ranges`, when the kernel has any.
    data: Option<ReadbackBuffer>,
    data_ranges: Vec<(u64, u64)>,
    data_chunks: SceneData,
    pub(crate) device: Arc<DeviceShared>,
}

impl std::fmt::Debug for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kernel")
            .field("workgroup", &self.workgroup)
            .field("spirv_words", &self.spirv.len())
            .field("spirv_hash", &format_args!("{:016x}", self.spirv_hash))
            .field("creation_time", &self.creation_time)
            .finish()
    }
}

impl Kernel {
    /// The workgroup size (local_size_x, local_size_y) the pipeline was specialised for.
    pub fn workgroup(&self) -> [u32; 2] {
        self.workgroup
    }

    /// The record the kernel writes per pixel, read from its SPIR-V (the output array's stride).
    pub fn record_layout(&self) -> RecordLayout {
        self.record
    }

    /// Time to create the shader module, layouts and pipeline (with the pipeline cache as it
    /// was then).
    pub fn creation_time(&self) -> Duration {
        self.creation_time
    }

    /// Hash of the SPIR-V words (the context's pipeline map is keyed on it and the workgroup).
    pub fn spirv_hash(&self) -> u64 {
        self.spirv_hash
    }

    /// Size of the SPIR-V in bytes.
    pub fn spirv_bytes(&self) -> usize {
        self.spirv.len() * 4
    }

    pub(crate) fn spirv(&self) -> &[u32] {
        &self.spirv
    }

    /// The scene data chunks the kernel was created with (empty when it has none).
    pub fn scene_data(&self) -> &SceneData {
        &self.data_chunks
    }

    /// The scene data buffer and the (offset, size) of each chunk in it.
    pub(crate) fn data_buffer(&self) -> Option<(vk::Buffer, &[(u64, u64)])> {
        self.data
            .as_ref()
            .map(|b| (b.raw(), self.data_ranges.as_slice()))
    }

    pub(crate) fn pipeline(&self) -> vk::Pipeline {
        self.pipeline.raw()
    }

    pub(crate) fn layout(&self) -> vk::PipelineLayout {
        self.layout.raw()
    }

    pub(crate) fn set_layout(&self) -> vk::DescriptorSetLayout {
        self.set_layout.raw()
    }
}

/// Hash of SPIR-V words (FNV-1a 64: stable across runs and Rust versions).
pub fn spirv_hash(spirv: &[u32]) -> u64 {
    let mut h = crate::fnv::Fnv1a::new();
    for w in spirv {
        h.write(&w.to_le_bytes());
    }
    h.finish()
}

/// Converts SPIR-V bytes (e.g. from `include_bytes!`) to words, checking length and magic.
pub fn spirv_words(bytes: &[u8]) -> Result<Vec<u32>> {
    if bytes.len() % 4 != 0 {
        return Err(GpuError::InvalidKernel(format!(
            "SPIR-V length {} is not a multiple of 4",
            bytes.len()
        )));
    }
    let words: Vec<u32> = bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    inspect_spirv(&words)?;
    Ok(words)
}

/// What the backend needs to know about a SPIR-V module.
#[derive(Debug, Default)]
pub(crate) struct SpirvFacts {
    /// Declares `OpCapability Float64`.
    pub float64: bool,
    /// Declares `OpCapability Int64`.
    pub int64: bool,
    /// Declares `OpCapability GroupNonUniformBallot`.
    pub ballot: bool,
    /// `SpecId` decorations.
    pub spec_ids: Vec<u32>,
    /// Has a GLCompute entry point named `main`.
    pub compute_main: bool,
    /// `Binding` decorations.
    pub bindings: Vec<u32>,
    /// The array stride of the output buffer (set 0, binding 0: a block whose first member is a
    /// runtime array of records), when the module declares one.
    pub record_stride: Option<u32>,
}

/// The ids the scan of [`inspect_spirv`] follows from the output buffer to its array stride.
#[derive(Default)]
struct OutputIds {
    /// (target, set) of `DescriptorSet` decorations; (target, binding) of `Binding` ones.
    sets: Vec<(u32, u32)>,
    bindings: Vec<(u32, u32)>,
    /// (array type, stride) of `ArrayStride` decorations.
    strides: Vec<(u32, u32)>,
    /// (variable, its pointer type); (pointer type, pointee); (struct, first member's type);
    /// runtime array types.
    variables: Vec<(u32, u32)>,
    pointers: Vec<(u32, u32)>,
    structs: Vec<(u32, u32)>,
    runtime_arrays: Vec<u32>,
}

impl OutputIds {
    /// The stride of the runtime array that starts the block at set 0, binding 0.
    fn record_stride(&self) -> Option<u32> {
        let find = |list: &[(u32, u32)], id: u32| list.iter().find(|(k, _)| *k == id).map(|p| p.1);
        let (var, _) = self.bindings.iter().find(|&&(v, b)| {
            b == 0 && find(&self.sets, v).unwrap_or(0) == 0 && find(&self.variables, v).is_some()
        })?;
        let pointee = find(&self.pointers, find(&self.variables, *var)?)?;
        let array = find(&self.structs, pointee)?;
        self.runtime_arrays
            .contains(&array)
            .then(|| find(&self.strides, array))
            .flatten()
    }
}

const SPIRV_MAGIC: u32 = 0x0723_0203;

/// Scans a SPIR-V module's instructions (capabilities, entry points, SpecId decorations).
pub(crate) fn inspect_spirv(words: &[u32]) -> Result<SpirvFacts> {
    let bad = |m: String| Err(GpuError::InvalidKernel(m));
    if words.len() < 5 {
        return bad(format!(
            "SPIR-V of {} words is shorter than its header",
            words.len()
        ));
    }
    if words[0] != SPIRV_MAGIC {
        return bad(format!(
            "not SPIR-V: magic {:#010x}, expected {SPIRV_MAGIC:#010x}",
            words[0]
        ));
    }
    let mut facts = SpirvFacts::default();
    let mut ids = OutputIds::default();
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        let op = words[i] & 0xffff;
        if count == 0 || i + count > words.len() {
            return bad(format!("SPIR-V instruction at word {i} is truncated"));
        }
        let ins = &words[i..i + count];
        match op {
            // OpCapability
            17 if count >= 2 => match ins[1] {
                10 => facts.float64 = true,
                11 => facts.int64 = true,
                64 => facts.ballot = true,
                _ => {}
            },
            // OpEntryPoint: model, id, literal name
            15 if count >= 4 && ins[1] == 5 => {
                let name: Vec<u8> = ins[3..]
                    .iter()
                    .flat_map(|w| w.to_le_bytes())
                    .take_while(|&b| b != 0)
                    .collect();
                facts.compute_main |= name == b"main";
            }
            // OpDecorate target SpecId n
            71 if count >= 4 && ins[2] == 1 => facts.spec_ids.push(ins[3]),
            // OpDecorate target Binding n
            71 if count >= 4 && ins[2] == 33 => {
                facts.bindings.push(ins[3]);
                ids.bindings.push((ins[1], ins[3]));
            }
            // OpDecorate target DescriptorSet n / ArrayStride n
            71 if count >= 4 && ins[2] == 34 => ids.sets.push((ins[1], ins[3])),
            71 if count >= 4 && ins[2] == 6 => ids.strides.push((ins[1], ins[3])),
            // OpTypeRuntimeArray result element; OpTypeStruct result member…;
            // OpTypePointer result class type; OpVariable type result class
            29 if count >= 3 => ids.runtime_arrays.push(ins[1]),
            30 if count >= 3 => ids.structs.push((ins[1], ins[2])),
            32 if count >= 4 => ids.pointers.push((ins[1], ins[3])),
            59 if count >= 4 => ids.variables.push((ins[2], ins[1])),
            _ => {}
        }
        i += count;
    }
    facts.record_stride = ids.record_stride();
    Ok(facts)
}

/// Checks a workgroup against the device limits: non-zero, within
/// `maxComputeWorkGroupSize[0/1]` and `maxComputeWorkGroupInvocations`.
pub fn validate_workgroup(info: &DeviceInfo, workgroup: [u32; 2]) -> Result<()> {
    let [x, y] = workgroup;
    let err = |reason: String| Err(GpuError::InvalidWorkgroup { workgroup, reason });
    if x == 0 || y == 0 {
        return err("width and height must be at least 1".into());
    }
    let max = info.max_compute_work_group_size;
    if x > max[0] {
        return err(format!(
            "width {x} exceeds maxComputeWorkGroupSize[0] = {} of '{}'",
            max[0], info.name
        ));
    }
    if y > max[1] {
        return err(format!(
            "height {y} exceeds maxComputeWorkGroupSize[1] = {} of '{}'",
            max[1], info.name
        ));
    }
    let n = u64::from(x) * u64::from(y);
    if n > u64::from(info.max_compute_work_group_invocations) {
        return err(format!(
            "{x}×{y} = {n} invocations exceeds maxComputeWorkGroupInvocations = {} of '{}'",
            info.max_compute_work_group_invocations, info.name
        ));
    }
    Ok(())
}

/// Creates a kernel; each chunk of `data` is uploaded (into one buffer) and bound as a read-only
/// storage buffer at [`abi::SCENE_DATA_FIRST_BINDING`] + its index. Everything is checked (workgroup,
/// SPIR-V, features, scene data) before any Vulkan object is created.
pub(crate) fn create_kernel(
    device: &Arc<DeviceShared>,
    cache: vk::PipelineCache,
    spirv: &[u32],
    workgroup: [u32; 2],
    data: &SceneData,
) -> Result<Kernel> {
    let record = check_kernel(device, spirv, workgroup, data)?;
    let chunks = data.len() as u32;
    let start = Instant::now();
    // The scene data is uploaded on a thread of its own while the driver makes the pipeline
    // (megabytes of a large scene's culling structures: fresh pages, a copy), so a kernel with
    // scene data is ready in the longer of the two, not their sum.
    let (uploaded, made) = std::thread::scope(|s| {
        let upload = (!data.is_empty()).then(|| s.spawn(|| upload_scene_data(device, data)));
        let made = create_module_and_pipeline(device, cache, spirv, chunks, workgroup);
        let uploaded = upload.map(|t| t.join().expect("the scene data upload does not panic"));
        (uploaded, made)
    });
    let (data_buffer, chunk_ranges) = match uploaded.transpose()? {
        Some((buffer, ranges)) => (Some(buffer), ranges),
        None => (None, Vec::new()),
    };
    let (pipeline, layout, set_layout) = made?;
    let data_chunks = data.clone();
    Ok(Kernel {
        pipeline,
        layout,
        set_layout,
        workgroup,
        record,
        spirv: spirv.into(),
        spirv_hash: spirv_hash(spirv),
        creation_time: start.elapsed(),
        data: data_buffer,
        data_ranges: chunk_ranges,
        data_chunks,
        device: device.clone(),
    })
}

/// Uploads every chunk of `data` into one buffer, each at an offset aligned to 256 (the largest
/// minStorageBufferOffsetAlignment allowed): the buffer and each chunk's (offset, length).
fn upload_scene_data(
    device: &Arc<DeviceShared>,
    data: &SceneData,
) -> Result<(ReadbackBuffer, Vec<(u64, u64)>)> {
    let mut chunk_ranges = Vec::with_capacity(data.len());
    let mut packed = Vec::new();
    for c in data.iter() {
        let offset = (packed.len() as u64).next_multiple_of(256);
        chunk_ranges.push((offset, c.len() as u64));
        if data.len() > 1 {
            packed.resize(offset as usize, 0);
            packed.extend_from_slice(c);
        }
    }
    // One chunk (any scene below 128 MiB of data) is uploaded as it is, not packed first.
    let upload: &[u8] = match &data[..] {
        [one] => one,
        _ => &packed,
    };
    let buffer = ReadbackBuffer::upload(device, upload, "sdfmarch scene data")?;
    Ok((buffer, chunk_ranges))
}

/// The shader module of `spirv`, the layouts for `chunks` scene data buffers and the pipeline
/// specialised for `workgroup` (the module is destroyed once the pipeline exists).
fn create_module_and_pipeline(
    device: &Arc<DeviceShared>,
    cache: vk::PipelineCache,
    spirv: &[u32],
    chunks: u32,
    workgroup: [u32; 2],
) -> Result<(
    Owned<vk::Pipeline>,
    Owned<vk::PipelineLayout>,
    Owned<vk::DescriptorSetLayout>,
)> {
    let d = &device.raw;
    let module_info = vk::ShaderModuleCreateInfo::default().code(spirv);
    // SAFETY: the code is SPIR-V that passed SPIRV-Tools' validator and outlives the call.
    let module = unsafe { d.create_shader_module(&module_info, None) };
    let module = Owned::new(device, module.vk("vkCreateShaderModule")?);
    let (set_layout, layout) = create_layouts(device, chunks)?;
    let pipeline = create_pipeline(device, cache, &module, &layout, workgroup)?;
    Ok((Owned::new(device, pipeline), layout, set_layout))
}

/// Checks a kernel before any Vulkan object is made: the workgroup, the SPIR-V's entry point and
/// workgroup specialization constants, the features it uses, its bindings and the scene data
/// against the device's limits.
fn check_kernel(
    device: &Arc<DeviceShared>,
    spirv: &[u32],
    workgroup: [u32; 2],
    data: &[Vec<u8>],
) -> Result<RecordLayout> {
    validate_workgroup(&device.info, workgroup)?;
    let facts = inspect_spirv(spirv)?;
    super::spirv_val::validate_spirv(spirv)?;
    if !facts.compute_main {
        return Err(GpuError::InvalidKernel(
            "no GLCompute entry point named `main`".into(),
        ));
    }
    for id in [abi::SPEC_LOCAL_SIZE_X, abi::SPEC_LOCAL_SIZE_Y] {
        if !facts.spec_ids.contains(&id) {
            return Err(GpuError::InvalidKernel(format!(
                "no specialization constant with id {id}: the kernel must declare \
                 `layout(local_size_x_id = {}, local_size_y_id = {}) in;`",
                abi::SPEC_LOCAL_SIZE_X,
                abi::SPEC_LOCAL_SIZE_Y
            )));
        }
    }
    if facts.float64 {
        device.require(DeviceFeature::ShaderFloat64)?;
    }
    if facts.int64 {
        device.require(DeviceFeature::ShaderInt64)?;
    }
    if facts.ballot && !device.info.subgroup_ballot {
        return Err(GpuError::MissingFeature {
            device: device.info.name.clone(),
            feature: "subgroup ballot operations in compute shaders",
        });
    }

    // SAFETY: the physical device belongs to the live instance.
    let limits = unsafe {
        device
            .instance
            .raw
            .get_physical_device_properties(device.physical)
    }
    .limits;
    let chunks = data.len() as u32;
    if let Some(b) = facts.bindings.iter().find(|&&b| b > chunks) {
        return Err(GpuError::InvalidKernel(format!(
            "the kernel declares binding {b} but {chunks} chunks of scene data were given \
             (Context::pipeline_with_data; chunk c is bound at {} + c)",
            abi::SCENE_DATA_FIRST_BINDING
        )));
    }
    let record = facts
        .record_stride
        .and_then(|s| RecordLayout::of_stride(u64::from(s)))
        .ok_or_else(|| {
            GpuError::InvalidKernel(format!(
                "the output buffer (set 0, binding 0) must be a runtime array of {}-byte \
                 PixelRecords or {}-byte ColourRecords (src/abi.rs); {}",
                abi::PIXEL_RECORD_BYTES,
                abi::COLOUR_RECORD_BYTES,
                match facts.record_stride {
                    Some(s) => format!("its array stride is {s} bytes"),
                    None => "the module declares no such array".into(),
                }
            ))
        })?;
    if chunks + 1 > limits.max_per_stage_descriptor_storage_buffers {
        return Err(GpuError::InvalidKernel(format!(
            "{chunks} chunks of scene data and the output exceed \
             maxPerStageDescriptorStorageBuffers = {} of '{}'",
            limits.max_per_stage_descriptor_storage_buffers, device.info.name
        )));
    }
    if let Some(big) = data
        .iter()
        .find(|c| c.len() as u64 > u64::from(limits.max_storage_buffer_range) || c.is_empty())
    {
        return Err(GpuError::InvalidKernel(format!(
            "a scene data chunk of {} bytes is empty or exceeds maxStorageBufferRange = {} of '{}'",
            big.len(),
            limits.max_storage_buffer_range,
            device.info.name
        )));
    }
    Ok(record)
}

/// The descriptor set layout (the output at binding 0, `chunks` scene data buffers after it) and
/// the pipeline layout (with the push constants).
fn create_layouts(
    device: &Arc<DeviceShared>,
    chunks: u32,
) -> Result<(Owned<vk::DescriptorSetLayout>, Owned<vk::PipelineLayout>)> {
    let d = &device.raw;
    let mut bindings = vec![
        vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER_DYNAMIC)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::COMPUTE),
    ];
    for c in 0..chunks {
        bindings.push(
            vk::DescriptorSetLayoutBinding::default()
                .binding(abi::SCENE_DATA_FIRST_BINDING + c)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE),
        );
    }
    // SAFETY: valid create info that outlives the call.
    let set_layout = unsafe {
        d.create_descriptor_set_layout(
            &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
            None,
        )
    }
    .vk("vkCreateDescriptorSetLayout")?;
    let set_layout = Owned::new(device, set_layout);

    let set_layouts = [set_layout.raw()];
    let ranges = [vk::PushConstantRange::default()
        .stage_flags(vk::ShaderStageFlags::COMPUTE)
        .offset(0)
        .size(abi::PUSH_CONSTANT_BYTES)];
    // SAFETY: valid create info; the push constant size (32) is below the guaranteed 128.
    let layout = unsafe {
        d.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default()
                .set_layouts(&set_layouts)
                .push_constant_ranges(&ranges),
            None,
        )
    }
    .vk("vkCreatePipelineLayout")?;
    let layout = Owned::new(device, layout);

    Ok((set_layout, layout))
}

/// The compute pipeline of a module, specialised for the workgroup size.
fn create_pipeline(
    device: &Arc<DeviceShared>,
    cache: vk::PipelineCache,
    module: &Owned<vk::ShaderModule>,
    layout: &Owned<vk::PipelineLayout>,
    workgroup: [u32; 2],
) -> Result<vk::Pipeline> {
    let d = &device.raw;
    let entries = [
        vk::SpecializationMapEntry {
            constant_id: abi::SPEC_LOCAL_SIZE_X,
            offset: 0,
            size: 4,
        },
        vk::SpecializationMapEntry {
            constant_id: abi::SPEC_LOCAL_SIZE_Y,
            offset: 4,
            size: 4,
        },
    ];
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&workgroup[0].to_ne_bytes());
    data[4..].copy_from_slice(&workgroup[1].to_ne_bytes());
    let spec = vk::SpecializationInfo::default()
        .map_entries(&entries)
        .data(&data);
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module.raw())
        .name(c"main")
        .specialization_info(&spec);
    let info = vk::ComputePipelineCreateInfo::default()
        .stage(stage)
        .layout(layout.raw());
    // SAFETY: module, layout and cache are live objects of this device; the workgroup was
    // checked against the device limits; the create info outlives the call.
    let pipelines = unsafe { d.create_compute_pipelines(cache, &[info], None) };
    let pipelines = pipelines.map_err(|(_, result)| GpuError::Vk {
        call: "vkCreateComputePipelines",
        result,
    })?;
    Ok(pipelines[0])
}

/// The context's pipeline cache, optionally primed from a file.
pub(crate) struct PipelineCache {
    raw: Owned<vk::PipelineCache>,
    /// The key its file is sealed under ([`crate::files::sealed`]): this device and driver.
    key: sealed::Key,
    /// Bytes of initial data accepted from the file.
    pub loaded_bytes: usize,
    /// Why the file's data was not used, if it was not.
    pub rejected: Option<String>,
    /// A problem worth a warning: the file was damaged (cut, altered, not a cache file: it was
    /// deleted) or cannot be read (a folder, no permission). Another device's file is not one.
    pub problem: Option<String>,
    /// The file this cache knows the contents of (it was loaded from it or last wrote it) and
    /// the SHA-256 of those contents ([`sealed::key`]): a save of the same data to it writes
    /// nothing.
    on_disk: Mutex<Option<(PathBuf, sealed::Key)>>,
}

/// Checks a pipeline cache header (`VkPipelineCacheHeaderVersionOne`) against the device.
fn check_cache_header(data: &[u8], props: &vk::PhysicalDeviceProperties) -> Option<String> {
    if data.len() < 32 {
        return Some(format!(
            "{} bytes is shorter than a cache header",
            data.len()
        ));
    }
    let word = |i: usize| u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    if word(0) < 32 {
        return Some(format!("header length {} < 32", word(0)));
    }
    if word(4) != vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32 {
        return Some(format!("unknown header version {}", word(4)));
    }
    if word(8) != props.vendor_id || word(12) != props.device_id {
        return Some(format!(
            "made for vendor {:#x} device {:#x}, this is vendor {:#x} device {:#x}",
            word(8),
            word(12),
            props.vendor_id,
            props.device_id
        ));
    }
    if data[16..32] != props.pipeline_cache_uuid {
        return Some("pipeline cache UUID differs (other driver version)".into());
    }
    None
}

/// Largest pipeline cache file read (a cache of this project's kernels is a few MiB).
const MAX_PIPELINE_CACHE_BYTES: u64 = 1 << 30;

/// The key a device's pipeline cache file is sealed under: vendor, device, driver version and
/// pipeline cache UUID.
fn cache_key(props: &vk::PhysicalDeviceProperties) -> sealed::Key {
    sealed::key(&[
        b"sdfmarch pipeline cache",
        &props.vendor_id.to_le_bytes(),
        &props.device_id.to_le_bytes(),
        &props.driver_version.to_le_bytes(),
        &props.pipeline_cache_uuid,
    ])
}

impl PipelineCache {
    /// Creates the cache, with the contents of `path` when it is a sealed file made for this
    /// device. A file that cannot be used (a folder, unreadable, another device's, another
    /// sealed-file format version's) is `rejected`, said why, and the cache starts empty; a
    /// damaged one is also deleted. Never fails because of the file.
    pub fn new(device: &Arc<DeviceShared>, path: Option<&Path>) -> Result<PipelineCache> {
        // SAFETY: the physical device belongs to the live instance.
        let props = unsafe {
            device
                .instance
                .raw
                .get_physical_device_properties(device.physical)
        };
        let key = cache_key(&props);
        let mut initial = Vec::new();
        let mut rejected = None;
        let mut problem = None;
        let mut on_disk = None;
        if let Some(path) = path {
            match sealed::read(path, &key, MAX_PIPELINE_CACHE_BYTES) {
                Loaded::Missing => {}
                Loaded::Valid(data) => match check_cache_header(&data, &props) {
                    None => {
                        on_disk = Some((path.to_path_buf(), sealed::key(&[&data])));
                        initial = data;
                    }
                    Some(why) => rejected = Some(why),
                },
                Loaded::Damaged(sealed::SealError::OtherKey(k)) => {
                    rejected = Some(format!("made for another device or driver (key {k}…)"));
                }
                // Written by an sdfmarch of another sealed-file format: not damage, replaced.
                Loaded::Damaged(sealed::SealError::Version(v)) => {
                    rejected = Some(format!("written in the sealed-file format version {v}"));
                }
                Loaded::Damaged(why) => {
                    let _ = std::fs::remove_file(path);
                    problem = Some(format!(
                        "the pipeline cache {} is damaged ({why}): deleted, it is rebuilt",
                        path.display()
                    ));
                }
                Loaded::Unusable(e) => {
                    problem = Some(format!(
                        "cannot use the pipeline cache: {e}; pipelines are created without it"
                    ));
                }
            }
        }
        let info = vk::PipelineCacheCreateInfo::default().initial_data(&initial);
        // SAFETY: the initial data passed its checksum and has a header matching this device
        // (checked above) and outlives the call; implementations also validate it themselves.
        let raw = unsafe { device.raw.create_pipeline_cache(&info, None) };
        let raw = raw.vk("vkCreatePipelineCache")?;
        Ok(PipelineCache {
            raw: Owned::new(device, raw),
            key,
            loaded_bytes: initial.len(),
            rejected: rejected.or_else(|| problem.clone()),
            problem,
            on_disk: Mutex::new(on_disk),
        })
    }

    /// The raw cache.
    pub fn raw(&self) -> vk::PipelineCache {
        self.raw.raw()
    }

    /// Writes the cache data to `path`, sealed under this device's key, atomically (a private
    /// temporary renamed into place: concurrent savers never share a temporary) — unless `path`
    /// holds that data already (this cache was loaded from it, or wrote it, and the driver
    /// added nothing since: a driver whose pipeline cache stays empty, such as lavapipe, or
    /// pipelines it had cached). Returns the data's size in bytes and whether it was written.
    pub fn save(&self, device: &DeviceShared, path: &Path) -> Result<(usize, bool)> {
        // SAFETY: the cache is a live object of this device; pipeline creation that writes it
        // is externally synchronised by the context's pipeline map lock.
        let data = unsafe { device.raw.get_pipeline_cache_data(self.raw()) }
            .vk("vkGetPipelineCacheData")?;
        let sum = sealed::key(&[&data]);
        let mut on_disk = self.on_disk.lock().unwrap_or_else(|e| e.into_inner());
        if on_disk
            .as_ref()
            .is_some_and(|(p, d)| p == path && *d == sum)
        {
            return Ok((data.len(), false));
        }
        sealed::write(path, &self.key, &data).map_err(|e| GpuError::PipelineCacheIo {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })?;
        *on_disk = Some((path.to_path_buf(), sum));
        Ok((data.len(), true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spirv_scan_finds_capabilities_entry_and_spec_ids() {
        let mut w = vec![SPIRV_MAGIC, 0x0001_0300, 0, 100, 0];
        w.extend([(2 << 16) | 17, 1]); // OpCapability Shader
        w.extend([(2 << 16) | 17, 10]); // OpCapability Float64
        // OpEntryPoint GLCompute %4 "main"
        w.extend([(5 << 16) | 15, 5, 4, u32::from_le_bytes(*b"main"), 0]);
        w.extend([(4 << 16) | 71, 7, 1, 0]); // OpDecorate %7 SpecId 0
        w.extend([(4 << 16) | 71, 8, 1, 1]); // OpDecorate %8 SpecId 1
        let f = inspect_spirv(&w).unwrap();
        assert!(f.float64 && !f.int64 && f.compute_main);
        assert_eq!(f.spec_ids, vec![0, 1]);
        let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(spirv_words(&bytes).unwrap(), w);
        assert!(spirv_words(&bytes[1..]).is_err());
        let mut truncated = w.clone();
        truncated.push((9 << 16) | 17);
        assert!(inspect_spirv(&truncated).is_err());
        assert!(inspect_spirv(&[0xdead_beef; 5]).is_err());
    }
}
