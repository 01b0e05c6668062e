//! The `sdfmarch` command line: a thin layer that parses flags, calls the library and prints.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use sdfmarch::Precision;
use sdfmarch::frame::Frame;
use sdfmarch::output::{self, Aov};
use sdfmarch::scene::Scene;

#[derive(Parser)]
#[command(
    name = "sdfmarch",
    version,
    about = "Headless Vulkan compute renderer for SDF scenes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (the built-in seed scene when none is given).
    Render(RenderArgs),
    /// Describe a scene: features, bounds, Lipschitz bounds.
    Info(InfoArgs),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// The CPU reference (rayon).
    Cpu,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (.ron); the built-in seed scene when omitted.
    scene: Option<PathBuf>,
    /// Rendering backend.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: Backend,
    /// Image size, WxH.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    size: (u32, u32),
    /// Floating-point precision.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    /// Output file (.png tone-mapped, .exr linear float).
    #[arg(short, long, default_value = "seed.png")]
    output: PathBuf,
    /// AOV heat maps to write beside the output: depth, steps, material, outcome.
    #[arg(long, value_delimiter = ',')]
    aov: Vec<Aov>,
}

#[derive(clap::Args)]
struct InfoArgs {
    /// Scene file (.ron); the built-in seed scene when omitted.
    scene: Option<PathBuf>,
}

/// Largest accepted width or height.
const MAX_EDGE: u32 = 1 << 16;

/// Parses `WxH`.
fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not a size: expected WxH, e.g. 1024x768"))?;
    let parse = |v: &str, what: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{s}': {what} '{v}' is not a whole number"))
    };
    let (w, h) = (parse(w, "width")?, parse(h, "height")?);
    if w == 0 || h == 0 {
        return Err(format!("'{s}': width and height must be at least 1"));
    }
    if w > MAX_EDGE || h > MAX_EDGE {
        return Err(format!(
            "'{s}': width and height must be at most {MAX_EDGE}"
        ));
    }
    Ok((w, h))
}

fn load_scene(path: Option<&Path>) -> Result<(Scene, String)> {
    match path {
        None => Ok((Scene::seed(), "built-in seed scene".to_string())),
        Some(p) => {
            let scene = Scene::from_ron_file(p)?;
            Ok((scene, p.display().to_string()))
        }
    }
}

/// A progress bar that stays hidden for renders that finish within a moment.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    fn new(total: u64, unit: &str) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            start: Instant::now(),
            shown: false.into(),
        }
    }
    fn set(&self, pos: u64) {
        use std::sync::atomic::Ordering;
        if !self.shown.load(Ordering::Relaxed) && self.start.elapsed().as_millis() > 400 {
            self.shown.store(true, Ordering::Relaxed);
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.set_position(pos.max(self.bar.position()));
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn render(args: RenderArgs) -> Result<()> {
    let (scene, name) = load_scene(args.scene.as_deref())?;
    let (w, h) = args.size;
    let start = Instant::now();
    let frame: Frame = match args.backend {
        Backend::Cpu => {
            let progress = Progress::new(u64::from(h), "rows");
            let f = sdfmarch::cpu::render(&scene, w, h, args.precision, &|rows| {
                progress.set(u64::from(rows))
            });
            progress.finish();
            f
        }
    };
    let elapsed = start.elapsed().as_secs_f64();
    output::write_image(&frame, scene.exposure as f32, &args.output)
        .with_context(|| format!("writing the render of {name}"))?;
    for aov in &args.aov {
        let path = output::aov_path(&args.output, *aov);
        output::write_aov(&frame, *aov, &path)?;
        eprintln!("wrote {} heat map to {}", aov.name(), path.display());
    }
    let rays = f64::from(w) * f64::from(h);
    let [hit, far, out] = frame.outcome_counts();
    println!(
        "{w}x{h} {} {} in {:.3} s, {:.2} Mrays/s ({hit} hit, {far} missed, {out} out of steps) -> {}",
        match args.backend {
            Backend::Cpu => "cpu",
        },
        args.precision,
        elapsed,
        rays / elapsed / 1e6,
        args.output.display()
    );
    Ok(())
}

fn info(args: InfoArgs) -> Result<()> {
    let (scene, name) = load_scene(args.scene.as_deref())?;
    let a = scene.analyse();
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
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render(a),
        Command::Info(a) => info(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
