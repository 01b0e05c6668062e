// shadow.glsl — Shader::soft_shadow: march from p along l, the penumbra estimate
// hardness * h / t, until it falls under SHADOW_MIN_RES or t passes max_t.
real soft_shadow(real3 p, real3 l, real start, real max_t) {
    PRECISE real res = real(1.0);
    PRECISE real t = start;
    for (uint i = 0u; i < SHADOW_STEPS; i++) {
        PRECISE real3 q = p + l * t;
        PRECISE real h = map(q).d * INV_LIPSCHITZ;
        res = min(res, SHADOW_HARDNESS * h / t);
        if (res < SHADOW_MIN_RES || t > max_t) {
            break;
        }
        t = t + max(h, hit_epsilon(t));
    }
    return clamp_r(res, real(0.0), real(1.0));
}
