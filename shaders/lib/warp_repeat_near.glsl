// warp_repeat_near.glsl — a repetition as the union of its copies (src/cpu/repeat.rs): the own
// cell's copy first, then the neighbouring copies that can be nearer, capped by a lower bound of
// the copies beyond the ring. Each function mirrors its Rust namesake in the same order of
// operations.

// The own cell of an infinitely repeated axis: floor(x / period + 0.5) (floor(x + 0.5), not
// round(): GLSL round() is implementation-defined at .5).
real repeat_cell(real x, real inv) {
    PRECISE real cell = floor(x * inv + real(0.5));
    return cell;
}

// The own cell of a counted axis: the cell index clamped to [-h, h], h = (count - 1) / 2 (h2 = h + h).
real repeat_cell_limited(real x, real inv, real h, real h2) {
    PRECISE real cell = clamp_r(floor(x * inv + h + real(0.5)), real(0.0), h2) - h;
    return cell;
}

// repeat::axis_range: the neighbour offsets [j0, j1] of one axis whose copy's interval comes
// within f of x; w lowered to the distance of the nearest beyond-ring copy where one exists and
// may be within f.
void repeat_axis_range(real x, real c, real per, real inv, real lo, real hi, real n, real kmin,
                       real kmax, real f, real other2, inout real w, out real j0, out real j1) {
    PRECISE real a = ceil((x - hi - f) * inv - c);
    PRECISE real b = floor((x - lo + f) * inv - c);
    if (a < -n && kmin < -n) {
        PRECISE real g = max(x - (hi + per * (c - n - real(1.0))), real(0.0));
        PRECISE real gw = sqrt(g * g + other2);
        w = min(w, gw);
    }
    if (b > n && kmax > n) {
        PRECISE real g = max(lo + per * (c + n + real(1.0)) - x, real(0.0));
        PRECISE real gw = sqrt(g * g + other2);
        w = min(w, gw);
    }
    j0 = max(max(a, -n), kmin);
    j1 = min(min(b, n), kmax);
}

// The neighbour offset of visit k >= 1 (k - 1 in x-fastest order over [r0, r1]).
ivec3 repeat_near_offset(int k, ivec3 r0, ivec3 r1) {
    ivec3 size = r1 - r0 + ivec3(1);
    int i = k - 1;
    return r0 + ivec3(i % size.x, (i / size.x) % size.y, i / (size.x * size.y));
}

// The number of neighbour offsets in [r0, r1] (0 when a range is empty).
int repeat_near_count(ivec3 r0, ivec3 r1) {
    ivec3 size = max(r1 - r0 + ivec3(1), ivec3(0));
    return size.x * size.y * size.z;
}
