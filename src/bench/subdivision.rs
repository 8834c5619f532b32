//! `specula bench SCENE --subdivision`: the lecture's question "subdivide the texture-mapped
//! triangles into smaller triangles. Is it correct?", answered with numbers.
//!
//! The scene is rendered with every material's texture coordinates affine (screen-space
//! linear) and every object split by `subdivide` = 1, 2, 4, ... 32, and compared with the same
//! view perspective-correct (not subdivided): RMSE, PSNR, mean FLIP, and the shade pass's GPU
//! time. Affine interpolation is exact only where 1/w is constant over a triangle, so the
//! error falls as the triangles shrink, but never reaches zero at a fixed screen size.

use super::output::say;
use super::plot::{self, Axes, Mark, Series};
use crate::graph::execute::FrameStats;
use crate::image_io::Rgba32f;
use crate::metrics;
use crate::render::Renderer;
use crate::scene::{self, Interpolation, Scene};
use crate::vk::Gpu;
use anyhow::Result;

/// The subdivision levels of the study.
pub const LEVELS: [u32; 6] = [1, 2, 4, 8, 16, 32];

pub struct Row {
    pub level: u32,
    /// Triangles drawn (all objects, after subdivision).
    pub triangles: usize,
    /// Median GPU ms of the shade pass.
    pub shade_ms: f64,
    pub stats: metrics::ErrorStats,
}

/// `scene` with every material's interpolation set to `i`, every object subdivided by
/// `level`, rendered to rgba32f.
pub fn with_level(scene: &Scene, i: Interpolation, level: u32) -> Scene {
    let mut s = scene.clone();
    s.output.color = scene::ColorFormat::Rgba32f;
    for m in &mut s.materials {
        m.interpolation = i;
    }
    for o in &mut s.objects {
        o.subdivide = level;
    }
    s
}

/// Render `scene` once to warm up, then `frames` times: its image and the shade pass's median.
fn render(gpu: &Gpu, scene: &Scene, frames: u32) -> Result<(Rgba32f, f64, usize)> {
    let assets = crate::assets::load(scene)?;
    let triangles = assets
        .meshes
        .iter()
        .map(|m| m.indices.len() / 3)
        .chain(assets.gltf.iter().map(|g| g.mesh.indices.len() / 3))
        .sum();
    let r = Renderer::with_assets(gpu, scene, &assets)?;
    r.run()?; // the driver compiles its shaders at the first submit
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
    Ok((r.read_output()?, super::summary(&mut t).0, triangles))
}

/// The study's rows, one per level of [`LEVELS`].
pub fn run(gpu: &Gpu, scene: &Scene, frames: u32) -> Result<Vec<Row>> {
    let (reference, _, _) = render(gpu, &with_level(scene, Interpolation::Perspective, 1), 1)?;
    let mut rows = Vec::new();
    for level in LEVELS {
        let s = with_level(scene, Interpolation::Affine, level);
        let (img, shade_ms, triangles) = render(gpu, &s, frames)?;
        rows.push(Row {
            level,
            triangles,
            shade_ms,
            stats: metrics::compare(&reference, &img)?,
        });
    }
    Ok(rows)
}

/// The table as `specula bench --subdivision` prints it.
pub fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:>6} {:>10} {:>14} {:>9} {:>9} {:>10}\n",
        "level", "triangles", "shade ms (med)", "RMSE", "PSNR dB", "mean FLIP"
    );
    for r in rows {
        s += &format!(
            "{:>6} {:>10} {:>14.3} {:>9.5} {:>9.2} {:>10.5}\n",
            r.level, r.triangles, r.shade_ms, r.stats.rmse, r.stats.psnr, r.stats.mean_flip
        );
    }
    s
}

/// `bench SCENE --subdivision`: the table, and with `--json FILE` the rows there and their
/// plot (error and shade time against the level) as FILE with `.svg`.
pub fn bench_subdivision(a: &super::BenchArgs) -> Result<u8> {
    let scene = a.load_scene(a.scene.as_deref())?;
    if a.frames == 0 {
        return Err(crate::InputError("--frames: must be at least 1".into()).into());
    }
    let gpu = crate::cli::open_gpu(a.validate, &a.device)?;
    let rows = run(&gpu, &scene, a.frames)?;
    say!(
        a,
        "device: {} ({}); {}x{}, shade pass median over {} frames; affine at each level against perspective-correct",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        a.frames
    );
    if a.talk() {
        print!("{}", table(&rows));
    }
    let v = serde_json::json!({
        "frames": a.frames,
        "width": scene.output.width, "height": scene.output.height,
        "rows": rows.iter().map(|r| serde_json::json!({
            "level": r.level, "triangles": r.triangles, "shade_median_ms": r.shade_ms,
            "rmse": r.stats.rmse, "psnr": r.stats.psnr, "mean_flip": r.stats.mean_flip,
        })).collect::<Vec<_>>(),
    });
    a.write_json(&gpu, "subdivision", &scene.path, v)?;
    if let Some(json) = a.json_file() {
        let path = json.with_extension("svg");
        let title = format!("Subdivision against affine flaws ({})", gpu.name);
        let svg = plot(&rows, &title)?;
        crate::image_io::write_bytes_atomic(&path, svg.as_bytes())?;
        say!(a, "plot: {}", path.display());
    }
    Ok(crate::cli::validation_status(&gpu))
}

/// The study's plot: the error (RMSE and mean FLIP) against the level (log-log), and RMSE
/// against the shade pass's median GPU time, a point per level.
pub fn plot(rows: &[Row], title: &str) -> Result<String> {
    let series = |name: &str, f: fn(&Row) -> f64| Series {
        name: name.into(),
        points: rows
            .iter()
            .filter(|r| f(r) > 0.0)
            .map(|r| (r.level as f64, f(r)))
            .collect(),
    };
    let errors = [
        series("RMSE", |r| r.stats.rmse),
        series("mean FLIP", |r| r.stats.mean_flip),
    ];
    let marks: Vec<Mark> = rows
        .iter()
        .filter(|r| r.stats.rmse > 0.0)
        .map(|r| Mark {
            at: (r.shade_ms, r.stats.rmse),
            tag: format!("n = {}", r.level),
            legend: None,
        })
        .collect();
    let by_level = Axes {
        caption: "Error against the subdivision level",
        x: "subdivide n (each triangle into n^2; log)",
        y: "affine against perspective-correct (log)",
    };
    let by_time = Axes {
        caption: "RMSE against the shade pass's GPU time",
        x: "shade pass, median GPU ms",
        y: "RMSE (log)",
    };
    plot::lines_and_marks_svg(title, (&by_level, &errors), (&by_time, &marks))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subdivision_plot_has_both_panels_and_every_level() {
        let rows: Vec<Row> = LEVELS
            .iter()
            .map(|&n| Row {
                level: n,
                triangles: 4 * (n * n) as usize,
                shade_ms: 1.0 + 0.01 * (n * n) as f64,
                stats: metrics::ErrorStats {
                    rmse: 0.1 / (n * n) as f64,
                    psnr: 20.0,
                    mean_flip: 0.05 / n as f64,
                },
            })
            .collect();
        let svg = plot(&rows, "subdivision").unwrap();
        for want in [
            "RMSE",
            "mean FLIP",
            "n = 1",
            "n = 32",
            "shade pass, median GPU ms",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
    }
}
