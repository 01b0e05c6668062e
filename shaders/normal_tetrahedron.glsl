// normal_tetrahedron.glsl — Shader::normal with NormalMethod::Tetrahedron: four distances at the
// corners of a tetrahedron; a degenerate gradient falls back to `fallback`.
real3 calc_normal(real3 p, real e, real3 fallback) {
    real one = real(1.0);
    real3 k0 = real3(one, -one, -one);
    real3 k1 = real3(-one, -one, one);
    real3 k2 = real3(-one, one, -one);
    real3 k3 = real3(one, one, one);
    real3 g = k0 * map(p + k0 * e).d
        + k1 * map(p + k1 * e).d
        + k2 * map(p + k2 * e).d
        + k3 * map(p + k3 * e).d;
    real len2 = dot3(g, g);
    if (len2 > MIN_POSITIVE && !isinf(len2)) {
        return g * (real(1.0) / sqrt(len2));
    }
    return fallback;
}
