//! What the commands share: the flags declared once and flattened into each command (`--device`,
//! `--validation`, `--kernel`, the scene file), the parsers of sizes and pairs, the scene argument,
//! and the report of the validation layer (exit status 3).

use super::print::say;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};

use image::ImageFormat;
use sdfmarch::Precision;
use sdfmarch::frame::encode::PngCompression;
use sdfmarch::frame::output;
use sdfmarch::render::{DeviceSelector, GpuOptions, Variant, VulkanRenderer, validation_from_env};
use sdfmarch::scene::Scene;

/// `--device` and `--fence-timeout`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct DeviceArg {
    /// Vulkan device: index or (part of) the name or driver (`Mesa 25`), as `sdfmarch devices`
    /// lists them.
    #[arg(long)]
    pub device: Option<DeviceSelector>,
    /// Seconds a batch of tiles may run on the device before the render fails with a fence
    /// timeout naming the tile [default: 60].
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub fence_timeout: Option<Duration>,
}

/// `render`'s devices: `--device` (one device as every command takes it, `all`, or a list of
/// indices `0,2`), `--allow-mixed` and `--fence-timeout`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct RenderDeviceArg {
    /// Vulkan device: index or (part of) the name or driver (`Mesa 25`), as `sdfmarch devices`
    /// lists them; `all`, or
    /// indices `0,2`, shares the tiles among several devices (docs/scale.md).
    #[arg(long)]
    pub device: Option<DeviceChoice>,
    /// Let a multi-device render mix devices of different drivers (the image is then a mosaic
    /// of their pixels; the summary says which tiles each device rendered).
    #[arg(long)]
    pub allow_mixed: bool,
    /// Seconds a batch of tiles may run on the device before the render fails with a fence
    /// timeout naming the tile [default: 60].
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub fence_timeout: Option<Duration>,
}

impl RenderDeviceArg {
    /// The one device's flags, for everything but the devices of a multi-device render.
    pub fn single(&self) -> DeviceArg {
        DeviceArg {
            device: match &self.device {
                Some(DeviceChoice::One(s)) => Some(s.clone()),
                _ => None,
            },
            fence_timeout: self.fence_timeout,
        }
    }
}

/// `render --device`: one device, every device, or a list of indices (commas with a number
/// among them; a name with commas and no number part is a name, as before).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DeviceChoice {
    /// One device, by index or name.
    One(DeviceSelector),
    /// `all`: every device with a compute queue.
    All,
    /// `0,2`: these indices of `sdfmarch devices`.
    List(Vec<usize>),
}

impl std::str::FromStr for DeviceChoice {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("all") {
            return Ok(DeviceChoice::All);
        }
        // A name may hold commas (`llvmpipe (LLVM 15.0.6, 256 bits)`): a list has a number.
        let numbered = t.split(',').any(|v| v.trim().parse::<usize>().is_ok());
        if !t.contains(',') || !numbered {
            return t.parse().map(DeviceChoice::One);
        }
        let list = t
            .split(',')
            .map(|v| {
                v.trim().parse::<usize>().map_err(|_| {
                    format!(
                        "'{s}': '{}' is not a device index (a list of devices is indices, as \
                         `sdfmarch devices` numbers them, e.g. 0,2)",
                        v.trim()
                    )
                })
            })
            .collect::<std::result::Result<Vec<usize>, String>>()?;
        if let Some(i) = list
            .iter()
            .enumerate()
            .find_map(|(k, i)| list[..k].contains(i).then_some(i))
        {
            return Err(format!("'{s}': device {i} is given twice"));
        }
        Ok(DeviceChoice::List(list))
    }
}

/// Longest accepted `--fence-timeout`: a day.
pub const MAX_FENCE_TIMEOUT_S: f64 = 86_400.0;

