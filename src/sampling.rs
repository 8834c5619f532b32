//! Sample sequences for the accumulation buffer: each sample is a point in the joint
//! 5-dimensional domain (sub-pixel x, y; lens u, v; time), all in [0, 1).
//!
//! Patterns (`output.pattern`):
//! - `random`: independent uniform numbers from a counter-based hash of (seed, index, dimension).
//! - `stratified`: a jittered grid per 2D group (sub-pixel, lens) and N strata in time; the
//!   strata of each group are shuffled independently (pbrt's way) so the groups don't correlate.
//! - `halton`: the radical inverse in bases 2, 3 (sub-pixel), 5, 7 (lens) and 11 (time), each
//!   dimension with its own seeded Cranley-Patterson rotation.
//! - `r2`: Roberts' generalised golden-ratio sequence R_5 over the joint domain, seeded by a
//!   rotation, except where only one 2D group varies (antialiasing alone, or a lens alone): R_2
//!   there, since R_5's pair projections are near-lattices (the sub-pixel pair converged no
//!   better than random past 64 samples).
//! - `sobol`: Sobol' points over the dimensions the scene varies, each dimension Owen-scrambled
//!   by a hash (Burley, "Practical Hash-based Owen Scrambling", JCGT 2020): one joint sequence,
//!   its first dimensions given to the varying groups in the order sub-pixel, lens, time, so the
//!   (0, 2)-sequence pair goes to whichever 2D group varies first. See [`samples_varying`].
//! - `fibonacci`: `sobol` for the sub-pixel offset and time, the lens on a Fibonacci (Vogel)
//!   spiral over the disk, one sample in each of n rings of equal area, turned by the golden
//!   angle, seeded by a turn and a mirror; without a lens it is `sobol`, sample for sample.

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

/// Roberts' R_d generator: 1 / phi_d^k for k = 1..d, phi_d the root of x^(d+1) = x + 1
/// (d = 1: the golden ratio; d = 2: the plastic constant).
fn rd_alpha(d: usize) -> Vec<f64> {
    let mut g = 1.5f64;
    for _ in 0..64 {
        g = (1.0 + g).powf(1.0 / (d as f64 + 1.0));
    }
    (1..=d as i32).map(|k| 1.0 / g.powi(k)).collect()
}

/// Sobol' direction numbers (Joe and Kuo's primitive polynomials and initial m_k) for
/// dimensions 1 to 4, as (degree s, coefficients a, m_1..m_s); dimension 0 is the van der
/// Corput sequence in base 2.
const SOBOL_POLYS: [(u32, u32, [u32; 3]); 4] = [
    (1, 0, [1, 0, 0]),
    (2, 1, [1, 3, 0]),
    (3, 1, [1, 3, 1]),
    (3, 2, [1, 1, 1]),
];

/// The 32 direction numbers v_k (as 0.32 fixed point) of Sobol' dimension `d` (0..5).
pub fn sobol_directions(d: usize) -> [u32; 32] {
    let mut v = [0u32; 32];
    if d == 0 {
        for (k, x) in v.iter_mut().enumerate() {
            *x = 1u32 << (31 - k);
        }
        return v;
    }
    let (s, a, m) = SOBOL_POLYS[d - 1];
    let s = s as usize;
    for k in 0..32 {
        v[k] = if k < s {
            m[k] << (31 - k)
        } else {
            // v_k = a_1 v_{k-1} ^ ... ^ a_{s-1} v_{k-s+1} ^ v_{k-s} ^ (v_{k-s} >> s)
            let mut x = v[k - s] ^ (v[k - s] >> s);
            for j in 1..s {
                if (a >> (s - 1 - j)) & 1 == 1 {
                    x ^= v[k - j];
                }
            }
            x
        };
    }
    v
}

/// Point `i` of Sobol' dimension `d` as 0.32 fixed point (the XOR of the direction numbers of
/// i's set bits).
pub fn sobol_u32(dirs: &[u32; 32], mut i: u32) -> u32 {
    let mut x = 0;
    let mut k = 0;
    while i != 0 {
        if i & 1 == 1 {
            x ^= dirs[k];
        }
        i >>= 1;
        k += 1;
    }
    x
}

