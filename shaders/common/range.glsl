// The range rule (README, "HDR range"): a finite value stored in a 16-bit float image becomes
// at most that format's largest finite value, 65504, never Inf (Inf filters and blends to NaN).
const float HALF_MAX = 65504.0;

vec3 clamp_half(vec3 c) {
    return clamp(c, vec3(-HALF_MAX), vec3(HALF_MAX));
}
