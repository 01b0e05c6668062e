// warp_repeat.glsl — infinite CNode::Repeat of src/cpu/sdf.rs, one axis: x - period * cell with
// cell = floor(x / period + 0.5) (floor(x + 0.5), not round(): GLSL round() is
// implementation-defined at .5).
real repeat_axis(real x, real period, real inv) {
    PRECISE real cell = floor(x * inv + real(0.5));
    PRECISE real q = x - period * cell;
    return q;
}
