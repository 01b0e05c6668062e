// warp_repeat_limited.glsl — CNode::Repeat with a count, one axis: the cell index is clamped to
// [-h, h] with h = (count - 1) / 2 (h2 = h + h).
real repeat_axis_limited(real x, real period, real inv, real h, real h2) {
    PRECISE real cell = clamp_r(floor(x * inv + h + real(0.5)), real(0.0), h2) - h;
    PRECISE real q = x - period * cell;
    return q;
}
