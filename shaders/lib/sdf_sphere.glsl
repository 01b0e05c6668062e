// sdf_sphere.glsl — Prim::Sphere of src/cpu/sdf.rs.
real sd_sphere(real3 p, real r) {
    PRECISE real d = len3(p) - r;
    return d;
}
