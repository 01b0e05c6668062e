//! Reading scenes from RON text, with one depth limit and bounded input.
//!
//! A scene file is read only when it is a regular file of at most [`MAX_SCENE_BYTES`] (a FIFO,
//! a device or a folder is refused by name, never waited on), a UTF-8 byte order mark is
//! skipped, and the RON reader's recursion limit ([`RON_RECURSION_LIMIT`]) is far above what a
//! tree of [`MAX_DEPTH`] levels needs, on a thread with a stack that fits it, so the one limit a
//! user meets is the tree depth, reported by validation with the node's path.

use std::path::Path;

use super::validate::MAX_DEPTH;
use super::{Result, Scene, SceneError};

/// Largest scene file read by default (64 MiB; [`Scene::from_ron_file_limited`] takes another).
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// The RON reader's (and writer's) recursion limit: RON nests up to about four levels per tree
/// level (an enum variant, its fields, a list, an option), so a tree of [`MAX_DEPTH`] levels
/// always fits and deeper ones reach validation, which names them.
pub const RON_RECURSION_LIMIT: usize = 8 * MAX_DEPTH + 64;

/// Stack of the thread that reads and writes RON (the reader recurses once per nesting level):
/// text nested to the full [`RON_RECURSION_LIMIT`] parses in under 1 MiB in a debug build, so
/// this leaves a wide margin whatever the caller's own stack (it is reserved, not used).
const RON_STACK_BYTES: usize = 64 << 20;

/// The options every RON read and write of a scene uses.
fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .with_recursion_limit(RON_RECURSION_LIMIT)
}

/// Runs `f` on a thread with a stack deep enough for [`RON_RECURSION_LIMIT`] levels.
pub(super) fn with_ron_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("sdfmarch-ron".into())
            .stack_size(RON_STACK_BYTES)
            .spawn_scoped(s, f)
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .unwrap_or_else(|e| panic!("cannot start the RON reader's thread: {e}"))
    })
}

/// `value` as RON with the scene options, on the RON thread (`Err` when it cannot be written).
pub(super) fn to_ron_with<T: serde::Serialize + Sync>(
    value: &T,
    pretty: Option<ron::ser::PrettyConfig>,
) -> std::result::Result<String, ron::Error> {
    // Written as before the limit was raised (no extension header), so hashes stay as they were.
    let options = ron::Options::default().with_recursion_limit(RON_RECURSION_LIMIT);
    with_ron_stack(|| match pretty {
        Some(cfg) => options.to_string_pretty(value, cfg),
        None => options.to_string(value),
    })
}

impl Scene {
    /// Parses and validates a scene from RON text (a leading byte order mark is skipped).
    /// `file` names the source in error messages.
    pub fn from_ron_str(text: &str, file: &str) -> Result<Scene> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let parsed: std::result::Result<Scene, ron::error::SpannedError> =
            with_ron_stack(|| ron_options().from_str(text));
        let scene = parsed.map_err(|e| SceneError::Syntax {
            file: file.to_string(),
            line: e.span.start.line.max(1),
            col: e.span.start.col.max(1),
            message: match e.code {
                ron::Error::ExceededRecursionLimit => format!(
                    "nested more than {RON_RECURSION_LIMIT} levels deep: a scene tree may be at \
                     most {MAX_DEPTH} nodes deep (each Union, Translate, Round, ... is one level)"
                ),
                code => code.to_string(),
            },
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file of at most [`MAX_SCENE_BYTES`].
    pub fn from_ron_file(path: impl AsRef<Path>) -> Result<Scene> {
        Scene::from_ron_file_limited(path, MAX_SCENE_BYTES)
    }

    /// Reads, parses and validates a scene file of at most `max_bytes`: a regular file (a FIFO,
    /// a device or a folder is refused by name without waiting on it).
    pub fn from_ron_file_limited(path: impl AsRef<Path>, max_bytes: u64) -> Result<Scene> {
        let path = path.as_ref();
        let text = crate::files::read_text_limited(path, max_bytes).map_err(SceneError::File)?;
        Scene::from_ron_str(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_and_text_of_ordinary_scenes_are_what_they_were_before_the_limit_was_raised() {
        // Tuning entries and reports name scenes by this hash: raising the writer's recursion
        // limit must not change it (nor the text compare's children read).
        let seed = Scene::seed();
        let old = ron::to_string(&seed).unwrap();
        assert_eq!(seed.content_hash(), crate::fnv::fnv1a(old.as_bytes()));
        let cfg = ron::ser::PrettyConfig::new()
            .struct_names(true)
            .depth_limit(64);
        assert_eq!(
            seed.to_ron(),
            ron::ser::to_string_pretty(&seed, cfg).unwrap()
        );
    }
}
