#version 450
// specialized: src/passes/shade/variant.rs defines every switch below as a number (0 or 1, or
// the kind), so each material and pass gets a module with only what it uses: a software
// rasteriser runs both sides of a branch on a uniform, and interpolates every input declared.
// check: MAPPING=0 MAPPING_RULE=0 AFFINE=0 TEXTURE=0 UNLIT=0 NUM_LIGHTS=0 POINT_LIGHTS=0 FOG_MODE=0 FOG_DEPTH=0 ALPHA_MODE=0 LOGIC_OP=0 REFLECT=0 BUMP=0 NORMAL_MAP=0 OIT=0 MIRRORED=0 WIDE=0 SHOW_UV=0 SHOW_ST=0 DEPTH_ONLY=0 ONE_SIDED=0 MINUS_BACKGROUND=0 FOOTPRINT=0 TRANSFORM=0 ENV_SUN=0 NATIVE_AFFINE=0
// check: MAPPING=3 MAPPING_RULE=2 AFFINE=1 TEXTURE=1 UNLIT=0 NUM_LIGHTS=8 POINT_LIGHTS=85 FOG_MODE=1 FOG_DEPTH=1 ALPHA_MODE=2 LOGIC_OP=1 REFLECT=2 BUMP=1 NORMAL_MAP=1 OIT=1 MIRRORED=1 WIDE=0 SHOW_UV=1 SHOW_ST=1 DEPTH_ONLY=1 ONE_SIDED=0 MINUS_BACKGROUND=1 FOOTPRINT=16 TRANSFORM=1 ENV_SUN=1 NATIVE_AFFINE=0
// check: MAPPING=3 MAPPING_RULE=2 AFFINE=1 TEXTURE=1 UNLIT=0 NUM_LIGHTS=8 POINT_LIGHTS=85 FOG_MODE=1 FOG_DEPTH=1 ALPHA_MODE=2 LOGIC_OP=1 REFLECT=2 BUMP=1 NORMAL_MAP=1 OIT=1 MIRRORED=1 WIDE=0 SHOW_UV=1 SHOW_ST=1 DEPTH_ONLY=1 ONE_SIDED=0 MINUS_BACKGROUND=1 FOOTPRINT=16 TRANSFORM=1 ENV_SUN=1 NATIVE_AFFINE=1
// check: MAPPING=4 MAPPING_RULE=3 AFFINE=0 TEXTURE=1 UNLIT=1 NUM_LIGHTS=1 POINT_LIGHTS=1 FOG_MODE=3 FOG_DEPTH=0 ALPHA_MODE=1 LOGIC_OP=0 REFLECT=5 BUMP=0 NORMAL_MAP=1 OIT=0 MIRRORED=0 WIDE=1 SHOW_UV=0 SHOW_ST=1 DEPTH_ONLY=0 ONE_SIDED=1 MINUS_BACKGROUND=1 FOOTPRINT=0 TRANSFORM=1 ENV_SUN=0 NATIVE_AFFINE=0
// check: MAPPING=2 MAPPING_RULE=2 AFFINE=0 TEXTURE=1 UNLIT=1 NUM_LIGHTS=0 POINT_LIGHTS=0 FOG_MODE=0 FOG_DEPTH=0 ALPHA_MODE=0 LOGIC_OP=0 REFLECT=0 BUMP=0 NORMAL_MAP=0 OIT=0 MIRRORED=0 WIDE=0 SHOW_UV=0 SHOW_ST=0 DEPTH_ONLY=0 ONE_SIDED=0 MINUS_BACKGROUND=0 FOOTPRINT=0 TRANSFORM=0 ENV_SUN=0 NATIVE_AFFINE=0
// check: MAPPING=1 MAPPING_RULE=3 AFFINE=0 TEXTURE=1 UNLIT=1 NUM_LIGHTS=0 POINT_LIGHTS=0 FOG_MODE=0 FOG_DEPTH=0 ALPHA_MODE=0 LOGIC_OP=0 REFLECT=0 BUMP=0 NORMAL_MAP=0 OIT=0 MIRRORED=0 WIDE=0 SHOW_UV=0 SHOW_ST=0 DEPTH_ONLY=0 ONE_SIDED=0 MINUS_BACKGROUND=0 FOOTPRINT=0 TRANSFORM=1 ENV_SUN=0 NATIVE_AFFINE=0
// check: MAPPING=0 MAPPING_RULE=0 AFFINE=0 TEXTURE=1 UNLIT=1 NUM_LIGHTS=0 POINT_LIGHTS=0 FOG_MODE=0 FOG_DEPTH=0 ALPHA_MODE=0 LOGIC_OP=0 REFLECT=0 BUMP=0 NORMAL_MAP=0 OIT=0 MIRRORED=0 WIDE=0 SHOW_UV=0 SHOW_ST=0 DEPTH_ONLY=0 ONE_SIDED=0 MINUS_BACKGROUND=0 FOOTPRINT=1 TRANSFORM=0 ENV_SUN=0 NATIVE_AFFINE=0
// Blinn-Phong shading with the scene's lights, textures through the material's mapping, and fog.
#include "common/frame.glsl"
#include "common/material.glsl"
#include "common/mapping.glsl"
#include "common/object.glsl"
#include "common/surface.glsl"
#include "common/srgb.glsl"
#include "common/range.glsl"
#if FOOTPRINT != 0
#include "common/footprint.glsl"
#endif
#if REFLECT != 0
// The one set-2 image this variant reads (a colour reflection reads none).
#if REFLECT == 4
#define ENV_LAYOUT 0
#else
#define ENV_LAYOUT REFLECT
#endif
#include "common/envmap.glsl"
#endif
#define VARYING in
#include "common/varyings.glsl"

