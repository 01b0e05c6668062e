//! Build script: writes the table of the GLSL library files (`OUT_DIR/library.rs`) that
//! `codegen` embeds, so the library is the folder `shaders/lib`, listed nowhere by hand; and
//! completes shaderc's link line where the system's shaderc archive needs it (below), so that
//! sdfmarch links as a dependency of any crate with no configuration of its own.
//!
//! # Linking shaderc
//!
//! The `shaderc` crate (feature `prefer-static-linking`) links `libshaderc_combined.a` from
//! `SHADERC_LIB_DIR`, the Vulkan SDK, pkg-config's `shaderc` or the system's library folder.
//! Google's and the Vulkan SDK's archive holds glslang and SPIRV-Tools; Debian's and Ubuntu's
//! (`libshaderc-dev`) holds shaderc's own ten objects only, and glslang's and SPIRV-Tools'
//! symbols live in their own static archives beside it (`glslang-dev`, `spirv-tools`). When the
//! archive the `shaderc` crate links does not define glslang, this script adds those archives
//! to the library's native libraries. They are linked whole (`+whole-archive`): a crate's
//! native libraries go on the link line before those of the crates it depends on, so with a
//! linker that reads archives in order (GNU ld) glslang would come before shaderc and resolve
//! nothing; whole archives do not depend on the order (rust-lld does not either). Being the
//! library's own native libraries, they reach every binary, test, example and doctest of this
//! crate and of every crate that depends on it. The build script itself links nothing: the
//! shaders are compiled at run time and by the tests, not here.

use std::path::{Path, PathBuf};

/// glslang's and SPIRV-Tools' static archives that Debian's `libshaderc_combined.a` needs,
/// by library name (`lib<name>.a`).
const GLSLANG_ARCHIVES: [&str; 9] = [
    "glslang",
    "MachineIndependent",
    "GenericCodeGen",
    "OSDependent",
    "OGLCompiler",
    "SPIRV",
    "SPIRV-Tools-opt",
    "SPIRV-Tools",
    "glslang-default-resource-limits",
];

/// A symbol of glslang that shaderc calls: the archive is self-contained when it defines it.
const GLSLANG_SYMBOL: &str = "_ZN7glslang17InitializeProcessEv";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=shaders/lib");
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
    println!("cargo:rerun-if-env-changed=VULKAN_SDK");
    write_library_table();
    write_build_id();
    link_glslang();
}

/// `SDFMARCH_BUILD_ID`: a fingerprint of the sources a kernel is made from (every file under
/// `src/` and `shaders/lib/`, by path and content), part of the kernel cache's key, so that a
/// build whose code generator, plan or library differs never takes another build's kernel
/// from the cache, even at the same crate version.
fn write_build_id() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "shaders/lib"] {
        collect_files(&root.join(dir), &mut files);
    }
    files.sort();
    // FNV-1a, 64 bits, twice with different offsets: a fingerprint, not a security measure.
    let mut h = [0xcbf2_9ce4_8422_2325u64, 0x8422_2325_cbf2_9ce4u64];
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            for v in &mut h {
                *v = (*v ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    };
    for f in &files {
        let rel = f.strip_prefix(root).unwrap_or(f);
        feed(rel.to_string_lossy().as_bytes());
        feed(&std::fs::read(f).unwrap_or_default());
    }
    println!(
        "cargo:rustc-env=SDFMARCH_BUILD_ID={:016x}{:016x}",
        h[0], h[1]
    );
}

/// Every file under `dir`, recursively.
fn collect_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect_files(&p, out);
        } else {
            out.push(p);
        }
    }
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

