#version 450
// specialized: ENV_LAYOUT is the environment's own layout, ENV_SUN whether it has a sun disc
// (src/passes/envset.rs).
// check: ENV_LAYOUT=0
// check: ENV_LAYOUT=1
// check: ENV_LAYOUT=2
// check: ENV_LAYOUT=3
// check: ENV_LAYOUT=1 ENV_SUN=1
// check: ENV_LAYOUT=2 ENV_SUN=1
// The environment as the background: the view ray through each pixel, reconstructed from the
// inverse view-projection (reversed Z: depth 1 is the near plane, 0 the far one).
#include "common/envmap.glsl"

layout(push_constant) uniform BackgroundPush {
    mat4 inv_view_proj;
} bg;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 out_color;

void main() {
    // The shading pass draws with a y-flipped viewport (NDC +y at the top); this pass does not.
    vec2 ndc = vec2(v_uv.x * 2.0 - 1.0, 1.0 - 2.0 * v_uv.y);
    vec4 near_p = bg.inv_view_proj * vec4(ndc, 1.0, 1.0);
    vec4 far_p = bg.inv_view_proj * vec4(ndc, 0.0, 1.0);
    vec3 dir = far_p.xyz / far_p.w - near_p.xyz / near_p.w;
    out_color = vec4(env_lookup(dir), 1.0);
}
