//! `specula bench`: per-pass GPU times of a scene's frame, and the studies of speed against
//! error, one file each: `filters`, `convergence`, `mirror_sizes`, `accum_overhead`,
//! `transparency`, `subdivision`, `precision`. Here the frame bench and the statistics they share.

pub mod accum_overhead;
pub mod compare;
pub mod convergence;
pub mod filters;
pub mod history;
pub mod machine;
pub mod mirror_sizes;
pub mod output;
pub mod plot;
pub mod precision;
pub mod scene_args;
pub mod stats;
pub mod subdivision;
pub mod sweep;
pub mod trace;
pub mod transparency;

pub use stats::Spread;

use crate::cli::{open_gpu, validation_status};
use crate::graph::{self, execute::FrameStats};
use crate::render::Renderer;
use crate::{image_io, InputError};
use anyhow::Result;
use output::say;
use std::path::PathBuf;
use std::time::Instant;
use trace::TracedFrame;

pub struct BenchArgs {
    pub scene: Option<PathBuf>,
    /// Speed against error of the filter modes (`filters`) instead of per-pass times.
    pub filters: bool,
    pub frames: u32,
    /// Frames run before measuring (the first pays for the driver's shader compilation).
    pub warmup: u32,
    /// Keep measuring past `frames` until this many seconds have passed.
    pub min_time: f64,
    /// One row per frame and pass.
    pub csv: Option<PathBuf>,
    /// Chrome trace / Perfetto JSON of the measured frames.
    pub trace: Option<PathBuf>,
    /// Store this run under a name (`specula-baselines/NAME.json`).
    pub save_baseline: Option<String>,
    /// Compare with a saved run (a name, or a bench JSON file).
    pub baseline: Option<String>,
    /// Interleave the frames of another scene and compare it with this one.
    pub versus: Option<PathBuf>,
    /// The change, in percent, a verdict needs.
    pub threshold: f64,
    /// Exit 1 when something regressed.
    pub fail_on_regression: bool,
    /// Refuse a baseline from another machine or driver (exit 2) instead of warning.
    pub strict: bool,
    /// Append the run to this history directory and print the trend (`history`).
    pub history: Option<PathBuf>,
    /// Where the JSON goes: a file, or `-` for standard output (then no text goes there).
    pub json: Option<PathBuf>,
    /// No text for people on standard output (warnings and errors still go to stderr).
    pub quiet: bool,
    pub size: Option<(u32, u32)>,
    /// `--set key=value` on every scene, then `--seed` as `output.seed`.
    pub sets: Vec<String>,
    pub seed: Option<u64>,
    pub validate: bool,
    pub device: Option<String>,
}

/// Median, min and max of `v` (sorted in place).
pub fn summary(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (
        median,
        v.first().copied().unwrap_or(0.0),
        v.last().copied().unwrap_or(0.0),
    )
}

/// Median time of `f` over `n` runs, in microseconds.
fn time_us(n: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    summary(&mut t).0
}

