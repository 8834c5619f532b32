// Footprint filtering (filter.footprint = FOOTPRINT, the most taps): the lecture's area average
// over the pixel's footprint, as hardware footprint assembly does it. The gradients dx, dy map
// the pixel square to a parallelogram; the singular vectors of J = [dx dy] (in texels) give its
// major length M and minor length m (M m = |det J|: the rectangle they span has its area and
// second moments). n = ceil(M / m) trilinear taps, at most FOOTPRINT, evenly spaced along the
// major axis and equally weighted, each covering M/n by m: LOD log2(max(M/n, m)), the minor
// axis's until the cap. The sampler must be linear-mip-linear (validated).
// CPU twin: src/footprint.rs (keep the two alike).

vec4 footprint_texture(texture2D tex, sampler smp, vec2 st, vec2 dx, vec2 dy) {
    vec2 size = vec2(textureSize(sampler2D(tex, smp), 0));
    // Texel-space gradients, clamped: wider than 2^20 texels is any texture's last level, and
    // their squares stay finite.
    vec2 jx = clamp(dx * size, vec2(-1048576.0), vec2(1048576.0));
    vec2 jy = clamp(dy * size, vec2(-1048576.0), vec2(1048576.0));
    // J J^T = [a b; b d]: its eigenvalues are M^2 and m^2.
    float a = jx.x * jx.x + jy.x * jy.x;
    float b = jx.x * jx.y + jy.x * jy.y;
    float d = jx.y * jx.y + jy.y * jy.y;
    float major2 = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + b * b);
    float major = sqrt(major2);
    // m = |det J| / M, without the cancellation of the smaller eigenvalue at high ratios.
    float minor = major > 0.0 ? abs(jx.x * jy.y - jx.y * jy.x) / major : 0.0;
    // The major axis: an eigenvector of M^2, from the row of J J^T - M^2 that cannot vanish.
    vec2 axis = a >= d ? vec2(major2 - d, b) : vec2(b, major2 - a);
    float l = length(axis);
    axis = l > 0.0 ? axis / l : vec2(1.0, 0.0);
    // m = 0 (edge-on) takes the cap; zero gradients one tap.
    float cap = float(FOOTPRINT);
    float n = major > minor * cap ? cap : clamp(ceil(major / max(minor, 1e-30)), 1.0, cap);
    float lod = log2(max(max(major / n, minor), 1.0 / 65536.0));
    // One tap's length along the axis, in (s, t).
    vec2 step = axis * (major / n) / size;
    vec4 sum = vec4(0.0);
    for (int i = 0; i < FOOTPRINT; i++) {
        if (float(i) >= n) {
            break;
        }
        sum += textureLod(sampler2D(tex, smp), st + step * (float(i) + 0.5 - 0.5 * n), lod);
    }
    return sum / n;
}
