// ray_cylinder.glsl — the clip of a march to the cylinder about a warp's axis that holds the rest
// (plan/cylinder.rs), after ray_box_span: slab::ray_cylinder_clip in src/cpu, in the same order of
// operations.

// slab::ray_cylinder_clip: [t0, t1] clipped to where the ray is within radius + grow of the line
// along the axis across the plane (i, j) through (ca, cb): t0 > t1 after it when the ray never
// is; left as it was when the ray is nearly parallel to the axis (a below min_sin2,
// plan::cylinder::MIN_SIN2) or a value is not a number. Measured from the closest approach tc.
void ray_cylinder_clip(real3 ro, real3 rd, int i, int j, real ca, real cb, real radius,
                       real min_sin2, real grow, inout real t0, inout real t1) {
    PRECISE real oa = ro[i] - ca;
    PRECISE real ob = ro[j] - cb;
    PRECISE real a = rd[i] * rd[i] + rd[j] * rd[j];
    if (!(a >= min_sin2)) {
        return;
    }
    // Times the reciprocal, as ray_box_span divides: a driver may make a / b a * (1 / b).
    PRECISE real inv = real(1.0) / a;
    PRECISE real tc = -(oa * rd[i] + ob * rd[j]) * inv;
    PRECISE real qa = oa + rd[i] * tc;
    PRECISE real qb = ob + rd[j] * tc;
    PRECISE real r = radius + grow;
    PRECISE real h2 = (r * r - (qa * qa + qb * qb)) * inv;
    if (h2 < real(0.0)) {
        t0 = real(0.0);
        t1 = real(-1.0);
        return;
    }
    if (!(h2 >= real(0.0))) {
        return;
    }
    PRECISE real h = sqrt(h2);
    t0 = max(t0, tc - h);
    t1 = min(t1, tc + h);
}
