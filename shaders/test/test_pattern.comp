// Test kernel of the Vulkan backend (tests/gpu_backend.rs): follows the ABI of src/abi.rs
// exactly (it includes shaders/lib/abi.glsl) and writes a deterministic pattern per global pixel (x, y):
//   rgba = (x, y, (x*y) mod 7, 1), t = x + 1000 y, steps = x ^ y, material = y,
//   outcome = (x + y) mod 3, normal = (x / 2, -y, 0.25), pad = 0; with SDF_COLOUR_RECORD
//   (codegen::source_with_record_layout) the ColourRecord of that: rgb, steps and outcome.
#version 430

#extension GL_GOOGLE_include_directive : enable

#include "abi.glsl"

void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) {
        return;
    }
    uvec2 p = pc.tile_origin + local;
    PixelRecord rec;
    rec.rgba = vec4(float(p.x), float(p.y), float((p.x * p.y) % 7u), 1.0);
    rec.t = float(p.x + p.y * 1000u);
    rec.steps = p.x ^ p.y;
    rec.material = p.y;
    rec.outcome = (p.x + p.y) % 3u;
    rec.normal = vec3(0.5 * float(p.x), -float(p.y), 0.25);
    rec.pad = 0.0;
    write_record(local.y * pc.tile_size.x + local.x, rec);
}
