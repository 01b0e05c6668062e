// builtin_probe.comp — `sdfmarch probe` (src/report/probe): evaluates the built-ins the kernels use
// on inputs the host chose (binding 1, one vec4 per invocation, exact bits) and writes the results
// (the record's rgba) for the host to compare with f64. pc.flags selects what is measured:
//   0 sin(x), cos(x), and the kernel's own fsincos_soft(x)   (fsoft.glsl)
//   1 pow(x, y), fpow_soft(x, y)
//   2 exp(x), exp2(x)
//   3 log(x), log2(x)
//   4 sqrt(x), inversesqrt(x)
//   5 x / y, 1 / y
//   6 normalize(x, y, z)
//   7 x * y + z three ways: `precise` (must round twice), plain (may be fused), fma()
//   8 denormals: x * y and x * 1 for a subnormal x (flushed to zero or kept)
// Every expression is `precise`, except the plain one of 7, so no compiler folds or fuses them.
#version 430
#extension GL_GOOGLE_include_directive : enable

#include "abi.glsl"
#include "fsoft.glsl"

layout(std430, set = 0, binding = 1) readonly buffer Inputs {
    vec4 inp[];
};

vec4 probe(uint op, vec4 v) {
    float x = v.x;
    float y = v.y;
    float z = v.z;
    if (op == 0u) {
        float ss;
        float cs;
        fsincos_soft(x, ss, cs);
        precise float s = sin(x);
        precise float c = cos(x);
        return vec4(s, c, ss, cs);
    }
    if (op == 1u) {
        precise float p = pow(x, y);
        return vec4(p, fpow_soft(x, y), 0.0, 0.0);
    }
    if (op == 2u) {
        precise float e = exp(x);
        precise float e2 = exp2(x);
        return vec4(e, e2, 0.0, 0.0);
    }
    if (op == 3u) {
        precise float l = log(x);
        precise float l2 = log2(x);
        return vec4(l, l2, 0.0, 0.0);
    }
    if (op == 4u) {
        precise float s = sqrt(x);
        precise float r = inversesqrt(x);
        return vec4(s, r, 0.0, 0.0);
    }
    if (op == 5u) {
        precise float q = x / y;
        precise float r = 1.0 / y;
        return vec4(q, r, 0.0, 0.0);
    }
    if (op == 6u) {
        precise vec3 n = normalize(vec3(x, y, z));
        return vec4(n, 0.0);
    }
    if (op == 7u) {
        precise float separate = x * y + z;
        float plain = x * y + z;
        precise float fused = fma(x, y, z);
        return vec4(separate, plain, fused, 0.0);
    }
    precise float product = x * y;
    precise float kept = x * 1.0;
    return vec4(product, kept, 0.0, 0.0);
}

void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) {
        return;
    }
    uvec2 p = pc.tile_origin + local;
    uint i = p.y * pc.image_size.x + p.x;
    PixelRecord r;
    r.rgba = probe(pc.flags, inp[i]);
    r.t = 0.0;
    r.steps = 0u;
    r.material = 0u;
    r.outcome = 0u;
    r.normal = vec3(0.0);
    r.pad = 0.0;
    px[local.y * pc.tile_size.x + local.x] = r;
}
