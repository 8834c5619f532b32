//! `specula bench SCENE --filters`: speed against error of the texture filter modes.
//!
//! The scene is rendered once per mode with every material's filter replaced (wrap kept):
//! nearest, linear, nearest-mip-nearest, trilinear, trilinear with 16x anisotropy
//! (clamped to the device's limit), and the shader's footprint filter (`filter.footprint`)
//! with at most 4 and 16 taps (the name says which; the JSON has `footprint`). Each is
//! compared with a supersampled reference of the same view: the scene with mipmapping off
//! (linear, level 0 only) rendered at `factor` times the resolution and box-averaged on the
//! CPU (factor^2 samples per pixel, area averaging). Printed: the shade pass's GPU time
//! (median over frames), RMSE, PSNR and mean FLIP.

use super::plot::{self, Axes, Mark};
use crate::graph::execute::FrameStats;
use crate::image_io::Rgba32f;
use crate::metrics;
use crate::render::Renderer;
use crate::scene::{self, FilterMode, MipFilter, Scene};
use crate::vk::Gpu;
use anyhow::Result;

/// One row of the study: a filter every material is given (wrap kept).
#[derive(Clone, Copy, Debug)]
pub struct Mode {
    pub name: &'static str,
    /// mag and min.
    pub filter: FilterMode,
    pub mip: MipFilter,
    pub anisotropy: u32,
    /// `filter.footprint`: the shader's own footprint lookup, at most this many taps.
    pub footprint: u32,
}

const fn mode(name: &'static str, filter: FilterMode, mip: MipFilter, anisotropy: u32) -> Mode {
    Mode {
        name,
        filter,
        mip,
        anisotropy,
        footprint: 0,
    }
}

/// The modes, cheapest first.
pub const MODES: [Mode; 7] = [
    mode("nearest", FilterMode::Nearest, MipFilter::None, 1),
    mode("linear", FilterMode::Linear, MipFilter::None, 1),
    mode(
        "nearest-mip-nearest",
        FilterMode::Nearest,
        MipFilter::Nearest,
        1,
    ),
    mode("trilinear", FilterMode::Linear, MipFilter::Linear, 1),
    mode(
        "trilinear+aniso16",
        FilterMode::Linear,
        MipFilter::Linear,
        16,
    ),
    Mode {
        footprint: 4,
        ..mode("footprint4", FilterMode::Linear, MipFilter::Linear, 1)
    },
    Mode {
        footprint: 16,
        ..mode("footprint16", FilterMode::Linear, MipFilter::Linear, 1)
    },
];

pub struct Row {
    pub mode: &'static str,
    pub anisotropy: u32,
    pub footprint: u32,
    pub shade_ms: f64,
    pub stats: metrics::ErrorStats,
}

/// `scene` with every material's filter set to `mode`'s (wrap kept), rendered to rgba32f.
pub fn with_filter(scene: &Scene, mode: &Mode) -> Scene {
    let mut s = scene.clone();
    s.output.color = scene::ColorFormat::Rgba32f;
    for m in &mut s.materials {
        m.filter.mag = mode.filter;
        m.filter.min = mode.filter;
        m.filter.mip = mode.mip;
        m.filter.anisotropy = mode.anisotropy;
        m.filter.footprint = mode.footprint;
    }
    s
}

/// Average `factor` x `factor` blocks.
pub fn box_down(img: &Rgba32f, factor: u32) -> Rgba32f {
    let (w, h) = (img.width / factor, img.height / factor);
    let mut pixels = Vec::with_capacity((w * h) as usize);
    let n = (factor * factor) as f64;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0f64; 4];
            for dy in 0..factor {
                for dx in 0..factor {
                    let p = img.pixels[((y * factor + dy) * img.width + x * factor + dx) as usize];
                    for c in 0..4 {
                        acc[c] += p[c] as f64;
                    }
                }
            }
            pixels.push(acc.map(|v| (v / n) as f32));
        }
    }
    Rgba32f {
        width: w,
        height: h,
        pixels,
    }
}

/// The supersampled reference of `scene` (mipmapping off) at its own size.
pub fn reference(gpu: &Gpu, scene: &Scene, factor: u32) -> Result<Rgba32f> {
    let mut s = with_filter(
        scene,
        &mode("reference", FilterMode::Linear, MipFilter::None, 1),
    );
    s.output.width *= factor;
    s.output.height *= factor;
    let r = Renderer::new(gpu, &s)?;
    r.run()?;
    Ok(box_down(&r.read_output()?, factor))
}

