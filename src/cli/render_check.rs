//! `sdfmarch render`'s checks of its flags and outputs, made before any work (the scene is not
//! even read): what would fail after the render, or silently replace one output by another.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};

use super::args::PngArg;
use sdfmarch::files;
use sdfmarch::frame::output::{self, Aov};
use sdfmarch::render::Backend;

/// What the checks read of `render`'s flags (`render.rs` makes it of its arguments, so this
/// file takes nothing from that one).
pub(super) struct Planned<'a> {
    /// `--backend`.
    pub(super) backend: Backend,
    /// `--max-error` is given.
    pub(super) max_error: bool,
    /// The Vulkan-only flags given, by name.
    pub(super) vulkan_only: Vec<&'static str>,
    /// `--shard` is given.
    pub(super) shard: bool,
    /// `--aov`.
    pub(super) aov: &'a [Aov],
    /// `--frame`.
    pub(super) frame: Option<&'a Path>,
    /// `--json`.
    pub(super) json: Option<&'a Path>,
    /// `--png-compression`.
    pub(super) png: &'a PngArg,
}

/// Refuses, before any work, what cannot succeed: Vulkan-only flags with `--backend cpu`, an
/// output, AOV, JSON or frame file that cannot be written (a missing folder, a name ending in
/// `/`), AOVs beside the standard output, two outputs on the standard output, two outputs
/// naming the same file.
pub(super) fn check_args(args: &Planned<'_>, out: &Path) -> Result<()> {
    if args.backend == Backend::Cpu && args.max_error {
        anyhow::bail!(
            "--max-error: the error-budget study times configurations on a Vulkan device; use \
             --backend vulkan"
        );
    }
    if args.backend == Backend::Cpu {
        let given = &args.vulkan_only;
        if !given.is_empty() {
            anyhow::bail!(
                "{} only {} to --backend vulkan; the CPU reference has no device, tiles, \
                 workgroups, kernel variants or kernel cache: drop {}",
                given.join(", "),
                if given.len() == 1 { "applies" } else { "apply" },
                if given.len() == 1 { "it" } else { "them" }
            );
        }
    }
    if args.shard {
        let given: Vec<&str> = [
            ("--aov", !args.aov.is_empty()),
            ("--frame", args.frame.is_some()),
            ("--png-compression", args.png.given()),
            (
                "-o -",
                files::destination(out)? == files::Destination::Stdout,
            ),
        ]
        .into_iter()
        .filter_map(|(n, g)| g.then_some(n))
        .collect();
        if !given.is_empty() {
            let (verb, them) = if given.len() == 1 {
                ("needs", "it")
            } else {
                ("need", "them")
            };
            anyhow::bail!(
                "--shard writes a partial frame file for `sdfmarch merge`; {} {verb} the whole \
                 frame: give {them} to merge's image, or render without --shard",
                given.join(", ")
            );
        }
        let ext = out.extension().map(|e| e.to_ascii_lowercase());
        if ext.as_ref().is_some_and(|e| e == "png" || e == "exr") {
            anyhow::bail!(
                "--shard -o {}: a shard writes a partial frame file for `sdfmarch merge`, not an \
                 image: name it .sdfpart (e.g. -o {}), and give the image's name to merge's -o",
                out.display(),
                out.with_extension("sdfpart").display()
            );
        }
        output::check_file_writable(out).context("--shard's partial frame file")?;
    } else {
        output::check_writable(out)?;
        args.png.for_image(out)?;
    }
    let image_to_stdout = files::destination(out)? == files::Destination::Stdout;
    if !args.aov.is_empty() && image_to_stdout {
        anyhow::bail!(
            "--aov writes files beside the output: give -o FILE, not the standard output"
        );
    }
    if let Some(json) = args.json {
        output::check_file_writable(json).context("--json")?;
    }
    if let Some(frame) = args.frame {
        output::check_file_writable(frame).context("--frame")?;
    }
    for aov in args.aov {
        let path = output::aov_path(out, *aov);
        output::check_file_writable(&path).with_context(|| format!("--aov {}", aov.name()))?;
    }
    let outputs = outputs(args, out);
    one_on_stdout(&outputs)?;
    no_file_twice(&outputs)
}

/// Every output of a render as it will be written: the flag that names it and its path (`-o`,
/// `--json`, `--frame`, and each `--aov`'s file beside `-o`).
fn outputs(args: &Planned<'_>, out: &Path) -> Vec<(String, PathBuf)> {
    let mut all = vec![("-o".to_string(), out.to_path_buf())];
    all.extend(args.json.map(|p| ("--json".to_string(), p.to_path_buf())));
    all.extend(args.frame.map(|p| ("--frame".to_string(), p.to_path_buf())));
    for aov in args.aov {
        let flag = format!("--aov {}'s heat map", aov.name());
        all.push((flag, output::aov_path(out, *aov)));
    }
    all
}

/// Refuses two outputs on the standard output: the PNG, the JSON and the frame would be mixed.
fn one_on_stdout(outputs: &[(String, PathBuf)]) -> Result<()> {
    let on: Vec<String> = outputs
        .iter()
        .filter(|(_, p)| super::print::is_stdout(p))
        .map(|(flag, p)| format!("{flag} {}", p.display()))
        .collect();
    match on.as_slice() {
        [a, b] => {
            anyhow::bail!("{a} and {b} both want the standard output: give one of them a FILE")
        }
        [first @ .., last] if !first.is_empty() => anyhow::bail!(
            "{} and {last} all want the standard output: give all but one of them a FILE",
            first.join(", ")
        ),
        _ => Ok(()),
    }
}

/// Where a regular output will be written, for comparing two outputs: the file a link names,
/// in its folder's canonical path where the folder exists. `None` for the standard output and
/// special files (two outputs may go to `/dev/null`).
fn written_at(path: &Path) -> Option<PathBuf> {
    let files::Destination::Replace(target) = files::destination(path).ok()? else {
        return None;
    };
    let name = target.file_name()?;
    let folder = match target.parent() {
        Some(f) if !f.as_os_str().is_empty() => f.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(match std::fs::canonicalize(&folder) {
        Ok(f) => f.join(name),
        Err(_) => target.clone(),
    })
}

/// Refuses two outputs that name the same file: one would silently replace the other.
fn no_file_twice(outputs: &[(String, PathBuf)]) -> Result<()> {
    let at: Vec<Option<PathBuf>> = outputs.iter().map(|(_, p)| written_at(p)).collect();
    for (i, a) in outputs.iter().enumerate() {
        for (j, b) in outputs.iter().enumerate().skip(i + 1) {
            // `--aov depth,depth` writes the one heat map twice, the same bytes.
            if a.0 != b.0 && at[i].is_some() && at[i] == at[j] {
                anyhow::bail!(
                    "{} {} and {} {} name the same file: one would replace the other; give \
                     each output its own file",
                    a.0,
                    a.1.display(),
                    b.0,
                    b.1.display()
                );
            }
        }
    }
    Ok(())
}
