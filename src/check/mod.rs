//! `specula check`: a regression suite driven by data (docs/SUITE-FORMAT.md).
//!
//! The parent parses the suite, asks the device its name once, decides each case's
//! expectation, and runs every case in a child process of its own (`specula check-case`,
//! hidden): a panic, a non-zero exit, a lost device or a timeout in one case is that case's
//! `crash`, and no two cases share a Vulkan device. The child renders with the validation
//! layer on, compares, writes its images into the report directory and prints one JSON line.
//! The parent reruns failures (flakes), applies the known failures, blesses, and writes the
//! reports (HTML, JUnit, CSV, JSON).

pub mod report;
pub mod suite;

pub use crate::scene::apply_override;
pub use suite::{Case, Expect, Suite};

use crate::metrics::{self, Crop, Figures, Limits};
use crate::scene::Scene;
use crate::vk::{Gpu, GpuOptions};
use crate::{image_io, InputError};
use anyhow::{Context as _, Result};
use serde::{Deserialize, Serialize};
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A case's outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Pass,
    /// Over a limit, a wrong hash, or a missing golden.
    Fail,
    /// A non-zero exit, a panic, a lost device or a timeout.
    Crash,
    /// The case's input is wrong: its scene does not load, its overrides do not apply, or
    /// the scene cannot be rendered as given (over the memory budget). Not rerun.
    Error,
    /// The validation layer reported something.
    Validation,
    Skip,
    /// Failed, then passed on a rerun.
    Flake,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Crash => "crash",
            Outcome::Error => "error",
            Outcome::Validation => "validation",
            Outcome::Skip => "skip",
            Outcome::Flake => "flake",
        }
    }
    pub fn is_failure(self) -> bool {
        matches!(
            self,
            Outcome::Fail | Outcome::Crash | Outcome::Error | Outcome::Validation
        )
    }
}

/// One case's result, as the child reports it and the parent completes it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseResult {
    pub name: String,
    pub outcome: Outcome,
    /// A failure listed in this device's known failures.
    #[serde(default)]
    pub expected: bool,
    /// Listed in the known failures, yet it passed.
    #[serde(default)]
    pub unexpected_pass: bool,
    pub message: String,
    /// The expectation entry used (`default`, a device pattern, or the device's own golden).
    #[serde(default)]
    pub entry: String,
    pub limits: Option<Limits>,
    pub figures: Option<Figures>,
    pub hash: Option<String>,
    pub expected_hash: Option<String>,
    pub gpu_ms: Option<f64>,
    #[serde(default)]
    pub wall_s: f64,
    #[serde(default)]
    pub attempts: u32,
    /// Image files in the report's `images/` directory.
    pub actual: Option<String>,
    pub golden: Option<String>,
    pub heat: Option<String>,
    /// The golden file compared against.
    pub golden_path: Option<String>,
    /// Where `--bless` writes: the golden compared against, or, for the default golden on a
    /// device other than the suite's `default_device`, this device's own copy.
    #[serde(default)]
    pub bless_to: Option<String>,
    #[serde(default)]
    pub golden_missing: bool,
    /// Set when `--bless` rewrote the golden.
    #[serde(default)]
    pub blessed: bool,
    /// What made the golden compared against (its PNG text chunks: device, driver,
    /// software, revision, ...); empty for a golden written before goldens carried it.
    #[serde(default)]
    pub golden_provenance: Option<std::collections::BTreeMap<String, String>>,
    /// `--bless` rendered the case a second time and the image differed: not blessed.
    #[serde(default)]
    pub nondeterministic: bool,
}

impl CaseResult {
    fn new(name: &str, outcome: Outcome, message: impl Into<String>) -> CaseResult {
        CaseResult {
            name: name.to_string(),
            outcome,
            expected: false,
            unexpected_pass: false,
            message: message.into(),
            entry: String::new(),
            limits: None,
            figures: None,
            hash: None,
            expected_hash: None,
            gpu_ms: None,
            wall_s: 0.0,
            attempts: 0,
            actual: None,
            golden: None,
            heat: None,
            golden_path: None,
            bless_to: None,
            golden_missing: false,
            blessed: false,
            golden_provenance: None,
            nondeterministic: false,
        }
    }

    /// Whether this result makes the run's exit status 1.
    pub fn unexpected(&self) -> bool {
        self.unexpected_pass || (self.outcome.is_failure() && !self.expected && !self.blessed)
    }
}

/// A whole run, as results.json holds it (and `--merge` reads it).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    pub suite: String,
    pub suite_path: String,
    pub device: String,
    pub driver: String,
    pub jobs: usize,
    pub shard: Option<String>,
    pub wall_s: f64,
    pub cases: Vec<CaseResult>,
    /// The command that blesses this run's failing or missing goldens.
    pub bless_command: Option<String>,
}

pub struct CheckArgs {
    pub suite: Option<PathBuf>,
    pub device: Option<String>,
    pub jobs: Option<usize>,
    pub filter: Option<String>,
    pub report: Option<PathBuf>,
    pub junit: Option<PathBuf>,
    pub csv: Option<PathBuf>,
    /// `--bless` (Some(None)) or `--bless REGEX`.
    pub bless: Option<Option<String>>,
    pub shard: Option<String>,
    pub merge: Vec<PathBuf>,
    pub reruns: Option<u32>,
    /// `--set key=value` on every case, after the case's own.
    pub sets: Vec<String>,
    /// `--any-driver`: run even where the suite's `require` is not met.
    pub any_driver: bool,
    /// `--bless-nondeterministic`: bless an image even when a second render differs.
    pub bless_nondeterministic: bool,
    /// `--balance results.json`: split the shards by that run's durations.
    pub balance: Option<PathBuf>,
}

fn input(msg: impl Into<String>) -> anyhow::Error {
    InputError(msg.into()).into()
}

fn regex_arg(flag: &str, r: &str) -> Result<regex::Regex> {
    regex::Regex::new(r).map_err(|e| {
        input(format!(
            "{flag}: not a regular expression: {}",
            e.to_string().replace('\n', " ")
        ))
    })
}

/// The most shards a suite is split into.
pub const MAX_SHARDS: usize = 100_000;

