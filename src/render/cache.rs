//! The kernel caches: what a compiled kernel holds, where its SPIR-V came from, the keys of the
//! in-memory caches and the files of the disk cache.

use serde::Serialize;

use super::{SoftBuiltins, Variant};
use crate::Precision;
use crate::codegen;

/// Where a kernel's SPIR-V came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum KernelSource {
    /// Generated and compiled with shaderc now.
    Compiled,
    /// The renderer's in-memory cache (an earlier render of the same scene in this process).
    Memory,
    /// The SPIR-V disk cache ([`super::VulkanRenderer::with_cache_dir`]): generated, then loaded
    /// instead of compiled.
    Disk,
}

/// A scene's kernel ready for the device: SPIR-V and the scene data it reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompiledKernel {
    /// The SPIR-V words.
    pub spirv: Vec<u32>,
    /// The scene data chunks ([`codegen::Kernel::data`]; empty when none).
    pub data: Vec<Vec<u8>>,
    /// The `pc.flags` it renders the scene with ([`codegen::runtime_flags`]).
    pub flags: u32,
}

/// File name of the saved Vulkan pipeline cache in a cache folder.
pub const PIPELINE_CACHE_FILE: &str = "pipeline-cache.bin";

/// Sub-folder of a cache folder holding SPIR-V, one `<hash>.spv` per kernel source.
pub const SPIRV_CACHE_DIR: &str = "spirv";

/// The disk cache key of a kernel: FNV-1a 64 of the crate version and the GLSL the compiler
/// sees (library expanded), so any change of the scene, codegen or library misses.
pub fn spirv_cache_key(kernel: &codegen::Kernel) -> u64 {
    crate::fnv::Fnv1a::new()
        .write(env!("CARGO_PKG_VERSION").as_bytes())
        .write(&[0])
        .write(kernel.expanded_source().as_bytes())
        .finish()
}

pub(super) type SpirvKey = (u64, Precision, Variant, SoftBuiltins);

/// A kernel's pipeline: the kernel and the workgroup size.
pub(super) type PipelineKey = (SpirvKey, [u32; 2]);
