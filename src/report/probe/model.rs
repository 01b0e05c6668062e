//! The probe's data: what a device's builtins measured, against f64 on the host and the
//! specification's bound, and the driver's properties that change results.

use serde::{Deserialize, Serialize};

use super::spec::Bound;

/// Errors of the probe.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The probe kernel could not be compiled or run on the device.
    #[error("probing '{device}': {message}")]
    Device {
        /// The device name.
        device: String,
        /// What failed.
        message: String,
    },
}

/// Result of the probe.
pub type Result<T, E = ProbeError> = std::result::Result<T, E>;

/// Whether a row measures the driver's builtin or the kernel's own software version of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// The driver's builtin (GLSL.std.450 or a core instruction).
    Driver,
    /// The kernel's software f32 function (`shaders/lib/fsoft.glsl`), which the kernels use
    /// with [`crate::render::SoftBuiltins`].
    Software,
}

/// One builtin over one range of inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuiltinRow {
    /// The builtin as GLSL writes it (`sin`, `x / y`, `normalize`), or the software function.
    pub builtin: String,
    /// Driver builtin or the kernel's software version.
    pub source: Source,
    /// The inputs, in words (`[-π, π]`, `x in (0, 1], y in [1, 127]`).
    pub range: String,
    /// Number of results measured.
    pub results: usize,
    /// Results equal to the f64 value rounded to f32.
    pub exact: usize,
    /// Largest absolute error against f64.
    pub max_abs: f64,
    /// Largest error in ULPs of the exact value (the specification's `ulp`).
    pub max_ulps: f64,
    /// Mean error in ULPs.
    pub mean_ulps: f64,
    /// The inputs of the worst result (in ULPs), as f32 values.
    pub worst_input: Vec<f32>,
    /// The device's result there.
    pub worst_result: f32,
    /// The exact (f64) value there.
    pub worst_exact: f64,
    /// The specification's requirement, in words.
    pub spec: String,
    /// The bound at the worst input, as the spec's rule gives it (`None` where it promises
    /// nothing).
    pub bound_at_worst: Option<Bound>,
    /// Results beyond the specification's bound at their input.
    pub out_of_spec: usize,
    /// Results at inputs where the specification promises nothing.
    pub unbounded: usize,
    /// The largest error as a share of the bound at its input (1 = at the bound; over 1 is out
    /// of spec); `None` when no result is bounded.
    pub worst_share_of_bound: Option<f64>,
}

impl BuiltinRow {
    /// `true` when every bounded result is within the specification.
    pub fn in_spec(&self) -> bool {
        self.out_of_spec == 0
    }
}

/// Whether the driver fuses `a * b + c` into one rounding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contraction {
    /// Inputs, each chosen so that one rounding and two give different results.
    pub inputs: usize,
    /// `precise` `a * b + c` (SPIR-V `NoContraction`) that came back fused: must be 0.
    pub precise_fused: usize,
    /// Plain `a * b + c` that came back fused (allowed).
    pub plain_fused: usize,
    /// `fma(a, b, c)` that came back fused (either is allowed: its precision is inherited from
    /// a multiply and an add).
    pub fma_fused: usize,
    /// Results that are neither of the two roundings.
    pub neither: usize,
}

impl Contraction {
    /// `true` when `precise` blocked contraction on every input.
    pub fn precise_holds(&self) -> bool {
        self.precise_fused == 0 && self.neither == 0
    }
}

/// What the driver does with subnormal (denormal) f32 values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Denormals {
    /// Subnormal products measured (`x * 0.75` for a subnormal `x`).
    pub inputs: usize,
    /// Products kept exactly.
    pub products_kept: usize,
    /// Products flushed to zero.
    pub products_flushed: usize,
    /// `x * 1` kept exactly.
    pub operands_kept: usize,
}

impl Denormals {
    /// `kept`, `flushed`, or `mixed`, for the table.
    pub fn verdict(&self) -> &'static str {
        if self.products_kept == self.inputs && self.operands_kept == self.inputs {
            "kept"
        } else if self.products_flushed == self.inputs {
            "flushed to zero"
        } else {
            "mixed"
        }
    }
}

/// The device a probe ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbedDevice {
    /// Device name.
    pub name: String,
    /// Device type.
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver information (Mesa: its version and LLVM's).
    pub driver_info: String,
    /// Driver version, decoded with the vendor's scheme.
    pub driver_version: String,
    /// Vulkan API version.
    pub api_version: String,
    /// Device UUID.
    pub device_uuid: String,
    /// Default subgroup size.
    pub subgroup_size: u32,
    /// Whether the device has `shaderFloat64` (the f64 kernels need it).
    pub shader_float64: bool,
}

/// Everything `sdfmarch probe` measured on one device.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeReport {
    /// The device.
    pub device: ProbedDevice,
    /// One row per builtin and range, driver builtins first.
    pub rows: Vec<BuiltinRow>,
    /// Fused multiply-add.
    pub contraction: Contraction,
    /// Subnormals.
    pub denormals: Denormals,
    /// The iterations the driver lets one loop run (llvmpipe's loop limiter); `None` when the
    /// probe loop ran to its end.
    pub loop_limit: Option<u32>,
    /// The iterations the loop probe asked for.
    pub loop_probe_iterations: u32,
}

impl ProbeReport {
    /// The rows of a builtin (`sin`, `pow`, ...) from one source.
    pub fn rows_of<'a>(
        &'a self,
        builtin: &'a str,
        source: Source,
    ) -> impl Iterator<Item = &'a BuiltinRow> + 'a {
        self.rows
            .iter()
            .filter(move |r| r.builtin == builtin && r.source == source)
    }

    /// The largest absolute error of a driver builtin over its first range (the one the kernels
    /// use), `None` when it was not measured.
    pub fn max_abs(&self, builtin: &str) -> Option<f64> {
        self.rows_of(builtin, Source::Driver)
            .next()
            .map(|r| r.max_abs)
    }

    /// The largest error in ULPs of a driver builtin over its first range.
    pub fn max_ulps(&self, builtin: &str) -> Option<f64> {
        self.rows_of(builtin, Source::Driver)
            .next()
            .map(|r| r.max_ulps)
    }

    /// What breaks the specification, one line each: builtins beyond their bound, `precise`
    /// not blocking contraction.
    pub fn out_of_spec(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .rows
            .iter()
            .filter(|r| !r.in_spec())
            .map(|r| {
                format!(
                    "{}{} on {}: {} of {} results beyond the bound ({}), worst {:.3} ULP at {:?}",
                    r.builtin,
                    if r.source == Source::Software {
                        " (software)"
                    } else {
                        ""
                    },
                    r.range,
                    r.out_of_spec,
                    r.results,
                    r.spec,
                    r.max_ulps,
                    r.worst_input
                )
            })
            .collect();
        let c = &self.contraction;
        if !c.precise_holds() {
            out.push(format!(
                "precise a * b + c: {} of {} came back fused and {} neither rounding \
                 (NoContraction must keep the multiply and the add apart)",
                c.precise_fused, c.inputs, c.neither
            ));
        }
        out
    }
}
