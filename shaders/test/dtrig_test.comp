#version 430
// dtrig_test.comp — a standalone entry point (no sdfmarch ABI) to check shaders/dtrig.glsl against
// Rust's f64 sin/cos: binding 0 holds the double inputs, binding 1 receives sin and cos of each
// input interleaved (out[2 i] = sin(in[i]), out[2 i + 1] = cos(in[i])).
#extension GL_GOOGLE_include_directive : enable

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Inputs {
    double xs[];
};
layout(std430, set = 0, binding = 1) writeonly buffer Outputs {
    double ys[];
};

#include "dtrig.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(xs.length())) {
        return;
    }
    double s;
    double c;
    dsincos(xs[i], s, c);
    ys[2u * i] = s;
    ys[2u * i + 1u] = c;
}
