// optimised_seed.comp — the seed scene (scenes/seed.ron) as a Vulkan engineer would write it by
// hand for speed: the floor and the two spheres intersected analytically, only the twisted column
// marched, and only inside its bounding box and the cylinder about its axis that holds it, its
// steps divided by its own Lipschitz bound (the twist's 1.3676); normals and AO evaluate the
// column only where its box is nearer than the best distance so far. Plain GLSL built-ins, the
// compiler free to fuse multiply-adds. `sdfmarch bench` dispatches it in the generated kernel's
// tiles and requires its picture to agree with the generated kernel's. It follows src/abi.rs, so
// the backend's Context runs it.
#version 430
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

// The twist (rate 1) stretches space by at most 1.3676 within the column's radius 0.6364: the
// column's steps are scaled by 1 / 1.3676, and beyond that radius its distance is scaled down by
// stretch(R) / stretch(r) so the bound keeps holding — except in the AO samples, which read the
// scene model's field (docs/correctness.md, defect 6): `farField` is off there.
const float STEP_SCALE = 0.73120654;
// The column's box (its radius about the y axis, y from 0 to 3).
const vec3 COLUMN_LO = vec3(-0.6364, 0.0, -0.6364);
const vec3 COLUMN_HI = vec3(0.6364, 3.0, 0.6364);
const float TWIST_REACH = 0.6363961;
const float TWIST_REACH_STRETCH = 1.3676026;
// The column's cylinder about the y axis, grown by the hit reach as its box is.
const float COLUMN_RADIUS = TWIST_REACH + 0.05;
bool farField = true;

float sdRoundBox(vec3 p, vec3 b, float r) {
    vec3 q = abs(p) - b;
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0) - r;
}

// (distance, material id): 1 column, 2 red sphere, 3 green sphere, 4 floor.
float column(vec3 p) {
    vec3 q = p - vec3(0.0, 1.5, 0.0);
    float c = cos(q.y);
    float s = sin(q.y);
    vec3 tq = q;
    tq.zx = mat2(c, s, -s, c) * q.zx;
    float d = sdRoundBox(tq, vec3(0.4, 1.45, 0.4), 0.05);
    float r = length(q.zx);
    if (farField && r > TWIST_REACH) {
        d *= TWIST_REACH_STRETCH / ((r + sqrt(r * r + 4.0)) * 0.5);
    }
    return d;
}

float boxDistance(vec3 p, vec3 lo, vec3 hi) {
    return length(max(max(lo - p, p - hi), vec3(0.0)));
}

// (distance, material id): 1 column, 2 red sphere, 3 green sphere, 4 floor; the column only
// where its box is nearer than the rest (the box distance is below the column's distance).
vec2 map(vec3 p) {
    vec2 res = vec2(p.y, 4.0);
    float red = length(p - vec3(-1.6, 0.7, -0.4)) - 0.7;
    if (red < res.x) res = vec2(red, 2.0);
    float green = length(p - vec3(1.5, 0.55, -0.9)) - 0.55;
    if (green < res.x) res = vec2(green, 3.0);
    if (boxDistance(p, COLUMN_LO, COLUMN_HI) < res.x) {
        float c = column(p);
        if (c <= res.x) res = vec2(c, 1.0);
    }
    return res;
}

// [t0, t1] clipped to where the ray from EYE is inside the column's cylinder (t0 > t1 when it
// never is); left alone for a ray nearly along the axis.
void clipToColumnCylinder(vec3 rd, inout float t0, inout float t1) {
    float a = rd.x * rd.x + rd.z * rd.z;
    if (a < 1e-6) return;
    float b = EYE.x * rd.x + EYE.z * rd.z;
    float c = EYE.x * EYE.x + EYE.z * EYE.z - COLUMN_RADIUS * COLUMN_RADIUS;
    float disc = b * b - a * c;
    if (disc < 0.0) {
        t1 = -1.0;
        return;
    }
    float h = sqrt(disc);
    t0 = max(t0, (-b - h) / a);
    t1 = min(t1, (-b + h) / a);
}

// The first entry of the ray into a sphere, or a negative value.
float raySphere(vec3 ro, vec3 rd, vec3 c, float r) {
    vec3 oc = ro - c;
    float b = dot(oc, rd);
    vec3 h = oc - b * rd;
    float disc = r * r - dot(h, h);
    if (disc < 0.0 || b > 0.0) return -1.0;
    return -b - sqrt(disc);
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
    farField = false;
    for (int i = 1; i <= 5; i++) {
        float h = 0.1 * float(i);
        occ += (h - map(p + n * h).x) * w;
        w *= 0.5;
    }
    farField = true;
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

    // The exact hits: the floor y = 0 and the two spheres.
    float t = FAR;
    uint outcome = 1u;
    int mat = 0;
    if (rd.y < 0.0 && -EYE.y / rd.y <= FAR) {
        t = -EYE.y / rd.y;
        outcome = 0u;
        mat = 4;
    }
    float ts = raySphere(EYE, rd, vec3(-1.6, 0.7, -0.4), 0.7);
    if (ts >= 0.0 && ts < t) { t = ts; outcome = 0u; mat = 2; }
    ts = raySphere(EYE, rd, vec3(1.5, 0.55, -0.9), 0.55);
    if (ts >= 0.0 && ts < t) { t = ts; outcome = 0u; mat = 3; }
    // The column, marched only within its box and cylinder (grown by the hit reach) and before
    // the exact hit.
    uint steps = 0u;
    vec3 inv = 1.0 / rd;
    vec3 ta = (COLUMN_LO - 0.05 - EYE) * inv;
    vec3 tb = (COLUMN_HI + 0.05 - EYE) * inv;
    vec3 tmin = min(ta, tb);
    vec3 tmax = max(ta, tb);
    float t0 = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    float t1 = min(min(tmax.x, tmax.y), min(tmax.z, t));
    clipToColumnCylinder(rd, t0, t1);
    if (t0 <= t1) {
        float tc = t0;
        for (int i = 0; i < MAX_STEPS; i++) {
            steps++;
            float d = column(EYE + rd * tc) * STEP_SCALE;
            if (d < max(EPS_FLOOR, EPS_REL * tc)) {
                t = tc;
                outcome = 0u;
                mat = 1;
                break;
            }
            tc += d;
            if (tc > t1) {
                break;
            }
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
