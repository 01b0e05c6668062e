// abi.glsl — the kernel <-> host interface of src/abi.rs: workgroup size from specialization
// constants 0 and 1, one output record per pixel of the tile, the push constants of a tile.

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
