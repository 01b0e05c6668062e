//! Errors of the scene layer.

use std::path::PathBuf;

/// Why a scene could not be loaded or is not valid.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene file {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The scene file cannot be read as a scene: not a regular file (a FIFO, a device, a
    /// folder), larger than the limit, not UTF-8.
    #[error("{}", describe(.0))]
    File(crate::files::FileError),
    /// The RON text is malformed or does not match the scene format.
    #[error("{file}:{line}:{col}: {message}")]
    Syntax {
        /// File name (or `<string>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range; `path` names the node field, like `root.union[2].twist.rate`.
    #[error("{path}: {message}")]
    Invalid {
        /// The node path and field.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// Result of the scene layer.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

/// What [`SceneError::File`] says: `cannot read scene file PATH: CAUSE`, or for a file that is
/// no scene file, why (with how to raise the size limit for one over it).
fn describe(e: &crate::files::FileError) -> String {
    use crate::files::FileError;
    match e {
        FileError::Io { path, cause, .. } => {
            format!("cannot read scene file {}: {cause}", path.display())
        }
        FileError::TooLarge { .. } => format!(
            "cannot read scene file: {e} (a larger limit: --max-scene-mib on the command line, \
             Scene::from_ron_file_limited in the library)"
        ),
        other => format!("cannot read scene file: {other}"),
    }
}