/// Adds glslang's and SPIRV-Tools' archives to the library's native libraries when the
/// `libshaderc_combined.a` the `shaderc` crate links lacks them (see the module documentation).
fn link_glslang() {
    // What the tests read: "trimmed" (glslang's SPIR-V archive linked without its
    // disassembler, below), "whole", or "bundled" (shaderc's archive linked as it is).
    println!("cargo:rustc-env=SDFMARCH_GLSLANG_SPIRV=bundled");
    let target_os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if target_os != "linux" {
        return;
    }
    let Some(dir) = shaderc_dir() else {
        return;
    };
    let combined = dir.join("libshaderc_combined.a");
    let Ok(bytes) = std::fs::read(&combined) else {
        return;
    };
    if archive_defines(&bytes, GLSLANG_SYMBOL) {
        return;
    }
    let missing: Vec<String> = GLSLANG_ARCHIVES
        .iter()
        .map(|name| format!("lib{name}.a"))
        .filter(|file| !dir.join(file).is_file())
        .collect();
    if !missing.is_empty() {
        panic!(
            "{} does not contain glslang, and its static libraries are not beside it: {} missing \
             in {} (Debian/Ubuntu: apt install glslang-dev spirv-tools; or set SHADERC_LIB_DIR to \
             a folder with a self-contained libshaderc_combined.a)",
            combined.display(),
            missing.join(", "),
            dir.display()
        );
    }
    println!("cargo:rustc-link-search=native={}", dir.display());
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    for name in GLSLANG_ARCHIVES {
        let name = if name == "SPIRV" {
            let trimmed = trimmed_spirv(&dir.join("libSPIRV.a"), &out);
            let how = if trimmed.is_some() {
                "trimmed"
            } else {
                "whole"
            };
            println!("cargo:rustc-env=SDFMARCH_GLSLANG_SPIRV={how}");
            trimmed.unwrap_or(name)
        } else {
            name
        };
        println!("cargo:rustc-link-lib=static:+whole-archive={name}");
    }
}

/// glslang's SPIR-V archive without the members no other object needs, by library name, in
/// `out` (`None`: link the archive as it is).
///
/// Linked whole, every member of `libSPIRV.a` is in every binary, and so is its static
/// initialiser: `doc.cpp`'s builds glslang's table of every opcode's operands at process
/// start (7.6 ms and 1 786 of the 2 196 page faults of `sdfmarch --version`). `doc.cpp.o` and
/// `disassemble.cpp.o` (glslang's SPIR-V disassembler, the only user of the table; shaderc
/// disassembles with SPIRV-Tools) are left out when `nm` shows that nothing else in the link
/// refers to what they define; when `ar` or `nm` is missing or fails, or something does refer
/// to them, the whole archive is linked as before.
fn trimmed_spirv(archive: &Path, out: &Path) -> Option<&'static str> {
    const DROPPED: [&str; 2] = ["doc.cpp.o", "disassemble.cpp.o"];
    const TRIMMED: &str = "sdfmarch_glslang_spirv";
    let dir = out.join("glslang-spirv-objects");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).ok()?;
    run("ar", &dir, &["x".as_ref(), archive.as_os_str()])?;
    let members: Vec<String> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| Some(e.ok()?.file_name().to_str()?.to_string()))
        .collect();
    if !DROPPED.iter().all(|d| members.iter().any(|m| m == d)) {
        return None;
    }
    let dropped_defines = nm_symbols(&dir, &DROPPED, "--defined-only")?;
    // Everything else linked whole refers to nothing they define.
    let lib = archive.parent()?;
    let kept: Vec<&str> = members
        .iter()
        .map(String::as_str)
        .filter(|m| !DROPPED.contains(m))
        .collect();
    let mut undefined = nm_symbols(&dir, &kept, "--undefined-only")?;
    for name in GLSLANG_ARCHIVES.iter().filter(|n| **n != "SPIRV") {
        let file = format!("lib{name}.a");
        undefined.extend(nm_symbols(lib, &[file.as_str()], "--undefined-only")?);
    }
    undefined.extend(nm_symbols(
        lib,
        &["libshaderc_combined.a"],
        "--undefined-only",
    )?);
    if undefined.iter().any(|u| dropped_defines.contains(u)) {
        return None;
    }
    let target = out.join(format!("lib{TRIMMED}.a"));
    let _ = std::fs::remove_file(&target);
    let mut args: Vec<&std::ffi::OsStr> = vec!["rcs".as_ref(), target.as_os_str()];
    args.extend(kept.iter().map(std::ffi::OsStr::new));
    run("ar", &dir, &args)?;
    println!("cargo:rustc-link-search=native={}", out.display());
    Some(TRIMMED)
}

