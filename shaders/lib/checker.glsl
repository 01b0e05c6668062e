// checker.glsl — the checker parity of Shader::albedo: cells of size 1 / inv_cell over the axes
// (0 = XZ, 1 = XY, 2 = YZ, 3 = XYZ); true on the odd cells, which take the second colour.
bool checker_odd(real3 p, real inv_cell, int axes) {
    PRECISE real fx = floor(p.x * inv_cell);
    PRECISE real fy = floor(p.y * inv_cell);
    PRECISE real fz = floor(p.z * inv_cell);
    PRECISE real sum;
    if (axes == 0) {
        sum = fx + fz;
    } else if (axes == 1) {
        sum = fx + fy;
    } else if (axes == 2) {
        sum = fy + fz;
    } else {
        sum = fx + fy + fz;
    }
    PRECISE real half_sum = sum * real(0.5);
    PRECISE real frac_sum = half_sum - floor(half_sum);
    return frac_sum > real(0.25);
}
