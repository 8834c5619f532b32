//! Accumulation with translucent and alpha-tested materials: every sample renders what a
//! single-sample frame with that sample's camera renders (`RenderOptions::only_sample`, the
//! plain one-sample plan: depth-tested opaque draws, then the translucent ones blended in
//! order), so N accumulated samples equal the mean of those N single-sample renders.

use crate::common;
use common::*;
use specula::assets::{self, Assets};
use specula::features::RenderOptions;
use specula::image_io::Rgba32f;
use specula::scene::{AlphaMode, Scene};

/// Pixels whose value in `one` (a single sample) differs from the mean by more than `d`.
fn varying_pixels(one: &Rgba32f, mean: &[[f64; 4]], d: f64) -> usize {
    one.pixels
        .iter()
        .zip(mean)
        .filter(|(a, m)| (0..3).any(|c| (a[c] as f64 - m[c]).abs() > d))
        .count()
}

/// AlphaBlendModeTest (OPAQUE, MASK and BLEND panels in front of a backdrop), antialiased
/// and through a lens, rgba32f so that the single-sample frames keep the whole range too.
fn alpha_modes_scene(path: &std::path::Path) -> Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 192
height = 72
color = "rgba32f"
depth = "d32f"
background = [0.2, 0.3, 0.8]
samples = 16
pattern = "sobol"
[camera]
position = [0.0, 1.05, 7.0]
look_at = [0.0, 1.05, 0.0]
fov_y = 30.0
aperture = 0.08
focus_distance = 7.0
[ambient]
color = [0.6, 0.6, 0.6]
[[lights]]
kind = "directional"
direction = [-0.3, -0.5, -1.0]
intensity = 0.8
[[objects]]
gltf = "{}"
"#,
        path.display()
    ))
}

fn alpha_modes_asset() -> Option<std::path::PathBuf> {
    let p = data_dir()?.join("trimesh-models/AlphaBlendModeTest.glb");
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

/// `scene` accumulated against the mean of its single-sample frames: equal to f32 rounding.
fn check_equals_mean(name: &str, scene: &Scene, assets: &Assets, add_passes: bool) {
    let (accumulated, names) = render_opts(scene, assets, RenderOptions::default());
    let adds = names
        .iter()
        .filter(|n| n.starts_with("accumulate add"))
        .count();
    // Translucent draws blend in each sample's own image (add passes); MASK alone keeps the
    // direct path (alpha-tested pre-pass, EQUAL-tested shading added into the sum).
    let want = if add_passes {
        scene.output.samples as usize
    } else {
        0
    };
    assert_eq!(adds, want, "{name}: {names:?}");
    let mean = mean_of_single_samples(scene, assets);
    let one = render_opts(
        scene,
        assets,
        RenderOptions {
            only_sample: Some(0),
            ..Default::default()
        },
    )
    .0;
    let varying = varying_pixels(&one, &mean, 0.02);
    let diff = max_difference(&accumulated, &mean);
    let dir = out_dir("accum_translucent");
    specula::image_io::save_png_srgb(&dir.join(format!("{name}.png")), &accumulated).unwrap();
    eprintln!("{name}: max |accumulated - mean| {diff:.2e}; {varying} pixels vary by > 0.02");
    assert!(
        varying > 200,
        "{name}: the samples hardly differ ({varying} pixels)"
    );
    assert!(
        diff < 2e-6,
        "{name}: accumulated differs from the mean of its samples by {diff}"
    );
    assert!(accumulated
        .pixels
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite())));
}

#[test]
fn mask_panels_accumulate_as_their_single_samples() {
    let Some(path) = alpha_modes_asset() else {
        return;
    };
    let scene = alpha_modes_scene(&path);
    let mut a = assets::load(&scene).unwrap();
    // MASK only: the BLEND panels drawn OPAQUE.
    for g in &mut a.gltf {
        if g.material.alpha_mode == AlphaMode::Blend {
            g.material.alpha_mode = AlphaMode::Opaque;
        }
    }
    assert!(a
        .gltf
        .iter()
        .any(|g| matches!(g.material.alpha_mode, AlphaMode::Mask(_))));
    check_equals_mean("mask", &scene, &a, false);
}

#[test]
fn blend_panels_accumulate_as_their_single_samples() {
    let Some(path) = alpha_modes_asset() else {
        return;
    };
    let scene = alpha_modes_scene(&path);
    let a = assets::load(&scene).unwrap();
    assert!(a
        .gltf
        .iter()
        .any(|g| g.material.alpha_mode == AlphaMode::Blend));
    check_equals_mean("mask-and-blend", &scene, &a, true);
}

