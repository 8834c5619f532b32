//! The command-line conventions: `--set` everywhere, `bench --sweep`, `devices`,
//! several scenes per `render`, `--json`/`--quiet`/`--seed`, and the provenance PNG and EXR
//! files carry (read back here by readers of the test's own, not the writers' crates).

use crate::common;
use common::*;
use std::collections::BTreeMap;
use std::path::Path;

const FOG: &str = "scenes/fog-linear.toml";

fn fresh(dir: &str) -> std::path::PathBuf {
    let d = out_dir("cli-conventions").join(dir);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The attributes of an OpenEXR file's first header: name -> (type, raw bytes). The format:
/// magic, version, then `name\0type\0size(i32 LE)value` until an empty name.
fn exr_attributes(path: &Path) -> BTreeMap<String, (String, Vec<u8>)> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..4], &[0x76, 0x2f, 0x31, 0x01], "EXR magic");
    let mut at = 8;
    let cstr = |at: &mut usize| {
        let end = *at + b[*at..].iter().position(|&c| c == 0).unwrap();
        let s = String::from_utf8(b[*at..end].to_vec()).unwrap();
        *at = end + 1;
        s
    };
    let mut m = BTreeMap::new();
    loop {
        let name = cstr(&mut at);
        if name.is_empty() {
            return m;
        }
        let ty = cstr(&mut at);
        let size = i32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        at += 4;
        m.insert(name, (ty, b[at..at + size].to_vec()));
        at += size;
    }
}

fn m44f(v: &(String, Vec<u8>)) -> Vec<f64> {
    assert_eq!(v.0, "m44f");
    v.1.chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
        .collect()
}

fn text(v: &(String, Vec<u8>)) -> String {
    assert_eq!(v.0, "string");
    String::from_utf8(v.1.clone()).unwrap()
}

/// A PNG's tEXt and (uncompressed) iTXt chunks, keyword -> text, walked chunk by chunk.
fn png_text(path: &Path) -> BTreeMap<String, String> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    let (mut at, mut m) = (8, BTreeMap::new());
    while at + 8 <= b.len() {
        let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        let ty = &b[at + 4..at + 8];
        let data = &b[at + 8..at + 8 + len];
        let split = |d: &[u8]| {
            let z = d.iter().position(|&c| c == 0).unwrap();
            (
                String::from_utf8(d[..z].to_vec()).unwrap(),
                d[z + 1..].to_vec(),
            )
        };
        if ty == b"tEXt" {
            let (k, v) = split(data);
            // Latin-1: each byte is its code point.
            m.insert(k, v.iter().map(|&c| c as char).collect());
        } else if ty == b"iTXt" {
            let (k, rest) = split(data);
            assert_eq!(rest[0], 0, "uncompressed iTXt");
            let (_lang, rest) = split(&rest[2..]);
            let (_translated, text) = split(&rest);
            m.insert(k, String::from_utf8(text).unwrap());
        }
        at += 12 + len;
    }
    m
}

