//! `sdfmarch merge`: the shards of a render (`render --shard I/N`) into its image.

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use image::ImageFormat;
use sdfmarch::frame::encode::PngCompression;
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
    /// How hard a PNG image is compressed (lossless either way): `fast` (fdeflate, the
    /// default), `balanced` (zlib level 6: some 40 % smaller, an order of magnitude slower) or
    /// `best` (level 9). Refused with an EXR image.
    #[arg(long, value_enum)]
    png_compression: Option<PngCompression>,
}

/// Runs `sdfmarch merge`: refuses missing, duplicate or mismatched shards by name, then
/// streams their rows into the image (written atomically).
pub fn run(args: MergeArgs) -> Result<()> {
    output::check_writable(&args.output)?;
    if args.png_compression.is_some() && output::image_format(&args.output)? != ImageFormat::Png {
        anyhow::bail!(
            "--png-compression: {} is an EXR image (ZIP-compressed, lossless); the flag applies \
             to a PNG image",
            args.output.display()
        );
    }
    let png = args.png_compression.unwrap_or_default();
    let h = part::merge(&args.parts, &args.output, png)
        .with_context(|| format!("merging into {}", args.output.display()))?;
    if !super::quiet::on() {
        eprintln!(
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
