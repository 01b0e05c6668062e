//! The `sdfmarch` command line: a thin layer that parses flags, calls the library and prints.

mod cli;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use sdfmarch::Precision;
use sdfmarch::codegen::{self, Variant};
use sdfmarch::frame::Frame;
use sdfmarch::gpu::{DeviceSelector, GpuOptions};
use sdfmarch::output::{self, Aov};
use sdfmarch::render::{KernelSource, VulkanRenderer, VulkanSettings};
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
    /// Describe a scene: features, bounds, Lipschitz bounds; or print its kernel.
    Info(InfoArgs),
    /// List the Vulkan devices.
    Devices(DevicesArgs),
    /// Compare one scene on several Vulkan devices/drivers and the CPU reference (exit 0 pass,
    /// 1 a threshold fails, 2 error, 3 validation warnings or errors).
    Compare(cli::compare::CompareArgs),
    /// Sweep the marcher's settings: GPU time against error from a converged CPU f64 reference,
    /// with the Pareto front (table, CSV, JSON, PNG/SVG plot).
    Tradeoff(Box<cli::tradeoff::TradeoffArgs>),
    /// Sweep workgroup × tile sizes: ranked table, CSV, JSON and heat map; --save stores the
    /// best in the tuning cache that `render` uses.
    Profile(cli::profile::ProfileArgs),
    /// Render the stiff and extreme scenes on the GPU (f32, f64) and the CPU (f32, f64): NaN/Inf,
    /// holes against the f64 reference, rays out of steps, overshoots, GPU/CPU agreement.
    Stability(cli::stability::StabilityArgs),
    /// Benchmark: rays/s of the specialised and all-features Vulkan kernels, the CPU reference
    /// and a hand-written baseline kernel, for the seed scene and scaled scenes; compile times.
    Bench(cli::bench::BenchArgs),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// A Vulkan device (compute shader generated for the scene).
    Vulkan,
    /// The CPU reference (rayon).
    Cpu,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum KernelVariant {
    /// Only the code the scene uses.
    Specialised,
    /// Every shading feature, switched at run time.
    AllFeatures,
}

/// Vulkan device and dispatch flags.
#[derive(clap::Args, Clone)]
struct GpuArgs {
    /// Vulkan device: index or (part of) the name, as `sdfmarch devices` lists them.
    #[arg(long)]
    device: Option<DeviceSelector>,
    /// Tile size WxH dispatched at a time (clamped to the image) [default: 256x256, or the
    /// tuning cache's entry when neither --tile nor --workgroup is given]
    #[arg(long, value_parser = parse_tile)]
    tile: Option<(u32, u32)>,
    /// Workgroup size XxY [default: 8x8, or the tuning cache's entry]
    #[arg(long, value_parser = parse_workgroup)]
    workgroup: Option<(u32, u32)>,
    /// Enable the Vulkan validation layer and report its messages.
    #[arg(long)]
    validation: bool,
    /// Kernel variant.
    #[arg(long, value_enum, default_value = "specialised")]
    kernel: KernelVariant,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Compile from scratch: do not read or write the kernel cache (SPIR-V and the Vulkan
    /// pipeline cache in $SDFMARCH_CACHE_DIR/kernels, else $XDG_CACHE_HOME/sdfmarch/kernels,
    /// else ~/.cache/sdfmarch/kernels).
    #[arg(long)]
    no_cache: bool,
    /// Scene file (.ron); the built-in seed scene when omitted.
    scene: Option<PathBuf>,
    /// Rendering backend.
    #[arg(long, value_enum, default_value = "vulkan")]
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
    #[command(flatten)]
    gpu: GpuArgs,
}

#[derive(clap::Args)]
struct InfoArgs {
    /// Scene file (.ron); the built-in seed scene when omitted.
    scene: Option<PathBuf>,
    /// Print the generated kernel (`--emit glsl`) or write its SPIR-V (`--emit spirv FILE`)
    /// instead of the summary.
    #[arg(long, num_args = 1..=2, value_names = ["glsl|spirv", "FILE"])]
    emit: Vec<String>,
    /// Precision of the emitted kernel.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    /// Variant of the emitted kernel.
    #[arg(long, value_enum, default_value = "specialised")]
    kernel: KernelVariant,
}

#[derive(clap::Args)]
struct DevicesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Largest accepted width or height.
const MAX_EDGE: u32 = 1 << 16;

fn parse_tile(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "tile", "WxH, e.g. 256x256", u32::MAX)
}

