//! `objects[].subdivide` (issue 16, item 3): bad values are one line and exit 2; the study's
//! error of affine interpolation against perspective-correct falls with the level and does not
//! reach zero (scenes/interpolation.toml at a small size; no timing asserted).

use crate::common;
use common::*;

#[test]
fn affine_error_falls_with_the_level_and_stays_above_zero() {
    let mut scene = specula::scene::load(&manifest().join("scenes/interpolation.toml")).unwrap();
    scene.output.width = 320;
    scene.output.height = 180;
    let gpu = gpu();
    let rows = specula::bench::subdivision::run(&gpu, &scene, 1).unwrap();
    assert_clean(&gpu);
    eprint!("{}", specula::bench::subdivision::table(&rows));
    let levels: Vec<u32> = rows.iter().map(|r| r.level).collect();
    assert_eq!(levels, [1, 2, 4, 8, 16, 32]);
    // Two planes of two triangles each, n^2 times.
    for r in &rows {
        assert_eq!(r.triangles, 4 * (r.level * r.level) as usize);
    }
    for w in rows.windows(2) {
        assert!(
            w[1].stats.rmse < w[0].stats.rmse,
            "RMSE did not fall from level {} ({}) to {} ({})",
            w[0].level,
            w[0].stats.rmse,
            w[1].level,
            w[1].stats.rmse
        );
        assert!(
            w[1].stats.mean_flip < w[0].stats.mean_flip,
            "FLIP did not fall from level {} to {}",
            w[0].level,
            w[1].level
        );
    }
    assert!(rows.last().unwrap().stats.rmse > 0.0, "never exactly zero");
}

#[test]
fn bad_subdivide_values_are_one_line_naming_the_key() {
    let dir = out_dir("subdivision");
    for (value, want) in [
        ("0", "objects[0].subdivide"),
        ("65", "objects[0].subdivide"),
        ("nan", "objects[0].subdivide"),
        ("2.5", "objects[0].subdivide"),
        ("-1", "objects[0].subdivide"),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(
            &path,
            format!("[[objects]]\nmesh = \"cube\"\nsubdivide = {value}\n"),
        )
        .unwrap();
        let out = dir.join("bad.png");
        let _ = std::fs::remove_file(&out);
        let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&out)], &[]);
        assert_eq!(code, 2, "subdivide = {value}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains(want) && err.contains("bad.toml"), "{err}");
        assert!(!out.exists());
    }
    // Within the bound, but too many triangles for one mesh (a sphere has 4096, 2^24 at 64).
    let path = dir.join("big.toml");
    std::fs::write(&path, "[[objects]]\nmesh = \"sphere\"\nsubdivide = 64\n").unwrap();
    let out = dir.join("big.png");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("objects[0].subdivide"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_subdivided_perspective_plane_renders_as_the_plain_one() {
    // Perspective-correct interpolation is exact at any level: subdividing changes (almost)
    // nothing, so the split shares its edges (a crack would show the background).
    let src = std::fs::read_to_string(manifest().join("scenes/interpolation.toml")).unwrap();
    let mut plain = scene_from_str(&src);
    plain.output.width = 320;
    plain.output.height = 180;
    plain.output.color = specula::scene::ColorFormat::Rgba32f;
    for m in &mut plain.materials {
        m.interpolation = specula::scene::Interpolation::Perspective;
    }
    let mut split = plain.clone();
    for o in &mut split.objects {
        o.subdivide = 8;
    }
    let (a, b) = (render(&plain), render(&split));
    let e = specula::metrics::compare(&a, &b).unwrap();
    assert!(e.mean_flip < 0.002, "mean FLIP {}", e.mean_flip);
    let background = plain.output.background;
    let is_bg = |p: &[f32; 4]| (0..3).all(|c| (p[c] - background[c]).abs() < 1e-6);
    let holes = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| !is_bg(p) && is_bg(q))
        .count();
    assert_eq!(
        holes, 0,
        "pixels of the plane that show the background when split"
    );
}

#[test]
fn a_gltf_object_is_split_as_a_built_in_one() {
    // A glTF quad (two triangles), and the built-in quad, each at subdivide = 3: nine times
    // the triangles, and the split glTF primitive covers what the plain one covers.
    let gltf = manifest().join("tests/fuzz/gltf/quad.glb");
    let scene = |n: u32| {
        scene_from_str(&format!(
            "[output]\nwidth = 96\nheight = 64\ncolor = \"rgba32f\"\n\
             [camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n\
             [[objects]]\ngltf = {:?}\nsubdivide = {n}\n\
             [[objects]]\nmesh = \"quad\"\ntranslate = [0.0, 0.0, -4.0]\nsubdivide = {n}\n",
            path_str(&gltf)
        ))
    };
    let (plain, split) = (scene(1), scene(3));
    let a1 = specula::assets::load(&plain).unwrap();
    let a3 = specula::assets::load(&split).unwrap();
    let tris = |m: &specula::assets::MeshData| m.indices.len() / 3;
    assert!(!a1.gltf.is_empty());
    for (g1, g3) in a1.gltf.iter().zip(&a3.gltf) {
        assert_eq!(tris(&g3.mesh), 9 * tris(&g1.mesh));
    }
    assert_eq!(tris(&a3.meshes[1]), 9 * tris(&a1.meshes[1]));
    let (p, s) = (render(&plain), render(&split));
    let lit = p.pixels.iter().filter(|q| q[0] + q[1] + q[2] > 0.0).count();
    assert!(lit > 500, "the quads cover {lit} pixels");
    let e = specula::metrics::compare(&p, &s).unwrap();
    assert!(e.mean_flip < 0.002, "mean FLIP {}", e.mean_flip);
}
