// cull.glsl — bounds culling of src/cpu/sdf.rs (culled unions, src/cpu/cull.rs); the test that keeps
// primary rays which miss the scene's bounds from being marched is ray_bounds.glsl. Each function
// mirrors its Rust namesake in sdf.rs in the same order of operations. `rel` is the
// relative margin (128 ulps of the precision), passed by the generated code.

// Runs the statement after it only where `go` holds: a loop that runs at most once (the update
// clears cull_go); its start value goes through pc.pad only so the compiler cannot turn it back
// into an `if`. It was meant to skip the statement where `go` holds for no invocation, as a loop
// is left once no lane is in it; but measured on llvmpipe (Mesa 22.3.6 and 25.0.7) a loop runs its
// first pass under an empty lane mask too (the seed's shading behind such a loop that no lane
// entered: GPU time unchanged; left out of the kernel: a third less), so there it skips nothing,
// as an `if` would not (llvmpipe runs both sides of every branch under a lane mask).
#define CULL_WHERE(go) for (uint cull_go = (go) ? 1u + pc.pad : 0u; cull_go != 0u; cull_go = 0u)

// sdf::cull_margin: the absolute margin at p, rel * (|p.x| + |p.y| + |p.z| + scale).
real cull_margin(real3 p, real scale, real rel) {
    PRECISE real m = rel * (abs(p.x) + abs(p.y) + abs(p.z) + scale);
    return m;
}

// sdf::cull_threshold: what a lower bound must exceed to skip its subtree.
real cull_threshold(real best, real margin, real rel) {
    PRECISE real t = max(best, real(0.0)) * (real(1.0) + rel) + margin;
    return t;
}

// sdf::box_d2: squared distance from p to the box [lo, hi] (0 inside).
real cull_box_d2(real3 p, real3 lo, real3 hi) {
    PRECISE real3 q = max(max(lo - p, p - hi), real3(0.0));
    PRECISE real d2 = dot3(q, q);
    return d2;
}

// sdf::culls without a radial factor: the box distance exceeds thr.
bool cull_box(real3 p, real3 lo, real3 hi, real thr) {
    PRECISE real t2 = thr * thr;
    return cull_box_d2(p, lo, hi) > t2;
}

// sdf::culls with the radial factor of a twist or bend: box distance times
// min(1, stretch / (1 + rate * r)), r the distance of p - centre from the warp axis.
bool cull_radial(real3 p, real3 lo, real3 hi, real3 centre, int ia, int ib, real rate,
                 real stretch, real thr) {
    PRECISE real d2 = cull_box_d2(p, lo, hi);
    PRECISE real3 w = p - centre;
    real a = w[ia];
    real c = w[ib];
    PRECISE real rad = sqrt(a * a + c * c);
    PRECISE real f = min(stretch / (real(1.0) + rate * rad), real(1.0));
    PRECISE real lb = sqrt(d2) * f;
    return lb > thr;
}
