//! The commands behind `specula render | bench | graph | diff`.

use crate::graph::{self, execute::FrameStats};
use crate::render::Renderer;
use crate::scene::{self, Scene};
use crate::vk::{Gpu, GpuOptions};
use crate::{assets, frame, image_io, metrics, InputError};
use anyhow::{Context as _, Result};
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Exit status for an error: 2 for input the user can fix, 1 for anything else.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    let user = e.chain().any(|c| {
        c.is::<InputError>()
            || c.is::<scene::SceneError>()
            || c.is::<crate::vk::NoDevice>()
            || c.is::<image_io::ImageError>()
    });
    if user {
        2
    } else {
        1
    }
}

/// An error and its causes on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    format!("{e:#}").replace('\n', " ")
}

/// The scene at `path`, or the built-in showcase.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    Ok(match path {
        Some(p) => scene::load(p)?,
        None => scene::parse_str(
            crate::SHOWCASE,
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.toml"),
        )?,
    })
}

fn apply_size(scene: &mut Scene, size: Option<(u32, u32)>) -> Result<()> {
    if let Some((w, h)) = size {
        if w == 0 || h == 0 {
            return Err(
                InputError(format!("--width/--height: must be at least 1, got {w}x{h}")).into(),
            );
        }
        scene.output.width = w;
        scene.output.height = h;
    }
    Ok(())
}

fn open_gpu(validate: bool, device: &Option<String>) -> Result<Gpu> {
    let mut opts = GpuOptions::from_env();
    opts.validate |= validate;
    if device.is_some() {
        opts.device = device.clone();
    }
    Gpu::new(&opts)
}

/// Exit status 3 when validation reported anything, after saying how much.
fn validation_status(gpu: &Gpu) -> u8 {
    let n = gpu.messages().len();
    if n > 0 {
        eprintln!("specula: the validation layer reported {n} message(s)");
        3
    } else {
        0
    }
}

pub struct RenderArgs {
    pub scene: Option<PathBuf>,
    pub output: PathBuf,
    pub samples: Option<u32>,
    pub size: Option<(u32, u32)>,
    pub validate: bool,
    pub device: Option<String>,
}

