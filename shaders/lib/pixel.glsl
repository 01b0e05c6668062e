// pixel.glsl — the entry point: Shader::pixel for the pixel tile_origin + gl_GlobalInvocationID.xy,
// written to record local.y * tile_size.x + local.x (the buffer holds one tile), with the shaded
// hit's normal (zeros on a miss). Needs march_primary(), calc_normal(), select_material(), shade()
// and background(); a scene-aware kernel with exact children defines EXACT_NORMALS and
// exact_normal() (codegen/primary.rs, analytic_*.glsl), shading an exact hit (exact_hit) with its
// surface's normal, and ALL_HITS_EXACT where nothing is marched (no calc_normal then). With
// SDF_DIAGNOSTICS the alpha
// channel carries the pixel's diagnostics instead (2 * overshoots + normal fallback). A pixel whose
// loops the driver cut short (driver_limits.glsl) is written as OUTCOME_LOOP_LIMIT, magenta, not
// as the picture it could not finish. With SDF_COLOUR_RECORD only the colour, steps and outcome
// are written (abi.glsl's write_record).
#include "driver_limits.glsl"

#if defined(SDF_COLOUR_RECORD) && defined(SDF_DIAGNOSTICS)
#error "the diagnostics are written to the full record's alpha: SDF_COLOUR_RECORD has none"
#endif

void main() {
    if (outside_workgroup()) {
        return;
    }
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) {
        return;
    }
    uvec2 pixel = pc.tile_origin + local;
    real3 rd = ray_dir(pixel, pc.image_size);
    MarchResult m = march_primary(CAM_EYE, rd);
    PixelRecord rec;
    if (m.outcome == OUTCOME_HIT) {
        uint mat = select_material(m.mat);
        PRECISE real3 p = CAM_EYE + rd * m.t;
#if defined(ALL_HITS_EXACT)
        real3 n = exact_normal(p, -rd);
#elif defined(EXACT_NORMALS)
        real3 n;
        if (exact_hit) {
            n = exact_normal(p, -rd);
        } else {
            n = calc_normal(p, max(NORMAL_EPS, hit_epsilon(m.t)), -rd);
        }
#else
        real3 n = calc_normal(p, max(NORMAL_EPS, hit_epsilon(m.t)), -rd);
#endif
        rec.rgba = vec4(vec3(shade(p, n, rd, mat, m.t)), 1.0);
        rec.material = mat;
        rec.normal = vec3(n);
    } else {
        rec.rgba = vec4(vec3(background(rd)), 0.0);
        rec.material = NO_MATERIAL;
        rec.normal = vec3(0.0);
    }
    rec.pad = 0.0;
#ifdef SDF_DIAGNOSTICS
    rec.rgba.a = float(2u * diag_overshoots + diag_normal_fallback);
#endif
    rec.t = float(m.t);
    rec.steps = m.steps;
    rec.outcome = m.outcome;
    if (loops_were_cut()) {
        rec.rgba = vec4(1.0, 0.0, 1.0, 0.0);
        rec.material = NO_MATERIAL;
        rec.normal = vec3(0.0);
        rec.outcome = OUTCOME_LOOP_LIMIT;
    }
    write_record(local.y * pc.tile_size.x + local.x, rec);
}
