// Environment-map lookups (set 2), shared by the shading pass, the background pass and the
// layout conversion pass. Directions are world directions (SCENE-FORMAT.md, DESIGN.md):
// - cube: Vulkan's cube-map face table (OpenEXR cube files are resampled into it on load);
// - lat-long: s = 1/2 - atan2(rx, rz)/(2 pi), t = acos(ry)/pi, OpenEXR's convention; for EXR
//   maps the positions run over pixel centres, x = s * (width - 1);
// - sphere: the lecture's formula in an eye space looking down world -Z (+Y up), with the image's
//   t running down: e = (rx, ry, -rz), m = |e - (0, 0, 1)|, s = ex/(2m) + 1/2, t = 1/2 - ey/(2m).
// Every lookup takes its gradients from the screen-space derivatives of the direction, so
// the sampler's mips follow the footprint; the lat-long seam takes the continuous branch.
//
// ENV_LAYOUT (a define of the includer) is the one layout the shader reads: 0 a constant
// colour, 1 cube, 2 lat-long, 3 sphere, 5 a flat mirror's image. Only that image is declared,
// so a set needs no placeholder in the slots this shader does not read. ENV_SUN = 1 adds the
// procedural sky's sun disc (env_sun) to every lookup; without the define there is none.
#ifndef ENV_SUN
#define ENV_SUN 0
#endif

layout(set = 2, binding = 0) uniform EnvUniforms {
    vec4 color;   // rgb: a constant colour; w: the environment's own layout (0 colour, 1 cube, 2 lat-long, 3 sphere)
    vec4 params;  // x: 1 when the lat-long map places directions on pixel centres (EXR);
                  // y: 1 in a flat mirror's own set (its pre-pass image in the 2D slot env_latlong)
    mat4 mirror_view_proj;  // a flat mirror's pre-pass view-projection
    vec4 sun;               // xyz: the unit direction towards the sun; w: its angular radius (radians)
    vec4 sun_radiance;      // rgb: sun_color * sun_intensity; w: 1 when there is a sun
} env;
#if ENV_LAYOUT == 1
layout(set = 2, binding = 1) uniform textureCube env_cube;
#elif ENV_LAYOUT == 2 || ENV_LAYOUT == 5
layout(set = 2, binding = 2) uniform texture2D env_latlong;
#elif ENV_LAYOUT == 3
layout(set = 2, binding = 3) uniform texture2D env_sphere;
#endif
layout(set = 2, binding = 4) uniform sampler env_wrap;   // repeat in s: the lat-long seam
layout(set = 2, binding = 5) uniform sampler env_clamp;  // cube and sphere maps

const float ENV_PI = 3.14159265358979;

// Lat-long (s, t) of a direction; finite at the poles (longitude 0 there, as OpenEXR).
vec2 env_latlong_st(vec3 r) {
    r = normalize(r);
    float s = (r.x == 0.0 && r.z == 0.0) ? 0.5 : 0.5 - atan(r.x, r.z) / (2.0 * ENV_PI);
    float t = acos(clamp(r.y, -1.0, 1.0)) / ENV_PI;
    return vec2(s, t);
}

// Sphere-map (s, t); straight back (m = 0) gives a point on the rim.
vec2 env_sphere_st(vec3 r) {
    vec3 e = normalize(vec3(r.x, r.y, -r.z));
    float m = sqrt(e.x * e.x + e.y * e.y + (e.z - 1.0) * (e.z - 1.0));
    if (m < 1e-7) {
        return vec2(1.0, 0.5);
    }
    return vec2(e.x / (2.0 * m) + 0.5, 0.5 - e.y / (2.0 * m));
}

#if ENV_LAYOUT == 2
vec4 env_latlong_lookup(vec3 r) {
    vec2 st = env_latlong_st(r);
    // The longitude jumps from 1 to 0 at the seam: take the gradient of whichever of s and
    // s shifted by half a turn is continuous here.
    float s_shift = fract(st.x + 0.5) - 0.5;
    vec2 g0 = vec2(dFdx(st.x), dFdy(st.x));
    vec2 g1 = vec2(dFdx(s_shift), dFdy(s_shift));
    vec2 gs = dot(g0, g0) <= dot(g1, g1) ? g0 : g1;
    vec2 dx = vec2(gs.x, dFdx(st.y));
    vec2 dy = vec2(gs.y, dFdy(st.y));
    if (env.params.x > 0.5) {
        vec2 size = vec2(textureSize(sampler2D(env_latlong, env_wrap), 0));
        vec2 k = (size - 1.0) / size;
        st = st * k + 0.5 / size;
        dx *= k;
        dy *= k;
    }
    return textureGrad(sampler2D(env_latlong, env_wrap), st, dx, dy);
}
#endif

