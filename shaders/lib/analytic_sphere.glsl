// analytic_sphere.glsl — ray_sphere: the exact ray intersection of a sphere the march plan
// intersects in closed form (src/plan/march.rs), src/cpu/analytic.rs in the same order of
// operations: the t where ro + t rd (unit rd) first enters the solid, 0 when ro is within eps0
// of it or inside, -1 when it never does. Included only by kernels whose plan has such a sphere.
// sphere_normal: the normal such a hit is shaded with (Shader::exact_normal, analytic.rs
// sphere_normal): (p - c) / |p - c|, the fallback where that is degenerate (p at the centre).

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

real3 sphere_normal(real3 p, real3 c, real3 fallback) {
    PRECISE real3 g = p - c;
    PRECISE real len2 = dot3(g, g);
    return unit_or_fallback(g, len2, len2 > MIN_POSITIVE && !isinf(len2), fallback);
}
