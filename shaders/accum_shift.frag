#version 450
// One tap of an image filter done with the accumulation buffer: weight * the source texel
// `offset` whole pixels away (clamped to the edge), added by ONE/ONE blending (glAccum's ACCUM
// of a shifted copy). `alpha_only` draws the unshifted alpha alone, so the result keeps it.
// Each texel is clamped to +-bound = FLT_MAX / (2 sum |w|) first, so no product or partial sum
// overflows and a kernel with negative weights cannot meet +Inf - Inf (NaN): real content is
// orders of magnitude below it, where the clamp changes no bit (src/scene/image_filter.rs).
layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(push_constant) uniform Tap {
    float weight;
    int alpha_only;
    ivec2 offset;
    float bound;
} t;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 size = textureSize(sampler2D(source, source_sampler), 0);
    ivec2 p = clamp(ivec2(gl_FragCoord.xy) + t.offset, ivec2(0), size - 1);
    vec4 c = texelFetch(sampler2D(source, source_sampler), p, 0);
    if (t.alpha_only != 0) {
        out_color = vec4(0.0, 0.0, 0.0, c.a);
    } else {
        out_color = vec4(t.weight * clamp(c.rgb, vec3(-t.bound), vec3(t.bound)), 0.0);
    }
}
