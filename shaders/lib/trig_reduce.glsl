// trig_reduce.glsl — src/cpu/trig.rs: warp and noise angles reduced to [-pi, pi] before sin/cos,
// because GPU sin/cos are only specified there (Vulkan: absolute error 2^-11 on [-pi, pi]).
// k = floor(x / 2pi + 1/2), r = (x - k * HI) - k * LO with HI = 6.28125 (8 bits, so k * HI is
// exact) and HI + LO = 2pi; TRIG_INV_TWO_PI, TRIG_TWO_PI_HI and TRIG_TWO_PI_LO are the kernel's
// constants, rsincos/rsin the precision's sin and cos.
// SDF_NO_TRIG_REDUCTION (Kernel::without_trig_reduction, for the trig study only) passes angles
// through unreduced, as before this reduction existed.
real reduce_angle(real x) {
#ifdef SDF_NO_TRIG_REDUCTION
    return x;
#else
    PRECISE real k = floor(x * TRIG_INV_TWO_PI + real(0.5));
    PRECISE real r = (x - k * TRIG_TWO_PI_HI) - k * TRIG_TWO_PI_LO;
    return r;
#endif
}

// trig::sin_cos.
void sincos_reduced(real x, out real s, out real c) {
    rsincos(reduce_angle(x), s, c);
}

// trig::sin.
real sin_reduced(real x) {
    return rsin(reduce_angle(x));
}
