// sdf_cylinder.glsl — CNode::Cylinder of src/cpu/sdf.rs (capped, along y).
real sd_cylinder(real3 p, real r, real h) {
    real dx = sqrt(p.x * p.x + p.z * p.z) - r;
    real dy = abs(p.y) - h;
    real inside = min(max(dx, dy), real(0.0));
    real ox = max(dx, real(0.0));
    real oy = max(dy, real(0.0));
    return inside + sqrt(ox * ox + oy * oy);
}
