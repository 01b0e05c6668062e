//! `sdfmarch info`: what a scene holds (features, bounds, Lipschitz bounds, warnings), or its
//! generated kernel.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Result;

use super::args::SceneArg;
use sdfmarch::Precision;
use sdfmarch::abi::RecordLayout;
use sdfmarch::codegen::{self, Variant};
use sdfmarch::files;
use sdfmarch::frame::output;

/// Which record the emitted kernel writes per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Record {
    /// The 16-byte colour record: the kernel `render` runs for a PNG alone.
    Colour,
    /// The full 48-byte record: the kernel of renders with EXR, `--aov`, `--frame` or
    /// `--shard`, and of `compare`.
    Full,
}

/// What `--emit` prints or writes instead of the summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// The generated GLSL kernel (text).
    Glsl,
    /// Its SPIR-V (binary).
    Spirv,
}

#[derive(clap::Args)]
pub struct InfoArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// Instead of the summary, emit the generated kernel: its GLSL or its SPIR-V, to the
    /// standard output or to --output.
    #[arg(long, value_enum, value_name = "glsl|spirv")]
    emit: Option<Emit>,
    /// Where --emit writes (`-`: the standard output, the default for GLSL; SPIR-V is binary and
    /// goes to the standard output only when it is not a terminal).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Precision of the emitted kernel.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    /// Variant of the emitted kernel.
    #[arg(long, value_enum, default_value = "specialised")]
    kernel: Variant,
    /// Record the emitted kernel writes: `colour`, as `render` to a PNG alone runs it, or
    /// `full`, as renders with EXR, AOVs, frame files or shards and `compare` run it.
    #[arg(long, value_enum, default_value = "colour")]
    record: Record,
    /// With --emit spirv: compile with debug information (OpName for the variables, OpLine
    /// with the source's lines, the source itself), for debuggers and disassemblers.
    #[arg(long)]
    debug_info: bool,
}

/// Writes the emitted kernel of `scene` to `args.output` (or the standard output).
fn emit(args: &InfoArgs, kind: Emit, scene: &sdfmarch::scene::Scene) -> Result<()> {
    let out = args.output.clone().unwrap_or_else(|| PathBuf::from("-"));
    let dest = files::destination(&out)?;
    let to_stdout = dest == files::Destination::Stdout;
    if kind == Emit::Spirv && to_stdout && std::io::stdout().is_terminal() {
        anyhow::bail!(
            "--emit spirv writes binary: give -o FILE (e.g. -o kernel.spv) or redirect the \
             standard output"
        );
    }
    output::check_file_writable(&out)?;
    let kernel = codegen::generate(scene, &scene.analyse(), args.precision, args.kernel)
        .with_record_layout(match args.record {
            Record::Colour => RecordLayout::Colour,
            Record::Full => RecordLayout::Full,
        });
    codegen::fits(&kernel)?;
    let bytes: Vec<u8> = match kind {
        Emit::Glsl => kernel.standalone_source().into_bytes(),
        Emit::Spirv if args.debug_info => codegen::compile_with_debug_info(&kernel)?
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .collect(),
        Emit::Spirv => codegen::compile(&kernel)?
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .collect(),
    };
    output::write_file_atomic(&out, &bytes)?;
    if !to_stdout {
        super::print::say!(
            "wrote {} bytes of {} to {}",
            bytes.len(),
            if kind == Emit::Glsl { "GLSL" } else { "SPIR-V" },
            out.display()
        );
    }
    Ok(())
}

/// Runs `sdfmarch info`.
pub fn run(args: InfoArgs) -> Result<()> {
    if args.debug_info && args.emit != Some(Emit::Spirv) {
        anyhow::bail!("--debug-info is for the SPIR-V: give --emit spirv");
    }
    if args.record != Record::Colour && args.emit.is_none() {
        anyhow::bail!("--record is the emitted kernel's: give --emit glsl or --emit spirv");
    }
    if args.output.is_some() && args.emit.is_none() {
        anyhow::bail!("--output is where --emit writes: give --emit glsl or --emit spirv");
    }
    let (scene, name) = args.scene.load()?;
    if let Some(kind) = args.emit {
        return emit(&args, kind, &scene);
    }
    let a = scene.analyse();
    use std::fmt::Write as _;
    let mut t = String::new();
    let _ = writeln!(t, "scene: {name}");
    let _ = writeln!(
        t,
        "nodes: {}, primitives: {}, materials: {}",
        scene.root.node_count(),
        scene.root.primitive_count(),
        a.materials.materials.len()
    );
    let features: Vec<String> = a.features.iter().map(|f| f.to_string()).collect();
    let _ = writeln!(t, "features: {}", features.join(", "));
    let b = a.root().bounds;
    let _ = writeln!(
        t,
        "bounds: min ({:.4}, {:.4}, {:.4}) max ({:.4}, {:.4}, {:.4})",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
    );
    let _ = writeln!(t, "Lipschitz bound of the scene: {:.4}", a.lipschitz());
    for n in &a.nodes {
        if matches!(n.kind, "twist" | "bend" | "displace") {
            let reach = n
                .reach
                .map(|r| format!(" (holds within radius {r:.4} of the axis; rescaled beyond)"))
                .unwrap_or_default();
            let _ = writeln!(t, "  {}: Lipschitz bound {:.4}{reach}", n.path, n.lipschitz);
        }
    }
    // Stiff and extreme scenes: what they cost in steps (sdfmarch::scene::numerics).
    for w in sdfmarch::scene::numerics::warnings(&scene, &a) {
        let _ = writeln!(t, "warning: {}", w.message);
    }
    super::print::out_str(&t)
}
