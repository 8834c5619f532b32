//! `bench --accum-overhead N`: what accumulation costs per sample against the main pass.

use super::output::say;
use super::{summary, BenchArgs};
use crate::cli::{open_gpu, validation_status};
use crate::render::Renderer;
use crate::InputError;
use anyhow::Result;

/// `bench --accum-overhead N`: the scene at 1 sample and at N samples, frames alternated in one
/// process (so load from elsewhere hits both alike). Per sample, the accumulating frame costs
/// depth pre-pass + shading added into RGBA32F + resolve / N; the plain frame costs its main
/// pass. Prints medians of both and the median over frame pairs of the overhead ratio.
pub fn bench_accum_overhead(a: &BenchArgs, samples: u32) -> Result<u8> {
    let mut scene = a.load_scene(a.scene.as_deref())?;
    if samples < 2 || !scene.output.antialias {
        return Err(InputError(
            "--accum-overhead: needs at least 2 samples and an antialiased scene".into(),
        )
        .into());
    }
    let max = crate::scene::MAX_SAMPLES;
    if samples > max {
        return Err(InputError(format!(
            "--accum-overhead: at most {max} samples (output.samples' limit), got {samples}"
        ))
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
    say!(
        a,
        "device: {} ({}); {}x{}, {} frame pairs, {samples} samples",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        a.frames
    );
    say!(a, "main pass (1 sample)                 {m:>9.3} ms median");
    say!(a, "per sample (depth + accumulate + resolve/{samples}) {p:>9.3} ms median (resolve {rs:.3} ms)");
    say!(
        a,
        "accumulation overhead per sample     {:>+8.1} % median over pairs (min {:+.1} %, max {:+.1} %)",
        100.0 * r,
        100.0 * rmin,
        100.0 * rmax
    );
    let v = serde_json::json!({
        "samples": samples,
        "width": scene.output.width, "height": scene.output.height, "frames": a.frames,
        "main_pass_ms": m, "per_sample_ms": p, "resolve_ms": rs, "overhead": r,
    });
    a.write_json(&gpu, "accum-overhead", &scene.path, v)?;
    drop(acc);
    drop(plain);
    Ok(validation_status(&gpu))
}
