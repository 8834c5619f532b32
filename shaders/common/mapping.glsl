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

// The second mapping's rules (MAPPING_RULE; README "The second mapping"): which point of the
// intermediate surface the point p of the actual one takes its (s, t) from (src/shading.rs RULE_*).
const uint RULE_INTERMEDIATE_NORMAL = 1u;  // the point whose normal line passes through p
const uint RULE_ACTUAL_NORMAL = 2u;        // where p's normal line meets the surface
const uint RULE_CENTRE = 3u;               // where the line from the centre through p meets it

// 1 / x where |x| >= 1e-6, falling linearly to 0 at x = 0 (a ray parallel to the plane it
// should meet): finite everywhere.
float safe_inverse(float x) {
    return x / max(x * x, 1e-12);
}

// The lambda of the point p + lambda d on the unit sphere |x| = 1 nearest p (both directions
// of the line); where the line misses, its point nearest the centre (continuous at the edge);
// 0 where d = 0. For the cylinder pass p and d with y = 0. With q = -(b + sign(b) sqrt(disc))
// the roots are q / a and c / q, and c / q is the smaller (and finite as a -> 0).
float unit_hit(vec3 p, vec3 d) {
    float a = dot(d, d);
    float b = dot(p, d);
    float c = dot(p, p) - 1.0;
    float disc = b * b - a * c;
    if (disc < 0.0) {
        return -b / a;  // a > 0: disc < 0 needs a c > b * b >= 0
    }
    float q = -(b + (b >= 0.0 ? sqrt(disc) : -sqrt(disc)));
    return q != 0.0 ? c / q : 0.0;
}

// (s, t) for `kind` and `rule` and their screen-space gradients. The longitude wraps from 1 to
// 0 at the seam; differencing it there would pick the smallest mip. Take the gradient of
// whichever of lon and lon shifted by a half turn is continuous at this pixel (Tarini's trick).
void mapping_st(uint kind, uint rule, vec2 uv, vec3 p, vec3 n, out vec2 st, out vec2 dx, out vec2 dy) {
    if (kind == 0u) {
        st = uv;
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    if (kind == 1u) {
        // The plane z = 1 (drop z: its own normal; a plane through the centre would meet every
        // line from the centre, and a sphere's every normal, at one point).
        vec3 m = p;
        if (rule == RULE_ACTUAL_NORMAL) {
            m = p + (1.0 - p.z) * safe_inverse(n.z) * n;
        } else if (rule == RULE_CENTRE) {
            m = p * safe_inverse(p.z);
        }
        st = vec2(1.0 + m.x, 1.0 - m.y) * 0.5;
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    if (kind == 4u) {
        // The face of the largest component of n (actual normal) or of p (its own normals:
        // p is projected along the face's axis; from the centre: p scaled onto the face).
        if (rule == RULE_ACTUAL_NORMAL) {
            st = box_st(p, n);
        } else if (rule == RULE_CENTRE) {
            vec3 a = abs(p);
            st = box_st(p / max(max(a.x, max(a.y, a.z)), 1e-20), p);
        } else {
            st = box_st(p, p);
        }
        dx = dFdx(st);
        dy = dFdy(st);
        return;
    }
    // The cylinder and the sphere of radius 1 about the Y axis: m is the point (s, t) are read at.
    vec3 m = p;
    if (rule == RULE_ACTUAL_NORMAL) {
        float lambda = kind == 2u ? unit_hit(vec3(p.x, 0.0, p.z), vec3(n.x, 0.0, n.z)) : unit_hit(p, n);
        m = p + lambda * n;
    }
    float s = longitude(m);
    float s_shift = fract(s + 0.5) - 0.5;
    float t;
    if (kind == 2u) {
        // The cylinder's own normals are horizontal: t = (1 - y) / 2 at p itself; from the
        // centre the line through p meets it at height y / |p.xz|.
        float y = rule == RULE_CENTRE ? m.y / max(length(m.xz), 1e-6) : m.y;
        t = (1.0 - y) * 0.5;
    } else {
        // The sphere's normals are its centre's rays: both rules are the centre's.
        t = acos(clamp(m.y / max(length(m), 1e-20), -1.0, 1.0)) / PI;
    }
    st = vec2(s, t);
    vec2 g0 = vec2(dFdx(s), dFdy(s));
    vec2 g1 = vec2(dFdx(s_shift), dFdy(s_shift));
    vec2 gs = dot(g0, g0) <= dot(g1, g1) ? g0 : g1;
    dx = vec2(gs.x, dFdx(t));
    dy = vec2(gs.y, dFdy(t));
}
