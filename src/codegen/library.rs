//! The static GLSL library (`shaders/*.glsl`), embedded so that compiling a kernel needs no
//! files on disk. Each file is one piece: a primitive, an operator, a warp, the marcher, a
//! shading feature; the generated kernel `#include`s only the pieces its scene uses.

/// Every library file: (file name as `#include`d, text).
static LIBRARY: &[(&str, &str)] = &[
    ("abi.glsl", include_str!("../../shaders/abi.glsl")),
    ("common.glsl", include_str!("../../shaders/common.glsl")),
    ("dtrig.glsl", include_str!("../../shaders/dtrig.glsl")),
    ("dpow.glsl", include_str!("../../shaders/dpow.glsl")),
    ("fsincos.glsl", include_str!("../../shaders/fsincos.glsl")),
    ("cull.glsl", include_str!("../../shaders/cull.glsl")),
    (
        "ray_bounds.glsl",
        include_str!("../../shaders/ray_bounds.glsl"),
    ),
    (
        "trig_reduce.glsl",
        include_str!("../../shaders/trig_reduce.glsl"),
    ),
    (
        "sdf_sphere.glsl",
        include_str!("../../shaders/sdf_sphere.glsl"),
    ),
    ("sdf_box.glsl", include_str!("../../shaders/sdf_box.glsl")),
    (
        "sdf_plane.glsl",
        include_str!("../../shaders/sdf_plane.glsl"),
    ),
    (
        "sdf_torus.glsl",
        include_str!("../../shaders/sdf_torus.glsl"),
    ),
    (
        "sdf_cylinder.glsl",
        include_str!("../../shaders/sdf_cylinder.glsl"),
    ),
    (
        "sdf_capsule.glsl",
        include_str!("../../shaders/sdf_capsule.glsl"),
    ),
    (
        "op_smooth_min.glsl",
        include_str!("../../shaders/op_smooth_min.glsl"),
    ),
    (
        "op_smooth_max.glsl",
        include_str!("../../shaders/op_smooth_max.glsl"),
    ),
    (
        "op_displace.glsl",
        include_str!("../../shaders/op_displace.glsl"),
    ),
    (
        "warp_twist.glsl",
        include_str!("../../shaders/warp_twist.glsl"),
    ),
    (
        "warp_bend.glsl",
        include_str!("../../shaders/warp_bend.glsl"),
    ),
    (
        "warp_repeat.glsl",
        include_str!("../../shaders/warp_repeat.glsl"),
    ),
    (
        "warp_repeat_limited.glsl",
        include_str!("../../shaders/warp_repeat_limited.glsl"),
    ),
    ("march.glsl", include_str!("../../shaders/march.glsl")),
    (
        "march_relaxed.glsl",
        include_str!("../../shaders/march_relaxed.glsl"),
    ),
    (
        "normal_central.glsl",
        include_str!("../../shaders/normal_central.glsl"),
    ),
    (
        "normal_tetrahedron.glsl",
        include_str!("../../shaders/normal_tetrahedron.glsl"),
    ),
    ("ao.glsl", include_str!("../../shaders/ao.glsl")),
    ("shadow.glsl", include_str!("../../shaders/shadow.glsl")),
    ("checker.glsl", include_str!("../../shaders/checker.glsl")),
    ("specular.glsl", include_str!("../../shaders/specular.glsl")),
    (
        "background.glsl",
        include_str!("../../shaders/background.glsl"),
    ),
    ("camera.glsl", include_str!("../../shaders/camera.glsl")),
    (
        "driver_limits.glsl",
        include_str!("../../shaders/driver_limits.glsl"),
    ),
    ("pixel.glsl", include_str!("../../shaders/pixel.glsl")),
];

/// The source of `shaders/dtrig_test.comp`: a standalone entry point (no sdfmarch ABI) that
/// writes double sin and cos of binding 0's inputs interleaved to binding 1, local_size_x 64.
/// Compile it with [`super::compile_glsl`].
pub const DTRIG_TEST_COMP: &str = include_str!("../../shaders/dtrig_test.comp");

/// The source of `shaders/dpow_test.comp`: a standalone entry point (no sdfmarch ABI) that
/// writes `dpow(x, y)` of binding 0's interleaved (x, y) pairs to binding 1, local_size_x 64.
pub const DPOW_TEST_COMP: &str = include_str!("../../shaders/dpow_test.comp");

/// The static GLSL library: (file name, text) of every `shaders/*.glsl` file a kernel may include.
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
