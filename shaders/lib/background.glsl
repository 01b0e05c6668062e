// background.glsl — Shader::background: mix(BG_BOTTOM, BG_TOP, 0.5 + 0.5 * rd.y), written out
// as the Rust does (a constant colour is the gradient with top = bottom).
real3 background(real3 rd) {
    PRECISE real h = real(0.5) + real(0.5) * rd.y;
    PRECISE real3 c = BG_BOTTOM * (real(1.0) - h) + BG_TOP * h;
    return c;
}
