//! # sdfmarch
//!
//! A headless Vulkan compute renderer for signed-distance-function scenes, with a CPU reference
//! implementation of the same maths that every GPU result is diffed against.
//!
//! A [`Scene`] is a tree of SDF primitives, boolean and smooth operators, domain warps and
//! materials, read from a RON file ([`Scene::from_ron_file`]) or built with [`builder`]. A
//! [`VulkanRenderer`] generates a compute kernel for it, compiles it (shaderc, linked into the
//! crate) and renders it on a Vulkan device in tiles; [`render_cpu`] sphere-traces it on the
//! CPU. Both return a [`Frame`]: linear RGBA plus per-pixel AOVs (distance, steps, material,
//! [`Outcome`]), which [`frame::output`] writes as PNG or EXR.
//!
//! ```
//! use sdfmarch::builder::*;
//! use sdfmarch::{Axis, GpuOptions, Material, Precision, Scene, VulkanRenderer, VulkanSettings};
//!
//! let column = rounded_box([0.4, 1.5, 0.4], 0.05)
//!     .twist(Axis::Y, 1.0)
//!     .translate([0.0, 1.5, 0.0])
//!     .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5));
//! let floor = plane([0.0, 1.0, 0.0], 0.0).material(Material::new([0.9, 0.9, 0.9], 8.0, 0.1));
//! let scene = Scene::new(union([column, floor]))
//!     .with_camera([0.0, 2.0, -6.0], [0.0, 1.0, 0.0], 40.0);
//! scene.validate()?;
//!
//! // The best Vulkan device of the machine (lavapipe runs on the CPU where there is no GPU).
//! let renderer = VulkanRenderer::new(&GpuOptions::default())?;
//! let settings = VulkanSettings { precision: Precision::F32, ..VulkanSettings::default() };
//! let gpu = renderer.render(&scene, 64, 48, &settings, &mut |_tiles_done, _tiles| {})?;
//! assert_eq!(gpu.frame.len(), 64 * 48);
//! assert!(renderer.loop_limit_error(&gpu.frame).is_none(), "every pixel was computed");
//!
//! // The CPU reference of the same scene agrees with it (within f32 round-off at edges).
//! let cpu = sdfmarch::render_cpu(&scene, 64, 48, Precision::F32, &|_row| {})?;
//! let n = gpu.frame.len();
//! let same = (0..n).filter(|&i| gpu.frame.outcome[i] == cpu.frame.outcome[i]).count();
//! assert!(same >= n * 99 / 100, "{same} of {n} pixels agree");
//!
//! let png = std::env::temp_dir().join("sdfmarch-doc.png");
//! sdfmarch::frame::output::write_image(&gpu.frame, scene.exposure as f32, &png)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A renderer compiles a scene's kernel once and caches it (and, with
//! [`VulkanRenderer::with_cache_dir`], keeps it on disk for later processes).
//!
//! ## Bring your own device
//!
//! An application with its own Vulkan device hands it over with the `unsafe`
//! [`Context::from_external`] (an [`ExternalDevice`]: its queue family and index, the features
//! it enabled), wraps the context in a renderer ([`VulkanRenderer::with_context`]), and renders
//! either to host memory or into a buffer of its own ([`Context::target_buffer`],
//! [`VulkanRenderer::render_to_buffer`]). The crate re-exports the [`ash`] it is built with.
//!
//! ## Features
//!
//! - `cli` (default): the `sdfmarch` binary and its dependencies (clap, indicatif, anyhow).
//! - `plots` (default): the reports' plots (plotters); without it the commands that plot say so.
//! - `testing`: test inputs (scene catalogue, random scenes, fuzzer) for the test suite.
//!
//! A library user needs neither default:
//! `sdfmarch = { version = "0.1", default-features = false }`.
//!
//! ## Building
//!
//! shaderc is linked statically. Where the system's `libshaderc_combined.a` does not contain
//! glslang (Debian, Ubuntu: `libshaderc-dev glslang-dev spirv-tools`), the build script links
//! glslang's and SPIRV-Tools' static archives beside it, so a crate that depends on sdfmarch
//! needs no configuration of its own; `SHADERC_LIB_DIR` names another folder.
//!
//! ## Modules
//!
//! [`scene`] (the model, RON, builder, validation, analysis), [`frame`] (frames, images,
//! diffs), [`render`] (the renderers, their settings and devices) and [`oracle`] (the
//! independent f64 reference that checks them, docs/correctness.md) are the API; [`files`]
//! (atomic writes, sealed caches, bounded reads) is the crate's own file handling; the other
//! layers (docs/architecture.md) are public for its binary and tests only and hidden from
//! these docs.

#[doc(hidden)]
pub mod abi;
#[doc(hidden)]
pub mod codegen;
#[doc(hidden)]
pub mod cpu;
#[doc(hidden)]
pub mod files;
pub(crate) mod fnv;
pub mod frame;
#[doc(hidden)]
pub mod gpu;
pub mod oracle;
#[doc(hidden)]
pub mod plan;
mod precision;
pub mod render;
#[doc(hidden)]
pub mod report;
pub mod rng;
pub mod scene;
#[cfg(feature = "testing")]
#[doc(hidden)]
pub mod testing;

pub use ash;
pub use frame::output::OutputError;
pub use frame::{Frame, Outcome};
pub use precision::Precision;
#[doc(hidden)]
pub use precision::{real, vec3};
pub use render::{
    Backend, CodegenError, Context, CpuReference, DeviceFeature, DeviceInfo, DeviceSelector,
    EnabledFeatures, ExternalDevice, GpuError, GpuOptions, RenderBackend, RenderError, Rendered,
    RenderedToBuffer, TargetBuffer, Variant, VulkanRenderer, VulkanSettings, list_devices,
    render_cpu,
};
pub use scene::{Axis, Background, CheckerAxes, Light, Material, Node, Scene, SceneError, builder};
