#version 450
// Overlay: the lecture's write_block. Each texel of the block goes to output pixel at + (x, y)
// as the stored value of its file (sRGB textures re-encoded), combined with the pixel's bits
// by the pipeline's logic op (copy: a plain blit).
#include "common/srgb.glsl"

layout(set = 0, binding = 0) uniform texture2D block;
layout(set = 0, binding = 1) uniform sampler block_sampler;
layout(push_constant) uniform OverlayPush {
    ivec4 at;  // xy: the output pixel of texel (0, 0); z: 1 = the texture is sRGB (re-encode)
} overlay;

layout(location = 0) out vec4 out_bits;

void main() {
    ivec2 texel = ivec2(gl_FragCoord.xy) - overlay.at.xy;
    vec4 c = texelFetch(sampler2D(block, block_sampler), texel, 0);
    out_bits = overlay.at.z == 1 ? vec4(srgb_encode(c.rgb), c.a) : c;
}
