//! The specula command line. Exit status: 0 done, 1 `diff` over its limit or an internal
//! failure, 2 bad input (scene, file, value, no device), 3 validation messages were reported.

use clap::{Args, Parser, Subcommand};
use specula::{bench, cli};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "specula",
    version,
    about = "A renderer on raw Vulkan: buffers and mapping techniques",
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone, Debug)]
struct DeviceArgs {
    /// Run with the Khronos validation layer and synchronization validation; any message makes the exit status 3.
    #[arg(long)]
    validate: bool,
    /// Use the Vulkan device whose name contains NAME (also SPECULA_DEVICE).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Render scenes (the built-in showcase when none is given) to PNG or EXR, with provenance.
    Render {
        #[command(flatten)]
        r: cli::RenderCli,
        #[command(flatten)]
        dev: DeviceArgs,
    },
    /// Time every pass of the frame graph on the GPU (medians over frames).
    Bench(BenchCmd),
    /// Open a scene in a window: progressive refinement, orbit/pan/zoom, reload on save.
    View(specula::view::ViewCmd),
    /// Print the compiled frame graph: passes, images, barriers.
    Graph {
        /// The scene file (the built-in showcase when none is given).
        scene: Option<PathBuf>,
        /// Write Graphviz (to FILE, or standard output without one).
        #[arg(long, value_name = "FILE", num_args = 0..=1)]
        dot: Option<Option<PathBuf>>,
        /// Write JSON (to FILE, or standard output without one).
        #[arg(long, value_name = "FILE", num_args = 0..=1)]
        json: Option<Option<PathBuf>>,
        /// Override output.width (with --height): the same as --set output.width=W.
        #[arg(long, requires = "height")]
        width: Option<u32>,
        /// Override output.height (with --width): the same as --set output.height=H.
        #[arg(long, requires = "width")]
        height: Option<u32>,
        #[command(flatten)]
        scene_flags: cli::SceneFlags,
    },
    /// List the Vulkan devices with their drivers and versions.
    Devices {
        /// As JSON, one object per device.
        #[arg(long)]
        json: bool,
    },
    /// Convert an environment map between the cube, lat-long and sphere layouts on the GPU.
    Envmap {
        /// The environment map to read (EXR, HDR or PNG): its layout from the EXR envmap
        /// attribute, else its shape: 1:6 a cube strip, 2:1 lat-long, square a sphere map.
        input: PathBuf,
        /// The file to write: .exr (linear float, OpenEXR's layouts) or .png (8-bit sRGB).
        output: PathBuf,
        /// The layout to convert to.
        #[arg(long, value_enum)]
        to: EnvTo,
        /// Cube face size, lat-long height, or sphere map side (default: keeps the resolution).
        #[arg(long)]
        size: Option<u32>,
        #[command(flatten)]
        dev: DeviceArgs,
    },
    /// Error between two images: RMSE, PSNR and mean FLIP.
    Diff {
        /// The reference image (PNG or EXR).
        #[arg(value_name = "REFERENCE")]
        a: PathBuf,
        /// The image compared with the reference (PNG or EXR).
        #[arg(value_name = "TEST")]
        b: PathBuf,
        /// Exit 1 when the mean FLIP exceeds this (a number in [0, 1]).
        #[arg(long, value_parser = parse_max_flip)]
        max_flip: Option<f64>,
        /// Exit 1 when the P-th percentile of the per-pixel FLIP error exceeds T (e.g. 99:0.1).
        #[arg(long, value_name = "P:T", value_parser = specula::metrics::parse_percentile)]
        percentile: Option<(f64, f64)>,
        /// Exit 1 when more pixels than this (a count, or a percentage like 0.5%) have a FLIP
        /// error over --delta.
        #[arg(long, value_name = "N|F%")]
        max_pixels: Option<specula::metrics::PixelLimit>,
        /// The per-pixel FLIP error over which --max-pixels counts a pixel.
        #[arg(long, default_value_t = specula::metrics::DEFAULT_DELTA)]
        delta: f64,
        /// Compare only this rectangle: X,Y,W,H (or WxH+X+Y).
        #[arg(long, value_name = "X,Y,W,H")]
        crop: Option<specula::metrics::Crop>,
        /// Write the FLIP heat map here.
        #[arg(long, value_name = "FILE")]
        heatmap: Option<PathBuf>,
    },
    /// Run a regression suite: render each case, compare with its expectation for this device, report.
    Check(CheckCli),
    /// One case of a suite, rendered in a process of its own (used by `check`).
    #[command(hide = true)]
    CheckCase {
        suite: PathBuf,
        #[arg(long)]
        case: String,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        device: Option<String>,
        #[arg(long, default_value_t = 1)]
        attempt: u32,
        #[arg(long = "set")]
        sets: Vec<String>,
    },
}

