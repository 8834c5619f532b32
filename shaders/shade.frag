#version 450
// variants: REFLECT BUMP NORMAL_MAP GRAD OIT
// (build.rs compiles one module per subset; each material's pipeline uses its own.)
// Blinn-Phong shading with the scene's lights, textures through the material's mapping, and fog.
#include "common/frame.glsl"
#include "common/material.glsl"
#include "common/mapping.glsl"
#include "common/object.glsl"
#include "common/surface.glsl"
#include "common/srgb.glsl"
#include "common/range.glsl"
#ifdef REFLECT
#include "common/envmap.glsl"
#endif

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec2 v_uv;
layout(location = 3) noperspective in vec2 v_uv_affine;
layout(location = 4) in vec3 v_object;
layout(location = 5) noperspective in vec3 v_object_affine;
layout(location = 6) in vec3 v_object_normal;
layout(location = 7) in vec4 v_object_tangent;

layout(location = 0) out vec4 out_color;
#ifdef OIT
layout(location = 1) out float out_revealage;
#endif

// f = 1 keeps the surface colour, f = 0 is all fog (SCENE-FORMAT.md [fog]).
float fog_factor(vec3 world) {
    uint mode = uint(frame.fog_color.w);
    if (mode == 0u) {
        return 1.0;
    }
    float d = frame.fog_params.w > 0.5 ? -(frame.view * vec4(world, 1.0)).z : distance(world, frame.camera_pos.xyz);
    float density = frame.fog_params.x;
    float f;
    if (mode == 1u) {
        f = (frame.fog_params.z - d) / (frame.fog_params.z - frame.fog_params.y);
    } else if (mode == 2u) {
        f = exp(-density * d);
    } else {
        float x = density * d;
        f = exp(-x * x);
    }
    return clamp(f, 0.0, 1.0);
}

void main() {
    bool affine = material.mapping.w > 0.5;
    vec2 uv = affine ? v_uv_affine : v_uv;
    vec3 p = affine ? v_object_affine : v_object;
    vec2 st;
    vec2 dx;
    vec2 dy;
    mapping_st(uint(material.mapping.z), uv, p, normalize(v_object_normal), st, dx, dy);
    vec2 scale = material.mapping.xy;
#ifdef GRAD
    // Longitude mappings: explicit gradients, continuous across the seam.
    vec4 tex = textureGrad(sampler2D(base_texture, base_sampler), st * scale, dx * scale, dy * scale);
#else
    // (s, t) is smooth: the implicit derivatives are the same, and llvmpipe's implicit-LOD path
    // costs a quarter less than textureGrad.
    vec4 tex = texture(sampler2D(base_texture, base_sampler), st * scale);
#endif
    vec3 base = material.color.rgb * tex.rgb;
    float alpha = material.color.a * tex.a;

    // The shading normal: the mesh's, perturbed by the bump or normal map, facing the eye.
    vec3 n = normalize(v_normal);
#ifdef BUMP
    vec2 hd = height_derivatives(st * scale, dx * scale, dy * scale, material.surface.x);
    vec3 n_obj = bump_normal_object(p, normalize(v_object_normal), hd.x, hd.y);
    n = normalize(mat3(object.normal_matrix) * n_obj);
#endif
#ifdef NORMAL_MAP
    vec3 m = textureGrad(sampler2D(normal_texture, base_sampler), st * scale, dx * scale, dy * scale).rgb;
    n = normal_map_world(n, v_object_tangent, m, material.surface.y);
#endif
    if (!gl_FrontFacing != (frame.counts.y == 1u)) {
        n = -n;  // two-sided: light the side the eye sees (counts.y = 1: a mirrored view)
    }

    vec3 color;
    if (material.flags.x == 1u) {
        color = base;
    } else {
        vec3 v = normalize(frame.camera_pos.xyz - v_world);
        color = frame.ambient.rgb * base;
        for (uint i = 0u; i < frame.counts.x; i++) {
            Light light = frame.lights[i];
            vec3 l;
            float falloff = 1.0;
            if (light.position.w > 0.5) {
                vec3 to_light = light.position.xyz - v_world;
                float d2 = max(dot(to_light, to_light), 1e-12);
                l = to_light * inversesqrt(d2);
                falloff = 1.0 / d2;
            } else {
                l = -normalize(light.position.xyz);
            }
            vec3 h = normalize(l + v);
            float spec = pow(max(dot(n, h), 0.0), material.specular.w);
            color += light.color.rgb * falloff * (base * max(dot(n, l), 0.0) + material.specular.rgb * spec);
        }
    }
#ifdef REFLECT
    // Reflection: r = e - 2 (n . e) n; C = (1 - reflectivity) * shaded + reflectivity * env(r).
    uint lookup = uint(material.reflection.y);
    vec3 e = normalize(v_world - frame.camera_pos.xyz);
    vec3 r = e - 2.0 * dot(n, e) * n;
    float k = material.reflection.x;
    vec3 reflection;
    if (env.params.y > 0.5) {
        reflection = env_flat_mirror_lookup(v_world);  // a flat mirror's own set
    } else {
        reflection = env_lookup(lookup == 4u ? 0u : lookup, r);
    }
    color = (1.0 - k) * color + k * reflection;
#endif
    float f = fog_factor(v_world);
    color = f * color + (1.0 - f) * frame.fog_color.rgb;
    // The targets this pass writes (the shading target, a mirror's RGBA16F faces) are 16-bit
    // float unless frame.counts.z = 1 (a 32-bit float target): clamp so no Inf is stored.
    if (frame.counts.z != 1u) {
        color = clamp_half(color);
    }
    out_color = vec4(color, alpha);
    if (material.flags.w == 1u) {
        // A logic-op material draws onto the stored bits: its source is what the PNG would store.
        out_color.rgb = srgb_encode(color);
    }
    // glTF alpha modes: OPAQUE ignores alpha; MASK keeps alpha >= alphaCutoff fully opaque and
    // drops the rest. Last, so no derivative above is taken in a quad with a killed lane.
    uint alpha_mode = uint(material.alpha.x);
    if (alpha_mode == 1u) {
        out_color.a = 1.0;
    } else if (alpha_mode == 2u) {
        if (alpha < material.alpha.y) {
            discard;
        }
        out_color.a = 1.0;
    }
    if (material.surface.w == 1.0) {
        out_color = vec4(v_uv, v_uv_affine.x, 2.0);  // test-only: Assets::show_uv
    }
#ifdef OIT
    // Weighted blended OIT (McGuire and Bavoil 2013, weight eq. 7 of the view depth z, which
    // reversed Z leaves alone): add (C a, a) w with w = a clamp(10 / (1e-5 + (z/5)^2 +
    // (z/200)^6), 1e-2, 3e3); the revealage target multiplies by (1 - a).
    float a = out_color.a;
    float z = abs((frame.view * vec4(v_world, 1.0)).z);
    float w = a * clamp(10.0 / (1e-5 + pow(z / 5.0, 2.0) + pow(z / 200.0, 6.0)), 1e-2, 3e3);
    out_color = vec4(out_color.rgb * a, a) * w;
    // The accumulation target is RGBA16F: scale the whole (C a w, a w) so no channel exceeds
    // 65504, which keeps this fragment's colour (the composite divides rgb by a).
    float peak = max(max(out_color.r, out_color.g), max(out_color.b, out_color.a));
    if (peak > HALF_MAX) {
        out_color *= HALF_MAX / peak;
    }
    out_revealage = a;
#endif
}
