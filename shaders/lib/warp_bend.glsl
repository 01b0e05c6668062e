// warp_bend.glsl — Op::Bend of src/cpu/sdf.rs: the (x, y) plane is rotated by rate * x (the
// angle range-reduced, trig_reduce.glsl); beyond the reach radius the distance is
// max(d * stretch(R) / stretch(r), distance to the warp's box) (sdf::far_field, bend stretch
// 1 + a; warp_box_distance in warp_far.glsl).
real3 bend_point(real3 p, real rate) {
    PRECISE real angle = rate * p.x;
    real sn;
    real c;
    sincos_reduced(angle, sn, c);
    PRECISE real3 q = real3(c * p.x - sn * p.y, sn * p.x + c * p.y, p.z);
    return q;
}
real bend_far_field(real d, real3 p, real rate, real reach_radius, real reach_stretch, real3 lo,
                    real3 hi) {
    PRECISE real rad = sqrt(p.x * p.x + p.y * p.y);
    if (far_fields_on && rad > reach_radius) {
        PRECISE real a = abs(rate) * rad;
        PRECISE real s = real(1.0) + a;
        PRECISE real f = reach_stretch / s;
        PRECISE real r = max(d * f, warp_box_distance(p, lo, hi));
        return r;
    }
    return d;
}
