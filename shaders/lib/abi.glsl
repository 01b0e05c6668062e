// abi.glsl — the kernel <-> host interface of src/abi.rs: workgroup size from specialization
// constants 0 and 1, one output record per pixel of the tile, the push constants of a tile.

layout(local_size_x_id = 0, local_size_y_id = 1) in;

// std430, 48 bytes: the vec3 starts at offset 32 (its 16-byte alignment), pad fills 44..48.
struct PixelRecord {
    vec4 rgba;
    float t;
    uint steps;
    uint material;
    uint outcome;
    vec3 normal;  // world-space unit normal of the shaded hit; zeros on a miss
    float pad;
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
