// analytic_plane.glsl — ray_plane: the exact ray intersection of a plane the march plan
// intersects in closed form (src/plan/march.rs), src/cpu/analytic.rs in the same order of
// operations: the t where ro + t rd (unit rd) first enters the solid, 0 when ro is within eps0
// of it or inside, -1 when it never does. Included only by kernels whose plan has such a plane.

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
