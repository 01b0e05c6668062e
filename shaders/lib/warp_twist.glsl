// warp_twist.glsl — Op::Twist of src/cpu/sdf.rs: the plane (ia, ib) across `axis` is rotated
// by rate * p[axis] (the angle range-reduced, trig_reduce.glsl); beyond the reach radius the
// distance is max(d * stretch(R) / stretch(r), distance to the warp's box) (sdf::far_field with
// the twist stretch (a + sqrt(a^2 + 4)) / 2; warp_box_distance in warp_far.glsl).
// twist_point_near: the same where the plan proved the angle within +-3 wherever the kernel
// evaluates this twist (plan::trig::twists_within_range), so the reduction, the identity there
// bit for bit, is left out (`reduce` is a constant at every call: the compiler folds it).
real3 twist_rotated(real3 p, real rate, int axis, int ia, int ib, bool reduce) {
    PRECISE real angle = rate * p[axis];
    real sn;
    real c;
    rsincos(reduce ? reduce_angle(angle) : angle, sn, c);
    real a = p[ia];
    real b = p[ib];
    PRECISE real3 q = p;
    q[ia] = c * a - sn * b;
    q[ib] = sn * a + c * b;
    return q;
}
real3 twist_point(real3 p, real rate, int axis, int ia, int ib) {
    return twist_rotated(p, rate, axis, ia, ib, true);
}
real3 twist_point_near(real3 p, real rate, int axis, int ia, int ib) {
    return twist_rotated(p, rate, axis, ia, ib, false);
}
real twist_far_field(real d, real3 p, int ia, int ib, real rate, real reach_radius,
                     real reach_stretch, real3 lo, real3 hi) {
    real a = p[ia];
    real b = p[ib];
    PRECISE real rad = sqrt(a * a + b * b);
    if (far_fields_on && rad > reach_radius) {
        PRECISE real x = abs(rate) * rad;
        PRECISE real s = (x + sqrt(x * x + real(4.0))) * real(0.5);
        PRECISE real f = reach_stretch / s;
        PRECISE real r = max(d * f, warp_box_distance(p, lo, hi));
        return r;
    }
    return d;
}
