// normal_central.glsl — Shader::normal with NormalMethod::Central: six distances; a degenerate
// gradient (tiny, infinite, NaN, or not above the rounding noise NORMAL_NOISE_ABS +
// NORMAL_NOISE_REL * the largest sampled |distance|) falls back to `fallback` (the reversed ray
// direction).
real3 calc_normal(real3 p, real e, real3 fallback) {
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
    real m = max(max(max(max(max(abs(xp), abs(xm)), abs(yp)), abs(ym)), abs(zp)), abs(zm));
    PRECISE real3 g = real3(xp - xm, yp - ym, zp - zm);
    PRECISE real len2 = dot3(g, g);
    PRECISE real noise = NORMAL_NOISE_ABS + NORMAL_NOISE_REL * m;
    PRECISE real noise2 = noise * noise;
    return unit_or_fallback(g, len2, len2 > MIN_POSITIVE && len2 > noise2 && !isinf(len2), fallback);
}
