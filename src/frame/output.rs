//! Writing frames: tone-mapped PNG, linear float EXR and AOV heat maps. Every file goes through
//! [`crate::files`]: a private temporary renamed into place, so a failed or interrupted write
//! never leaves a truncated file, and special files (`-`, FIFOs, devices) written in place.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Rgb};

use crate::files;
use crate::frame::{Frame, Outcome, encode};

use super::target::file_err;
pub use super::target::{OutputError, Result, image_format, write_atomic};

/// An arbitrary output variable that can be written as a heat map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Aov {
    /// Hit distance t.
    Depth,
    /// Surface normal, as the colour `0.5 + 0.5 n` (misses black).
    Normal,
    /// Marching steps.
    Steps,
    /// Material id.
    Material,
    /// How the ray ended (hit / far / out of steps / not computed: the driver's loop limit).
    Outcome,
}

impl std::str::FromStr for Aov {
    type Err = OutputError;
    fn from_str(s: &str) -> Result<Aov> {
        match s.trim() {
            "depth" => Ok(Aov::Depth),
            "normal" => Ok(Aov::Normal),
            "steps" => Ok(Aov::Steps),
            "material" => Ok(Aov::Material),
            "outcome" => Ok(Aov::Outcome),
            other => Err(OutputError::UnknownAov(other.to_string())),
        }
    }
}

impl Aov {
    /// Lower-case name, used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Depth => "depth",
            Aov::Normal => "normal",
            Aov::Steps => "steps",
            Aov::Material => "material",
            Aov::Outcome => "outcome",
        }
    }
}

/// Checks, before a render, that `path` can be written ([`check_file_writable`]) and names a
/// supported image format.
pub fn check_writable(path: &Path) -> Result<()> {
    check_file_writable(path)?;
    image_format(path).map(drop)
}

/// Writes `bytes` to `path` atomically ([`crate::files::write_bytes`]).
pub fn write_file_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    files::write_bytes(path, bytes.as_ref()).map_err(|e| file_err(path, e))
}

/// Checks that a file of any kind (a report, JSON, CSV) can be written at `path` before the
/// work that produces it starts: not a folder, its folder exists and takes a new file
/// ([`crate::files::check_writable`]; nothing at a predictable name is created).
pub fn check_file_writable(path: &Path) -> Result<()> {
    files::check_writable(path).map_err(|e| file_err(path, e))
}

/// Checks that `dir` is a folder that takes new files, or can be created as one
/// ([`crate::files::check_folder_writable`]), before the work that fills it starts.
pub fn check_folder_writable(dir: &Path) -> Result<()> {
    files::check_folder_writable(dir).map_err(|e| file_err(dir, e))
}

/// Saves an 8-bit RGB image as PNG at `path` ([`write_atomic`]), with the `sRGB` chunk
/// ([`crate::frame::encode`]).
pub fn write_png(img: &ImageBuffer<Rgb<u8>, Vec<u8>>, path: &Path) -> Result<()> {
    write_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
        encode::write_png_rgb8(file, img.width(), img.height(), img.as_raw())
            .map_err(|e| e.to_string())
    })
}

/// The tone-mapped 8-bit RGB image of a frame (rows in parallel, as the PNG encoder maps them).
pub fn to_rgb8(frame: &Frame, exposure: f32) -> ImageBuffer<Rgb<u8>, Vec<u8>> {
    let mut bytes = vec![0u8; frame.color.len() * 3];
    if frame.width > 0 {
        let q = super::ToneMapU8::new(exposure);
        encode::tone_map_rows(&mut bytes, &[frame], frame.width as usize, &q);
    }
    ImageBuffer::from_raw(frame.width, frame.height, bytes).expect("3 bytes per pixel")
}

/// Writes a frame as PNG (tone-mapped, sRGB chunk) or EXR (linear float RGBA and every AOV as
/// a channel), chosen by the extension ([`crate::frame::encode`]).
pub fn write_image(frame: &Frame, exposure: f32, path: &Path) -> Result<()> {
    encode::write_frame_image(frame, exposure, path)
}

/// The one colour ramp of every heat map and plot, for v in [0, 1]: viridis (perceptually
/// uniform, dark blue → yellow; `colorous`). Not-finite values take the low end.
pub fn heat(v: f32) -> [u8; 3] {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = colorous::VIRIDIS.eval_continuous(f64::from(v));
    [c.r, c.g, c.b]
}

