// march_relaxed.glsl — Shader::march of src/cpu/shade.rs with relaxation ω = RELAXATION > 1:
// Keinert et al. 2014 over-relaxed sphere tracing. When the unbounding spheres of two steps do not
// overlap (|d| + |d_prev| < step) the last step is taken back and ω falls back to 1; a relaxed
// step that would pass the ray's limit (its exit from the scene's bounds or the far plane) is
// replaced by the plain step d, since no sample beyond the limit could take it back. With
// SDF_DIAGNOSTICS it counts overshoots as Shader::march_diagnostic does.
struct MarchResult {
    real t;
    uint steps;
    uint outcome;
    uint mat;
};

MarchResult march(real3 ro, real3 rd, real limit) {
    PRECISE real t = real(0.0);
    real omega = RELAXATION;
    PRECISE real prev_radius = real(0.0);
    PRECISE real step = real(0.0);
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
        PRECISE real radius = abs(d);
        bool fail = omega > real(1.0) && radius + prev_radius < step;
        if (fail) {
            step = step - omega * step;
            omega = real(1.0);
        } else {
            if (d < eps) {
                return MarchResult(t, i + 1u, OUTCOME_HIT, s.mat);
            }
            step = d * omega;
            // A relaxed step past the limit may jump over a surface that no later sample sees:
            // take the plain step instead (Shader::march_within).
            if (omega > real(1.0) && t + step > limit) {
                step = d;
            }
        }
        prev_radius = radius;
        t = t + step;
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
