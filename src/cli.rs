//! The commands behind `specula render | bench | graph | diff`.

use crate::graph::{self, execute::FrameStats};
use crate::render::Renderer;
use crate::scene::{self, Scene};
use crate::vk::{Gpu, GpuOptions};
use crate::{assets, frame, image_io, metrics, InputError};
use anyhow::{Context as _, Result};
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
        r.run()?;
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
