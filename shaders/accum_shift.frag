#version 450
// One tap of an image filter done with the accumulation buffer: weight * the source texel
// `offset` whole pixels away (clamped to the edge), added by ONE/ONE blending (glAccum's ACCUM
// of a shifted copy). `alpha_only` draws the unshifted alpha alone, so the result keeps it.
layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(push_constant) uniform Tap {
    float weight;
    int alpha_only;
    ivec2 offset;
} t;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 size = textureSize(sampler2D(source, source_sampler), 0);
    ivec2 p = clamp(ivec2(gl_FragCoord.xy) + t.offset, ivec2(0), size - 1);
    vec4 c = texelFetch(sampler2D(source, source_sampler), p, 0);
    if (t.alpha_only != 0) {
        out_color = vec4(0.0, 0.0, 0.0, c.a);
    } else {
        out_color = vec4(t.weight * c.rgb, 0.0);
    }
}
