#version 450
// scale * source texel at this pixel: glAccum's ACCUM and LOAD operand, and RETURN (the resolve).
layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(push_constant) uniform Scale {
    vec4 scale;
} s;

layout(location = 0) out vec4 out_color;

void main() {
    out_color = s.scale * texelFetch(sampler2D(source, source_sampler), ivec2(gl_FragCoord.xy), 0);
}
