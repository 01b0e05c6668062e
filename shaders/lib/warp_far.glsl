// warp_far.glsl — the box distance of sdf::far_field (src/cpu/sdf.rs): |p - box|, the square
// root of sdf::box_d2 in its order of operations (0 inside).
real warp_box_distance(real3 p, real3 lo, real3 hi) {
    PRECISE real3 q = max(max(lo - p, p - hi), real3(0.0));
    PRECISE real d = sqrt(dot3(q, q));
    return d;
}
