// op_displace.glsl — sdf::noise: sin(f x) sin(f y) sin(f z), added to the distance by
// Op::Displace; each phase range-reduced (trig_reduce.glsl).
real noise3(real3 p, real f) {
    PRECISE real fx = p.x * f;
    PRECISE real fy = p.y * f;
    PRECISE real fz = p.z * f;
    PRECISE real n = sin_reduced(fx) * sin_reduced(fy) * sin_reduced(fz);
    return n;
}
