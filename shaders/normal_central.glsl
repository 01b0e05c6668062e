// normal_central.glsl — Shader::normal with NormalMethod::Central: six distances; a degenerate
// (tiny, infinite or NaN) gradient falls back to `fallback` (the reversed ray direction).
real3 calc_normal(real3 p, real e, real3 fallback) {
    real3 ex = real3(e, real(0.0), real(0.0));
    real3 ey = real3(real(0.0), e, real(0.0));
    real3 ez = real3(real(0.0), real(0.0), e);
    PRECISE real3 g = real3(
        map(p + ex).d - map(p - ex).d,
        map(p + ey).d - map(p - ey).d,
        map(p + ez).d - map(p - ez).d);
    PRECISE real len2 = dot3(g, g);
    if (len2 > MIN_POSITIVE && !isinf(len2)) {
        PRECISE real3 n = g * (real(1.0) / sqrt(len2));
        return n;
    }
    return fallback;
}
