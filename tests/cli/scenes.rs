//! The example scenes in scenes/ (validated, golden images), glTF objects, EXR textures with
//! NaN/Inf (hard case 20), PNG against EXR output, plans without textures, and bad input.

use crate::common;
use common::*;
use specula::image_io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The project's goldens run as a suite (tests/suite.toml) through `specula check`, once per
/// test binary: every case in a child process with the validation layer on. With
/// SPECULA_BLESS=1 the failing or missing goldens are rewritten (`--bless`).
fn suite_report() -> &'static Path {
    static REPORT: OnceLock<PathBuf> = OnceLock::new();
    REPORT.get_or_init(|| {
        let report = out_dir("suite");
        let mut args = vec![
            "check",
            "tests/suite.toml",
            "--report",
            path_str(&report),
            "--jobs",
            "2",
        ];
        if std::env::var("SPECULA_BLESS").is_ok_and(|v| v == "1") {
            args.push("--bless");
        }
        let (code, out, err) = specula(&args, &[]);
        eprintln!("{out}");
        assert_eq!(code, 0, "tests/suite.toml: {out}{err}");
        report
    })
}

/// A case of the suite: it passed (or was skipped, saying so: None); the image it rendered.
fn suite_case(name: &str) -> Option<image_io::Rgba32f> {
    let report = suite_report();
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("results.json")).unwrap())
            .unwrap();
    let case = results["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no case {name} in tests/suite.toml"));
    match case["outcome"].as_str().unwrap() {
        "pass" => {}
        "skip" => {
            eprintln!("{name}: {}", case["message"].as_str().unwrap());
            return None;
        }
        o => panic!("{name}: {o}: {}", case["message"]),
    }
    let actual = report.join("images").join(case["actual"].as_str().unwrap());
    Some(image_io::load_linear(&actual).unwrap())
}

/// A scene file's case in the suite (at the size the suite sets), compared with its golden.
fn golden_scene(name: &str, w: u32, h: u32) -> image_io::Rgba32f {
    let img = suite_case(name).expect("scene-file cases are never skipped");
    assert_eq!((img.width, img.height), (w, h), "{name}: the suite's size");
    img
}

#[test]
fn the_project_suite_passes_on_this_device() {
    let report = suite_report();
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("results.json")).unwrap())
            .unwrap();
    let cases = results["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 16, "every scene-file golden is a case");
    for c in cases {
        let o = c["outcome"].as_str().unwrap();
        assert!(
            o == "pass" || o == "skip",
            "{}: {o}: {}",
            c["name"],
            c["message"]
        );
        if o == "pass" {
            assert!(c["gpu_ms"].as_f64().unwrap() > 0.0, "{c}");
        }
    }
}

#[test]
fn filtering_scene_matches_golden() {
    let img = golden_scene("filtering", 320, 180);
    // Far away the unfiltered strips keep full contrast (aliasing) while the trilinear one
    // has averaged towards grey (where the cells are finer than the pixels, grey is right).
    let row = 100;
    let px = |x: u32| img.pixels[(row * 320 + x) as usize];
    let mut runs: Vec<Vec<f64>> = Vec::new();
    let mut inside = false;
    for x in 0..320 {
        let p = px(x);
        let sky = (p[2] - p[0]) > 0.2; // background [0.3, 0.4, 0.6]; the checker is grey
        if !sky {
            if !inside {
                runs.push(Vec::new());
            }
            runs.last_mut().unwrap().push(p[1] as f64);
        }
        inside = !sky;
    }
    assert_eq!(runs.len(), 5, "five strips on row {row}");
    let sd: Vec<f64> = runs
        .iter()
        .map(|r| {
            let m = r.iter().sum::<f64>() / r.len() as f64;
            (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / r.len() as f64).sqrt()
        })
        .collect();
    eprintln!("contrast per strip (nearest, linear, nmn, trilinear, aniso): {sd:?}");
    assert!(
        sd[0] > 1.5 * sd[3],
        "nearest aliases, trilinear does not: {sd:?}"
    );
}

#[test]
fn mappings_scene_matches_golden() {
    golden_scene("mappings", 320, 180);
}

#[test]
fn interpolation_scene_matches_golden() {
    golden_scene("interpolation", 320, 180);
}

#[test]
fn fog_scenes_match_goldens() {
    for m in ["linear", "exp", "exp2"] {
        golden_scene(&format!("fog-{m}"), 240, 135);
    }
}

#[test]
fn every_scene_renders_with_validate_and_no_message() {
    for entry in std::fs::read_dir(manifest().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let out = out_dir("scenes").join(format!(
            "{}.png",
            path.file_stem().unwrap().to_str().unwrap()
        ));
        let _ = std::fs::remove_file(&out);
        let (code, _, err) = specula(
            &[
                "render",
                path_str(&path),
                "--validate",
                "--quiet",
                "--width",
                "96",
                "--height",
                "54",
                "-o",
                path_str(&out),
            ],
            &[],
        );
        assert_eq!(code, 0, "{}: {err}", path.display());
        assert!(err.trim().is_empty(), "{}: {err}", path.display());
        assert!(out.exists());
    }
}

