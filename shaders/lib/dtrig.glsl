// dtrig.glsl — double-precision sine and cosine (GLSL has no double sin/cos).
//
// Range reduction: Cody–Waite by pi/2 with a 3-part split of pi/2 (DT_PIO2_1 and DT_PIO2_2 hold
// 33 significant bits each, so k * DT_PIO2_1 and k * DT_PIO2_2 are exact for |k| < 2^20;
// DT_PIO2_2T = pi/2 - DT_PIO2_1 - DT_PIO2_2). The reduced argument is kept as hi + lo. Kernels:
// fdlibm's minimax polynomials for sin and cos on [-pi/4, pi/4] (__kernel_sin, __kernel_cos,
// error < 1 ulp there), with the tail lo folded in. Overall within a few ulp of a correctly rounded
// result for |x| < 2^19 * pi/2 (about 8.2e5); beyond, the reduction error grows like
// |x| * 2^-73. NaN and infinite arguments give NaN. `precise` keeps the compiler from fusing or
// reassociating the compensated steps.

const double DT_TWO_OVER_PI = 6.36619772367581382433e-01lf;
const double DT_PIO2_1 = 1.57079632673412561417e+00lf;
const double DT_PIO2_2 = 6.07710050630396597660e-11lf;
const double DT_PIO2_2T = 2.02226624879595063154e-21lf;

const double DT_S1 = -1.66666666666666324348e-01lf;
const double DT_S2 = 8.33333333332248946124e-03lf;
const double DT_S3 = -1.98412698298579493134e-04lf;
const double DT_S4 = 2.75573137070700676789e-06lf;
const double DT_S5 = -2.50507602534068634195e-08lf;
const double DT_S6 = 1.58969099521155010221e-10lf;

const double DT_C1 = 4.16666666666666019037e-02lf;
const double DT_C2 = -1.38888888888741095749e-03lf;
const double DT_C3 = 2.48015872894767294178e-05lf;
const double DT_C4 = -2.75573143513906633035e-07lf;
const double DT_C5 = 2.08757232129817482790e-09lf;
const double DT_C6 = -1.13596475577881948265e-11lf;

// sin(x + y) for |x + y| <= pi/4, |y| tiny against |x| (fdlibm __kernel_sin with iy = 1).
double dt_kernel_sin(double x, double y) {
    precise double z = x * x;
    precise double v = z * x;
    precise double r = DT_S2 + z * (DT_S3 + z * (DT_S4 + z * (DT_S5 + z * DT_S6)));
    precise double out_ = x - ((z * (0.5lf * y - v * r) - y) - v * DT_S1);
    return out_;
}

// cos(x + y) for |x + y| <= pi/4 (FreeBSD __kernel_cos).
double dt_kernel_cos(double x, double y) {
    precise double z = x * x;
    precise double w = z * z;
    precise double r = z * (DT_C1 + z * (DT_C2 + z * DT_C3)) + w * w * (DT_C4 + z * (DT_C5 + z * DT_C6));
    precise double hz = 0.5lf * z;
    precise double a = 1.0lf - hz;
    precise double out_ = a + (((1.0lf - a) - hz) + (z * r - x * y));
    return out_;
}

// x = k pi/2 + (hi + lo) with |hi + lo| <= pi/4 (about); returns k mod 4.
int dt_reduce(double x, out double hi, out double lo) {
    double k = floor(x * DT_TWO_OVER_PI + 0.5lf);
    precise double r = x - k * DT_PIO2_1;
    precise double t = k * DT_PIO2_2;
    precise double h0 = r - t;
    precise double l0 = ((r - h0) - t) - k * DT_PIO2_2T;
    precise double h = h0 + l0;
    precise double l = (h0 - h) + l0;
    hi = h;
    lo = l;
    double q = k - 4.0lf * floor(k * 0.25lf);
    return int(q);
}

// Sine and cosine of x together (one range reduction).
void dsincos(double x, out double s, out double c) {
    if (abs(x) < 7.450580596923828125e-09lf) {
        // |x| < 2^-27: sin x = x and cos x = 1 to within rounding (keeps the sign of -0).
        s = x;
        c = 1.0lf;
        return;
    }
    double hi;
    double lo;
    int q = dt_reduce(x, hi, lo);
    double ks = dt_kernel_sin(hi, lo);
    double kc = dt_kernel_cos(hi, lo);
    if (q == 0) {
        s = ks;
        c = kc;
    } else if (q == 1) {
        s = kc;
        c = -ks;
    } else if (q == 2) {
        s = -ks;
        c = -kc;
    } else {
        s = -kc;
        c = ks;
    }
    if (isnan(x) || isinf(x)) {
        precise double nan_ = x - x;
        s = nan_;
        c = nan_;
    }
}

// Double-precision sine.
double dsin(double x) {
    double s;
    double c;
    dsincos(x, s, c);
    return s;
}

// Double-precision cosine.
double dcos(double x) {
    double s;
    double c;
    dsincos(x, s, c);
    return c;
}
