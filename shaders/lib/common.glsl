// common.glsl — helpers every kernel uses. Written once for both precisions: the generated
// kernel defines `real`/`real3` (the f32 or f64 scalar and 3-vector types), `PRECISE` (the
// `precise` qualifier, which keeps the compiler from fusing a * b + c into an fma or otherwise
// changing the Rust order of operations) and the settings constants (EPS_FLOOR, EPS_REL) before
// including this file. Mirrors src/cpu/vec3.rs and real.rs.

#ifdef SDF_DIAGNOSTICS
// Diagnostics of the stability report (Kernel::with_diagnostics, cpu::PixelDiagnostics): the
// overshooting steps of the primary ray and whether its normal fell back. pixel.glsl writes
// them to the alpha channel as 2 * overshoots + fallback.
uint diag_overshoots = 0u;
uint diag_normal_fallback = 0u;
#endif

// A distance sample: signed distance and the material id of the nearest surface (Sample).
struct Sample {
    real d;
    uint mat;
};

// V3::dot: summed x, y, z in that order (not the built-in dot, whose order is unspecified).
real dot3(real3 a, real3 b) {
    PRECISE real r = a.x * b.x + a.y * b.y + a.z * b.z;
    return r;
}

// V3::length.
real len3(real3 v) {
    PRECISE real r = sqrt(dot3(v, v));
    return r;
}

// V3::normalize: v * (1 / length(v)).
real3 normalize3(real3 v) {
    PRECISE real3 r = v * (real(1.0) / len3(v));
    return r;
}

// real::clamp: min(max(x, lo), hi).
real clamp_r(real x, real lo, real hi) {
    return min(max(x, lo), hi);
}

// Shader::epsilon: the hit epsilon at distance t, max(floor, rel * t).
real hit_epsilon(real t) {
    PRECISE real r = max(EPS_FLOOR, EPS_REL * t);
    return r;
}

// The unit normal g / |g| (len2 = |g|^2) where `ok` (the caller's test that g is no degenerate
// gradient), else `fallback` (the reversed ray direction), counted as a normal fallback with
// SDF_DIAGNOSTICS: the end of normal_*.glsl and of sphere_normal (analytic_sphere.glsl).
real3 unit_or_fallback(real3 g, real len2, bool ok, real3 fallback) {
    if (ok) {
        PRECISE real3 n = g * (real(1.0) / sqrt(len2));
        return n;
    }
#ifdef SDF_DIAGNOSTICS
    diag_normal_fallback = 1u;
#endif
    return fallback;
}
