// ray_bounds.glsl — the test that keeps primary rays which miss the scene's bounds (grown by the
// marcher's hit reach) from being marched, and ends the others where they leave them:
// Program::ray_limit and slab::ray_box_span / slab::ray_box_exit in src/cpu, in the same order of
// operations.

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
