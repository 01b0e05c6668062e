// analytic.glsl — exact ray intersections of the top children the march plan intersects in
// closed form (src/plan/march.rs), src/cpu/analytic.rs in the same order of operations: the t
// where ro + t rd (unit rd) first enters the solid, 0 when ro is within eps0 of it or inside, -1
// when it never does.

// The half-space dot(p, n) + offset <= 0.
real ray_plane(real3 ro, real3 rd, real3 n, real offset, real eps0) {
    PRECISE real d0 = dot3(ro, n) + offset;
    if (d0 < eps0) {
        return real(0.0);
    }
    PRECISE real den = dot3(rd, n);
    if (den >= real(0.0)) {
        return real(-1.0);
    }
    PRECISE real t = -d0 / den;
    return t;
}

// The ball |p - c| <= r: t = -b - sqrt(r^2 - |oc - b rd|^2), b = oc . rd.
real ray_sphere(real3 ro, real3 rd, real3 c, real r, real eps0) {
    PRECISE real3 oc = ro - c;
    PRECISE real d0 = len3(oc) - r;
    if (d0 < eps0) {
        return real(0.0);
    }
    PRECISE real b = dot3(oc, rd);
    if (b >= real(0.0)) {
        return real(-1.0);
    }
    PRECISE real3 h = oc - rd * b;
    PRECISE real disc = r * r - dot3(h, h);
    if (disc < real(0.0)) {
        return real(-1.0);
    }
    PRECISE real t = max(-b - sqrt(disc), real(0.0));
    return t;
}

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
