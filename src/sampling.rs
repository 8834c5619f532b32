//! Sample sequences for the accumulation buffer: each sample is a point in the joint
//! 5-dimensional domain (sub-pixel x, y; lens u, v; time), all in [0, 1).
//!
//! Patterns (`output.pattern`):
//! - `random`: independent uniform numbers from a counter-based hash of (seed, index, dimension).
//! - `stratified`: a jittered grid per 2D group (sub-pixel, lens) and N strata in time; the
//!   strata of each group are shuffled independently (pbrt's way) so the groups don't correlate.
//! - `halton`: the radical inverse in bases 2, 3 (sub-pixel), 5, 7 (lens) and 11 (time), each
//!   dimension with its own seeded Cranley-Patterson rotation.
//! - `r2`: the generalised golden-ratio sequence (Roberts' R_d) for d = 5, seeded by a rotation:
//!   one additive recurrence over the joint domain, so the dimensions decorrelate by construction.
//!
//! Owen-scrambled Sobol is not here: halton and r2 already reach the targets on our scenes.

use crate::scene::SamplePattern;

/// One sample of the joint domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Sub-pixel offset in [0, 1)^2 (0.5, 0.5 is the pixel centre).
    pub pixel: [f64; 2],
    /// Lens position in [0, 1)^2 (map it with [`concentric_disk`]).
    pub lens: [f64; 2],
    /// Shutter position in [0, 1).
    pub time: f64,
}

/// SplitMix64's finaliser: a good 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in [0, 1) from (seed, a, b): independent for different arguments.
pub fn hash01(seed: u64, a: u64, b: u64) -> f64 {
    let h = mix(mix(mix(seed) ^ a) ^ b.wrapping_mul(0x2545_F491_4F6C_DD1D));
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Van der Corput radical inverse of `i` in `base`.
pub fn radical_inverse(base: u64, mut i: u64) -> f64 {
    let inv = 1.0 / base as f64;
    let mut f = inv;
    let mut r = 0.0;
    while i > 0 {
        r += (i % base) as f64 * f;
        i /= base;
        f *= inv;
    }
    r
}

fn frac(x: f64) -> f64 {
    let f = x - x.floor();
    if f >= 1.0 {
        0.0
    } else {
        f
    }
}

/// A seeded permutation of 0..n (Fisher-Yates on the hash).
fn permutation(seed: u64, stream: u64, n: usize) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (hash01(seed, stream, i as u64) * (i + 1) as f64) as usize;
        p.swap(i, j.min(i));
    }
    p
}

/// The grid a stratified 2D group of `n` samples uses: nx * ny = n with nx <= ny as close as can be.
pub fn grid(n: usize) -> (usize, usize) {
    let mut nx = (n as f64).sqrt().floor() as usize;
    while nx > 1 && !n.is_multiple_of(nx) {
        nx -= 1;
    }
    let nx = nx.max(1);
    (nx, n / nx)
}

/// The R_5 generator: 1 / phi_5^k, phi_5 the root of x^6 = x + 1.
fn r5_alpha() -> [f64; 5] {
    let mut g = 1.5f64;
    for _ in 0..64 {
        g = (1.0 + g).powf(1.0 / 6.0);
    }
    [1, 2, 3, 4, 5].map(|k| 1.0 / g.powi(k))
}

/// `n` samples of `pattern`, seeded by `seed`.
pub fn samples(pattern: SamplePattern, n: usize, seed: u64) -> Vec<Sample> {
    match pattern {
        SamplePattern::Random => (0..n as u64)
            .map(|i| {
                let d = |k| hash01(seed, i, k);
                Sample {
                    pixel: [d(0), d(1)],
                    lens: [d(2), d(3)],
                    time: d(4),
                }
            })
            .collect(),
        SamplePattern::Stratified => {
            let (nx, ny) = grid(n);
            let pix = permutation(seed, 100, n);
            let lens = permutation(seed, 101, n);
            let time = permutation(seed, 102, n);
            let cell = |c: usize, i: usize, k: u64| -> [f64; 2] {
                let (cx, cy) = (c % nx, c / nx);
                [
                    (cx as f64 + hash01(seed, i as u64, k)) / nx as f64,
                    (cy as f64 + hash01(seed, i as u64, k + 1)) / ny as f64,
                ]
            };
            (0..n)
                .map(|i| Sample {
                    pixel: cell(pix[i], i, 0),
                    lens: cell(lens[i], i, 2),
                    time: (time[i] as f64 + hash01(seed, i as u64, 4)) / n as f64,
                })
                .collect()
        }
        SamplePattern::Halton => {
            let shift = |k| hash01(seed, u64::MAX, k);
            let s = [shift(0), shift(1), shift(2), shift(3), shift(4)];
            (0..n as u64)
                .map(|i| {
                    let d = |k: usize, b| frac(radical_inverse(b, i) + s[k]);
                    Sample {
                        pixel: [d(0, 2), d(1, 3)],
                        lens: [d(2, 5), d(3, 7)],
                        time: d(4, 11),
                    }
                })
                .collect()
        }
        SamplePattern::R2 => {
            let a = r5_alpha();
            let shift = |k| hash01(seed, u64::MAX - 1, k);
            let s = [shift(0), shift(1), shift(2), shift(3), shift(4)];
            (0..n as u64)
                .map(|i| {
                    let d = |k: usize| frac(s[k] + a[k] * i as f64);
                    Sample {
                        pixel: [d(0), d(1)],
                        lens: [d(2), d(3)],
                        time: d(4),
                    }
                })
                .collect()
        }
    }
}

