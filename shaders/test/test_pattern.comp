// Test kernel of the Vulkan backend (tests/gpu_backend.rs): follows the ABI of src/abi.rs
// exactly and writes a deterministic pattern per global pixel (x, y):
//   rgba = (x, y, (x*y) mod 7, 1), t = x + 1000 y, steps = x ^ y, material = y,
//   outcome = (x + y) mod 3.
#version 450

layout(local_size_x_id = 0, local_size_y_id = 1) in;

struct PixelRecord {
    vec4 rgba;
    float t;
    uint steps;
    uint material;
    uint outcome;
};

layout(std430, set = 0, binding = 0) writeonly buffer Out {
    PixelRecord px[];
};

layout(push_constant) uniform Push {
    uvec2 tile_origin;
    uvec2 tile_size;
    uvec2 image_size;
    uint flags;
    uint pad;
} pc;

void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) {
        return;
    }
    uvec2 p = pc.tile_origin + local;
    uint i = local.y * pc.tile_size.x + local.x;
    px[i].rgba = vec4(float(p.x), float(p.y), float((p.x * p.y) % 7u), 1.0);
    px[i].t = float(p.x + p.y * 1000u);
    px[i].steps = p.x ^ p.y;
    px[i].material = p.y;
    px[i].outcome = (p.x + p.y) % 3u;
}
