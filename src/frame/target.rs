//! Where a frame's image goes: the output layer's errors, the image format of a path, and the
//! atomic write every image goes through ([`crate::files`]). Below both the whole-frame writers
//! (`output.rs`) and the streaming encoders (`encode.rs`, `stream.rs`), which use it alike.

use std::path::{Path, PathBuf};

use image::ImageFormat;

use crate::files;

/// Errors of the output layer.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Encoding or writing failed.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The extension names no supported format.
    #[error("{path}: unsupported output format (use .png or .exr)")]
    Format {
        /// The file.
        path: PathBuf,
    },
    /// An unknown AOV name.
    #[error("unknown AOV '{0}' (expected depth, normal, steps, material or outcome)")]
    UnknownAov(String),
    /// A streamed image went wrong: rows missing, twice or out of place, or the encoder
    /// failed.
    #[error("streaming the image: {0}")]
    Stream(String),
    /// An output that needs the surface channels (depth, normal, material) of a frame that
    /// has none ([`crate::frame::Frame::has_surface`]).
    #[error(
        "{0} needs depth, normal and material, and this frame has none: it was rendered for \
         colour only (a kernel writing ColourRecords)"
    )]
    NoSurface(String),
    /// The path cannot be written (a folder, a missing folder, a dangling link, ...).
    #[error(transparent)]
    File(#[from] files::FileError),
}

/// Result of the output layer.
pub type Result<T, E = OutputError> = std::result::Result<T, E>;

pub(super) fn write_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `path` by `f`, which writes the file it is given by path, atomically
/// ([`crate::files::write_with`]: a private temporary renamed into place; `-` the standard
/// output; FIFOs and devices written in place).
pub fn write_atomic(
    path: &Path,
    f: impl FnOnce(&Path) -> std::result::Result<(), String>,
) -> Result<()> {
    files::write_with(path, f).map_err(|e| file_err(path, e))
}

pub(super) fn file_err(path: &Path, e: files::FileError) -> OutputError {
    match e {
        files::FileError::Io {
            action: "write",
            cause,
            ..
        } => write_err(path, cause),
        other => OutputError::File(other),
    }
}

/// The image format of an output path: PNG or EXR by the extension; the standard output (`-`)
/// and special files (`/dev/null`, a FIFO) without one are PNG.
pub fn image_format(path: &Path) -> Result<ImageFormat> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => Ok(ImageFormat::Png),
        "exr" => Ok(ImageFormat::OpenExr),
        _ if matches!(
            files::destination(path),
            Ok(files::Destination::Stdout | files::Destination::InPlace(_))
        ) =>
        {
            Ok(ImageFormat::Png)
        }
        _ => Err(OutputError::Format {
            path: path.to_path_buf(),
        }),
    }
}
