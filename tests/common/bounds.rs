//! Bounds of a comparison of a device's frame with the CPU reference, with the reason for each,
//! and the bounds of another driver derived from its measured builtin precision
//! (`sdfmarch probe`).

use sdfmarch::frame::Frame;
use sdfmarch::frame::diff::{DiffStats, diff};
use sdfmarch::report::probe::ProbeReport;

/// Bounds of a backend comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// Max abs linear RGB difference on interior pixels (both hit the same material, or both
    /// missed).
    pub interior: f32,
    /// Most pixels allowed to flip (hit/miss or material), as a share of the image in percent;
    /// at least `min_flips` pixels are always allowed.
    pub flip_percent: f64,
    /// Flips allowed regardless of size.
    pub min_flips: usize,
    /// Max abs difference of a normal component on pixels where both hit the same material.
    pub normal: f32,
}

/// f32 on lavapipe against f32 on the CPU. The kernel is compiled `precise` (no fused
/// multiply-add), so +, −, ×, ÷ and sqrt round as on the CPU; only the driver's f32 sin, cos and
/// pow differ from Rust's libm (measured by `sdfmarch probe` on lavapipe 22.3.6: sin/cos within
/// 1.3 ULP, abs ≤ 7.0e-8; pow abs ≤ 7.1e-6). Measured at 97×61 (2026-12): worst interior
/// difference 1.7e-5 (seed: the twist's sin/cos), 9.4e-6 (twist alone), ≤ 6e-7 for scenes
/// without trig; 1.6e-5 over 48 random scenes; no flips, depth within 1 ulp. The bounds leave
/// ~10× head-room for the marcher amplifying a last-bit difference into one more or one fewer
/// step near an edge. Normals (a component, where both hit the same material): measured ≤ 2.1e-5
/// over the example scenes and every node alone, 3.3e-5 over the 48 random scenes; bound 1e-3,
/// 30× head-room (a normal divides a difference of field values by the offset 2e, so a
/// last-bit difference of the field is magnified in it).
pub const F32: Bounds = Bounds {
    interior: 2e-4,
    flip_percent: 0.05,
    min_flips: 2,
    normal: 1e-3,
};

/// f64 on the device against f64 on the CPU: the kernel's double sin/cos/pow are our own
/// (fdlibm) polynomials, within 1 ulp of Rust's (tests/gpu_f64_math.rs). Measured: every pixel
/// bit-identical for every example scene (normals included). The bound allows last-bit noise
/// only.
pub const F64: Bounds = Bounds {
    interior: 1e-6,
    flip_percent: 0.0,
    min_flips: 0,
    normal: 1e-6,
};

/// The specialised and all-features kernels of a scene run the same formulas: measured
/// bit-identical (f32, all example scenes). Nothing is allowed to differ.
pub const IDENTICAL: Bounds = Bounds {
    interior: 0.0,
    flip_percent: 0.0,
    min_flips: 0,
    normal: 0.0,
};

/// Checks `actual` against `reference` within `bounds`; on failure writes the images and panics
/// with where and by how much.
pub fn check(
    name: &str,
    reference: &Frame,
    actual: &Frame,
    bounds: &Bounds,
    exposure: f32,
) -> DiffStats {
    match within(name, reference, actual, bounds, exposure) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    }
}

/// [`check`] returning the failure as an error instead of panicking.
pub fn within(
    name: &str,
    reference: &Frame,
    actual: &Frame,
    bounds: &Bounds,
    exposure: f32,
) -> Result<DiffStats, String> {
    let d = diff(reference, actual, bounds.interior).map_err(|e| format!("{name}: {e}"))?;
    let allowed_flips = bounds
        .min_flips
        .max((d.pixels() as f64 * bounds.flip_percent / 100.0) as usize);
    let ok = d.interior_differ == 0
        && d.flips <= allowed_flips
        && d.flips_off_edge == 0
        && d.max_normal_diff <= bounds.normal
        && actual.non_finite_count() == 0;
    if ok {
        return Ok(d);
    }
    let files = super::write_failure_images(name, reference, actual, exposure);
    Err(format!(
        "{name}: device and CPU disagree beyond the bounds (interior {:.1e}, ≤ {allowed_flips} \
         flips, all at an edge, normals within {:.0e}):\n{}\nimages: {files}",
        bounds.interior,
        bounds.normal,
        d.summary()
    ))
}

