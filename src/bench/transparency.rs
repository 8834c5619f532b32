//! `bench --transparency`: sorted translucency against weighted blended OIT, cost and error.

use super::output::say;
use super::{summary, BenchArgs};
use crate::cli::{open_gpu, validation_status};
use crate::graph::execute::FrameStats;
use crate::render::Renderer;
use crate::scene::Scene;
use crate::vk::Gpu;
use crate::InputError;
use anyhow::Result;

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
    let scene = a.load_scene(a.scene.as_deref())?;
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
    say!(
        a,
        "device: {} ({}); {}x{}, {} translucent objects, medians over {} frames",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        scene.objects.len() - opaque.objects.len(),
        a.frames
    );
    say!(
        a,
        "{:<10} {:>16} {:>12} {:>14}",
        "mode",
        "translucent ms",
        "shade ms",
        "gpu total ms"
    );
    for (name, ms, r) in [
        ("opaque", 0.0, &base),
        ("sorted", sorted_ms, &s),
        ("weighted", weighted_ms, &w),
    ] {
        say!(
            a,
            "{name:<10} {ms:>16.3} {:>12.3} {:>14.3}",
            r.ms("shade"),
            r.gpu_total_ms
        );
    }
    say!(
        a,
        "weighted: oit accumulate {:.3} ms, oit composite {:.3} ms",
        w.ms("oit accumulate"),
        w.ms("oit composite")
    );
    say!(
        a,
        "weighted against sorted: rmse {:.5}, psnr {:.2} dB, mean FLIP {:.5}",
        e.rmse,
        e.psnr,
        e.mean_flip
    );
    let v = serde_json::json!({
        "width": scene.output.width, "height": scene.output.height, "frames": a.frames,
        "sorted_translucent_ms": sorted_ms, "weighted_translucent_ms": weighted_ms,
        "oit_pass_ms": oit_ms, "rmse": e.rmse, "psnr": e.psnr, "flip": e.mean_flip,
    });
    a.write_json(&gpu, "transparency", &scene.path, v)?;
    Ok(validation_status(&gpu))
}
