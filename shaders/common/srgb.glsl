// The exact sRGB transfer curve (mirrors src/image_io.rs srgb_encode), clamped to [0, 1].
vec3 srgb_encode(vec3 x) {
    vec3 c = clamp(x, 0.0, 1.0);
    vec3 lo = c * 12.92;
    vec3 hi = 1.0 + 1.055 * (pow(c, vec3(1.0 / 2.4)) - 1.0);
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}