/// Parses a positive number of seconds (at most [`MAX_FENCE_TIMEOUT_S`]).
pub fn parse_seconds(s: &str) -> std::result::Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number of seconds"))?;
    if !(v > 0.0 && v <= MAX_FENCE_TIMEOUT_S) {
        return Err(format!(
            "'{s}': the timeout must be more than 0 and at most {MAX_FENCE_TIMEOUT_S} seconds"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}

/// `--validation`.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct ValidationArg {
    /// Enable the Vulkan validation layer and report its messages (also on with
    /// SDFMARCH_VALIDATION=1); warnings or errors exit with status 3.
    #[arg(long)]
    pub validation: bool,
}

impl ValidationArg {
    /// Whether validation is on: the flag or `SDFMARCH_VALIDATION=1`.
    pub fn on(self) -> bool {
        self.validation || validation_from_env()
    }

    /// Prints the validation layer's messages of a renderer's device, when validation is on,
    /// and exits with status 3 when there are warnings or errors among them.
    pub fn report(self, renderer: &VulkanRenderer) {
        self.report_of(renderer, None);
    }

    /// [`ValidationArg::report`] naming the device (`device 1 [1] llvmpipe …`), for a render
    /// on several.
    pub fn report_of(self, renderer: &VulkanRenderer, device: Option<&str>) {
        if !self.on() {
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
        exit_on_validation_problems_of(device, Some(msgs.len()), &problems);
    }
}

/// The device options of `--device` and `--validation`.
pub fn gpu_options(device: &DeviceArg, validation: ValidationArg) -> GpuOptions {
    let defaults = GpuOptions::default();
    GpuOptions {
        device: device.device.clone(),
        validation: validation.on(),
        fence_timeout: device.fence_timeout.unwrap_or(defaults.fence_timeout),
        ..defaults
    }
}

/// `--kernel`.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct KernelArg {
    /// Kernel variant.
    #[arg(long, value_enum, default_value = "specialised")]
    pub kernel: Variant,
}

/// `--png-compression`, of the commands that write a PNG image.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct PngArg {
    /// How hard the PNG image is compressed (lossless either way): `fast` (fdeflate, the
    /// default), `balanced` (zlib level 6: some 40 % smaller, an order of magnitude slower) or
    /// `best` (level 9). Refused where the image is no PNG (`.exr`, a `render --shard` part).
    #[arg(long, value_enum)]
    pub png_compression: Option<PngCompression>,
}

impl PngArg {
    /// Whether the flag was given.
    pub fn given(&self) -> bool {
        self.png_compression.is_some()
    }

    /// The flag's compression, else the default (`fast`).
    pub fn value(&self) -> PngCompression {
        self.png_compression.unwrap_or_default()
    }

    /// The compression of the image `out` ([`PngArg::value`]); refused, naming the flag, when
    /// it was given and `out` is an EXR image.
    pub fn for_image(&self, out: &std::path::Path) -> Result<PngCompression> {
        if self.given() && output::image_format(out)? != ImageFormat::Png {
            anyhow::bail!(
                "--png-compression: {} is an EXR image (ZIP-compressed, lossless); the flag \
                 applies to a PNG image",
                out.display()
            );
        }
        Ok(self.value())
    }
}

/// Prints how many validation `problems` (warnings and errors; of `messages` in all, when
/// known) there were and each of them; exits with status 3 when there is any.
pub fn exit_on_validation_problems(messages: Option<usize>, problems: &[String]) {
    exit_on_validation_problems_of(None, messages, problems);
}

/// [`exit_on_validation_problems`] of one `device` among several (named on its line).
pub fn exit_on_validation_problems_of(
    device: Option<&str>,
    messages: Option<usize>,
    problems: &[String],
) {
    let on = device.map_or(String::new(), |d| format!(" on {d}"));
    match messages {
        Some(n) => say!(
            "validation{on}: {n} messages, {} warnings or errors",
            problems.len()
        ),
        None => say!("validation{on}: {} warnings or errors", problems.len()),
    }
    for m in problems {
        say!("  {m}");
    }
    if !problems.is_empty() {
        super::quiet::loud();
        for m in problems {
            if super::quiet::on() {
                say!("  {m}");
            }
        }
        say!("error: the Vulkan validation layer reported warnings or errors");
        std::process::exit(super::exit::VALIDATION);
    }
}

