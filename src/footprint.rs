//! Footprint filtering (`filter.footprint = N`): the CPU twin of
//! shaders/common/footprint.glsl, which the shading pass runs; keep the two alike. The tests
//! check the tap formula here and the renders against it.
//!
//! The screen-space gradients dx, dy (in texels) map the pixel square to a parallelogram.
//! Its axes are the singular vectors of J = [dx dy]: a major length M and a minor length m,
//! with M m = |det J| (the rectangle they span has the parallelogram's area and second
//! moments). The lookup is n trilinear taps evenly spaced along the major axis, equally
//! weighted (the lecture's area average), each covering M/n by m and so read at
//! LOD log2(max(M/n, m)): with n = ceil(M/m) the LOD comes from the minor axis, as hardware
//! footprint assembly does; n is capped at N, beyond which the taps blur along the major axis.

/// The most taps `filter.footprint` may ask for.
pub const MAX_TAPS: u32 = 16;

/// A texel-space gradient component beyond this is clamped: wider than 2^20 texels is the last
/// mip level of any texture, and the squares stay finite in f32.
pub const MAX_GRADIENT: f64 = 1048576.0;

/// The lowest LOD a tap is given (zero gradients: log2(0) would be -inf).
pub const MIN_LOD: f64 = -16.0;

/// One tap: its offset from the lookup's centre in texels, its LOD and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tap {
    pub offset: [f64; 2],
    pub lod: f64,
    pub weight: f64,
}

/// The major and minor lengths (texels) and the unit major axis of the footprint of texel-space
/// gradients `dx`, `dy`.
pub fn axes(dx: [f64; 2], dy: [f64; 2]) -> (f64, f64, [f64; 2]) {
    let c = |v: f64| v.clamp(-MAX_GRADIENT, MAX_GRADIENT);
    let (jx, jy) = (dx.map(c), dy.map(c));
    // J J^T = [a b; b d]: its eigenvalues are M^2 and m^2.
    let a = jx[0] * jx[0] + jy[0] * jy[0];
    let b = jx[0] * jx[1] + jy[0] * jy[1];
    let d = jx[1] * jx[1] + jy[1] * jy[1];
    let root = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let major2 = 0.5 * (a + d) + root;
    let major = major2.sqrt();
    // m = |det J| / M, without the cancellation of sqrt(M^2 - 2 root) at high ratios.
    let minor = if major > 0.0 {
        (jx[0] * jy[1] - jx[1] * jy[0]).abs() / major
    } else {
        0.0
    };
    // An eigenvector of M^2, from the row of J J^T - M^2 that cannot vanish.
    let axis = if a >= d {
        [major2 - d, b]
    } else {
        [b, major2 - a]
    };
    let l = axis[0].hypot(axis[1]);
    let axis = if l > 0.0 {
        [axis[0] / l, axis[1] / l]
    } else {
        [1.0, 0.0]
    };
    (major, minor, axis)
}

/// How many taps: ceil(M / m), at least 1, at most `cap` (m = 0, an edge-on footprint, takes
/// the cap; zero gradients one tap).
pub fn tap_count(major: f64, minor: f64, cap: u32) -> u32 {
    let cap = f64::from(cap.max(1));
    let n = if major > minor * cap {
        cap
    } else {
        (major / minor.max(1e-30)).ceil().clamp(1.0, cap)
    };
    n as u32
}

/// The taps of a lookup with texel-space gradients `dx`, `dy` and at most `cap` taps.
pub fn taps(dx: [f64; 2], dy: [f64; 2], cap: u32) -> Vec<Tap> {
    let (major, minor, axis) = axes(dx, dy);
    let n = tap_count(major, minor, cap);
    let nf = f64::from(n);
    let lod = (major / nf).max(minor).log2().max(MIN_LOD);
    (0..n)
        .map(|i| {
            let along = (f64::from(i) + 0.5 - 0.5 * nf) * major / nf;
            Tap {
                offset: [axis[0] * along, axis[1] * along],
                lod,
                weight: 1.0 / nf,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn an_axis_aligned_footprint_gets_a_tap_per_minor_length_at_the_minor_lod() {
        // 8 texels along s per pixel in x, 1 along t in y: 8 taps one texel apart, level 0.
        let t = taps([8.0, 0.0], [0.0, 1.0], 16);
        assert_eq!(t.len(), 8);
        for (i, tap) in t.iter().enumerate() {
            assert!(close(tap.offset[0], i as f64 - 3.5), "{tap:?}");
            assert!(close(tap.offset[1], 0.0), "{tap:?}");
            assert!(close(tap.lod, 0.0) && close(tap.weight, 0.125), "{tap:?}");
        }
    }

    #[test]
    fn the_cap_blurs_along_the_major_axis() {
        // Ratio 8 with 2 taps: each covers 4 texels (LOD 2), centred a quarter in from each end.
        let t = taps([0.0, 1.0], [8.0, 0.0], 2);
        assert_eq!(t.len(), 2);
        assert!(
            close(t[0].offset[0], -2.0) && close(t[1].offset[0], 2.0),
            "{t:?}"
        );
        assert!(t.iter().all(|p| close(p.lod, 2.0) && close(p.weight, 0.5)));
    }

    #[test]
    fn a_rotated_footprint_is_tapped_along_its_own_major_axis() {
        // Texture = diag(0.5, 4) R(30 deg) screen: whatever the rotation, the footprint is 4
        // texels along t and 0.5 across, though dx and dy each have both components.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let dx = [0.5 * c, 4.0 * s];
        let dy = [-0.5 * s, 4.0 * c];
        let (major, minor, axis) = axes(dx, dy);
        assert!(close(major, 4.0) && close(minor, 0.5), "{major} {minor}");
        assert!(close(axis[0], 0.0) && close(axis[1].abs(), 1.0), "{axis:?}");
        let t = taps(dx, dy, 16);
        assert_eq!(t.len(), 8);
        assert!(t
            .iter()
            .all(|p| close(p.lod, -1.0) && close(p.offset[0], 0.0)));
        let sum: f64 = t.iter().map(|p| p.weight).sum();
        assert!(close(sum, 1.0));
    }

    #[test]
    fn an_isotropic_footprint_is_one_trilinear_tap() {
        let t = taps([3.0, 0.0], [0.0, 3.0], 16);
        assert_eq!(t.len(), 1);
        assert!(close(t[0].lod, 3f64.log2()) && t[0].offset == [0.0, 0.0]);
    }

    #[test]
    fn degenerate_gradients_give_finite_taps() {
        // Zero gradients: one tap at the centre, the lowest LOD (magnification).
        let t = taps([0.0, 0.0], [0.0, 0.0], 16);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].lod, MIN_LOD);
        // Edge-on (dy = 0, m = 0), huge and infinite gradients: the cap, finite everything.
        for (dx, dy) in [
            ([5.0, 0.0], [0.0, 0.0]),
            ([1e30, 3.0], [2.0, 1e-30]),
            ([f64::INFINITY, 0.0], [0.0, 1.0]),
            ([1.0, 1.0], [1.0, 1.0]),
        ] {
            let t = taps(dx, dy, 16);
            assert_eq!(t.len(), 16, "{dx:?} {dy:?}");
            for p in &t {
                assert!(
                    p.lod.is_finite() && p.offset.iter().all(|o| o.is_finite()),
                    "{p:?}"
                );
            }
            assert!(t[0].lod <= (MAX_GRADIENT * 2f64.sqrt()).log2());
        }
    }
}