fn parse_workgroup(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "workgroup", "XxY, e.g. 8x8", u32::MAX)
}

/// Parses `WxH`.
fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "size", "WxH, e.g. 1024x768", MAX_EDGE)
}

/// Parses `AxB` with both parts in 1..=max.
fn parse_pair(
    s: &str,
    what: &str,
    form: &str,
    max: u32,
) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not a {what}: expected {form}"))?;
    let parse = |v: &str, part: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{s}': {what} {part} '{v}' is not a whole number"))
    };
    let (w, h) = (parse(w, "width")?, parse(h, "height")?);
    if w == 0 || h == 0 {
        return Err(format!("'{s}': {what} width and height must be at least 1"));
    }
    if w > max || h > max {
        return Err(format!(
            "'{s}': {what} width and height must be at most {max}"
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
    // Refuse what cannot succeed before any work: a frame that does not fit in memory, an output
    // that cannot be written.
    sdfmarch::render::check_frame_fits(w, h, None)?;
    output::check_writable(&args.output)?;
    let start = Instant::now();
    let mut extra = String::new();
    let mut not_computed = None;
    let frame: Frame = match args.backend {
        Backend::Cpu => {
            let progress = Progress::new(u64::from(h), "rows");
            let f = sdfmarch::cpu::render(&scene, w, h, args.precision, &|rows| {
                progress.set(u64::from(rows))
            });
            progress.finish();
            f
        }
        Backend::Vulkan => {
            let options = gpu_options(&args.gpu);
            let cache = (!args.no_cache)
                .then(sdfmarch::tuning::cache_dir)
                .and_then(|d| d.ok())
                .map(|d| d.join("kernels"));
            let renderer = match cache {
                Some(dir) => VulkanRenderer::with_cache_dir(&options, dir),
                None => VulkanRenderer::new(&options),
            }
            .context("opening the Vulkan device")?;
            let info = renderer.context().info().clone();
            let mut settings = vulkan_settings(&args.gpu, args.precision);
            if args.gpu.tile.is_none() && args.gpu.workgroup.is_none() {
                cli::profile::apply_tuning(&info, &scene, w, h, &mut settings);
            }
            let note = sdfmarch::render::workgroup_note(
                &info.device_type,
                info.subgroup_size,
                settings.workgroup,
            );
            if let Some(note) = note {
                eprintln!("note: {note}");
            }
            let progress = Progress::new(1, "tiles");
            let r = renderer
                .render(&scene, w, h, &settings, &mut |done, total| {
                    progress.bar.set_length(total as u64);
                    progress.set(done as u64)
                })
                .with_context(|| format!("rendering {name} on {}", info.name))?;
            progress.finish();
            report_validation(&renderer, args.gpu.validation);
            if let Some(w) = renderer.cache_warning() {
                eprintln!("warning: {w}");
            }
            println!(
                "compile (scene to pipeline ready): {:.3} s ({}, {:.3} s; pipeline {:.1} ms)",
                (r.compile + r.pipeline).as_secs_f64(),
                match r.kernel_source {
                    Some(KernelSource::Disk) => "SPIR-V from the kernel cache",
                    Some(KernelSource::Memory) => "SPIR-V from memory",
                    _ => "generated and compiled",
                },
                r.compile.as_secs_f64(),
                r.pipeline.as_secs_f64() * 1e3,
            );
            extra = format!(
                " on {} ({} {}){}",
                info.name,
                info.driver_name,
                info.driver_info,
                r.timing
                    .as_ref()
                    .and_then(|t| t.gpu_sum_ns.map(|g| (g, t.tiles)))
                    .map(|(g, tiles)| format!(", GPU {:.3} s over {tiles} tiles", g * 1e-9))
                    .unwrap_or_default()
            );
            not_computed = renderer.loop_limit_error(&r.frame);
            r.frame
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
    let [hit, far, out, cut] = frame.outcome_counts();
    let cut = if cut > 0 {
        format!(", {cut} NOT COMPUTED (driver loop limit)")
    } else {
        String::new()
    };
    println!(
        "{w}x{h} {} {} in {:.3} s, {:.2} Mrays/s ({hit} hit, {far} missed, {out} out of steps{cut}){extra} -> {}",
        match args.backend {
            Backend::Cpu => "cpu",
            Backend::Vulkan => "vulkan",
        },
        args.precision,
        elapsed,
        rays / elapsed / 1e6,
        args.output.display()
    );
    match not_computed {
        Some(e) => Err(e).with_context(|| format!("rendering {name}")),
        None => Ok(()),
    }
}

fn gpu_options(a: &GpuArgs) -> GpuOptions {
    GpuOptions {
        device: a.device.clone(),
        validation: a.validation || sdfmarch::gpu::validation_from_env(),
        ..GpuOptions::default()
    }
}

fn vulkan_settings(a: &GpuArgs, precision: Precision) -> VulkanSettings {
    VulkanSettings {
        precision,
        variant: match a.kernel {
            KernelVariant::Specialised => Variant::Specialised,
            KernelVariant::AllFeatures => Variant::AllFeatures,
        },
        workgroup: a
            .workgroup
            .map_or(VulkanSettings::default().workgroup, |(x, y)| [x, y]),
        tile: a
            .tile
            .map_or(VulkanSettings::default().tile, |(x, y)| [x, y]),
        ..VulkanSettings::default()
    }
}

/// Prints the validation layer's warnings and errors, when it was enabled.
/// With validation on (`--validation` or `SDFMARCH_VALIDATION=1`), any warning or error
/// message fails the command: it is printed and the process exits with status 3.
fn report_validation(renderer: &VulkanRenderer, enabled: bool) {
    if !(enabled || sdfmarch::gpu::validation_from_env()) {
        return;
    }
    let msgs = renderer.context().validation_messages();
    let problems: Vec<String> = renderer
        .context()
        .validation_log()
        .problems()
        .iter()
        .map(|m| m.to_string())
        .collect();
    exit_on_validation_problems(Some(msgs.len()), &problems);
}

/// Prints how many validation `problems` (warnings and errors; of `messages` in all, when
/// known) there were and each of them; exits with status 3 when there is any.
fn exit_on_validation_problems(messages: Option<usize>, problems: &[String]) {
    match messages {
        Some(n) => eprintln!(
            "validation: {n} messages, {} warnings or errors",
            problems.len()
        ),
        None => eprintln!("validation: {} warnings or errors", problems.len()),
    }
    for m in problems {
        eprintln!("  {m}");
    }
    if !problems.is_empty() {
        eprintln!("error: the Vulkan validation layer reported warnings or errors");
        std::process::exit(3);
    }
}

fn devices(args: DevicesArgs) -> Result<()> {
    let list = sdfmarch::gpu::list_devices().context("listing Vulkan devices")?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    for d in &list {
        println!(
            "[{}] {} ({})\n    driver {} {} (version {}), Vulkan {}\n    UUID {}\n    f64 {}, subgroup {}, timestamps {} ({} ns/tick), max workgroup {:?} / {} invocations",
            d.index,
            d.name,
            d.device_type,
            d.driver_name,
            d.driver_info,
            d.driver_version,
            d.api_version,
            d.device_uuid,
            if d.shader_float64 { "yes" } else { "no" },
            d.subgroup_size,
            if d.timestamps { "yes" } else { "no" },
            d.timestamp_period_ns,
            d.max_compute_work_group_size,
            d.max_compute_work_group_invocations
        );
    }
    Ok(())
}

fn info(args: InfoArgs) -> Result<()> {
    let (scene, name) = load_scene(args.scene.as_deref())?;
    let a = scene.analyse();
    if let Some(kind) = args.emit.first() {
        let variant = match args.kernel {
            KernelVariant::Specialised => Variant::Specialised,
            KernelVariant::AllFeatures => Variant::AllFeatures,
        };
        let kernel = codegen::generate(&scene, &a, args.precision, variant);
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

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render(a),
        Command::Info(a) => info(a),
        Command::Devices(a) => devices(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Tradeoff(a) => cli::tradeoff::run(*a),
        Command::Profile(a) => cli::profile::run(a),
        Command::Stability(a) => cli::stability::run(a),
        Command::Bench(a) => cli::bench::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
