//! The kernel caches: what a compiled kernel holds, where its SPIR-V came from, the keys of the
//! in-memory caches and the files of the disk cache.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{SoftBuiltins, Variant};
use crate::codegen;
use crate::files::sealed::{self, Key, Loaded};
use crate::gpu;
use crate::precision::Precision;

/// Where a kernel's SPIR-V came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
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

/// Sub-folder of a cache folder holding SPIR-V, one sealed `<key>.spv` per kernel source
/// ([`spirv_cache_key`], [`crate::files::sealed`]).
pub const SPIRV_CACHE_DIR: &str = "spirv";

/// Largest SPIR-V cache entry read (the largest kernels are a few MiB).
pub const MAX_SPIRV_BYTES: u64 = 256 << 20;

/// What determines a kernel's SPIR-V besides its source: the compiler and its options
/// ([`codegen::compile`]).
const COMPILER: &str = "shaderc glslang; Vulkan 1.1; optimisation: performance";

/// The disk cache key of a kernel: a SHA-256 over the crate version, the compiler and its
/// options, and the GLSL the compiler sees (library expanded, so the scene, its precision and
/// variant, the code generator and the library are all in it): any change misses.
pub fn spirv_cache_key(kernel: &codegen::Kernel) -> Key {
    sealed::key(&[
        b"sdfmarch SPIR-V",
        env!("CARGO_PKG_VERSION").as_bytes(),
        COMPILER.as_bytes(),
        kernel.expanded_source().as_bytes(),
    ])
}

/// The file of a kernel in a cache folder's [`SPIRV_CACHE_DIR`].
pub fn spirv_cache_file(dir: &Path, key: &Key) -> PathBuf {
    dir.join(SPIRV_CACHE_DIR)
        .join(format!("{}.spv", sealed::hex(key)))
}

/// A kernel's SPIR-V from a sealed cache file: `Ok(None)` when there is none, `Err(why)` when
/// the file cannot be trusted (damaged, another kernel's, not valid SPIR-V: it was deleted; or
/// unreadable).
pub(super) fn load_spirv(file: &Path, key: &Key) -> std::result::Result<Option<Vec<u32>>, String> {
    let damaged = |why: String| {
        let _ = std::fs::remove_file(file);
        Err(format!(
            "the kernel cache entry {} is damaged ({why}): deleted, the kernel is compiled anew",
            file.display()
        ))
    };
    match sealed::read(file, key, MAX_SPIRV_BYTES) {
        Loaded::Missing => Ok(None),
        Loaded::Unusable(e) => Err(format!(
            "cannot read the kernel cache entry ({e}): the kernel is compiled without it"
        )),
        Loaded::Damaged(why) => damaged(why.to_string()),
        Loaded::Valid(bytes) => {
            match gpu::spirv_words(&bytes).and_then(|w| gpu::validate_spirv(&w).map(|()| w)) {
                Ok(words) => Ok(Some(words)),
                Err(e) => damaged(e.to_string()),
            }
        }
    }
}

/// The in-memory key of a scene's kernel: the scene's SHA-256 ([`crate::scene::Scene::content_key`]),
/// precision, variant and software builtins.
pub(super) type SpirvKey = (Key, Precision, Variant, SoftBuiltins);

/// A kernel's pipeline: the kernel and the workgroup size.
pub(super) type PipelineKey = (SpirvKey, [u32; 2]);
