// normal_tetrahedron.glsl — Shader::normal with NormalMethod::Tetrahedron: four distances at the
// corners of a tetrahedron; a degenerate gradient (tiny, infinite, NaN, or not above the rounding
// noise NORMAL_NOISE_ABS + NORMAL_NOISE_REL * the largest sampled |distance|) falls back to
// `fallback`.
real3 calc_normal(real3 p, real e, real3 fallback) {
    real one = real(1.0);
    real3 k0 = real3(one, -one, -one);
    real3 k1 = real3(-one, -one, one);
    real3 k2 = real3(-one, one, -one);
    real3 k3 = real3(one, one, one);
    PRECISE real3 q0 = p + k0 * e;
    PRECISE real3 q1 = p + k1 * e;
    PRECISE real3 q2 = p + k2 * e;
    PRECISE real3 q3 = p + k3 * e;
    real d0 = map(q0).d;
    real d1 = map(q1).d;
    real d2 = map(q2).d;
    real d3 = map(q3).d;
    real m = max(max(max(abs(d0), abs(d1)), abs(d2)), abs(d3));
    PRECISE real3 g = k0 * d0 + k1 * d1 + k2 * d2 + k3 * d3;
    PRECISE real len2 = dot3(g, g);
    PRECISE real noise = NORMAL_NOISE_ABS + NORMAL_NOISE_REL * m;
    PRECISE real noise2 = noise * noise;
    return unit_or_fallback(g, len2, len2 > MIN_POSITIVE && len2 > noise2 && !isinf(len2), fallback);
}