/// FNV-1a 64 of a file, as the scene hash is defined.
fn fnv1a(path: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in std::fs::read(manifest().join(path)).unwrap() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// fog-linear's camera (position, look_at, up Y) as Imath's row-vector world-to-camera
/// matrix, row-major: rows s, u, -f by column, then the translation (right-handed, -Z ahead).
fn fog_world_to_camera() -> Vec<f64> {
    let eye = [0.0, 1.5, 4.0];
    let at = [0.0, 0.5, -6.0];
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let norm = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let f = norm(sub(at, eye));
    let s = norm(cross(f, [0.0, 1.0, 0.0]));
    let u = cross(s, f);
    vec![
        s[0],
        u[0],
        -f[0],
        0.0, //
        s[1],
        u[1],
        -f[1],
        0.0, //
        s[2],
        u[2],
        -f[2],
        0.0, //
        -dot(s, eye),
        -dot(u, eye),
        dot(f, eye),
        1.0,
    ]
}

/// Row vector `p` (w = 1) times row-major 4x4 `m`.
fn times(p: [f64; 3], m: &[f64]) -> [f64; 4] {
    let v = [p[0], p[1], p[2], 1.0];
    std::array::from_fn(|j| (0..4).map(|i| v[i] * m[i * 4 + j]).sum())
}

fn device_name() -> String {
    let (code, out, err) = specula(&["devices", "--json"], &[]);
    assert_eq!(code, 0, "{err}");
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    first["name"].as_str().unwrap().to_string()
}

#[test]
fn devices_lists_the_driver_and_its_version() {
    let (code, out, err) = specula(&["devices"], &[]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("llvmpipe") && out.contains("Mesa") && out.contains("driverVersion"),
        "{out}"
    );
    let (code, json, _) = specula(&["devices", "--json"], &[]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(json.lines().next().unwrap()).unwrap();
    assert!(v["driver"].as_str().unwrap().contains("Mesa"), "{v}");
    assert!(v["api_version"].as_str().unwrap().starts_with("1."), "{v}");
}

#[test]
fn exr_carries_standard_attributes_and_provenance() {
    let dir = fresh("exr");
    let out = dir.join("fog.exr");
    let args = [
        "render",
        FOG,
        "-o",
        path_str(&out),
        "--width",
        "64",
        "--height",
        "36",
        "--seed",
        "9",
        "--samples",
        "2",
        "--validate",
    ];
    let (code, _, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    let a = exr_attributes(&out);
    let w2c = m44f(&a["worldToCamera"]);
    for (got, want) in w2c.iter().zip(fog_world_to_camera()) {
        assert!((got - want).abs() < 1e-5, "{w2c:?}");
    }
    // The look-at point is straight ahead (-Z) at its distance, and at the NDC's centre.
    let c = times([0.0, 0.5, -6.0], &w2c);
    let dist = (1.0f64 + 100.0).sqrt();
    assert!(
        c[0].abs() < 1e-5 && c[1].abs() < 1e-5 && (c[2] + dist).abs() < 1e-4,
        "{c:?}"
    );
    let ndc = times([0.0, 0.5, -6.0], &m44f(&a["worldToNDC"]));
    assert!(
        (ndc[0] / ndc[3]).abs() < 1e-5 && (ndc[1] / ndc[3]).abs() < 1e-5,
        "{ndc:?}"
    );
    assert!((ndc[3] - dist).abs() < 1e-4, "w is the view depth: {ndc:?}");
    assert_eq!(text(&a["software"]), "specula 0.1.0");
    assert_eq!(text(&a["seed"]), "9");
    assert_eq!(text(&a["samples"]), "2");
    assert_eq!(text(&a["sceneHash"]), fnv1a(FOG));
    assert_eq!(text(&a["device"]), device_name());
    assert!(text(&a["driver"]).contains("Mesa"));
    let t: f64 = text(&a["renderTimeSeconds"]).parse().unwrap();
    assert!(t > 0.0 && t < 60.0, "{t}");
}

#[test]
fn png_carries_the_same_as_text_chunks_and_diff_compares_them() {
    let dir = fresh("png");
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    let base = ["render", FOG, "--width", "64", "--height", "36"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let (code, _, err) = specula(&args, &[]);
        assert_eq!(code, 0, "{err}");
    };
    run(&["-o", path_str(&a)]);
    run(&[
        "-o",
        path_str(&b),
        "--seed",
        "5",
        "--set",
        "camera.fov_y=40",
    ]);
    let t = png_text(&a);
    assert_eq!(t["Software"], "specula 0.1.0");
    assert_eq!(t["seed"], "0");
    assert_eq!(t["sceneHash"], fnv1a(FOG));
    assert_eq!(t["device"], device_name());
    let w2c: Vec<f64> = t["worldToCamera"]
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    for (got, want) in w2c.iter().zip(fog_world_to_camera()) {
        assert!((got - want).abs() < 1e-5, "{w2c:?}");
    }
    let tb = png_text(&b);
    // The size flags are overrides of their keys too (issue 25), after the --sets.
    assert_eq!(
        tb["overrides"],
        "camera.fov_y=40 output.width=64 output.height=36 output.seed=5"
    );
    assert_ne!(tb["worldToNDC"], t["worldToNDC"], "a narrower view");
    let (code, out, err) = specula(&["diff", path_str(&a), path_str(&b)], &[]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("provenance"))
        .collect();
    let keys: Vec<&str> = lines
        .iter()
        .map(|l| l["provenance differs: ".len()..].split(':').next().unwrap())
        .collect();
    assert_eq!(keys, ["overrides", "seed", "worldToNDC"], "{out}");
    assert!(lines[1].contains("\"0\" vs \"5\""), "{out}");
}

#[test]
fn set_errors_name_the_key_and_exit_2_everywhere() {
    let dir = fresh("set-errors");
    let out = dir.join("x.png");
    let cases: [(&str, &str); 5] = [
        ("camera.fov_y=[1,", "camera.fov_y"),
        ("camera.fov_y=400", "camera.fov_y"),
        ("materials[99].filter.min=nearest", "materials[99]"),
        ("output..width=3", "an empty key"),
        ("camera.fov_y", "expected key=value"),
    ];
    for (set, says) in cases {
        for cmd in [
            vec!["render", FOG, "-o", path_str(&out)],
            vec!["bench", FOG, "--frames", "1"],
            vec!["graph", FOG],
            vec!["bench", FOG, "--sweep", "camera.near=0.1,0.2"],
        ] {
            let args: Vec<&str> = cmd.iter().copied().chain(["--set", set]).collect();
            let (code, _, err) = specula(&args, &[]);
            assert_eq!(code, 2, "{args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
            assert!(
                err.contains(says) && err.contains("fog-linear.toml"),
                "{args:?}: {err}"
            );
        }
    }
    assert!(!out.exists());
    // An error at a key of the file, not the one set, keeps the key's line in the file.
    let (code, _, err) = specula(&["graph", FOG, "--set", "fog.start=20"], &[]);
    assert_eq!(code, 2, "{err}");
    let text = std::fs::read_to_string(manifest().join(FOG)).unwrap();
    let line = 1 + text.lines().position(|l| l.starts_with("end =")).unwrap();
    assert!(
        err.contains(&format!(
            "fog-linear.toml:{line}:1: fog.end: must be > start (20)"
        )),
        "{err}"
    );
    // check: a malformed --set fails before any case runs.
    let (code, _, err) = specula(&["check", "tests/suite.toml", "--set", "a..b=1"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a..b") && err.contains("empty key"), "{err}");
}

#[test]
fn set_and_seed_reach_the_scene() {
    // graph --json shows the overridden size in its images.
    let (code, json, err) = specula(
        &[
            "graph",
            FOG,
            "--json",
            "--set",
            "output.width=200",
            "--set",
            "output.height=100",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(v["images"]
        .as_array()
        .unwrap()
        .iter()
        .any(|i| i["width"] == 200 && i["height"] == 100));
    // check --set reaches each case: a wider view no longer matches its golden.
    let report = fresh("check-set");
    let (code, out, err) = specula(
        &[
            "check",
            "tests/suite.toml",
            "--filter",
            "^fog-linear$",
            "--jobs",
            "1",
            "--report",
            path_str(&report),
            "--set",
            "camera.fov_y=70",
        ],
        &[],
    );
    assert_eq!(code, 1, "{out}{err}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("results.json")).unwrap())
            .unwrap();
    let outcomes: Vec<&str> = r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["outcome"].as_str().unwrap())
        .collect();
    assert_eq!(outcomes, ["fail"], "{r}");
}

#[test]
fn render_several_scenes_with_stem_json_and_quiet() {
    let dir = fresh("several");
    let pattern = dir.join("out/{stem}.png");
    let (code, out, err) = specula(
        &[
            "render",
            FOG,
            "scenes/fog-exp.toml",
            "-o",
            path_str(&pattern),
            "--width",
            "48",
            "--height",
            "27",
            "--json",
            "--quiet",
            "--seed",
            "3",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(err, "", "--quiet");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{out}");
    for (l, stem) in lines.iter().zip(["fog-linear", "fog-exp"]) {
        let path = dir.join(format!("out/{stem}.png"));
        assert_eq!(l["output"], path_str(&path));
        assert_eq!(l["seed"], 3);
        assert_eq!(l["samples"], 1);
        assert!(l["renderTimeSeconds"].as_f64().unwrap() > 0.0);
        let img = specula::image_io::load_linear(&path).unwrap();
        assert_eq!((img.width, img.height), (48, 27));
    }
    // Several scenes into one file, or a bad one among them: exit 2, nothing written.
    let one = dir.join("one.png");
    let (code, _, err) = specula(&["render", FOG, FOG, "-o", path_str(&one)], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("{stem}"), "{err}");
    let (code, _, err) = specula(
        &[
            "render",
            FOG,
            "scenes/fog-exp.toml",
            "-o",
            path_str(&dir.join("b/{stem}.png")),
            "--set",
            "fog.mode=bogus",
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(!one.exists() && !dir.join("b").exists());
}

#[test]
fn bench_sweep_one_row_per_value_with_the_error_against_a_reference() {
    let dir = fresh("sweep");
    let reference = dir.join("ref.exr");
    let (code, _, err) = specula(
        &[
            "render",
            FOG,
            "-o",
            path_str(&reference),
            "--width",
            "64",
            "--height",
            "36",
            "--set",
            "camera.fov_y=40",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let json = dir.join("sweep.json");
    let (code, out, err) = specula(
        &[
            "bench",
            FOG,
            "--width",
            "64",
            "--height",
            "36",
            "--frames",
            "3",
            "--validate",
            "--sweep",
            "camera.fov_y=40,60",
            "--reference",
            path_str(&reference),
            "--json",
            path_str(&json),
        ],
        &[],
    );
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["value"], "40");
    assert_eq!(rows[1]["value"], "60");
    // The same view as the reference is the same 8-bit image; another view is not.
    assert!(rows[0]["rmse"].as_f64().unwrap() < 1e-3, "{v}");
    assert!(rows[1]["rmse"].as_f64().unwrap() > 0.02, "{v}");
    for r in rows {
        assert_eq!(r["gpu_total"]["n"], 3);
        assert!(r["gpu_total"]["p50"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(
        out.lines()
            .filter(|l| l.starts_with("40") || l.starts_with("60"))
            .count(),
        2,
        "{out}"
    );
    // A value that is not valid for the key: exit 2, the key named.
    let (code, _, err) = specula(&["bench", FOG, "--sweep", "camera.fov_y=40,500"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("camera.fov_y") && err.contains("500"), "{err}");
}

/// For scripts: `bench --quiet` prints nothing on standard output, and `--json -` makes
/// standard output one JSON document (no table around it) with the frame bench's header, its
/// passes and, with `--versus`, every comparison's verdict; a study's JSON has the same header.
#[test]
fn bench_quiet_and_json_to_standard_output() {
    let small = ["--width", "64", "--height", "36", "--frames", "3"];
    let with = |extra: &[&str]| {
        let mut args = vec!["bench", FOG, "--validate"];
        args.extend_from_slice(&small);
        args.extend_from_slice(extra);
        let (code, out, err) = specula(&args, &[]);
        assert_eq!(code, 0, "{args:?}: {err}");
        out
    };
    assert_eq!(with(&["--quiet"]), "", "--quiet printed on stdout");
    let out = with(&["--json", "-", "--versus", FOG]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["schema"], "specula-bench/2");
    assert_eq!(v["study"], "frame");
    assert_eq!(v["frames"], 3);
    assert!(
        v["scene_hash"].as_str().is_some_and(|h| !h.is_empty()),
        "{v}"
    );
    let passes = v["passes"].as_array().unwrap();
    assert!(passes.iter().any(|p| p["name"] == "shade"), "{v}");
    let cmp = v["comparisons"].as_array().unwrap();
    assert_eq!(cmp.len(), 1, "{v}");
    assert_eq!(cmp[0]["against"], "versus");
    let rows = cmp[0]["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        passes.len(),
        "one verdict per measured quantity: {v}"
    );
    for r in rows {
        let verdict = r["change"]["verdict"].as_str().unwrap_or_default();
        assert!(
            ["regressed", "improved", "within_noise"].contains(&verdict),
            "{r}"
        );
    }
    let out = with(&["--sweep", "camera.fov_y=40,60", "--json", "-"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(
        (v["schema"].as_str(), v["study"].as_str()),
        (Some("specula-bench/2"), Some("sweep"))
    );
    assert_eq!(v["rows"].as_array().map(Vec::len), Some(2), "{v}");
    assert!(
        v["device"].as_str().is_some() && v["revision"].as_str().is_some(),
        "{v}"
    );
}

#[test]
fn png_written_row_by_row_has_the_bytes_of_the_whole_image_path() {
    let dir = fresh("rows");
    for color in ["rgba8", "rgba16f", "rgba32f"] {
        let set = format!("output.color={color}");
        let out = dir.join(format!("{color}.png"));
        let args = [
            "render",
            FOG,
            "-o",
            path_str(&out),
            "--width",
            "40",
            "--height",
            "23",
            "--set",
            &set,
        ];
        let (code, _, err) = specula(&args, &[]);
        assert_eq!(code, 0, "{err}");
        let o = specula::cli::SceneOverrides {
            sets: vec![set.clone()],
            seed: None,
            size: Some((40, 23)),
            samples: None,
        };
        let scene = specula::cli::load_scene_with(Some(&manifest().join(FOG)), &o).unwrap();
        let want = render(&scene).to_srgb8();
        let got = image::open(&out).unwrap().to_rgba8();
        assert_eq!(got.dimensions(), (40, 23));
        assert_eq!(got.as_raw(), want.pixels.as_flattened(), "{color}");
    }
}