pub fn bench(a: &BenchArgs) -> Result<u8> {
    let scene = a.load_scene(a.scene.as_deref())?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    if a.filters {
        return filters_study(a, &gpu, &scene);
    }
    check_frame_args(a)?;
    let baseline = a.baseline.as_deref().map(load_baseline).transpose()?;
    if let Some((name, base)) = &baseline {
        check_machine(a, name, base, &gpu)?;
    }
    // Preparation: scene to ready-to-run (assets loaded, plan compiled, passes built).
    let t0 = Instant::now();
    let mut r = Renderer::new(&gpu, &scene)?;
    let prepare_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (first, frames, other_frames) = match &a.versus {
        Some(p) => {
            let other = a.load_scene(Some(p))?;
            let (r2, m) = measure_versus(&gpu, r, &scene, &other, a)?;
            r = r2;
            m
        }
        None => measure(&r, None, a)?,
    };
    let compile_us = time_us(200, || {
        let _ = graph::compile(&r.layout.desc);
    });
    let synthetic = graph::synthetic(200);
    let compile_200_us = time_us(50, || {
        let _ = graph::compile(&synthetic);
    });

    say!(
        a,
        "device: {} ({}); {}x{}, {} frames after {} warm-up frame(s){}",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        frames.len(),
        a.warmup,
        if a.versus.is_some() {
            ", interleaved with --versus (two rounds, ABBA)"
        } else {
            ""
        },
    );
    let series = series_of(&frames);
    let rows = print_table(&series, a.talk());
    let once = once_per_scene(&r, &first);
    if a.talk() {
        print_once(&once, &first);
    }
    let modules = crate::shader_compile::modules_compiled();
    let pipelines = crate::vk::pipeline::pipelines_created();
    say!(a, "graph compile: {compile_us:.1} us (this scene), {compile_200_us:.1} us (synthetic 200 passes)");
    say!(
        a,
        "prepare (scene to ready-to-run, once per scene): {prepare_ms:.1} ms"
    );
    say!(
        a,
        "shading modules translated at run time: {modules} (one per stage and variant); graphics pipelines created: {pipelines}"
    );
    say!(
        a,
        "image memory: {:.2} MiB",
        r.image_bytes() as f64 / (1 << 20) as f64
    );
    if let Some(path) = &a.csv {
        image_io::write_bytes_atomic(path, csv(&frames).as_bytes())?;
    }
    if let Some(path) = &a.trace {
        let t = trace::trace(r.desc(), &frames);
        image_io::write_bytes_atomic(path, serde_json::to_string(&t)?.as_bytes())?;
    }
    let total = |k: &str| {
        series
            .iter()
            .find(|s| s.name == k)
            .map_or(0.0, |s| Spread::of(&s.samples).p50)
    };
    let hash = scene_hash(a.scene.as_deref());
    // The comparisons first: their verdicts go into the JSON as well as onto the screen.
    let comparisons = comparisons(
        a,
        baseline.as_ref(),
        &series,
        other_frames.as_deref(),
        &hash,
    );
    let body = serde_json::json!({
        "timestamp": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64()),
        "timestamp_period_ns": gpu.timestamp_period(),
        "width": scene.output.width, "height": scene.output.height,
        "frames": frames.len(), "warmup": a.warmup,
        "passes": rows,
        "gpu_total_ms": total(GPU_TOTAL), "submit_wait_ms": total(WALL), "record_ms": total(RECORD),
        "compile_us": compile_us, "compile_200_passes_us": compile_200_us, "prepare_ms": prepare_ms,
        "image_bytes": r.image_bytes(),
        "shading_modules": modules, "graphics_pipelines": pipelines,
        "first_frame_gpu_ms": first.gpu_total_ms,
        "once_per_scene": once.iter().map(|(name, ms)| serde_json::json!({"name": name, "gpu_ms": ms})).collect::<Vec<_>>(),
        "comparisons": comparisons.iter().map(|c| serde_json::json!({
            "against": c.against, "name": c.name, "threshold_pct": a.threshold, "rows": c.rows,
        })).collect::<Vec<_>>(),
    });
    let mut doc = BenchArgs::json_value(a.json_header(&gpu, "frame", &scene.path), body);
    let mut trends = None;
    if let Some(dir) = &a.history {
        let stored = serde_json::to_string_pretty(&doc)?;
        let (line, t, json) = history::trends(dir, &doc, a.threshold);
        history::append(dir, &revision(), &stored)?;
        doc["history"] = json;
        trends = Some((line, t));
    }
    let text = serde_json::to_string_pretty(&doc)?;
    if let Some(name) = &a.save_baseline {
        let dir = compare::baseline_dir();
        std::fs::create_dir_all(&dir)
            .map_err(|e| InputError(format!("{}: --save-baseline: {e}", dir.display())))?;
        let path = compare::baseline_path(name);
        image_io::write_bytes_atomic(&path, text.as_bytes())?;
        say!(a, "saved baseline {name} ({})", path.display());
    }
    let mut regressed = false;
    for c in &comparisons {
        say!(a, "{}", c.title);
        if a.talk() {
            print_comparison(&c.rows, c.columns);
        }
        regressed |= c.rows.iter().any(|r| {
            r.change
                .is_some_and(|c| c.verdict == compare::Verdict::Regressed)
        });
    }
    if let Some((line, t)) = &trends {
        say!(a, "{line}");
        if a.talk() {
            history::print(t, a.threshold);
        }
        let flagged: Vec<String> = t
            .iter()
            .filter_map(|t| {
                let c = t.change.filter(|c| history::flagged(c, a.threshold))?;
                Some(format!("{} {:+.1}%", t.name, c.pct))
            })
            .collect();
        if !flagged.is_empty() {
            eprintln!(
                "warning: --history: a lasting change (change-point test, p < {}): {}",
                history::ALPHA,
                flagged.join(", ")
            );
        }
    }
    a.emit_json(&text)?;
    drop(r);
    let status = validation_status(&gpu);
    Ok(if status == 0 && regressed && a.fail_on_regression {
        1
    } else {
        status
    })
}