/// `--shard`: `K/N`; `auto` (GitLab's `CI_NODE_INDEX`/`CI_NODE_TOTAL`, 1-based); `auto/N`
/// (Kubernetes' `JOB_COMPLETION_INDEX`, 0-based, of N). The variables come from `cfg`.
pub fn shard_from(s: &str, cfg: &crate::config::Config) -> Result<(usize, usize), String> {
    let var = |name: &str, v: &Option<String>, what: &str| -> Result<usize, String> {
        let v = v
            .as_deref()
            .ok_or_else(|| format!("--shard {s}: {name} is not set ({what})"))?;
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("--shard {s}: {name}={v:?} is not a whole number ({what})"))
    };
    if s == "auto" {
        let gitlab = "GitLab sets it in a job with `parallel: N`";
        let k = var("CI_NODE_INDEX", &cfg.ci_node_index, gitlab)?;
        let n = var("CI_NODE_TOTAL", &cfg.ci_node_total, gitlab)?;
        if n == 0 || n > MAX_SHARDS || k == 0 || k > n {
            return Err(format!(
                "--shard auto: CI_NODE_INDEX={k} of CI_NODE_TOTAL={n}: expected 1 <= CI_NODE_INDEX <= CI_NODE_TOTAL <= {MAX_SHARDS}"
            ));
        }
        return Ok((k, n));
    }
    if let Some(n) = s.strip_prefix("auto/") {
        let n: usize = n
            .trim()
            .parse()
            .ok()
            .filter(|&n| (1..=MAX_SHARDS).contains(&n))
            .ok_or_else(|| format!("--shard {s}: expected auto/N with N from 1 to {MAX_SHARDS}"))?;
        let i = var(
            "JOB_COMPLETION_INDEX",
            &cfg.job_completion_index,
            "a Kubernetes Indexed Job sets it in each pod",
        )?;
        if i >= n {
            return Err(format!(
                "--shard {s}: JOB_COMPLETION_INDEX={i}: expected 0 to {} (0-based, of {n})",
                n - 1
            ));
        }
        return Ok((i + 1, n));
    }
    parse_shard(s)
}

/// Which shard (0-based) each of `names` goes to, of `n`: the cases `durations` knows
/// (seconds from an earlier run), longest first, each into the shard with the least time so
/// far (ties: the lower shard); then the others, in order, each into the shard with the
/// fewest cases (ties: the lower shard). The same inputs give every shard the same split.
pub fn balance(
    names: &[&str],
    durations: &std::collections::HashMap<String, f64>,
    n: usize,
) -> Vec<usize> {
    let mut out = vec![0usize; names.len()];
    let mut load = vec![0.0f64; n];
    let mut count = vec![0usize; n];
    let mut known: Vec<(usize, f64)> = names
        .iter()
        .enumerate()
        .filter_map(|(i, c)| durations.get(*c).map(|&d| (i, d)))
        .collect();
    known.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let lightest = |v: &[f64]| {
        (0..v.len())
            .min_by(|&a, &b| v[a].total_cmp(&v[b]).then(a.cmp(&b)))
            .expect("n >= 1")
    };
    let mut placed = vec![false; names.len()];
    for (i, d) in known {
        let s = lightest(&load);
        out[i] = s;
        load[s] += d;
        count[s] += 1;
        placed[i] = true;
    }
    for i in (0..names.len()).filter(|&i| !placed[i]) {
        let s = (0..n)
            .min_by(|&a, &b| count[a].cmp(&count[b]).then(a.cmp(&b)))
            .expect("n >= 1");
        out[i] = s;
        count[s] += 1;
    }
    out
}

/// The case durations an earlier run recorded (its results.json), for `--balance`.
fn recorded_durations(path: &Path) -> Result<std::collections::HashMap<String, f64>> {
    let text = image_io::read_input_text(path, report::MAX_RESULTS_BYTES, "check result")
        .map_err(|e| input(format!("--balance: cannot read {}: {e}", path.display())))?;
    let r: RunRecord = serde_json::from_str(&text).map_err(|e| {
        input(format!(
            "--balance: {}: not a specula check result: {e}",
            path.display()
        ))
    })?;
    Ok(r.cases
        .into_iter()
        .filter(|c| c.wall_s.is_finite() && c.wall_s >= 0.0)
        .map(|c| (c.name, c.wall_s))
        .collect())
}

