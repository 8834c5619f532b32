//! `bench --history DIR`: every run of the frame bench kept as its JSON, one file per run
//! under its revision (`DIR/REVISION/UNIXMS-PID.json`), and over the runs of the same scene,
//! size, machine and driver, each pass's trend with a change-point test: is there a point in
//! the history where the pass's time changed and stayed changed?
//!
//! The test (Pettitt's, with a permutation p-value) ranks the runs' medians and, for every
//! split into a before and an after of at least [`MIN_SEGMENT`] runs each, measures how far
//! the ranks before lie from the ranks after (the Mann-Whitney statistic, standardised so a
//! split near either end is not favoured). The largest over all splits is the statistic; its
//! p-value is the share of [`PERMUTATIONS`] shuffles of the same medians (a fixed seed: the
//! same history gives the same answer) that reach it. A change is flagged where p is below
//! [`ALPHA`] and the two segments' medians differ by more than the bench's `--threshold`.
//! Ranks make one slow run (an outlier) move the statistic by one rank, not by its size, and
//! the medians of the segments ignore it; a lasting step moves every run after it.

use super::compare::valid_name;
use super::machine;
use crate::image_io;
use crate::InputError;
use anyhow::Result;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The fewest runs on either side of a change.
pub const MIN_SEGMENT: usize = 3;
/// The p-value under which a change is flagged.
pub const ALPHA: f64 = 0.01;
/// Shuffles of the history for the p-value.
pub const PERMUTATIONS: usize = 1999;
/// The most runs read from a history (the newest kept).
pub const MAX_RUNS: usize = 500;
/// The largest history file read.
const MAX_RUN_BYTES: u64 = super::MAX_BASELINE_BYTES;

/// A lasting change in one series: the first run after it, the medians of the runs before
/// and after, the change in percent and its p-value.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ChangePoint {
    pub at: usize,
    pub before: f64,
    pub after: f64,
    pub pct: f64,
    pub p: f64,
}

/// The test on `x` (one value per run, oldest first): the most likely split and its p-value,
/// or None with fewer than `2 * MIN_SEGMENT` runs. Whether it is a change is [`flagged`]'s.
pub fn change_point(x: &[f64]) -> Option<ChangePoint> {
    let n = x.len();
    if n < 2 * MIN_SEGMENT {
        return None;
    }
    let ranks = ranks(x);
    let (stat, _) = statistic(&ranks);
    let at = split(x);
    let mut rng = Rng(0x5eed_c4a2_9e11);
    let mut shuffled = ranks.clone();
    let mut reached = 0usize;
    for _ in 0..PERMUTATIONS {
        for i in (1..n).rev() {
            shuffled.swap(i, rng.below(i + 1));
        }
        if statistic(&shuffled).0 >= stat - 1e-9 {
            reached += 1;
        }
    }
    let p = (reached + 1) as f64 / (PERMUTATIONS + 1) as f64;
    let before = median(&x[..at]);
    let after = median(&x[at..]);
    let pct = if before > 0.0 {
        100.0 * (after / before - 1.0)
    } else {
        0.0
    };
    Some(ChangePoint {
        at,
        before,
        after,
        pct,
        p,
    })
}

/// Whether `c` is a lasting change: significant, and larger than `threshold_pct`.
pub fn flagged(c: &ChangePoint, threshold_pct: f64) -> bool {
    c.p < ALPHA && c.pct.abs() > threshold_pct
}

/// The ranks of `x` (1-based, ties given their mean rank).
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// The largest standardised Mann-Whitney statistic over the splits k (the first k runs
/// before, the rest after, each at least [`MIN_SEGMENT`]), and that k.
/// U_k = 2 * (sum of the first k ranks) - k (n + 1), whose variance under no change is
/// k (n - k) (n + 1) / 3.
fn statistic(ranks: &[f64]) -> (f64, usize) {
    let n = ranks.len();
    let mut sum = 0.0;
    let (mut best, mut at) = (f64::NEG_INFINITY, MIN_SEGMENT);
    for (k, r) in ranks.iter().enumerate().take(n - MIN_SEGMENT) {
        sum += r;
        let k = k + 1;
        if k < MIN_SEGMENT {
            continue;
        }
        let u = 2.0 * sum - k as f64 * (n + 1) as f64;
        let sd = (k as f64 * (n - k) as f64 * (n + 1) as f64 / 3.0).sqrt();
        let z = u.abs() / sd;
        if z > best {
            (best, at) = (z, k);
        }
    }
    (best, at)
}

