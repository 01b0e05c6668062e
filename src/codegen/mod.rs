//! Scene → GLSL compute kernel generation and shaderc compilation.
//!
//! [`generate`] writes the kernel of one scene: its distance function `map` generated from the
//! tree with every parameter baked in as a literal (converted exactly as the CPU reference
//! converts it), its materials, camera basis, lights, background and settings as constants, and
//! `#include` lines for the pieces of the static library (`shaders/*.glsl`, embedded with
//! [`library_sources`]) it needs: the primitives, operators and warps of the scene, the marcher,
//! the normal estimate and the shading features in use. Every formula follows `src/cpu/` (the
//! specification) line by line, in the same order of operations. The library is written once
//! for both precisions against the `real`/`real3` macros the kernel defines.
//!
//! [`Variant::Specialised`] compiles in only what the scene uses, every parameter a literal;
//! [`Variant::AllFeatures`] compiles in every shading feature, switches them with `pc.flags`
//! ([`crate::abi::flags`]) and reads their parameters (AO and shadow settings, ambient light,
//! background, lights, material table) from the scene data at run time (`params.rs`);
//! [`runtime_flags`] gives the flags with which both variants produce the same image.
//!
//! [`compile()`] turns a kernel into SPIR-V with shaderc (Vulkan 1.1, optimised for performance),
//! resolving the `#include`s from the embedded library; [`spirv_local_size_ids`] reads back which
//! specialization constants set the workgroup size.
//!
//! ```
//! use sdfmarch::codegen::{self, Variant};
//! use sdfmarch::{Precision, scene::Scene};
//!
//! let scene = Scene::seed();
//! let kernel = codegen::generate(&scene, &scene.analyse(), Precision::F32, Variant::Specialised);
//! assert!(kernel.source.contains("Sample map(real3 p)"));
//! assert!(kernel.includes().contains(&"warp_twist.glsl"));
//! // Then: let spirv = codegen::compile(&kernel)?; (see tests/codegen.rs)
//! ```

mod compile;
mod error;
mod kernel;
mod library;
pub mod literal;
mod map;
mod params;
mod primary;
mod shadow;
mod spirv;

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

pub use compile::{compile, compile_glsl, compile_with_debug_info, compiler_startup, fits};
pub use error::{CodegenError, Result};
pub use library::{
    DPOW_TEST_COMP, DTRIG_TEST_COMP, expand_includes, library_source, library_sources,
};
pub use map::{AO_WALK_MAX_ITEMS, AO_WALK_MAX_SAMPLES};
pub use spirv::{LocalSizeIds, spirv_local_size_ids, spirv_words};

use crate::abi::{RecordLayout, flags};
use crate::plan::march::Algorithm;
use crate::precision::Precision;
use crate::scene::{Analysis, Feature, Scene};

/// Which shading code a kernel compiles in: the one kernel-variant type of the crate (command
/// line `--kernel`, reports, caches), spelt `specialised`, `all-features` or `naive` everywhere
/// ([`Variant::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Only the features the scene uses (the default).
    #[default]
    #[cfg_attr(feature = "cli", value(help = "Only the code the scene uses"))]
    Specialised,
    /// Every shading feature (AO, soft shadows, specular, checker, material selection) compiled in
    /// and switched at run time by `pc.flags` (see [`runtime_flags`]), the shading parameters
    /// read from the scene data at run time. The distance function is the scene's, as in the
    /// specialised kernel.
    #[cfg_attr(
        feature = "cli",
        value(help = "Every shading feature, switched at run time")
    )]
    AllFeatures,
    /// The specialised kernel with primary rays traced by the algorithm before the scene-aware
    /// plan ([`crate::plan::march::Algorithm::Naive`]): for measuring what the plan gains.
    #[cfg_attr(
        feature = "cli",
        value(help = "The specialised kernel, marched without the scene-aware plan")
    )]
    Naive,
}

impl Variant {
    /// The two shading variants, the specialised first.
    pub const ALL: [Variant; 2] = [Variant::Specialised, Variant::AllFeatures];

