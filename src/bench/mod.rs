//! `specula bench`: per-pass GPU times of a scene's frame, and the studies of speed against
//! error, one file each: `filters`, `convergence`, `mirror_sizes`, `accum_overhead`,
//! `transparency`. Here the frame bench and the statistics they share.

pub mod accum_overhead;
pub mod convergence;
pub mod filters;
pub mod mirror_sizes;
pub mod transparency;

use crate::cli::{apply_size, load_scene, open_gpu, validation_status};
use crate::graph::{self, execute::FrameStats};
use crate::render::Renderer;
use crate::{image_io, InputError};
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;

pub struct BenchArgs {
    pub scene: Option<PathBuf>,
    /// Speed against error of the filter modes (`filters`) instead of per-pass times.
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
        let rows = filters::run(&gpu, &scene, a.frames, factor)?;
        println!(
            "device: {} ({}); {}x{}, shade pass median over {} frames; reference {factor}x{factor} supersampled, mip off",
            gpu.name, gpu.driver, scene.output.width, scene.output.height, a.frames
        );
        print!("{}", filters::table(&rows));
        return Ok(validation_status(&gpu));
    }
    // Preparation: scene to ready-to-run (assets loaded, plan compiled, passes built).
    let t0 = Instant::now();
    let r = Renderer::new(&gpu, &scene)?;
    let prepare_ms = t0.elapsed().as_secs_f64() * 1e3;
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
    println!("graph compile: {compile_us:.1} us (this scene), {compile_200_us:.1} us (synthetic 200 passes)");
    println!("prepare (scene to ready-to-run, once per scene): {prepare_ms:.1} ms");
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
            "compile_us": compile_us, "compile_200_passes_us": compile_200_us, "prepare_ms": prepare_ms,
            "image_bytes": r.image_bytes(),
        });
        image_io::write_bytes_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    drop(r);
    Ok(validation_status(&gpu))
}
