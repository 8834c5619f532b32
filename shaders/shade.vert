#version 450
// The main shading pass: world-space position and normal, and the texture inputs, both
// perspective-correct and screen-space linear (noperspective), so a material can show the
// lecture's affine distortion beside the correct interpolation.
#include "common/frame.glsl"
#include "common/object.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_tangent;

layout(location = 0) out vec3 v_world;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec2 v_uv;
layout(location = 3) noperspective out vec2 v_uv_affine;
layout(location = 4) out vec3 v_object;
layout(location = 5) noperspective out vec3 v_object_affine;
layout(location = 6) out vec3 v_object_normal;
layout(location = 7) out vec4 v_object_tangent;

void main() {
    vec4 world = object.model * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(object.normal_matrix) * in_normal;
    v_uv = in_uv;
    v_uv_affine = in_uv;
    v_object = in_position;
    v_object_affine = in_position;
    v_object_normal = in_normal;
    v_object_tangent = in_tangent;
    gl_Position = frame.view_proj * world;
}
