//! `bench --convergence`: error against samples and GPU time for each sample pattern.

use super::output::say;
use super::plot::{self, Axes, Fit, Series};
use super::BenchArgs;
use crate::cli::{open_gpu, validation_status};
use crate::render::Renderer;
use crate::scene::Scene;
use crate::vk::Gpu;
use crate::{image_io, metrics, InputError};
use anyhow::Result;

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

pub const PATTERNS: [crate::scene::SamplePattern; 6] = [
    crate::scene::SamplePattern::Random,
    crate::scene::SamplePattern::Stratified,
    crate::scene::SamplePattern::Halton,
    crate::scene::SamplePattern::R2,
    crate::scene::SamplePattern::Sobol,
    crate::scene::SamplePattern::Fibonacci,
];

/// Render `scene` with N = 1, 2, 4, ... `max` samples of each pattern and compare each with a
/// reference of `16 * max` halton samples (seed + 1, so it shares no samples with the runs).
///
/// With `seeds` > 1 each row is over that many seeds (seed, seed + 2, seed + 4, ...: never the
/// reference's): the root mean square of their RMSEs, the mean of the rest. One seed's RMSE is
/// one draw of a random variable (a seed is a randomisation: random's points, Owen's
/// scrambles, the rotations), and on a scene of few edge pixels those draws spread widely.
pub fn convergence_rows(
    gpu: &Gpu,
    scene: &Scene,
    max: u32,
    seeds: u32,
) -> Result<Vec<ConvergenceRow>> {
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
            let (mut gpu_ms, mut mse, mut psnr, mut flip) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..seeds.max(1) {
                let mut s = scene.clone();
                s.output.samples = n;
                s.output.pattern = p;
                s.output.seed = scene.output.seed.wrapping_add(2 * k as u64);
                let r = Renderer::new(gpu, &s)?;
                r.run()?; // warm-up (the driver compiles shaders at the first submit)
                let stats = r.run()?;
                let img = r.read_output()?;
                let c = metrics::compare(&ref_img, &img).map_err(|e| anyhow::anyhow!("{e}"))?;
                gpu_ms += stats.gpu_total_ms;
                mse += c.rmse * c.rmse;
                psnr += c.psnr;
                flip += c.mean_flip;
            }
            let k = seeds.max(1) as f64;
            rows.push(ConvergenceRow {
                samples: n,
                pattern: p.as_str().to_string(),
                gpu_ms: gpu_ms / k,
                rmse: (mse / k).sqrt(),
                psnr: psnr / k,
                flip: flip / k,
            });
            n *= 2;
        }
    }
    Ok(rows)
}

