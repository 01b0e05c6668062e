//! GLSL → SPIR-V with shaderc, the library `#include`s resolved from the embedded sources.

use super::Kernel;
use super::error::{CodegenError, Result};
use super::library::library_source;

/// Lines of context printed on each side of the line a compile error points at.
const CONTEXT_LINES: usize = 2;

/// Compiles a kernel to SPIR-V words (Vulkan 1.1, optimised for performance). A GLSL error is
/// reported as [`CodegenError::Compile`], naming and quoting the line it points at.
/// A kernel whose scene does not fit ([`Kernel::too_large`]) is refused as
/// [`CodegenError::TooLarge`].
pub fn compile(kernel: &Kernel) -> Result<Vec<u32>> {
    fits(kernel)?;
    compile_glsl(Kernel::NAME, &kernel.source)
}

/// [`CodegenError::TooLarge`] for a kernel whose scene does not fit ([`Kernel::too_large`]).
pub fn fits(kernel: &Kernel) -> Result<()> {
    match &kernel.too_large {
        Some(why) => Err(CodegenError::TooLarge(why.clone())),
        None => Ok(()),
    }
}

/// [`compile`] with debug information (shaderc's `set_generate_debug_info`): `OpName`s for the
/// variables and functions, `OpLine`s into the source, and the source in `OpSource`. Not
/// optimised, so that the names survive.
pub fn compile_with_debug_info(kernel: &Kernel) -> Result<Vec<u32>> {
    fits(kernel)?;
    compile_glsl_options(Kernel::NAME, &kernel.source, true)
}

/// Compiles any compute shader source (for example [`super::DTRIG_TEST_COMP`]) the way
/// [`compile`] does; `name` is the name errors refer to.
pub fn compile_glsl(name: &str, source: &str) -> Result<Vec<u32>> {
    compile_glsl_options(name, source, false)
}

/// The first line of every generated kernel: glslang keeps its built-in symbol tables per
/// version, so the compiler's start-up compiles a shader of this version. 430, the first
/// version with compute shaders in core, rather than 450: glslang builds the tables of every
/// stage the version has, and 450 adds eight (ray tracing, mesh, task), which doubled the
/// start-up (a trivial compute shader in `glslangValidator` 56–84 against 119–169 ms); the
/// kernels use nothing of 450, and their SPIR-V is the same bits.
pub(super) const KERNEL_VERSION: &str = "#version 430\n";

/// A compiler kept alive for the process, and how long its start-up took. glslang builds its
/// built-in symbol tables (every stage's, for a version) at the first compile and drops them
/// when shaderc releases its last compiler: with a compiler made and released per compile,
/// every compile built them again, some 0.07 s of each (a kernel of the seed 0.12 s, 0.05 s
/// without). `None` when no compiler could be made (each compile then reports why).
static COMPILER: std::sync::OnceLock<Option<(shaderc::Compiler, std::time::Duration)>> =
    std::sync::OnceLock::new();

/// Makes the process's compiler and builds glslang's tables for the kernels' header, once.
fn compiler_started() -> Option<&'static (shaderc::Compiler, std::time::Duration)> {
    COMPILER
        .get_or_init(|| {
            let start = std::time::Instant::now();
            let compiler = shaderc::Compiler::new().ok()?;
            let warm = format!("{KERNEL_VERSION}layout(local_size_x = 1) in;\nvoid main() {{}}\n");
            let _ = compiler.compile_into_spirv(
                &warm,
                shaderc::ShaderKind::Compute,
                "start-up",
                "main",
                None,
            );
            Some((compiler, start.elapsed()))
        })
        .as_ref()
}

/// How long the compiler's start-up took in this process (glslang's built-in symbol tables for
/// the kernels' version: a new process pays it once, at its first compile), or `None` before
/// the first compile. [`compile`] and [`compile_glsl`] start it when it has not started.
pub fn compiler_startup() -> Option<std::time::Duration> {
    COMPILER.get()?.as_ref().map(|(_, took)| *took)
}

fn compile_glsl_options(name: &str, source: &str, debug_info: bool) -> Result<Vec<u32>> {
    compiler_started();
    let compiler = shaderc::Compiler::new().map_err(|e| CodegenError::Init(e.to_string()))?;
    let mut options =
        shaderc::CompileOptions::new().map_err(|e| CodegenError::Init(e.to_string()))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_1 as u32,
    );
    if debug_info {
        options.set_generate_debug_info();
        options.set_optimization_level(shaderc::OptimizationLevel::Zero);
    } else {
        options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    }
    options.set_include_callback(|requested, _kind, _from, _depth| {
        library_source(requested)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: requested.to_string(),
                content: content.to_string(),
            })
            .ok_or_else(|| format!("no library file named '{requested}'"))
    });
    match compiler.compile_into_spirv(
        source,
        shaderc::ShaderKind::Compute,
        name,
        "main",
        Some(&options),
    ) {
        Ok(artifact) => Ok(artifact.as_binary().to_vec()),
        Err(shaderc::Error::CompilationError(_, log)) => Err(compile_error(name, source, &log)),
        Err(e) => Err(CodegenError::Shaderc(e.to_string())),
    }
}

/// Builds the error of a failed compile from shaderc's log (`file:line: error: message` lines).
fn compile_error(name: &str, source: &str, log: &str) -> CodegenError {
    let first = log
        .lines()
        .find(|l| l.contains(": error:"))
        .or_else(|| log.lines().find(|l| !l.trim().is_empty()))
        .unwrap_or("");
    let (file, line, message) = match first.split_once(": error:") {
        Some((loc, msg)) => {
            let (file, line) = match loc.rsplit_once(':') {
                Some((f, l)) => (f.to_string(), l.trim().parse().unwrap_or(0)),
                None => (loc.to_string(), 0),
            };
            (file, line, msg.trim().to_string())
        }
        None => (name.to_string(), 0, first.trim().to_string()),
    };
    let text = if file == name {
        Some(source)
    } else {
        library_source(&file)
    };
    let context = match text {
        Some(t) if line > 0 => quote(t, line as usize),
        _ => String::new(),
    };
    CodegenError::Compile {
        file,
        line,
        message,
        context,
        log: log.trim_end().to_string(),
    }
}

/// Lines `line - 2 ..= line + 2` of a text, numbered, with `>` on `line`.
fn quote(text: &str, line: usize) -> String {
    let lo = line.saturating_sub(CONTEXT_LINES).max(1);
    let hi = line + CONTEXT_LINES;
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(n, _)| (lo..=hi).contains(n))
        .map(|(n, l)| format!("{} {n:5} | {l}\n", if n == line { '>' } else { ' ' }))
        .collect()
}
