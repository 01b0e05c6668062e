//! The kernel caches: what a compiled kernel holds, where its SPIR-V came from, the keys of the
//! in-memory caches and the files of the disk cache.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{SoftBuiltins, Variant};
use crate::abi::RecordLayout;
use crate::files::sealed::{self, Key, Loaded};
use crate::gpu;
use crate::precision::Precision;

/// Where a kernel's SPIR-V came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelSource {
    /// Generated and compiled with shaderc now.
    Compiled,
    /// The renderer's in-memory cache (an earlier render of the same scene in this process).
    Memory,
    /// The kernel disk cache ([`super::VulkanRenderer::with_cache_dir`]): SPIR-V and scene data
    /// loaded, nothing planned, generated or compiled.
    Disk,
}

/// A scene's kernel ready for the device: SPIR-V and the scene data it reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompiledKernel {
    /// The SPIR-V words.
    pub spirv: Vec<u32>,
    /// The scene data chunks ([`crate::codegen::Kernel::data`]; empty when none).
    pub data: gpu::SceneData,
    /// The `pc.flags` it renders the scene with ([`crate::codegen::runtime_flags`]).
    pub flags: u32,
}

/// File name of the saved Vulkan pipeline cache in a cache folder.
pub const PIPELINE_CACHE_FILE: &str = "pipeline-cache.bin";

/// Sub-folder of a cache folder holding the compiled kernels, one sealed `<key>.spv` per
/// (scene, precision, variant, software builtins) ([`kernel_cache_key`],
/// [`crate::files::sealed`]): each holds the kernel's SPIR-V, its scene data (the culling
/// structures of the plan: BVHs, cell lists) and its run-time flags ([`CompiledKernel`]), so a
/// later process renders the scene without generating, planning or compiling anything.
pub const SPIRV_CACHE_DIR: &str = "spirv";

/// Largest kernel cache entry read: the SPIR-V (a few MiB at most) and the scene data (at most
/// [`crate::abi::SCENE_DATA_MAX_CHUNKS`] chunks of [`crate::abi::SCENE_DATA_CHUNK_BYTES`]).
pub const MAX_KERNEL_ENTRY_BYTES: u64 =
    (256 << 20) + crate::abi::SCENE_DATA_MAX_CHUNKS as u64 * crate::abi::SCENE_DATA_CHUNK_BYTES;

/// What determines a kernel's SPIR-V besides its source: the compiler and its options
/// ([`crate::codegen::compile`]).
const COMPILER: &str = "shaderc glslang; Vulkan 1.1; optimisation: performance";

/// The first bytes of a kernel cache entry's payload, and its layout's version.
const ENTRY_MAGIC: &[u8; 8] = b"SDFMKRN1";

/// The disk cache key of a scene's kernel: a SHA-256 over the crate version, the build's
/// fingerprint of the sources kernels are made from (`SDFMARCH_BUILD_ID`, written by
/// `build.rs` from every file of `src/` and `shaders/lib/`: the code generator, the plan and
/// the library), the compiler and its options, the scene's content key
/// ([`crate::scene::Scene::content_key`]), the precision, the variant, the software
/// builtins and the record the kernel writes: any change misses. Computed without generating the kernel, so a hit skips the
/// plan, the code generator and shaderc.
pub fn kernel_cache_key(key: &SpirvKey) -> Key {
    let (scene, precision, variant, soft, record) = key;
    let precision = precision.to_string();
    sealed::key(&[
        b"sdfmarch kernel",
        env!("CARGO_PKG_VERSION").as_bytes(),
        env!("SDFMARCH_BUILD_ID").as_bytes(),
        COMPILER.as_bytes(),
        scene,
        precision.as_bytes(),
        variant.name().as_bytes(),
        soft.name().as_bytes(),
        record.name().as_bytes(),
    ])
}

/// The file of a kernel in a cache folder's [`SPIRV_CACHE_DIR`].
pub fn kernel_cache_file(dir: &Path, key: &Key) -> PathBuf {
    dir.join(SPIRV_CACHE_DIR)
        .join(format!("{}.spv", sealed::hex(key)))
}

