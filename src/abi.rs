//! The interface between the generated compute kernel and the Vulkan host code: the per-pixel
//! output record, the push constants, the specialization constants and the run-time feature
//! flags of the all-features kernel. Codegen (GLSL side) and `gpu` (host side) both follow this.
//!
//! GLSL side (std430 / push_constant layouts):
//! ```glsl
//! layout(local_size_x_id = 0, local_size_y_id = 1) in;
//! struct PixelRecord {             // std430: 48 bytes, 16-byte aligned
//!     vec4 rgba;                   // offset 0
//!     float t;                     // 16
//!     uint steps;                  // 20
//!     uint material;               // 24
//!     uint outcome;                // 28
//!     vec3 normal;                 // 32 (a vec3 aligns to 16)
//!     float pad;                   // 44
//! };
//! layout(std430, set = 0, binding = 0) writeonly buffer Out { PixelRecord px[]; };
//! // or, in a kernel whose render needs no more than colour, steps and outcome
//! // (SDF_COLOUR_RECORD, RecordLayout::Colour):
//! struct ColourRecord {            // std430: 16 bytes
//!     vec3 rgb;                    // offset 0
//!     uint ends;                   // 12: steps << 2 | outcome
//! };
//! layout(std430, set = 0, binding = 0) writeonly buffer Out { ColourRecord px[]; };
//! layout(push_constant) uniform Push {
//!     uvec2 tile_origin; uvec2 tile_size; uvec2 image_size; uint flags; uint pad;
//! } pc;
//! // pixel = tile_origin + gl_GlobalInvocationID.xy, skipped when outside tile_size;
//! // record index = local.y * tile_size.x + local.x (the buffer holds one tile).
//! // Optional, for kernels with scene data (culled unions' BVHs, src/plan/cull.rs): read-only
//! // storage buffers at bindings 1, 2, … (dvec4 in f64 kernels):
//! layout(std430, set = 0, binding = 1) readonly buffer SceneData0 { vec4 sd0[]; };
//! ```

/// Bytes of one [`PixelRecord`].
pub const PIXEL_RECORD_BYTES: u64 = 48;

/// Bytes of one [`ColourRecord`].
pub const COLOUR_RECORD_BYTES: u64 = 16;

/// The record a kernel writes for each pixel: the whole [`PixelRecord`], or only what a render
/// of colour needs ([`ColourRecord`]: colour, steps and how the ray ended, a third of the bytes).
/// The host reads a kernel's layout from its SPIR-V (the array stride of its output buffer), so
/// a kernel and the code that decodes its records cannot disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RecordLayout {
    /// [`PixelRecord`]: every channel of a [`crate::frame::Frame`].
    #[default]
    Full,
    /// [`ColourRecord`]: colour, steps and outcome; no depth, normal or material.
    Colour,
}

impl RecordLayout {
    /// Bytes of one record.
    pub fn bytes(self) -> u64 {
        match self {
            RecordLayout::Full => PIXEL_RECORD_BYTES,
            RecordLayout::Colour => COLOUR_RECORD_BYTES,
        }
    }

    /// The layout whose records are `bytes` long, if any.
    pub fn of_stride(bytes: u64) -> Option<RecordLayout> {
        [RecordLayout::Full, RecordLayout::Colour]
            .into_iter()
            .find(|l| l.bytes() == bytes)
    }

    /// `full` or `colour`.
    pub fn name(self) -> &'static str {
        match self {
            RecordLayout::Full => "full",
            RecordLayout::Colour => "colour",
        }
    }
}

/// One pixel as a [`RecordLayout::Colour`] kernel writes it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColourRecord {
    /// Linear RGB.
    pub rgb: [f32; 3],
    /// `steps << COLOUR_RECORD_STEP_SHIFT | outcome` (steps are at most a million, so they fit).
    pub ends: u32,
}

/// Bits of [`ColourRecord::ends`] below the steps: the outcome's code.
pub const COLOUR_RECORD_STEP_SHIFT: u32 = 2;

