//! Reading scenes from RON text.

use std::path::Path;

use super::{Result, Scene, SceneError};

impl Scene {
    /// Parses and validates a scene from RON text. `file` names the source in error messages.
    pub fn from_ron_str(text: &str, file: &str) -> Result<Scene> {
        let options = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .with_recursion_limit(256);
        let scene: Scene = options.from_str(text).map_err(|e| SceneError::Syntax {
            file: file.to_string(),
            line: e.span.start.line.max(1),
            col: e.span.start.col.max(1),
            message: e.code.to_string(),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn from_ron_file(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_ron_str(&text, &path.display().to_string())
    }
}