    /// Every variant, [`Variant::Naive`] last.
    pub const EVERY: [Variant; 3] = [Variant::Specialised, Variant::AllFeatures, Variant::Naive];

    /// How the variant traces primary rays.
    pub fn algorithm(self) -> Algorithm {
        match self {
            Variant::Naive => Algorithm::Naive,
            _ => Algorithm::SceneAware,
        }
    }

    /// The name of the variant on the command line, in reports and in caches: `specialised` or
    /// `all-features`.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Specialised => "specialised",
            Variant::AllFeatures => "all-features",
            Variant::Naive => "naive",
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Variant::EVERY
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("'{s}': expected specialised, all-features or naive"))
    }
}

/// Which builtins an f32 kernel computes with its own software functions
/// (`shaders/lib/fsoft.glsl`: +, −, ×, ÷ and bit operations only, each `precise`) instead of the
/// driver's, so that two conformant drivers compute them bit for bit alike
/// ([`Kernel::with_software_builtins`]). `sdfmarch compare --explain` renders with them to
/// attribute a difference between drivers to their builtins; `sdfmarch probe` measures them. The
/// default, none, uses the driver's builtins. f64 kernels use the library's own sin, cos and pow
/// already (`dtrig.glsl`, `dpow.glsl`), so the option changes nothing there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct SoftBuiltins {
    /// sin and cos (the twist's, the bend's and the displacement's angles).
    pub sin_cos: bool,
    /// pow (the specular term).
    pub pow: bool,
}

impl SoftBuiltins {
    /// No builtin replaced.
    pub const NONE: SoftBuiltins = SoftBuiltins {
        sin_cos: false,
        pow: false,
    };
    /// Every builtin the option can replace.
    pub const ALL: SoftBuiltins = SoftBuiltins {
        sin_cos: true,
        pow: true,
    };

    /// `true` when some builtin is replaced.
    pub fn any(self) -> bool {
        self.sin_cos || self.pow
    }

    /// The replaced builtins in words: `sin/cos`, `pow`, `sin/cos + pow`, or `none`.
    pub fn name(self) -> &'static str {
        match (self.sin_cos, self.pow) {
            (false, false) => "none",
            (true, false) => "sin/cos",
            (false, true) => "pow",
            (true, true) => "sin/cos + pow",
        }
    }
}

/// A generated compute kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    /// The full GLSL of the kernel, with `#include` lines for the static library.
    pub source: String,
    /// The precision it marches in.
    pub precision: Precision,
    /// The variant.
    pub variant: Variant,
    /// The features compiled in.
    pub features: BTreeSet<Feature>,
    /// Scene data the kernel reads (the BVHs and cell lists of culled unions' groups, the
    /// all-features kernel's shading parameters), in chunks of at most
    /// [`crate::abi::SCENE_DATA_CHUNK_BYTES`] (little-endian `vec4`s, `dvec4`s in f64 kernels),
    /// chunk `c` at binding [`crate::abi::SCENE_DATA_FIRST_BINDING`] + `c`. Empty when it reads
    /// none; otherwise render it with [`crate::gpu::Context::pipeline_with_data`].
    pub data: Vec<Vec<u8>>,
    /// Why the scene does not fit a kernel (its scene data beyond the limits of
    /// [`crate::abi::SCENE_DATA_MAX_CHUNKS`] buffers of [`crate::abi::SCENE_DATA_CHUNK_BYTES`]),
    /// when it does not: [`compile()`] refuses such a kernel.
    pub too_large: Option<String>,
}

impl Kernel {
    /// The name the kernel is compiled under (and that compile errors name).
    pub const NAME: &'static str = "sdfmarch_kernel.comp";

    /// The source with the library `#include`s expanded: the text the compiler sees.
    pub fn expanded_source(&self) -> String {
        expand_includes(&self.source)
    }

    /// The source as one self-contained file (`sdfmarch info --emit glsl`): the includes
    /// expanded and the include extension line dropped, so `glslangValidator` or `glslc` (or
    /// shaderc without an include callback) compile it as it is.
    pub fn standalone_source(&self) -> String {
        self.expanded_source()
            .lines()
            .filter(|l| {
                !l.trim_start()
                    .starts_with("#extension GL_GOOGLE_include_directive")
            })
            .flat_map(|l| [l, "\n"])
            .collect()
    }