#[derive(Args)]
struct CheckCli {
    /// The suite file (see docs/SUITE-FORMAT.md).
    suite: Option<PathBuf>,
    /// Use the Vulkan device whose name contains NAME (also SPECULA_DEVICE).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Cases at once, each in its own process (default: the core count).
    #[arg(long, short)]
    jobs: Option<usize>,
    /// Only the cases whose name matches this regular expression.
    #[arg(long, value_name = "REGEX")]
    filter: Option<String>,
    /// The report directory: index.html, results.csv, results.json, junit.xml, images/.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Also write the JUnit XML here.
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Also write the CSV here.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Rewrite only failing or missing goldens (those whose name matches REGEX, if given);
    /// refused under CI=true.
    #[arg(long, value_name = "REGEX", num_args = 0..=1)]
    bless: Option<Option<String>>,
    /// Run every N-th case starting at the K-th (1 <= K <= N); `auto`: GitLab's
    /// CI_NODE_INDEX/CI_NODE_TOTAL; `auto/N`: Kubernetes' JOB_COMPLETION_INDEX (0-based) of N.
    #[arg(long, value_name = "K/N|auto|auto/N")]
    shard: Option<String>,
    /// Join the reports in these directories (from --shard runs) into --report.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["filter", "bless", "shard", "jobs", "device", "balance"])]
    merge: Vec<PathBuf>,
    /// Reruns of a failing case before it is a failure (a pass on a rerun is a flake).
    #[arg(long)]
    reruns: Option<u32>,
    /// Set a scene key in every case, after the case's own (KEY=VALUE; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Run even on a driver the suite's `[suite] require` does not accept.
    #[arg(long)]
    any_driver: bool,
    /// With --bless: bless an image even when a second render of the case differs from it.
    #[arg(long, requires = "bless")]
    bless_nondeterministic: bool,
    /// With --shard: split by the case durations of an earlier run's results.json.
    #[arg(long, value_name = "RESULTS.json")]
    balance: Option<PathBuf>,
}