#if DEPTH_ONLY == 0
layout(location = 0) out vec4 out_color;
#endif
#if OIT == 1
layout(location = 1) out float out_revealage;
#endif

// f = 1 keeps the surface colour, f = 0 is all fog (SCENE-FORMAT.md [fog]).
float fog_factor(vec3 world) {
#if FOG_DEPTH == 1
    float d = -(frame.view * vec4(world, 1.0)).z;
#else
    float d = distance(world, frame.camera_pos.xyz);
#endif
#if FOG_MODE == 1
    float f = (frame.fog_params.z - d) / (frame.fog_params.z - frame.fog_params.y);
#elif FOG_MODE == 2
    float f = exp(-frame.fog_params.x * d);
#else
    float x = frame.fog_params.x * d;
    float f = exp(-x * x);
#endif
    return clamp(f, 0.0, 1.0);
}

#if UNLIT == 0
// The Blinn-Phong sum over the scene's lights (bit i of POINT_LIGHTS: light i is a point light).
vec3 lights(vec3 base, vec3 n) {
    vec3 v = normalize(frame.camera_pos.xyz - v_world);
    vec3 color = frame.ambient.rgb * base;
    for (uint i = 0u; i < uint(NUM_LIGHTS); i++) {
        Light light = frame.lights[i];
        vec3 l;
        float falloff = 1.0;
        if (((uint(POINT_LIGHTS) >> i) & 1u) != 0u) {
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
    return color;
}
#endif

void main() {
    vec3 base = material.color.rgb;
    float alpha = material.color.a;
#if NEEDS_ST
#if NEEDS_UV && AFFINE == 1 && NATIVE_AFFINE == 1
    vec2 uv = v_uv_affine;
#elif NEEDS_UV && AFFINE == 1
    vec2 uv = v_uv_affine_w.xy / v_uv_affine_w.z;
#elif NEEDS_UV
    vec2 uv = v_uv;
#else
    vec2 uv = vec2(0.0);
#endif
#if NEEDS_OBJECT && AFFINE == 1 && NATIVE_AFFINE == 1
    vec3 p = v_object_affine;
#elif NEEDS_OBJECT && AFFINE == 1
    vec3 p = v_object_affine_w.xyz / v_object_affine_w.w;
#elif NEEDS_OBJECT
    vec3 p = v_object;
#else
    vec3 p = vec3(0.0);
#endif
#if NEEDS_OBJECT_NORMAL
    vec3 n_object = normalize(v_object_normal);
#else
    vec3 n_object = vec3(0.0, 0.0, 1.0);
#endif
    vec2 st;
    vec2 dx;
    vec2 dy;
    mapping_st(uint(MAPPING), uint(MAPPING_RULE), uv, p, n_object, st, dx, dy);
    // The material's texture transform (u, v) = L (s, t) + offset (the lecture's linear map);
    // the gradients change by L alone. The identity (and a scale alone) is exact: 0 * t adds 0.
#if TRANSFORM == 1
    mat2 linear = mat2(material.transform.xy, material.transform.zw);
    st = linear * st + material.mapping.xy;
    dx = linear * dx;
    dy = linear * dy;
#else
    // A scale alone (mapping_scale, or none): two multiplies instead of the affine map.
    vec2 scale = material.transform.xw;
    st *= scale;
    dx *= scale;
    dy *= scale;
#endif
#if TEXTURE == 1
#if FOOTPRINT != 0
    // Footprint filtering: the explicit gradients (the longitude mappings' are seam-free).
    vec4 tex = footprint_texture(base_texture, base_sampler, st, dx, dy);
#elif MAPPING == 2 || MAPPING == 3
    // Longitude mappings: explicit gradients, continuous across the seam.
    vec4 tex = textureGrad(sampler2D(base_texture, base_sampler), st, dx, dy);
#else
    // (s, t) is smooth: the implicit derivatives are the same, and llvmpipe's implicit-LOD path
    // costs a quarter less than textureGrad.
    vec4 tex = texture(sampler2D(base_texture, base_sampler), st);
#endif
    base *= tex.rgb;
    alpha *= tex.a;
#endif
#endif

#if DEPTH_ONLY == 1
    // An accumulation sample's depth pre-pass: a MASK material's alpha test, the same as below
    // (the same vertex shader and texture lookup), so the EQUAL-tested shading finds its depth.
    if (alpha < material.alpha.y) {
        discard;
    }
#else

    // The shading normal: the mesh's, perturbed by the bump or normal map, facing the eye.
#if NEEDS_NORMAL
    vec3 n = normalize(v_normal);
#else
    vec3 n = vec3(0.0, 0.0, 1.0);
#endif
#if BUMP == 1
    vec2 hd = height_derivatives(st, dx, dy, material.surface.x);
    n = normalize(mat3(object.normal_matrix) * bump_normal_object(p, n_object, hd.x, hd.y));
#endif
#if NORMAL_MAP == 1
#if FOOTPRINT != 0
    vec3 m = footprint_texture(normal_texture, normal_sampler, st, dx, dy).rgb;
#else
    vec3 m = textureGrad(sampler2D(normal_texture, normal_sampler), st, dx, dy).rgb;
#endif
    n = normal_map_world(n, v_object_tangent, m, material.surface.y);
#endif
#if ONE_SIDED == 0
    // Two-sided: light the side the eye sees (a mirrored view turns the winding over). A draw
    // that culls its back faces only has fragments facing the eye, so it skips this.
    if (gl_FrontFacing == (MIRRORED == 1)) {
        n = -n;
    }
#endif

#if UNLIT == 1
    vec3 color = base;
#else
    vec3 color = lights(base, n);
#endif
#if REFLECT != 0
    // Reflection: r = e - 2 (n . e) n; C = (1 - reflectivity) * shaded + reflectivity * env(r).
    float k = material.reflection.x;
#if REFLECT == 5
    vec3 reflection = env_flat_mirror_lookup(v_world);  // a flat mirror's own set
#else
    vec3 e = normalize(v_world - frame.camera_pos.xyz);
    vec3 reflection = env_lookup(e - 2.0 * dot(n, e) * n);
#endif
    color = (1.0 - k) * color + k * reflection;
#endif
#if FOG_MODE != 0
    float f = fog_factor(v_world);
    color = f * color + (1.0 - f) * frame.fog_color.rgb;
#endif
#if WIDE == 0
    // The target is 16-bit float (the shading target, a mirror's faces): clamp so no Inf is stored.
    color = clamp_half(color);
#endif
    out_color = vec4(color, alpha);
#if LOGIC_OP == 1
    // A logic-op material draws onto the stored bits: its source is what the PNG would store.
    out_color.rgb = srgb_encode(color);
#endif
    // glTF alpha modes: OPAQUE ignores alpha; MASK keeps alpha >= alphaCutoff fully opaque and
    // drops the rest. Last, so no derivative above is taken in a quad with a killed lane.
#if ALPHA_MODE == 1
    out_color.a = 1.0;
#elif ALPHA_MODE == 2
    if (alpha < material.alpha.y) {
        discard;
    }
    out_color.a = 1.0;
#endif
    // output.sample_clamp: each sample's colour at most this before it is accumulated.
    if (frame.counts.w != 0u) {
        out_color.rgb = min(out_color.rgb, vec3(uintBitsToFloat(frame.counts.w)));
    }
#if MINUS_BACKGROUND == 1
    // An accumulation sample added onto a sum that starts at samples x background: the pixels
    // no object covers keep the background with no full-screen draw per sample.
    out_color -= frame.background;
#endif
#if SHOW_UV == 1
#if NATIVE_AFFINE == 1
    out_color = vec4(v_uv, v_uv_affine.x, 2.0);  // test-only: Assets::show_uv
#else
    out_color = vec4(v_uv, v_uv_affine_w.x / v_uv_affine_w.z, 2.0);  // test-only: Assets::show_uv
#endif
#endif
#if SHOW_ST == 1 && NEEDS_ST
    out_color = vec4(st, 0.0, 3.0);  // test-only: RenderOptions::show_st
#endif
#if OIT == 1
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
#endif  // DEPTH_ONLY
}
