// fsincos.glsl — sine and cosine of one angle in f32 kernels (the built-ins), the counterpart of
// the double-precision version (dtrig.glsl), so warps can ask for both at once.
void fsincos(float x, out float s, out float c) {
    s = sin(x);
    c = cos(x);
}