impl ColourRecord {
    /// Decodes one record from its [`COLOUR_RECORD_BYTES`] bytes (little-endian).
    ///
    /// # Panics
    ///
    /// When `c` is shorter than a record.
    pub fn decode(c: &[u8]) -> ColourRecord {
        let c: &[u8; COLOUR_RECORD_BYTES as usize] = c[..COLOUR_RECORD_BYTES as usize]
            .try_into()
            .expect("a slice of a record's length");
        let w = |i: usize| u32::from_le_bytes([c[i * 4], c[i * 4 + 1], c[i * 4 + 2], c[i * 4 + 3]]);
        let f = |i: usize| f32::from_bits(w(i));
        ColourRecord {
            rgb: [f(0), f(1), f(2)],
            ends: w(3),
        }
    }

    /// The record's bytes as the kernel writes them: the inverse of [`ColourRecord::decode`].
    pub fn encode(&self) -> [u8; COLOUR_RECORD_BYTES as usize] {
        let words = [
            self.rgb[0].to_bits(),
            self.rgb[1].to_bits(),
            self.rgb[2].to_bits(),
            self.ends,
        ];
        let mut out = [0u8; COLOUR_RECORD_BYTES as usize];
        for (o, w) in out.chunks_exact_mut(4).zip(words) {
            o.copy_from_slice(&w.to_le_bytes());
        }
        out
    }

    /// Steps taken.
    pub fn steps(&self) -> u32 {
        self.ends >> COLOUR_RECORD_STEP_SHIFT
    }

    /// How the ray ended, as [`PixelRecord::outcome`] codes it.
    pub fn outcome(&self) -> u32 {
        self.ends & ((1 << COLOUR_RECORD_STEP_SHIFT) - 1)
    }

    /// The colour with the alpha a [`PixelRecord`] has: 1 on a hit, 0 elsewhere.
    pub fn rgba(&self) -> [f32; 4] {
        let [r, g, b] = self.rgb;
        [r, g, b, if self.outcome() == 0 { 1.0 } else { 0.0 }]
    }
}

/// One pixel as the kernel writes it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct PixelRecord {
    /// Linear RGBA (alpha 1 on a hit).
    pub rgba: [f32; 4],
    /// Distance along the ray where marching ended.
    pub t: f32,
    /// Steps taken.
    pub steps: u32,
    /// Material id ([`crate::frame::NO_MATERIAL`] on a miss).
    pub material: u32,
    /// 0 hit, 1 far, 2 out of steps, 3 loop limit ([`crate::frame::Outcome`]).
    pub outcome: u32,
    /// World-space unit surface normal of the shaded hit (the one shading used, fallback
    /// included); zeros on a miss and on a pixel not computed.
    pub normal: [f32; 3],
    /// Padding to 48 bytes (std430 rounds the struct to its 16-byte alignment).
    pub pad: f32,
}

/// The push constants of one dispatch (one tile).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(C)]
pub struct PushConstants {
    /// Top-left pixel of the tile.
    pub tile_origin: [u32; 2],
    /// Tile size in pixels (edge tiles may be smaller than the nominal tile).
    pub tile_size: [u32; 2],
    /// Whole image size.
    pub image_size: [u32; 2],
    /// Run-time feature switches of the all-features kernel ([`flags`]); ignored by specialised
    /// kernels, whose features are compiled in.
    pub flags: u32,
    /// Padding to 32 bytes.
    pub pad: u32,
}

/// Bytes of [`PushConstants`].
pub const PUSH_CONSTANT_BYTES: u32 = 32;

/// Binding of the first chunk of a kernel's scene data (read-only storage buffers of `vec4`s,
/// `dvec4`s in f64 kernels; chunk `c` at binding `SCENE_DATA_FIRST_BINDING + c`), given with
/// [`crate::gpu::Context::pipeline_with_data`].
pub const SCENE_DATA_FIRST_BINDING: u32 = 1;

/// Largest chunk of scene data in bytes: 128 MiB, the Vulkan minimum of `maxStorageBufferRange`.
pub const SCENE_DATA_CHUNK_BYTES: u64 = 1 << 27;

/// Most chunks of scene data: the Vulkan minimum of `maxPerStageDescriptorStorageBuffers` (4)
/// less the output buffer.
pub const SCENE_DATA_MAX_CHUNKS: u32 = 3;

/// Specialization constant id of the workgroup width.
pub const SPEC_LOCAL_SIZE_X: u32 = 0;
/// Specialization constant id of the workgroup height.
pub const SPEC_LOCAL_SIZE_Y: u32 = 1;