/// `K/N`, 1 <= K <= N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard: expected K/N with 1 <= K <= N (e.g. 2/4), got {s:?}");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The shell word for `s` (single-quoted when it needs to be).
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=+,".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// `specula check`: returns the exit status (0 nothing unexpected, 1 something was).
pub fn run(a: &CheckArgs) -> Result<u8> {
    if !a.merge.is_empty() {
        if a.suite.is_some() {
            return Err(input(
                "--merge joins report directories: give no SUITE with it",
            ));
        }
        return report::merge(
            &a.merge,
            a.report.as_deref().unwrap_or(Path::new("check-report")),
            a.junit.as_deref(),
            a.csv.as_deref(),
        );
    }
    let suite_path = a
        .suite
        .clone()
        .ok_or_else(|| input("specula check: give a SUITE.toml (or --merge DIR...)"))?;
    let suite = suite::load(&suite_path)?;
    check_sets(&a.sets)?;
    let filter = a
        .filter
        .as_deref()
        .map(|f| regex_arg("--filter", f))
        .transpose()?;
    let bless = match &a.bless {
        None => None,
        Some(r) => {
            if crate::config::Config::get().ci {
                return Err(input(
                    "--bless: nothing is blessed under CI=true (bless on your own machine)",
                ));
            }
            Some(r.as_deref().map(|r| regex_arg("--bless", r)).transpose()?)
        }
    };
    let shard = a
        .shard
        .as_deref()
        .map(|s| shard_from(s, crate::config::Config::get()))
        .transpose()
        .map_err(input)?;
    let durations = match (&a.balance, shard) {
        (Some(_), None) => return Err(input("--balance: give --shard with it")),
        (Some(p), Some(_)) => Some(recorded_durations(p)?),
        (None, _) => None,
    };
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(input("--jobs: must be at least 1"));
    }
    let reruns = a.reruns.unwrap_or(suite.reruns);
    if reruns > suite::MAX_RERUNS {
        return Err(input(format!(
            "--reruns: must be 0 to {}, got {reruns}",
            suite::MAX_RERUNS
        )));
    }
    // The reports must not replace what this run reads.
    let mut inputs: Vec<PathBuf> = vec![suite_path.clone()];
    inputs.extend(suite.known_failures.iter().map(|(_, f)| f.clone()));
    inputs.extend(suite.cases.iter().map(|c| c.scene.clone()));
    refuse_overwrite("--junit", a.junit.as_deref(), &inputs)?;
    refuse_overwrite("--csv", a.csv.as_deref(), &inputs)?;
    check_output_file("--junit", a.junit.as_deref())?;
    check_output_file("--csv", a.csv.as_deref())?;
    let report_dir = a
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("check-report"));
    let images = prepare_report_dir(&report_dir)?;

    // The device's name, from a device of our own that is closed before any case runs.
    let (device, driver) = {
        let gpu = Gpu::new(&GpuOptions {
            validate: false,
            device: a.device.clone().or_else(|| GpuOptions::from_env().device),
        })?;
        (gpu.name.clone(), gpu.driver.clone())
    };
    if let Some(why) = suite
        .require
        .as_ref()
        .and_then(|r| r.unmet(&device, &driver))
    {
        if !a.any_driver {
            return Err(input(format!(
                "{}: suite.require: {why} (device {device}); run on the driver the suite requires, or pass --any-driver",
                suite.path.display()
            )));
        }
        eprintln!("check: --any-driver: {why}; the goldens were not made on this driver");
    }
    let known = suite::known_failures(&suite, &device, &driver)?;
    check_shared_goldens(&suite, &device, &driver)?;

    let filtered: Vec<&Case> = suite
        .cases
        .iter()
        .filter(|c| filter.as_ref().is_none_or(|f| f.is_match(&c.name)))
        .collect();
    let selected: Vec<&Case> = match (shard, &durations) {
        (None, _) => filtered,
        (Some((k, n)), None) => filtered
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % n == k - 1)
            .map(|(_, c)| c)
            .collect(),
        (Some((k, n)), Some(d)) => {
            let names: Vec<&str> = filtered.iter().map(|c| c.name.as_str()).collect();
            let to = balance(&names, d, n);
            filtered
                .into_iter()
                .zip(to)
                .filter(|(_, s)| *s == k - 1)
                .map(|(c, _)| c)
                .collect()
        }
    };

    let started = Instant::now();
    let runner = Runner {
        suite: &suite,
        device_arg: a.device.clone(),
        sets: &a.sets,
        device: &device,
        driver: &driver,
        images: &images,
        reruns,
    };
    let mut cases = run_cases(&runner, &selected, jobs);
    mark_known(&mut cases, &known);

    // What blessing would write: failing or missing goldens of golden expectations.
    let blessable = |c: &CaseResult| {
        c.bless_to.is_some()
            && c.actual.is_some()
            && (c.golden_missing || c.outcome == Outcome::Fail)
    };
    if let Some(re) = &bless {
        bless_cases(
            &runner,
            &selected,
            &mut cases,
            re.as_ref(),
            &blessable,
            a.bless_nondeterministic,
        )?;
    }
    let to_bless: Vec<&str> = cases
        .iter()
        .filter(|c| blessable(c) && !c.blessed && !c.nondeterministic)
        .map(|c| c.name.as_str())
        .collect();
    let bless_command = (!to_bless.is_empty()).then(|| {
        let mut cmd = format!(
            "specula check {}",
            shell_word(&suite_path.to_string_lossy())
        );
        if let Some(d) = &a.device {
            cmd += &format!(" --device {}", shell_word(d));
        }
        let names: Vec<String> = to_bless.iter().map(|n| regex::escape(n)).collect();
        cmd += &format!(
            " --bless {}",
            shell_word(&format!("^({})$", names.join("|")))
        );
        cmd
    });
    let record = RunRecord {
        suite: suite.name.clone(),
        suite_path: suite_path.to_string_lossy().into_owned(),
        device,
        driver,
        jobs,
        shard: match (&a.shard, shard) {
            (Some(s), Some((k, n))) if s.starts_with("auto") => Some(format!("{k}/{n} ({s})")),
            (s, _) => s.clone(),
        }
        .map(|s| {
            if durations.is_some() {
                format!("{s}, balanced")
            } else {
                s
            }
        }),
        wall_s: started.elapsed().as_secs_f64(),
        cases,
        bless_command,
    };
    report::write_all(&record, &report_dir, a.junit.as_deref(), a.csv.as_deref())?;
    Ok(report::summarise(&record, &report_dir))
}

/// An output file (`--junit`, `--csv`) that can be written: not a directory, in a
/// directory that exists and takes a new file (tried with an empty one, removed at once).
/// Checked before any case runs, so a run does not end, after every case, unable to write.
pub(crate) fn check_output_file(flag: &str, out: Option<&Path>) -> Result<()> {
    let Some(out) = out else { return Ok(()) };
    if out.is_dir() {
        return Err(input(format!("{flag} {}: is a directory", out.display())));
    }
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    probe_dir(flag, out, dir)
}

/// The report directory (`--report`): created (with `images/`) and writable, before any
/// case runs.
pub(crate) fn prepare_report_dir(dir: &Path) -> Result<PathBuf> {
    let images = dir.join("images");
    if let Err(e) = std::fs::create_dir_all(&images) {
        return Err(input(format!(
            "--report {}: cannot create {}: {e}",
            dir.display(),
            images.display()
        )));
    }
    probe_dir("--report", dir, dir)?;
    probe_dir("--report", dir, &images)?;
    Ok(images)
}

fn probe_dir(flag: &str, out: &Path, dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        return Err(input(format!(
            "{flag} {}: the directory {} does not exist",
            out.display(),
            dir.display()
        )));
    }
    let probe = dir.join(format!(".specula-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(input(format!(
            "{flag} {}: cannot write in {}: {e}",
            out.display(),
            dir.display()
        ))),
    }
}

/// A report written to `out` (`--junit`, `--csv`) must not replace an input of the run
/// (the suite, a scene, a known-failures list, a merged result), nor any `.toml` file.
pub(crate) fn refuse_overwrite(flag: &str, out: Option<&Path>, inputs: &[PathBuf]) -> Result<()> {
    let Some(out) = out else { return Ok(()) };
    if out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    {
        return Err(input(format!(
            "{flag} {}: would overwrite a suite or scene file",
            out.display()
        )));
    }
    if let Some(i) = inputs.iter().find(|i| image_io::same_file(out, i)) {
        return Err(input(format!(
            "{flag} {}: would overwrite {}, an input of this run",
            out.display(),
            i.display()
        )));
    }
    Ok(())
}

/// Where blessing `case` on this device would write: the golden its expectation compares
/// against, or this device's own copy of a default golden. None for hashes and skips.
fn bless_target(suite: &Suite, case: &Case, device: &str, driver: &str) -> Option<PathBuf> {
    let (entry, expect) = suite::resolve(suite, case, device, driver)?;
    let Expect::Golden { paths, .. } = &expect else {
        return None;
    };
    let own = (entry == "default")
        .then(|| suite::device_golden(suite, &expect, device, driver))
        .flatten();
    own.or_else(|| paths.first().cloned())
}