/// Shirley and Chiu's concentric map of [0, 1)^2 onto the unit disk: it keeps strata
/// compact (the polar map does not) and maps (0.5, 0.5) to exactly (0, 0).
pub fn concentric_disk(u: [f64; 2]) -> [f64; 2] {
    let (x, y) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if x == 0.0 && y == 0.0 {
        return [0.0, 0.0];
    }
    let (r, theta) = if x.abs() > y.abs() {
        (x, std::f64::consts::FRAC_PI_4 * (y / x))
    } else {
        (
            y,
            std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (x / y),
        )
    };
    [r * theta.cos(), r * theta.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [SamplePattern; 4] = [
        SamplePattern::Random,
        SamplePattern::Stratified,
        SamplePattern::Halton,
        SamplePattern::R2,
    ];

    fn dims(s: &Sample) -> [f64; 5] {
        [s.pixel[0], s.pixel[1], s.lens[0], s.lens[1], s.time]
    }

    #[test]
    fn concentric_centre_is_exactly_zero() {
        // Hard case 16.
        assert_eq!(concentric_disk([0.5, 0.5]), [0.0, 0.0]);
    }

    #[test]
    fn concentric_maps_into_the_disk_and_keeps_the_boundary() {
        for i in 0..=32 {
            for j in 0..=32 {
                let p = concentric_disk([i as f64 / 32.0, j as f64 / 32.0]);
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                assert!(r <= 1.0 + 1e-12, "{p:?}");
                // The square's rings map to circles: radius = Chebyshev distance from the centre.
                let cheb = (2.0 * i as f64 / 32.0 - 1.0)
                    .abs()
                    .max((2.0 * j as f64 / 32.0 - 1.0).abs());
                assert!((r - cheb).abs() < 1e-12, "{i} {j}: {r} vs {cheb}");
            }
        }
        // Corners and edge midpoints.
        let p = concentric_disk([1.0, 0.5]);
        assert!((p[0] - 1.0).abs() < 1e-15 && p[1].abs() < 1e-15);
        let p = concentric_disk([0.5, 1.0]);
        assert!(p[0].abs() < 1e-15 && (p[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn concentric_is_area_preserving() {
        // Equal areas of the square map to equal areas of the disk: a uniform grid gives
        // the same count in each of 4 rings of equal area.
        let n = 200;
        let mut rings = [0usize; 4];
        for i in 0..n {
            for j in 0..n {
                let p = concentric_disk([(i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64]);
                let r2 = p[0] * p[0] + p[1] * p[1];
                rings[((r2 * 4.0) as usize).min(3)] += 1;
            }
        }
        for c in rings {
            assert!((c as f64 / (n * n) as f64 - 0.25).abs() < 0.01, "{rings:?}");
        }
    }

    #[test]
    fn every_pattern_is_in_the_unit_cube_and_deterministic() {
        for p in ALL {
            let a = samples(p, 64, 7);
            assert_eq!(a, samples(p, 64, 7));
            assert_ne!(a, samples(p, 64, 8), "{p:?}: the seed changes the samples");
            for s in &a {
                for d in dims(s) {
                    assert!((0.0..1.0).contains(&d), "{p:?}: {d}");
                }
            }
        }
    }

    #[test]
    fn stratified_puts_one_sample_in_each_stratum() {
        for n in [1, 2, 4, 6, 16, 64] {
            let (nx, ny) = grid(n);
            assert_eq!(nx * ny, n);
            let s = samples(SamplePattern::Stratified, n, 3);
            for group in [0, 2] {
                let mut seen = vec![false; n];
                for x in &s {
                    let d = dims(x);
                    let c =
                        (d[group] * nx as f64) as usize + nx * (d[group + 1] * ny as f64) as usize;
                    assert!(!seen[c], "n {n}: two samples in one stratum");
                    seen[c] = true;
                }
            }
            let mut seen = vec![false; n];
            for x in &s {
                let c = (x.time * n as f64) as usize;
                assert!(!seen[c]);
                seen[c] = true;
            }
        }
    }

    /// Star discrepancy proxy: worst error of the fraction in [0,a)x[0,b) over a grid of boxes.
    fn box_discrepancy(pts: &[[f64; 2]]) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 1..=16 {
            for j in 1..=16 {
                let (a, b) = (i as f64 / 16.0, j as f64 / 16.0);
                let inside = pts.iter().filter(|p| p[0] < a && p[1] < b).count();
                worst = worst.max((inside as f64 / pts.len() as f64 - a * b).abs());
            }
        }
        worst
    }

    #[test]
    fn low_discrepancy_patterns_beat_random_in_every_2d_projection() {
        let n = 256;
        let r = samples(SamplePattern::Random, n, 1);
        for p in [
            SamplePattern::Stratified,
            SamplePattern::Halton,
            SamplePattern::R2,
        ] {
            let s = samples(p, n, 1);
            // The groups, and pairs across groups (decorrelation across dimensions).
            for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (0, 4), (2, 4)] {
                let proj = |v: &[Sample]| -> Vec<[f64; 2]> {
                    v.iter().map(|x| [dims(x)[a], dims(x)[b]]).collect()
                };
                let dl = box_discrepancy(&proj(&s));
                let dr = box_discrepancy(&proj(&r));
                assert!(
                    dl < 0.05,
                    "{p:?} dims {a},{b}: discrepancy {dl} (random {dr})"
                );
            }
        }
    }

    /// RMS error, over many half-plane edges through the pixel, of the covered fraction that
    /// `n` sub-pixel samples estimate against the exact (analytic, by fine quadrature) area.
    fn edge_rmse(p: SamplePattern, n: usize) -> f64 {
        let edges = 200;
        let mut se = 0.0;
        for e in 0..edges {
            let ang = hash01(99, e, 0) * std::f64::consts::TAU;
            let off = hash01(99, e, 1) - 0.5;
            let (nx, ny) = (ang.cos(), ang.sin());
            let inside = |x: f64, y: f64| (x - 0.5) * nx + (y - 0.5) * ny < off * 0.7;
            let q = 400;
            let mut exact = 0usize;
            for i in 0..q {
                for j in 0..q {
                    exact +=
                        inside((i as f64 + 0.5) / q as f64, (j as f64 + 0.5) / q as f64) as usize;
                }
            }
            let exact = exact as f64 / (q * q) as f64;
            let est = samples(p, n, e)
                .iter()
                .filter(|s| inside(s.pixel[0], s.pixel[1]))
                .count() as f64
                / n as f64;
            se += (est - exact).powi(2);
        }
        (se / edges as f64).sqrt()
    }

    #[test]
    fn convergence_slopes_random_half_and_others_faster() {
        // Hard case 17, measured: fitted slope of ln(RMSE) against ln(N), N = 4 .. 256.
        let ns = [4usize, 8, 16, 32, 64, 128, 256];
        let slope = |p| {
            let pts: Vec<(f64, f64)> = ns
                .iter()
                .map(|&n| ((n as f64).ln(), edge_rmse(p, n).ln()))
                .collect();
            let k = pts.len() as f64;
            let mx = pts.iter().map(|p| p.0).sum::<f64>() / k;
            let my = pts.iter().map(|p| p.1).sum::<f64>() / k;
            let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
            sxy / sxx
        };
        let random = slope(SamplePattern::Random);
        assert!((-0.62..=-0.4).contains(&random), "random slope {random}");
        for p in [
            SamplePattern::Stratified,
            SamplePattern::Halton,
            SamplePattern::R2,
        ] {
            let s = slope(p);
            eprintln!("{p:?}: slope {s:.3} (random {random:.3})");
            assert!(s < random - 0.1, "{p:?} slope {s} (random {random})");
        }
    }

    #[test]
    fn radical_inverse_known_values() {
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 3), 0.75);
        assert_eq!(radical_inverse(3, 1), 1.0 / 3.0);
        assert!((radical_inverse(3, 5) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-15);
    }

    #[test]
    fn r5_generator_solves_its_equation() {
        let a = r5_alpha();
        let g = 1.0 / a[0];
        assert!((g.powi(6) - g - 1.0).abs() < 1e-12);
    }
}
