// warp_bend.glsl — CNode::Bend of src/cpu/sdf.rs: the (x, y) plane is rotated by rate * x; beyond
// the reach radius the distance is scaled by stretch(R) / stretch(r) (bend stretch 1 + a).
real3 bend_point(real3 p, real rate) {
    real angle = rate * p.x;
    real c = rcos(angle);
    real sn = rsin(angle);
    return real3(c * p.x - sn * p.y, sn * p.x + c * p.y, p.z);
}
real bend_far_scale(real3 p, real rate, real reach_radius, real reach_stretch) {
    real rad = sqrt(p.x * p.x + p.y * p.y);
    if (rad > reach_radius) {
        real a = abs(rate) * rad;
        real s = real(1.0) + a;
        return reach_stretch / s;
    }
    return real(1.0);
}
