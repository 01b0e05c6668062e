// analytic_box.glsl — ray_box: the exact ray intersection of a box the march plan
// intersects in closed form (src/plan/march.rs), src/cpu/analytic.rs in the same order of
// operations: the t where ro + t rd (unit rd) first enters the solid, 0 when ro is within eps0
// of it or inside, -1 when it never does. Included only by kernels whose plan has such a box.
// box_normal: the normal such a hit is shaded with (analytic.rs box_normal): the row of the axis
// whose |q_i| - half_i is largest (ties to the first), signed as q_i, q = rows (p - c).

// The box |rows (p - c)| <= half (slab test in the box's frame; rows as three vectors).
real ray_box(real3 ro, real3 rd, real3 c, real3 r0, real3 r1, real3 r2, real3 half_size, real eps0) {
    PRECISE real3 w = ro - c;
    PRECISE real3 lo = real3(dot3(r0, w), dot3(r1, w), dot3(r2, w));
    PRECISE real3 ld = real3(dot3(r0, rd), dot3(r1, rd), dot3(r2, rd));
    PRECISE real3 q = abs(lo) - half_size;
    PRECISE real outside = len3(max(q, real3(0.0)));
    PRECISE real inside = min(max(q.x, max(q.y, q.z)), real(0.0));
    PRECISE real d0 = outside + inside;
    if (d0 < eps0) {
        return real(0.0);
    }
    PRECISE real t0 = real(0.0);
    PRECISE real t1 = real(1e30);
    for (int i = 0; i < 3; i++) {
        if (ld[i] == real(0.0)) {
            if (abs(lo[i]) > half_size[i]) {
                return real(-1.0);
            }
        } else {
            PRECISE real inv = real(1.0) / ld[i];
            PRECISE real ta = (-half_size[i] - lo[i]) * inv;
            PRECISE real tb = (half_size[i] - lo[i]) * inv;
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return t0 > t1 ? real(-1.0) : t0;
}

real3 box_normal(real3 p, real3 c, real3 r0, real3 r1, real3 r2, real3 half_size) {
    PRECISE real3 w = p - c;
    PRECISE real3 q = real3(dot3(r0, w), dot3(r1, w), dot3(r2, w));
    PRECISE real3 a = abs(q) - half_size;
    int i = 0;
    if (a.y > a[i]) {
        i = 1;
    }
    if (a.z > a[i]) {
        i = 2;
    }
    real3 r = i == 0 ? r0 : (i == 1 ? r1 : r2);
    return q[i] < real(0.0) ? -r : r;
}
