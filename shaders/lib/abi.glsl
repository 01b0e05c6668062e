// abi.glsl — the kernel <-> host interface of src/abi.rs: workgroup size from specialization
// constants 0 and 1, one output record per pixel of the tile, the push constants of a tile. With
// SDF_COLOUR_RECORD the record is a ColourRecord (colour, steps and outcome: 16 bytes) instead of
// the whole PixelRecord (48); the host reads which from the output array's stride.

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

#ifdef SDF_COLOUR_RECORD
// std430, 16 bytes: ends = steps << 2 | outcome.
struct ColourRecord {
    vec3 rgb;
    uint ends;
};

layout(std430, set = 0, binding = 0) writeonly buffer Out {
    ColourRecord px[];
};
#else
layout(std430, set = 0, binding = 0) writeonly buffer Out {
    PixelRecord px[];
};
#endif

// Writes record i of the tile: the whole PixelRecord, or with SDF_COLOUR_RECORD its colour,
// steps and outcome (the compiler then drops what computed the rest for the record alone).
void write_record(uint i, PixelRecord rec) {
#ifdef SDF_COLOUR_RECORD
    px[i] = ColourRecord(rec.rgba.rgb, rec.steps << 2u | rec.outcome);
#else
    px[i] = rec;
#endif
}

layout(push_constant) uniform Push {
    uvec2 tile_origin;
    uvec2 tile_size;
    uvec2 image_size;
    uint flags;
    uint pad;
} pc;
