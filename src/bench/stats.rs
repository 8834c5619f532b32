//! Statistics of repeated timings: percentiles, the median absolute deviation, and the
//! noise warning the benches print.

/// Percentiles and spread of one series of samples.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    pub n: usize,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    /// Median absolute deviation from the median.
    pub mad: f64,
    pub min: f64,
    pub max: f64,
}

/// The `p`-th percentile (0..=100) of sorted `v`, linearly interpolated between ranks
/// (the "R-7" definition numpy and most spreadsheets use); 0 for no samples.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => 0.0,
        1 => sorted[0],
        n => {
            let rank = p.clamp(0.0, 100.0) / 100.0 * (n - 1) as f64;
            let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
            sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
        }
    }
}

impl Spread {
    pub fn of(samples: &[f64]) -> Self {
        let mut v = samples.to_vec();
        v.sort_by(f64::total_cmp);
        let p50 = percentile(&v, 50.0);
        let mut dev: Vec<f64> = v.iter().map(|x| (x - p50).abs()).collect();
        dev.sort_by(f64::total_cmp);
        Spread {
            n: v.len(),
            p5: percentile(&v, 5.0),
            p50,
            p95: percentile(&v, 95.0),
            mad: percentile(&dev, 50.0),
            min: v.first().copied().unwrap_or(0.0),
            max: v.last().copied().unwrap_or(0.0),
        }
    }

    /// MAD over median: above [`NOISY`] the figure should not be trusted alone.
    pub fn relative_mad(&self) -> f64 {
        if self.p50 > 0.0 {
            self.mad / self.p50
        } else {
            0.0
        }
    }
}

/// The relative MAD above which a bench warns that a figure is noisy.
pub const NOISY: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_ranks() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 100.0), 5.0);
        // rank 0.05 * 4 = 0.2: 1 + 0.2 * (2 - 1)
        assert!((percentile(&v, 5.0) - 1.2).abs() < 1e-12);
        assert!((percentile(&[1.0, 2.0], 50.0) - 1.5).abs() < 1e-12);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }

    #[test]
    fn mad_ignores_one_outlier() {
        // Median 10, deviations 0 0 1 1 90: MAD 1, however large the outlier.
        let s = Spread::of(&[10.0, 9.0, 11.0, 10.0, 100.0]);
        assert_eq!(s.p50, 10.0);
        assert_eq!(s.mad, 1.0);
        assert!((s.relative_mad() - 0.1).abs() < 1e-12);
        assert_eq!((s.min, s.max, s.n), (9.0, 100.0, 5));
    }
}
