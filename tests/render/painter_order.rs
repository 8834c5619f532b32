//! Accumulation samples without a depth pre-pass (src/visibility.rs): where a painter's order
//! of the opaque objects is proved, the samples draw in it with the depth test on and no
//! pre-pass, and N samples must still equal the mean of the N single-sample frames (each a
//! plain depth-tested render of that sample's camera, `RenderOptions::only_sample`). Where
//! no order is proved the pre-pass stays.

use crate::common;
use common::*;
use specula::assets;
use specula::features::RenderOptions;
use specula::scene::Scene;

fn depth_passes(names: &[String]) -> usize {
    names.iter().filter(|n| n.starts_with("depth ")).count()
}

/// A checkered floor, a ball resting on it and a cube beside it, antialiased through a lens,
/// in RGBA32F (so the single-sample frames keep the whole range). The floor is pushed towards
/// the camera so that its centre is nearer the eye than the ball's: drawn nearest-centre
/// first, the floor would add fragments that the ball then covers and adds again.
fn floor_scene(extra: &str) -> Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 160
height = 90
color = "rgba32f"
depth = "d32f"
background = [0.2, 0.3, 0.8]
samples = 8
antialias = true
pattern = "halton"
[camera]
position = [0.0, 2.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 45.0
aperture = 0.05
focus_distance = 6.0
[[lights]]
kind = "directional"
direction = [-0.4, -1.0, -0.3]
[[textures]]
name = "checker"
procedural = {{ kind = "checker", size = 64, cells = 8 }}
[[materials]]
name = "floor"
texture = "checker"
[[materials]]
name = "red"
color = [0.8, 0.1, 0.1]
[[objects]]
mesh = "plane"
material = "floor"
translate = [0.0, -1.0, 3.0]
scale = 5.0
[[objects]]
mesh = "sphere"
material = "red"
[[objects]]
mesh = "cube"
material = "floor"
translate = [2.2, -0.5, 0.5]
scale = 0.5
{extra}
"#
    ))
}

#[test]
fn a_proved_order_drops_the_pre_pass_and_keeps_the_image() {
    let scene = floor_scene("");
    let a = assets::load(&scene).unwrap();
    let (painter, names) = render_opts(&scene, &a, RenderOptions::default());
    assert_eq!(depth_passes(&names), 0, "{names:?}");
    let mean = mean_of_single_samples(&scene, &a);
    let diff = max_difference(&painter, &mean);
    let (pre_pass, pre_names) = render_opts(
        &scene,
        &a,
        RenderOptions {
            force_depth_pre_pass: true,
            ..Default::default()
        },
    );
    assert_eq!(depth_passes(&pre_names), 8, "{pre_names:?}");
    let pre_diff = max_difference(&pre_pass, &mean);
    eprintln!("max |accumulated - mean|: painter's order {diff:.2e}, pre-pass {pre_diff:.2e}");
    let dir = out_dir("painter_order");
    specula::image_io::save_png_srgb(&dir.join("floor.png"), &painter).unwrap();
    assert!(
        diff < 2e-6,
        "the painter's order differs from the mean of its samples by {diff}"
    );
}

#[test]
fn without_a_proof_the_pre_pass_stays() {
    let a_ball_inside_the_cube = floor_scene(
        r#"
[[objects]]
mesh = "sphere"
material = "red"
translate = [2.2, -0.2, 0.5]
scale = 0.4
"#,
    );
    let a_torus = floor_scene(
        r#"
[[objects]]
mesh = "torus"
material = "red"
translate = [-2.0, 0.0, 0.0]
scale = 0.5
"#,
    );
    for (what, scene) in [
        ("interpenetrating", a_ball_inside_the_cube),
        ("torus", a_torus),
    ] {
        let a = assets::load(&scene).unwrap();
        let (_, names) = render_opts(&scene, &a, RenderOptions::default());
        assert_eq!(depth_passes(&names), 8, "{what}: {names:?}");
    }
}

/// Motion blur: the ball rolls towards the cube over the shutter; each sample's objects are
/// where that sample's time puts them, and the order must hold at every time. Its
/// reference is the same frame with the pre-pass (the single-sample frames do not move).
#[test]
fn moving_objects_keep_their_order_at_every_sample_time() {
    let mut scene = floor_scene("");
    scene.camera.shutter = [0.0, 1.0];
    scene.objects[1].motion = Some(specula::scene::Motion {
        translate: [0.4, 0.0, 0.0],
        rotate: [0.0; 3],
    });
    let a = assets::load(&scene).unwrap();
    let (painter, names) = render_opts(&scene, &a, RenderOptions::default());
    assert_eq!(depth_passes(&names), 0, "{names:?}");
    let (pre_pass, _) = render_opts(
        &scene,
        &a,
        RenderOptions {
            force_depth_pre_pass: true,
            ..Default::default()
        },
    );
    let mean: Vec<[f64; 4]> = pre_pass
        .pixels
        .iter()
        .map(|p| p.map(|v| v as f64))
        .collect();
    let diff = max_difference(&painter, &mean);
    eprintln!("motion: max |painter's order - pre-pass| {diff:.2e}");
    assert!(diff < 2e-6, "motion: the two paths differ by {diff}");
}
