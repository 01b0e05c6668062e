// fsincos.glsl — sine and cosine of one angle in f32 kernels (the built-ins), the counterpart of
// the double-precision version (dtrig.glsl), so warps can ask for both at once. Every caller
// passes an angle already reduced to [-pi, pi] (trig_reduce.glsl).
void fsincos(float x, out float s, out float c) {
    s = sin(x);
    c = cos(x);
}

// A model of the least accurate conformant device, for Kernel::with_spec_minimum_trig (the
// stability report's trig study): Taylor polynomials of sin (to x^11) and cos (to x^12), whose
// error reaches the Vulkan bound of about 2^-11 at +-pi and grows without bound outside [-pi, pi],
// where the specification promises nothing.
void fsincos_spec_min(float x, out float s, out float c) {
    PRECISE float x2 = x * x;
    PRECISE float ps = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0
        + x2 * (1.0 / 362880.0 + x2 * (-1.0 / 39916800.0))))));
    PRECISE float pc_ = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0
        + x2 * (1.0 / 40320.0 + x2 * (-1.0 / 3628800.0 + x2 * (1.0 / 479001600.0))))));
    s = ps;
    c = pc_;
}
float fsin_spec_min(float x) {
    float s;
    float c;
    fsincos_spec_min(x, s, c);
    return s;
}
