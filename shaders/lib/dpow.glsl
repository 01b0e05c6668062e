// dpow.glsl — double-precision pow for the specular term of f64 kernels (GLSL has no double
// exp/log/pow): dpow(x, y) = dexp(y * dlog(x)) with fdlibm's e_log (log(1+f) through
// s = f / (2 + f) and a minimax polynomial, < 1 ulp) and e_exp (reduction by ln 2 in two parts,
// a rational approximation on [-ln2/2, ln2/2], < 1 ulp). The product y * log(x) is rounded once,
// so the relative error of dpow grows like |y log x| ulp; for the specular term (x <= 1, so
// dpow <= 1) the absolute error is at most a few ulp of 1, since |z| e^z <= 1/e for z <= 0.

const double DP_LN2_HI = 6.93147180369123816490e-01lf;
const double DP_LN2_LO = 1.90821492927058770002e-10lf;
const double DP_INV_LN2 = 1.44269504088896338700e+00lf;
const double DP_SQRT_HALF = 7.07106781186547524401e-01lf;

const double DP_LG1 = 6.666666666666735130e-01lf;
const double DP_LG2 = 3.999999999940941908e-01lf;
const double DP_LG3 = 2.857142874366239149e-01lf;
const double DP_LG4 = 2.222219843214978396e-01lf;
const double DP_LG5 = 1.818357216161805012e-01lf;
const double DP_LG6 = 1.531383769920937332e-01lf;
const double DP_LG7 = 1.479819860511658591e-01lf;

const double DP_P1 = 1.66666666666666019037e-01lf;
const double DP_P2 = -2.77777777770155933842e-03lf;
const double DP_P3 = 6.61375632143793436117e-05lf;
const double DP_P4 = -1.65339022054652515390e-06lf;
const double DP_P5 = 4.13813679705723846039e-08lf;

// Natural logarithm of a positive, finite, normal x.
double dlog(double x) {
    int e;
    double m = frexp(x, e);
    if (m < DP_SQRT_HALF) {
        m = m * 2.0lf;
        e = e - 1;
    }
    // x = 2^k (1 + f) with sqrt(1/2) <= 1 + f < sqrt(2); m - 1 is exact.
    precise double k = double(e);
    precise double f = m - 1.0lf;
    precise double s = f / (2.0lf + f);
    precise double z = s * s;
    precise double w = z * z;
    precise double t1 = w * (DP_LG2 + w * (DP_LG4 + w * DP_LG6));
    precise double t2 = z * (DP_LG1 + w * (DP_LG3 + w * (DP_LG5 + w * DP_LG7)));
    precise double r = t2 + t1;
    precise double hfsq = 0.5lf * f * f;
    precise double out_ = k * DP_LN2_HI - ((hfsq - (s * (hfsq + r) + k * DP_LN2_LO)) - f);
    return out_;
}

// e^x; 0 below -745.2, +inf above 709.8.
double dexp(double x) {
    if (x > 709.782712893383973096lf) {
        return 1.0lf / 0.0lf;
    }
    if (x < -745.13321910194110842lf) {
        return 0.0lf;
    }
    double k = floor(x * DP_INV_LN2 + 0.5lf);
    precise double hi = x - k * DP_LN2_HI;
    precise double lo = k * DP_LN2_LO;
    precise double r = hi - lo;
    precise double t = r * r;
    precise double c = r - t * (DP_P1 + t * (DP_P2 + t * (DP_P3 + t * (DP_P4 + t * DP_P5))));
    precise double y = 1.0lf - ((lo - (r * c) / (2.0lf - c)) - hi);
    // 2^k in two halves so that k down to -1074 stays representable.
    int ki = int(k);
    int k1 = ki / 2;
    return ldexp(ldexp(y, k1), ki - k1);
}

// x^y for x >= 0 (as Rust's powf there): 1 when y = 0, 0 or +inf at x = 0, NaN for x < 0.
double dpow(double x, double y) {
    if (y == 0.0lf) {
        return 1.0lf;
    }
    if (x == 0.0lf) {
        return y > 0.0lf ? 0.0lf : 1.0lf / 0.0lf;
    }
    if (x == 1.0lf) {
        return 1.0lf;
    }
    if (isinf(x)) {
        return y > 0.0lf ? x : 0.0lf;
    }
    if (x < 0.0lf || isnan(x) || isnan(y)) {
        precise double nan_ = (x - x) / (x - x);
        return nan_;
    }
    return dexp(y * dlog(x));
}
