// The varyings between shade.vert and shade.frag, each declared only where the variant reads it
// (llvmpipe interpolates every input a fragment shader declares). The includer defines VARYING
// as `out` (vertex) or `in` (fragment); the variant's defines come from
// src/passes/shade/variant.rs.
#define NEEDS_ST (TEXTURE == 1 || BUMP == 1 || NORMAL_MAP == 1)
#define NEEDS_UV ((NEEDS_ST && MAPPING == 0) || SHOW_UV == 1)
#define NEEDS_OBJECT ((NEEDS_ST && MAPPING != 0) || BUMP == 1)
// MAPPING_RULE 2 (the actual normal) reads the object-space normal; the other rules only p.
#define NEEDS_OBJECT_NORMAL ((NEEDS_ST && MAPPING_RULE == 2) || BUMP == 1)
#define NEEDS_WORLD (UNLIT == 0 || REFLECT != 0 || FOG_MODE != 0 || OIT == 1)
#define NEEDS_NORMAL (UNLIT == 0 || REFLECT != 0 || NORMAL_MAP == 1)

#if NEEDS_WORLD
layout(location = 0) VARYING vec3 v_world;
#endif
#if NEEDS_NORMAL
layout(location = 1) VARYING vec3 v_normal;
#endif
#if NEEDS_UV && (AFFINE == 0 || SHOW_UV == 1)
layout(location = 2) VARYING vec2 v_uv;
#endif
// Affine (screen-space linear) varyings: a * w and w, interpolated perspective-correct and
// divided per fragment, which is exactly screen-space interpolation of a; `noperspective` itself
// (NATIVE_AFFINE = 1, SPECULA_NATIVE_NOPERSPECTIVE=1) is wrong on lavapipe once a triangle
// reaches well past the frame (docs/scene-format.md, materials[].interpolation).
#if NEEDS_UV && (AFFINE == 1 || SHOW_UV == 1) && NATIVE_AFFINE == 1
layout(location = 3) noperspective VARYING vec2 v_uv_affine;
#elif NEEDS_UV && (AFFINE == 1 || SHOW_UV == 1)
layout(location = 3) VARYING vec3 v_uv_affine_w;
#endif
#if NEEDS_OBJECT && AFFINE == 0
layout(location = 4) VARYING vec3 v_object;
#endif
#if NEEDS_OBJECT && AFFINE == 1 && NATIVE_AFFINE == 1
layout(location = 5) noperspective VARYING vec3 v_object_affine;
#elif NEEDS_OBJECT && AFFINE == 1
layout(location = 5) VARYING vec4 v_object_affine_w;
#endif
#if NEEDS_OBJECT_NORMAL
layout(location = 6) VARYING vec3 v_object_normal;
#endif
#if NORMAL_MAP == 1
layout(location = 7) VARYING vec4 v_object_tangent;
#endif
