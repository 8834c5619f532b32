#version 450
// glAccum's RETURN: scale * (sum - less) at this pixel, clamped to +-limit, the output format's
// largest finite value (65504 for half floats), so a sum past it (a sharpened HDR sun) is stored
// as that, not as Inf. `less` is zero except for a view's refinement step, whose kept sum
// started at all samples x background (src/passes/resolve.rs).
layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(push_constant) uniform Resolve {
    vec4 scale;
    vec4 less;
    vec4 limit;
} r;

layout(location = 0) out vec4 out_color;

void main() {
    vec4 v = r.scale * (texelFetch(sampler2D(source, source_sampler), ivec2(gl_FragCoord.xy), 0) - r.less);
    out_color = clamp(v, -r.limit, r.limit);
}
