// op_displace.glsl — sdf::noise: sin(f x) sin(f y) sin(f z), added to the distance by
// CNode::Displace.
real noise3(real3 p, real f) {
    return rsin(p.x * f) * rsin(p.y * f) * rsin(p.z * f);
}