#if ENV_LAYOUT == 3
vec4 env_sphere_lookup(vec3 r) {
    vec2 st = env_sphere_st(r);
    return textureGrad(sampler2D(env_sphere, env_clamp), st, dFdx(st), dFdy(st));
}
#endif

#if ENV_LAYOUT == 1
vec4 env_cube_lookup(vec3 r) {
    return textureGrad(samplerCube(env_cube, env_clamp), r, dFdx(r), dFdy(r));
}
#endif

#if ENV_SUN == 1
// The sky's sun disc, drawn here rather than baked into the map: a bright disc a few texels
// across, magnified over many pixels, shows the map's texel grid along its edge (bilinear
// filtering of an HDR step, then the display's clamp). The edge is box-filtered over one
// pixel's angular size w, so it is round and antialiased at any magnification.
vec3 env_sun(vec3 r) {
    vec3 d = normalize(r);
    // The angle to the sun as 2 asin(|d - s| / 2): exact near zero, where acos(d . s) loses
    // half its digits.
    float angle = 2.0 * asin(min(0.5 * length(d - env.sun.xyz), 1.0));
    // The pixel's angular size, from the direction (the angle's own gradient is undefined
    // at the disc's centre, which a small disc puts inside one pixel quad).
    float w = max(max(length(dFdx(d)), length(dFdy(d))), 1e-7);
    float radius = env.sun.w;
    float cover = clamp((radius - angle) / w + 0.5, 0.0, 1.0);
    if (radius < 0.5 * w) {
        // A disc smaller than a pixel: a ramp a pixel wide, sampled at pixel centres, would
        // lose or gain most of its light with where the sun falls among them. Its shape no
        // longer shows: cover with a square of its area, in pixels, placed where it is (the
        // offset from the pixel's centre through the direction's screen-space gradients), so
        // the pixels it overlaps share exactly its area.
        vec3 jx = dFdx(d);
        vec3 jy = dFdy(d);
        vec3 o = d - env.sun.xyz;
        vec2 at = vec2(dot(o, jx) / max(dot(jx, jx), 1e-30), dot(o, jy) / max(dot(jy, jy), 1e-30));
        float half_side = 0.5 * radius * sqrt(ENV_PI) / w;
        vec2 overlap = clamp(min(at + half_side, 0.5) - max(at - half_side, -0.5), 0.0, 1.0);
        cover = overlap.x * overlap.y;
    }
    return env.sun_radiance.rgb * cover;
}
#endif

// The map's own lookup in direction r, in this shader's ENV_LAYOUT.
vec3 env_map_lookup(vec3 r) {
#if ENV_LAYOUT == 1
    return env_cube_lookup(r).rgb;
#elif ENV_LAYOUT == 2
    return env_latlong_lookup(r).rgb;
#elif ENV_LAYOUT == 3
    return env_sphere_lookup(r).rgb;
#else
    // A constant colour keeps the range of the maps (RGBA16F uploads, clamped to 65504).
    return clamp(env.color.rgb, vec3(-65504.0), vec3(65504.0));
#endif
}

// The environment in direction r: the map, plus the sun where the sky has one (kept in the
// half-float range the maps hold).
vec3 env_lookup(vec3 r) {
#if ENV_SUN == 1
    return min(env_map_lookup(r) + env_sun(r), vec3(65504.0));
#else
    return env_map_lookup(r);
#endif
}

// A flat mirror's reflection: its pre-pass image (the camera mirrored in the plane) at the
// point's position in that camera's clip space; the pre-pass drew with the shading pass's
// y-flipped viewport, so ndc y = +1 is the image's row 0.
#if ENV_LAYOUT == 5
vec3 env_flat_mirror_lookup(vec3 world) {
    vec4 c = env.mirror_view_proj * vec4(world, 1.0);
    vec2 ndc = c.xy / c.w;
    return texture(sampler2D(env_latlong, env_clamp), vec2(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y)).rgb;
}
#endif