/// Run-time feature bits of the all-features kernel.
pub mod flags {
    /// Ambient occlusion.
    pub const AO: u32 = 1;
    /// Soft shadows.
    pub const SHADOWS: u32 = 2;
    /// Specular highlights.
    pub const SPECULAR: u32 = 4;
    /// Checker patterns.
    pub const CHECKER: u32 = 8;
    /// Per-material selection (more than one material).
    pub const MATERIALS: u32 = 16;
}

impl PushConstants {
    /// The push constants as bytes, in declaration order (little-endian u32s).
    pub fn to_bytes(&self) -> [u8; 32] {
        let words = [
            self.tile_origin[0],
            self.tile_origin[1],
            self.tile_size[0],
            self.tile_size[1],
            self.image_size[0],
            self.image_size[1],
            self.flags,
            self.pad,
        ];
        let mut out = [0u8; 32];
        for (i, w) in words.iter().enumerate() {
            out[i * 4..i * 4 + 4].copy_from_slice(&w.to_le_bytes());
        }
        out
    }
}

impl PixelRecord {
    /// Decodes one record from its [`PIXEL_RECORD_BYTES`] bytes (little-endian).
    ///
    /// # Panics
    ///
    /// When `c` is shorter than a record.
    pub fn decode(c: &[u8]) -> PixelRecord {
        let w = |i: usize| u32::from_le_bytes([c[i * 4], c[i * 4 + 1], c[i * 4 + 2], c[i * 4 + 3]]);
        let f = |i: usize| f32::from_bits(w(i));
        PixelRecord {
            rgba: [f(0), f(1), f(2), f(3)],
            t: f(4),
            steps: w(5),
            material: w(6),
            outcome: w(7),
            normal: [f(8), f(9), f(10)],
            pad: f(11),
        }
    }

    /// The record's [`PIXEL_RECORD_BYTES`] bytes as the kernel writes them (little-endian, in
    /// the ABI's order): the inverse of [`PixelRecord::decode`].
    pub fn encode(&self) -> [u8; PIXEL_RECORD_BYTES as usize] {
        let words = [
            self.rgba[0].to_bits(),
            self.rgba[1].to_bits(),
            self.rgba[2].to_bits(),
            self.rgba[3].to_bits(),
            self.t.to_bits(),
            self.steps,
            self.material,
            self.outcome,
            self.normal[0].to_bits(),
            self.normal[1].to_bits(),
            self.normal[2].to_bits(),
            self.pad.to_bits(),
        ];
        let mut out = [0u8; PIXEL_RECORD_BYTES as usize];
        for (o, w) in out.chunks_exact_mut(4).zip(words) {
            o.copy_from_slice(&w.to_le_bytes());
        }
        out
    }

    /// Decodes records from the bytes of a read-back buffer (little-endian).
    pub fn decode_all(bytes: &[u8]) -> Vec<PixelRecord> {
        bytes
            .chunks_exact(PIXEL_RECORD_BYTES as usize)
            .map(PixelRecord::decode)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_decodes_from_what_it_encodes() {
        let r = PixelRecord {
            rgba: [0.25, -1.5, f32::MAX, 1.0],
            t: 7.0e-3,
            steps: 3,
            material: u32::MAX,
            outcome: 2,
            normal: [0.0, -0.0, 1.0],
            pad: 0.0,
        };
        let bytes = r.encode();
        assert_eq!(PixelRecord::decode(&bytes), r);
        assert_eq!(&bytes[20..24], &3u32.to_le_bytes(), "steps at byte 20");
    }

    #[test]
    fn a_colour_record_decodes_from_what_it_encodes_and_unpacks_its_ends() {
        for (steps, outcome, alpha) in [(0, 0, 1.0), (1_000_000, 2, 0.0), (7, 3, 0.0), (3, 1, 0.0)]
        {
            let r = ColourRecord {
                rgb: [0.25, -1.5, f32::MAX],
                ends: steps << COLOUR_RECORD_STEP_SHIFT | outcome,
            };
            let bytes = r.encode();
            assert_eq!(ColourRecord::decode(&bytes), r);
            assert_eq!((r.steps(), r.outcome()), (steps, outcome));
            assert_eq!(r.rgba(), [0.25, -1.5, f32::MAX, alpha]);
        }
        assert_eq!(RecordLayout::of_stride(16), Some(RecordLayout::Colour));
        assert_eq!(RecordLayout::of_stride(48), Some(RecordLayout::Full));
        assert_eq!(RecordLayout::of_stride(32), None);
    }
}
