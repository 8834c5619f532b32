#version 450
// specialized: src/passes/shade/variant.rs (the same defines as shade.frag, which decide the varyings)
// check: MAPPING=0 MAPPING_RULE=0 AFFINE=0 TEXTURE=0 UNLIT=0 NUM_LIGHTS=0 POINT_LIGHTS=0 FOG_MODE=0 FOG_DEPTH=0 ALPHA_MODE=0 LOGIC_OP=0 REFLECT=0 BUMP=0 NORMAL_MAP=0 OIT=0 MIRRORED=0 WIDE=0 SHOW_UV=0 DEPTH_ONLY=0 NATIVE_AFFINE=0
// check: MAPPING=3 MAPPING_RULE=2 AFFINE=1 TEXTURE=1 UNLIT=0 NUM_LIGHTS=8 POINT_LIGHTS=85 FOG_MODE=1 FOG_DEPTH=1 ALPHA_MODE=2 LOGIC_OP=1 REFLECT=2 BUMP=1 NORMAL_MAP=1 OIT=1 MIRRORED=1 WIDE=0 SHOW_UV=1 DEPTH_ONLY=1 NATIVE_AFFINE=0
// check: MAPPING=3 MAPPING_RULE=2 AFFINE=1 TEXTURE=1 UNLIT=0 NUM_LIGHTS=8 POINT_LIGHTS=85 FOG_MODE=1 FOG_DEPTH=1 ALPHA_MODE=2 LOGIC_OP=1 REFLECT=2 BUMP=1 NORMAL_MAP=1 OIT=1 MIRRORED=1 WIDE=0 SHOW_UV=1 DEPTH_ONLY=1 NATIVE_AFFINE=1
// check: MAPPING=4 MAPPING_RULE=3 AFFINE=0 TEXTURE=1 UNLIT=1 NUM_LIGHTS=1 POINT_LIGHTS=1 FOG_MODE=3 FOG_DEPTH=0 ALPHA_MODE=1 LOGIC_OP=0 REFLECT=5 BUMP=0 NORMAL_MAP=1 OIT=0 MIRRORED=0 WIDE=1 SHOW_UV=0 DEPTH_ONLY=0 NATIVE_AFFINE=0
// The main shading pass: world-space position and normal, and the texture inputs the variant
// reads, perspective-correct or screen-space linear (noperspective: the lecture's affine
// distortion).
#include "common/frame.glsl"
#include "common/object.glsl"
#define VARYING out
#include "common/varyings.glsl"

layout(location = 0) in vec3 in_position;
#if NEEDS_NORMAL || NEEDS_OBJECT_NORMAL
layout(location = 1) in vec3 in_normal;
#endif
#if NEEDS_UV
layout(location = 2) in vec2 in_uv;
#endif
#if NORMAL_MAP == 1
layout(location = 3) in vec4 in_tangent;
#endif

void main() {
    vec4 world = object.model * vec4(in_position, 1.0);
    gl_Position = frame.view_proj * world;
#if NEEDS_WORLD
    v_world = world.xyz;
#endif
#if NEEDS_NORMAL
    v_normal = mat3(object.normal_matrix) * in_normal;
#endif
#if NEEDS_UV && (AFFINE == 0 || SHOW_UV == 1)
    v_uv = in_uv;
#endif
#if NEEDS_UV && (AFFINE == 1 || SHOW_UV == 1) && NATIVE_AFFINE == 1
    v_uv_affine = in_uv;
#elif NEEDS_UV && (AFFINE == 1 || SHOW_UV == 1)
    v_uv_affine_w = vec3(in_uv * gl_Position.w, gl_Position.w);
#endif
#if NEEDS_OBJECT && AFFINE == 0
    v_object = in_position;
#endif
#if NEEDS_OBJECT && AFFINE == 1 && NATIVE_AFFINE == 1
    v_object_affine = in_position;
#elif NEEDS_OBJECT && AFFINE == 1
    v_object_affine_w = vec4(in_position * gl_Position.w, gl_Position.w);
#endif
#if NEEDS_OBJECT_NORMAL
    v_object_normal = in_normal;
#endif
#if NORMAL_MAP == 1
    v_object_tangent = in_tangent;
#endif
}
