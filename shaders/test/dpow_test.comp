#version 430
// dpow_test.comp — a standalone entry point (no sdfmarch ABI) to check shaders/dpow.glsl against
// Rust's f64 powf: binding 0 holds (x, y) pairs interleaved, binding 1 receives dpow(x, y) per pair.
#extension GL_GOOGLE_include_directive : enable

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Inputs {
    double xy[];
};
layout(std430, set = 0, binding = 1) writeonly buffer Outputs {
    double ys[];
};

#include "dpow.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (2u * i + 1u >= uint(xy.length())) {
        return;
    }
    ys[i] = dpow(xy[2u * i], xy[2u * i + 1u]);
}
