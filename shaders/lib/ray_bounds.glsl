// ray_bounds.glsl — the test that keeps primary rays which miss the scene's bounds (grown by the
// marcher's hit reach) from being marched, and ends the others where they leave them, and the
// clip of a march to a twisted or bent rest's cylinder (plan/cylinder.rs): Program::ray_limit and
// slab::ray_box_span / slab::ray_box_exit / slab::ray_cylinder_clip in src/cpu, in the same order
// of operations.

// slab::ray_box_span: where the segment ro + t rd, t in [0, far], enters and leaves
// [lo - grow, hi + grow], as (t0, t1); t0 > t1 when it misses the box.
real ray_box_span(real3 ro, real3 rd, real3 lo, real3 hi, real far, real grow, out real t1) {
    PRECISE real t0 = real(0.0);
    t1 = far;
    for (int i = 0; i < 3; i++) {
        PRECISE real a = lo[i] - grow;
        PRECISE real b = hi[i] + grow;
        if (rd[i] == real(0.0)) {
            if (ro[i] < a || ro[i] > b) {
                t1 = real(-1.0);
                return real(0.0);
            }
        } else {
            PRECISE real inv = real(1.0) / rd[i];
            PRECISE real ta = (a - ro[i]) * inv;
            PRECISE real tb = (b - ro[i]) * inv;
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return t0;
}

// slab::ray_box_exit: where the segment leaves the grown box (ray_box_span's t1); -1 when it
// misses the box.
real ray_box_exit(real3 ro, real3 rd, real3 lo, real3 hi, real far, real grow) {
    PRECISE real t1;
    PRECISE real t0 = ray_box_span(ro, rd, lo, hi, far, grow, t1);
    return t0 > t1 ? real(-1.0) : t1;
}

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
