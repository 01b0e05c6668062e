//! The one binary serialisation of a [`Frame`], lossless, with the metadata that says what it is
//! a render of ([`FrameMeta`]: scene, size, settings, device, driver): `sdfmarch render --frame`
//! writes it, `sdfmarch compare` reads it back as a `file:` side (and hands frames from its child
//! processes to the parent in it), the tradeoff report caches its reference in it.
//!
//! Layout (format 3), little-endian, no padding: the 8-byte magic `SDFMFRM3`, width and height
//! (`u32` each), the metadata's length in bytes (`u32`, 0 for none) and the metadata as UTF-8
//! JSON, then for the `n = width · height` pixels in row-major order: `n × 4` `f32` linear RGBA,
//! `n` `f32` depths, `n × 3` `f32` normals (x, y, z of a pixel together), `n` `u32` step counts,
//! `n` `u32` material ids and `n` `u8` outcome codes (0 hit, 1 far, 2 out of steps, 3 loop
//! limit): 41 bytes a pixel. Every float keeps its exact bits (NaN payloads included), so a
//! frame read back compares equal, bit for bit, to the one written. Files of format 2 (magic
//! `SDFMFRM2`: no normals, 29 bytes a pixel) and format 1 (`SDFMFRM1`: neither normals nor a
//! metadata field) are still read, their normals as zeros.
//!
//! ```
//! use sdfmarch::frame::Frame;
//! use sdfmarch::frame::codec::{FrameMeta, decode, decode_with_meta, encode, encode_with_meta};
//!
//! let mut f = Frame::new(3, 2);
//! f.color[4] = [0.25, 0.5, 1.0, 1.0];
//! let bytes = encode(&f);
//! assert_eq!(bytes.len(), 20 + 6 * 41);
//! assert_eq!(decode(&bytes).unwrap(), f);
//! let meta = FrameMeta { scene_hash: "00ff".into(), ..FrameMeta::default() };
//! let (g, m) = decode_with_meta(&encode_with_meta(&f, Some(&meta))).unwrap();
//! assert_eq!((g, m), (f, Some(meta)));
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::frame::{Frame, Outcome};

/// The magic bytes at the start of an encoded frame (format version 3).
pub const MAGIC: &[u8; 8] = b"SDFMFRM3";

/// The magic of format version 2 (no normals), still read.
pub const MAGIC_V2: &[u8; 8] = b"SDFMFRM2";

/// The magic of format version 1 (no metadata), still read.
pub const MAGIC_V1: &[u8; 8] = b"SDFMFRM1";

/// What a saved frame is a render of, stored with it. Text fields are empty where unknown.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FrameMeta {
    /// The scene's name (its file, or `built-in seed scene`).
    pub scene: String,
    /// The scene's content hash, 16 hex digits ([`crate::scene::Scene::content_hash`] is its
    /// source; the frame layer only stores it).
    pub scene_hash: String,
    /// `vulkan` or `cpu`.
    pub backend: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// The kernel variant (`specialised`, `all-features`); empty for the CPU.
    pub kernel: String,
    /// The builtins computed in software (`none`, `sin/cos`, ...); empty for the CPU.
    pub soft_builtins: String,
    /// Workgroup size of a Vulkan render (`[0, 0]` for the CPU).
    pub workgroup: [u32; 2],
    /// Tile size of a Vulkan render.
    pub tile: [u32; 2],
    /// Device name (the CPU model for the CPU reference).
    pub device: String,
    /// Device type (`cpu`, `discrete-gpu`, ...; `host` for the CPU reference).
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver information (Mesa: its version and LLVM's).
    pub driver_info: String,
    /// Driver version.
    pub driver_version: String,
    /// Vulkan API version of the device.
    pub api_version: String,
    /// Device UUID.
    pub device_uuid: String,
    /// Subgroup size of the device.
    pub subgroup_size: u32,
    /// The sdfmarch version that rendered it.
    pub sdfmarch_version: String,
    /// The machine it was rendered on (host name), for multi-machine comparisons.
    pub host: String,
}

/// Bytes per pixel: RGBA (16), depth (4), normal (12), steps (4), material (4), outcome (1).
const PIXEL_BYTES: usize = 41;

/// Bytes per pixel of formats 1 and 2 (no normals).
const PIXEL_BYTES_V2: usize = 29;

/// Length of the header: magic, width, height, metadata length (formats 2 and 3).
const HEADER_BYTES: usize = 20;

/// Length of the header of format 1: magic, width, height.
const HEADER_BYTES_V1: usize = 16;

