// baseline_spheres.comp — the scaled scenes of `sdfmarch bench` (src/report/bench/model.rs
// scaled_scene: a square wall of SPHERE_COUNT spheres facing the camera) as a user would write
// them by hand: one monolithic compute shader, the spheres in a storage buffer, plain GLSL
// built-ins, the compiler free to fuse multiply-adds, dispatched over the whole image in the
// generated kernels' tiles, marching only within the wall's box. `map` loops over every sphere,
// or, with SPHERE_BVH (the bench defines it from 64 spheres up: src/report/bench/model.rs), walks
// a BVH the host built (src/report/bench/sphere_bvh.rs, at binding 2) near child first with a
// stack, skipping a subtree whose box is farther than the best distance so far: the same
// minimum of the same spheres' distances, without visiting most of them. The bench defines
// SPHERE_COUNT and WALL_HALF_DEPTH (the radius) and passes the spheres (centre, radius; in the
// BVH's leaf order) as the scene data at binding 1 (src/abi.rs); the default below only lets the
// build check compile it.
//
// Same shading as the generated kernel of that scene: one material, one point light with diffuse
// + Phong specular, the seed's five-sample ambient occlusion, the gradient background. A union of
// translated spheres has Lipschitz bound 1, so steps are not scaled.
#version 430
#extension GL_GOOGLE_include_directive : enable
#extension GL_KHR_shader_subgroup_ballot : enable

#ifndef SPHERE_COUNT
#define SPHERE_COUNT 16
#define WALL_HALF_DEPTH 0.35
#endif
// The wall's edge (src/report/bench/model.rs WALL).
const float WALL = 4.0;

// The ABI (src/abi.rs): workgroup size, the record buffer at binding 0, the push constants.
#include "abi.glsl"

layout(std430, set = 0, binding = 1) readonly buffer Spheres {
    vec4 spheres[];
};

// The generated kernels' two guards against llvmpipe (spare lanes past the workgroup, the loop
// limiter), so that the bench compares pictures and reports what the driver did not compute.
#include "driver_limits.glsl"

const vec3 EYE = vec3(0.0, 0.0, -6.0);
const vec3 TARGET = vec3(0.0, 0.0, 0.0);
const float FOV_DEGREES = 45.0;
const vec3 LIGHT_POS = vec3(-4.0, 7.0, -6.0);
const vec3 AMBIENT = vec3(0.25);
const vec3 BG_TOP = vec3(0.35, 0.45, 0.7);
const vec3 BG_BOTTOM = vec3(0.05, 0.05, 0.08);
const vec3 ALBEDO = vec3(0.85, 0.55, 0.3);
const float SPECULAR_POWER = 16.0;
const float GLOSS = 0.4;

const int MAX_STEPS = 256;
const float FAR = 20.0;
const float EPS_REL = 5e-4;
const float EPS_FLOOR = 1e-4;
const float NORMAL_EPS = 1e-3;
const float STEP_SCALE = 1.0;

// (distance, material id); the wall's one material has id 1 in the scene's material table (id 0
// is the default material, which the scene does not use), the id the frame must carry.
#ifndef SPHERE_BVH
vec2 map(vec3 p) {
    float d = 1e30;
    for (int i = 0; i < SPHERE_COUNT; i++) {
        d = min(d, length(p - spheres[i].xyz) - spheres[i].w);
    }
    return vec2(d, 1.0);
}
#else
// Two vec4s a node: (lo, right child or first sphere), (hi, sphere count; 0 for an inner node,
// whose left child is the next node). The boxes are grown on the host, so that a culled
// sphere is farther than the best distance however the distances round.
layout(std430, set = 0, binding = 2) readonly buffer Nodes {
    vec4 nodes[];
};
// The tree's depth bound (src/report/bench/sphere_bvh.rs STACK_DEPTH).
const uint STACK_DEPTH = 32u;

float boxDistance2(vec3 p, uint node) {
    vec3 q = max(max(nodes[2u * node].xyz - p, p - nodes[2u * node + 1u].xyz), vec3(0.0));
    return dot(q, q);
}

