//! `output.sample_clamp` (issue 27, item 5): each sample's colour clamped before it is
//! accumulated, off by default. On scenes/helmet.toml with 4 samples the ball reflects the
//! beach sky's sun (brighter than 1) by default and no more than the clamp with it; with it on
//! no pixel of the ball's silhouette is brighter than each of its four neighbours by more than
//! `LONE` (the issue reported lone pixels +0.3 to +0.9 above theirs; this build measures
//! +0.112 at most with the clamp off as on: docs/scene-format.md, output.sample_clamp).

use crate::common;
use common::*;
use glam::DVec3;
use specula::image_io::Rgba32f;

/// A pixel brighter (displayed luminance, mean of R, G, B clipped to 1) than each of its four
/// neighbours by more than this is a lone bright pixel.
const LONE: f64 = 0.15;

/// The helmet scene at its own size with 4 samples and `sets`.
fn helmet(sets: &[&str]) -> Option<(specula::scene::Scene, Rgba32f)> {
    data_dir()?;
    let mut all = vec!["output.samples=4".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scene =
        specula::scene::load_with_overrides(&manifest().join("scenes/helmet.toml"), &all).unwrap();
    let img = render(&scene);
    Some((scene, img))
}

/// Pixels whose ray passes within 2.5 pixels of the mirror ball's silhouette (centre
/// (0.55, 0.2, 0), radius 0.2 in scenes/helmet.toml), by an f64 ray cast from the camera.
fn silhouette(scene: &specula::scene::Scene) -> Vec<(u32, u32)> {
    disc(scene, 2.5)
}

/// `within` > 0: the pixels whose ray passes within `within` pixels of the ball's silhouette;
/// `within` < 0: those whose ray passes `-within` pixels or more inside it.
fn disc(scene: &specula::scene::Scene, within: f64) -> Vec<(u32, u32)> {
    let c = &scene.camera;
    let eye = DVec3::from(c.position.map(f64::from));
    let forward = (DVec3::from(c.look_at.map(f64::from)) - eye).normalize();
    let right = forward.cross(DVec3::from(c.up.map(f64::from))).normalize();
    let up = right.cross(forward);
    let (w, h) = (scene.output.width, scene.output.height);
    let tan = (c.fov_y as f64 * 0.5).to_radians().tan();
    let aspect = w as f64 / h as f64;
    let (centre, radius) = (DVec3::new(0.55, 0.2, 0.0), 0.2);
    let distance = (centre - eye).length();
    let pixel = 2.0 * tan * distance / h as f64;
    let mut out = Vec::new();
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let x = (2.0 * (i as f64 + 0.5) / w as f64 - 1.0) * tan * aspect;
            let y = (1.0 - 2.0 * (j as f64 + 0.5) / h as f64) * tan;
            let d = (forward + x * right + y * up).normalize();
            let off = (centre - eye).cross(d).length();
            let keep = if within > 0.0 {
                (off - radius).abs() < within * pixel
            } else {
                off < radius + within * pixel
            };
            if keep {
                out.push((i, j));
            }
        }
    }
    assert!(
        out.len() > 100,
        "the silhouette is in view: {} pixels",
        out.len()
    );
    out
}

/// The lone bright pixels of the silhouette: (x, y, how much brighter than its neighbours).
fn lone_pixels(img: &Rgba32f, band: &[(u32, u32)]) -> Vec<(u32, u32, f64)> {
    let lum = |x: u32, y: u32| {
        let p = img.pixels[(y * img.width + x) as usize];
        (0..3).map(|c| (p[c] as f64).clamp(0.0, 1.0)).sum::<f64>() / 3.0
    };
    band.iter()
        .filter_map(|&(x, y)| {
            let mut brightest = 0f64;
            for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                brightest = brightest.max(lum((x as i32 + dx) as u32, (y as i32 + dy) as u32));
            }
            let excess = lum(x, y) - brightest;
            (excess > LONE).then_some((x, y, excess))
        })
        .collect()
}

fn report(what: &str, lone: &[(u32, u32, f64)]) {
    let worst = lone.iter().map(|l| l.2).fold(0.0, f64::max);
    eprintln!(
        "{what}: {} lone bright pixel(s), worst +{worst:.3}",
        lone.len()
    );
}

/// The largest channel over the pixels whose ray passes 3 pixels or more inside the ball.
fn ball_max(scene: &specula::scene::Scene, img: &Rgba32f) -> f32 {
    disc(scene, -3.0)
        .iter()
        .map(|&(x, y)| {
            let p = img.pixels[(y * img.width + x) as usize];
            p[0].max(p[1]).max(p[2])
        })
        .fold(0.0, f32::max)
}

#[test]
fn helmet_mirror_ball_is_clamped_only_when_asked_and_its_silhouette_has_no_lone_pixels() {
    let Some((scene, off)) = helmet(&[]) else {
        return;
    };
    assert_eq!(scene.output.sample_clamp, None, "off by default");
    let band = silhouette(&scene);
    let lone_off = lone_pixels(&off, &band);
    report("default (no clamp)", &lone_off);
    let max_off = ball_max(&scene, &off);
    let (_, on) = helmet(&["output.sample_clamp=1.0"]).unwrap();
    let lone_on = lone_pixels(&on, &band);
    report("output.sample_clamp = 1", &lone_on);
    let max_on = ball_max(&scene, &on);
    eprintln!("inside the ball: brightest channel {max_off:.3} by default, {max_on:.3} clamped");
    // Off by default: the sun's reflection in the ball is brighter than 1; clamped, no
    // sample (so no mean of samples) is.
    assert!(max_off > 1.0, "the default is unclamped: {max_off}");
    assert!(max_on <= 1.0, "each sample clamped to 1: {max_on}");
    assert!(
        lone_on.is_empty(),
        "lone bright pixels with the clamp: {lone_on:?}"
    );
}

#[test]
fn sample_clamp_bounds_each_sample_and_bad_values_are_one_line() {
    // An unlit quad of colour 3 over a black background: every sample, so every pixel, <= 0.5.
    let toml = |clamp: &str| {
        format!(
            r#"
[output]
width = 16
height = 16
color = "rgba32f"
samples = 4
{clamp}
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 30.0
[[materials]]
name = "bright"
shading = "unlit"
color = [3.0, 0.25, 3.0]
[[objects]]
mesh = "quad"
material = "bright"
"#
        )
    };
    let img = render(&scene_from_str(&toml("sample_clamp = 0.5")));
    let centre = img.pixels[(8 * 16 + 8) as usize];
    assert_eq!(&centre[..3], &[0.5, 0.25, 0.5], "{centre:?}");
    let img = render(&scene_from_str(&toml("")));
    let centre = img.pixels[(8 * 16 + 8) as usize];
    assert_eq!(
        &centre[..3],
        &[3.0, 0.25, 3.0],
        "off by default: {centre:?}"
    );
    let dir = out_dir("sample_clamp");
    for bad in ["0", "-1.0", "nan", "inf", "\"high\""] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, toml(&format!("sample_clamp = {bad}"))).unwrap();
        let o = dir.join("never.png");
        let _ = std::fs::remove_file(&o);
        let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&o)], &[]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(
            err.contains("output.sample_clamp") && err.contains("bad.toml"),
            "{err}"
        );
        assert!(!o.exists());
    }
}