/// The studies (`--filters`, `--convergence`, ...) are one group: two of them are a usage
/// error naming both, never one run silently in place of the other.
#[derive(Args)]
#[command(group(clap::ArgGroup::new("study").multiple(false)))]
struct BenchCmd {
    /// The scene file to measure (the built-in showcase when none is given).
    scene: Option<PathBuf>,
    /// Frames to measure.
    #[arg(long, default_value_t = 20)]
    frames: u32,
    /// Frames to run first, unmeasured (the first pays for the driver's shader JIT).
    #[arg(long, default_value_t = 1)]
    warmup: u32,
    /// Keep measuring past --frames until this many seconds have passed.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    min_time: f64,
    /// Write one row per frame and pass as CSV.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the measured frames as Chrome trace / Perfetto JSON.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Store this run as baseline NAME (specula-baselines/NAME.json).
    #[arg(long, value_name = "NAME")]
    save_baseline: Option<String>,
    /// Compare with baseline NAME, or a bench JSON file: per pass the change, its 95% interval, a verdict.
    #[arg(long, value_name = "NAME|FILE")]
    baseline: Option<String>,
    /// Interleave the frames of OTHER.toml with this scene's and compare the two.
    #[arg(long, value_name = "OTHER.toml")]
    versus: Option<PathBuf>,
    /// The change, in percent, that a verdict of regressed or improved needs.
    #[arg(long, value_name = "PCT", default_value_t = 5.0)]
    threshold: f64,
    /// Exit 1 when a pass regressed against --baseline or --versus.
    #[arg(long)]
    fail_on_regression: bool,
    /// Refuse (exit 2) a --baseline measured on another machine or driver, instead of warning.
    #[arg(long, requires = "baseline")]
    strict: bool,
    /// Append this run to the history in DIR (under its revision), print each pass's trend
    /// and flag a lasting change (a change-point test over the runs).
    #[arg(long, value_name = "DIR")]
    history: Option<PathBuf>,
    /// Also write the results as JSON (`-`: to standard output, instead of the text).
    #[arg(long, value_name = "FILE|-")]
    json: Option<PathBuf>,
    /// Print nothing on standard output (warnings and errors still go to standard error).
    #[arg(long, short)]
    quiet: bool,
    /// Render once per filter mode against a supersampled reference: GPU ms, RMSE, PSNR, FLIP.
    #[arg(long, group = "study")]
    filters: bool,
    /// Override output.width (with --height): the same as --set output.width=W.
    #[arg(long, requires = "height")]
    width: Option<u32>,
    /// Override output.height (with --width): the same as --set output.height=H.
    #[arg(long, requires = "width")]
    height: Option<u32>,
    /// Error against a 16x-samples reference for N = 1, 2, 4, ... samples of each pattern
    /// (a table, fitted slopes, and with --json FILE an SVG plot beside it).
    #[arg(long, group = "study")]
    convergence: bool,
    /// GPU ms of the translucent work, sorted against weighted blended OIT, and the
    /// weighted image's RMSE / PSNR / FLIP against the sorted one.
    #[arg(long, group = "study")]
    transparency: bool,
    /// The largest N of --convergence (a power of two).
    #[arg(long, default_value_t = 256, requires = "convergence")]
    max_samples: u32,
    /// Seeds per row of --convergence: each row's RMSE is the root mean square over them
    /// (one seed's error is one draw of a random variable).
    #[arg(long, default_value_t = 1, requires = "convergence")]
    seeds: u32,
    /// Time the scene at 1 and at N samples, frames alternated: the accumulation's cost
    /// per sample against the main pass.
    #[arg(long, group = "study", value_name = "N")]
    accum_overhead: Option<u32>,
    /// Force the first curved mirror's cube face to 64, 128, 256, 512 and 1024: GPU ms of
    /// its pre-pass and mips, and its reflection's error against the 1024 render.
    #[arg(long, group = "study")]
    mirror_sizes: bool,
    /// Affine texture coordinates with every object subdivided 1, 2, 4 ... 32 times against
    /// the perspective-correct render: RMSE, PSNR, FLIP and shade GPU ms (SVG beside --json).
    #[arg(long, group = "study")]
    subdivision: bool,
    /// The scene's [[composite]] steps added in 8-bit, 8-bit sRGB, RGBA16F and the RGBA32F
    /// accumulation buffer: each one's error against the same steps in f64.
    #[arg(long, group = "study")]
    precision: bool,
    /// One row per value of a scene key: KEY=V1,V2,... (commas inside [] or {} stay).
    #[arg(long, group = "study", value_name = "KEY=V1,V2,...")]
    sweep: Option<String>,
    /// With --sweep: an image each value's render is compared with (RMSE, PSNR, FLIP).
    #[arg(long, value_name = "IMAGE", requires = "sweep")]
    reference: Option<PathBuf>,
    #[command(flatten)]
    scene_flags: cli::SceneFlags,
    #[command(flatten)]
    dev: DeviceArgs,
}

impl BenchCmd {
    /// The study the flags ask for, or the frame bench.
    fn run(self) -> anyhow::Result<u8> {
        bench::machine::mark_start();
        for (flag, path) in [
            ("--json", &self.json),
            ("--csv", &self.csv),
            ("--trace", &self.trace),
        ] {
            specula::cli::refuse_scene_as_output(flag, path.as_deref())?;
        }
        let args = bench::BenchArgs {
            scene: self.scene,
            filters: self.filters,
            frames: self.frames,
            warmup: self.warmup,
            min_time: self.min_time,
            csv: self.csv,
            trace: self.trace,
            save_baseline: self.save_baseline,
            baseline: self.baseline,
            versus: self.versus,
            threshold: self.threshold,
            fail_on_regression: self.fail_on_regression,
            strict: self.strict,
            history: self.history,
            json: self.json,
            quiet: self.quiet,
            size: self.width.zip(self.height),
            sets: self.scene_flags.sets,
            seed: self.scene_flags.seed,
            validate: self.dev.validate,
            device: self.dev.device,
        };
        if let Some(spec) = &self.sweep {
            bench::sweep::bench_sweep(&args, spec, self.reference.as_deref())
        } else if self.precision {
            bench::precision::bench_precision(&args)
        } else if self.subdivision {
            bench::subdivision::bench_subdivision(&args)
        } else if self.mirror_sizes {
            bench::mirror_sizes::bench_mirror_sizes(&args)
        } else if let Some(n) = self.accum_overhead {
            bench::accum_overhead::bench_accum_overhead(&args, n)
        } else if self.convergence {
            bench::convergence::bench_convergence(&args, self.max_samples, self.seeds)
        } else if self.transparency {
            bench::transparency::bench_transparency(&args)
        } else {
            bench::bench(&args)
        }
    }
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum EnvTo {
    Cube,
    Latlong,
    Sphere,
}

/// `--max-flip`: a number in [0, 1] (NaN would pass every image).
fn parse_max_flip(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|e| format!("{e}"))?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("must be a number in [0, 1], got {s}"))
    }
}

