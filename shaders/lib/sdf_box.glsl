// sdf_box.glsl — Prim::Cuboid of src/cpu/sdf.rs (b = half - rounding, r = rounding).
real sd_box(real3 p, real3 b, real r) {
    PRECISE real3 q = abs(p) - b;
    PRECISE real outside = len3(max(q, real3(0.0)));
    PRECISE real inside = min(max(q.x, max(q.y, q.z)), real(0.0));
    PRECISE real d = outside + inside - r;
    return d;
}