/// The scene argument.
#[derive(clap::Args, Clone, Debug)]
pub struct SceneArg {
    /// Scene file (.ron); the built-in seed scene when omitted.
    pub scene: Option<PathBuf>,
    /// Largest scene file read, in MiB (a larger file is refused before it is read).
    #[arg(long, value_name = "MIB", default_value_t = SceneArg::DEFAULT_MAX_MIB,
          value_parser = clap::value_parser!(u64).range(1..=MAX_SCENE_MIB))]
    pub max_scene_mib: u64,
}

impl Default for SceneArg {
    fn default() -> Self {
        SceneArg {
            scene: None,
            max_scene_mib: SceneArg::DEFAULT_MAX_MIB,
        }
    }
}

/// Largest `--max-scene-mib`: 1 TiB.
pub const MAX_SCENE_MIB: u64 = 1 << 20;

impl SceneArg {
    /// [`sdfmarch::scene::MAX_SCENE_BYTES`] in MiB.
    pub const DEFAULT_MAX_MIB: u64 = sdfmarch::scene::MAX_SCENE_BYTES >> 20;

    /// The scene: the file, or the built-in seed scene when none is given; with the name
    /// messages call it by.
    pub fn load(&self) -> Result<(Scene, String)> {
        match &self.scene {
            None => Ok((Scene::seed(), "built-in seed scene".to_string())),
            Some(p) => {
                let mib =
                    std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / (1u64 << 20) as f64);
                let reading = super::progress::Progress::spinner(format!(
                    "reading the scene {} ({mib:.1} MiB: parse, validate)",
                    p.display()
                ));
                let scene = Scene::from_ron_file_limited(p, self.max_scene_mib << 20);
                reading.finish_and_clear();
                Ok((scene?, p.display().to_string()))
            }
        }
    }

    /// [`SceneArg::load`], refusing a scene with values that `precisions` cannot hold
    /// ([`Scene::check_precision`]: they would vanish or overflow), named by node path.
    pub fn load_for(&self, precisions: &[Precision]) -> Result<(Scene, String)> {
        let (scene, name) = self.load()?;
        for &p in precisions {
            scene
                .check_precision(p)
                .with_context(|| format!("{name} cannot be rendered in {p}"))?;
        }
        Ok((scene, name))
    }
}

/// Checks, before any work, that each output `PREFIX.EXT` of a report can be written (`-` is
/// refused: the standard output takes no prefix).
pub fn check_prefix_outputs(prefix: &std::path::Path, exts: &[&str]) -> Result<()> {
    if prefix.as_os_str() == "-" {
        anyhow::bail!(
            "-o -: -o is the prefix of the files written ({}), not the standard output: give a \
             prefix, e.g. -o report",
            exts.iter()
                .map(|e| format!("PREFIX.{e}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for ext in exts {
        let mut name = prefix.as_os_str().to_owned();
        name.push(".");
        name.push(ext);
        sdfmarch::frame::output::check_file_writable(std::path::Path::new(&name))?;
    }
    Ok(())
}

/// Largest accepted width or height.
pub const MAX_EDGE: u32 = 1 << 16;

/// Parses a tile size `WxH`.
pub fn parse_tile(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "tile", "WxH, e.g. 256x256", u32::MAX)
}

/// Parses a workgroup size `XxY`.
pub fn parse_workgroup(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "workgroup", "XxY, e.g. 8x8", u32::MAX)
}

/// Parses an image size `WxH` (at most [`MAX_EDGE`] each).
pub fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    parse_pair(s, "size", "WxH, e.g. 1024x768", MAX_EDGE)
}

/// Parses `AxB` with both parts in 1..=max.
pub fn parse_pair(
    s: &str,
    what: &str,
    form: &str,
    max: u32,
) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not a {what}: expected {form}"))?;
    let parse = |v: &str, part: &str| {
        v.trim().parse::<u32>().map_err(|e| match e.kind() {
            std::num::IntErrorKind::PosOverflow => {
                format!("'{s}': {what} {part} '{v}' is too large (at most {max})")
            }
            _ => format!("'{s}': {what} {part} '{v}' is not a whole number"),
        })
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