/// Two cases that would write the same golden on this device are a suite error (the
/// second bless would silently replace the first's).
fn check_shared_goldens(suite: &Suite, device: &str, driver: &str) -> Result<()> {
    let mut seen: std::collections::HashMap<PathBuf, &str> = std::collections::HashMap::new();
    for c in &suite.cases {
        let Some(to) = bless_target(suite, c, device, driver) else {
            continue;
        };
        let key: PathBuf = to.components().collect();
        if let Some(other) = seen.insert(key, &c.name) {
            return Err(input(format!(
                "{}: cases {other:?} and {:?} both write the golden {} on this device; give each case a golden of its own",
                suite.path.display(),
                c.name,
                to.display()
            )));
        }
    }
    Ok(())
}

/// Run `selected` on `jobs` threads, each case in its own child process.
fn run_cases(runner: &Runner, selected: &[&Case], jobs: usize) -> Vec<CaseResult> {
    let results: Vec<Mutex<Option<CaseResult>>> =
        selected.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..jobs.min(selected.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(case) = selected.get(i) else { break };
                let r = runner.case(case);
                eprintln!(
                    "check: {:<32} {}{}",
                    r.name,
                    r.outcome.as_str(),
                    if r.outcome == Outcome::Pass {
                        String::new()
                    } else {
                        format!(": {}", r.message)
                    }
                );
                *results[i].lock().unwrap() = Some(r);
            });
        }
    });
    results
        .into_iter()
        .map(|m| m.into_inner().unwrap().expect("every case ran"))
        .collect()
}

/// Turn listed failures into expected ones, and listed passes into unexpected passes.
fn mark_known(cases: &mut [CaseResult], known: &[String]) {
    for c in cases.iter_mut() {
        if known.contains(&c.name) {
            if c.outcome.is_failure() {
                c.expected = true;
                c.message = format!("expected failure (known failures): {}", c.message);
            } else if matches!(c.outcome, Outcome::Pass | Outcome::Flake) {
                c.unexpected_pass = true;
                c.message = format!(
                    "unexpected pass: listed in this device's known failures{}",
                    if c.message.is_empty() {
                        String::new()
                    } else {
                        format!("; {}", c.message)
                    }
                );
            }
        }
    }
}

/// Write each blessable case's actual image over its golden (those `re` matches, or all),
/// after rendering the case a second time: an image that differs from itself is not
/// blessed (a reference made of noise would defend a bug) unless `nondeterministic_ok`.
fn bless_cases(
    runner: &Runner,
    selected: &[&Case],
    cases: &mut [CaseResult],
    re: Option<&regex::Regex>,
    blessable: &dyn Fn(&CaseResult) -> bool,
    nondeterministic_ok: bool,
) -> Result<()> {
    let second_dir = runner.images.join(".bless-second");
    for c in cases.iter_mut() {
        if !(blessable(c) && re.is_none_or(|r| r.is_match(&c.name))) {
            continue;
        }
        let from = runner.images.join(c.actual.as_ref().unwrap());
        // The noise floor: the same case again, in a directory of its own.
        let case = selected.iter().find(|k| k.name == c.name).expect("ran");
        std::fs::create_dir_all(&second_dir)
            .with_context(|| format!("cannot create {}", second_dir.display()))?;
        let again = runner.child_in(case, c.attempts + 1, &second_dir);
        let differs = match again.actual.as_ref() {
            Some(name) if again.outcome != Outcome::Crash => {
                let first = image_io::load_linear(&from)?;
                let second = image_io::load_linear(&second_dir.join(name))?;
                if (first.width, first.height) != (second.width, second.height) {
                    Some(format!(
                        "{}x{} then {}x{}",
                        first.width, first.height, second.width, second.height
                    ))
                } else {
                    let n = first
                        .pixels
                        .iter()
                        .zip(&second.pixels)
                        .filter(|(a, b)| a != b)
                        .count();
                    (n > 0).then(|| format!("{n} of {} pixels differ", first.pixels.len()))
                }
            }
            _ => Some(format!(
                "the second render did not finish: {}",
                again.message
            )),
        };
        let _ = std::fs::remove_dir_all(&second_dir);
        if let Some(how) = &differs {
            if !nondeterministic_ok {
                c.nondeterministic = true;
                c.message = format!(
                    "not blessed: its image differs from itself on a second render ({how}); --bless-nondeterministic blesses it anyway; {}",
                    c.message
                );
                eprintln!(
                    "check: not blessed {}: its image differs from itself on a second render ({how}); --bless-nondeterministic blesses it anyway",
                    c.name
                );
                continue;
            }
            eprintln!(
                "check: {}: its image differs from itself on a second render ({how}); blessed anyway (--bless-nondeterministic)",
                c.name
            );
        }
        let to = PathBuf::from(c.bless_to.as_ref().unwrap());
        if let Some(dir) = to.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let bytes = image_io::read_input(&from, report::MAX_REPORT_IMAGE_BYTES, "report image")
            .with_context(|| format!("cannot read {}", from.display()))?;
        image_io::write_bytes_atomic(&to, &bytes)?;
        c.blessed = true;
        c.nondeterministic = differs.is_some();
        c.golden_provenance = Some(crate::provenance::read(&to));
        c.message = format!("blessed {}: {}", to.display(), c.message);
        eprintln!("check: blessed {}", to.display());
    }
    Ok(())
}

struct Runner<'a> {
    suite: &'a Suite,
    device_arg: Option<String>,
    sets: &'a [String],
    device: &'a str,
    driver: &'a str,
    images: &'a Path,
    reruns: u32,
}

