// warp_far.glsl — the box distance of sdf::far_field (src/cpu/sdf.rs): |p - box|, the square
// root of sdf::box_d2 in its order of operations (0 inside); and whether the warps apply their
// far fields at all: ambient occlusion reads the scene model's field without them
// (Shader::model_map, ao.glsl).
bool far_fields_on = true;
#define HAS_FAR_FIELDS
real warp_box_distance(real3 p, real3 lo, real3 hi) {
    PRECISE real3 q = max(max(lo - p, p - hi), real3(0.0));
    PRECISE real d = sqrt(dot3(q, q));
    return d;
}
