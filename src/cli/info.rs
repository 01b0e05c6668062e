//! `sdfmarch info`: what a scene holds (features, bounds, Lipschitz bounds, warnings), or its
//! generated kernel.

use std::path::PathBuf;

use anyhow::Result;

use super::args::SceneArg;
use sdfmarch::Precision;
use sdfmarch::codegen::{self, Variant};
use sdfmarch::frame::output;

#[derive(clap::Args)]
pub struct InfoArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// Print the generated kernel (`--emit glsl`) or write its SPIR-V (`--emit spirv FILE`)
    /// instead of the summary.
    #[arg(long, num_args = 1..=2, value_names = ["glsl|spirv", "FILE"])]
    emit: Vec<String>,
    /// Precision of the emitted kernel.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    /// Variant of the emitted kernel.
    #[arg(long, value_enum, default_value = "specialised")]
    kernel: Variant,
}

/// Runs `sdfmarch info`.
pub fn run(args: InfoArgs) -> Result<()> {
    let (scene, name) = args.scene.load()?;
    let a = scene.analyse();
    if let Some(kind) = args.emit.first() {
        let kernel = codegen::generate(&scene, &a, args.precision, args.kernel);
        match kind.as_str() {
            "glsl" => print!("{}", kernel.source),
            "spirv" => {
                let Some(file) = args.emit.get(1).map(PathBuf::from) else {
                    anyhow::bail!(
                        "--emit spirv needs a FILE to write, e.g. --emit spirv kernel.spv"
                    );
                };
                let words = codegen::compile(&kernel)?;
                let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                output::write_file_atomic(&file, &bytes)?;
                println!(
                    "wrote {} bytes of SPIR-V to {}",
                    bytes.len(),
                    file.display()
                );
            }
            other => anyhow::bail!("--emit {other}: expected glsl or spirv"),
        }
        return Ok(());
    }
    println!("scene: {name}");
    println!(
        "nodes: {}, primitives: {}, materials: {}",
        scene.root.node_count(),
        scene.root.primitive_count(),
        a.materials.materials.len()
    );
    let features: Vec<String> = a.features.iter().map(|f| f.to_string()).collect();
    println!("features: {}", features.join(", "));
    let b = a.root().bounds;
    println!(
        "bounds: min ({:.4}, {:.4}, {:.4}) max ({:.4}, {:.4}, {:.4})",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
    );
    println!("Lipschitz bound of the scene: {:.4}", a.lipschitz());
    for n in &a.nodes {
        if matches!(n.kind, "twist" | "bend" | "displace") {
            let reach = n
                .reach
                .map(|r| format!(" (holds within radius {r:.4} of the axis; rescaled beyond)"))
                .unwrap_or_default();
            println!("  {}: Lipschitz bound {:.4}{reach}", n.path, n.lipschitz);
        }
    }
    // Stiff and extreme scenes: what they cost in steps (sdfmarch::scene::numerics).
    for w in sdfmarch::scene::numerics::warnings(&scene, &a) {
        println!("warning: {}", w.message);
    }
    Ok(())
}
