// march.glsl — Shader::march_span of src/cpu/shade.rs with relaxation 1: plain sphere tracing
// from t0, each step the distance MARCH_MAP(q).d times MARCH_SCALE (map and INV_LIPSCHITZ unless
// the kernel defines them: the naive march; the plan's map_march and 1 for the scene-aware
// one), a hit when d < max(floor, rel * t), a miss past `limit`, a defined stop on a NaN
// distance. Needs the settings constants.
// With SDF_DIAGNOSTICS (Kernel::with_diagnostics) it counts overshoots as Shader::march_diagnostic
// does: samples after a step whose scaled distance is below -epsilon(t).
#ifndef MARCH_MAP
#define MARCH_MAP map
#define MARCH_SCALE INV_LIPSCHITZ
#endif

struct MarchResult {
    real t;
    uint steps;
    uint outcome;
    uint mat;
};

MarchResult march_from(real3 ro, real3 rd, real t0, real limit) {
    PRECISE real t = t0;
    for (uint i = 0u; i < MAX_STEPS; i++) {
        PRECISE real3 q = ro + rd * t;
        Sample s = MARCH_MAP(q);
        PRECISE real d = s.d * MARCH_SCALE;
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

// Shader::march_within: the march from the eye.
MarchResult march(real3 ro, real3 rd, real limit) {
    return march_from(ro, rd, real(0.0), limit);
}
