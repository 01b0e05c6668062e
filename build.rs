//! Build script: compiles every entry point (`shaders/{golden,bench,test}/*.comp`) to SPIR-V in
//! `OUT_DIR` with shaderc, their `#include`s resolved from the library `shaders/lib`, so a broken
//! shader breaks the build; and writes the table of the library files (`OUT_DIR/library.rs`)
//! that `codegen` embeds, so the library is the folder, listed nowhere by hand. (Linking shaderc
//! on Debian: see `.cargo/config.toml`.)

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
    write_library_table();
    compile_shaders();
}

/// `OUT_DIR/library.rs`: `LIBRARY`, every `shaders/lib/*.glsl` by name with its text
/// (`include_str!`), sorted by name.
fn write_library_table() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/lib");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("read shaders/lib")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "glsl"))
        .collect();
    files.sort();
    let mut table = String::from(
        "/// Every library file (`shaders/lib/*.glsl`): (file name as `#include`d, text).\n\
         static LIBRARY: &[(&str, &str)] = &[\n",
    );
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy();
        table.push_str(&format!(
            "    ({name:?}, include_str!({:?})),\n",
            f.display().to_string()
        ));
    }
    table.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    std::fs::write(out.join("library.rs"), table).expect("write library.rs");
}

fn compile_shaders() {
    let library_dir = Path::new("shaders/lib");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut comps: Vec<PathBuf> = ["golden", "bench", "test"]
        .iter()
        .filter_map(|d| std::fs::read_dir(Path::new("shaders").join(d)).ok())
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "comp"))
        .collect();
    comps.sort();
    for path in comps {
        let source = std::fs::read_to_string(&path).expect("read shader");
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        options.set_target_env(
            shaderc::TargetEnv::Vulkan,
            shaderc::EnvVersion::Vulkan1_1 as u32,
        );
        let include_dir = library_dir.to_path_buf();
        options.set_include_callback(move |name, _ty, _from, _depth| {
            let p = include_dir.join(name);
            std::fs::read_to_string(&p)
                .map(|content| shaderc::ResolvedInclude {
                    resolved_name: p.display().to_string(),
                    content,
                })
                .map_err(|e| format!("{}: {e}", p.display()))
        });
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        match compiler.compile_into_spirv(
            &source,
            shaderc::ShaderKind::Compute,
            &name,
            "main",
            Some(&options),
        ) {
            Ok(artifact) => {
                let out = out_dir.join(format!("{name}.spv"));
                std::fs::write(&out, artifact.as_binary_u8()).expect("write spirv");
            }
            Err(e) => panic!("shader {} failed to compile:\n{e}", path.display()),
        }
    }
}
