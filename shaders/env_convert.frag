#version 450
// specialized: ENV_LAYOUT is the source's layout (src/passes/envconvert.rs).
// check: ENV_LAYOUT=1
// check: ENV_LAYOUT=2
// check: ENV_LAYOUT=3
// Renders an environment map into another layout: each target pixel's direction, looked up
// in the source through the same lookups the shading pass uses. The gradients of that
// direction across the target's pixels pick the source's mips, so shrinking does not alias.
#include "common/envmap.glsl"

layout(push_constant) uniform ConvertPush {
    uvec4 p;     // x target layout (1 cube face, 2 lat-long, 3 sphere, 4 OpenEXR cube face), y face, z source layout (ENV_LAYOUT), w 1 = lat-long on pixel centres
    vec4 size;   // xy: the target's (face's) size in pixels
} pc;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 out_color;

// Vulkan's cube face table, inverted: face f at (s, t) in [0, 1].
vec3 vulkan_face_dir(uint f, vec2 st) {
    float a = 2.0 * st.x - 1.0;
    float b = 2.0 * st.y - 1.0;
    if (f == 0u) return vec3(1.0, -b, -a);
    if (f == 1u) return vec3(-1.0, -b, a);
    if (f == 2u) return vec3(a, 1.0, b);
    if (f == 3u) return vec3(a, -1.0, -b);
    if (f == 4u) return vec3(a, -b, 1.0);
    return vec3(-a, -b, -1.0);
}

// OpenEXR's CubeMap::direction for the pixel at (x, y) inside face f (pixel positions run
// over pixel centres, 0..size-1), through pixelPosition's orientation of each face.
vec3 openexr_face_dir(uint f, vec2 xy, float n) {
    float m = max(n - 1.0, 1.0);
    vec2 pif;
    if (f == 0u) pif = vec2(m - xy.y, xy.x);
    else if (f == 1u) pif = vec2(m - xy.y, m - xy.x);
    else if (f == 2u) pif = vec2(xy.x, m - xy.y);
    else if (f == 3u) pif = xy;
    else if (f == 4u) pif = vec2(m - xy.x, m - xy.y);
    else pif = vec2(xy.x, m - xy.y);
    vec2 q = n > 1.0 ? pif / m * 2.0 - 1.0 : vec2(0.0);
    if (f == 0u) return vec3(1.0, q.x, q.y);
    if (f == 1u) return vec3(-1.0, q.x, q.y);
    if (f == 2u) return vec3(q.x, 1.0, q.y);
    if (f == 3u) return vec3(q.x, -1.0, q.y);
    if (f == 4u) return vec3(q.x, q.y, 1.0);
    return vec3(q.x, q.y, -1.0);
}

void main() {
    vec2 st = v_uv;
    vec3 dir;
    uint target = pc.p.x;
    if (target == 1u) {
        dir = vulkan_face_dir(pc.p.y, st);
    } else if (target == 4u) {
        dir = openexr_face_dir(pc.p.y, st * pc.size.xy - 0.5, pc.size.x);
    } else if (target == 2u) {
        if (pc.p.w == 1u) {
            st = (st * pc.size.xy - 0.5) / max(pc.size.xy - 1.0, vec2(1.0));
        }
        float lon = 2.0 * ENV_PI * (0.5 - st.x);
        float theta = ENV_PI * st.y;
        dir = vec3(sin(theta) * sin(lon), cos(theta), sin(theta) * cos(lon));
    } else {
        vec2 xy = vec2(2.0 * st.x - 1.0, 1.0 - 2.0 * st.y);
        float d2 = dot(xy, xy);
        if (d2 > 1.0) {
            xy /= sqrt(d2);
            d2 = 1.0;
        }
        vec3 n = vec3(xy, -sqrt(max(1.0 - d2, 0.0)));
        vec3 e = vec3(0.0, 0.0, 1.0) - 2.0 * n.z * n;
        dir = vec3(e.x, e.y, -e.z);
    }
    out_color = vec4(env_lookup(dir), 1.0);
}
