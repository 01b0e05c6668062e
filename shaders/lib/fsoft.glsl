// fsoft.glsl — the kernel's own f32 sine, cosine and power, built from +, -, *, / and integer
// bit operations only (each `precise`, so no driver may fuse or reorder them), for
// Kernel::with_software_builtins: with them two conformant drivers compute the same sin, cos and
// pow bit for bit (the Vulkan specification makes +, - and * correctly rounded), which shows how
// much of a difference between drivers their built-ins account for (`sdfmarch compare
// --explain`). `sdfmarch probe` measures them beside the built-ins. Counterparts of the f64
// library (dtrig.glsl, dpow.glsl); not used by the default kernels.

// sin and cos of x, |x| up to a few pi (the callers reduce to [-pi, pi] first): k = round(x /
// (pi/2)), r = x - k pi/2 in three parts (Cody-Waite; k * FSOFT_PIO2_1 and k * FSOFT_PIO2_2 are
// exact for |k| < 2^8), then Cephes' sinf/cosf polynomials on [-pi/4, pi/4] (peak error about
// 1 ulp) and the quadrant k mod 4.
const float FSOFT_TWO_OVER_PI = 0.636619772367581343;
const float FSOFT_PIO2_1 = 1.5703125;
const float FSOFT_PIO2_2 = 4.837512969970703125e-4;
const float FSOFT_PIO2_3 = 7.54978995489188216e-8;

void fsincos_soft(float x, out float s, out float c) {
    precise float kf = floor(x * FSOFT_TWO_OVER_PI + 0.5);
    precise float r = ((x - kf * FSOFT_PIO2_1) - kf * FSOFT_PIO2_2) - kf * FSOFT_PIO2_3;
    precise float z = r * r;
    precise float ps = r + r * z * (-1.6666654611e-1 + z * (8.3321608736e-3 + z * -1.9515295891e-4));
    precise float pc_ = (1.0 - 0.5 * z)
        + z * z * (4.166664568298827e-2 + z * (-1.388731625493765e-3 + z * 2.443315711809948e-5));
    int q = int(kf) & 3;
    if (q == 0) {
        s = ps;
        c = pc_;
    } else if (q == 1) {
        s = pc_;
        c = -ps;
    } else if (q == 2) {
        s = -ps;
        c = -pc_;
    } else {
        s = -pc_;
        c = ps;
    }
}

float fsin_soft(float x) {
    float s;
    float c;
    fsincos_soft(x, s, c);
    return s;
}

// log2 of a positive normal x: x = m 2^e with m in [sqrt(1/2), sqrt(2)) from the bits, t = (m - 1)
// / (m + 1), ln m = 2 t (1 + t^2/3 + ... + t^10/11) (|t| < 0.172: the series' remainder is below
// 2^-30), log2 x = e + ln m / ln 2.
float flog2_soft(float x) {
    int bits = floatBitsToInt(x);
    int e = ((bits >> 23) & 255) - 127;
    precise float m = intBitsToFloat((bits & 0x007fffff) | 0x3f800000);
    if (m > 1.41421356) {
        m = m * 0.5;
        e += 1;
    }
    precise float t = (m - 1.0) / (m + 1.0);
    precise float t2 = t * t;
    precise float series = 1.0 + t2 * (1.0 / 3.0 + t2 * (0.2 + t2 * (1.0 / 7.0 + t2 * (1.0 / 9.0
        + t2 * (1.0 / 11.0)))));
    precise float lm = (2.0 * t) * series;
    precise float r = float(e) + lm * 1.44269504088896341;
    return r;
}

// 2^u for u in about [-126, 127]: n = round(u), f = u - n in [-1/2, 1/2] (exact), 2^f = e^(f ln 2)
// by its Taylor series to the 8th power (remainder below 2^-30), times 2^n from the bits.
float fexp2_soft(float u) {
    if (u < -126.0) {
        return 0.0;
    }
    if (u > 127.0) {
        return intBitsToFloat(0x7f800000);
    }
    precise float n = floor(u + 0.5);
    precise float g = (u - n) * 0.693147180559945309;
    precise float p = 1.0 + g * (1.0 + g * (0.5 + g * (1.0 / 6.0 + g * (1.0 / 24.0 + g * (1.0 / 120.0
        + g * (1.0 / 720.0 + g * (1.0 / 5040.0 + g * (1.0 / 40320.0))))))));
    precise float r = p * intBitsToFloat((int(n) + 127) << 23);
    return r;
}

// x^y for x >= 0 (the specular term's base) and y > 0: exp2(y log2 x); 0 for x = 0 or a
// subnormal x, 1 for x = 1.
float fpow_soft(float x, float y) {
    if (x == 1.0) {
        return 1.0;
    }
    if (x < 1.17549435e-38) {
        return 0.0;
    }
    precise float u = y * flog2_soft(x);
    return fexp2_soft(u);
}
