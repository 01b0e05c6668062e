// camera.glsl — Shader::ray_dir: the primary ray through the centre of a pixel. The image-plane
// scales are computed from the image size in the kernel's precision in the order of
// Shader::new, so the kernel does not depend on the image size.
real3 ray_dir(uvec2 pixel, uvec2 size) {
    PRECISE real u_scale = TAN_HALF * real(size.x) / real(size.y);
    real v_scale = TAN_HALF;
    PRECISE real inv_width = real(1.0) / real(size.x);
    PRECISE real inv_height = real(1.0) / real(size.y);
    PRECISE real u = (real(2.0) * (real(pixel.x) + real(0.5)) * inv_width - real(1.0)) * u_scale;
    PRECISE real v = (real(1.0) - real(2.0) * (real(pixel.y) + real(0.5)) * inv_height) * v_scale;
    PRECISE real3 dir = CAM_FORWARD + CAM_RIGHT * u + CAM_UP * v;
    return normalize3(dir);
}