/// A distinct colour per material id (misses are black).
fn material_colour(id: u32) -> [u8; 3] {
    if id == crate::frame::NO_MATERIAL {
        return [0, 0, 0];
    }
    let h = id.wrapping_mul(0x9E37_79B9).rotate_left(7);
    [
        64 + (h & 0xBF) as u8,
        64 + ((h >> 8) & 0xBF) as u8,
        64 + ((h >> 16) & 0xBF) as u8,
    ]
}

/// The colour of pixel i's normal: `round(255 · (0.5 + 0.5 n))` per axis (x red, y green, z blue),
/// black where the ray missed.
fn normal_colour(frame: &Frame, i: usize) -> [u8; 3] {
    if !frame.is_hit(i) {
        return [0, 0, 0];
    }
    frame.normal[i].map(|v| ((0.5 + 0.5 * v) * 255.0 + 0.5).clamp(0.0, 255.0) as u8)
}

/// The heat-map image of an AOV. Depth and steps are normalised to the frame's range of hit
/// pixels (depth) or all pixels (steps); misses are black in the depth and normal maps.
///
/// # Panics
///
/// For depth, normal and material of a frame without them ([`Frame::has_surface`]);
/// [`write_aov`] refuses those with an error.
pub fn aov_image(frame: &Frame, aov: Aov) -> ImageBuffer<Rgb<u8>, Vec<u8>> {
    let n = frame.len();
    let px: Vec<[u8; 3]> = match aov {
        Aov::Depth => {
            let hits = (0..n).filter(|&i| frame.is_hit(i));
            let (lo, hi) = hits.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), i| {
                (lo.min(frame.depth[i]), hi.max(frame.depth[i]))
            });
            let span = (hi - lo).max(1e-30);
            (0..n)
                .map(|i| {
                    if frame.is_hit(i) {
                        heat(1.0 - (frame.depth[i] - lo) / span)
                    } else {
                        [0, 0, 0]
                    }
                })
                .collect()
        }
        Aov::Normal => (0..n).map(|i| normal_colour(frame, i)).collect(),
        Aov::Steps => {
            let hi = frame.steps.iter().copied().max().unwrap_or(1).max(1) as f32;
            frame.steps.iter().map(|&s| heat(s as f32 / hi)).collect()
        }
        Aov::Material => frame.material.iter().map(|&m| material_colour(m)).collect(),
        Aov::Outcome => frame
            .outcome
            .iter()
            .map(|o| match o {
                Outcome::Hit => [230, 230, 230],
                Outcome::Far => [20, 20, 60],
                Outcome::MaxSteps => [255, 40, 40],
                Outcome::LoopLimit => [255, 0, 255],
            })
            .collect(),
    };
    ImageBuffer::from_fn(frame.width, frame.height, |x, y| Rgb(px[frame.index(x, y)]))
}

/// The file an AOV of `base` is written to: `out.png` → `out.depth.png`.
pub fn aov_path(base: &Path, aov: Aov) -> PathBuf {
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    base.with_file_name(format!("{stem}.{}.png", aov.name()))
}

/// Writes an AOV heat map PNG.
pub fn write_aov(frame: &Frame, aov: Aov, path: &Path) -> Result<()> {
    if matches!(aov, Aov::Depth | Aov::Normal | Aov::Material) && !frame.has_surface() {
        return Err(OutputError::NoSurface(format!(
            "the {} heat map",
            aov.name()
        )));
    }
    write_png(&aov_image(frame, aov), path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_neither_a_truncated_file_nor_a_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.png");
        std::fs::write(&path, b"the previous image").unwrap();
        let err = write_atomic(&path, |tmp| {
            std::fs::write(tmp, b"half an ima").unwrap();
            Err("encoder failed".into())
        })
        .unwrap_err();
        assert!(err.to_string().contains("encoder failed"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), b"the previous image");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // check_writable leaves the folder as it found it and refuses what cannot be written.
        check_writable(&path).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(check_writable(&dir.path().join("missing/out.png")).is_err());
        assert!(check_writable(&dir.path().join("out.gif")).is_err());
    }
}
