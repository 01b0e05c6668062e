//! Scene → GLSL compute kernel generation and shaderc compilation.