    /// The same kernel with fused multiply-add contraction allowed (`PRECISE` defined empty, so
    /// no `precise` qualifiers): possibly faster on devices with fma, but no longer rounding every
    /// operation as the Rust reference does. For run-time/error studies; the default kernels are
    /// precise.
    pub fn with_contraction(mut self) -> Kernel {
        self.source = self
            .source
            .replacen(kernel::PRECISE_ON, kernel::PRECISE_OFF, 1);
        self
    }

    /// The same kernel with the diagnostics of the stability report compiled in
    /// (`SDF_DIAGNOSTICS`): it renders the same colours, depths, steps, materials and outcomes,
    /// but its alpha channel holds `2 · overshoots + normal_fallback` per pixel, as
    /// [`crate::cpu::PixelDiagnostics`] defines them (decode with
    /// [`crate::render::diagnostics::decode_gpu_diagnostics`]).
    pub fn with_diagnostics(mut self) -> Kernel {
        if !self.has_diagnostics() {
            self.define_after_precise(kernel::DIAGNOSTICS_ON);
        }
        self
    }

    /// The same kernel writing a [`crate::abi::ColourRecord`] per pixel (colour, steps and
    /// outcome: [`RecordLayout::Colour`]) instead of the whole [`crate::abi::PixelRecord`], for a
    /// render whose outputs need nothing else; the picture is the same. A kernel with
    /// diagnostics (which it writes to the full record's alpha) comes back unchanged.
    pub fn with_colour_record(mut self) -> Kernel {
        if self.record_layout() == RecordLayout::Full && !self.has_diagnostics() {
            self.define_after_precise(kernel::COLOUR_RECORD_ON);
        }
        self
    }

    /// The same kernel writing the records of `layout` ([`Kernel::with_colour_record`] for
    /// [`RecordLayout::Colour`]; a kernel is generated with [`RecordLayout::Full`]).
    pub fn with_record_layout(self, layout: RecordLayout) -> Kernel {
        match layout {
            RecordLayout::Full => self,
            RecordLayout::Colour => self.with_colour_record(),
        }
    }

    /// The record the kernel writes per pixel.
    pub fn record_layout(&self) -> RecordLayout {
        if self.source.contains(kernel::COLOUR_RECORD_ON) {
            RecordLayout::Colour
        } else {
            RecordLayout::Full
        }
    }

    /// The same kernel without the range reduction of warp and noise angles (`trig_reduce.glsl`
    /// passes them through): sin/cos see the raw angles, as before the reduction existed. For
    /// the stability report's trig study only; the CPU reference always reduces.
    pub fn without_trig_reduction(mut self) -> Kernel {
        if !self.source.contains(kernel::NO_TRIG_REDUCTION) {
            self.define_after_precise(kernel::NO_TRIG_REDUCTION);
        }
        self
    }

    /// The same f32 kernel with sin/cos replaced by a model of the least accurate conformant
    /// device (`fsincos_spec_min` in `fsincos.glsl`: error about 2⁻¹¹ at ±π, unbounded outside
    /// [−π, π]). For the stability report's trig study; f64 kernels (whose sin/cos are the
    /// kernel's own) and kernels without trigonometry come back unchanged.
    pub fn with_spec_minimum_trig(mut self) -> Kernel {
        self.source = self
            .source
            .replacen(kernel::F32_TRIG.0, kernel::F32_TRIG.1, 1);
        self
    }

    /// The same f32 kernel with the builtins `soft` names computed by the kernel's own software
    /// functions (`fsoft.glsl`; see [`SoftBuiltins`]). f64 kernels, and builtins a kernel does not
    /// use, are left as they are.
    pub fn with_software_builtins(mut self, soft: SoftBuiltins) -> Kernel {
        if self.precision != Precision::F32 || !soft.any() {
            return self;
        }
        let before = self.source.clone();
        if soft.sin_cos {
            self.source = self
                .source
                .replacen(kernel::F32_TRIG.0, kernel::F32_TRIG_SOFT, 1);
        }
        if soft.pow {
            self.source = self
                .source
                .replacen(kernel::F32_POW.0, kernel::F32_POW.1, 1);
        }
        if self.source != before && !self.source.contains(kernel::SOFT_INCLUDE) {
            self.define_after_precise(kernel::SOFT_INCLUDE);
        }
        self
    }