/// The rows as `specula bench --convergence` prints them.
pub fn table(rows: &[ConvergenceRow]) -> String {
    let mut s = format!(
        "{:<10} {:>7} {:>9} {:>9} {:>9} {:>10}\n",
        "pattern", "samples", "GPU ms", "RMSE", "PSNR dB", "mean FLIP"
    );
    for r in rows {
        s += &format!(
            "{:<10} {:>7} {:>9.3} {:>9.5} {:>9.2} {:>10.5}\n",
            r.pattern, r.samples, r.gpu_ms, r.rmse, r.psnr, r.flip
        );
    }
    s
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

/// `bench --convergence`: rows printed and written (JSON), fitted slopes, an SVG plot.
pub fn bench_convergence(a: &BenchArgs, max: u32, seeds: u32) -> Result<u8> {
    let scene = a.load_scene(a.scene.as_deref())?;
    if max == 0 || !max.is_power_of_two() {
        return Err(InputError("--max-samples: must be a power of two".into()).into());
    }
    if seeds == 0 {
        return Err(InputError("--seeds: must be at least 1".into()).into());
    }
    if !scene.output.antialias && scene.camera.aperture == 0.0 && !scene.has_motion() {
        return Err(InputError(format!(
            "{}: output.antialias: the scene varies nothing across samples (no antialiasing, lens or motion)",
            scene.path.display()
        ))
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let rows = convergence_rows(&gpu, &scene, max, seeds)?;
    say!(
        a,
        "device: {} ({}); {}x{}, reference {} halton samples, {seeds} seed(s) a row",
        gpu.name,
        gpu.driver,
        scene.output.width,
        scene.output.height,
        16 * max
    );
    if a.talk() {
        print!("{}", table(&rows));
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
        say!(
            a,
            "{:<10} slope {slope:+.3}  reaches random's {max}-sample RMSE {target:.5} at ~{needed:.1} samples",
            p.as_str()
        );
        fits.push(serde_json::json!({"pattern": p.as_str(), "slope": slope, "intercept": b, "samples_for_random_max_error": needed}));
    }
    let title = format!(
        "{} ({}x{}, reference {} halton samples) on {}",
        scene
            .path
            .file_name()
            .map_or("".into(), |n| n.to_string_lossy()),
        scene.output.width,
        scene.output.height,
        16 * max,
        gpu.name
    );
    // The plot only where asked: beside the --json file.
    if let Some(svg_path) = a.json_file().map(|j| j.with_extension("svg")) {
        let svg = plot(&rows, &title)?;
        image_io::write_bytes_atomic(&svg_path, svg.as_bytes())?;
        say!(a, "plot: {}", svg_path.display());
    }
    let v = serde_json::json!({
        "width": scene.output.width, "height": scene.output.height,
        "reference_samples": 16 * max, "seeds": seeds, "rows": rows, "fits": fits,
    });
    a.write_json(&gpu, "convergence", &scene.path, v)?;
    Ok(validation_status(&gpu))
}

/// The study's plot: RMSE against samples per pixel, each pattern with its fitted power law
/// ([`convergence_fit`]), and RMSE against the frame's GPU time.
pub fn plot(rows: &[ConvergenceRow], title: &str) -> Result<String> {
    let series = |name: &str, x: fn(&ConvergenceRow) -> f64| Series {
        name: name.into(),
        points: rows
            .iter()
            .filter(|r| r.pattern == name && r.rmse > 0.0 && x(r) > 0.0)
            .map(|r| (x(r), r.rmse))
            .collect(),
    };
    let fits: Vec<(Series, Fit)> = PATTERNS
        .iter()
        .map(|p| {
            let (slope, intercept) = convergence_fit(rows, p.as_str());
            (
                series(p.as_str(), |r| r.samples as f64),
                Fit { slope, intercept },
            )
        })
        .collect();
    let times: Vec<Series> = PATTERNS
        .iter()
        .map(|p| series(p.as_str(), |r| r.gpu_ms))
        .collect();
    let by_samples = Axes {
        caption: "RMSE against samples per pixel",
        x: "samples per pixel (log)",
        y: "RMSE against the reference (log)",
    };
    let by_time = Axes {
        caption: "RMSE against GPU time per frame",
        x: "GPU ms per frame (log)",
        y: "RMSE against the reference (log)",
    };
    plot::fits_and_lines_svg(title, (&by_samples, &fits), (&by_time, &times))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows on exact power laws: rmse = 0.1 * n^slope, each pattern its own slope.
    fn synthetic_rows() -> Vec<ConvergenceRow> {
        let slopes = [-0.5, -0.75, -0.8, -0.85, -0.95];
        let mut rows = Vec::new();
        for (p, s) in PATTERNS.iter().zip(slopes) {
            for k in 0..9 {
                let n = 1u32 << k;
                rows.push(ConvergenceRow {
                    samples: n,
                    pattern: p.as_str().into(),
                    gpu_ms: 0.4 * n as f64,
                    rmse: 0.1 * (n as f64).powf(s),
                    psnr: 0.0,
                    flip: 0.0,
                });
            }
        }
        rows
    }

    #[test]
    fn convergence_plot_has_ticks_labels_and_each_fitted_slope() {
        let svg = plot(&synthetic_rows(), "test").unwrap();
        if let Some(dir) = &crate::config::Config::get().hooks.plot_dir {
            std::fs::write(dir.join("convergence-test.svg"), &svg).unwrap();
        }
        for want in [
            "random: slope -0.50",
            "sobol: slope -0.95",
            "samples per pixel (log)",
            "GPU ms per frame (log)",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
        // Tick numbers are text elements of their own lines.
        for tick in ["1e-2", "1e-3", "10", "100"] {
            assert!(svg.lines().any(|l| l.trim() == tick), "tick {tick} missing");
        }
    }
}