/// SPECULA_REFERENCE_FACTOR (default 8): a whole number from 1 whose reference image stays
/// within the largest output side; anything else is refused (it wrapped around before).
fn reference_factor(scene: &crate::scene::Scene) -> Result<u32> {
    let Some(v) = &crate::config::Config::get().reference_factor else {
        return Ok(8);
    };
    let side = scene.output.width.max(scene.output.height);
    let max = (crate::image_io::MAX_IMAGE_SIDE / side.max(1)).max(1);
    match v.to_str().and_then(|v| v.trim().parse::<u32>().ok()) {
        Some(f) if (1..=max).contains(&f) => Ok(f),
        _ => Err(InputError(format!(
            "SPECULA_REFERENCE_FACTOR: must be a whole number from 1 to {max} (the reference of a {side}-pixel side stays within {}), got {:?}",
            crate::image_io::MAX_IMAGE_SIDE,
            v.to_string_lossy()
        ))
        .into()),
    }
}

/// `bench --filters`: each texture filter's shade time against its error, from a
/// supersampled reference (SPECULA_REFERENCE_FACTOR sub-pixel samples per axis, default 8).
fn filters_study(a: &BenchArgs, gpu: &crate::vk::Gpu, scene: &crate::scene::Scene) -> Result<u8> {
    let factor = reference_factor(scene)?;
    let rows = filters::run(gpu, scene, a.frames, factor)?;
    say!(
        a,
        "device: {} ({}); {}x{}, shade pass median over {} frames; reference {factor}x{factor} supersampled, mip off",
        gpu.name, gpu.driver, scene.output.width, scene.output.height, a.frames
    );
    say!(a, "{}", filters::table(&rows).trim_end());
    if let Some(plot) = filters::write_outputs(&rows, a, gpu, &scene.path)? {
        say!(a, "plot: {}", plot.display());
    }
    Ok(validation_status(gpu))
}

/// The frame bench's own flags, checked before anything renders (one line, exit 2).
fn check_frame_args(a: &BenchArgs) -> Result<()> {
    if !(a.threshold.is_finite() && (0.0..=MAX_THRESHOLD_PCT).contains(&a.threshold)) {
        return Err(InputError(format!(
            "--threshold: must be a percentage from 0 to {MAX_THRESHOLD_PCT}, got {}",
            a.threshold
        ))
        .into());
    }
    if !(a.min_time.is_finite() && a.min_time >= 0.0) {
        return Err(InputError(format!(
            "--min-time: must be a number of seconds >= 0, got {}",
            a.min_time
        ))
        .into());
    }
    if let Some(d) = a.history.as_deref().filter(|d| d.exists() && !d.is_dir()) {
        return Err(InputError(format!(
            "{}: --history: not a directory (the history is a directory of runs)",
            d.display()
        ))
        .into());
    }
    if let Some(n) = a
        .save_baseline
        .as_deref()
        .filter(|n| !compare::valid_name(n))
    {
        return Err(InputError(format!(
            "--save-baseline: {n:?}: a name of letters, digits, '-', '_' and '.'"
        ))
        .into());
    }
    Ok(())
}

/// The version of `bench --json`'s layout (2: percentiles, raw samples and provenance).
pub const SCHEMA: &str = "specula-bench/2";

