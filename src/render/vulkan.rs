//! [`VulkanRenderer`]: a scene's kernel compiled, cached and rendered on one Vulkan device.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::cache::{PipelineKey, SpirvKey, encode_kernel, load_kernel};
use super::prune::{DEFAULT_KERNEL_CACHE_BYTES, mark_used, prune_kernels};
use super::{
    CompiledKernel, KernelSource, PIPELINE_CACHE_FILE, RenderError, Rendered, RenderedToBuffer,
    Result, SPIRV_CACHE_DIR, SoftBuiltins, VulkanSettings, check_frame_fits, kernel_cache_file,
    kernel_cache_key,
};
use crate::abi::RecordLayout;
use crate::codegen::{self, Variant};
use crate::files::sealed;
use crate::frame::Frame;
use crate::gpu::{self, Context, GpuOptions, Kernel as GpuKernel};
use crate::precision::Precision;
use crate::scene::Scene;

/// The key of a scene's kernel under `settings` (its content key hashes the scene's binary form).
fn spirv_key(scene: &Scene, settings: &VulkanSettings) -> SpirvKey {
    (
        scene.content_key(),
        settings.precision,
        settings.variant,
        settings.soft_builtins,
        settings.record,
    )
}

/// A scene's kernel read from a kernel cache folder, or compiled, ahead of the renderer that
/// renders it ([`VulkanRenderer::read_ahead`], [`VulkanRenderer::compile_ahead`],
/// [`VulkanRenderer::adopt`]).
#[derive(Debug)]
pub struct KernelReadAhead {
    key: SpirvKey,
    read: std::result::Result<Option<CompiledKernel>, String>,
    /// Where the kernel came from: the disk cache, or compiled here (then saved when adopted).
    source: KernelSource,
    took: Duration,
}

impl KernelReadAhead {
    /// Whether it holds a kernel (read from the cache folder or compiled), which the first
    /// render of its scene under its settings takes instead of getting one itself.
    pub fn holds_kernel(&self) -> bool {
        matches!(self.read, Ok(Some(_)))
    }
}

/// A kernel taken from [`VulkanRenderer::adopt`]: the kernel, the time it took, where it came
/// from.
type Ahead = (Arc<CompiledKernel>, Duration, KernelSource);

/// Renders scenes on one Vulkan device; caches SPIR-V per (scene, precision, variant) and
/// pipelines per (SPIR-V, scene data, workgroup size); with a cache folder also on disk.
pub struct VulkanRenderer {
    ctx: Context,
    spirv: Mutex<HashMap<SpirvKey, Arc<CompiledKernel>>>,
    /// The pipelines made of those kernels, per workgroup: a render of a known scene goes
    /// straight to its pipeline (the context would hash and compare the SPIR-V and the scene
    /// data, megabytes for large groups, on every render).
    pipelines: Mutex<HashMap<PipelineKey, Arc<GpuKernel>>>,
    /// Kernels read from the cache folder, or compiled, ahead of their first render, with the
    /// time that took and where they came from ([`VulkanRenderer::adopt`]).
    read_ahead: Mutex<HashMap<SpirvKey, Ahead>>,
    cache_dir: Option<PathBuf>,
    /// The disk caches' problems so far, each once, in order.
    cache_warnings: Mutex<Vec<String>>,
    /// The most bytes the cache folder's kernels hold together ([`super::prune`]).
    cache_limit: u64,
}

impl std::fmt::Debug for VulkanRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VulkanRenderer")
            .field("ctx", &self.ctx)
            .finish_non_exhaustive()
    }
}

impl VulkanRenderer {
    /// Opens a device.
    pub fn new(options: &GpuOptions) -> Result<VulkanRenderer> {
        Ok(Self::with_context(Context::new(options)?))
    }

    /// Renders on a context the caller made (for example [`Context::from_external`]).
    pub fn with_context(ctx: Context) -> VulkanRenderer {
        VulkanRenderer {
            ctx,
            spirv: Mutex::new(HashMap::new()),
            pipelines: Mutex::new(HashMap::new()),
            read_ahead: Mutex::new(HashMap::new()),
            cache_dir: None,
            cache_warnings: Mutex::new(Vec::new()),
            cache_limit: DEFAULT_KERNEL_CACHE_BYTES,
        }
    }

