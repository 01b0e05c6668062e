// ao.glsl — Shader::ambient_occlusion, the seed's AO: 1 - strength * sum (h_i - d(p + n h_i)) / 2^i
// over AO_SAMPLES samples AO_SPACING apart, clamped to [0, 1], on the scene model's field: the
// warps' far fields off (Shader::model_map; warp_far.glsl).
real ambient_occlusion(real3 p, real3 n) {
#ifdef HAS_FAR_FIELDS
    far_fields_on = false;
#endif
    PRECISE real occ = real(0.0);
    PRECISE real w = real(1.0);
    for (uint i = 1u; i <= AO_SAMPLES; i++) {
        PRECISE real h = AO_SPACING * real(i);
        PRECISE real3 q = p + n * h;
        PRECISE real d = map(q).d;
        occ = occ + (h - d) * w;
        w = w * real(0.5);
    }
#ifdef HAS_FAR_FIELDS
    far_fields_on = true;
#endif
    PRECISE real a = clamp_r(real(1.0) - AO_STRENGTH * occ, real(0.0), real(1.0));
    return a;
}