pub fn render(a: &RenderArgs) -> Result<u8> {
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if let Some(n) = a.samples {
        if n == 0 {
            return Err(InputError("--samples: must be at least 1".into()).into());
        }
        scene.output.samples = n;
    }
    match a.output.extension().and_then(|e| e.to_str()) {
        Some("png") | Some("exr") => {}
        _ => {
            return Err(InputError(format!(
                "{}: -o: the output must end in .png or .exr",
                a.output.display()
            ))
            .into())
        }
    }
    if crate::frame::needs_bits(&scene)
        && a.output.extension().and_then(|e| e.to_str()) == Some("exr")
    {
        let key = if scene.overlays.is_empty() {
            let m = scene.materials.iter().position(|m| m.logic_op.is_some());
            format!("materials[{}].logic_op", m.unwrap_or(0))
        } else {
            "overlays".to_string()
        };
        return Err(InputError(format!(
            "{}: {key}: writing modes work on the 8-bit output's stored bits: -o {} must be a .png",
            scene.path.display(),
            a.output.display()
        ))
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let (image, bits) = {
        let r = Renderer::new(&gpu, &scene)?;
        let samples = crate::accum::sample_count(&scene);
        if samples > 1 && std::io::stderr().is_terminal() {
            // A bar over the plan's passes, submitted a few samples at a time.
            let bar = indicatif::ProgressBar::new(r.plan.order.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {percent}% of {msg}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            bar.set_message(format!("{samples} samples"));
            r.run_with_progress(8, &mut |done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
        } else {
            r.run()?;
        }
        (r.read_output()?, r.read_output_bits())
    };
    match bits {
        // The PNG holds exactly the bits the overlays wrote.
        Some(bits) => image_io::save_png8(&a.output, &bits),
        None => image_io::save(&a.output, &image),
    }
    .with_context(|| format!("writing {}", a.output.display()))?;
    Ok(validation_status(&gpu))
}

pub struct BenchArgs {
    pub scene: Option<PathBuf>,
    /// Speed against error of the filter modes (`crate::filterbench`) instead of per-pass times.
    pub filters: bool,
    pub frames: u32,
    pub json: Option<PathBuf>,
    pub size: Option<(u32, u32)>,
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
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    if a.filters {
        // Sub-pixel samples per axis of the reference (SPECULA_REFERENCE_FACTOR, default 8).
        let factor = std::env::var("SPECULA_REFERENCE_FACTOR")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(8u32)
            .max(1);
        let rows = crate::filterbench::run(&gpu, &scene, a.frames, factor)?;
        println!(
            "device: {} ({}); {}x{}, shade pass median over {} frames; reference {factor}x{factor} supersampled, mip off",
            gpu.name, gpu.driver, scene.output.width, scene.output.height, a.frames
        );
        print!("{}", crate::filterbench::table(&rows));
        return Ok(validation_status(&gpu));
    }
    let r = Renderer::new(&gpu, &scene)?;
    // The first frame pays for the driver's shader compilation (lavapipe JITs at first submit).
    let warm = r.run()?;
    let frames: Vec<FrameStats> = (0..a.frames).map(|_| r.run()).collect::<Result<_>>()?;

    let compile_us = time_us(200, || {
        let _ = graph::compile(&r.layout.desc);
    });
    let synthetic = graph::synthetic(200);
    let compile_200_us = time_us(50, || {
        let _ = graph::compile(&synthetic);
    });

    let mut rows = Vec::new();
    println!(
        "device: {} ({}); {}x{}, {} frames (after 1 warm-up frame of {:.1} ms)",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        a.frames,
        warm.submit_wait_ms
    );
    println!(
        "{:<28} {:>10} {:>10} {:>10}",
        "pass", "median ms", "min ms", "max ms"
    );
    for (i, p) in frames[0].passes.iter().enumerate() {
        let mut t: Vec<f64> = frames.iter().map(|f| f.passes[i].gpu_ms).collect();
        let (med, min, max) = summary(&mut t);
        println!("{:<28} {med:>10.3} {min:>10.3} {max:>10.3}", p.name);
        rows.push(serde_json::json!({"name": p.name, "kind": p.kind, "median_ms": med, "min_ms": min, "max_ms": max}));
    }
    let mut gpu_total: Vec<f64> = frames.iter().map(|f| f.gpu_total_ms).collect();
    let mut wall: Vec<f64> = frames.iter().map(|f| f.submit_wait_ms).collect();
    let mut record: Vec<f64> = frames.iter().map(|f| f.record_ms).collect();
    let (gpu_med, _, _) = summary(&mut gpu_total);
    let (wall_med, _, _) = summary(&mut wall);
    let (rec_med, _, _) = summary(&mut record);
    println!("{:<28} {gpu_med:>10.3}", "gpu total (first to last stamp)");
    println!("{:<28} {wall_med:>10.3}", "submit to fence (wall)");
    println!("{:<28} {rec_med:>10.3}", "cpu record");
    println!("graph compile: {compile_us:.1} us (showcase), {compile_200_us:.1} us (synthetic 200 passes)");
    println!(
        "image memory: {:.2} MiB",
        r.image_bytes() as f64 / (1 << 20) as f64
    );
    if let Some(path) = &a.json {
        let v = serde_json::json!({
            "device": gpu.name, "driver": gpu.driver,
            "width": scene.output.width, "height": scene.output.height, "frames": a.frames,
            "passes": rows,
            "gpu_total_ms": gpu_med, "submit_wait_ms": wall_med, "record_ms": rec_med,
            "compile_us": compile_us, "compile_200_passes_us": compile_200_us,
            "image_bytes": r.image_bytes(),
        });
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    drop(r);
    Ok(validation_status(&gpu))
}

fn write_or_print(dest: &Option<PathBuf>, text: &str) -> Result<()> {
    match dest {
        Some(p) => image_io::write_bytes_atomic(p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display())),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}

pub fn graph(
    scene_path: Option<&Path>,
    dot: Option<Option<PathBuf>>,
    json: Option<Option<PathBuf>>,
    size: Option<(u32, u32)>,
) -> Result<u8> {
    let mut scene = load_scene(scene_path)?;
    apply_size(&mut scene, size)?;
    let assets = assets::load(&scene)?;
    let layout = frame::describe(&scene, &assets);
    let plan = graph::compile(&layout.desc)?;
    let mut printed = false;
    if let Some(d) = &dot {
        write_or_print(d, &graph::to_dot(&layout.desc, &plan))?;
        printed = true;
    }
    if let Some(j) = &json {
        write_or_print(
            j,
            &serde_json::to_string_pretty(&graph::to_json(&layout.desc, &plan))?,
        )?;
        printed = true;
    }
    if !printed {
        for (i, pid) in plan.order.iter().enumerate() {
            let p = layout.desc.pass(*pid);
            println!(
                "{:>3} {:<10} {:<28} {} barrier(s) before",
                i,
                p.kind.as_str(),
                p.name,
                plan.barriers[i].len()
            );
        }
        for c in &plan.culled {
            println!(
                "    culled: {} ({})",
                layout.desc.pass(c.pass).name,
                c.reason
            );
        }
    }
    Ok(0)
}

pub fn diff(a: &Path, b: &Path, max_flip: Option<f64>, heatmap: Option<&Path>) -> Result<u8> {
    let ia = image_io::load_linear(a)?;
    let ib = image_io::load_linear(b)?;
    let stats = metrics::compare(&ia, &ib).map_err(|e| InputError(format!("{e}")))?;
    println!(
        "rmse {:.6}  psnr {:.2} dB  flip {:.6}",
        stats.rmse, stats.psnr, stats.mean_flip
    );
    if let Some(h) = heatmap {
        let (_, map) = metrics::flip(&ia, &ib).map_err(|e| InputError(format!("{e}")))?;
        image_io::save(h, &map)?;
    }
    Ok(match max_flip {
        Some(m) if stats.mean_flip > m => 1,
        _ => 0,
    })
}

/// One row of `bench --convergence`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ConvergenceRow {
    pub samples: u32,
    pub pattern: String,
    pub gpu_ms: f64,
    pub rmse: f64,
    pub psnr: f64,
    pub flip: f64,
}

pub const PATTERNS: [crate::scene::SamplePattern; 5] = [
    crate::scene::SamplePattern::Random,
    crate::scene::SamplePattern::Stratified,
    crate::scene::SamplePattern::Halton,
    crate::scene::SamplePattern::R2,
    crate::scene::SamplePattern::Sobol,
];

/// Render `scene` with N = 1, 2, 4, ... `max` samples of each pattern and compare each with a
/// reference of `16 * max` halton samples (seed + 1, so it shares no samples with the runs).
pub fn convergence_rows(gpu: &Gpu, scene: &Scene, max: u32) -> Result<Vec<ConvergenceRow>> {
    let mut reference = scene.clone();
    reference.output.samples = 16 * max;
    reference.output.pattern = crate::scene::SamplePattern::Halton;
    reference.output.seed = scene.output.seed.wrapping_add(1);
    let ref_img = {
        let r = Renderer::new(gpu, &reference)?;
        r.run()?;
        r.read_output()?
    };
    let mut rows = Vec::new();
    for p in PATTERNS {
        let mut n = 1;
        while n <= max {
            let mut s = scene.clone();
            s.output.samples = n;
            s.output.pattern = p;
            let r = Renderer::new(gpu, &s)?;
            r.run()?; // warm-up (the driver compiles shaders at the first submit)
            let stats = r.run()?;
            let img = r.read_output()?;
            let c = metrics::compare(&ref_img, &img).map_err(|e| anyhow::anyhow!("{e}"))?;
            rows.push(ConvergenceRow {
                samples: n,
                pattern: p.as_str().to_string(),
                gpu_ms: stats.gpu_total_ms,
                rmse: c.rmse,
                psnr: c.psnr,
                flip: c.mean_flip,
            });
            n *= 2;
        }
    }
    Ok(rows)
}

/// Least-squares slope and intercept of ln(rmse) against ln(samples) for `pattern`.
pub fn convergence_fit(rows: &[ConvergenceRow], pattern: &str) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.pattern == pattern && r.rmse > 0.0)
        .map(|r| ((r.samples as f64).ln(), r.rmse.ln()))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (x, y) in &pts {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
    }
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// A hand-written SVG: RMSE against GPU time, both log scales, one line per pattern.
pub fn convergence_svg(rows: &[ConvergenceRow]) -> String {
    let (w, h, m) = (640.0, 420.0, 60.0);
    let lx: Vec<f64> = rows.iter().map(|r| r.gpu_ms.max(1e-3).log10()).collect();
    let ly: Vec<f64> = rows.iter().map(|r| r.rmse.max(1e-9).log10()).collect();
    let (x0, x1) = lx
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (y0, y1) = ly
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let px = |v: f64| m + (v - x0) / (x1 - x0).max(1e-9) * (w - 2.0 * m);
    let py = |v: f64| h - m - (v - y0) / (y1 - y0).max(1e-9) * (h - 2.0 * m);
    let colors = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e"];
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">GPU ms per frame (log, {:.2} .. {:.2})</text>\n<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">RMSE vs reference (log, {:.2e} .. {:.2e})</text>\n",
        h - m, w - m, h - m, h - m, w / 2.0, h - 20.0, 10f64.powf(x0), 10f64.powf(x1),
        h / 2.0, h / 2.0, 10f64.powf(y0), 10f64.powf(y1)
    );
    for (k, p) in PATTERNS.iter().enumerate() {
        let pts: Vec<String> = rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.pattern == p.as_str())
            .map(|(i, _)| format!("{:.1},{:.1}", px(lx[i]), py(ly[i])))
            .collect();
        s += &format!(
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"2\" points=\"{}\"/>\n<text x=\"{}\" y=\"{}\" fill=\"{}\">{}</text>\n",
            colors[k],
            pts.join(" "),
            w - m - 70.0,
            m + 16.0 * k as f64,
            colors[k],
            p.as_str()
        );
    }
    s + "</svg>\n"
}

/// `bench --convergence`: rows printed and written (JSON), fitted slopes, an SVG plot.
pub fn bench_convergence(a: &BenchArgs, max: u32) -> Result<u8> {
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if max == 0 || !max.is_power_of_two() {
        return Err(InputError("--max-samples: must be a power of two".into()).into());
    }
    if !scene.output.antialias && scene.camera.aperture == 0.0 && !scene.has_motion() {
        return Err(InputError(format!(
            "{}: output.antialias: the scene varies nothing across samples (no antialiasing, lens or motion)",
            scene.path.display()
        ))
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let rows = convergence_rows(&gpu, &scene, max)?;
    println!(
        "device: {} ({}); {}x{}, reference {} halton samples",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        16 * max
    );
    for r in &rows {
        println!("{}", serde_json::to_string(r)?);
    }
    let target = rows
        .iter()
        .rfind(|r| r.pattern == "random")
        .map_or(0.0, |r| r.rmse);
    let mut fits = Vec::new();
    for p in PATTERNS {
        let (slope, b) = convergence_fit(&rows, p.as_str());
        // Samples the fitted line needs to reach random's error at the largest N.
        let needed = ((target.ln() - b) / slope).exp();
        println!(
            "{:<10} slope {slope:+.3}  reaches random's {max}-sample RMSE {target:.5} at ~{needed:.1} samples",
            p.as_str()
        );
        fits.push(serde_json::json!({"pattern": p.as_str(), "slope": slope, "intercept": b, "samples_for_random_max_error": needed}));
    }
    let svg = convergence_svg(&rows);
    let svg_path = a
        .json
        .as_ref()
        .map(|j| j.with_extension("svg"))
        .unwrap_or_else(|| PathBuf::from("convergence.svg"));
    image_io::write_bytes_atomic(&svg_path, svg.as_bytes())?;
    println!("plot: {}", svg_path.display());
    if let Some(path) = &a.json {
        let v = serde_json::json!({
            "device": gpu.name, "driver": gpu.driver,
            "width": scene.output.width, "height": scene.output.height,
            "reference_samples": 16 * max, "rows": rows, "fits": fits,
        });
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(validation_status(&gpu))
}

/// The cube face sizes `bench --mirror-sizes` forces; the last is the reference.
pub const MIRROR_SIZES: [u32; 5] = [64, 128, 256, 512, 1024];

/// One row of `bench --mirror-sizes`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MirrorSizeRow {
    pub size: u32,
    /// Medians over frames: the six face passes of the pre-pass, and its mip blits.
    pub prepass_ms: f64,
    pub mips_ms: f64,
    /// Error of the reflection (the mirror's square on screen) against the largest size.
    pub rmse: f64,
    pub psnr: f64,
    pub flip: f64,
}

/// `bench --mirror-sizes`: the scene's first curved mirror with its pre-pass cube face forced
/// to each of [`MIRROR_SIZES`]: GPU time of its face and mip passes, and the error of its
/// reflection against the largest size. The error is taken over the square that bounds the
/// mirror's sphere on screen (its corners hold a little of the scene around it, alike in all).
pub fn bench_mirror_sizes(a: &BenchArgs) -> Result<u8> {
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let Some(mirror) =
        (0..scene.objects.len()).find(|&i| crate::envmap::mirror_face_size(&scene, i).is_some())
    else {
        return Err(InputError(format!(
            "{}: --mirror-sizes: the scene has no curved mirror",
            scene.path.display()
        ))
        .into());
    };
    let gpu = open_gpu(a.validate, &a.device)?;
    let prefix = format!("mirror {mirror} ");
    let mut timed = Vec::new();
    for &size in &MIRROR_SIZES {
        let mut assets = assets::load(&scene)?;
        assets.mirror_face_size = Some(size);
        let r = Renderer::with_assets(&gpu, &scene, &assets)?;
        r.run()?; // the driver compiles its shaders at the first submit
        let (mut faces, mut mips) = (Vec::new(), Vec::new());
        for _ in 0..a.frames {
            let f = r.run()?;
            // "mirror N face F" and "mip mirror N cube L".
            let sum = |prefix: &str, kind: &str| -> f64 {
                f.passes
                    .iter()
                    .filter(|t| t.name.starts_with(prefix) && t.kind == kind)
                    .map(|t| t.gpu_ms)
                    .sum()
            };
            faces.push(sum(&prefix, "mirror"));
            mips.push(sum(&format!("mip {prefix}"), "mipgen"));
        }
        let image = crop(&r.read_output()?, mirror_square(&scene, mirror));
        timed.push((size, summary(&mut faces).0, summary(&mut mips).0, image));
    }
    let reference = &timed.last().expect("sizes").3;
    println!(
        "device: {} ({}); {}x{}, object {mirror}'s cube face forced, medians over {} frames; error of the reflection against {}",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        a.frames,
        MIRROR_SIZES[MIRROR_SIZES.len() - 1]
    );
    println!(
        "{:>6} {:>12} {:>10} {:>10} {:>10} {:>10}",
        "size", "pre-pass ms", "mips ms", "rmse", "psnr dB", "flip"
    );
    let mut rows = Vec::new();
    for (size, prepass_ms, mips_ms, image) in &timed {
        let e = metrics::compare(reference, image).map_err(|e| anyhow::anyhow!("{e}"))?;
        println!(
            "{size:>6} {prepass_ms:>12.3} {mips_ms:>10.3} {:>10.5} {:>10.2} {:>10.5}",
            e.rmse, e.psnr, e.mean_flip
        );
        rows.push(MirrorSizeRow {
            size: *size,
            prepass_ms: *prepass_ms,
            mips_ms: *mips_ms,
            rmse: e.rmse,
            psnr: e.psnr,
            flip: e.mean_flip,
        });
    }
    if let Some(path) = &a.json {
        let v = serde_json::json!({"device": gpu.name, "driver": gpu.driver, "rows": rows});
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(validation_status(&gpu))
}

/// The pixel square (x0, y0, x1, y1), exclusive ends, that bounds object `i`'s bounding
/// sphere on screen, within the image.
fn mirror_square(scene: &Scene, i: usize) -> (u32, u32, u32, u32) {
    let (view, proj) = crate::render::camera_matrices(scene);
    let model = scene.objects[i].model_matrix(0.0);
    let radius = (0..3)
        .map(|k| model.col(k).truncate().length())
        .fold(0.0f32, f32::max);
    let centre = crate::envmap::object_centre(scene, i);
    let clip = proj * view * centre.extend(1.0);
    let (w, h) = (scene.output.width as f32, scene.output.height as f32);
    let (cx, cy) = (
        (clip.x / clip.w + 1.0) / 2.0 * w,
        (1.0 - clip.y / clip.w) / 2.0 * h,
    );
    let dist = (-(view * centre.extend(1.0)).z).max(radius * 1.01);
    let r = radius / dist / (scene.camera.fov_y.to_radians() / 2.0).tan() * h / 2.0;
    let clamp = |v: f32, max: f32| v.clamp(0.0, max) as u32;
    (
        clamp((cx - r).floor(), w),
        clamp((cy - r).floor(), h),
        clamp((cx + r).ceil(), w),
        clamp((cy + r).ceil(), h),
    )
}

fn crop(img: &image_io::Rgba32f, (x0, y0, x1, y1): (u32, u32, u32, u32)) -> image_io::Rgba32f {
    let (x1, y1) = (
        x1.max(x0 + 1).min(img.width),
        y1.max(y0 + 1).min(img.height),
    );
    let (x0, y0) = (x0.min(x1 - 1), y0.min(y1 - 1));
    image_io::Rgba32f {
        width: x1 - x0,
        height: y1 - y0,
        pixels: (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| img.pixels[(y * img.width + x) as usize])
            .collect(),
    }
}

/// `bench --accum-overhead N`: the scene at 1 sample and at N samples, frames alternated in one
/// process (so load from elsewhere hits both alike). Per sample, the accumulating frame costs
/// depth pre-pass + shading added into RGBA32F + resolve / N; the plain frame costs its main
/// pass. Prints medians of both and the median over frame pairs of the overhead ratio.
pub fn bench_accum_overhead(a: &BenchArgs, samples: u32) -> Result<u8> {
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if samples < 2 || !scene.output.antialias {
        return Err(InputError(
            "--accum-overhead: needs at least 2 samples and an antialiased scene".into(),
        )
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    scene.output.samples = 1;
    let plain = Renderer::new(&gpu, &scene)?;
    scene.output.samples = samples;
    let acc = Renderer::new(&gpu, &scene)?;
    plain.run()?;
    acc.run()?;
    let (mut main, mut per, mut ratio, mut res) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..a.frames {
        let p = plain.run()?;
        let q = acc.run()?;
        let shade: f64 = p
            .passes
            .iter()
            .filter(|t| t.kind == "shade")
            .map(|t| t.gpu_ms)
            .sum();
        let mut sample_ms = 0.0;
        let mut resolve = 0.0;
        for t in &q.passes {
            if t.name.starts_with("depth ") || t.name.starts_with("accumulate ") {
                sample_ms += t.gpu_ms;
            } else if t.kind == "resolve" {
                resolve += t.gpu_ms;
            }
        }
        let per_sample = (sample_ms + resolve) / samples as f64;
        main.push(shade);
        per.push(per_sample);
        res.push(resolve);
        ratio.push(per_sample / shade - 1.0);
    }
    let (m, _, _) = summary(&mut main);
    let (p, _, _) = summary(&mut per);
    let (r, rmin, rmax) = summary(&mut ratio);
    let (rs, _, _) = summary(&mut res);
    println!(
        "device: {} ({}); {}x{}, {} frame pairs, {samples} samples",
        gpu.name, gpu.driver, scene.output.width, scene.output.height, a.frames
    );
    println!("main pass (1 sample)                 {m:>9.3} ms median");
    println!("per sample (depth + accumulate + resolve/{samples}) {p:>9.3} ms median (resolve {rs:.3} ms)");
    println!(
        "accumulation overhead per sample     {:>+8.1} % median over pairs (min {:+.1} %, max {:+.1} %)",
        100.0 * r,
        100.0 * rmin,
        100.0 * rmax
    );
    if let Some(path) = &a.json {
        let v = serde_json::json!({
            "device": gpu.name, "driver": gpu.driver, "samples": samples,
            "width": scene.output.width, "height": scene.output.height, "frames": a.frames,
            "main_pass_ms": m, "per_sample_ms": p, "resolve_ms": rs, "overhead": r,
        });
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    drop(acc);
    drop(plain);
    Ok(validation_status(&gpu))
}

/// `specula envmap IN OUT --to cube|latlong|sphere [--size N]`: convert an environment map
/// between layouts on the GPU (EXR output in OpenEXR's layouts, with its envmap attribute
/// implied by the shape: a cube is six faces stacked vertically).
pub fn envmap(
    input: &Path,
    output: &Path,
    to: crate::envmap::ToLayout,
    size: Option<u32>,
    validate: bool,
    device: &Option<String>,
) -> Result<u8> {
    if size == Some(0) {
        return Err(InputError("--size: must be at least 1".into()).into());
    }
    let asset = crate::envmap::load_file(input)?;
    let exr = output
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let gpu = open_gpu(validate, device)?;
    let img = crate::envmap::convert(&gpu, &asset, to, size, exr)?;
    image_io::save(output, &img)?;
    Ok(validation_status(&gpu))
}

/// One variant of `bench --transparency`: median GPU ms per pass name, and its image.
struct TransparencyRun {
    passes: Vec<(String, f64)>,
    gpu_total_ms: f64,
    image: crate::image_io::Rgba32f,
}

impl TransparencyRun {
    fn ms(&self, name: &str) -> f64 {
        self.passes
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, t)| t)
            .sum()
    }
}

/// Run `scenes` with their frames alternated (a shared machine's load then biases none of
/// them), after one warm-up frame each for the driver's shader JIT.
fn transparency_runs(gpu: &Gpu, scenes: &[&Scene], frames: u32) -> Result<Vec<TransparencyRun>> {
    let renderers: Vec<Renderer> = scenes
        .iter()
        .map(|s| Renderer::new(gpu, s))
        .collect::<Result<_>>()?;
    for r in &renderers {
        r.run()?;
    }
    let mut stats: Vec<Vec<FrameStats>> = vec![Vec::new(); renderers.len()];
    for _ in 0..frames {
        for (r, st) in renderers.iter().zip(&mut stats) {
            st.push(r.run()?);
        }
    }
    renderers
        .iter()
        .zip(stats)
        .map(|(r, stats)| {
            let passes = stats[0]
                .passes
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let mut t: Vec<f64> = stats.iter().map(|f| f.passes[i].gpu_ms).collect();
                    (p.name.clone(), summary(&mut t).0)
                })
                .collect();
            let mut total: Vec<f64> = stats.iter().map(|f| f.gpu_total_ms).collect();
            Ok(TransparencyRun {
                passes,
                gpu_total_ms: summary(&mut total).0,
                image: r.read_output()?,
            })
        })
        .collect()
}

/// `bench SCENE --transparency`: the translucent work's GPU time, sorted against weighted
/// blended OIT, and the weighted image's error against the sorted one. Sorted translucency
/// is drawn inside the shade pass, so its cost is that pass's time less the same scene's
/// without its translucent objects; weighted adds its two passes to its own difference.
pub fn bench_transparency(a: &BenchArgs) -> Result<u8> {
    use crate::scene::Transparency;
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let translucent = |s: &Scene, o: &crate::scene::Object| {
        o.material.is_some_and(|m| s.materials[m].is_translucent())
    };
    let mut opaque = scene.clone();
    opaque.objects.retain(|o| !translucent(&scene, o));
    if opaque.objects.len() == scene.objects.len() {
        return Err(InputError(format!(
            "{}: --transparency: the scene has no translucent object",
            scene.path.display()
        ))
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let mut sorted = scene.clone();
    sorted.output.transparency = Transparency::Sorted;
    let mut weighted = scene.clone();
    weighted.output.transparency = Transparency::Weighted;
    let runs = transparency_runs(&gpu, &[&opaque, &sorted, &weighted], a.frames)?;
    let [base, s, w] = <[TransparencyRun; 3]>::try_from(runs)
        .ok()
        .expect("three runs");
    let sorted_ms = s.ms("shade") - base.ms("shade");
    let oit_ms = w.ms("oit accumulate") + w.ms("oit composite");
    let weighted_ms = w.ms("shade") - base.ms("shade") + oit_ms;
    let e = crate::metrics::compare(&s.image, &w.image)?;
    println!(
        "device: {} ({}); {}x{}, {} translucent objects, medians over {} frames",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        scene.objects.len() - opaque.objects.len(),
        a.frames
    );
    println!(
        "{:<10} {:>16} {:>12} {:>14}",
        "mode", "translucent ms", "shade ms", "gpu total ms"
    );
    for (name, ms, r) in [
        ("opaque", 0.0, &base),
        ("sorted", sorted_ms, &s),
        ("weighted", weighted_ms, &w),
    ] {
        println!(
            "{name:<10} {ms:>16.3} {:>12.3} {:>14.3}",
            r.ms("shade"),
            r.gpu_total_ms
        );
    }
    println!(
        "weighted: oit accumulate {:.3} ms, oit composite {:.3} ms",
        w.ms("oit accumulate"),
        w.ms("oit composite")
    );
    println!(
        "weighted against sorted: rmse {:.5}, psnr {:.2} dB, mean FLIP {:.5}",
        e.rmse, e.psnr, e.mean_flip
    );
    if let Some(path) = &a.json {
        let v = serde_json::json!({
            "device": gpu.name, "driver": gpu.driver,
            "width": scene.output.width, "height": scene.output.height, "frames": a.frames,
            "sorted_translucent_ms": sorted_ms, "weighted_translucent_ms": weighted_ms,
            "oit_pass_ms": oit_ms, "rmse": e.rmse, "psnr": e.psnr, "flip": e.mean_flip,
        });
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(validation_status(&gpu))
}
