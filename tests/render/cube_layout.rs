//! `environment.cube_layout` (issue 27, item 4): a single-file cube says how it is laid out.
//! The shared data's Ryfjallet_cubemap.png (a 1:6 strip, OpenEXR's face order, each face in
//! OpenGL's orientation) renders, as `"opengl"`, the same picture as its own faces cut into six
//! files by this test, and so do the 6:1 strip and the two crosses made from those faces; read
//! in OpenEXR's orientation it has seams. A PNG cube without the key is refused in one line.

use crate::common;
use common::*;
use specula::image_io::{self, Rgba32f};
use std::path::{Path, PathBuf};

fn out(name: &str) -> PathBuf {
    out_dir("cube_layout").join(name)
}

fn p(path: &Path) -> String {
    path.to_str().unwrap().replace('\\', "/")
}

/// A mirror ball (every direction but those behind it) in front of the environment, 128x128.
fn scene(env: &str) -> String {
    format!(
        r#"
[output]
width = 128
height = 128
[camera]
position = [0.0, 0.0, 2.6]
look_at = [0.0, 0.0, 0.0]
fov_y = 60.0
[environment]
{env}
[[materials]]
name = "mirror"
shading = "unlit"
color = [0.0, 0.0, 0.0]
reflect = "environment"
reflectivity = 1.0
[[objects]]
mesh = "sphere"
material = "mirror"
"#
    )
}

fn ryfjallet() -> Option<PathBuf> {
    let path = data_dir()?.join("bevy-assets/Ryfjallet_cubemap.png");
    if path.exists() {
        Some(path)
    } else {
        eprintln!("skipped: {} not found", path.display());
        None
    }
}

/// Face k (n x n) of a 1:6 strip.
fn face(strip: &Rgba32f, k: u32) -> Rgba32f {
    let n = strip.width;
    let start = (k * n * n) as usize;
    Rgba32f {
        width: n,
        height: n,
        pixels: strip.pixels[start..start + (n * n) as usize].to_vec(),
    }
}

/// `faces` placed at (column, row) in face units of a `cols` x `rows` canvas; face 5 turned
/// 180 degrees where `turn_last`.
fn assemble(
    faces: &[Rgba32f],
    at: &[(u32, u32)],
    cols: u32,
    rows: u32,
    turn_last: bool,
) -> Rgba32f {
    let n = faces[0].width;
    let (w, h) = (cols * n, rows * n);
    let mut img = Rgba32f {
        width: w,
        height: h,
        pixels: vec![[0.0, 0.0, 0.0, 1.0]; (w * h) as usize],
    };
    for (k, (f, &(cx, cy))) in faces.iter().zip(at).enumerate() {
        for y in 0..n {
            for x in 0..n {
                let (sx, sy) = if turn_last && k == 5 {
                    (n - 1 - x, n - 1 - y)
                } else {
                    (x, y)
                };
                img.pixels[((cy * n + y) * w + cx * n + x) as usize] =
                    f.pixels[(sy * n + sx) as usize];
            }
        }
    }
    img
}

fn flip(a: &Rgba32f, b: &Rgba32f) -> f64 {
    specula::metrics::compare(a, b).unwrap().mean_flip
}