/// The builtins of a kernel whose driver versions differ from the CPU's libm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Uses {
    /// sin/cos (twist, bend, displacement).
    pub trig: bool,
    /// pow (specular).
    pub pow: bool,
}

/// The builtins a scene's f32 kernel calls (its `#define rsin` and `#define rpow` lines).
pub fn uses(scene: &sdfmarch::scene::Scene) -> Uses {
    use sdfmarch::codegen::{Variant, generate};
    let k = generate(
        scene,
        &scene.analyse(),
        sdfmarch::Precision::F32,
        Variant::Specialised,
    );
    Uses {
        trig: k.source.contains("#define rsin "),
        pow: k.source.contains("#define rpow "),
    }
}

/// How much of a scene's difference from the CPU on the reference device (the system driver
/// the [`F32`] bounds were measured on) its builtins account for: the largest interior
/// difference and the flips between its render with its own builtins and with the kernel's
/// software ones ([`sdfmarch::render::SoftBuiltins::ALL`]), at the size the suite renders it.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Sensitivity {
    /// Largest interior difference.
    pub interior: f32,
    /// Pixels that flip.
    pub flips: usize,
}

/// [`F32`] for another driver, derived from its measured builtin precision: the bounds grow by
/// the part of the difference the builtins cause, scaled to this driver's builtins. `k` is the
/// largest ratio, driver over reference (at least 1), of the errors `sdfmarch probe` measured
/// for each builtin the kernel uses over the range the kernels call it on (sin/cos on [−π, π]
/// and pow on (0, 1] in absolute error; division, sqrt, inversesqrt and normalize, which every
/// kernel uses, in ULPs); `reference` is how much the builtins move the scene on the reference
/// device ([`Sensitivity`]). Interior bound: `F32.interior + k · reference.interior`; flips:
/// `F32`'s allowance plus `k · reference.flips`; normals: `F32.normal` grown as the interior
/// bound grew (× interior / `F32.interior`: a normal is a difference of field values over 2e, so
/// a builtin's error moves it in proportion, e.g. SwiftShader's sin/cos within 1.9e-4 turn the
/// seed's normals by up to 4.1e-3 and a random scene's by 3.3e-2). A linear model (the colour
/// error grows in proportion to the builtin's), measured, not chosen. Returns the bounds, `k` and the reason.
pub fn derived_f32(
    driver: &ProbeReport,
    reference_probe: &ProbeReport,
    uses: Uses,
    reference: Sensitivity,
) -> (Bounds, f64, String) {
    let ratio = |builtin: &str, ulps: bool| -> f64 {
        let pick = |p: &ProbeReport| {
            if ulps {
                p.max_ulps(builtin)
            } else {
                p.max_abs(builtin)
            }
        };
        match (pick(driver), pick(reference_probe)) {
            (Some(d), Some(r)) if r > 0.0 => (d / r).max(1.0),
            _ => 1.0,
        }
    };
    let mut factors: Vec<(&str, f64)> = Vec::new();
    if uses.trig {
        factors.push(("sin", ratio("sin", false)));
        factors.push(("cos", ratio("cos", false)));
    }
    if uses.pow {
        factors.push(("pow", ratio("pow", false)));
    }
    for b in ["x / y", "1 / y", "sqrt", "inversesqrt", "normalize"] {
        factors.push((b, ratio(b, true)));
    }
    let (worst, k) = factors
        .iter()
        .copied()
        .fold(("none", 1.0), |a, b| if b.1 > a.1 { b } else { a });
    let interior = F32.interior + (k * f64::from(reference.interior)) as f32;
    let bounds = Bounds {
        interior,
        flip_percent: F32.flip_percent,
        min_flips: F32.min_flips + (k * reference.flips as f64).ceil() as usize,
        normal: F32.normal * interior / F32.interior,
    };
    let why = format!(
        "interior ≤ {:.2e} = {:.0e} + {k:.0} × {:.2e}, flips ≤ max({}, {:.2} %), normals ≤ {:.1e} \
         ({worst} is {k:.0}× the reference's error; the builtins move this scene by {:.2e} there)",
        bounds.interior,
        F32.interior,
        reference.interior,
        bounds.min_flips,
        bounds.flip_percent,
        bounds.normal,
        reference.interior
    );
    (bounds, k, why)
}