impl Runner<'_> {
    /// Run one case, rerunning a failure up to `reruns` times.
    fn case(&self, case: &Case) -> CaseResult {
        let t = Instant::now();
        if suite::resolve(self.suite, case, self.device, self.driver).is_none() {
            let mut r = CaseResult::new(
                &case.name,
                Outcome::Skip,
                format!(
                    "skipped: no expectation for this device ({}, driver {})",
                    self.device, self.driver
                ),
            );
            r.entry = "none".into();
            return r;
        }
        for d in &case.data {
            let p = self.suite.data_dir.join(d);
            if !p.exists() {
                return CaseResult::new(
                    &case.name,
                    Outcome::Skip,
                    format!(
                        "skipped: data file {} not found (set SPECULA_DATA)",
                        p.display()
                    ),
                );
            }
        }
        let mut first = self.child(case, 1);
        let mut attempts = 1;
        // An input error is the same on every attempt: not a flake, not rerun.
        if first.outcome.is_failure() && first.outcome != Outcome::Error {
            for k in 1..=self.reruns {
                attempts += 1;
                let again = self.child(case, k + 1);
                if !again.outcome.is_failure() {
                    let mut r = again;
                    r.outcome = Outcome::Flake;
                    r.message = format!(
                        "{} on attempt 1, then passed on rerun {k}: {}",
                        first.outcome.as_str(),
                        first.message
                    );
                    first = r;
                    break;
                }
            }
        }
        first.attempts = attempts;
        first.wall_s = t.elapsed().as_secs_f64();
        first
    }

    /// One child process for the case.
    fn child(&self, case: &Case, attempt: u32) -> CaseResult {
        self.child_in(case, attempt, self.images)
    }

    /// One child process for the case, writing its images into `out`.
    fn child_in(&self, case: &Case, attempt: u32, out: &Path) -> CaseResult {
        let exe = match std::env::current_exe() {
            Ok(e) => e,
            Err(e) => return CaseResult::new(&case.name, Outcome::Crash, format!("{e}")),
        };
        let mut cmd = Command::new(exe);
        cmd.arg("check-case")
            .arg(&self.suite.path)
            .arg("--case")
            .arg(&case.name)
            .arg("--out")
            .arg(out)
            .arg("--attempt")
            .arg(attempt.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(d) = &self.device_arg {
            cmd.arg("--device").arg(d);
        }
        for s in self.sets {
            cmd.arg("--set").arg(s);
        }
        let mut child = match cmd.spawn() {
            Ok(c) => c,
            Err(e) => {
                return CaseResult::new(&case.name, Outcome::Crash, format!("cannot start: {e}"))
            }
        };
        // A signal that ends `check` ends its cases too (image_io's signal handler).
        let _registered = image_io::ChildGuard::register(child.id());
        let mut out_pipe = child.stdout.take().expect("piped");
        let mut err_pipe = child.stderr.take().expect("piped");
        let out_t = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out_pipe.read_to_string(&mut s);
            s
        });
        let err_t = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err_pipe.read_to_string(&mut s);
            s
        });
        let deadline = Instant::now() + Duration::from_secs_f64(self.suite.timeout_s);
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() > deadline => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(_) => break None,
            }
        };
        let stdout = out_t.join().unwrap_or_default();
        let stderr = err_t.join().unwrap_or_default();
        let Some(status) = status else {
            return CaseResult::new(
                &case.name,
                Outcome::Crash,
                format!("timed out after {} s", self.suite.timeout_s),
            );
        };
        let line = stdout
            .lines()
            .rev()
            .find_map(|l| l.strip_prefix(RESULT_PREFIX));
        if status.success() {
            if let Some(r) = line.and_then(|l| serde_json::from_str::<CaseResult>(l).ok()) {
                return r;
            }
        }
        let why = match status.code() {
            Some(c) => format!("exit status {c}"),
            None => {
                use std::os::unix::process::ExitStatusExt as _;
                format!("killed by signal {}", status.signal().unwrap_or(0))
            }
        };
        CaseResult::new(
            &case.name,
            Outcome::Crash,
            format!(
                "{}: {why}",
                error_line(&stderr).unwrap_or_else(|| "no result".into())
            ),
        )
    }
}

const RESULT_PREFIX: &str = "SPECULA-CASE ";

/// The line that says why a child failed: its panic, its `specula:` error, or its last line.
pub fn error_line(stderr: &str) -> Option<String> {
    let lines: Vec<&str> = stderr
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    if let Some(i) = lines.iter().position(|l| l.contains("panicked at")) {
        let what = lines.get(i + 1).copied().unwrap_or("");
        return Some(format!("{} {what}", lines[i]).trim().to_string());
    }
    if let Some(l) = lines.iter().rev().find(|l| l.starts_with("specula: ")) {
        return Some(l.trim_start_matches("specula: ").to_string());
    }
    lines.last().map(|l| l.to_string())
}

/// The scene of a case with its overrides applied to the TOML table before parsing, so
/// that errors name the scene file and the key. `{data}` in an override is the data directory.
pub fn case_scene(suite: &Suite, case: &Case) -> Result<Scene> {
    // Absolute, since the scene resolves relative paths against its own directory.
    let data = std::path::absolute(&suite.data_dir)
        .unwrap_or_else(|_| suite.data_dir.clone())
        .to_string_lossy()
        .replace('\\', "/");
    // The one override path every command uses (a glTF case included), each `set` named as
    // the case's.
    let sets: Vec<crate::scene::Override> = case
        .set
        .iter()
        .map(|s| crate::scene::Override {
            spec: s.replace("{data}", &data),
            origin: format!(
                "{}: case {}: set {}",
                suite.path.display(),
                case.name,
                s.trim()
            ),
        })
        .collect();
    Ok(crate::scene::load_with(&case.scene, &sets)?)
}

/// `--set`s that cannot apply to any scene (no `=`, a malformed key or value) fail before a
/// case runs, exit 2 with the key.
fn check_sets(sets: &[String]) -> Result<()> {
    for s in sets {
        let mut probe = toml::Table::new();
        match apply_override(&mut probe, s) {
            // An index into an array this empty table lacks is for the case's scene to say.
            Err(e) if !e.contains("does not exist") && !e.contains("is not an array") => {
                return Err(input(format!("--set: {e}")))
            }
            _ => {}
        }
    }
    Ok(())
}

/// FNV-1a (64-bit) of the RGBA8 bytes, row-major: `fnv1a64:` and 16 hex digits.
pub fn hash_rgba8(img: &image_io::Rgba8) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in img.pixels.as_flattened() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// A file name for a case's image.
fn image_name(case: &str, what: &str) -> String {
    format!("{case}-{what}.png")
}

/// Test hooks (`SPECULA_CHECK_INJECT=CASE:MODE`, debug builds only: `config::TestHooks`) so
/// the tests can reach the crash, flake and validation paths on a correct renderer: `panic`,
/// `exit` (status 1 after a `specula:` line), `panic-once` (panics on the first attempt
/// only), `validation` (adds one message), `hang` (sleeps an hour: the suite's timeout),
/// `nondeterministic` (the first pixel's red changes with the attempt: an image that differs
/// from itself, for `--bless`'s second render).
fn injected(case: &str) -> Option<String> {
    let v = crate::config::Config::get().hooks.check_inject.as_deref()?;
    v.split(',').find_map(|item| {
        let (c, mode) = item.split_once(':')?;
        (c == case).then(|| mode.to_string())
    })
}