/// Run the first frame (the once-per-scene passes run in it alone), the warm-up frames,
/// then measure `frames` steady frames (and more until `min_time`). With `other`, the two
/// scenes' frames are measured in pairs whose order alternates, A B, B A, A B, ... (ABBA):
/// each scene runs first in half the pairs and second in the other half, so what the
/// position in a pair costs or saves falls on both alike, and so does a load that rises or
/// falls through the run.
pub(crate) fn measure(
    r: &Renderer,
    other: Option<&Renderer>,
    a: &BenchArgs,
) -> Result<(FrameStats, Vec<TracedFrame>, Option<Vec<TracedFrame>>)> {
    round(r, other, a.warmup, a.frames as usize, a.min_time)
}

/// One round of [`measure`]: `frames` frames (and more until `min_time` seconds).
fn round(
    r: &Renderer,
    other: Option<&Renderer>,
    warmup: u32,
    frames: usize,
    min_time: f64,
) -> Result<(FrameStats, Vec<TracedFrame>, Option<Vec<TracedFrame>>)> {
    let first = r.run()?;
    if let Some(o) = other {
        o.run()?;
    }
    for k in 0..warmup as usize {
        for s in pair(r, other, k).into_iter().flatten() {
            s.run()?;
        }
    }
    let start = Instant::now();
    let mut measured = Vec::new();
    let mut others = other.map(|_| Vec::new());
    let run = |r: &Renderer| -> Result<TracedFrame> {
        let start_us = start.elapsed().as_secs_f64() * 1e6;
        Ok(TracedFrame {
            start_us,
            stats: r.run()?,
        })
    };
    while measured.len() < frames || start.elapsed().as_secs_f64() < min_time {
        let k = measured.len();
        for (s, is_other) in pair(r, other, k)
            .into_iter()
            .zip([k % 2 == 1, k % 2 == 0])
            .filter_map(|(s, o)| Some((s?, o)))
        {
            let f = run(s)?;
            match others.as_mut() {
                Some(v) if is_other => v.push(f),
                _ => measured.push(f),
            }
        }
    }
    Ok((first, measured, others))
}

/// The `k`-th pair's order (see [`measure`]): this scene first in even pairs, the other
/// first in odd ones.
fn pair<'a, 'g>(
    r: &'a Renderer<'g>,
    other: Option<&'a Renderer<'g>>,
    k: usize,
) -> [Option<&'a Renderer<'g>>; 2] {
    match other {
        Some(o) if k % 2 == 1 => [Some(o), Some(r)],
        _ => [Some(r), other],
    }
}

/// `--versus`: this scene (`r`, already prepared) against `other`, in two rounds whose
/// every ordering is the mirror of the other's. A renderer's first frame fixes something
/// that lasts: on lavapipe, whichever of two renderers runs its first frame first records
/// its command buffers about 10% slower for the rest of the run, whatever the pairs' order
/// after it (the driver's command storage, allocated on the host in that first frame). So
/// the first round runs this scene's first frame first and the second round, with both
/// scenes prepared afresh, the other's; each round measures half the frames in ABBA pairs.
/// The renderer of the second round (whose plan the trace and the once-per-scene lines
/// describe, the same plan as the first's) comes back with the frames of both rounds.
#[allow(clippy::type_complexity)]
fn measure_versus<'g>(
    gpu: &'g crate::vk::Gpu,
    r: Renderer<'g>,
    scene: &crate::scene::Scene,
    other: &crate::scene::Scene,
    a: &BenchArgs,
) -> Result<(
    Renderer<'g>,
    (FrameStats, Vec<TracedFrame>, Option<Vec<TracedFrame>>),
)> {
    let n = a.frames as usize;
    let (first_half, second_half) = (n.div_ceil(2), n / 2);
    let o = Renderer::new(gpu, other)?;
    let (first, mut frames, others) = round(&r, Some(&o), a.warmup, first_half, a.min_time / 2.0)?;
    let mut others = others.expect("a round with another scene");
    drop(o);
    drop(r);
    if second_half == 0 {
        // One frame asked for: a second round has nothing to measure (and no mirror).
        return Ok((Renderer::new(gpu, scene)?, (first, frames, Some(others))));
    }
    // The mirror: the other scene prepared and run first, and first in the first pair.
    let o = Renderer::new(gpu, other)?;
    let r = Renderer::new(gpu, scene)?;
    let (_, theirs, mine) = round(&o, Some(&r), a.warmup, second_half, a.min_time / 2.0)?;
    // The second round's clock starts again: its frames follow the first's in the trace.
    let offset = frames
        .iter()
        .chain(&others)
        .map(|f| f.start_us + (f.stats.record_ms + f.stats.submit_wait_ms) * 1e3)
        .fold(0.0, f64::max);
    let shift = |mut f: TracedFrame| {
        f.start_us += offset;
        f
    };
    frames.extend(
        mine.expect("a round with another scene")
            .into_iter()
            .map(shift),
    );
    others.extend(theirs.into_iter().map(shift));
    Ok((r, (first, frames, Some(others))))
}