/// Largest metadata block read (a sanity bound against a corrupt length).
const MAX_META_BYTES: usize = 1 << 20;

/// Errors of frame serialisation.
#[derive(Debug, thiserror::Error)]
pub enum FrameIoError {
    /// Reading or writing a file failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message, not a separate source, so it is said once).
        error: std::io::Error,
    },
    /// The bytes are not an encoded frame.
    #[error("{source_name}: not an sdfmarch frame: {message}")]
    Format {
        /// Where the bytes came from (a file name, or `<bytes>`).
        source_name: String,
        /// What is wrong with them.
        message: String,
    },
}

/// Result of frame serialisation.
pub type Result<T, E = FrameIoError> = std::result::Result<T, E>;

/// The encoded size of a `width × height` frame without metadata, `None` when it does not fit
/// in memory.
pub fn encoded_len(width: u32, height: u32) -> Option<usize> {
    (width as usize)
        .checked_mul(height as usize)?
        .checked_mul(PIXEL_BYTES)?
        .checked_add(HEADER_BYTES)
}

/// Encodes a frame without metadata (see the module documentation for the layout).
///
/// # Panics
///
/// When the frame's AOV vectors do not all hold `width · height` entries (a malformed frame, or
/// a [`Frame::colour_only`] one).
pub fn encode(frame: &Frame) -> Vec<u8> {
    encode_with_meta(frame, None)
}