/// Where the series changes: the split (both sides at least [`MIN_SEGMENT`]) whose two
/// segments lie nearest their own medians (the least sum of absolute deviations). The rank
/// statistic says whether there is a change; its own best split can be one run off (the
/// fastest run after a step ranks with the runs before it as well as after), which the
/// deviations from the segments' levels are not.
fn split(x: &[f64]) -> usize {
    let cost = |s: &[f64]| {
        let m = median(s);
        s.iter().map(|v| (v - m).abs()).sum::<f64>()
    };
    (MIN_SEGMENT..=x.len() - MIN_SEGMENT)
        .map(|k| (cost(&x[..k]) + cost(&x[k..]), k))
        .fold((f64::INFINITY, MIN_SEGMENT), |best, c| {
            if c.0 < best.0 {
                c
            } else {
                best
            }
        })
        .1
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    super::stats::percentile(&v, 50.0)
}

/// splitmix64, as the bootstrap's.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

/// One earlier run as the history holds it.
struct Run {
    revision: String,
    timestamp: f64,
    medians: Vec<(String, f64)>,
}

/// The directory name of `revision` (anything but letters, digits, '-', '_', '.' as '_').
fn revision_dir(revision: &str) -> String {
    let s: String = revision
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if valid_name(&s) {
        s
    } else {
        "unknown".into()
    }
}

/// Append the run `text` (its JSON) to the history in `dir`, under `revision`; its path.
pub fn append(dir: &Path, revision: &str, text: &str) -> Result<PathBuf> {
    let sub = dir.join(revision_dir(revision));
    std::fs::create_dir_all(&sub)
        .map_err(|e| InputError(format!("{}: --history: {e}", sub.display())))?;
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    let path = sub.join(format!("{ms}-{}.json", std::process::id()));
    image_io::write_bytes_atomic(&path, text.as_bytes())?;
    Ok(path)
}

/// What the runs of a history were read as: those comparable with this one, oldest first,
/// how many came from another machine or driver, and the files that are no bench run.
struct Loaded {
    runs: Vec<Run>,
    other_machines: usize,
    unreadable: Vec<PathBuf>,
}

