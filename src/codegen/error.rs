//! Errors of kernel compilation and SPIR-V reflection.

/// What can go wrong turning a generated kernel into SPIR-V, or reading SPIR-V back.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// shaderc could not be initialised (compiler or options object).
    #[error("shaderc initialisation failed: {0}")]
    Init(String),
    /// The GLSL did not compile. `file` and `line` locate the first error (the generated kernel's
    /// name or a library file's); `context` quotes that line with a couple of lines around it.
    #[error("GLSL compile error in {file}:{line}: {message}\n{context}\nall messages:\n{log}")]
    Compile {
        /// The source the first error is in: the kernel's name or a library file name.
        file: String,
        /// 1-based line of the first error in that source (0 when shaderc named none).
        line: u32,
        /// The first error message.
        message: String,
        /// The offending line with the lines around it, each prefixed by its number (`>` marks it).
        context: String,
        /// Every message shaderc printed.
        log: String,
    },
    /// Some other shaderc failure (internal error, invalid stage, …).
    #[error("shaderc failed: {0}")]
    Shaderc(String),
    /// The scene does not fit a kernel (its scene data beyond the storage buffers' limits).
    #[error("the scene is too large for a kernel: {0}")]
    TooLarge(String),
    /// The SPIR-V words are not a module this reflection understands.
    #[error("malformed SPIR-V: {0}")]
    Spirv(String),
}

/// Result of codegen operations.
pub type Result<T, E = CodegenError> = std::result::Result<T, E>;