/// Encodes a frame with its metadata.
///
/// # Panics
///
/// As [`encode`].
pub fn encode_with_meta(frame: &Frame, meta: Option<&FrameMeta>) -> Vec<u8> {
    let n = frame.width as usize * frame.height as usize;
    assert!(
        frame.color.len() == n
            && frame.depth.len() == n
            && frame.normal.len() == n
            && frame.steps.len() == n
            && frame.material.len() == n
            && frame.outcome.len() == n,
        "malformed frame: AOV lengths differ from {}x{}",
        frame.width,
        frame.height
    );
    let meta = meta
        .map(|m| serde_json::to_vec(m).expect("frame metadata serialises"))
        .unwrap_or_default();
    let mut out = Vec::with_capacity(HEADER_BYTES + meta.len() + n * PIXEL_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&frame.width.to_le_bytes());
    out.extend_from_slice(&frame.height.to_le_bytes());
    out.extend_from_slice(&(meta.len() as u32).to_le_bytes());
    out.extend_from_slice(&meta);
    for c in &frame.color {
        for v in c {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }
    for d in &frame.depth {
        out.extend_from_slice(&d.to_bits().to_le_bytes());
    }
    for v in frame.normal.iter().flatten() {
        out.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    for s in &frame.steps {
        out.extend_from_slice(&s.to_le_bytes());
    }
    for m in &frame.material {
        out.extend_from_slice(&m.to_le_bytes());
    }
    out.extend(frame.outcome.iter().map(|o| *o as u8));
    out
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn decode_named(bytes: &[u8], source_name: &str) -> Result<(Frame, Option<FrameMeta>)> {
    let bad = |message: String| FrameIoError::Format {
        source_name: source_name.to_string(),
        message,
    };
    let version = match bytes.get(..8) {
        Some(m) if m == MAGIC => 3,
        Some(m) if m == MAGIC_V2 => 2,
        Some(m) if m == MAGIC_V1 => 1,
        _ => 0,
    };
    let header = if version >= 2 {
        HEADER_BYTES
    } else {
        HEADER_BYTES_V1
    };
    if version == 0 || bytes.len() < header {
        return Err(bad(format!(
            "it does not start with the magic {:?} ({} bytes)",
            String::from_utf8_lossy(MAGIC),
            bytes.len()
        )));
    }
    let (width, height) = (u32_at(bytes, 8), u32_at(bytes, 12));
    let meta_len = if version >= 2 {
        u32_at(bytes, 16) as usize
    } else {
        0
    };
    if meta_len > MAX_META_BYTES || header + meta_len > bytes.len() {
        return Err(bad(format!(
            "its metadata claims {meta_len} bytes of {}",
            bytes.len()
        )));
    }
    let meta = if meta_len == 0 {
        None
    } else {
        let m: FrameMeta = serde_json::from_slice(&bytes[header..header + meta_len])
            .map_err(|e| bad(format!("its metadata is not valid: {e}")))?;
        Some(m)
    };
    let pixels_at = header + meta_len;
    let pixel_bytes = if version == 3 {
        PIXEL_BYTES
    } else {
        PIXEL_BYTES_V2
    };
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(pixel_bytes))
        .and_then(|n| n.checked_add(pixels_at))
        .ok_or_else(|| bad(format!("a {width}x{height} frame does not fit in memory")))?;
    if bytes.len() != expected {
        return Err(bad(format!(
            "a {width}x{height} frame takes {expected} bytes, but there are {}",
            bytes.len()
        )));
    }
    let frame = decode_pixels(&bytes[pixels_at..], (width, height), version == 3, &bad)?;
    Ok((frame, meta))
}

/// The pixels of a frame from their bytes (`with_normals`: format 3's layout, else the normals
/// are zeros), the length already checked.
fn decode_pixels(
    bytes: &[u8],
    (width, height): (u32, u32),
    with_normals: bool,
    bad: &dyn Fn(String) -> FrameIoError,
) -> Result<Frame> {
    let n = width as usize * height as usize;
    let mut at = 0;
    let mut next = || {
        let v = u32_at(bytes, at);
        at += 4;
        v
    };
    let color = (0..n)
        .map(|_| std::array::from_fn(|_| f32::from_bits(next())))
        .collect();
    let depth = (0..n).map(|_| f32::from_bits(next())).collect();
    let normal = if with_normals {
        (0..n)
            .map(|_| std::array::from_fn(|_| f32::from_bits(next())))
            .collect()
    } else {
        vec![[0.0; 3]; n]
    };
    let steps = (0..n).map(|_| next()).collect();
    let material = (0..n).map(|_| next()).collect();
    let codes = &bytes[at..];
    let outcome = codes
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            Outcome::from_code(u32::from(c)).ok_or_else(|| {
                bad(format!(
                    "pixel ({}, {}) has outcome code {c} (expected 0, 1, 2 or 3)",
                    i % width as usize,
                    i / width as usize
                ))
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Frame {
        width,
        height,
        color,
        depth,
        normal,
        steps,
        material,
        outcome,
    })
}

/// Decodes a frame written by [`encode`] or [`encode_with_meta`] (its metadata is dropped).
pub fn decode(bytes: &[u8]) -> Result<Frame> {
    decode_named(bytes, "<bytes>").map(|(f, _)| f)
}

/// Decodes a frame and its metadata (`None` when it has none).
pub fn decode_with_meta(bytes: &[u8]) -> Result<(Frame, Option<FrameMeta>)> {
    decode_named(bytes, "<bytes>")
}

/// Writes a frame to a file atomically ([`crate::files::write_bytes`]: a private temporary
/// renamed into place, so a reader never sees a partial file).
pub fn write_frame_file(frame: &Frame, path: &Path) -> Result<()> {
    write_frame_file_with_meta(frame, None, path)
}

/// Writes a frame and its metadata to a file, as [`write_frame_file`].
pub fn write_frame_file_with_meta(
    frame: &Frame,
    meta: Option<&FrameMeta>,
    path: &Path,
) -> Result<()> {
    if !frame.has_surface() {
        return Err(FrameIoError::Io {
            path: path.to_path_buf(),
            error: std::io::Error::other(
                "a frame file holds every channel, and this frame has no depth, normal or \
                 material (it was rendered for colour only)",
            ),
        });
    }
    crate::files::write_bytes(path, &encode_with_meta(frame, meta)).map_err(|e| FrameIoError::Io {
        path: path.to_path_buf(),
        error: std::io::Error::other(e.to_string()),
    })
}

/// Reads a frame file written by [`write_frame_file`].
pub fn read_frame_file(path: &Path) -> Result<Frame> {
    read_frame_file_with_meta(path).map(|(f, _)| f)
}

/// Reads a frame file and its metadata (`None` when it has none).
pub fn read_frame_file_with_meta(path: &Path) -> Result<(Frame, Option<FrameMeta>)> {
    let bytes = std::fs::read(path).map_err(|error| FrameIoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    decode_named(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::NO_MATERIAL;

    fn sample() -> Frame {
        let mut f = Frame::new(5, 3);
        for i in 0..f.len() {
            let v = i as f32 * 0.37;
            f.color[i] = [v, -v, v * 1e-30, 1.0];
            f.depth[i] = 1.0 + v;
            f.normal[i] = [v, 0.5, -1.0 / (v + 1.0)];
            f.steps[i] = i as u32 * 7;
            f.material[i] = if i % 3 == 0 { NO_MATERIAL } else { i as u32 };
            f.outcome[i] = Outcome::ALL[i % 4];
        }
        // Special values survive bit for bit.
        f.color[2] = [f32::NAN, f32::INFINITY, -0.0, f32::MIN_POSITIVE / 4.0];
        f.depth[4] = f32::from_bits(0x7fc0_1234);
        f.normal[3] = [f32::from_bits(0x7fc0_4321), -0.0, f32::NEG_INFINITY];
        f
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let f = sample();
        let bytes = encode(&f);
        assert_eq!(bytes.len(), encoded_len(5, 3).unwrap());
        let g = decode(&bytes).unwrap();
        let bits = |f: &Frame| {
            (
                f.color
                    .iter()
                    .map(|c| c.map(f32::to_bits))
                    .collect::<Vec<_>>(),
                f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                f.normal
                    .iter()
                    .map(|n| n.map(f32::to_bits))
                    .collect::<Vec<_>>(),
            )
        };
        assert_eq!(bits(&f), bits(&g));
        assert_eq!((f.width, f.height), (g.width, g.height));
        assert_eq!(f.steps, g.steps);
        assert_eq!(f.material, g.material);
        assert_eq!(f.outcome, g.outcome);
    }

    #[test]
    fn files_round_trip() {
        let dir = std::env::temp_dir().join(format!("sdfmarch-frame-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("f.frame");
        let mut f = sample();
        f.color[2] = [0.0; 4];
        f.depth[4] = 2.0;
        f.normal[3] = [0.0, 1.0, 0.0];
        write_frame_file(&f, &path).unwrap();
        assert_eq!(read_frame_file(&path).unwrap(), f);
        let missing = read_frame_file(&dir.join("missing.frame")).unwrap_err();
        assert!(missing.to_string().contains("missing.frame"), "{missing}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_bytes_are_rejected_with_the_reason() {
        let bytes = encode(&sample());
        let e = decode(&bytes[..bytes.len() - 1]).unwrap_err().to_string();
        assert!(e.contains("5x3") && e.contains("bytes"), "{e}");
        let e = decode(b"PNG....").unwrap_err().to_string();
        assert!(e.contains("magic"), "{e}");
        let mut wrong = bytes.clone();
        *wrong.last_mut().unwrap() = 9;
        let e = decode(&wrong).unwrap_err().to_string();
        assert!(e.contains("(4, 2)") && e.contains("code 9"), "{e}");
        let mut huge = bytes[..20].to_vec();
        huge[8..16].copy_from_slice(&[0xff; 8]);
        assert!(decode(&huge).is_err());
        let mut meta_len = bytes.clone();
        meta_len[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = decode(&meta_len).unwrap_err().to_string();
        assert!(e.contains("metadata"), "{e}");
    }

    #[test]
    fn metadata_round_trips_and_format_1_is_read() {
        let f = sample();
        let meta = FrameMeta {
            scene: "scenes/seed.ron".into(),
            scene_hash: "fadd0eec15f58926".into(),
            backend: "vulkan".into(),
            precision: "f32".into(),
            device: "SwiftShader Device (Subzero)".into(),
            workgroup: [8, 8],
            ..FrameMeta::default()
        };
        let bytes = encode_with_meta(&f, Some(&meta));
        let (g, m) = decode_with_meta(&bytes).unwrap();
        assert_eq!(encode(&g), encode(&f));
        assert_eq!(m, Some(meta));
        // Formats 2 and 1: the pixels without normals (read as zeros), format 1 after a 16-byte
        // header without the metadata length.
        let mut f = f;
        f.normal.iter_mut().for_each(|n| *n = [0.0; 3]);
        let plain = encode(&f);
        let n = f.len();
        let (rgba_depth, normals) = (20 + n * 20, n * 12);
        let mut v2 = MAGIC_V2.to_vec();
        v2.extend_from_slice(&plain[8..rgba_depth]);
        v2.extend_from_slice(&plain[rgba_depth + normals..]);
        let (h, m) = decode_with_meta(&v2).unwrap();
        assert_eq!((encode(&h), m), (plain.clone(), None));
        let mut v1 = MAGIC_V1.to_vec();
        v1.extend_from_slice(&v2[8..16]);
        v1.extend_from_slice(&v2[20..]);
        let (h, m) = decode_with_meta(&v1).unwrap();
        assert_eq!((encode(&h), m), (plain, None));
        // Metadata that is not JSON is refused, naming it.
        let mut broken = encode_with_meta(&f, Some(&FrameMeta::default()));
        broken[20] = b'x';
        let e = decode(&broken).unwrap_err().to_string();
        assert!(e.contains("metadata is not valid"), "{e}");
    }
}
