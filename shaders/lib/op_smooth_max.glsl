// op_smooth_max.glsl — sdf::smooth_max (polynomial smooth intersection/subtraction with blend
// radius k), split in two so the generated code can pick the material from h.
real smooth_max_h(real a, real b, real k) {
    PRECISE real h = clamp_r(real(0.5) - real(0.5) * (b - a) / k, real(0.0), real(1.0));
    return h;
}
real smooth_max_d(real a, real b, real k, real h) {
    PRECISE real d = b * (real(1.0) - h) + a * h + k * h * (real(1.0) - h);
    return d;
}
