// sdf_torus.glsl — Prim::Torus of src/cpu/sdf.rs (about the y axis).
real sd_torus(real3 p, real major, real minor) {
    PRECISE real qx = sqrt(p.x * p.x + p.z * p.z) - major;
    PRECISE real d = sqrt(qx * qx + p.y * p.y) - minor;
    return d;
}