/// A kernel as a cache entry's payload: [`ENTRY_MAGIC`], the flags (u32), the SPIR-V's word
/// count (u64) and words, the number of scene data chunks (u64), then each chunk's length (u64)
/// and bytes; little-endian.
pub(super) fn encode_kernel(k: &CompiledKernel) -> Vec<u8> {
    let data: usize = k.data.iter().map(|c| 8 + c.len()).sum();
    let mut out = Vec::with_capacity(ENTRY_MAGIC.len() + 20 + 4 * k.spirv.len() + data);
    out.extend_from_slice(ENTRY_MAGIC);
    out.extend_from_slice(&k.flags.to_le_bytes());
    out.extend_from_slice(&(k.spirv.len() as u64).to_le_bytes());
    for w in &k.spirv {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&(k.data.len() as u64).to_le_bytes());
    for c in k.data.iter() {
        out.extend_from_slice(&(c.len() as u64).to_le_bytes());
        out.extend_from_slice(c);
    }
    out
}

/// The kernel of a payload written by [`encode_kernel`], its SPIR-V validated
/// ([`gpu::validate_spirv`]); `Err(why)` for anything else. The last scene data chunk (the only
/// one of a scene with less than [`crate::abi::SCENE_DATA_CHUNK_BYTES`] of data) is the
/// payload's own buffer, its bytes moved to the front: no second buffer of its size is made.
pub(super) fn decode_kernel(mut bytes: Vec<u8>) -> std::result::Result<CompiledKernel, String> {
    let mut r = Reader {
        bytes: &bytes,
        at: 0,
    };
    if r.take(ENTRY_MAGIC.len())? != ENTRY_MAGIC {
        return Err("it is not a kernel entry of this version".into());
    }
    let flags = u32::from_le_bytes(r.take(4)?.try_into().expect("4 bytes"));
    let words = r.len(4)?;
    let spirv = gpu::spirv_words(r.take(words * 4)?).map_err(|e| e.to_string())?;
    gpu::validate_spirv(&spirv).map_err(|e| e.to_string())?;
    let chunks = r.len(8)?;
    if chunks > crate::abi::SCENE_DATA_MAX_CHUNKS as usize {
        return Err(format!("it names {chunks} scene data chunks"));
    }
    let mut spans = Vec::with_capacity(chunks);
    for _ in 0..chunks {
        let n = r.len(1)?;
        let at = r.at;
        r.take(n)?;
        spans.push(at..at + n);
    }
    if r.at != bytes.len() {
        return Err(format!("{} bytes after the kernel", bytes.len() - r.at));
    }
    let mut data: Vec<Vec<u8>> = Vec::with_capacity(chunks);
    if let Some((last, rest)) = spans.split_last() {
        data.extend(rest.iter().map(|s| bytes[s.clone()].to_vec()));
        bytes.drain(..last.start);
        data.push(bytes);
    }
    Ok(CompiledKernel {
        spirv,
        data: data.into(),
        flags,
    })
}

/// Reads a payload front to back, every read checked against its end.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> std::result::Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                format!(
                    "it ends at byte {} where {n} more were expected at {}",
                    self.bytes.len(),
                    self.at
                )
            })?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    /// A u64 count of items of `unit` bytes, refused when they cannot be in what is left.
    fn len(&mut self, unit: usize) -> std::result::Result<usize, String> {
        let n = u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        let left = (self.bytes.len() - self.at) as u64;
        if n.checked_mul(unit as u64).is_none_or(|b| b > left) {
            return Err(format!(
                "it counts {n} items of {unit} bytes in {left} bytes"
            ));
        }
        Ok(n as usize)
    }
}

