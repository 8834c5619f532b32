//! Comparing two benchmark runs: per pass, the change of the median in percent with a 95%
//! bootstrap interval and a verdict. A saved baseline (`--save-baseline NAME`, then
//! `--baseline NAME|FILE`) is the bench JSON with its raw samples; `--versus OTHER.toml`
//! interleaves the frames of two scenes in one run, the comparison a shared machine supports
//! best. The interval resamples each run's frames, so it holds the frame-to-frame spread of
//! both; a baseline from another time adds their run-to-run drift to the estimate, which is why
//! the verdict needs the whole interval past the threshold.

use super::stats::percentile;
use std::path::{Path, PathBuf};

/// The default threshold of a verdict, in percent.
pub const THRESHOLD_PCT: f64 = 5.0;

/// What a comparison says of one pass (or of the frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Regressed,
    Improved,
    WithinNoise,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Regressed => "regressed",
            Verdict::Improved => "improved",
            Verdict::WithinNoise => "within noise",
        }
    }
}

/// The change of `candidate`'s median over `baseline`'s, in percent, with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Change {
    pub pct: f64,
    pub lo: f64,
    pub hi: f64,
    pub verdict: Verdict,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    percentile(v, 50.0)
}

/// A small deterministic generator (splitmix64): the same samples give the same interval.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn index(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Compare the samples of two runs: the percent change of the median, a 95% percentile
/// bootstrap interval (2000 resamples of each run), and the verdict at `threshold_pct`:
/// regressed (improved) when the whole interval lies above (below) the threshold, so a pass
/// whose times jump between two modes (a tiny copy, say) is not called changed by chance;
/// within noise otherwise. None when a run has no samples or a zero median.
pub fn compare(baseline: &[f64], candidate: &[f64], threshold_pct: f64) -> Option<Change> {
    let (mut b, mut c) = (baseline.to_vec(), candidate.to_vec());
    if b.is_empty() || c.is_empty() {
        return None;
    }
    let (mb, mc) = (median(&mut b), median(&mut c));
    if mb <= 0.0 {
        return None;
    }
    let pct = 100.0 * (mc / mb - 1.0);
    let mut rng = Rng(0x5eed);
    let mut draws = Vec::with_capacity(2000);
    let (mut rb, mut rc) = (vec![0.0; b.len()], vec![0.0; c.len()]);
    for _ in 0..2000 {
        for x in rb.iter_mut() {
            *x = b[rng.index(b.len())];
        }
        for x in rc.iter_mut() {
            *x = c[rng.index(c.len())];
        }
        let (sb, sc) = (median(&mut rb), median(&mut rc));
        if sb > 0.0 {
            draws.push(100.0 * (sc / sb - 1.0));
        }
    }
    draws.sort_by(f64::total_cmp);
    let (lo, hi) = (percentile(&draws, 2.5), percentile(&draws, 97.5));
    let verdict = if lo > threshold_pct {
        Verdict::Regressed
    } else if hi < -threshold_pct {
        Verdict::Improved
    } else {
        Verdict::WithinNoise
    };
    Some(Change {
        pct,
        lo,
        hi,
        verdict,
    })
}

/// Where `--save-baseline NAME` keeps its runs: `specula-baselines/` in the current directory.
pub fn baseline_dir() -> PathBuf {
    PathBuf::from("specula-baselines")
}

/// The file of baseline `name_or_file`: an existing path as it is, else a saved name.
pub fn baseline_path(name_or_file: &str) -> PathBuf {
    let p = Path::new(name_or_file);
    if p.extension().is_some_and(|e| e == "json") || p.is_file() {
        p.to_path_buf()
    } else {
        baseline_dir().join(format!("{name_or_file}.json"))
    }
}

/// A valid baseline name: letters, digits, '-', '_' and '.', not starting with '.'.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_runs_are_within_noise_and_a_doubling_regresses() {
        let a: Vec<f64> = (0..40).map(|i| 10.0 + (i % 7) as f64 * 0.1).collect();
        let same = compare(&a, &a, THRESHOLD_PCT).unwrap();
        assert_eq!(same.pct, 0.0);
        assert!(same.lo <= 0.0 && same.hi >= 0.0, "{same:?}");
        assert_eq!(same.verdict, Verdict::WithinNoise);
        let twice: Vec<f64> = a.iter().map(|x| 2.0 * x).collect();
        let c = compare(&a, &twice, THRESHOLD_PCT).unwrap();
        assert!((c.pct - 100.0).abs() < 1e-9, "{c:?}");
        assert!(c.lo > 50.0, "{c:?}");
        assert_eq!(c.verdict, Verdict::Regressed);
        assert_eq!(
            compare(&twice, &a, THRESHOLD_PCT).unwrap().verdict,
            Verdict::Improved
        );
    }

    #[test]
    fn a_small_change_inside_the_threshold_is_noise() {
        let a: Vec<f64> = (0..40).map(|i| 10.0 + (i % 5) as f64).collect();
        let b: Vec<f64> = a.iter().map(|x| x * 1.02).collect();
        assert_eq!(
            compare(&a, &b, THRESHOLD_PCT).unwrap().verdict,
            Verdict::WithinNoise
        );
        assert!(compare(&[], &a, THRESHOLD_PCT).is_none());
    }

    #[test]
    fn names_and_paths() {
        assert!(valid_name("main-2026.12"));
        assert!(!valid_name("../x") && !valid_name("") && !valid_name(".hidden"));
        assert_eq!(
            baseline_path("a"),
            PathBuf::from("specula-baselines/a.json")
        );
        assert_eq!(baseline_path("runs/b.json"), PathBuf::from("runs/b.json"));
    }
}