pub fn run(gpu: &Gpu, scene: &Scene, frames: u32, factor: u32) -> Result<Vec<Row>> {
    let reference = reference(gpu, scene, factor)?;
    let max_aniso = if gpu.features.sampler_anisotropy == ash::vk::TRUE {
        gpu.limits().max_sampler_anisotropy as u32
    } else {
        1
    };
    let mut rows = Vec::new();
    for m in MODES {
        let m = Mode {
            anisotropy: m.anisotropy.min(max_aniso).max(1),
            ..m
        };
        let s = with_filter(scene, &m);
        let r = Renderer::new(gpu, &s)?;
        r.run()?; // warm-up: the driver compiles shaders at first submit
        let runs: Vec<FrameStats> = (0..frames).map(|_| r.run()).collect::<Result<_>>()?;
        let mut t: Vec<f64> = runs
            .iter()
            .map(|fs| {
                fs.passes
                    .iter()
                    .filter(|p| p.kind == "shade")
                    .map(|p| p.gpu_ms)
                    .sum()
            })
            .collect();
        let (shade_ms, _, _) = super::summary(&mut t);
        let img = r.read_output()?;
        let stats = metrics::compare(&reference, &img)?;
        rows.push(Row {
            mode: m.name,
            anisotropy: m.anisotropy,
            footprint: m.footprint,
            shade_ms,
            stats,
        });
    }
    Ok(rows)
}

/// The table as `specula bench --filters` prints it.
pub fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:<22} {:>6} {:>14} {:>9} {:>9} {:>10}\n",
        "mode", "aniso", "shade ms (med)", "RMSE", "PSNR dB", "mean FLIP"
    );
    for r in rows {
        s += &format!(
            "{:<22} {:>6} {:>14.3} {:>9.5} {:>9.2} {:>10.5}\n",
            r.mode, r.anisotropy, r.shade_ms, r.stats.rmse, r.stats.psnr, r.stats.mean_flip
        );
    }
    s
}

/// With `--json`: the rows as JSON there (a file or `-`), and with a file their plot
/// ([`plot`]) beside it, FILE with .svg; the plot's path.
pub fn write_outputs(
    rows: &[Row],
    a: &super::BenchArgs,
    gpu: &Gpu,
    scene: &std::path::Path,
) -> Result<Option<std::path::PathBuf>> {
    let v = serde_json::json!({
        "frames": a.frames,
        "rows": rows.iter().map(|r| serde_json::json!({
            "mode": r.mode, "anisotropy": r.anisotropy, "footprint": r.footprint,
            "shade_median_ms": r.shade_ms,
            "rmse": r.stats.rmse, "psnr": r.stats.psnr, "mean_flip": r.stats.mean_flip,
        })).collect::<Vec<_>>(),
    });
    a.write_json(gpu, "filters", scene, v)?;
    let Some(json) = a.json_file() else {
        return Ok(None);
    };
    let path = json.with_extension("svg");
    let title = format!("Texture filters: speed against error ({})", gpu.name);
    let svg = self::plot(rows, &title)?;
    crate::image_io::write_bytes_atomic(&path, svg.as_bytes())?;
    Ok(Some(path))
}

/// The study's plot: mean FLIP against the shade pass's median GPU time, a labelled point
/// per mode (speed to the left, error down: the best mode sits lower left).
pub fn plot(rows: &[Row], title: &str) -> Result<String> {
    let marks: Vec<Mark> = rows
        .iter()
        .map(|r| Mark {
            at: (r.shade_ms, r.stats.mean_flip),
            tag: r.mode.to_string(),
            legend: Some(format!("{} (PSNR {:.1} dB)", r.mode, r.stats.psnr)),
        })
        .collect();
    let axes = Axes {
        caption: title,
        x: "shade pass, median GPU ms",
        y: "mean FLIP against the supersampled reference",
    };
    plot::marks_svg(&axes, &marks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_plot_names_every_mode_with_its_psnr() {
        let rows: Vec<Row> = MODES
            .iter()
            .enumerate()
            .map(|(k, m)| Row {
                mode: m.name,
                anisotropy: m.anisotropy,
                footprint: m.footprint,
                shade_ms: 1.0 + k as f64,
                stats: metrics::ErrorStats {
                    rmse: 0.1 / (1.0 + k as f64),
                    psnr: 20.0 + k as f64,
                    mean_flip: 0.05 - 0.01 * k as f64,
                },
            })
            .collect();
        let svg = plot(&rows, "filters").unwrap();
        for want in [
            "nearest (PSNR 20.0 dB)",
            "trilinear+aniso16 (PSNR 24.0 dB)",
            "shade pass, median GPU ms",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
        assert!(svg.lines().any(|l| l.trim() == "3.00"), "an x tick");
    }
}