/// `specula check-case` (hidden): render one case and print its result as one JSON line.
pub fn case_child(
    suite_path: &Path,
    case_name: &str,
    out: &Path,
    device: Option<String>,
    attempt: u32,
    sets: &[String],
) -> Result<u8> {
    let suite = suite::load(suite_path)?;
    let mut case = suite
        .cases
        .iter()
        .find(|c| c.name == case_name)
        .ok_or_else(|| input(format!("{}: no case {case_name:?}", suite_path.display())))?
        .clone();
    case.set.extend(sets.iter().cloned());
    let case = &case;
    let inject = injected(case_name);
    match inject.as_deref() {
        Some("panic") => panic!("injected panic in case {case_name}"),
        Some("panic-once") if attempt == 1 => panic!("injected panic on attempt 1"),
        Some("exit") => anyhow::bail!("injected failure in case {case_name}"),
        Some("hang") => std::thread::sleep(Duration::from_secs(3600)),
        _ => {}
    }
    let gpu = Gpu::new(&GpuOptions {
        validate: true,
        device: device.or_else(|| GpuOptions::from_env().device),
    })?;
    let mut r = CaseResult::new(case_name, Outcome::Pass, "");
    let Some((entry, expect)) = suite::resolve(&suite, case, &gpu.name, &gpu.driver) else {
        r.outcome = Outcome::Skip;
        r.message = format!("skipped: no expectation for this device ({})", gpu.name);
        println!("{RESULT_PREFIX}{}", serde_json::to_string(&r)?);
        return Ok(0);
    };
    r.entry = entry;
    if let Expect::Skip(why) = &expect {
        r.outcome = Outcome::Skip;
        r.message = format!("skipped: {why}");
        println!("{RESULT_PREFIX}{}", serde_json::to_string(&r)?);
        return Ok(0);
    }
    // A scene that does not load or cannot be rendered as given is the case's `error`.
    let input_error = |r: &mut CaseResult, e: anyhow::Error| -> Result<u8> {
        if !is_input_error(&e) {
            return Err(e);
        }
        r.outcome = Outcome::Error;
        r.message = format!("{e:#}").replace('\n', " ");
        println!("{RESULT_PREFIX}{}", serde_json::to_string(&r)?);
        Ok(0)
    };
    let scene = match case_scene(&suite, case) {
        Ok(s) => s,
        Err(e) => return input_error(&mut r, e),
    };
    let t0 = Instant::now();
    let (img, bits, gpu_ms) = {
        let renderer = match crate::render::Renderer::new(&gpu, &scene) {
            Ok(x) => x,
            Err(e) => return input_error(&mut r, e),
        };
        let stats = renderer.run()?;
        (
            renderer.read_output()?,
            renderer.read_output_bits(),
            stats.gpu_total_ms,
        )
    };
    r.gpu_ms = Some(gpu_ms);
    let mut bytes = bits.unwrap_or_else(|| img.to_srgb8());
    if inject.as_deref() == Some("nondeterministic") {
        // A different first pixel on every attempt: an image that differs from itself.
        if let Some(p) = bytes.pixels.first_mut() {
            p[0] = p[0].wrapping_add(attempt as u8);
        }
    }
    // What made the image, as `render` writes it, and the revision: a blessed golden
    // is this file and keeps it.
    let mut prov = crate::provenance::Provenance::of(
        &gpu,
        &scene,
        Some(&case.scene),
        &case.set,
        t0.elapsed().as_secs_f64(),
    );
    prov.text
        .insert("revision".into(), crate::bench::revision());
    let actual_name = image_name(case_name, "actual");
    let actual_path = out.join(&actual_name);
    image_io::save_png8_with(&actual_path, &bytes, Some(&prov))?;
    r.actual = Some(actual_name);
    let mut problems: Vec<String> = Vec::new();
    match &expect {
        Expect::Skip(_) => unreachable!("returned above"),
        Expect::Hash(want) => {
            let got = hash_rgba8(&bytes);
            if &got != want {
                problems.push(format!("hash {got} != expected {want}"));
            }
            r.hash = Some(got);
            r.expected_hash = Some(want.clone());
        }
        Expect::Golden {
            paths,
            limits,
            ignore,
        } => {
            r.limits = Some(*limits);
            let own = (r.entry == "default")
                .then(|| suite::device_golden(&suite, &expect, &gpu.name, &gpu.driver))
                .flatten();
            // --bless writes the device's own copy, else the first golden of the list (the
            // one no two cases share; the others are accepted alternatives, read only).
            let missing: Vec<&PathBuf> = paths.iter().filter(|p| !p.exists()).collect();
            let to = own.as_ref().unwrap_or(&paths[0]);
            r.bless_to = Some(to.to_string_lossy().into_owned());
            r.hash = Some(hash_rgba8(&bytes));
            let outside = ignore
                .iter()
                .find(|c| {
                    u64::from(c.x) + u64::from(c.width) > u64::from(bytes.width)
                        || u64::from(c.y) + u64::from(c.height) > u64::from(bytes.height)
                })
                .copied();
            if let Some(c) = outside {
                r.bless_to = None;
                r.outcome = Outcome::Error;
                r.message = format!(
                    "{}: case {case_name}: ignore {{ x = {}, y = {}, w = {}, h = {} }} is outside the {}x{} image",
                    suite.path.display(),
                    c.x,
                    c.y,
                    c.width,
                    c.height,
                    bytes.width,
                    bytes.height
                );
                println!("{RESULT_PREFIX}{}", serde_json::to_string(&r)?);
                return Ok(0);
            }
            // What the PNG holds, as the goldens do.
            let actual = image_io::load_linear(&actual_path)?;
            // Each existing golden in turn: the first within the limits passes; else the
            // closest (lowest mean FLIP) is the one reported.
            struct Tried {
                path: PathBuf,
                figures: Option<Figures>,
                heat: Option<image_io::Rgba32f>,
                problems: Vec<String>,
            }
            let mut best: Option<Tried> = None;
            for path in paths.iter().filter(|p| p.exists()) {
                let golden = image_io::load_linear(path)?;
                let t = match metrics::measure_ignoring(&golden, &actual, limits, ignore) {
                    Err(e) => Tried {
                        path: path.clone(),
                        figures: None,
                        heat: None,
                        problems: vec![format!("{e} (golden {})", path.display())],
                    },
                    Ok((figures, heat)) => Tried {
                        path: path.clone(),
                        problems: limits.violations(&figures),
                        figures: Some(figures),
                        heat: Some(heat),
                    },
                };
                let pass = t.problems.is_empty();
                let better = best.as_ref().is_none_or(|b| {
                    let m = |t: &Tried| t.figures.map_or(f64::INFINITY, |f| f.mean_flip);
                    m(&t) < m(b)
                });
                if pass || better {
                    best = Some(t);
                }
                if pass {
                    break;
                }
            }
            match best {
                None => {
                    r.golden_missing = true;
                    r.golden_path = Some(paths[0].to_string_lossy().into_owned());
                    for p in &missing {
                        problems.push(format!("missing golden {}", p.display()));
                    }
                }
                Some(t) => {
                    let golden_name = image_name(case_name, "golden");
                    std::fs::copy(&t.path, out.join(&golden_name))
                        .with_context(|| format!("cannot copy {}", t.path.display()))?;
                    r.golden = Some(golden_name);
                    r.golden_path = Some(t.path.to_string_lossy().into_owned());
                    r.golden_provenance = Some(crate::provenance::read(&t.path));
                    if let Some(heat) = &t.heat {
                        let heat_name = image_name(case_name, "flip");
                        image_io::save_png_srgb(&out.join(&heat_name), heat)?;
                        r.heat = Some(heat_name);
                    }
                    r.figures = t.figures;
                    if !t.problems.is_empty() {
                        problems.extend(t.problems);
                        if paths.len() > 1 {
                            problems.push(format!(
                                "none of the {} goldens matches (the closest is {}{})",
                                paths.len(),
                                t.path.display(),
                                if missing.is_empty() {
                                    String::new()
                                } else {
                                    format!(
                                        "; missing {}",
                                        missing
                                            .iter()
                                            .map(|p| p.display().to_string())
                                            .collect::<Vec<_>>()
                                            .join(", ")
                                    )
                                }
                            ));
                        }
                    }
                }
            }
        }
    }
    let mut messages: Vec<String> = gpu.messages().iter().map(|m| m.to_string()).collect();
    if inject.as_deref() == Some("validation") {
        messages
            .push("validation error: [injected] a message injected by SPECULA_CHECK_INJECT".into());
    }
    if !messages.is_empty() {
        r.outcome = Outcome::Validation;
        let more = if messages.len() > 1 {
            format!(" (and {} more)", messages.len() - 1)
        } else {
            String::new()
        };
        r.message = format!("{}{more}", messages[0].replace('\n', " "));
        if !problems.is_empty() {
            r.message += &format!("; also {}", problems.join(", "));
        }
    } else if !problems.is_empty() {
        r.outcome = Outcome::Fail;
        r.message = problems.join(", ");
    }
    println!("{RESULT_PREFIX}{}", serde_json::to_string(&r)?);
    Ok(0)
}

