//! The range reduction of warp and noise angles to [−π, π] before sine and cosine: its constants,
//! shared by the CPU reference (`cpu::trig`) and the kernel (`shaders/lib/trig_reduce.glsl`).
//!
//! GPU sin/cos are only specified on [−π, π] (Vulkan's precision table: absolute error 2⁻¹¹
//! there, nothing said outside), but a twist angle `rate · y` on a tall column, a bend angle on a
//! long plank or a noise phase `frequency · x` far from the origin leaves that range quickly. So
//! every backend reduces the angle itself, with the same operations in the same order (the GLSL
//! is `shaders/lib/trig_reduce.glsl`), and the driver's sin/cos only ever see [−π, π]:
//!
//! `k = floor(x / 2π + 1/2)`, `r = (x − k · HI) − k · LO`, with `HI + LO = 2π` and `HI` = 6.28125
//! (8 significant bits, so `k · HI` is exact for |k| < 2¹⁶ in f32 and far beyond in f64, and
//! `x − k · HI` is exact near the multiple). The reduced angle is then within a few ulp of the
//! exact `x mod 2π` — an error no larger than the rounding of `x` itself.

/// The high part of 2π (exactly representable in 8 bits).
pub const TWO_PI_HI: f64 = 6.28125;
/// The low part of 2π: `2π − TWO_PI_HI` (rounded to the marcher's precision on use).
pub const TWO_PI_LO: f64 = std::f64::consts::TAU - TWO_PI_HI;
/// 1 / 2π (rounded to the marcher's precision on use).
pub const INV_TWO_PI: f64 = 1.0 / std::f64::consts::TAU;
