// loop_limit_probe.comp — measures whether the driver ends loops early (Context::loop_limit in
// src/gpu/loop_limit.rs). Invocation (0, 0) runs one loop of pc.flags iterations, a count known
// only at run time so no compiler can unroll or fold it, and writes how many ran to its record's
// `steps`; every other invocation leaves at once. On llvmpipe the loop stops after 65535
// (LP_MAX_TGSI_LOOP_ITERATIONS, the loop limiter of gallivm); a driver without a limiter runs
// all of them.
#version 430
#extension GL_GOOGLE_include_directive : enable

#include "abi.glsl"

void main() {
    if (gl_GlobalInvocationID.x + gl_GlobalInvocationID.y != 0u) {
        return;
    }
    uint ran = 0u;
    for (uint i = 0u; i < pc.flags; i++) {
        ran += 1u;
    }
    PixelRecord rec;
    rec.rgba = vec4(0.0);
    rec.t = 0.0;
    rec.steps = ran;
    rec.material = 0u;
    rec.outcome = 0u;
    rec.normal = vec3(0.0);
    rec.pad = 0.0;
    px[0] = rec;
}
