// baseline_seed.comp — the seed scene (scenes/seed.ron) as a user would write it by hand: one
// monolithic compute shader, plain GLSL built-ins (length, normalize, reflect, mix, pow), the
// compiler free to fuse multiply-adds, no specialisation machinery, dispatched over the whole image
// in one go. `sdfmarch bench` measures the generated kernels against it.
//
// Same scene and shading as the generated kernel: the twisted column, two spheres, the checker
// floor; one point light with diffuse + Phong specular; the seed's five-sample ambient occlusion;
// the gradient background; steps scaled by the scene's Lipschitz bound and the twist's far-field
// rescaling (the constants `sdfmarch info` prints). It follows src/abi.rs (record layout, push
// constants, workgroup size from specialization constants 0 and 1), so the backend's Context can
// dispatch it as one tile covering the image.
#version 450
#extension GL_GOOGLE_include_directive : enable
#extension GL_KHR_shader_subgroup_ballot : enable

// The ABI (src/abi.rs): workgroup size, the record buffer at binding 0, the push constants.
#include "abi.glsl"

// The generated kernels' two guards against llvmpipe (spare lanes past the workgroup, the loop
// limiter), so that the bench compares pictures and reports what the driver did not compute.
#include "driver_limits.glsl"

const vec3 EYE = vec3(0.0, 2.2, -6.5);
const vec3 TARGET = vec3(0.0, 1.0, 0.0);
const float FOV_DEGREES = 40.0;
const vec3 LIGHT_POS = vec3(-4.0, 7.0, -6.0);
const vec3 AMBIENT = vec3(0.25);
const vec3 BG_TOP = vec3(0.35, 0.45, 0.7);
const vec3 BG_BOTTOM = vec3(0.05, 0.05, 0.08);

const int MAX_STEPS = 256;
const float FAR = 100.0;
const float EPS_REL = 5e-4;
const float EPS_FLOOR = 1e-4;
const float NORMAL_EPS = 1e-3;

// The twist (rate 1) stretches space by at most 1.3676 within the column's radius 0.6364: steps
// are scaled by 1 / 1.3676, and beyond that radius the column's distance is scaled down by
// stretch(R) / stretch(r) so the bound keeps holding.
const float STEP_SCALE = 0.73120654;
const float TWIST_REACH = 0.6363961;
const float TWIST_REACH_STRETCH = 1.3676026;

float sdRoundBox(vec3 p, vec3 b, float r) {
    vec3 q = abs(p) - b;
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0) - r;
}

// (distance, material id): 1 column, 2 red sphere, 3 green sphere, 4 floor.
vec2 map(vec3 p) {
    vec3 q = p - vec3(0.0, 1.5, 0.0);
    float c = cos(q.y);
    float s = sin(q.y);
    vec3 tq = q;
    tq.zx = mat2(c, s, -s, c) * q.zx;
    float column = sdRoundBox(tq, vec3(0.4, 1.45, 0.4), 0.05);
    float r = length(q.zx);
    if (r > TWIST_REACH) {
        column *= TWIST_REACH_STRETCH / ((r + sqrt(r * r + 4.0)) * 0.5);
    }
    vec2 res = vec2(column, 1.0);
    float red = length(p - vec3(-1.6, 0.7, -0.4)) - 0.7;
    if (red < res.x) res = vec2(red, 2.0);
    float green = length(p - vec3(1.5, 0.55, -0.9)) - 0.55;
    if (green < res.x) res = vec2(green, 3.0);
    if (p.y < res.x) res = vec2(p.y, 4.0);
    return res;
}

vec3 calcNormal(vec3 p, float e) {
    vec3 ex = vec3(e, 0.0, 0.0);
    vec3 ey = vec3(0.0, e, 0.0);
    vec3 ez = vec3(0.0, 0.0, e);
    return normalize(vec3(
        map(p + ex).x - map(p - ex).x,
        map(p + ey).x - map(p - ey).x,
        map(p + ez).x - map(p - ez).x));
}

float ambientOcclusion(vec3 p, vec3 n) {
    float occ = 0.0;
    float w = 1.0;
    for (int i = 1; i <= 5; i++) {
        float h = 0.1 * float(i);
        occ += (h - map(p + n * h).x) * w;
        w *= 0.5;
    }
    return clamp(1.0 - 3.0 * occ, 0.0, 1.0);
}

vec3 shade(vec3 p, vec3 n, vec3 rd, int mat) {
    vec3 albedo;
    float power;
    float gloss;
    if (mat == 1) {
        albedo = vec3(0.4, 0.7, 1.0); power = 2.0; gloss = 0.5;
    } else if (mat == 2) {
        albedo = vec3(1.0, 0.15, 0.1); power = 20.0; gloss = 0.8;
    } else if (mat == 3) {
        albedo = vec3(0.15, 0.9, 0.2); power = 20.0; gloss = 0.8;
    } else {
        bool odd = mod(floor(p.x) + floor(p.z), 2.0) > 0.5;
        albedo = odd ? vec3(0.15) : vec3(0.9); power = 8.0; gloss = 0.1;
    }
    vec3 col = AMBIENT * albedo;
    vec3 l = normalize(LIGHT_POS - p);
    float ndl = dot(n, l);
    if (ndl > 0.0) {
        float spec = pow(max(dot(reflect(-l, n), -rd), 0.0), power) * gloss;
        col += albedo * ndl + vec3(spec);
    }
    return col * ambientOcclusion(p, n);
}

void main() {
    if (outside_workgroup()) {
        return;
    }
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) {
        return;
    }
    uvec2 pixel = pc.tile_origin + local;
    vec2 size = vec2(pc.image_size);
    float tanHalf = tan(radians(FOV_DEGREES) * 0.5);
    vec3 fw = normalize(TARGET - EYE);
    vec3 right = normalize(cross(vec3(0.0, 1.0, 0.0), fw));
    vec3 up = cross(fw, right);
    float u = (2.0 * (float(pixel.x) + 0.5) / size.x - 1.0) * tanHalf * size.x / size.y;
    float v = (1.0 - 2.0 * (float(pixel.y) + 0.5) / size.y) * tanHalf;
    vec3 rd = normalize(fw + right * u + up * v);

    float t = 0.0;
    uint steps = 0u;
    uint outcome = 2u;
    int mat = 0;
    for (int i = 0; i < MAX_STEPS; i++) {
        steps++;
        vec2 h = map(EYE + rd * t);
        float d = h.x * STEP_SCALE;
        if (d < max(EPS_FLOOR, EPS_REL * t)) {
            outcome = 0u;
            mat = int(h.y);
            break;
        }
        t += d;
        if (t > FAR) {
            outcome = 1u;
            break;
        }
    }

    PixelRecord rec;
    if (outcome == 0u) {
        vec3 p = EYE + rd * t;
        vec3 n = calcNormal(p, max(NORMAL_EPS, max(EPS_FLOOR, EPS_REL * t)));
        rec.rgba = vec4(shade(p, n, rd, mat), 1.0);
        rec.material = uint(mat);
    } else {
        rec.rgba = vec4(mix(BG_BOTTOM, BG_TOP, 0.5 + 0.5 * rd.y), 0.0);
        rec.material = 0xffffffffu;
    }
    rec.t = t;
    rec.steps = steps;
    rec.outcome = outcome;
    if (loops_were_cut()) {
        rec.rgba = vec4(1.0, 0.0, 1.0, 0.0);
        rec.material = 0xffffffffu;
        rec.outcome = 3u;
    }
    px[local.y * pc.tile_size.x + local.x] = rec;
}
