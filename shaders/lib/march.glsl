// march.glsl — Shader::march of src/cpu/shade.rs with relaxation 1: plain sphere tracing, each
// step the distance divided by the scene's Lipschitz bound, a hit when d < max(floor, rel * t),
// a miss past FAR, a defined stop on a NaN distance. Needs map() and the settings constants.
// With SDF_DIAGNOSTICS (Kernel::with_diagnostics) it counts overshoots as Shader::march_diagnostic
// does: samples after a step whose scaled distance is below -epsilon(t).
struct MarchResult {
    real t;
    uint steps;
    uint outcome;
    uint mat;
};

MarchResult march(real3 ro, real3 rd, real limit) {
    PRECISE real t = real(0.0);
    for (uint i = 0u; i < MAX_STEPS; i++) {
        PRECISE real3 q = ro + rd * t;
        Sample s = map(q);
        PRECISE real d = s.d * INV_LIPSCHITZ;
        PRECISE real eps = hit_epsilon(t);
#ifdef SDF_DIAGNOSTICS
        if (i > 0u && d < -eps) {
            diag_overshoots += 1u;
        }
#endif
        if (d < eps) {
            return MarchResult(t, i + 1u, OUTCOME_HIT, s.mat);
        }
        t = t + d;
        if (t > limit) {
            return MarchResult(t, i + 1u, OUTCOME_FAR, s.mat);
        }
        if (isnan(t)) {
            // A NaN distance: stop with a defined result.
            return MarchResult(real(0.0), i + 1u, OUTCOME_MAX_STEPS, s.mat);
        }
    }
    return MarchResult(t, MAX_STEPS, OUTCOME_MAX_STEPS, 0u);
}