fn pass_kinds(scene: &specula::scene::Scene) -> Vec<String> {
    let assets = specula::assets::load(scene).unwrap();
    let layout = specula::frame::describe(scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    plan.order
        .iter()
        .map(|p| layout.desc.pass(*p).kind.as_str().to_string())
        .collect()
}

#[test]
fn a_scene_without_textures_has_no_mip_pass() {
    let scene = scene_from_str(
        r#"
[[materials]]
name = "red"
color = [1.0, 0.0, 0.0]
[[objects]]
mesh = "sphere"
material = "red"
"#,
    );
    let kinds = pass_kinds(&scene);
    assert_eq!(kinds, ["upload", "shade", "output"], "{kinds:?}");
    // And a textured one without mipmapping gets no mip pass either.
    let scene = scene_from_str(
        r#"
[[textures]]
name = "c"
procedural = { kind = "checker" }
[[materials]]
name = "m"
texture = "c"
filter = { mip = "none" }
[[objects]]
mesh = "plane"
material = "m"
"#,
    );
    assert!(!pass_kinds(&scene).iter().any(|k| k == "mipgen"));
}

fn gltf_box() -> Option<std::path::PathBuf> {
    let p = data_dir()?.join("gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

fn gltf_scene(path: &std::path::Path, material: &str) -> specula::scene::Scene {
    let object_material = if material.is_empty() {
        ""
    } else {
        "material = \"white\""
    };
    scene_from_str(&format!(
        r#"
[output]
width = 160
height = 120
color = "rgba16f"
background = [0.0, 0.0, 0.0]
[camera]
position = [1.6, 1.2, 2.2]
look_at = [0.0, 0.0, 0.0]
fov_y = 45.0
[ambient]
color = [1.0, 1.0, 1.0]
{material}
[[objects]]
gltf = {:?}
rotate = [0.0, 20.0, 0.0]
{object_material}
"#,
        path.to_str().unwrap()
    ))
}

#[test]
fn gltf_box_textured_draws_with_its_texture() {
    let Some(path) = gltf_box() else { return };
    let scene = gltf_scene(&path, "");
    let kinds = pass_kinds(&scene);
    assert!(
        kinds.iter().any(|k| k == "mipgen"),
        "the glb's texture is mipmapped: {kinds:?}"
    );
    // The suite's case renders tests/suite-scenes/gltf-box.toml, this same scene: the
    // suite's override points it at the file.
    let suite = specula::check::suite::load(&manifest().join("tests/suite.toml")).unwrap();
    let case = suite
        .cases
        .iter()
        .find(|c| c.name == "gltf-box-textured")
        .unwrap();
    let from_suite = specula::check::case_scene(&suite, case).unwrap();
    assert_eq!(pass_kinds(&from_suite), kinds);
    assert_eq!(from_suite.output.width, scene.output.width);
    let Some(img) = suite_case("gltf-box-textured") else {
        return;
    };
    assert_eq!((img.width, img.height), (160, 120));
    // Sanity: the box covers the centre, and its texture (not flat colour) shows: the
    // covered pixels vary a lot, and differ from the same box drawn with a plain material.
    let covered: Vec<[f32; 4]> = img
        .pixels
        .iter()
        .copied()
        .filter(|p| p[0] + p[1] + p[2] > 0.01)
        .collect();
    assert!(
        covered.len() > 160 * 120 / 8,
        "box covers {} pixels",
        covered.len()
    );
    let mean = covered.iter().map(|p| p[1] as f64).sum::<f64>() / covered.len() as f64;
    let var = covered
        .iter()
        .map(|p| (p[1] as f64 - mean).powi(2))
        .sum::<f64>()
        / covered.len() as f64;
    assert!(var.sqrt() > 0.05, "texture contrast {}", var.sqrt());
    let plain = render(&gltf_scene(
        &path,
        "[[materials]]\nname = \"white\"\nshading = \"unlit\"\n",
    ));
    let plain_covered = plain
        .pixels
        .iter()
        .filter(|p| p[0] > 0.99 && p[1] > 0.99)
        .count();
    assert!(
        plain_covered > 160 * 120 / 8,
        "an object's material overrides the file's"
    );
    assert!(
        !pass_kinds(&gltf_scene(&path, "[[materials]]\nname = \"white\"\n"))
            .iter()
            .any(|k| k == "mipgen")
    );
}

#[test]
fn hard_case_20_nan_inf_exr_texture_gives_no_nan() {
    let Some(dir) = data_dir() else { return };
    let p = dir.join("openexr-images/TestImages/BrightRingsNanInf.exr");
    if !p.exists() {
        eprintln!("skipped: {} not found", p.display());
        return;
    }
    let scene = scene_from_str(&format!(
        r#"
[output]
width = 96
height = 96
color = "rgba32f"
[camera]
position = [0.0, 0.0, 2.4]
look_at = [0.0, 0.0, 0.0]
[[textures]]
name = "rings"
path = {:?}
color_space = "linear"
[[materials]]
name = "m"
shading = "unlit"
texture = "rings"
[[objects]]
mesh = "quad"
material = "m"
"#,
        p.to_str().unwrap()
    ));
    let assets = specula::assets::load(&scene).unwrap();
    assert!(
        assets.textures[0].sanitized > 0,
        "the file has NaN/Inf texels"
    );
    let img = render(&scene);
    assert!(
        img.pixels.iter().flatten().all(|v| v.is_finite()),
        "NaN or Inf reached the output"
    );
    let lit = img.pixels.iter().filter(|p| p[0] > 0.05).count();
    assert!(lit > 100, "the rings show ({lit} bright pixels)");
}

#[test]
fn png_and_exr_outputs_agree() {
    let dir = out_dir("png-exr");
    let scene = manifest().join("scenes/mappings.toml");
    let (png, exr) = (dir.join("m.png"), dir.join("m.exr"));
    for out in [&png, &exr] {
        let (code, _, err) = specula(
            &[
                "render",
                path_str(&scene),
                "--width",
                "96",
                "--height",
                "54",
                "-o",
                path_str(out),
            ],
            &[],
        );
        assert_eq!(code, 0, "{err}");
    }
    let a = image_io::load_linear(&png).unwrap();
    let b = image_io::load_linear(&exr).unwrap();
    assert_eq!((a.width, a.height), (b.width, b.height));
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            // The PNG holds the EXR's linear value to within half an sRGB 8-bit step.
            let s = image_io::linear_to_srgb8(q[c]);
            let lo = image_io::srgb8_to_linear(s.saturating_sub(1));
            let hi = image_io::srgb8_to_linear(s.saturating_add(1));
            assert!(p[c] >= lo && p[c] <= hi, "png {} exr {}", p[c], q[c]);
        }
    }
}

/// A bad scene through the binary: exit 2, one line naming the file and `key`, no output.
fn bad(name: &str, toml: &str, key: &str) {
    let dir = out_dir("bad");
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, toml).unwrap();
    let out = dir.join(format!("{name}.png"));
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(&["render", path_str(&scene), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{name}: {err}");
    assert_eq!(
        err.trim().lines().count(),
        1,
        "{name}: one line, got {err:?}"
    );
    assert!(
        err.contains(&format!("{name}.toml")),
        "{name}: names the file: {err}"
    );
    assert!(err.contains(key), "{name}: names {key}: {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
    assert!(!out.exists(), "{name}: wrote an output");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    // No key to name in broken syntax: the position (line 1, column 8) instead.
    bad("malformed", "[output\nwidth = 3\n", "malformed.toml:1:8");
    bad("unknown-key", "[output]\nwidht = 64\n", "widht");
    bad("missing-file", "[[textures]]\nname = \"t\"\npath = \"nope.png\"\n[[materials]]\nname = \"m\"\ntexture = \"t\"\n", "textures[0].path");
    bad(
        "missing-gltf",
        "[[objects]]\ngltf = \"nope.glb\"\n",
        "objects[0].gltf",
    );
    bad(
        "too-wide",
        "[output]\nwidth = 100000\nheight = 64\n",
        "output.width",
    );
    bad("nan", "[camera]\nfov_y = nan\n", "camera.fov_y");
    bad("zero-samples", "[output]\nsamples = 0\n", "output.samples");
    bad(
        "footprint-over",
        "[[materials]]\nname = \"a\"\nfilter = { footprint = 99 }\n",
        "materials[0].filter.footprint",
    );
    bad(
        "footprint-nearest",
        "[[materials]]\nname = \"a\"\nfilter = { min = \"nearest\", footprint = 4 }\n",
        "materials[0].filter.footprint",
    );
    bad(
        "zero-size-texture",
        "[[textures]]\nname = \"t\"\nprocedural = { kind = \"checker\", size = 0 }\n",
        "size",
    );
}

#[test]
fn bench_filters_prints_the_table() {
    // Not a timing test: checks the command runs and the errors are ordered sensibly.
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/filtering.toml",
            "--filters",
            "--frames",
            "2",
            "--width",
            "96",
            "--height",
            "54",
        ],
        &[("SPECULA_REFERENCE_FACTOR", "4")],
    );
    assert_eq!(code, 0, "{err}");
    let psnr = |mode: &str| -> f64 {
        let line = out
            .lines()
            .find(|l| l.split_whitespace().next() == Some(mode))
            .unwrap_or_else(|| panic!("{mode} missing: {out}"));
        line.split_whitespace().nth(4).unwrap().parse().unwrap()
    };
    assert!(psnr("trilinear") > psnr("nearest") + 3.0, "{out}");
    assert!(psnr("trilinear") > psnr("linear") + 3.0, "{out}");
    // The shader's footprint filter is nearer the reference than trilinear (and than the
    // sampler's anisotropy, which on lavapipe is further from it than trilinear).
    assert!(psnr("footprint16") > psnr("trilinear") + 1.0, "{out}");
    assert!(
        out.lines().any(|l| l.starts_with("trilinear+aniso16")),
        "{out}"
    );
}
