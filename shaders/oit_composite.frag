#version 450
// Weighted blended OIT composite (McGuire and Bavoil 2013): the weighted average colour
// sum(C a w) / sum(a w), written with alpha = revealage r = prod(1 - a) and blended
// (ONE_MINUS_SRC_ALPHA, SRC_ALPHA) over the opaque colour: C = (1 - r) avg + r Cd, alpha
// kept; then (mode 1) alpha = 1 - r composited "over" the stored alpha: A = (1 - r) + r Ad.
layout(set = 0, binding = 0) uniform texture2D accum_texture;
layout(set = 0, binding = 1) uniform texture2D revealage_texture;
layout(set = 0, binding = 2) uniform sampler point_sampler;

layout(push_constant) uniform Mode {
    uint alpha;
} mode;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    float r = texelFetch(sampler2D(revealage_texture, point_sampler), p, 0).r;
    if (mode.alpha != 0u) {
        // Coverage only (the pipeline writes A alone). Nothing translucent here: r = 1, and
        // 1 * 0 + 1 * Ad would keep A exactly; skip the blend.
        if (r == 1.0) {
            discard;
        }
        out_color = vec4(0.0, 0.0, 0.0, 1.0 - r);
        return;
    }
    vec4 acc = texelFetch(sampler2D(accum_texture, point_sampler), p, 0);
    // Half floats overflow past 65504: keep the average finite (the paper's guard).
    if (isinf(max(max(abs(acc.r), abs(acc.g)), max(abs(acc.b), abs(acc.a))))) {
        acc.rgb = vec3(acc.a);
    }
    // Nothing translucent here: acc = 0, r = 1, and the blend keeps Cd exactly.
    out_color = vec4(acc.rgb / max(acc.a, 1e-5), r);
}
