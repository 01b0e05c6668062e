//! The static GLSL library (`shaders/lib/*.glsl`), embedded so that compiling a kernel needs no
//! files on disk. Each file is one piece: a primitive, an operator, a warp, the marcher, a
//! shading feature; the generated kernel `#include`s only the pieces its scene uses.

// `LIBRARY`: every `shaders/lib/*.glsl` file, listed by build.rs.
include!(concat!(env!("OUT_DIR"), "/library.rs"));

/// The source of `shaders/test/dtrig_test.comp`: a standalone entry point (no sdfmarch ABI) that
/// writes double sin and cos of binding 0's inputs interleaved to binding 1, local_size_x 64.
/// Compile it with [`super::compile_glsl`].
pub const DTRIG_TEST_COMP: &str = include_str!("../../shaders/test/dtrig_test.comp");

/// The source of `shaders/test/dpow_test.comp`: a standalone entry point (no sdfmarch ABI) that
/// writes `dpow(x, y)` of binding 0's interleaved (x, y) pairs to binding 1, local_size_x 64.
pub const DPOW_TEST_COMP: &str = include_str!("../../shaders/test/dpow_test.comp");

/// The static GLSL library: (file name, text) of every `shaders/lib/*.glsl` file a kernel may
/// include.
pub fn library_sources() -> &'static [(&'static str, &'static str)] {
    LIBRARY
}

/// The text of one library file by its include name.
pub fn library_source(name: &str) -> Option<&'static str> {
    LIBRARY.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// `source` with every `#include "name"` line of a library file replaced by that file's text
/// (recursively), as the compiler sees it.
pub fn expand_includes(source: &str) -> String {
    let mut out = String::with_capacity(source.len() * 4);
    for line in source.lines() {
        match include_name(line).and_then(library_source) {
            Some(text) => {
                out.push_str(&expand_includes(text));
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

/// The file name of an `#include "name"` line.
pub fn include_name(line: &str) -> Option<&str> {
    let rest = line.trim().strip_prefix("#include")?.trim();
    rest.strip_prefix('"')?.strip_suffix('"')
}
