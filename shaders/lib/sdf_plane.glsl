// sdf_plane.glsl — Prim::Plane of src/cpu/sdf.rs (n is the normalised normal).
real sd_plane(real3 p, real3 n, real offset) {
    PRECISE real d = dot3(p, n) + offset;
    return d;
}
