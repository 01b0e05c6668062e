// warp_bend.glsl — CNode::Bend of src/cpu/sdf.rs: the (x, y) plane is rotated by rate * x (the
// angle range-reduced, trig_reduce.glsl); beyond
// the reach radius the distance is scaled by stretch(R) / stretch(r) (bend stretch 1 + a).
real3 bend_point(real3 p, real rate) {
    PRECISE real angle = rate * p.x;
    real sn;
    real c;
    sincos_reduced(angle, sn, c);
    PRECISE real3 q = real3(c * p.x - sn * p.y, sn * p.x + c * p.y, p.z);
    return q;
}
real bend_far_scale(real3 p, real rate, real reach_radius, real reach_stretch) {
    PRECISE real rad = sqrt(p.x * p.x + p.y * p.y);
    if (rad > reach_radius) {
        PRECISE real a = abs(rate) * rad;
        PRECISE real s = real(1.0) + a;
        PRECISE real f = reach_stretch / s;
        return f;
    }
    return real(1.0);
}
