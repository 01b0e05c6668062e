//! `sdfmarch merge`: the shards of a render (`render --shard I/N`) into its image.

use super::print::say;
use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::PngArg;
use sdfmarch::frame::output;
use sdfmarch::frame::part;

/// Merge the partial frame files of `render --shard I/N` into one image.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The partial frame files, in any order: every shard 1..N of one render, each once.
    #[arg(required = true, value_name = "PARTS")]
    parts: Vec<PathBuf>,
    /// The image (.png tone-mapped, .exr linear float with every AOV; `-`: PNG to the
    /// standard output).
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    png: PngArg,
}

/// Runs `sdfmarch merge`: refuses missing, duplicate or mismatched shards by name, then
/// streams their rows into the image (written atomically).
pub fn run(args: MergeArgs) -> Result<()> {
    output::check_writable(&args.output)?;
    let png = args.png.for_image(&args.output)?;
    let h = part::merge(&args.parts, &args.output, png)
        .with_context(|| format!("merging into {}", args.output.display()))?;
    if !super::quiet::on() {
        say!(
            "merged {} shards of {} ({}x{}, {} on {}) -> {}",
            h.shards,
            h.meta.scene,
            h.width,
            h.height,
            h.meta.backend,
            h.meta.device,
            args.output.display()
        );
    }
    Ok(())
}
