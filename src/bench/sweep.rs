//! `specula bench SCENE --sweep KEY=V1,V2,...`: the frame bench once per value of one scene
//! key (set as `--set KEY=V` after the other `--set`s), one row each: the frame's GPU time
//! (p50, p5, p95, MAD over the measured frames), its most expensive pass, and with
//! `--reference IMAGE` the render's RMSE, PSNR and mean FLIP against that image.

use super::output::say;
use super::{measure, series_of, stats::Spread, BenchArgs, GPU_TOTAL};
use crate::cli::{open_gpu, validation_status};
use crate::image_io::{self, Rgba32f};
use crate::metrics::{self, ErrorStats};
use crate::render::Renderer;
use crate::InputError;
use anyhow::Result;
use std::path::Path;

/// `KEY=V1,V2,...` -> (KEY, [V1, V2, ...]); commas inside brackets, braces or quotes belong
/// to a value (`camera.position=[0,1,2],[0,2,4]`).
pub fn parse_sweep(spec: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = spec
        .split_once('=')
        .ok_or_else(|| format!("--sweep {spec:?}: expected KEY=V1,V2,..."))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("--sweep {spec:?}: an empty key"));
    }
    let (mut out, mut cur, mut depth, mut quote) = (Vec::new(), String::new(), 0i32, None);
    for c in values.chars() {
        match (c, quote) {
            ('"' | '\'', None) => quote = Some(c),
            (q, Some(open)) if q == open => quote = None,
            ('[' | '{', None) => depth += 1,
            (']' | '}', None) => depth -= 1,
            (',', None) if depth == 0 => {
                out.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    out.push(cur);
    let out: Vec<String> = out.into_iter().map(|v| v.trim().to_string()).collect();
    if let Some(i) = out.iter().position(String::is_empty) {
        return Err(format!("--sweep {key}: value {} is empty", i + 1));
    }
    Ok((key.to_string(), out))
}

/// One value's figures.
struct Row {
    value: String,
    frame: Spread,
    top_pass: (String, f64),
    error: Option<ErrorStats>,
}

pub fn bench_sweep(a: &BenchArgs, spec: &str, reference: Option<&Path>) -> Result<u8> {
    let (key, values) = parse_sweep(spec).map_err(InputError)?;
    if a.frames == 0 {
        return Err(InputError("--frames: must be at least 1".into()).into());
    }
    let reference = reference
        .map(|p| image_io::load_linear(p).map_err(|e| InputError(format!("--reference: {e}"))))
        .transpose()?;
    // Every value's scene is checked before the device opens (exit 2, the key named).
    let scenes = values
        .iter()
        .map(|v| {
            let mut o = a.overrides();
            o.sets.push(format!("{key}={v}"));
            crate::cli::load_scene_with(a.scene.as_deref(), &o)
        })
        .collect::<Result<Vec<_>>>()?;
    if let (Some(r), Some(s)) = (&reference, scenes.first()) {
        if (r.width, r.height) != (s.output.width, s.output.height) {
            return Err(InputError(format!(
                "--reference: {}x{} but the scene renders {}x{}",
                r.width, r.height, s.output.width, s.output.height
            ))
            .into());
        }
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let mut rows = Vec::new();
    for (value, scene) in values.iter().zip(&scenes) {
        let r = Renderer::new(&gpu, scene)?;
        let (_, frames, _) = measure(&r, None, a)?;
        let series = series_of(&frames);
        let frame = series
            .iter()
            .find(|s| s.name == GPU_TOTAL)
            .map(|s| Spread::of(&s.samples))
            .expect("a frame total");
        let top_pass = series
            .iter()
            .filter(|s| s.kind != "frame")
            .map(|s| (s.name.clone(), Spread::of(&s.samples).p50))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or_default();
        let error = match &reference {
            Some(img) => Some(error_of(img, &r.read_output()?)?),
            None => None,
        };
        rows.push(Row {
            value: value.clone(),
            frame,
            top_pass,
            error,
        });
    }
    say!(
        a,
        "device: {} ({}); {key} swept over {} values, {} frames each after {} warm-up frame(s)",
        gpu.name,
        gpu.driver,
        values.len(),
        a.frames,
        a.warmup
    );
    say!(a, "{}", table(&key, &rows).trim_end());
    let scene_path = scenes.first().map(|s| s.path.clone()).unwrap_or_default();
    a.write_json(&gpu, "sweep", &scene_path, json(&key, &rows))?;
    Ok(validation_status(&gpu))
}

fn error_of(reference: &Rgba32f, img: &Rgba32f) -> Result<ErrorStats> {
    Ok(metrics::compare(reference, img).map_err(|e| InputError(format!("--reference: {e}")))?)
}

fn table(key: &str, rows: &[Row]) -> String {
    let with_error = rows.iter().any(|r| r.error.is_some());
    let mut s = format!(
        "{:<20} {:>9} {:>9} {:>9} {:>9}  {:<28}",
        key, "gpu p50", "p5", "p95", "MAD", "top pass (p50 ms)"
    );
    if with_error {
        s += &format!(" {:>9} {:>8} {:>9}", "RMSE", "PSNR", "mean FLIP");
    }
    s.push('\n');
    for r in rows {
        let f = &r.frame;
        let mark = if f.relative_mad() > super::stats::NOISY {
            " !"
        } else {
            ""
        };
        let top = format!("{} ({:.3})", r.top_pass.0, r.top_pass.1);
        s += &format!(
            "{:<20} {:>9.3} {:>9.3} {:>9.3} {:>9.3}  {top:<28}",
            r.value, f.p50, f.p5, f.p95, f.mad
        );
        if let Some(e) = &r.error {
            s += &format!(" {:>9.5} {:>8.2} {:>9.5}", e.rmse, e.psnr, e.mean_flip);
        }
        s += mark;
        s.push('\n');
    }
    s
}

fn json(key: &str, rows: &[Row]) -> serde_json::Value {
    let rows: Vec<_> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "value": r.value,
                "gpu_total": r.frame,
                "top_pass": { "name": r.top_pass.0, "median_ms": r.top_pass.1 },
                "rmse": r.error.map(|e| e.rmse),
                "psnr": r.error.map(|e| if e.psnr.is_finite() { Some(e.psnr) } else { None }),
                "mean_flip": r.error.map(|e| e.mean_flip),
            })
        })
        .collect();
    serde_json::json!({ "key": key, "rows": rows })
}

#[cfg(test)]
mod tests {
    use super::parse_sweep;

    #[test]
    fn splits_at_top_level_commas_only() {
        let (k, v) = parse_sweep("camera.position=[0,1,2], [0, 2, 4]").unwrap();
        assert_eq!(k, "camera.position");
        assert_eq!(v, vec!["[0,1,2]", "[0, 2, 4]"]);
        let (_, v) = parse_sweep("x=\"a,b\",c,{ k = [1,2] }").unwrap();
        assert_eq!(v, vec!["\"a,b\"", "c", "{ k = [1,2] }"]);
        let (_, v) = parse_sweep("output.samples=1,4,16").unwrap();
        assert_eq!(v, vec!["1", "4", "16"]);
    }

    #[test]
    fn malformed_sweeps_name_the_problem() {
        assert!(parse_sweep("camera.fov_y")
            .unwrap_err()
            .contains("expected KEY=V1"));
        assert!(parse_sweep("=1,2").unwrap_err().contains("an empty key"));
        assert_eq!(
            parse_sweep("camera.fov_y=30,,40").unwrap_err(),
            "--sweep camera.fov_y: value 2 is empty"
        );
    }
}