    /// Opens a device with a kernel cache folder (created if missing): each compiled kernel
    /// (SPIR-V, scene data, flags) is kept in `dir/spirv/<key>.spv` ([`kernel_cache_key`]) and the Vulkan pipeline cache in
    /// `dir/pipeline-cache.bin` (loaded now when it fits the device, saved after each new
    /// pipeline), both sealed with their key and checksum ([`crate::files::sealed`]) and
    /// verified on load, so a later process renders the same scene without compiling it.
    /// `options.pipeline_cache_path` is replaced. The caches are an optimisation: a folder that
    /// cannot be used means a renderer without a disk cache and a warning
    /// ([`VulkanRenderer::cache_warnings`]), never an error; a damaged entry is reported,
    /// deleted and rebuilt.
    pub fn with_cache_dir(options: &GpuOptions, dir: impl Into<PathBuf>) -> Result<VulkanRenderer> {
        let dir = dir.into();
        let made = std::fs::create_dir_all(dir.join(SPIRV_CACHE_DIR))
            .and_then(|()| std::fs::metadata(dir.join(SPIRV_CACHE_DIR)))
            .and_then(|m| {
                if m.is_dir() {
                    Ok(())
                } else {
                    Err(std::io::Error::other("not a folder"))
                }
            });
        if let Err(e) = made {
            let r = Self::new(options)?;
            // A link to nothing on the way makes `create_dir_all` say "File exists".
            let why = dangling_link(&dir).map_or(e.to_string(), |(link, to)| {
                format!(
                    "{} is a link to {}, which does not exist",
                    link.display(),
                    to.display()
                )
            });
            r.warn(format!(
                "cannot use the kernel cache folder {} ({why}): rendering without a kernel cache",
                dir.display()
            ));
            return Ok(r);
        }
        let options = GpuOptions {
            pipeline_cache_path: Some(dir.join(PIPELINE_CACHE_FILE)),
            ..options.clone()
        };
        let mut r = Self::with_context(Context::new(&options)?);
        if let Some(problem) = r.ctx.pipeline_cache_problem() {
            let problem = problem.to_string();
            r.warn(problem);
        }
        r.cache_dir = Some(dir);
        Ok(r)
    }

    /// Reads the kernel of `scene` under `settings` from the kernel cache folder `dir` (the
    /// folder given to [`VulkanRenderer::with_cache_dir`]) as that renderer's first render of
    /// it would, for another thread to do while the device opens: reading, checking and
    /// validating a cached kernel takes a few milliseconds that need no device. Nothing is
    /// compiled: a missing entry is nothing read; a damaged one is deleted and reported. Hand
    /// the result to [`VulkanRenderer::adopt`].
    pub fn read_ahead(dir: &Path, scene: &Scene, settings: &VulkanSettings) -> KernelReadAhead {
        let start = Instant::now();
        let key = spirv_key(scene, settings);
        let read = read_kernel(dir, key);
        KernelReadAhead {
            key,
            read,
            source: KernelSource::Disk,
            took: start.elapsed(),
        }
    }

