// Surface detail: Blinn's bump mapping and tangent-space normal maps (SCENE-FORMAT.md bump, normal_map).
// Needs common/object.glsl (the normal matrix) and common/material.glsl.

// The screen-space derivatives (H_x, H_y) of H = scale * h(st): h's gradient in (s, t) by
// central differences one filter footprint (at least a texel) apart, chained with st's own
// screen derivatives. Differencing h itself per 2x2 quad would quantise it: 8-bit maps filter
// to 8-bit values on some devices (lavapipe), flat within a quad, stepping between quads.
vec2 height_derivatives(vec2 st, vec2 dx, vec2 dy, float scale) {
    vec2 size = vec2(textureSize(sampler2D(height_texture, height_sampler), 0));
    float footprint = max(length(dx * size), length(dy * size));
    vec2 e = max(footprint, 1.0) / size;
    float hs = textureGrad(sampler2D(height_texture, height_sampler), st + vec2(e.x, 0.0), dx, dy).r
             - textureGrad(sampler2D(height_texture, height_sampler), st - vec2(e.x, 0.0), dx, dy).r;
    float ht = textureGrad(sampler2D(height_texture, height_sampler), st + vec2(0.0, e.y), dx, dy).r
             - textureGrad(sampler2D(height_texture, height_sampler), st - vec2(0.0, e.y), dx, dy).r;
    vec2 g = scale * vec2(hs / (2.0 * e.x), ht / (2.0 * e.y));
    return vec2(dot(g, dx), dot(g, dy));
}

// Blinn's perturbed normal, in object space, for the surface p displaced to p' = p + H n with
// H = scale * h. With screen-space derivatives p_x, p_y and H_x, H_y (n's own change ignored):
//   p'_x x p'_y = p_x x p_y + H_x (n x p_y) + H_y (p_x x n)
// (the v term is p_x x n, not n x p_x: the lecture's slip). p_x x p_y = det n, det = n.(p_x x p_y);
// dividing by sign(det) keeps n' on n's side whichever way the screen axes run.
vec3 bump_normal_object(vec3 p, vec3 n, float hx, float hy) {
    vec3 px = dFdx(p);
    vec3 py = dFdy(p);
    vec3 r1 = cross(n, py);
    vec3 r2 = cross(px, n);
    float det = dot(px, cross(py, n));
    vec3 np = abs(det) * n + sign(det) * (hx * r1 + hy * r2);
    float l = length(np);
    return l > 1e-20 ? np / l : n;
}

// A finite orthonormal tangent for the unit normal n: t Gram-Schmidted against n, or any unit
// vector perpendicular to n where t is degenerate (zero-area UVs).
vec3 orthonormal_tangent(vec3 n, vec3 t) {
    vec3 o = t - n * dot(n, t);
    float l = length(o);
    if (l > 1e-6 && !isnan(l) && !isinf(l)) {
        return o / l;
    }
    vec3 a = abs(n.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    return normalize(cross(a, n));
}

// The world normal a tangent-space normal map texel m (in [0, 1]) gives, glTF's convention:
// m * 2 - 1 with +X along increasing s (the tangent) and +Y up in the image (decreasing t).
// The mesh's B = cross(N, T) * w points along increasing t (src/scene/mesh.rs), so +Y is -B.
// N goes through the normal matrix, T through the model matrix (it is a surface direction).
// scale multiplies the decoded x and y (glTF normalTexture.scale; 1 for scene materials).
vec3 normal_map_world(vec3 n_world, vec4 t_object, vec3 m, float scale) {
    vec3 n = normalize(n_world);
    vec3 t = orthonormal_tangent(n, mat3(object.model) * t_object.xyz);
    float w = t_object.w < 0.0 ? -1.0 : 1.0;
    vec3 b = cross(n, t) * w;
    vec3 c = (m * 2.0 - 1.0) * vec3(scale, scale, 1.0);
    vec3 r = t * c.x - b * c.y + n * c.z;
    float l = length(r);
    return l > 1e-20 ? r / l : n;
}
