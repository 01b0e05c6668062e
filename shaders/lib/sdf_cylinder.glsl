// sdf_cylinder.glsl — Prim::Cylinder of src/cpu/sdf.rs (capped, along y).
real sd_cylinder(real3 p, real r, real h) {
    PRECISE real dx = sqrt(p.x * p.x + p.z * p.z) - r;
    PRECISE real dy = abs(p.y) - h;
    PRECISE real inside = min(max(dx, dy), real(0.0));
    PRECISE real ox = max(dx, real(0.0));
    PRECISE real oy = max(dy, real(0.0));
    PRECISE real d = inside + sqrt(ox * ox + oy * oy);
    return d;
}
