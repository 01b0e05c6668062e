// shadow.glsl — Shader::soft_shadow: march from p along l, the penumbra estimate
// hardness * d / t on the distance itself (not divided by the Lipschitz bound), until it falls
// under SHADOW_MIN_RES or t passes max_t, or (SHADOW_EXIT) shadow_clear shows that no later sample
// can lower it (src/plan/shadow.rs); each step d / L, at least the epsilon.
real soft_shadow(real3 p, real3 l, real start, real max_t) {
    PRECISE real res = real(1.0);
    PRECISE real t = start;
    for (uint i = 0u; i < SHADOW_STEPS; i++) {
        PRECISE real3 q = p + l * t;
        PRECISE real d = map(q).d;
        res = min(res, SHADOW_HARDNESS * d / t);
        if (res < SHADOW_MIN_RES || t > max_t) {
            break;
        }
#ifdef SHADOW_EXIT
        if (shadow_clear(q, l, t, res)) {
            break;
        }
#endif
        t = t + max(d * INV_LIPSCHITZ, hit_epsilon(t));
    }
    return clamp_r(res, real(0.0), real(1.0));
}