/// Two overlapping translucent spheres (sorted back to front) and an additive quad over a lit
/// floor, with an environment shown behind them, through a lens, antialiased.
const GLASS: &str = r#"
[output]
width = 96
height = 64
color = "rgba32f"
samples = 16
pattern = "halton"
transparency = "TRANSPARENCY"
[camera]
position = [0.0, 0.6, 3.5]
look_at = [0.0, 0.2, 0.0]
fov_y = 40.0
aperture = 0.1
focus_distance = 3.5
[environment]
color = [0.3, 0.4, 0.7]
show = true
[[lights]]
kind = "directional"
direction = [-0.4, -1.0, -0.5]
[[materials]]
name = "floor"
color = [0.7, 0.6, 0.5]
[[materials]]
name = "red glass"
color = [0.9, 0.1, 0.1]
opacity = 0.4
[[materials]]
name = "green glass"
color = [0.1, 0.8, 0.2]
opacity = 0.6
[[materials]]
name = "glow"
color = [0.3, 0.3, 0.1]
shading = "unlit"
blend = "additive"
[[objects]]
mesh = "plane"
material = "floor"
translate = [0, -0.5, 0]
scale = 3
[[objects]]
mesh = "sphere"
material = "red glass"
translate = [-0.3, 0.2, 0]
scale = 0.5
[[objects]]
mesh = "sphere"
material = "green glass"
translate = [0.35, 0.1, 0.6]
scale = 0.4
[[objects]]
mesh = "quad"
material = "glow"
translate = [0.0, 0.3, 1.0]
scale = 0.3
"#;

#[test]
fn translucent_scene_materials_accumulate_as_their_single_samples() {
    let scene = scene_from_str(&GLASS.replace("TRANSPARENCY", "sorted"));
    let a = assets::load(&scene).unwrap();
    check_equals_mean("glass-sorted", &scene, &a, true);
}

#[test]
fn weighted_oit_accumulates_as_its_single_samples() {
    // Weighted OIT composites "alpha" blending only: the glow quad drawn opaque here.
    let glass = GLASS.replace("blend = \"additive\"\n", "");
    let scene = scene_from_str(&glass.replace("TRANSPARENCY", "weighted"));
    let a = assets::load(&scene).unwrap();
    let (_, names) = render_opts(&scene, &a, RenderOptions::default());
    // Each sample composites its own OIT targets over its opaque image.
    for k in 0..16 {
        assert!(names.contains(&format!("oit accumulate {k}")), "{names:?}");
    }
    check_equals_mean("glass-weighted", &scene, &a, true);
}

#[test]
fn flight_helmet_accumulates_with_depth_of_field_under_the_beach_sky() {
    // scenes/helmet.toml (BLEND lenses, normal maps, a mirror ball, the Mondello sky with
    // texels past half-float range) with 16 samples through a lens focused on the helmet.
    if data_dir().is_none() {
        return;
    }
    let sets: Vec<String> = [
        "output.samples=16",
        "output.width=240",
        "output.height=135",
        "camera.aperture=0.03",
        "camera.focus_distance=1.6",
    ]
    .map(String::from)
    .to_vec();
    let scene = specula::scene::load_with_overrides(&manifest().join("scenes/helmet.toml"), &sets)
        .unwrap_or_else(|e| panic!("{e}"));
    let a = assets::load(&scene).unwrap();
    assert!(a
        .gltf
        .iter()
        .any(|g| g.material.alpha_mode == AlphaMode::Blend));
    let (img, names) = render_opts(&scene, &a, RenderOptions::default());
    assert_eq!(
        names
            .iter()
            .filter(|n| n.starts_with("accumulate add"))
            .count(),
        16
    );
    let bad = img
        .pixels
        .iter()
        .filter(|p| p.iter().any(|v| !v.is_finite()))
        .count();
    let dir = out_dir("accum_translucent");
    specula::image_io::save_png_srgb(&dir.join("helmet-16.png"), &img).unwrap();
    assert_eq!(bad, 0, "{bad} non-finite pixels");
    // Something of the helmet is there (not all sky): the centre differs from the corners.
    let at = |x: u32, y: u32| img.pixels[(y * 240 + x) as usize];
    assert_ne!(at(120, 67), at(2, 2));
}
