//! Output alpha is coverage (issue 27, item 2): "alpha" blending composites alpha with "over"
//! (ONE, ONE_MINUS_SRC_ALPHA), "additive" and "multiply" keep the stored alpha, so wherever
//! something opaque (here the opaque background) lies behind, the output's alpha is 1: in the
//! image read back, the PNG and the EXR, sorted and weighted, with and without accumulation.

use crate::common;
use common::*;
use specula::image_io::{self, Rgba32f};

/// The scene file `name` with `sets` applied.
fn scene(name: &str, sets: &[&str]) -> specula::scene::Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    specula::scene::load_with_overrides(&manifest().join("scenes").join(name), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// How many pixels have alpha other than 1, and the smallest alpha.
fn holes(img: &Rgba32f) -> (usize, f32) {
    let n = img.pixels.iter().filter(|p| p[3] != 1.0).count();
    let min = img
        .pixels
        .iter()
        .map(|p| p[3])
        .fold(f32::INFINITY, f32::min);
    (n, min)
}

fn assert_opaque(what: &str, img: &Rgba32f) {
    let (n, min) = holes(img);
    assert_eq!(
        n,
        0,
        "{what}: {n} of {} pixels have alpha < 1 (min {min}) over an opaque background",
        img.pixels.len()
    );
}

/// Rendered on a validated device: the image as read back.
fn check_rendered(what: &str, s: &specula::scene::Scene) {
    assert_opaque(what, &render(s));
}

const SMALL: [&str; 2] = ["output.width=160", "output.height=90"];

#[test]
fn alpha_layers_sorted_and_weighted_keep_alpha_one() {
    // Two "alpha" layers, an "additive" and a "multiply" one over the opaque background.
    for (blend, weighted) in [
        ("alpha", false),
        ("alpha", true),
        ("additive", false),
        ("multiply", false),
    ] {
        let toml = format!(
            r#"
[output]
width = 32
height = 32
color = "rgba32f"
depth = "d32f"
background = [0.2, 0.6, 0.3]
transparency = "{}"
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 30.0
[[materials]]
name = "a"
shading = "unlit"
color = [1.0, 0.0, 0.0]
opacity = 0.45
blend = "{blend}"
[[materials]]
name = "b"
shading = "unlit"
color = [0.0, 0.0, 1.0]
opacity = 0.25
blend = "{blend}"
[[objects]]
mesh = "quad"
material = "a"
translate = [0.0, 0.0, 0.5]
[[objects]]
mesh = "quad"
material = "b"
"#,
            if weighted { "weighted" } else { "sorted" }
        );
        let img = render(&scene_from_str(&toml));
        assert_opaque(&format!("{blend} weighted={weighted}"), &img);
        // The old blend (colour factors on alpha) left 0.45^2 + 0.55 = 0.7525 (and less where
        // both layers lie) at the centre for "alpha": check the centre was drawn at all.
        let c = img.pixels[(16 * 32 + 16) as usize];
        assert!(
            c[0] != 0.2 || c[2] != 0.3,
            "{blend}: nothing drawn at the centre: {c:?}"
        );
    }
}

#[test]
fn transparency_scene_alpha_is_coverage_sorted_weighted_accumulated() {
    for sets in [
        &["output.transparency=\"sorted\""][..],
        &["output.transparency=\"weighted\""],
        &[
            "output.transparency=\"sorted\"",
            "output.samples=4",
            "output.antialias=true",
        ],
        &[
            "output.transparency=\"weighted\"",
            "output.samples=4",
            "output.antialias=true",
        ],
    ] {
        let mut all: Vec<&str> = SMALL.to_vec();
        all.extend_from_slice(sets);
        check_rendered(
            &format!("transparency.toml {sets:?}"),
            &scene("transparency.toml", &all),
        );
    }
}

#[test]
fn showcase_alpha_is_coverage_with_and_without_accumulation() {
    for samples in ["output.samples=1", "output.samples=4"] {
        let mut all: Vec<&str> = SMALL.to_vec();
        all.push(samples);
        check_rendered(
            &format!("showcase.toml {samples}"),
            &scene("showcase.toml", &all),
        );
    }
}

#[test]
fn helmet_lenses_alpha_is_coverage() {
    if data_dir().is_none() {
        return;
    }
    for sets in [
        &["output.transparency=\"sorted\""][..],
        &["output.transparency=\"weighted\""],
        &["output.samples=4", "output.antialias=true"],
    ] {
        let mut all: Vec<&str> = SMALL.to_vec();
        all.extend_from_slice(sets);
        check_rendered(
            &format!("helmet.toml {sets:?}"),
            &scene("helmet.toml", &all),
        );
    }
}

/// The PNG's and the EXR's A channel as written by `specula render`.
#[test]
fn png_and_exr_alpha_are_coverage() {
    let dir = out_dir("alpha_coverage");
    let mut cases = vec![
        ("transparency.toml", "sorted"),
        ("transparency.toml", "weighted"),
        ("showcase.toml", "sorted"),
    ];
    if data_dir().is_some() {
        cases.push(("helmet.toml", "sorted"));
    }
    for (name, mode) in cases {
        for ext in ["png", "exr"] {
            let out = dir.join(format!("{name}-{mode}.{ext}"));
            let scene = format!("scenes/{name}");
            let set = format!("output.transparency=\"{mode}\"");
            let (code, out_text, err) = specula(
                &[
                    "render",
                    &scene,
                    "--width",
                    "160",
                    "--height",
                    "90",
                    "--set",
                    &set,
                    "-o",
                    path_str(&out),
                    "--quiet",
                ],
                &[],
            );
            assert_eq!(code, 0, "{name} {mode} {ext}: {out_text}{err}");
            let img = image_io::load_linear(&out).unwrap();
            assert_opaque(&format!("{name} {mode} .{ext}"), &img);
        }
    }
}

/// The goldens and gallery pictures re-blessed for this (their RGB kept bit for bit, the alpha
/// of the new renders): opaque everywhere, as each scene has an opaque background.
#[test]
fn reblessed_translucent_pictures_are_opaque() {
    for path in [
        "tests/golden/showcase.png",
        "tests/golden/transparency.png",
        "docs/gallery/helmet.png",
        "docs/gallery/showcase.png",
        "docs/gallery/transparency.png",
        "docs/gallery/transparency-stack.png",
        "docs/gallery/ktx-textures.png",
    ] {
        let img = image_io::load_linear(&manifest().join(path)).unwrap();
        assert_opaque(path, &img);
    }
}

/// An opaque material covers its pixel whatever its texture's alpha: the KTX crate's texture
/// keeps a height map in alpha (down to 101/255 where it was written as the output's alpha).
#[test]
fn an_opaque_material_with_texture_alpha_is_coverage() {
    let Some(_) = data_dir() else { return };
    check_rendered("ktx-textures", &scene("ktx-textures.toml", &SMALL));
}
