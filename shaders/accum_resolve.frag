#version 450
// glAccum's RETURN: scale * (sum - less) at this pixel. `less` is zero except for a view's
// refinement step, whose kept sum started at all samples x background (src/passes/resolve.rs).
layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(push_constant) uniform Resolve {
    vec4 scale;
    vec4 less;
} r;

layout(location = 0) out vec4 out_color;

void main() {
    out_color = r.scale * (texelFetch(sampler2D(source, source_sampler), ivec2(gl_FragCoord.xy), 0) - r.less);
}
