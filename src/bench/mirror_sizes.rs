//! `bench --mirror-sizes`: a curved mirror's cube face size against the GPU time of its
//! pre-pass and the error of its reflection.

use super::output::say;
use super::{summary, BenchArgs};
use crate::cli::{open_gpu, validation_status};
use crate::render::Renderer;
use crate::scene::Scene;
use crate::{image_io, metrics, InputError};
use anyhow::Result;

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
    let scene = a.load_scene(a.scene.as_deref())?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let Some(mirror) =
        (0..scene.objects.len()).find(|&i| crate::mirror::mirror_face_size(&scene, i).is_some())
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
        let assets = crate::assets::load(&scene)?;
        let options = crate::features::RenderOptions {
            mirror_face_size: Some(size),
            ..crate::features::RenderOptions::from_env()
        };
        let r = Renderer::with_options(&gpu, &scene, &assets, options)?;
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
    say!(
        a,
        "device: {} ({}); {}x{}, object {mirror}'s cube face forced, medians over {} frames; error of the reflection against {}",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        a.frames,
        MIRROR_SIZES[MIRROR_SIZES.len() - 1]
    );
    say!(
        a,
        "{:>6} {:>12} {:>10} {:>10} {:>10} {:>10}",
        "size",
        "pre-pass ms",
        "mips ms",
        "rmse",
        "psnr dB",
        "flip"
    );
    let mut rows = Vec::new();
    for (size, prepass_ms, mips_ms, image) in &timed {
        let e = metrics::compare(reference, image).map_err(|e| anyhow::anyhow!("{e}"))?;
        say!(
            a,
            "{size:>6} {prepass_ms:>12.3} {mips_ms:>10.3} {:>10.5} {:>10.2} {:>10.5}",
            e.rmse,
            e.psnr,
            e.mean_flip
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
    let v = serde_json::json!({"object": mirror, "rows": rows});
    a.write_json(&gpu, "mirror-sizes", &scene.path, v)?;
    Ok(validation_status(&gpu))
}

/// The pixel square (x0, y0, x1, y1), exclusive ends, that bounds object `i`'s bounding
/// sphere on screen, within the image.
fn mirror_square(scene: &Scene, i: usize) -> (u32, u32, u32, u32) {
    let crate::camera::View { view, proj, .. } = crate::camera::View::camera(scene);
    let model = scene.objects[i].model_matrix(0.0);
    let radius = (0..3)
        .map(|k| model.col(k).truncate().length())
        .fold(0.0f32, f32::max);
    let centre = crate::mirror::object_centre(scene, i);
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