/// The runs in `dir` of the scene, size, machine and driver of `this` (the header and body
/// of this run's JSON; this run itself not yet among them).
fn load(dir: &Path, this: &Value) -> Loaded {
    let mut l = Loaded {
        runs: Vec::new(),
        other_machines: 0,
        unreadable: Vec::new(),
    };
    let Ok(subs) = std::fs::read_dir(dir) else {
        return l;
    };
    let mut files: Vec<PathBuf> = subs
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter_map(|e| std::fs::read_dir(e.path()).ok())
        .flat_map(|d| d.flatten().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    for path in files {
        let v = image_io::read_input_text(&path, MAX_RUN_BYTES, "history run")
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let Some(v) = v.filter(|v| v["schema"] == super::SCHEMA && v["study"] == "frame") else {
            l.unreadable.push(path);
            continue;
        };
        let same = ["scene_hash", "width", "height"]
            .iter()
            .all(|k| v[k] == this[k]);
        if !same {
            continue;
        }
        if !machine::differences(&v, this).is_empty() {
            l.other_machines += 1;
            continue;
        }
        let medians = v["passes"]
            .as_array()
            .map(|ps| {
                ps.iter()
                    .filter_map(|p| {
                        Some((p["name"].as_str()?.to_string(), p["median_ms"].as_f64()?))
                    })
                    .collect()
            })
            .unwrap_or_default();
        l.runs.push(Run {
            revision: v["revision"].as_str().unwrap_or("unknown").to_string(),
            timestamp: v["timestamp"].as_f64().unwrap_or(0.0),
            medians,
        });
    }
    l.runs.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
    if l.runs.len() > MAX_RUNS - 1 {
        l.runs.drain(..l.runs.len() - (MAX_RUNS - 1));
    }
    l
}

/// One pass's trend over the history.
pub struct Trend {
    pub name: String,
    pub medians: Vec<f64>,
    pub revisions: Vec<String>,
    pub change: Option<ChangePoint>,
}

/// The history in `dir` with this run (`this`: its JSON, header and body) at its end: each
/// pass's trend and the line that says what was read; the JSON of it.
pub fn trends(dir: &Path, this: &Value, threshold_pct: f64) -> (String, Vec<Trend>, Value) {
    let l = load(dir, this);
    let mut runs = l.runs;
    runs.push(Run {
        revision: this["revision"].as_str().unwrap_or("unknown").to_string(),
        timestamp: this["timestamp"].as_f64().unwrap_or(0.0),
        medians: this["passes"]
            .as_array()
            .map(|ps| {
                ps.iter()
                    .filter_map(|p| {
                        Some((p["name"].as_str()?.to_string(), p["median_ms"].as_f64()?))
                    })
                    .collect()
            })
            .unwrap_or_default(),
    });
    let names: Vec<String> = runs
        .last()
        .map(|r| r.medians.iter().map(|m| m.0.clone()).collect())
        .unwrap_or_default();
    let trends: Vec<Trend> = names
        .into_iter()
        .map(|name| {
            let (medians, revisions): (Vec<f64>, Vec<String>) = runs
                .iter()
                .filter_map(|r| {
                    let m = r.medians.iter().find(|m| m.0 == name)?.1;
                    Some((m, r.revision.clone()))
                })
                .unzip();
            let change = change_point(&medians);
            Trend {
                name,
                medians,
                revisions,
                change,
            }
        })
        .collect();
    let mut line = format!(
        "history {}: {} run(s) of this scene at {}x{} on this machine and driver",
        dir.display(),
        runs.len(),
        this["width"],
        this["height"]
    );
    if l.other_machines > 0 {
        line += &format!(
            " ({} from another machine or driver left out)",
            l.other_machines
        );
    }
    if runs.len() < 2 * MIN_SEGMENT {
        line += &format!(
            "; a change-point test needs at least {} runs",
            2 * MIN_SEGMENT
        );
    }
    if let Some(first) = l.unreadable.first() {
        eprintln!(
            "warning: --history: {} file(s) that are not bench runs left out (the first: {})",
            l.unreadable.len(),
            first.display()
        );
    }
    let json = json!({
        "dir": dir.display().to_string(),
        "runs": runs.len(),
        "other_machines": l.other_machines,
        "passes": trends.iter().map(|t| json!({
            "name": t.name,
            "medians_ms": t.medians,
            "change": t.change.map(|c| json!({
                "at_run": c.at, "revision": t.revisions.get(c.at), "before_ms": c.before,
                "after_ms": c.after, "pct": c.pct, "p": c.p, "flagged": flagged(&c, threshold_pct),
            })),
        })).collect::<Vec<_>>(),
    });
    (line, trends, json)
}

/// The trend table: per pass its runs, first and last median, range, and the change-point
/// verdict.
pub fn print(trends: &[Trend], threshold_pct: f64) {
    println!(
        "{:<28} {:>5} {:>10} {:>10} {:>19}  lasting change",
        "pass", "runs", "first ms", "last ms", "min..max ms"
    );
    for t in trends {
        let (lo, hi) = t
            .medians
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let verdict = match &t.change {
            None => "-".to_string(),
            Some(c) if flagged(c, threshold_pct) => format!(
                "from run {} (revision {}): {:.3} -> {:.3} ms, {:+.1}% (p {:.3})",
                c.at + 1,
                t.revisions.get(c.at).map_or("?", |s| s.as_str()),
                c.before,
                c.after,
                c.pct,
                c.p
            ),
            Some(c) => format!("none (p {:.2}; {:+.1}% at the likeliest split)", c.p, c.pct),
        };
        println!(
            "{:<28} {:>5} {:>10.3} {:>10.3} {:>19}  {verdict}",
            t.name,
            t.medians.len(),
            t.medians.first().copied().unwrap_or(0.0),
            t.medians.last().copied().unwrap_or(0.0),
            format!("{lo:.3}..{hi:.3}"),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian noise (Box-Muller over splitmix64), relative `sd`, around `level`.
    fn noisy(seed: u64, n: usize, level: impl Fn(usize) -> f64, sd: f64) -> Vec<f64> {
        let mut rng = Rng(seed);
        let mut u = || (rng.below(1 << 30) as f64 + 0.5) / (1u64 << 30) as f64;
        (0..n)
            .map(|i| {
                let z = (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos();
                level(i) * (1.0 + sd * z)
            })
            .collect()
    }

    #[test]
    fn a_lasting_step_is_found_where_it_happened() {
        for (seed, n, at) in [(1, 24, 12), (2, 30, 8), (3, 16, 11), (4, 12, 6)] {
            let x = noisy(seed, n, |i| if i < at { 10.0 } else { 12.0 }, 0.03);
            let c = change_point(&x).unwrap();
            assert!(flagged(&c, 5.0), "seed {seed}: {c:?} {x:?}");
            assert_eq!(c.at, at, "seed {seed}: {c:?}");
            assert!((c.pct - 20.0).abs() < 6.0, "{c:?}");
            assert!(c.before < c.after);
        }
        // A speed-up is a change too.
        let x = noisy(5, 20, |i| if i < 10 { 10.0 } else { 8.0 }, 0.03);
        let c = change_point(&x).unwrap();
        assert!(flagged(&c, 5.0) && c.at == 10 && c.pct < -15.0, "{c:?}");
    }

    #[test]
    fn noise_alone_is_not_a_change() {
        let mut significant = 0;
        for seed in 0..20u64 {
            let x = noisy(100 + seed, 24, |_| 10.0, 0.03);
            let c = change_point(&x).unwrap();
            assert!(!flagged(&c, 5.0), "seed {seed}: {c:?}");
            significant += usize::from(c.p < ALPHA);
        }
        // The test's own level: about ALPHA of noise-only histories are significant at all
        // (before the threshold); 20 histories at 1% leave 0 or 1.
        assert!(significant <= 1, "{significant} of 20 noise histories");
    }

    #[test]
    fn one_slow_run_is_not_a_change() {
        for (seed, at) in [(7, 5), (8, 12), (9, 20)] {
            let mut x = noisy(seed, 24, |_| 10.0, 0.03);
            x[at] = 40.0;
            let c = change_point(&x).unwrap();
            assert!(!flagged(&c, 5.0), "outlier at {at}: {c:?}");
            assert!(c.p >= ALPHA, "outlier at {at}: {c:?}");
        }
        // A step at the very end, shorter than a segment, is not yet a lasting change.
        let x = noisy(10, 20, |i| if i < 18 { 10.0 } else { 13.0 }, 0.02);
        assert!(!flagged(&change_point(&x).unwrap(), 5.0));
    }

    #[test]
    fn short_histories_and_ties() {
        assert!(change_point(&[1.0; 5]).is_none());
        let c = change_point(&[1.0; 8]).unwrap();
        assert!(!flagged(&c, 0.0) && c.p > 0.5, "{c:?}");
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), [3.5, 1.0, 3.5, 2.0]);
        assert_eq!(revision_dir("a52ea2c-dirty"), "a52ea2c-dirty");
        assert_eq!(revision_dir("x/../y"), "x_.._y");
        assert_eq!(revision_dir(".."), "unknown");
    }
}