/// Whether `e` is about the input (a scene, an override, an image it names), not the
/// renderer or the device.
fn is_input_error(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<InputError>() || c.is::<crate::scene::SceneError>() || c.is::<image_io::ImageError>()
    })
}

/// `specula diff A B` with limits: prints the figures; 1 when over a limit.
pub fn diff(
    a: &Path,
    b: &Path,
    limits: &Limits,
    crop: Option<Crop>,
    heatmap: Option<&Path>,
) -> Result<u8> {
    if let Some(d) = limits.delta.filter(|d| !(0.0..1.0).contains(d)) {
        return Err(input(format!("--delta: must be in [0, 1), got {d}")));
    }
    let mut ia = image_io::load_linear(a)?;
    let mut ib = image_io::load_linear(b)?;
    if let Some(c) = crop {
        ia =
            metrics::crop(&ia, c).map_err(|e| input(format!("--crop: {} ({})", e, a.display())))?;
        ib =
            metrics::crop(&ib, c).map_err(|e| input(format!("--crop: {} ({})", e, b.display())))?;
    }
    let (f, heat) = metrics::measure(&ia, &ib, limits).map_err(|e| input(format!("{e}")))?;
    let mut line = format!(
        "rmse {:.6}  psnr {:.2} dB  flip {:.6}",
        f.rmse,
        metrics::psnr(f.rmse),
        f.mean_flip
    );
    if let (Some((p, _)), Some(v)) = (limits.percentile, f.percentile) {
        line += &format!("  p{p} {v:.6}");
    }
    if limits.max_pixels.is_some() {
        line += &format!("  pixels>{} {} of {}", f.delta, f.pixels_over, f.pixels);
    }
    println!("{line}");
    // Where the files' provenance (render's header attributes or text chunks) differs.
    let (pa, pb) = (crate::provenance::read(a), crate::provenance::read(b));
    if !pa.is_empty() || !pb.is_empty() {
        for d in crate::provenance::differences(&pa, &pb) {
            println!("provenance differs: {d}");
        }
    }
    if let Some(h) = heatmap {
        image_io::save(h, &heat)?;
    }
    let v = limits.violations(&f);
    for x in &v {
        println!("over the limit: {x}");
    }
    Ok(if v.is_empty() { 0 } else { 1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_from_the_ci_variables() {
        use crate::config::Config;
        let cfg = |i: Option<&str>, t: Option<&str>, j: Option<&str>| Config {
            ci_node_index: i.map(String::from),
            ci_node_total: t.map(String::from),
            job_completion_index: j.map(String::from),
            ..Config::default()
        };
        assert_eq!(
            shard_from("auto", &cfg(Some("2"), Some("3"), None)),
            Ok((2, 3))
        );
        assert_eq!(
            shard_from("auto/4", &cfg(None, None, Some("0"))),
            Ok((1, 4))
        );
        assert_eq!(
            shard_from("auto/4", &cfg(None, None, Some("3"))),
            Ok((4, 4))
        );
        assert_eq!(shard_from("2/5", &cfg(None, None, None)), Ok((2, 5)));
        for (s, c, want) in [
            (
                "auto",
                cfg(None, Some("3"), None),
                "CI_NODE_INDEX is not set",
            ),
            (
                "auto",
                cfg(Some("1"), None, None),
                "CI_NODE_TOTAL is not set",
            ),
            (
                "auto",
                cfg(Some("0"), Some("3"), None),
                "expected 1 <= CI_NODE_INDEX",
            ),
            (
                "auto",
                cfg(Some("4"), Some("3"), None),
                "expected 1 <= CI_NODE_INDEX",
            ),
            (
                "auto",
                cfg(Some("x"), Some("3"), None),
                "CI_NODE_INDEX=\"x\" is not a whole number",
            ),
            (
                "auto/3",
                cfg(None, None, None),
                "JOB_COMPLETION_INDEX is not set",
            ),
            ("auto/3", cfg(None, None, Some("3")), "expected 0 to 2"),
            ("auto/3", cfg(None, None, Some("-1")), "not a whole number"),
            ("auto/0", cfg(None, None, Some("0")), "expected auto/N"),
            ("auto/x", cfg(None, None, Some("0")), "expected auto/N"),
        ] {
            let e = shard_from(s, &c).unwrap_err();
            assert!(e.contains(want), "{s}: {e}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn balancing_puts_the_longest_first_into_the_lightest_shard() {
        let d: std::collections::HashMap<String, f64> = [
            ("a", 5.0),
            ("b", 4.0),
            ("c", 3.0),
            ("d", 3.0),
            ("e", 2.0),
            ("f", 1.0),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        // By hand: a->0 (5), b->1 (4), c->1 (7), d->0 (8), e->1 (9), f->0 (9).
        assert_eq!(
            balance(&["a", "b", "c", "d", "e", "f"], &d, 2),
            [0, 1, 1, 0, 1, 0]
        );
        // One long case among short ones: by count (every other case) one shard has it and
        // two more, 12 s against 3 s; by duration it is alone, 10 s against 5 s.
        let d: std::collections::HashMap<String, f64> = [
            ("h", 10.0),
            ("s1", 1.0),
            ("s2", 1.0),
            ("s3", 1.0),
            ("s4", 1.0),
            ("s5", 1.0),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let names = ["h", "s1", "s2", "s3", "s4", "s5"];
        let to = balance(&names, &d, 2);
        let load = |s: usize| -> f64 {
            names
                .iter()
                .zip(&to)
                .filter(|(_, &t)| t == s)
                .map(|(n, _)| d[*n])
                .sum()
        };
        assert_eq!((load(0), load(1)), (10.0, 5.0));
        // Cases the earlier run did not have go by count, after the known ones.
        let to = balance(&["h", "new1", "s1", "new2", "new3"], &d, 2);
        // h->0, s1->1; then counts 1,1: new1->0, new2->1, new3->0.
        assert_eq!(to, [0, 0, 1, 1, 0]);
        // Every case lands in exactly one of n shards, n larger than the cases too.
        let to = balance(&names, &d, 9);
        assert!(to.iter().all(|&s| s < 9));
    }

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("1/1"), Ok((1, 1)));
        assert_eq!(parse_shard("3/4"), Ok((3, 4)));
        for bad in ["0/4", "5/4", "1", "a/b", "1/0"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn fnv1a64_of_known_bytes() {
        // FNV-1a 64 of the bytes "a", "b", "c", "d" (one RGBA pixel) is 0xce7b7a9af21b6a3c...
        // checked here against the definition computed by hand below in u128 arithmetic.
        let img = image_io::Rgba8 {
            width: 1,
            height: 1,
            pixels: vec![*b"abcd"],
        };
        let mut h: u128 = 14_695_981_039_346_656_037;
        for b in b"abcd" {
            h ^= u128::from(*b);
            h = (h * 1_099_511_628_211) % (1u128 << 64);
        }
        assert_eq!(hash_rgba8(&img), format!("fnv1a64:{:016x}", h as u64));
        // The empty input is the offset basis.
        let empty = image_io::Rgba8 {
            width: 0,
            height: 0,
            pixels: vec![],
        };
        assert_eq!(hash_rgba8(&empty), "fnv1a64:cbf29ce484222325");
    }

    #[test]
    fn error_lines_from_children() {
        let panic = "thread 'main' panicked at src/x.rs:3:4:\ninjected panic\nnote: run with RUST_BACKTRACE=1\n";
        assert_eq!(
            error_line(panic).unwrap(),
            "thread 'main' panicked at src/x.rs:3:4: injected panic"
        );
        let scene = "warn something\nspecula: /s/a.toml:1:8: expected `]`\n";
        assert_eq!(error_line(scene).unwrap(), "/s/a.toml:1:8: expected `]`");
        assert_eq!(error_line("").as_deref(), None);
    }

    #[test]
    fn ignored_pixels_count_for_nothing() {
        use image_io::Rgba32f;
        // b differs from a in one 2x2 block at (4, 4), by 0.5 in linear red.
        let a = Rgba32f::filled(16, 8, [0.25, 0.25, 0.25, 1.0]);
        let mut b = a.clone();
        for (x, y) in [(4, 4), (5, 4), (4, 5), (5, 5)] {
            b.pixels[y * 16 + x][0] = 0.75;
        }
        let limits = Limits::default();
        let (all, _) = metrics::measure(&a, &b, &limits).unwrap();
        assert_eq!(all.pixels, 128);
        assert!(all.rmse > 0.0 && all.mean_flip > 0.0);
        // The same call with no region is the same figures, bit for bit.
        let (none, _) = metrics::measure_ignoring(&a, &b, &limits, &[]).unwrap();
        assert_eq!(none, all);
        // The block ignored: RMSE over the other 124 pixels is 0.
        let block = Crop {
            x: 4,
            y: 4,
            width: 2,
            height: 2,
        };
        let (f, heat) = metrics::measure_ignoring(&a, &b, &limits, &[block]).unwrap();
        assert_eq!(f.pixels, 124);
        assert_eq!(f.rmse, 0.0);
        assert_eq!(heat.pixels[4 * 16 + 4], [0.2, 0.2, 0.2, 1.0]);
        // Another region ignored: the RMSE is the block's squared error over the kept
        // pixels, in display (sRGB-encoded) values.
        let corner = Crop {
            x: 0,
            y: 0,
            width: 4,
            height: 2,
        };
        let (f, _) = metrics::measure_ignoring(&a, &b, &limits, &[corner]).unwrap();
        assert_eq!(f.pixels, 120);
        let d = f64::from(image_io::srgb_encode(0.75)) - f64::from(image_io::srgb_encode(0.25));
        let want = (4.0 * d * d / (3.0 * 120.0)).sqrt();
        assert!((f.rmse - want).abs() < 1e-6, "{} vs {want}", f.rmse);
        // Everything ignored: zeros, not NaN.
        let whole = Crop {
            x: 0,
            y: 0,
            width: 16,
            height: 8,
        };
        let (f, _) = metrics::measure_ignoring(&a, &b, &limits, &[whole]).unwrap();
        assert_eq!((f.pixels, f.rmse, f.mean_flip), (0, 0.0, 0.0));
    }

    #[test]
    fn shell_words_quote_what_they_must() {
        assert_eq!(shell_word("tests/suite.toml"), "tests/suite.toml");
        assert_eq!(shell_word("^(a|b)$"), "'^(a|b)$'");
        assert_eq!(shell_word("it's"), "'it'\\''s'");
    }
}
