//! `sdfmarch profile`: sweep workgroup × tile sizes, print the ranked table, write CSV, JSON and
//! a heat map, optionally save the best configuration to the tuning cache; and the hook that
//! lets `render` use a saved configuration.

use super::print::say;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};

use super::args::{
    DeviceArg, KernelArg, SceneArg, ValidationArg, check_prefix_outputs, gpu_options, parse_pair,
    parse_size,
};
use sdfmarch::Precision;
use sdfmarch::render::DeviceInfo;
use sdfmarch::render::tuning::{self, Lookup, TuningCache, TuningKey};
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::report::common::plot;
use sdfmarch::report::profile::{self, ProfileSpec, RankBy};
use sdfmarch::scene::Scene;

/// A tile size on the command line: `WxH` or `whole` (the whole image).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TileArg {
    /// A fixed size.
    Size(u32, u32),
    /// The whole image.
    Whole,
}

fn parse_tile(s: &str) -> std::result::Result<TileArg, String> {
    if s.trim().eq_ignore_ascii_case("whole") {
        return Ok(TileArg::Whole);
    }
    parse_pair(s, "tile", "WxH (e.g. 256x256) or whole", u32::MAX).map(|(w, h)| TileArg::Size(w, h))
}

fn parse_workgroup(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "workgroup", "XxY, e.g. 8x8", u32::MAX)
}

/// Which time ranks the configurations.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RankArg {
    /// GPU time of the frame (timestamps).
    Gpu,
    /// Host wall time of the dispatch.
    Wall,
}

/// Flags of `sdfmarch profile`.
#[derive(clap::Args)]
pub struct ProfileArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// Image size, WxH.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    size: (u32, u32),
    /// Floating-point precision of the kernel.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    #[command(flatten)]
    kernel: KernelArg,
    #[command(flatten)]
    device: DeviceArg,
    #[command(flatten)]
    validation: ValidationArg,
    /// Workgroup sizes to sweep, XxY,... [default: 1x1 up to the device's limits, square and
    /// not: 1x1,4x4,8x4,8x8,16x8,16x16,32x8,64x1,32x32,256x1 and the widest row]
    #[arg(long, value_delimiter = ',', value_parser = parse_workgroup)]
    workgroups: Vec<(u32, u32)>,
    /// Tile sizes to sweep, WxH or `whole`,... [default: 64x64 doubling while it fits, then
    /// the whole image]
    #[arg(long, value_delimiter = ',', value_parser = parse_tile)]
    tiles: Vec<TileArg>,
    /// Untimed renders of each configuration before timing.
    #[arg(long, default_value = "1")]
    warmup: u32,
    /// Timed renders of each configuration.
    #[arg(long, default_value = "5")]
    repeats: u32,
    /// The time that ranks the configurations.
    #[arg(long, value_enum, default_value = "gpu")]
    rank_by: RankArg,
    /// Prefix of the outputs: PREFIX.csv, PREFIX.json and PREFIX.png (the heat map).
    #[arg(short, long, default_value = "profile")]
    output: PathBuf,
    /// Store the best configuration in the tuning cache, for `render` to use.
    #[arg(long)]
    save: bool,
}

fn pair(v: [u32; 2]) -> String {
    format!("{}x{}", v[0], v[1])
}