/// The passes of the first frame that steady frames skip, with their GPU time in it.
fn once_per_scene(r: &Renderer, first: &FrameStats) -> Vec<(String, f64)> {
    let Some((_, steady)) = r.steady() else {
        return Vec::new();
    };
    first
        .passes
        .iter()
        .filter(|p| {
            steady
                .culled
                .iter()
                .any(|c| c.pass == p.pass && c.reason == graph::steady::RAN_ONCE)
        })
        .map(|p| (p.name.clone(), p.gpu_ms))
        .collect()
}

/// The once-per-scene lines: each pass the first frame alone runs, and their sum.
fn print_once(once: &[(String, f64)], first: &FrameStats) {
    if once.is_empty() {
        return;
    }
    let sum: f64 = once.iter().map(|(_, ms)| ms).sum();
    println!(
        "once per scene, in the first frame only ({} passes, {sum:.3} ms GPU; that frame {:.3} ms):",
        once.len(),
        first.gpu_total_ms
    );
    for (name, ms) in once {
        println!("  {name:<26} {ms:>9.3}");
    }
}

/// One measured quantity: a pass, or a frame total, and its samples in ms.
pub struct Series {
    pub name: String,
    pub kind: String,
    pub samples: Vec<f64>,
}

pub(crate) const GPU_TOTAL: &str = "gpu total (first to last stamp)";
const WALL: &str = "submit to fence (wall)";
const RECORD: &str = "cpu record";

