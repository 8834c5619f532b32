//! `specula bench SCENE --precision`: the lecture's reason for the accumulation buffer, that
//! compositing and blending "are limited by the resolution of the frame buffer", measured.
//!
//! The scene's `[[composite]]` renders (each RGBA32F, read back) are combined by the same steps
//! in buffers of four formats: additive blending into an 8-bit UNORM frame buffer (each add
//! rounded to 1/255), 8-bit sRGB (blended in linear, stored encoded), RGBA16F, and the RGBA32F
//! accumulation buffer; then RETURN. Each result is compared with the same steps applied to the
//! same renders in f64 on the CPU (`accum::reference`): the renders are the shared input, so the
//! difference is the buffer's alone.

use super::output::say;
use crate::accum::reference;
use crate::image_io::Rgba32f;
use crate::passes::accumulate::{run_ops, OpStep, ACCUM_FORMAT};
use crate::scene::{CompositeOp, Scene};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

/// The buffers compared: name, format.
pub const BUFFERS: [(&str, vk::Format); 4] = [
    ("8-bit UNORM", vk::Format::R8G8B8A8_UNORM),
    ("8-bit sRGB", vk::Format::R8G8B8A8_SRGB),
    ("RGBA16F", vk::Format::R16G16B16A16_SFLOAT),
    ("RGBA32F (accumulation)", ACCUM_FORMAT),
];

pub struct Row {
    pub buffer: &'static str,
    /// Over the colour channels, against the f64 composite.
    pub rmse: f64,
    pub max_error: f64,
    /// The largest error in units of 1/255.
    pub max_lsb: f64,
}

/// The rows, and the reference's mean value (for scale). Buffers the device cannot blend
/// into are left out.
pub fn run(gpu: &Gpu, scene: &Scene) -> Result<(Vec<Row>, f64)> {
    if scene.composite.is_empty() {
        return Err(crate::InputError(format!(
            "{}: --precision: the scene has no [[composite]] steps",
            scene.path.display()
        ))
        .into());
    }
    let renders =
        crate::render::composite_renders(gpu, scene, crate::features::RenderOptions::from_env())?;
    let (w, h) = (scene.output.width, scene.output.height);
    let n = (w * h) as usize;
    let mut sources = Vec::new();
    let mut images: Vec<Vec<[f64; 4]>> = Vec::new();
    let mut steps = Vec::new();
    let mut ret = 1.0f32;
    let mut acc = vec![[0f64; 4]; n];
    for (step, render) in scene.composite.iter().zip(renders) {
        if let Some(bytes) = render {
            let px: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
            images.push(px.iter().map(|p| p.map(f64::from)).collect());
            sources.push((ACCUM_FORMAT, bytes));
        }
        let source = sources.len().saturating_sub(1);
        let (wt, img) = (step.weight, images.last());
        match step.op {
            CompositeOp::Accum => {
                steps.push(OpStep::Accumulate { source, scale: wt });
                reference::accumulate(&mut acc, img.expect("a render"), wt as f64);
            }
            CompositeOp::Load => {
                steps.push(OpStep::Load { source, scale: wt });
                reference::load(&mut acc, img.expect("a render"), wt as f64);
            }
            CompositeOp::Mult => {
                steps.push(OpStep::Multiply { scale: wt });
                reference::multiply(&mut acc, wt as f64);
            }
            CompositeOp::Add => {
                steps.push(OpStep::Add { value: step.value });
                reference::add(&mut acc, step.value.map(f64::from));
            }
            CompositeOp::Return => ret = wt,
        }
    }
    let want = reference::ret(&acc, ret as f64);
    let mean = want.iter().map(|p| p[0] + p[1] + p[2]).sum::<f64>() / (3 * n) as f64;
    let mut rows = Vec::new();
    for (buffer, format) in BUFFERS {
        if !crate::features::can_blend(gpu.format_features(format)) {
            continue;
        }
        let got: Rgba32f = run_ops(gpu, w, h, format, &sources, &steps, ret)?;
        let (mut sq, mut max) = (0f64, 0f64);
        for (g, r) in got.pixels.iter().zip(&want) {
            for c in 0..3 {
                let e = (g[c] as f64 - r[c]).abs();
                sq += e * e;
                max = max.max(e);
            }
        }
        rows.push(Row {
            buffer,
            rmse: (sq / (3 * n) as f64).sqrt(),
            max_error: max,
            max_lsb: max * 255.0,
        });
    }
    Ok((rows, mean))
}

/// The table as `specula bench --precision` prints it.
pub fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:<24} {:>12} {:>12} {:>12}\n",
        "buffer", "RMSE", "max error", "max (1/255)"
    );
    for r in rows {
        s += &format!(
            "{:<24} {:>12.3e} {:>12.3e} {:>12.4}\n",
            r.buffer, r.rmse, r.max_error, r.max_lsb
        );
    }
    s
}

/// `bench SCENE --precision`: the table (and with `--json FILE`, the rows there).
pub fn bench_precision(a: &super::BenchArgs) -> Result<u8> {
    let scene = a.load_scene(a.scene.as_deref())?;
    let gpu = crate::cli::open_gpu(a.validate, &a.device)?;
    let (rows, mean) = run(&gpu, &scene)?;
    let renders = scene.composite.iter().filter(|s| s.scene.is_some()).count();
    say!(
        a,
        "device: {} ({}); {}x{}, {} steps ({renders} renders) against the same steps in f64 (mean value {mean:.4})",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        scene.composite.len()
    );
    if a.talk() {
        print!("{}", table(&rows));
    }
    let v = serde_json::json!({
        "width": scene.output.width, "height": scene.output.height,
        "steps": scene.composite.len(), "reference_mean": mean,
        "rows": rows.iter().map(|r| serde_json::json!({
            "buffer": r.buffer, "rmse": r.rmse, "max_error": r.max_error,
            "max_lsb": r.max_lsb,
        })).collect::<Vec<_>>(),
    });
    a.write_json(&gpu, "precision", &scene.path, v)?;
    Ok(crate::cli::validation_status(&gpu))
}
