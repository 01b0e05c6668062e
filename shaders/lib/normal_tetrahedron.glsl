// normal_tetrahedron.glsl — Shader::normal with NormalMethod::Tetrahedron: four distances at the
// corners of a tetrahedron; a degenerate gradient (tiny, infinite, NaN, or not above the rounding
// noise NORMAL_NOISE_ABS + NORMAL_NOISE_REL * the largest sampled |distance|) falls back to
// `fallback`. With EXACT_NORMALS the four distances are taken in a loop, one per pass, for the
// reason normal_central.glsl gives.
real3 calc_normal(real3 p, real e, real3 fallback) {
    real one = real(1.0);
    real3 k0 = real3(one, -one, -one);
    real3 k1 = real3(-one, -one, one);
    real3 k2 = real3(-one, one, -one);
    real3 k3 = real3(one, one, one);
#ifdef EXACT_NORMALS
    real d0 = real(0.0);
    real d1 = real(0.0);
    real d2 = real(0.0);
    real d3 = real(0.0);
    for (uint i = 0u; i < 4u + pc.pad; i++) {
        real3 k = i == 0u ? k0 : (i == 1u ? k1 : (i == 2u ? k2 : k3));
        PRECISE real3 q = p + k * e;
        real d = map(q).d;
        if (i == 0u) { d0 = d; }
        if (i == 1u) { d1 = d; }
        if (i == 2u) { d2 = d; }
        if (i == 3u) { d3 = d; }
    }
#else
    PRECISE real3 q0 = p + k0 * e;
    PRECISE real3 q1 = p + k1 * e;
    PRECISE real3 q2 = p + k2 * e;
    PRECISE real3 q3 = p + k3 * e;
    real d0 = map(q0).d;
    real d1 = map(q1).d;
    real d2 = map(q2).d;
    real d3 = map(q3).d;
#endif
    real m = max(max(max(abs(d0), abs(d1)), abs(d2)), abs(d3));
    PRECISE real3 g = k0 * d0 + k1 * d1 + k2 * d2 + k3 * d3;
    PRECISE real len2 = dot3(g, g);
    PRECISE real noise = NORMAL_NOISE_ABS + NORMAL_NOISE_REL * m;
    PRECISE real noise2 = noise * noise;
    return unit_or_fallback(g, len2, len2 > MIN_POSITIVE && len2 > noise2 && !isinf(len2), fallback);
}
