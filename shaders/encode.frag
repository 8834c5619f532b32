#version 450
// Encode: the linear shading target -> the 8-bit output's stored values (sRGB-encoded colour,
// linear alpha), written to an RGBA8_UNORM image, which rounds to nearest as the PNG writer does.
#include "common/srgb.glsl"

layout(set = 0, binding = 0) uniform texture2D source;
layout(set = 0, binding = 1) uniform sampler source_sampler;

layout(location = 0) out vec4 out_bits;

void main() {
    vec4 c = texelFetch(sampler2D(source, source_sampler), ivec2(gl_FragCoord.xy), 0);
    vec4 v = vec4(srgb_encode(c.rgb), clamp(c.a, 0.0, 1.0));
    // NaN -> 0, as the PNG writer does.
    out_bits = mix(v, vec4(0.0), isnan(v));
}
