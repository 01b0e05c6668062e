//! What the reports take from the code generator and the device beyond a scene's render: GLSL
//! kernels they bring themselves (the bench's hand-written baselines) compiled and made into a
//! pipeline as the generated kernels are, and the run-time flags a scene's kernels run with.

use std::sync::Arc;
use std::time::{Duration, Instant};

use super::{Context, Kernel, Result};
use crate::codegen;
use crate::scene::Scene;

pub use crate::codegen::{
    CodegenError, after_version_line, compile_glsl, compiler_startup, source_with_record_layout,
};

/// The `pc.flags` with which a scene's all-features kernel renders what its specialised kernel
/// renders ([`codegen::runtime_flags`]).
pub fn runtime_flags(scene: &Scene) -> u32 {
    codegen::runtime_flags(&scene.analyse(), scene)
}

/// The builtins a scene's f32 specialised kernel calls that [`super::SoftBuiltins`] can
/// replace ([`codegen::Kernel::replaceable_builtins`]).
pub fn builtin_uses(scene: &Scene) -> super::SoftBuiltins {
    codegen::generate(
        scene,
        &scene.analyse(),
        crate::precision::Precision::F32,
        codegen::Variant::Specialised,
    )
    .replaceable_builtins()
}

/// The pipeline of a GLSL kernel that follows [`crate::abi`], compiled as the generated kernels
/// are (shaderc, optimised; `name` is what errors call it), with its compile and pipeline times.
pub fn source_kernel(
    ctx: &Context,
    name: &str,
    source: &str,
    data: &[Vec<u8>],
    workgroup: [u32; 2],
) -> Result<(Arc<Kernel>, Duration, Duration)> {
    let start = Instant::now();
    let words = compile_glsl(name, source)?;
    let compile = start.elapsed();
    let start = Instant::now();
    let kernel = ctx.pipeline_with_data(&words, workgroup, &data.to_vec().into())?;
    Ok((kernel, compile, start.elapsed()))
}
