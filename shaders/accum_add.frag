#version 450
// The accumulation buffer without blending (devices that cannot blend into RGBA32F): the sum so
// far plus this sample, written to the other of two RGBA32F images, in the same fp32 add.
layout(set = 0, binding = 0) uniform texture2D sum_texture;
layout(set = 0, binding = 1) uniform texture2D sample_texture;
layout(set = 0, binding = 2) uniform sampler point_sampler;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    out_color = texelFetch(sampler2D(sum_texture, point_sampler), p, 0)
        + texelFetch(sampler2D(sample_texture, point_sampler), p, 0);
}
