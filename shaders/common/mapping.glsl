// Texture coordinates: the mesh's own (s, t), or one of the lecture's two-part mappings,
// made per fragment from the object-space position and normal (SCENE-FORMAT.md).

const float PI = 3.14159265358979;

// lon(p) in [0, 1): 0 towards -Z, 1/4 towards +X.
float longitude(vec3 p) {
    return fract(atan(p.x, -p.z) / (2.0 * PI) + 1.0);
}

// The cube's face mapping for the face of the largest component of n.
vec2 box_st(vec3 p, vec3 n) {
    vec3 a = abs(n);
    if (a.x >= a.y && a.x >= a.z) {
        return n.x > 0.0 ? vec2(1.0 - p.z, 1.0 - p.y) * 0.5 : vec2(1.0 + p.z, 1.0 - p.y) * 0.5;
    }
    if (a.y >= a.z) {
        return n.y > 0.0 ? vec2(1.0 + p.x, 1.0 + p.z) * 0.5 : vec2(1.0 + p.x, 1.0 - p.z) * 0.5;
    }
    return n.z > 0.0 ? vec2(1.0 + p.x, 1.0 - p.y) * 0.5 : vec2(1.0 - p.x, 1.0 - p.y) * 0.5;
}

// (s, t) for `kind` and its screen-space gradients. The longitude wraps from 1 to 0 at the
// seam; differencing it there would pick the smallest mip. Take the gradient of whichever of
// lon and lon shifted by a half turn is continuous at this pixel (Tarini's trick).
void mapping_st(uint kind, vec2 uv, vec3 p, vec3 n, out vec2 st, out vec2 dx, out vec2 dy) {
    if (kind == 0u) {
        st = uv;
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    if (kind == 1u) {
        st = vec2(1.0 + p.x, 1.0 - p.y) * 0.5;
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    if (kind == 4u) {
        st = box_st(p, n);
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    float s = longitude(p);
    float s_shift = fract(s + 0.5) - 0.5;
    float t = kind == 2u ? (1.0 - p.y) * 0.5 : acos(clamp(p.y / max(length(p), 1e-20), -1.0, 1.0)) / PI;
    st = vec2(s, t);
    vec2 g0 = vec2(dFdx(s), dFdy(s));
    vec2 g1 = vec2(dFdx(s_shift), dFdy(s_shift));
    vec2 gs = dot(g0, g0) <= dot(g1, g1) ? g0 : g1;
    dx = vec2(gs.x, dFdx(t));
    dy = vec2(gs.y, dFdy(t));
}