/// Runs `sdfmarch profile`.
pub fn run(args: ProfileArgs) -> Result<()> {
    check_prefix_outputs(&args.output, &["csv", "json", "png"])?;
    let (scene, name) = args.scene.load_for(&[args.precision])?;
    let (w, h) = args.size;
    let renderer = VulkanRenderer::new(&gpu_options(&args.device, args.validation))
        .context("opening the Vulkan device")?;
    let info = renderer.context().info().clone();
    let mut spec = ProfileSpec::new(renderer.context(), w, h);
    spec.precision = args.precision;
    spec.variant = args.kernel.kernel;
    if !args.workgroups.is_empty() {
        spec.workgroups = args.workgroups.iter().map(|&(x, y)| [x, y]).collect();
    }
    if !args.tiles.is_empty() {
        spec.tiles = args
            .tiles
            .iter()
            .map(|t| match *t {
                TileArg::Size(tw, th) => [tw, th],
                TileArg::Whole => [w, h],
            })
            .collect();
    }
    spec.warmup = args.warmup;
    spec.repeats = args.repeats;
    spec.rank_by = match args.rank_by {
        RankArg::Gpu => RankBy::Gpu,
        RankArg::Wall => RankBy::Wall,
    };
    let configs = profile::configurations(renderer.context(), &spec)
        .with_context(|| format!("checking the sweep on {}", info.name))?;
    say!(
        "profiling {name} at {w}x{h} on {} ({} {}): {} configurations, {} warm-up + {} timed renders each, \
         the kernel writing the colour record a PNG render writes",
        info.name,
        info.driver_name,
        info.driver_info,
        configs.len(),
        spec.warmup,
        spec.repeats
    );
    let bar = ProgressBar::new((configs.len() * (spec.warmup + spec.repeats) as usize) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} renders (eta {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let result = profile::run(&renderer, &scene, &name, &spec, &mut |o| {
        bar.set_position(o.done as u64);
        bar.set_message(o.config.to_string());
    })
    .with_context(|| format!("profiling {name} on {}", info.name));
    bar.finish_and_clear();
    let p = result?;
    args.validation.report(&renderer);
    // The files are written even when the table cannot be.
    let printed = super::print::out_str(&(p.table() + &p.summary()));
    let written = p
        .write(&args.output)
        .with_context(|| format!("writing the profile of {name}"))?;
    let heat_map = match &written.png {
        Some(png) => png.display().to_string(),
        None => format!("no heat map ({})", plot::NOT_DRAWN),
    };
    printed?;
    super::print::out!(
        "wrote {}, {} and {heat_map}",
        written.csv.display(),
        written.json.display(),
    )?;
    if args.save {
        save_best(&p, &info, w, h)?;
    }
    let cut = p.loop_limited();
    if !cut.is_empty() {
        return Err(super::exit::check_failed(format!(
            "{} configurations have pixels that {} did not compute (its loop limit; see the \
             table): render the scene with the CPU reference, or ask for less (max_steps, \
             shadows, AO samples, primitives per union)",
            cut.len(),
            info.name
        )));
    }
    let bad = p.mismatches();
    if !bad.is_empty() {
        return Err(super::exit::check_failed(format!(
            "{} configurations rendered a different image than the default configuration; \
             the dispatch size must never change the result (see the table)",
            bad.len()
        )));
    }
    Ok(())
}

/// `--save`: the best configuration into the tuning cache, under its lock, unless `render`
/// would refuse it ([`tuning::TuningEntry::check`]).
fn save_best(p: &profile::Profile, info: &DeviceInfo, w: u32, h: u32) -> Result<()> {
    let path = tuning::default_path().context("saving to the tuning cache")?;
    let entry = p.tuning_entry();
    if let Err(why) = entry.check(info, w, h) {
        anyhow::bail!(
            "not saving the best configuration to the tuning cache: {why} (render would \
             ignore it)"
        );
    }
    let replaced = TuningCache::update(&path, |cache| cache.insert(entry.clone()))
        .context("saving to the tuning cache")?;
    let class = tuning::size_class_range(p.key.size_class);
    super::print::out!(
        "saved {} for {} ({}), scene {}, size class 2^{} ({}..{} pixels), {} {} to {}{}",
        profile::Configuration {
            workgroup: entry.workgroup,
            tile: entry.tile
        },
        info.name,
        p.key.driver(),
        p.key.scene_hash,
        p.key.size_class,
        class.start,
        class.end - 1,
        p.key.precision,
        p.key.variant,
        path.display(),
        match replaced {
            Some(old) if old.key == p.key => format!(
                " (replacing {}x{} / {}x{})",
                old.workgroup[0], old.workgroup[1], old.tile[0], old.tile[1]
            ),
            Some(old) => format!(" (replacing a stale entry of {})", old.key.driver()),
            None => String::new(),
        }
    )
}

/// For `render` without `--workgroup`/`--tile`: when the tuning cache holds an entry for this
/// device, driver, scene, image size class, precision and variant, puts its workgroup and tile
/// into `settings` and says so on stderr. A stale entry (another driver) or an unreadable cache
/// is reported and ignored; without an entry nothing changes. Returns whether the entry was used.
pub fn apply_tuning(
    info: &DeviceInfo,
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &mut VulkanSettings,
) -> bool {
    let Ok(path) = tuning::default_path() else {
        return false;
    };
    apply_tuning_from(&path, info, scene, width, height, settings)
}

fn apply_tuning_from(
    path: &Path,
    info: &DeviceInfo,
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &mut VulkanSettings,
) -> bool {
    let cache = match TuningCache::load(path) {
        Ok(c) => c,
        Err(e) => {
            say!("tuning: ignoring the tuning cache: {e}");
            return false;
        }
    };
    let key = TuningKey::new(
        info,
        scene,
        width,
        height,
        settings.precision,
        settings.variant,
    );
    let found = match cache.lookup(&key) {
        Lookup::Hit(e) => match e.check(info, width, height) {
            Ok(()) => Lookup::Hit(e),
            Err(why) => {
                say!(
                    "tuning: ignoring the tuning cache entry in {} for this scene and size: \
                     {why}; run `sdfmarch profile --save` again or delete it",
                    path.display()
                );
                return false;
            }
        },
        other => other,
    };
    match found {
        Lookup::Hit(e) => {
            settings.workgroup = e.workgroup;
            settings.tile = e.tile;
            say!(
                "tuning: using workgroup {}, tile {} from the tuning cache {} (profiled at {}: \
                 {:.2}x the default's speed); --workgroup/--tile override it",
                pair(e.workgroup),
                pair(e.tile),
                path.display(),
                pair(e.profiled_size),
                e.speedup
            );
            true
        }
        Lookup::Stale(e) => {
            say!(
                "tuning: ignoring the stale tuning cache entry in {} for this scene and size: it \
                 was measured with {}, this device runs {}; run `sdfmarch profile --save` again",
                path.display(),
                e.key.driver(),
                key.driver()
            );
            false
        }
        Lookup::Miss => false,
    }
}
