// sdf_sphere.glsl — CNode::Sphere of src/cpu/sdf.rs.
real sd_sphere(real3 p, real r) {
    return len3(p) - r;
}