/// A kernel from a sealed cache file: `Ok(None)` when there is none, `Err(why)` when the file
/// cannot be trusted (damaged, another kernel's, not valid SPIR-V: it was deleted; or
/// unreadable).
pub(super) fn load_kernel(
    file: &Path,
    key: &Key,
) -> std::result::Result<Option<CompiledKernel>, String> {
    let damaged = |why: String| {
        let _ = std::fs::remove_file(file);
        Err(format!(
            "the kernel cache entry {} is damaged ({why}): deleted, the kernel is compiled anew",
            file.display()
        ))
    };
    match sealed::read(file, key, MAX_KERNEL_ENTRY_BYTES) {
        Loaded::Missing => Ok(None),
        Loaded::Unusable(e) => Err(format!(
            "cannot read the kernel cache entry ({e}): the kernel is compiled without it"
        )),
        Loaded::Damaged(why) => damaged(why.to_string()),
        Loaded::Valid(bytes) => match decode_kernel(bytes) {
            Ok(k) => Ok(Some(k)),
            Err(why) => damaged(why),
        },
    }
}

/// The in-memory key of a scene's kernel: the scene's SHA-256 ([`crate::scene::Scene::content_key`]),
/// precision, variant, software builtins and the record the kernel writes.
pub(super) type SpirvKey = (Key, Precision, Variant, SoftBuiltins, RecordLayout);

/// A kernel's pipeline: the kernel and the workgroup size.
pub(super) type PipelineKey = (SpirvKey, [u32; 2]);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn seed_kernel(chunks: Vec<Vec<u8>>) -> CompiledKernel {
        let scene = Scene::seed();
        let k = crate::codegen::generate(
            &scene,
            &scene.analyse(),
            Precision::F32,
            Variant::Specialised,
        );
        CompiledKernel {
            spirv: crate::codegen::compile(&k).unwrap(),
            data: chunks.into(),
            flags: 0b1011,
        }
    }

    #[test]
    fn a_kernel_entry_round_trips_and_anything_else_is_refused() {
        let k = seed_kernel(vec![vec![1, 2, 3], vec![], vec![9; 1000]]);
        let bytes = encode_kernel(&k);
        assert_eq!(decode_kernel(bytes.clone()).unwrap(), k);
        let none = seed_kernel(Vec::new());
        assert_eq!(decode_kernel(encode_kernel(&none)).unwrap(), none);
        // Cut anywhere, or one byte more: refused, never a panic.
        for n in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
            assert!(decode_kernel(bytes[..n].to_vec()).is_err(), "cut at {n}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(
            decode_kernel(longer)
                .unwrap_err()
                .contains("after the kernel")
        );
        // A count beyond what the entry holds, and more chunks than a kernel binds.
        let mut huge = bytes.clone();
        huge[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode_kernel(huge).is_err());
        let many = seed_kernel(vec![Vec::new(); 4]);
        assert!(
            decode_kernel(encode_kernel(&many))
                .unwrap_err()
                .contains("4 scene data chunks")
        );
        let mut other = bytes;
        other[..8].copy_from_slice(b"SDFMKRN0");
        assert!(decode_kernel(other).is_err());
    }

    #[test]
    fn the_disk_key_changes_with_everything_that_makes_the_kernel() {
        let scene = Scene::seed().content_key();
        let base = (
            scene,
            Precision::F32,
            Variant::Specialised,
            SoftBuiltins::NONE,
            RecordLayout::Full,
        );
        let k = kernel_cache_key(&base);
        assert_eq!(k, kernel_cache_key(&base));
        let mut other = Scene::seed();
        other.settings.max_steps += 1;
        for changed in [
            (other.content_key(), base.1, base.2, base.3, base.4),
            (scene, Precision::F64, base.2, base.3, base.4),
            (scene, base.1, Variant::AllFeatures, base.3, base.4),
            (scene, base.1, Variant::Naive, base.3, base.4),
            (scene, base.1, base.2, SoftBuiltins::ALL, base.4),
            (scene, base.1, base.2, base.3, RecordLayout::Colour),
        ] {
            assert_ne!(kernel_cache_key(&changed), k, "{changed:?}");
        }
    }
}
