// specular.glsl — the specular term of Shader::shade: gloss * max(r . -rd, 0)^power with r the
// light direction reflected about n. pow(x, 0) is 1 as in Rust's powf (GLSL leaves pow(0, 0)
// undefined). `rpow` is pow in f32 kernels, dpow (dpow.glsl) in f64 kernels.
real spec_pow(real x, real y) {
    return y == real(0.0) ? real(1.0) : rpow(x, y);
}
real specular_term(real3 n, real3 ldir, real ndl, real3 rd, real power, real gloss) {
    PRECISE real3 r = n * (real(2.0) * ndl) - ldir;
    PRECISE real s = spec_pow(max(dot3(r, -rd), real(0.0)), power) * gloss;
    return s;
}