#[test]
fn ryfjallet_strip_and_crosses_render_as_its_six_faces() {
    let Some(strip_path) = ryfjallet() else {
        return;
    };
    let strip = image_io::load_linear(&strip_path).unwrap();
    assert_eq!(strip.height, 6 * strip.width, "a 1:6 strip");
    let faces: Vec<Rgba32f> = (0..6).map(|k| face(&strip, k)).collect();
    let mut files = Vec::new();
    for (k, f) in faces.iter().enumerate() {
        let path = out(&format!("face{k}.png"));
        image_io::save(&path, f).unwrap();
        files.push(format!("\"{}\"", p(&path)));
    }
    let six = render(&scene_from_str(&scene(&format!(
        "cube = [{}]",
        files.join(", ")
    ))));
    let layouts = [
        (
            "strip 6:1",
            assemble(
                &faces,
                &(0..6).map(|k| (k, 0)).collect::<Vec<_>>(),
                6,
                1,
                false,
            ),
        ),
        (
            "cross 4:3",
            assemble(
                &faces,
                &[(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)],
                4,
                3,
                false,
            ),
        ),
        (
            "cross 3:4",
            assemble(
                &faces,
                &[(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (1, 3)],
                3,
                4,
                true,
            ),
        ),
    ];
    let mut sources = vec![("strip 1:6 (the file)".to_string(), strip_path.clone())];
    for (name, img) in &layouts {
        let path = out(&format!("{}.png", name.replace([' ', ':'], "-")));
        image_io::save(&path, img).unwrap();
        sources.push((name.to_string(), path));
    }
    for (name, path) in &sources {
        let env = format!("cube = \"{}\"\ncube_layout = \"opengl\"", p(path));
        let img = render(&scene_from_str(&scene(&env)));
        let f = flip(&six, &img);
        eprintln!("{name}, opengl: mean FLIP {f:.5} against the six files");
        assert!(f <= 0.02, "{name}: mean FLIP {f} against the six faces");
    }
    // The same strip in OpenEXR's orientation has seams through every face: the comparison
    // tells the layouts apart.
    let env = format!("cube = \"{}\"\ncube_layout = \"openexr\"", p(&strip_path));
    let seams = flip(&six, &render(&scene_from_str(&scene(&env))));
    eprintln!("strip 1:6, openexr: mean FLIP {seams:.5}");
    assert!(
        seams > 0.05,
        "OpenEXR's orientation should not match: {seams}"
    );
}

#[test]
fn cube_faces_cut_each_layout_exactly() {
    // Faces of distinct constant colours: each layout gives them back in Vulkan's order.
    let n = 4;
    let faces: Vec<Rgba32f> = (0..6)
        .map(|k| Rgba32f {
            width: n,
            height: n,
            pixels: (0..n * n)
                .map(|i| {
                    [
                        k as f32 / 8.0,
                        (i % n) as f32 / 8.0,
                        (i / n) as f32 / 8.0,
                        1.0,
                    ]
                })
                .collect(),
        })
        .collect();
    let strip16 = assemble(
        &faces,
        &(0..6).map(|k| (0, k)).collect::<Vec<_>>(),
        1,
        6,
        false,
    );
    let strip61 = assemble(
        &faces,
        &(0..6).map(|k| (k, 0)).collect::<Vec<_>>(),
        6,
        1,
        false,
    );
    let hcross = assemble(
        &faces,
        &[(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)],
        4,
        3,
        false,
    );
    let vcross = assemble(
        &faces,
        &[(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (1, 3)],
        3,
        4,
        true,
    );
    for (name, img) in [
        ("1:6", strip16),
        ("6:1", strip61),
        ("4:3", hcross),
        ("3:4", vcross),
    ] {
        let got = specula::envmap::cube_faces(&img, specula::scene::CubeLayout::OpenGl).unwrap();
        assert_eq!(got, faces, "{name}");
    }
    let bad = Rgba32f {
        width: 5,
        height: 4,
        pixels: vec![[0.0; 4]; 20],
    };
    let e = specula::envmap::cube_faces(&bad, specula::scene::CubeLayout::OpenGl).unwrap_err();
    assert!(e.contains("5x4"), "{e}");
}

#[test]
fn png_cube_without_a_layout_is_one_line_naming_the_key() {
    let strip = out("plain-strip.png");
    let img = Rgba32f {
        width: 4,
        height: 24,
        pixels: vec![[0.5, 0.5, 0.5, 1.0]; 96],
    };
    image_io::save(&strip, &img).unwrap();
    let dir = out_dir("cube_layout");
    for (env, want) in [
        (
            format!("cube = \"{}\"", p(&strip)),
            "environment.cube_layout",
        ),
        (
            format!("cube = \"{}\"\ncube_layout = \"gl\"", p(&strip)),
            "environment.cube_layout",
        ),
        (
            "color = [1.0, 1.0, 1.0]\ncube_layout = \"opengl\"".to_string(),
            "environment.cube_layout",
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, scene(&env)).unwrap();
        let o = dir.join("never.png");
        let _ = std::fs::remove_file(&o);
        let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&o)], &[]);
        assert_eq!(code, 2, "{env}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains(want), "{env}: {err}");
        assert!(!o.exists());
    }
    // The envmap command has no key to say it with: refused too, in one line.
    let o = dir.join("never.exr");
    let (code, _, err) = specula(
        &["envmap", path_str(&strip), path_str(&o), "--to", "latlong"],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("plain-strip.png") && err.contains("cube_layout"),
        "{err}"
    );
    assert!(!o.exists());
}
