//! A compact, lossless binary serialisation of a [`Frame`], used to hand frames from a child
//! process (`sdfmarch compare` renders some sides in one) back to its parent.
//!
//! Layout, little-endian, no padding: the 8-byte magic `SDFMFRM1`, width and height (`u32`
//! each), then for the `n = width · height` pixels in row-major order: `n × 4` `f32` linear
//! RGBA, `n` `f32` depths, `n` `u32` step counts, `n` `u32` material ids and `n` `u8` outcome
//! codes (0 hit, 1 far, 2 out of steps, 3 loop limit). Every float keeps its exact bits (NaN payloads
//! included), so a frame read back compares equal, bit for bit, to the one written.
//!
//! ```
//! use sdfmarch::frame::Frame;
//! use sdfmarch::frame::codec::{decode, encode};
//!
//! let mut f = Frame::new(3, 2);
//! f.color[4] = [0.25, 0.5, 1.0, 1.0];
//! let bytes = encode(&f);
//! assert_eq!(bytes.len(), 16 + 6 * 29);
//! assert_eq!(decode(&bytes).unwrap(), f);
//! ```

use std::path::{Path, PathBuf};

use crate::frame::{Frame, Outcome};

/// The magic bytes at the start of an encoded frame (format version 1).
pub const MAGIC: &[u8; 8] = b"SDFMFRM1";

/// Bytes per pixel: RGBA (16), depth (4), steps (4), material (4), outcome (1).
const PIXEL_BYTES: usize = 29;

/// Length of the header: magic, width, height.
const HEADER_BYTES: usize = 16;

/// Errors of frame serialisation.
#[derive(Debug, thiserror::Error)]
pub enum FrameIoError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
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

/// The encoded size of a `width × height` frame, `None` when it does not fit in memory.
pub fn encoded_len(width: u32, height: u32) -> Option<usize> {
    (width as usize)
        .checked_mul(height as usize)?
        .checked_mul(PIXEL_BYTES)?
        .checked_add(HEADER_BYTES)
}

/// Encodes a frame (see the module documentation for the layout).
///
/// # Panics
///
/// When the frame's AOV vectors do not all hold `width · height` entries (a malformed frame).
pub fn encode(frame: &Frame) -> Vec<u8> {
    let n = frame.width as usize * frame.height as usize;
    assert!(
        frame.color.len() == n
            && frame.depth.len() == n
            && frame.steps.len() == n
            && frame.material.len() == n
            && frame.outcome.len() == n,
        "malformed frame: AOV lengths differ from {}x{}",
        frame.width,
        frame.height
    );
    let mut out = Vec::with_capacity(HEADER_BYTES + n * PIXEL_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&frame.width.to_le_bytes());
    out.extend_from_slice(&frame.height.to_le_bytes());
    for c in &frame.color {
        for v in c {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }
    for d in &frame.depth {
        out.extend_from_slice(&d.to_bits().to_le_bytes());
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

fn decode_named(bytes: &[u8], source_name: &str) -> Result<Frame> {
    let bad = |message: String| FrameIoError::Format {
        source_name: source_name.to_string(),
        message,
    };
    if bytes.len() < HEADER_BYTES || &bytes[..8] != MAGIC {
        return Err(bad(format!(
            "it does not start with the magic {:?} ({} bytes)",
            String::from_utf8_lossy(MAGIC),
            bytes.len()
        )));
    }
    let (width, height) = (u32_at(bytes, 8), u32_at(bytes, 12));
    let expected = encoded_len(width, height)
        .ok_or_else(|| bad(format!("a {width}x{height} frame does not fit in memory")))?;
    if bytes.len() != expected {
        return Err(bad(format!(
            "a {width}x{height} frame takes {expected} bytes, but there are {}",
            bytes.len()
        )));
    }
    let n = width as usize * height as usize;
    let mut at = HEADER_BYTES;
    let mut next = || {
        let v = u32_at(bytes, at);
        at += 4;
        v
    };
    let color = (0..n)
        .map(|_| std::array::from_fn(|_| f32::from_bits(next())))
        .collect();
    let depth = (0..n).map(|_| f32::from_bits(next())).collect();
    let steps = (0..n).map(|_| next()).collect();
    let material = (0..n).map(|_| next()).collect();
    let codes = &bytes[HEADER_BYTES + n * 28..];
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
        steps,
        material,
        outcome,
    })
}

/// Decodes a frame written by [`encode`].
pub fn decode(bytes: &[u8]) -> Result<Frame> {
    decode_named(bytes, "<bytes>")
}

/// Writes a frame to a file atomically ([`crate::files::write_bytes`]: a private temporary
/// renamed into place, so a reader never sees a partial file).
pub fn write_frame_file(frame: &Frame, path: &Path) -> Result<()> {
    crate::files::write_bytes(path, &encode(frame)).map_err(|e| FrameIoError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })
}

/// Reads a frame file written by [`write_frame_file`].
pub fn read_frame_file(path: &Path) -> Result<Frame> {
    let bytes = std::fs::read(path).map_err(|source| FrameIoError::Io {
        path: path.to_path_buf(),
        source,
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
            f.steps[i] = i as u32 * 7;
            f.material[i] = if i % 3 == 0 { NO_MATERIAL } else { i as u32 };
            f.outcome[i] = Outcome::ALL[i % 4];
        }
        // Special values survive bit for bit.
        f.color[2] = [f32::NAN, f32::INFINITY, -0.0, f32::MIN_POSITIVE / 4.0];
        f.depth[4] = f32::from_bits(0x7fc0_1234);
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
        let mut huge = bytes[..16].to_vec();
        huge[8..16].copy_from_slice(&[0xff; 8]);
        assert!(decode(&huge).is_err());
    }
}