    /// The builtins of this kernel that [`Kernel::with_software_builtins`] can replace (sin/cos
    /// when it has trigonometry, pow when it has a specular term; none in f64).
    pub fn replaceable_builtins(&self) -> SoftBuiltins {
        SoftBuiltins {
            sin_cos: self.source.contains(kernel::F32_TRIG.0),
            pow: self.source.contains(kernel::F32_POW.0),
        }
    }

    fn define_after_precise(&mut self, line: &str) {
        let at = if self.is_precise() {
            kernel::PRECISE_ON
        } else {
            kernel::PRECISE_OFF
        };
        self.source = self.source.replacen(at, &format!("{at}{line}"), 1);
    }

    /// True when [`Kernel::with_diagnostics`] was applied.
    pub fn has_diagnostics(&self) -> bool {
        self.source.contains(kernel::DIAGNOSTICS_ON)
    }

    /// True unless [`Kernel::with_contraction`] was applied.
    pub fn is_precise(&self) -> bool {
        self.source.contains(kernel::PRECISE_ON)
    }

    /// The library files the kernel includes, in order.
    pub fn includes(&self) -> Vec<&str> {
        self.source
            .lines()
            .filter_map(library::include_name)
            .collect()
    }
}

/// A GLSL kernel of the caller's that follows [`crate::abi`] (writing its records with
/// `abi.glsl`'s `write_record`), made to write `layout`'s records: for
/// [`RecordLayout::Colour`] the define of [`Kernel::with_colour_record`] after its `#version`
/// line (at the start when it has none).
pub fn source_with_record_layout(source: &str, layout: RecordLayout) -> String {
    match layout {
        RecordLayout::Full => source.to_string(),
        RecordLayout::Colour => after_version_line(source, kernel::COLOUR_RECORD_ON),
    }
}

/// `source` with `lines` inserted after its `#version` line (at the start when it has none),
/// whatever the version: where a GLSL source's own defines must go.
pub fn after_version_line(source: &str, lines: &str) -> String {
    let at = source.find("#version").map_or(0, |v| {
        source[v..].find('\n').map_or(source.len(), |n| v + n + 1)
    });
    format!("{}{}{}", &source[..at], lines, &source[at..])
}

/// Generates the compute kernel of a scene (see the [module documentation](self)). `analysis`
/// must be the scene's ([`Scene::analyse`]); the scene should be valid ([`Scene::validate`]).
pub fn generate(
    scene: &Scene,
    analysis: &Analysis,
    precision: Precision,
    variant: Variant,
) -> Kernel {
    GENERATED.with(|n| n.set(n.get() + 1));
    kernel::generate(scene, analysis, precision, variant)
}

thread_local! {
    static GENERATED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many kernels [`generate`] has made (plans and scene data built) on the calling thread:
/// for tests that show a cached kernel skips the code generator.
#[doc(hidden)]
pub fn kernels_generated_on_this_thread() -> u64 {
    GENERATED.with(|n| n.get())
}

/// The `pc.flags` with which the [`Variant::AllFeatures`] kernel of a scene renders the same image
/// as its [`Variant::Specialised`] kernel (and the CPU reference): a bit for each shading feature
/// the scene uses. Specialised kernels ignore the flags.
pub fn runtime_flags(analysis: &Analysis, scene: &Scene) -> u32 {
    let mut f = 0;
    if scene.settings.ao.is_some() {
        f |= flags::AO;
    }
    if scene.settings.shadows.is_some() {
        f |= flags::SHADOWS;
    }
    if analysis.uses(Feature::Specular) {
        f |= flags::SPECULAR;
    }
    if analysis.uses(Feature::Checker) {
        f |= flags::CHECKER;
    }
    if analysis.uses(Feature::Materials) {
        f |= flags::MATERIALS;
    }
    f
}