    /// [`VulkanRenderer::read_ahead`] from `dir` when there is one, and where it holds no such
    /// kernel, the kernel generated and compiled (plan, code generator, shaderc: a tenth of a
    /// second and more that need no device either, so a first render of a scene compiles while
    /// the device opens), saved to the cache folder by [`VulkanRenderer::adopt`] (the renderer
    /// makes the folder). A scene the kernel cannot be made of (values its precision cannot
    /// hold, a kernel too large, a compile error) is left to the render, which reports it. A
    /// renderer without a cache folder still takes a compiled kernel.
    pub fn compile_ahead(
        dir: Option<&Path>,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> KernelReadAhead {
        let start = Instant::now();
        let read = match dir {
            Some(d) => Self::read_ahead(d, scene, settings),
            None => KernelReadAhead {
                key: spirv_key(scene, settings),
                read: Ok(None),
                source: KernelSource::Compiled,
                took: Duration::ZERO,
            },
        };
        if !matches!(read.read, Ok(None)) {
            return read;
        }
        let Ok(compiled) = compile_kernel(read.key, scene) else {
            return read;
        };
        KernelReadAhead {
            key: read.key,
            read: Ok(Some(compiled)),
            source: KernelSource::Compiled,
            took: start.elapsed(),
        }
    }

    /// Takes a kernel [read ahead](VulkanRenderer::read_ahead) from this renderer's cache
    /// folder: the first render of its scene under its settings takes it instead of reading
    /// the folder (reported as from the kernel cache, [`KernelSource::Disk`], in the time the
    /// read took, on whichever thread), and a problem the read met becomes a cache warning
    /// ([`VulkanRenderer::cache_warnings`]). A renderer without a cache folder (one that could
    /// not use it, and has said so) ignores it.
    ///
    /// A kernel [compiled ahead](VulkanRenderer::compile_ahead) is taken by any renderer,
    /// saved to its cache folder when it has one, and reported as compiled
    /// ([`KernelSource::Compiled`]) in the time it took.
    pub fn adopt(&self, ahead: KernelReadAhead) {
        let compiled = ahead.source == KernelSource::Compiled;
        if self.cache_dir.is_none() && !compiled {
            return;
        }
        match ahead.read {
            Ok(Some(k)) => {
                if compiled {
                    self.save(ahead.key, &k);
                }
                self.read_ahead
                    .lock()
                    .expect("read-ahead lock")
                    .insert(ahead.key, (Arc::new(k), ahead.took, ahead.source));
            }
            Ok(None) => {}
            Err(why) => self.warn(why),
        }
    }

    /// The cache folder, when there is one.
    pub fn cache_dir(&self) -> Option<&Path> {
        self.cache_dir.as_deref()
    }

    /// The last problem of the disk caches (see [`VulkanRenderer::cache_warnings`]).
    pub fn cache_warning(&self) -> Option<String> {
        self.cache_warnings
            .lock()
            .expect("cache warning lock")
            .last()
            .cloned()
    }

    /// Every problem of the disk caches so far, each once: a folder that cannot be used, a
    /// damaged entry (deleted and rebuilt), an entry that could not be saved. The caches are
    /// an optimisation: a render does not fail because of them.
    pub fn cache_warnings(&self) -> Vec<String> {
        self.cache_warnings
            .lock()
            .expect("cache warning lock")
            .clone()
    }

    fn warn(&self, what: String) {
        let mut list = self.cache_warnings.lock().expect("cache warning lock");
        if !list.contains(&what) {
            list.push(what);
        }
    }

    /// Bounds the cache folder's kernels to `bytes` together (default
    /// [`DEFAULT_KERNEL_CACHE_BYTES`]; the CLI takes `SDFMARCH_CACHE_MAX_MIB`,
    /// [`super::kernel_cache_limit`]): after each kernel it saves, the renderer removes the
    /// least recently used others beyond it ([`super::prune_kernels`]).
    pub fn set_kernel_cache_limit(&mut self, bytes: u64) {
        self.cache_limit = bytes;
    }

    /// The device context.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Gives the context back (for teardown checks).
    pub fn into_context(self) -> Context {
        self.ctx
    }

    /// The kernel of a scene (SPIR-V and scene data), compiled once per (scene, precision,
    /// variant): from memory after the first time, else from the disk cache when there is one
    /// and it holds this kernel (nothing planned, generated or compiled), else generated and
    /// compiled (and saved). Returns it
    /// with the time it took (zero from memory) and where it came from.
    #[doc(hidden)]
    pub fn compiled(
        &self,
        scene: &Scene,
        precision: Precision,
        variant: Variant,
    ) -> Result<(Arc<CompiledKernel>, Duration, KernelSource)> {
        self.compiled_as(
            (
                scene.content_key(),
                precision,
                variant,
                SoftBuiltins::NONE,
                RecordLayout::Full,
            ),
            scene,
        )
    }

    /// [`VulkanRenderer::compiled`] under its key.
    fn compiled_as(
        &self,
        key: SpirvKey,
        scene: &Scene,
    ) -> Result<(Arc<CompiledKernel>, Duration, KernelSource)> {
        if let Some(k) = self.spirv.lock().expect("spirv cache lock").get(&key) {
            return Ok((k.clone(), Duration::ZERO, KernelSource::Memory));
        }
        let start = Instant::now();
        let ahead = self
            .read_ahead
            .lock()
            .expect("read-ahead lock")
            .remove(&key);
        let (compiled, took, source) = match ahead {
            Some(found) => found,
            None => {
                let (k, source) = self.read_or_compile(key, scene)?;
                (k, start.elapsed(), source)
            }
        };
        self.spirv
            .lock()
            .expect("spirv cache lock")
            .insert(key, compiled.clone());
        Ok((compiled, took, source))
    }

    /// The kernel under `key` from the disk cache, else generated and compiled (and saved).
    fn read_or_compile(
        &self,
        key: SpirvKey,
        scene: &Scene,
    ) -> Result<(Arc<CompiledKernel>, KernelSource)> {
        let cached = match self.cache_dir.as_ref().map(|d| read_kernel(d, key)) {
            Some(Ok(k)) => k,
            Some(Err(why)) => {
                self.warn(why);
                None
            }
            None => None,
        };
        // Saved only after the scene passed the precision check of compile_kernel, under a key
        // that holds the scene and the precision: nothing to check again.
        if let Some(k) = cached {
            return Ok((Arc::new(k), KernelSource::Disk));
        }
        let compiled = compile_kernel(key, scene)?;
        self.save(key, &compiled);
        Ok((Arc::new(compiled), KernelSource::Compiled))
    }

    /// Saves a compiled kernel to the cache folder when there is one, then keeps the folder's
    /// kernels within the renderer's bound ([`VulkanRenderer::set_kernel_cache_limit`]): a
    /// problem of either is a cache warning.
    fn save(&self, key: SpirvKey, compiled: &CompiledKernel) {
        let Some(dir) = &self.cache_dir else { return };
        let file_key = kernel_cache_key(&key);
        let file = kernel_cache_file(dir, &file_key);
        if let Err(e) = sealed::write(&file, &file_key, &encode_kernel(compiled)) {
            self.warn(format!("could not save the kernel to the cache: {e}"));
            return;
        }
        if let Err(e) = prune_kernels(&dir.join(SPIRV_CACHE_DIR), &file, self.cache_limit) {
            self.warn(format!(
                "could not keep the kernel cache within {} MiB: {e}",
                self.cache_limit >> 20
            ));
        }
    }

    /// The pipeline of a scene's kernel for a workgroup size, with compile and pipeline times
    /// (the pipeline's including the driver's warm-up dispatch, [`Rendered::warmup`]).
    #[doc(hidden)]
    pub fn prepare(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration)> {
        let (kernel, compile, pipeline, _) = self.prepare_with_source(scene, settings)?;
        Ok((kernel, compile, pipeline))
    }

    /// [`VulkanRenderer::prepare`], also saying where the SPIR-V came from.
    #[doc(hidden)]
    pub fn prepare_with_source(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration, KernelSource)> {
        let p = self.prepared(scene, settings)?;
        Ok((p.kernel, p.compile, p.pipeline + p.warmup, p.source))
    }

    /// [`VulkanRenderer::prepare_with_source`] with the kernel's `pc.flags` and the driver's
    /// warm-up: a new pipeline is dispatched once over one workgroup (a 1 × 1 image), so that a
    /// driver that compiles the kernel at its first dispatch (lavapipe compiles it with LLVM
    /// then) does it before the render is timed, and the time is reported as part of "ready".
    pub(super) fn prepared(&self, scene: &Scene, settings: &VulkanSettings) -> Result<Prepared> {
        self.require_precision(settings.precision)?;
        // The scene's key (its canonical text hashed) is part of getting the kernel: timed
        // with it, so a kernel from memory or disk reports what finding it cost.
        let start = Instant::now();
        let key = spirv_key(scene, settings);
        let keyed = start.elapsed();
        let (k, compile, source) = self.compiled_as(key, scene)?;
        let compile = compile + keyed;
        let known = self
            .pipelines
            .lock()
            .expect("pipeline map lock")
            .get(&(key, settings.workgroup))
            .cloned();
        if let Some(kernel) = known {
            return Ok(Prepared {
                kernel,
                compile,
                pipeline: Duration::ZERO,
                warmup: Duration::ZERO,
                source,
                flags: k.flags,
            });
        }
        let start = Instant::now();
        let before = self.ctx.kernel_count();
        let kernel = self
            .ctx
            .pipeline_with_data(&k.spirv, settings.workgroup, &k.data)?;
        let pipeline = if self.ctx.kernel_count() > before {
            let took = start.elapsed();
            if let Some(dir) = &self.cache_dir {
                let path = dir.join(PIPELINE_CACHE_FILE);
                if let Err(e) = self.ctx.save_pipeline_cache(&path) {
                    self.warn(format!("could not save the pipeline cache: {e}"));
                }
            }
            took
        } else {
            Duration::ZERO
        };
        let start = Instant::now();
        self.ctx
            .render_frame(&kernel, 1, 1, &settings.dispatch(k.flags), &mut |_, _| {})?;
        let warmup = start.elapsed();
        self.pipelines
            .lock()
            .expect("pipeline map lock")
            .insert((key, settings.workgroup), kernel.clone());
        Ok(Prepared {
            kernel,
            compile,
            pipeline,
            warmup,
            source,
            flags: k.flags,
        })
    }

    /// `Ok` when kernels of `precision` can run on this device: f64 needs `shaderFloat64`
    /// supported ([`RenderError::Unsupported`] when the device lacks it) and enabled
    /// ([`gpu::GpuError::FeatureNotEnabled`] for a device given to
    /// [`Context::from_external`] without it).
    pub fn require_precision(&self, precision: Precision) -> Result<()> {
        if precision == Precision::F32 {
            return Ok(());
        }
        match self.ctx.require(gpu::DeviceFeature::ShaderFloat64) {
            Ok(()) => Ok(()),
            Err(gpu::GpuError::MissingFeature { device, .. }) => Err(RenderError::Unsupported {
                device,
                what: "f64 needs shaderFloat64, which this device lacks (use --precision f32)"
                    .into(),
            }),
            Err(e) => Err(e.into()),
        }
    }

    /// [`RenderError::LoopLimit`] for a frame of this device with pixels the driver did not let
    /// the kernel finish ([`Frame::loop_limited`]), naming the device and its loop limit
    /// ([`Context::loop_limit`], probed on first use); `None` when every pixel was computed.
    pub fn loop_limit_error(&self, frame: &Frame) -> Option<RenderError> {
        self.loop_limit_error_of(frame.loop_limited(), frame.len())
    }

    /// [`VulkanRenderer::loop_limit_error`] of a streamed frame: `pixels` of `total` were not
    /// computed.
    pub fn loop_limit_error_of(&self, pixels: usize, total: usize) -> Option<RenderError> {
        if pixels == 0 {
            return None;
        }
        let info = self.ctx.info();
        Some(RenderError::LoopLimit {
            device: info.name.clone(),
            driver: info.driver(),
            limit: self.ctx.loop_limit().ok().flatten(),
            pixels,
            total,
            lanes: info.subgroup_size,
        })
    }

    /// Renders a scene; `progress(tiles_done, tiles_total)` is called as tiles are read back.
    /// Pixels the driver did not let the kernel finish come back as
    /// [`crate::frame::Outcome::LoopLimit`] ([`VulkanRenderer::loop_limit_error`] says so).
    pub fn render(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Rendered> {
        let start = Instant::now();
        check_frame_fits(width, height, None)?;
        let p = self.prepared(scene, settings)?;
        let out = self.ctx.render_frame(
            &p.kernel,
            width,
            height,
            &settings.dispatch(p.flags),
            progress,
        )?;
        Ok(Rendered {
            frame: out.frame,
            compile: p.compile,
            pipeline: p.pipeline,
            warmup: p.warmup,
            timing: Some(out.timing),
            wall: start.elapsed(),
            kernel_source: Some(p.source),
        })
    }

    /// Renders rows `rows` of a `width`×`height` image of a scene, handing each tile to `sink`
    /// as it is read back ([`Context::render_stream`]): nothing of the frame is kept, so any
    /// size fits in host memory (with [`crate::frame::stream::Assembler`] as the sink, rows
    /// in order for a streaming encoder). Pixels are those of [`VulkanRenderer::render`]'s
    /// frame, whatever `rows` are. `progress(tiles_done, tiles_total)` counts the tiles of
    /// `rows`.
    #[allow(clippy::too_many_arguments)] // the render's inputs, its rows and where they go
    pub fn render_stream(
        &self,
        scene: &Scene,
        (width, height): (u32, u32),
        rows: std::ops::Range<u32>,
        settings: &VulkanSettings,
        sink: &mut dyn crate::frame::stream::TileSink,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<RenderedToBuffer> {
        let start = Instant::now();
        let p = self.prepared(scene, settings)?;
        let timing = self.ctx.render_stream(
            &p.kernel,
            width,
            height,
            rows,
            &settings.dispatch(p.flags),
            sink,
            progress,
        )?;
        Ok(p.rendered(timing, start))
    }

    /// [`VulkanRenderer::render`] into a buffer of the caller's on this renderer's device
    /// (made with the `unsafe` [`Context::target_buffer`]): nothing is read back to the host.
    /// Every tile's records are copied into it on the device, record `y * width + x` at byte
    /// `target.offset() + (y * width + x) * R` (`R` the bytes of the kernel's record,
    /// [`VulkanSettings::record`]: [`crate::render::PixelRecord`]'s 48 — RGBA, distance, steps,
    /// material, outcome, normal — or [`crate::abi::ColourRecord`]'s 16). When it returns the copies are done
    /// and visible to later commands on the context's queue and to the host (for memory that is
    /// not host-coherent, invalidate before reading). A buffer of another device, or too small
    /// for the image, is refused before any work. Pixels the driver did not let the kernel
    /// finish are marked in their records' `outcome` ([`crate::frame::Outcome::LoopLimit`]),
    /// which only the caller can see.
    pub fn render_to_buffer(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
        target: &gpu::TargetBuffer,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<RenderedToBuffer> {
        let start = Instant::now();
        let p = self.prepared(scene, settings)?;
        let timing = self.ctx.render_to_buffer(
            &p.kernel,
            width,
            height,
            &settings.dispatch(p.flags),
            target,
            progress,
        )?;
        Ok(p.rendered(timing, start))
    }
}

/// A kernel ready to dispatch, with what getting it ready took.
pub(super) struct Prepared {
    pub(super) kernel: Arc<GpuKernel>,
    pub(super) compile: Duration,
    pub(super) pipeline: Duration,
    /// The warm-up dispatch of a new pipeline (zero for a known one).
    pub(super) warmup: Duration,
    pub(super) source: KernelSource,
    pub(super) flags: u32,
}

impl Prepared {
    /// What a render with this kernel returns: its times, the dispatch's `timing` and the wall
    /// time since `start`.
    fn rendered(&self, timing: super::Timing, start: Instant) -> RenderedToBuffer {
        RenderedToBuffer {
            compile: self.compile,
            pipeline: self.pipeline,
            warmup: self.warmup,
            timing,
            wall: start.elapsed(),
            kernel_source: self.source,
        }
    }
}

/// The kernel of `scene` under `key`, generated and compiled. A scene that is not valid
/// ([`Scene::validate`]: one made with the builder can be anything) or holds values the precision
/// cannot is refused by path, once per kernel: the key holds the scene and the precision, and a
/// kernel in a cache was compiled from a scene that passed.
fn compile_kernel(key: SpirvKey, scene: &Scene) -> Result<CompiledKernel> {
    let (_, precision, variant, soft, record) = key;
    scene.validate_for(&[precision])?;
    let analysis = scene.analyse();
    let kernel = codegen::generate(scene, &analysis, precision, variant)
        .with_software_builtins(soft)
        .with_record_layout(record);
    Ok(CompiledKernel {
        spirv: codegen::compile(&kernel)?,
        data: kernel.data.into(),
        flags: codegen::runtime_flags(&analysis, scene),
    })
}

/// The first of `dir` and the folders above it that is a symbolic link to nothing, and where
/// it points.
fn dangling_link(dir: &Path) -> Option<(PathBuf, PathBuf)> {
    dir.ancestors().find_map(|p| {
        let link = std::fs::symlink_metadata(p).ok()?.file_type().is_symlink();
        (link && std::fs::metadata(p).is_err())
            .then(|| Some((p.to_path_buf(), std::fs::read_link(p).ok()?)))
            .flatten()
    })
}

/// The kernel under `key` in the cache folder `dir` ([`load_kernel`]), marked used when found
/// ([`mark_used`]).
fn read_kernel(dir: &Path, key: SpirvKey) -> std::result::Result<Option<CompiledKernel>, String> {
    let file_key = kernel_cache_key(&key);
    let file = kernel_cache_file(dir, &file_key);
    let read = load_kernel(&file, &file_key);
    if let Ok(Some(_)) = &read {
        mark_used(&file);
    }
    read
}
