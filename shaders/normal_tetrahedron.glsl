// normal_tetrahedron.glsl — Shader::normal with NormalMethod::Tetrahedron: four distances at the
// corners of a tetrahedron; a degenerate gradient falls back to `fallback`.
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
    PRECISE real3 g = k0 * map(q0).d
        + k1 * map(q1).d
        + k2 * map(q2).d
        + k3 * map(q3).d;
    PRECISE real len2 = dot3(g, g);
    if (len2 > MIN_POSITIVE && !isinf(len2)) {
        PRECISE real3 n = g * (real(1.0) / sqrt(len2));
        return n;
    }
    return fallback;
}