/// Runs `program` in `dir`; its standard output, or `None` when it cannot run or fails.
fn run(program: &str, dir: &Path, args: &[&std::ffi::OsStr]) -> Option<String> {
    let out = std::process::Command::new(program)
        .current_dir(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The symbols `nm <which>` lists for `files` in `dir` (`--defined-only`: the external ones
/// each defines; `--undefined-only`: those each needs).
fn nm_symbols(
    dir: &Path,
    files: &[&str],
    which: &str,
) -> Option<std::collections::BTreeSet<String>> {
    let mut args: Vec<&std::ffi::OsStr> = vec![which.as_ref(), "--extern-only".as_ref()];
    args.extend(files.iter().map(std::ffi::OsStr::new));
    let listed = run("nm", dir, &args)?;
    Some(
        listed
            .lines()
            .filter_map(|l| {
                let fields: Vec<&str> = l.split_whitespace().collect();
                // "ADDRESS TYPE NAME" or "TYPE NAME" (undefined); skip "file.o:" headers.
                (fields.len() >= 2).then(|| fields[fields.len() - 1].to_string())
            })
            .collect(),
    )
}

/// The folder the `shaderc` crate's build script links shaderc from, found the way it looks:
/// `SHADERC_LIB_DIR`, then `$VULKAN_SDK/lib`, then pkg-config's `shaderc`, then the system's
/// library folder.
fn shaderc_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("SHADERC_LIB_DIR") {
        return Some(PathBuf::from(dir));
    }
    if let Some(sdk) = std::env::var_os("VULKAN_SDK") {
        return Some(PathBuf::from(sdk).join("lib"));
    }
    if let Some(dir) = pkg_config_libdir("shaderc") {
        return Some(dir);
    }
    let arch = match std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default() {
        a if a == "x86" => "i386".to_string(),
        a => a,
    };
    [
        format!("/usr/lib/{arch}-linux-gnu"),
        "/usr/lib64".into(),
        "/usr/lib".into(),
    ]
    .into_iter()
    .map(PathBuf::from)
    .find(|d| d.is_dir())
}

/// `pkg-config --variable=libdir NAME`, when pkg-config is there and knows the package.
fn pkg_config_libdir(name: &str) -> Option<PathBuf> {
    let out = std::process::Command::new("pkg-config")
        .args(["--variable=libdir", name])
        .output()
        .ok()?;
    let dir = String::from_utf8(out.stdout).ok()?;
    let dir = dir.trim();
    (out.status.success() && !dir.is_empty()).then(|| PathBuf::from(dir))
}

/// Whether a Unix `ar` archive's symbol index (GNU `/` or `/SYM64/`) lists `symbol` as defined.
fn archive_defines(archive: &[u8], symbol: &str) -> bool {
    let Some(rest) = archive.strip_prefix(b"!<arch>\n") else {
        return false;
    };
    let Some(header) = rest.get(..60) else {
        return false;
    };
    let name = &header[..16];
    let width = if name.starts_with(b"/SYM64/") {
        8
    } else if name.starts_with(b"/ ") {
        4
    } else {
        return false;
    };
    let size: usize = match std::str::from_utf8(&header[48..58]) {
        Ok(s) => s.trim().parse().unwrap_or(0),
        Err(_) => return false,
    };
    let Some(index) = rest.get(60..60 + size) else {
        return false;
    };
    let read = |at: usize| -> Option<usize> {
        let b = index.get(at..at + width)?;
        Some(b.iter().fold(0usize, |v, &x| (v << 8) | x as usize))
    };
    let Some(count) = read(0) else {
        return false;
    };
    let Some(names) = index.get(width * (count + 1)..) else {
        return false;
    };
    names
        .split(|&b| b == 0)
        .take(count)
        .any(|n| n == symbol.as_bytes())
}