vec2 map(vec3 p) {
    float d = 1e30;
    uint stackNode[STACK_DEPTH];
    float stackDist2[STACK_DEPTH];
    uint sp = 0u;
    uint node = 0u;
    for (;;) {
        vec4 lo = nodes[2u * node];
        uint count = floatBitsToUint(nodes[2u * node + 1u].w);
        bool descend = false;
        if (count > 0u) {
            uint first = floatBitsToUint(lo.w);
            for (uint i = first; i < first + count; i++) {
                d = min(d, length(p - spheres[i].xyz) - spheres[i].w);
            }
        } else {
            uint l = node + 1u;
            uint r = floatBitsToUint(lo.w);
            float dl = boxDistance2(p, l);
            float dr = boxDistance2(p, r);
            bool leftFirst = dl <= dr;
            float lim = max(d, 0.0) * max(d, 0.0);
            if (max(dl, dr) <= lim) {
                stackNode[sp] = leftFirst ? r : l;
                stackDist2[sp] = max(dl, dr);
                sp++;
            }
            if (min(dl, dr) <= lim) {
                node = leftFirst ? l : r;
                descend = true;
            }
        }
        if (!descend) {
            // The nearest pending subtree still within the best distance, if any.
            bool found = false;
            while (sp > 0u && !found) {
                sp--;
                found = stackDist2[sp] <= max(d, 0.0) * max(d, 0.0);
                node = stackNode[sp];
            }
            if (!found) {
                break;
            }
        }
    }
    return vec2(d, 1.0);
}
#endif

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
    vec3 col = AMBIENT * ALBEDO;
    vec3 l = normalize(LIGHT_POS - p);
    float ndl = dot(n, l);
    if (ndl > 0.0) {
        float spec = pow(max(dot(reflect(-l, n), -rd), 0.0), SPECULAR_POWER) * GLOSS;
        col += ALBEDO * ndl + vec3(spec);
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

    // Only the part of the ray inside the wall's box (grown by the hit reach) is marched; a
    // ray that misses it is not marched at all.
    vec3 inv = 1.0 / rd;
    vec3 lo = vec3(-0.5 * WALL, -0.5 * WALL, -WALL_HALF_DEPTH) - 0.02;
    vec3 hi = vec3(0.5 * WALL, 0.5 * WALL, WALL_HALF_DEPTH) + 0.02;
    vec3 ta = (lo - EYE) * inv;
    vec3 tb = (hi - EYE) * inv;
    vec3 tmin = min(ta, tb);
    vec3 tmax = max(ta, tb);
    float t0 = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    float t1 = min(min(tmax.x, tmax.y), min(tmax.z, FAR));
    float t = t0 <= t1 ? t0 : FAR;
    uint steps = 0u;
    uint outcome = 1u;
    int mat = 0;
    for (int i = 0; i < MAX_STEPS && t0 <= t1; i++) {
        steps++;
        vec2 h = map(EYE + rd * t);
        float d = h.x * STEP_SCALE;
        if (d < max(EPS_FLOOR, EPS_REL * t)) {
            outcome = 0u;
            mat = int(h.y);
            break;
        }
        t += d;
        if (t > t1) {
            break;
        }
    }

    PixelRecord rec;
    if (outcome == 0u) {
        vec3 p = EYE + rd * t;
        vec3 n = calcNormal(p, max(NORMAL_EPS, max(EPS_FLOOR, EPS_REL * t)));
        rec.rgba = vec4(shade(p, n, rd, mat), 1.0);
        rec.material = uint(mat);
        rec.normal = n;
    } else {
        rec.rgba = vec4(mix(BG_BOTTOM, BG_TOP, 0.5 + 0.5 * rd.y), 0.0);
        rec.material = 0xffffffffu;
        rec.normal = vec3(0.0);
    }
    rec.pad = 0.0;
    rec.t = t;
    rec.steps = steps;
    rec.outcome = outcome;
    if (loops_were_cut()) {
        rec.rgba = vec4(1.0, 0.0, 1.0, 0.0);
        rec.material = 0xffffffffu;
        rec.normal = vec3(0.0);
        rec.outcome = 3u;
    }
    write_record(local.y * pc.tile_size.x + local.x, rec);
}