/// The standard output failure behind `e`, if that is what it is.
fn stdout_error(e: &anyhow::Error) -> Option<&cli::StdoutError> {
    e.chain().find_map(|c| c.downcast_ref::<cli::StdoutError>())
}

/// The longest error line printed; a longer one is cut (its end said how long it was).
const MAX_ERROR_CHARS: usize = 2000;

fn cap(line: String) -> String {
    match line.char_indices().nth(MAX_ERROR_CHARS) {
        Some((cut, _)) => format!("{}... ({} more bytes)", &line[..cut], line.len() - cut),
        None => line,
    }
}

/// A bug must still be one line, not a backtrace.
fn one_line_panics() {
    std::panic::set_hook(Box::new(|info| {
        if specula::panic_guard::catching() {
            return; // caught and reported as bad input by the caller
        }
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        // `println!` on a standard output that cannot be written (in code that does not use
        // `cli::out`): not a bug, and the same ending as `cli::StdoutError`.
        if let Some(e) = msg.strip_prefix("failed printing to stdout: ") {
            if e.contains("Broken pipe") {
                std::process::exit(0);
            }
            eprintln!("specula: cannot write to standard output: {e}");
            std::process::exit(1);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "specula: internal error (a bug){at}: {}",
            cap(msg.replace('\n', " "))
        );
    }));
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    specula::image_io::remove_temporaries_on_signals();
    one_line_panics();
    // Usage errors as clap writes them, whole: what is missing or wrong, the valid values,
    // a suggestion for a near miss, the usage line and "try '--help'"; exit 2 (help and
    // --version print on standard output, exit 0; bare `specula` prints the help, exit 2).
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render { r, dev } => cli::render(&r, dev.validate, &dev.device),
        Command::Devices { json } => cli::devices(json),
        Command::Bench(b) => b.run(),
        Command::View(v) => v.run(),
        Command::Graph {
            scene,
            dot,
            json,
            width,
            height,
            scene_flags,
        } => cli::graph(
            scene.as_deref(),
            dot,
            json,
            &scene_flags.overrides(width.zip(height)),
        ),
        Command::Envmap {
            input,
            output,
            to,
            size,
            dev,
        } => cli::envmap(
            &input,
            &output,
            match to {
                EnvTo::Cube => specula::cli::ToLayout::Cube,
                EnvTo::Latlong => specula::cli::ToLayout::Latlong,
                EnvTo::Sphere => specula::cli::ToLayout::Sphere,
            },
            size,
            dev.validate,
            &dev.device,
        ),
        Command::Diff {
            a,
            b,
            max_flip,
            percentile,
            max_pixels,
            delta,
            crop,
            heatmap,
        } => specula::check::diff(
            &a,
            &b,
            &specula::metrics::Limits {
                max_mean_flip: max_flip,
                percentile,
                max_pixels,
                delta: Some(delta),
            },
            crop,
            heatmap.as_deref(),
        ),
        Command::Check(c) => specula::check::run(&specula::check::CheckArgs {
            suite: c.suite,
            device: c.device,
            jobs: c.jobs,
            filter: c.filter,
            report: c.report,
            junit: c.junit,
            csv: c.csv,
            bless: c.bless,
            shard: c.shard,
            merge: c.merge,
            reruns: c.reruns,
            sets: c.sets,
            any_driver: c.any_driver,
            bless_nondeterministic: c.bless_nondeterministic,
            balance: c.balance,
        }),
        Command::CheckCase {
            suite,
            case,
            out,
            device,
            attempt,
            sets,
        } => specula::check::case_child(&suite, &case, &out, device, attempt, &sets),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) if stdout_error(&e).is_some() => {
            let s = stdout_error(&e).expect("checked");
            if s.closed() {
                // The reader has all it wanted (`| head`): end quietly, as `ls` does.
                ExitCode::SUCCESS
            } else {
                eprintln!("specula: {s}");
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("specula: {}", cap(cli::one_line(&e)));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
