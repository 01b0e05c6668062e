//! What a scene's kernel may hold ([`DataLimits`]): its scene data (storage buffers) and the
//! size of its distance function's code, and the refusal beyond the code's limit.

/// The limits of what a scene's kernel holds: bytes of one scene data chunk (storage buffer),
/// the number of chunks, and bytes of GLSL of the distance function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataLimits {
    /// Bytes of one chunk.
    pub chunk_bytes: usize,
    /// Chunks.
    pub chunks: usize,
    /// Bytes of the distance function's GLSL (`map` and `map_march`): members of a union that
    /// cannot be grouped (rotated, scaled or warped ones, mixed kinds) are code each, and
    /// shaderc's optimiser grows worse than linearly with them.
    pub code_bytes: usize,
}

impl DataLimits {
    /// What every Vulkan device offers ([`crate::abi::SCENE_DATA_CHUNK_BYTES`],
    /// [`crate::abi::SCENE_DATA_MAX_CHUNKS`]).
    pub const VULKAN: DataLimits = DataLimits {
        chunk_bytes: crate::abi::SCENE_DATA_CHUNK_BYTES as usize,
        chunks: crate::abi::SCENE_DATA_MAX_CHUNKS as usize,
        code_bytes: MAX_MAP_CODE_BYTES,
    };
}

/// The largest distance function compiled: 256 KiB of GLSL. Measured on lavapipe's 2-core host
/// (release build): a union of 250 rotated boxes is 165 KiB and takes shaderc 51 s (4 MB of
/// SPIR-V), 500 are 317 KiB and take 192 s, 2000 (1.2 MiB) fail inside shaderc after minutes
/// with an internal error (ID overflow).
pub const MAX_MAP_CODE_BYTES: usize = 256 << 10;

/// Why a distance function of `bytes` is refused (beyond `limit`).
pub(super) fn code_too_large(bytes: usize, limit: usize) -> String {
    format!(
        "its distance function is {} KiB of GLSL, and a kernel's is at most {} KiB (shaderc takes minutes beyond it and fails near 1 MiB): every node is code \
         of its own — operators and warps at any depth, and the members of a union that cannot \
         be grouped (rotated, scaled or warped ones, or of mixed kinds); members of one kind \
         that are only translated (and given materials) are read from the scene data whatever \
         their number",
        bytes.div_ceil(1024),
        limit >> 10
    )
}
