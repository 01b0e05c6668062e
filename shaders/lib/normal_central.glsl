// normal_central.glsl — Shader::normal with NormalMethod::Central: six distances; a degenerate
// gradient (tiny, infinite, NaN, or not above the rounding noise NORMAL_NOISE_ABS +
// NORMAL_NOISE_REL * the largest sampled |distance|) falls back to `fallback` (the reversed ray
// direction).
// With EXACT_NORMALS (a scene-aware kernel: exact hits take their surface's normal, only
// marched hits come here) the six distances are taken in a loop the compiler cannot unroll
// (its count goes through pc.pad), one per pass, at the same points: a SIMD-on-CPU driver runs
// every statement for every lane of a vector under a mask, but leaves a loop once no lane is
// in it, so a vector without marched hits takes one pass instead of six (llvmpipe, the seed:
// specialised / hand-written 0.96x against 0.89x unrolled in seed-only bench pairs).
real3 calc_normal(real3 p, real e, real3 fallback) {
#ifdef EXACT_NORMALS
    real xp = real(0.0);
    real xm = real(0.0);
    real yp = real(0.0);
    real ym = real(0.0);
    real zp = real(0.0);
    real zm = real(0.0);
    for (uint k = 0u; k < 6u + pc.pad; k++) {
        uint axis = k >> 1u;
        real3 o = real3(axis == 0u ? e : real(0.0), axis == 1u ? e : real(0.0),
                        axis == 2u ? e : real(0.0));
        PRECISE real3 qp = p + o;
        PRECISE real3 qm = p - o;
        real d = map((k & 1u) == 0u ? qp : qm).d;
        if (k == 0u) { xp = d; }
        if (k == 1u) { xm = d; }
        if (k == 2u) { yp = d; }
        if (k == 3u) { ym = d; }
        if (k == 4u) { zp = d; }
        if (k == 5u) { zm = d; }
    }
#else
    real3 ex = real3(e, real(0.0), real(0.0));
    real3 ey = real3(real(0.0), e, real(0.0));
    real3 ez = real3(real(0.0), real(0.0), e);
    PRECISE real3 qxp = p + ex;
    PRECISE real3 qxm = p - ex;
    PRECISE real3 qyp = p + ey;
    PRECISE real3 qym = p - ey;
    PRECISE real3 qzp = p + ez;
    PRECISE real3 qzm = p - ez;
    real xp = map(qxp).d;
    real xm = map(qxm).d;
    real yp = map(qyp).d;
    real ym = map(qym).d;
    real zp = map(qzp).d;
    real zm = map(qzm).d;
#endif
    real m = max(max(max(max(max(abs(xp), abs(xm)), abs(yp)), abs(ym)), abs(zp)), abs(zm));
    PRECISE real3 g = real3(xp - xm, yp - ym, zp - zm);
    PRECISE real len2 = dot3(g, g);
    PRECISE real noise = NORMAL_NOISE_ABS + NORMAL_NOISE_REL * m;
    PRECISE real noise2 = noise * noise;
    return unit_or_fallback(g, len2, len2 > MIN_POSITIVE && len2 > noise2 && !isinf(len2), fallback);
}