/// Hash-based Owen scrambling of a 0.32 fixed-point value (Burley 2020, after Laine and
/// Karras): on the bit-reversed value every step lets a bit change only the bits above it
/// (adding the seed; XOR with a product by an even constant), so in the value's own order
/// each digit is flipped by a hash of the digits before it: a nested uniform scramble, which
/// keeps every (t, m, s)-net property of the points it scrambles.
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    let mut v = x.reverse_bits();
    v = v.wrapping_add(seed);
    v ^= v.wrapping_mul(0x6c50_b47c);
    v ^= v.wrapping_mul(0xb82f_1e52);
    v ^= v.wrapping_mul(0xc7af_e638);
    v ^= v.wrapping_mul(0x8d22_f6e6);
    v.reverse_bits()
}

fn unit(x: u32) -> f64 {
    x as f64 * (1.0 / 4_294_967_296.0)
}

/// `n` samples of `pattern`, seeded by `seed`, for a scene that varies every dimension.
pub fn samples(pattern: SamplePattern, n: usize, seed: u64) -> Vec<Sample> {
    samples_varying(pattern, n, seed, [true; 3])
}

/// `n` samples of `pattern`, seeded by `seed`, for a scene that varies the groups `varying`
/// (sub-pixel, lens, time). `sobol` and `r2` use it: they give their leading dimensions to
/// the groups that vary (the others read further dimensions, unused), and `fibonacci` gives
/// the lens its own set only where the lens varies; with every group varying they are
/// [`samples`]. The other patterns are the same whatever varies.
pub fn samples_varying(
    pattern: SamplePattern,
    n: usize,
    seed: u64,
    varying: [bool; 3],
) -> Vec<Sample> {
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
            // One R_5 over the joint domain, except where a single 2D group varies (the
            // sub-pixel offset alone, or the lens alone): R_5's 2D projections are near-lattices
            // (the sub-pixel pair converged no better than random from 64 to 256 samples on
            // scenes/antialias.toml), and R_2 is that group's own sequence. With three or more
            // dimensions R_5 stays: on scenes/motion_blur.toml it measured better than R_3
            // (RMSE 0.0070 against 0.0095 at 32 samples, mean of 5 seeds).
            let groups: [&[usize]; 3] = [&[0, 1], &[2, 3], &[4]];
            let d = (0..3)
                .filter(|&g| varying[g])
                .map(|g| groups[g].len())
                .sum::<usize>();
            let mut a = [0.0; 5];
            a.copy_from_slice(&rd_alpha(5));
            if d == 2 {
                let g = (0..3).find(|&g| varying[g]).expect("d = 2");
                let a2 = rd_alpha(2);
                for (j, &k) in groups[g].iter().enumerate() {
                    a[k] = a2[j];
                }
            }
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
        SamplePattern::Fibonacci => {
            // The sub-pixel offset and time as `sobol` gives them with no lens (Sobol'
            // dimensions 0 and 1, then 2); the lens on a Fibonacci (Vogel) spiral: sample i at
            // radius sqrt((i + u) / n), one in each of the disk's n rings of equal area, turned
            // by the golden angle from the one before, the whole spiral turned and mirrored by
            // the seed (so its error has no preferred orientation or handedness). The lens
            // value is the spiral point through the inverse of the concentric map, so the
            // camera's `concentric_disk` puts it exactly there.
            let mut s = samples_varying(
                SamplePattern::Sobol,
                n,
                seed,
                [varying[0], false, varying[2]],
            );
            if varying[1] {
                let h = |k| hash01(seed, u64::MAX - 2, k);
                let (u, turn, mirror) = (h(0), h(1), h(2) < 0.5);
                for (i, x) in s.iter_mut().enumerate() {
                    let r = ((i as f64 + u) / n as f64).sqrt();
                    let a = std::f64::consts::TAU * frac(i as f64 * GOLDEN_TURN + turn);
                    let (sin, cos) = a.sin_cos();
                    x.lens = concentric_inverse([r * cos, if mirror { -r * sin } else { r * sin }]);
                }
            }
            s
        }
        SamplePattern::Sobol => {
            // Sobol' dimension of each of the five sample dimensions: the varying groups first,
            // in the order sub-pixel, lens, time, so the (0, 2)-sequence pair (dimensions 0, 1)
            // goes to the first 2D group that varies. (Lens first measured worse on
            // scenes/defocus_edge.toml: 93 samples to random's 256-sample error, against 78.)
            let mut order = [0usize; 5];
            let mut next = 0;
            for pass in [true, false] {
                for (group, dims) in [(0, &[0usize, 1][..]), (1, &[2, 3]), (2, &[4])] {
                    if varying[group] == pass {
                        for &d in dims {
                            order[d] = next;
                            next += 1;
                        }
                    }
                }
            }
            let dirs: Vec<[u32; 32]> = order.iter().map(|&d| sobol_directions(d)).collect();
            let seeds: Vec<u32> = (0..5)
                .map(|k| (mix(seed ^ mix(0x50b0_1000 + k)) >> 32) as u32)
                .collect();
            (0..n as u32)
                .map(|i| {
                    let d = |k: usize| unit(owen_scramble(sobol_u32(&dirs[k], i), seeds[k]));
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

/// The golden angle as a fraction of a turn, 1 - 1/phi = (3 - sqrt 5) / 2: the `fibonacci`
/// lens spiral's step.
const GOLDEN_TURN: f64 = 0.381_966_011_250_105_1;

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

/// The inverse of [`concentric_disk`]: the point of [0, 1)^2 that it maps to `p` (|p| < 1).
pub fn concentric_inverse(p: [f64; 2]) -> [f64; 2] {
    let (x, y) = (p[0], p[1]);
    let r = x.hypot(y);
    let q = std::f64::consts::FRAC_PI_4;
    let (a, b) = if r == 0.0 {
        (0.0, 0.0)
    } else if x.abs() >= y.abs() {
        // concentric_disk: (r cos t, r sin t) with r = a, t = (pi/4) (b / a), |t| <= pi/4.
        let a = x.signum() * r;
        (a, a * (y / x).atan() / q)
    } else {
        // r = b, t = pi/2 - (pi/4) (a / b), t in [pi/4, 3pi/4] for the point (x, y) / b.
        let b = y.signum() * r;
        let t = (y / b).atan2(x / b);
        (b * (2.0 - t / q), b)
    };
    let unit = |v: f64| ((v + 1.0) * 0.5).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
    [unit(a), unit(b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [SamplePattern; 6] = [
        SamplePattern::Random,
        SamplePattern::Stratified,
        SamplePattern::Halton,
        SamplePattern::R2,
        SamplePattern::Sobol,
        SamplePattern::Fibonacci,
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
            SamplePattern::Sobol,
            SamplePattern::Fibonacci,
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
        edge_rmse_varying(p, n, [true; 3])
    }

    fn edge_rmse_varying(p: SamplePattern, n: usize, varying: [bool; 3]) -> f64 {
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
            let est = samples_varying(p, n, e, varying)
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
            SamplePattern::Sobol,
        ] {
            let s = slope(p);
            eprintln!("{p:?}: slope {s:.3} (random {random:.3})");
            assert!(s < random - 0.1, "{p:?} slope {s} (random {random})");
        }
    }

    #[test]
    fn r2_keeps_converging_past_64_samples_on_antialiasing_alone() {
        // R_5's sub-pixel projection (every dimension varying) against R_2 (antialiasing
        // alone): from 64 to 256 samples the error of R_2 falls well below half.
        let pix = [true, false, false];
        let (r5_64, r5_256) = (
            edge_rmse(SamplePattern::R2, 64),
            edge_rmse(SamplePattern::R2, 256),
        );
        let (r2_64, r2_256) = (
            edge_rmse_varying(SamplePattern::R2, 64, pix),
            edge_rmse_varying(SamplePattern::R2, 256, pix),
        );
        eprintln!("R5 projection: {r5_64:.5} -> {r5_256:.5}; R2: {r2_64:.5} -> {r2_256:.5}");
        assert!(r2_256 < 0.4 * r2_64, "R2 {r2_64} -> {r2_256}");
        assert!(r2_256 < r5_256, "R2 {r2_256} vs R5 {r5_256}");
    }

    #[test]
    fn concentric_inverse_undoes_the_concentric_map() {
        for i in 0..=64 {
            for j in 0..=64 {
                let u = [i as f64 / 64.0, j as f64 / 64.0].map(|v| v.min(1.0 - 1e-9));
                let p = concentric_disk(u);
                let back = concentric_inverse(p);
                assert!(back.iter().all(|v| (0.0..1.0).contains(v)), "{back:?}");
                let q = concentric_disk(back);
                assert!(
                    (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                    "{u:?}"
                );
                if i % 32 != 0 || j % 32 != 0 {
                    assert!(
                        (u[0] - back[0]).abs() < 1e-9 && (u[1] - back[1]).abs() < 1e-9,
                        "{u:?} -> {back:?}"
                    );
                }
            }
        }
        assert_eq!(concentric_inverse([0.0, 0.0]), [0.5, 0.5]);
    }

    #[test]
    fn fibonacci_is_sobol_but_for_the_lens() {
        // No lens: sobol's samples, whatever else varies.
        for v in [
            [true, false, false],
            [true, false, true],
            [false, false, true],
        ] {
            assert_eq!(
                samples_varying(SamplePattern::Fibonacci, 40, 9, v),
                samples_varying(SamplePattern::Sobol, 40, 9, v)
            );
        }
        // With a lens: the sub-pixel offset and time are sobol's without a lens.
        for v in [[true, true, false], [true, true, true]] {
            let f = samples_varying(SamplePattern::Fibonacci, 40, 9, v);
            let s = samples_varying(SamplePattern::Sobol, 40, 9, [v[0], false, v[2]]);
            for (a, b) in f.iter().zip(&s) {
                assert_eq!((a.pixel, a.time), (b.pixel, b.time));
            }
        }
    }

    #[test]
    fn fibonacci_lens_is_a_golden_spiral_one_sample_in_each_ring() {
        let golden = std::f64::consts::TAU * GOLDEN_TURN;
        for (n, seed) in [(1, 0), (7, 1), (64, 2), (256, 3), (100, 4)] {
            let s = samples_varying(SamplePattern::Fibonacci, n, seed, [true, true, false]);
            let p: Vec<[f64; 2]> = s.iter().map(|x| concentric_disk(x.lens)).collect();
            // Sample i in ring i of n rings of equal area: r^2 in [i/n, (i+1)/n).
            for (i, q) in p.iter().enumerate() {
                let ring = ((q[0] * q[0] + q[1] * q[1]) * n as f64 + 1e-9).floor() as usize;
                assert_eq!(ring, i, "n {n}: sample {i} in ring {ring}");
            }
            // Each one turned from the one before by the golden angle, the same way round.
            let turns: Vec<f64> = p
                .windows(2)
                .map(|w| {
                    (w[1][1].atan2(w[1][0]) - w[0][1].atan2(w[0][0]))
                        .rem_euclid(std::f64::consts::TAU)
                })
                .collect();
            for t in &turns {
                let d = (t - golden)
                    .abs()
                    .min((t - (std::f64::consts::TAU - golden)).abs());
                assert!(d < 1e-9, "n {n}: turn {t}");
                assert!(((t - turns[0]).abs()) < 1e-9, "n {n}: one handedness");
            }
        }
        // The seed turns and mirrors the spiral: both handednesses over a few seeds.
        let hands: Vec<bool> = (0..16)
            .map(|seed| {
                let s = samples_varying(SamplePattern::Fibonacci, 2, seed, [true, true, false]);
                let p: Vec<[f64; 2]> = s.iter().map(|x| concentric_disk(x.lens)).collect();
                (p[1][1].atan2(p[1][0]) - p[0][1].atan2(p[0][0])).rem_euclid(std::f64::consts::TAU)
                    < std::f64::consts::PI
            })
            .collect();
        assert!(hands.contains(&true) && hands.contains(&false), "{hands:?}");
    }

    #[test]
    fn radical_inverse_known_values() {
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 3), 0.75);
        assert_eq!(radical_inverse(3, 1), 1.0 / 3.0);
        assert!((radical_inverse(3, 5) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-15);
    }

    #[test]
    fn rd_generators_solve_their_equations() {
        for d in 1..=5 {
            let a = rd_alpha(d);
            let g = 1.0 / a[0];
            assert!((g.powi(d as i32 + 1) - g - 1.0).abs() < 1e-12, "d {d}");
            for k in 1..d {
                assert!((a[k] - a[0].powi(k as i32 + 1)).abs() < 1e-14);
            }
        }
        // The golden ratio's conjugate and the plastic constant.
        assert!((rd_alpha(1)[0] - 0.618_033_988_749_894_8).abs() < 1e-15);
        assert!((1.0 / rd_alpha(2)[0] - 1.324_717_957_244_746).abs() < 1e-14);
    }

    #[test]
    fn r2_over_every_dimension_is_the_r5_sequence_and_over_two_the_r2() {
        // All five vary: one R_5 (as before this change: existing r2 renders are unchanged).
        let g5 = rd_alpha(5);
        let s = samples(SamplePattern::R2, 8, 3);
        let s0 = s[0];
        for (i, x) in s.iter().enumerate() {
            let want = frac(s0.time + g5[4] * i as f64);
            assert!((x.time - want).abs() < 1e-12);
        }
        // Sub-pixel and time (scenes/motion_blur.toml): the same R_5 samples as before.
        assert_eq!(
            samples_varying(SamplePattern::R2, 8, 3, [true, false, true]),
            samples(SamplePattern::R2, 8, 3)
        );
        // Only the sub-pixel offset: R_2 there, the plastic constant's generator.
        let g2 = rd_alpha(2);
        let s = samples_varying(SamplePattern::R2, 8, 3, [true, false, false]);
        for (i, x) in s.iter().enumerate() {
            for (k, g) in g2.iter().enumerate() {
                let want = frac(s[0].pixel[k] + g * i as f64);
                assert!((x.pixel[k] - want).abs() < 1e-12);
            }
        }
    }

    /// The t of the 2D projection (a, b) of points 0..2^m of `f`: the smallest t such that
    /// every elementary box of volume 2^(t - m) holds exactly 2^t points.
    fn net_t(m: u32, f: impl Fn(u32) -> (f64, f64)) -> u32 {
        let n = 1u32 << m;
        let pts: Vec<(f64, f64)> = (0..n).map(&f).collect();
        'next: for t in 0..=m {
            for ka in 0..=(m - t) {
                let kb = m - t - ka;
                let mut count = vec![0u32; 1 << (m - t)];
                for &(x, y) in &pts {
                    let i = (x * (1u64 << ka) as f64) as usize;
                    let j = (y * (1u64 << kb) as f64) as usize;
                    count[i + (j << ka)] += 1;
                }
                if count.iter().any(|&c| c != 1 << t) {
                    continue 'next;
                }
            }
            return t;
        }
        m
    }

    #[test]
    fn sobol_dimensions_are_0_1_sequences_and_the_first_pair_a_0_2_sequence() {
        let dirs: Vec<[u32; 32]> = (0..5).map(sobol_directions).collect();
        let x = |d: usize, i: u32| unit(sobol_u32(&dirs[d], i));
        // Each dimension alone: every aligned block of 2^m points has one in each 1/2^m.
        for (d, dir) in dirs.iter().enumerate() {
            for m in 0..10u32 {
                for block in 0..4u32 {
                    let mut seen = vec![false; 1 << m];
                    for i in 0..1u32 << m {
                        let v = unit(sobol_u32(dir, (block << m) + i));
                        let c = (v * (1u64 << m) as f64) as usize;
                        assert!(!seen[c], "dim {d}, m {m}, block {block}");
                        seen[c] = true;
                    }
                }
            }
        }
        // Dimensions 0 and 1: a (0, m, 2)-net for every m (Sobol's (0, 2)-sequence).
        for m in 0..=10 {
            assert_eq!(net_t(m, |i| (x(0, i), x(1, i))), 0, "m {m}");
        }
        // Every other pair: a net with small t (Joe and Kuo's polynomials keep it low).
        for a in 0..5 {
            for b in a + 1..5 {
                let t = net_t(10, |i| (x(a, i), x(b, i)));
                eprintln!("sobol dims {a},{b}: t = {t} at 1024 points");
                assert!(t <= 3, "dims {a},{b}: t {t}");
            }
        }
        // Dimension 1 (x + 1, m_1 = 1): v_k is row k of Pascal's triangle mod 2 as binary
        // fractions, v = 1/2, 3/4, 5/8; point i XORs the v of i's set bits.
        let want = [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875];
        for (i, w) in want.iter().enumerate() {
            assert_eq!(x(1, i as u32), *w, "dim 1 point {i}");
        }
    }

    #[test]
    fn owen_scrambling_keeps_the_nets_and_randomises_each_point() {
        let d0 = sobol_directions(0);
        let d1 = sobol_directions(1);
        for seed in [1u32, 0xdead_beef, 12345] {
            let f = |i| {
                (
                    unit(owen_scramble(sobol_u32(&d0, i), seed)),
                    unit(owen_scramble(sobol_u32(&d1, i), seed.wrapping_mul(3))),
                )
            };
            for m in 0..=10 {
                assert_eq!(net_t(m, f), 0, "seed {seed}, m {m}");
            }
            assert_ne!(f(1), (0.5, 0.5), "seed {seed} scrambles");
        }
        // One point over many seeds is uniform: 16 bins of 4096 seeds, within 5 sigma.
        let mut bins = [0u32; 16];
        for seed in 0..4096u32 {
            let v = unit(owen_scramble(0x8000_0000, mix(seed as u64) as u32));
            bins[(v * 16.0) as usize] += 1;
        }
        for b in bins {
            assert!((b as f64 - 256.0).abs() < 5.0 * 15.5, "{bins:?}");
        }
    }

    #[test]
    fn sobol_gives_its_best_pair_to_the_first_varying_group() {
        let pair = |s: &[Sample], f: fn(&Sample) -> (f64, f64)| net_t(8, |i| f(&s[i as usize]));
        // Sub-pixel and lens: the sub-pixel offset reads dimensions 0 and 1, a (0, 2)-sequence.
        let s = samples_varying(SamplePattern::Sobol, 256, 5, [true, true, false]);
        assert_eq!(pair(&s, |x| (x.pixel[0], x.pixel[1])), 0);
        // The lens alone: the lens gets it.
        let s = samples_varying(SamplePattern::Sobol, 256, 5, [false, true, false]);
        assert_eq!(pair(&s, |x| (x.lens[0], x.lens[1])), 0);
        // Time with the sub-pixel offset: time reads dimension 2, a (0, 1)-sequence.
        let s = samples_varying(SamplePattern::Sobol, 64, 5, [true, false, true]);
        let mut seen = [false; 64];
        for x in &s {
            let c = (x.time * 64.0) as usize;
            assert!(!seen[c]);
            seen[c] = true;
        }
    }

    /// RMS error over random 4D half-spaces (a defocused straight edge: the sub-pixel offset
    /// plus the lens point, concentric-mapped, shift the edge) of the covered fraction against
    /// an exact reference by fine quadrature.
    fn defocus_rmse(p: SamplePattern, n: usize) -> f64 {
        let edges = 120;
        let mut se = 0.0;
        for e in 0..edges {
            let ang = hash01(77, e, 0) * std::f64::consts::TAU;
            let off = (hash01(77, e, 1) - 0.5) * 1.5;
            let blur = 1.0 + 2.0 * hash01(77, e, 2);
            let (nx, ny) = (ang.cos(), ang.sin());
            let inside = |px: [f64; 2], lens: [f64; 2]| {
                let d = concentric_disk(lens);
                (px[0] - 0.5 + blur * d[0]) * nx + (px[1] - 0.5 + blur * d[1]) * ny < off
            };
            // Exact: with u = (p - 1/2).n (a sum of two centred uniforms of widths |nx|, |ny|)
            // and v = d.n (the disk's projection, density 2/pi sqrt(1 - v^2), v = sin(theta)),
            // the fraction is the integral of P(u < off - blur v); both by fine midpoint sums
            // of continuous integrands.
            let (a, b) = (nx.abs(), ny.abs());
            let cdf_u = |z: f64| {
                let q = 400;
                (0..q)
                    .map(|i| {
                        let x = ((i as f64 + 0.5) / q as f64 - 0.5) * a;
                        ((z - x) / b.max(1e-12) + 0.5).clamp(0.0, 1.0)
                    })
                    .sum::<f64>()
                    / q as f64
            };
            let q = 400;
            let exact = (0..q)
                .map(|i| {
                    let th = ((i as f64 + 0.5) / q as f64 - 0.5) * std::f64::consts::PI;
                    let w = 2.0 / std::f64::consts::PI * th.cos().powi(2);
                    cdf_u(off - blur * th.sin()) * w * std::f64::consts::PI / q as f64
                })
                .sum::<f64>();
            let est = samples(p, n, e)
                .iter()
                .filter(|s| inside(s.pixel, s.lens))
                .count() as f64
                / n as f64;
            se += (est - exact).powi(2);
        }
        (se / edges as f64).sqrt()
    }

    #[test]
    fn sobol_integrates_a_defocused_edge_better_than_halton_and_random() {
        // (R_5 does better still in this model: 0.0246 against sobol's 0.0277 at 64 samples;
        // stratified 0.0265, halton 0.0294, random 0.0617.)
        let r: Vec<(SamplePattern, f64)> = ALL.iter().map(|&p| (p, defocus_rmse(p, 64))).collect();
        eprintln!("defocused edge, RMSE at 64 samples: {r:?}");
        let get = |q| r.iter().find(|x| x.0 == q).unwrap().1;
        let sobol = get(SamplePattern::Sobol);
        assert!(sobol < 0.6 * get(SamplePattern::Random), "{r:?}");
        assert!(sobol < get(SamplePattern::Halton), "{r:?}");
    }
}