/// Every pass's samples, then the frame's totals.
pub(crate) fn series_of(frames: &[TracedFrame]) -> Vec<Series> {
    let stats: Vec<&FrameStats> = frames.iter().map(|f| &f.stats).collect();
    let mut v: Vec<Series> = stats[0]
        .passes
        .iter()
        .enumerate()
        .map(|(i, p)| Series {
            name: p.name.clone(),
            kind: p.kind.into(),
            samples: stats.iter().map(|f| f.passes[i].gpu_ms).collect(),
        })
        .collect();
    type Total = (&'static str, fn(&FrameStats) -> f64);
    let totals: [Total; 3] = [
        (GPU_TOTAL, |f| f.gpu_total_ms),
        (WALL, |f| f.submit_wait_ms),
        (RECORD, |f| f.record_ms),
    ];
    for (name, get) in totals {
        v.push(Series {
            name: name.into(),
            kind: "frame".into(),
            samples: stats.iter().map(|f| get(f)).collect(),
        });
    }
    v
}

/// The percentile table, a noise warning, and the JSON rows.
fn print_table(series: &[Series], talk: bool) -> Vec<serde_json::Value> {
    if talk {
        println!(
            "{:<28} {:>9} {:>9} {:>9} {:>9}",
            "pass", "p50 ms", "p5 ms", "p95 ms", "MAD ms"
        );
    }
    let mut rows = Vec::new();
    let mut noisy = Vec::new();
    for Series {
        name,
        kind,
        samples,
    } in series
    {
        let s = Spread::of(samples);
        let mark = if s.relative_mad() > stats::NOISY {
            noisy.push(format!("{name} ({:.1}%)", 100.0 * s.relative_mad()));
            " !"
        } else {
            ""
        };
        if talk {
            println!(
                "{name:<28} {:>9.3} {:>9.3} {:>9.3} {:>9.3}{mark}",
                s.p50, s.p5, s.p95, s.mad
            );
        }
        rows.push(serde_json::json!({
            "name": name, "kind": kind, "median_ms": s.p50, "min_ms": s.min, "max_ms": s.max,
            "p5_ms": s.p5, "p95_ms": s.p95, "mad_ms": s.mad, "samples_ms": samples,
        }));
    }
    if !noisy.is_empty() {
        eprintln!(
            "warning: MAD over {:.0}% of the median (noisy; more --frames or a quieter machine): {}",
            100.0 * stats::NOISY,
            noisy.join(", ")
        );
    }
    rows
}

/// A comparison of this run: against a saved baseline or an interleaved `--versus` scene.
struct Comparison {
    against: &'static str,
    name: String,
    title: String,
    /// The columns of the two medians: what is compared against, then what is compared.
    columns: (&'static str, &'static str),
    rows: Vec<Compared>,
}

/// The comparisons the flags ask for (a baseline of another scene is compared with a warning).
fn comparisons(
    a: &BenchArgs,
    baseline: Option<&(String, Baseline)>,
    series: &[Series],
    other_frames: Option<&[TracedFrame]>,
    hash: &str,
) -> Vec<Comparison> {
    let mut v = Vec::new();
    if let Some((name, base)) = baseline {
        if base.hash != hash {
            eprintln!("warning: baseline {name} is of another scene (hash {} here {hash}): the comparison is across scenes", base.hash);
        }
        v.push(Comparison {
            against: "baseline",
            name: name.clone(),
            title: format!("against baseline {name} (change of the median, 95% interval):"),
            columns: ("baseline ms", "this ms"),
            rows: comparison(&base.series, series, a.threshold),
        });
    }
    if let (Some(other), Some(path)) = (other_frames, &a.versus) {
        v.push(Comparison {
            against: "versus",
            name: path.display().to_string(),
            title: format!(
                "{} against this scene, frames interleaved (change of the median, 95% interval):",
                path.display()
            ),
            columns: ("this ms", "other ms"),
            rows: comparison(series, &series_of(other), a.threshold),
        });
    }
    v
}

/// One quantity's line of a comparison: its change, or none when the baseline lacks it.
#[derive(serde::Serialize)]
struct Compared {
    name: String,
    /// The medians compared: the baseline's (none when it lacks the quantity), the candidate's.
    baseline_median_ms: Option<f64>,
    median_ms: f64,
    change: Option<compare::Change>,
}

/// Per quantity of `candidate`: the change against `baseline` and its verdict.
fn comparison(baseline: &[Series], candidate: &[Series], threshold: f64) -> Vec<Compared> {
    candidate
        .iter()
        .filter_map(|c| {
            let b = baseline.iter().find(|b| b.name == c.name);
            let change = match b {
                Some(b) => Some(compare::compare(&b.samples, &c.samples, threshold)?),
                None => None,
            };
            Some(Compared {
                name: c.name.clone(),
                baseline_median_ms: b.map(|b| Spread::of(&b.samples).p50),
                median_ms: Spread::of(&c.samples).p50,
                change,
            })
        })
        .collect()
}

/// Each quantity's two medians (the columns named by `columns`), its change and verdict.
fn print_comparison(rows: &[Compared], columns: (&str, &str)) {
    println!(
        "{:<28} {:>11} {:>11} {:>9}  {:<20}  verdict",
        "pass", columns.0, columns.1, "change", "95% interval"
    );
    for r in rows {
        let base = r
            .baseline_median_ms
            .map_or("-".to_string(), |m| format!("{m:.3}"));
        match r.change {
            None => println!(
                "{:<28} {base:>11} {:>11.3} (not in the baseline)",
                r.name, r.median_ms
            ),
            Some(ch) => println!(
                "{:<28} {base:>11} {:>11.3} {:>+8.1}%  [{:>+7.1}%, {:>+7.1}%]  {}",
                r.name,
                r.median_ms,
                ch.pct,
                ch.lo,
                ch.hi,
                ch.verdict.as_str()
            ),
        }
    }
}

/// The largest `--threshold`, in percent.
pub const MAX_THRESHOLD_PCT: f64 = 1000.0;
/// The largest baseline file read (16 MiB).
pub const MAX_BASELINE_BYTES: u64 = 16 << 20;
/// The most samples of one pass a baseline may hold (the bootstrap resamples each run 2000
/// times: more would take minutes, not seconds).
pub const MAX_BASELINE_SAMPLES: usize = 10_000;

/// A saved run: its scene hash, its series, and where it ran (device, driver, machine).
pub struct Baseline {
    pub hash: String,
    pub series: Vec<Series>,
    pub provenance: serde_json::Value,
}

/// A baseline from another machine or driver: a warning of one line naming what differs, or
/// with `--strict` a refusal (exit 2), before anything is measured.
fn check_machine(a: &BenchArgs, name: &str, base: &Baseline, gpu: &crate::vk::Gpu) -> Result<()> {
    let this = serde_json::json!({
        "device": gpu.name, "driver": gpu.driver, "machine": machine::describe(),
    });
    if let Some((then, now)) = machine::load_differs(&base.provenance, &this) {
        eprintln!(
            "warning: baseline {name} ran at a load of {then:.1}, this run at {now:.1}: on a CPU driver a verdict may be the load's (--versus measures both in one run)"
        );
    }
    let d = machine::differences(&base.provenance, &this);
    if d.is_empty() {
        return Ok(());
    }
    let what = format!(
        "baseline {name} was measured on another machine or driver ({})",
        d.join("; ")
    );
    if a.strict {
        return Err(InputError(format!("--baseline {name}: --strict: {what}")).into());
    }
    eprintln!("warning: {what}: the comparison is across machines");
    Ok(())
}

/// Read baseline `name_or_file` (exit 2, one line, when it is missing or not a bench JSON).
fn load_baseline(name_or_file: &str) -> Result<(String, Baseline)> {
    let path = compare::baseline_path(name_or_file);
    let bad = |what: String| InputError(format!("{}: --baseline: {what}", path.display()));
    let text = crate::image_io::read_input_text(&path, MAX_BASELINE_BYTES, "baseline")
        .map_err(|e| bad(e.to_string()))?;
    let base = parse_baseline(&text).map_err(bad)?;
    Ok((name_or_file.to_string(), base))
}

/// A baseline from the text of a bench JSON (`--json` or `--save-baseline` wrote it): its
/// passes' samples, its scene hash and where it ran; the error says what is wrong, in one
/// line (the caller names the file).
pub fn parse_baseline(text: &str) -> Result<Baseline, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    if v["schema"] != SCHEMA || !matches!(v["study"].as_str(), None | Some("frame")) {
        return Err(format!(
            "not a {SCHEMA} file (bench --json or --save-baseline writes one)"
        ));
    }
    let passes = v["passes"].as_array().ok_or("no passes")?;
    let mut series = Vec::with_capacity(passes.len().min(1024));
    for p in passes {
        let samples = p["samples_ms"].as_array().map_or(&[][..], |s| s.as_slice());
        let name = p["name"].as_str().unwrap_or_default();
        if samples.len() > MAX_BASELINE_SAMPLES {
            return Err(format!(
                "pass {name:?} has {} samples, more than the {MAX_BASELINE_SAMPLES} a baseline may hold",
                samples.len()
            ));
        }
        series.push(Series {
            name: name.to_string(),
            kind: p["kind"].as_str().unwrap_or_default().to_string(),
            samples: samples.iter().filter_map(|x| x.as_f64()).collect(),
        });
    }
    let hash = v["scene_hash"].as_str().unwrap_or_default().to_string();
    let provenance = serde_json::json!({
        "device": v["device"], "driver": v["driver"], "machine": v["machine"],
    });
    Ok(Baseline {
        hash,
        series,
        provenance,
    })
}

/// `frame,pass,kind,start_ms,gpu_ms`, one row per frame and pass.
fn csv(frames: &[TracedFrame]) -> String {
    let mut s = String::from("frame,pass,kind,start_ms,gpu_ms\n");
    for (k, f) in frames.iter().enumerate() {
        for p in &f.stats.passes {
            let name = p.name.replace('"', "\"\"");
            s += &format!(
                "{k},\"{name}\",{},{:.6},{:.6}\n",
                p.kind, p.start_ms, p.gpu_ms
            );
        }
    }
    s
}

pub use crate::provenance::scene_hash;

/// The git revision of the source this binary was built from (`git describe` in the source
/// tree at run time, `-dirty` with uncommitted changes), or "unknown".
pub fn revision() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
