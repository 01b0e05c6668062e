// sdf_capsule.glsl — Prim::Capsule of src/cpu/sdf.rs (segment from (0,-h,0) to (0,h,0)).
real sd_capsule(real3 p, real r, real h) {
    PRECISE real y = p.y - clamp_r(p.y, -h, h);
    PRECISE real d = len3(real3(p.x, y, p.z)) - r;
    return d;
}
