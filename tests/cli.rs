//! The command line as a user meets it: exit codes, one-line errors, outputs.

mod common;
use common::*;

#[test]
fn render_showcase_validated() {
    let out = out_dir("cli").join("showcase.png");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(&["render", "--validate", "-o", path_str(&out)], &[]);
    assert_eq!(code, 0, "stderr: {err}");
    assert!(!err.contains("validation"), "validation messages: {err}");
    let img = specula::image_io::load_linear(&out).unwrap();
    assert_eq!((img.width, img.height), (1280, 720));
}

#[test]
fn no_driver_is_one_line_and_exit_2() {
    let out = out_dir("cli").join("nodriver.png");
    let _ = std::fs::remove_file(&out);
    let env = [
        ("VK_DRIVER_FILES", "/nonexistent/none.json"),
        ("VK_ICD_FILENAMES", "/nonexistent/none.json"),
    ];
    let (code, _, err) = specula(&["render", "-o", path_str(&out)], &env);
    assert_eq!(code, 2, "stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line, got: {err}");
    assert!(
        err.contains("lavapipe"),
        "says how to install lavapipe: {err}"
    );
    assert!(!out.exists());
}

#[test]
fn graph_json_and_dot() {
    let (code, json, err) = specula(&["graph", "--json"], &[]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let kinds: Vec<&str> = v["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["kind"].as_str().unwrap())
        .collect();
    assert!(
        kinds.contains(&"mipgen") && kinds.contains(&"shade") && kinds.contains(&"output"),
        "{kinds:?}"
    );
    assert!(v["barriers"].as_u64().unwrap() > 0);
    for img in v["images"].as_array().unwrap() {
        for key in [
            "name",
            "format",
            "width",
            "height",
            "mip_levels",
            "layers",
            "bytes",
        ] {
            assert!(!img[key].is_null(), "image lacks {key}: {img}");
        }
    }
    let (code, dot, _) = specula(&["graph", "--dot"], &[]);
    assert_eq!(code, 0);
    assert!(dot.trim_start().starts_with("digraph"), "{dot}");
    assert!(dot.contains("shade"));
}

#[test]
fn bench_writes_per_pass_json() {
    let json = out_dir("cli").join("bench.json");
    let (code, out, err) = specula(
        &[
            "bench",
            "--frames",
            "3",
            "--width",
            "320",
            "--height",
            "180",
            "--json",
            path_str(&json),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("shade"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let passes = v["passes"].as_array().unwrap();
    assert!(passes
        .iter()
        .any(|p| p["kind"] == "shade" && p["median_ms"].as_f64().unwrap() > 0.0));
}

#[test]
fn bench_mirror_sizes_prints_the_table() {
    // Not a timing test: the five sizes, the error falling towards the 1024 reference.
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/envmap-room.toml",
            "--mirror-sizes",
            "--frames",
            "1",
            "--width",
            "96",
            "--height",
            "64",
            "--validate",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let rmse: Vec<f64> = out
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|w| w.parse::<u32>().is_ok())
        })
        .map(|l| l.split_whitespace().nth(3).unwrap().parse().unwrap())
        .collect();
    assert_eq!(rmse.len(), 5, "{out}");
    assert_eq!(rmse[4], 0.0, "{out}");
    assert!(rmse[0] >= rmse[3], "{out}");
    // A scene without a curved mirror: one line naming the file and the flag, exit 2.
    let (code, _, err) = specula(&["bench", "scenes/flat-mirror.toml", "--mirror-sizes"], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("flat-mirror.toml") && err.contains("--mirror-sizes"),
        "{err}"
    );
}

#[test]
fn bench_transparency_compares_sorted_and_weighted() {
    let json = out_dir("bench_transparency").join("t.json");
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/transparency-stack.toml",
            "--transparency",
            "--frames",
            "2",
            "--width",
            "160",
            "--height",
            "90",
            "--validate",
            "--json",
            path_str(&json),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("weighted against sorted"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["oit_pass_ms"].as_f64().unwrap() > 0.0);
    // Seven 0.5-alpha layers: weighted differs from sorted, but not wildly.
    let rmse = v["rmse"].as_f64().unwrap();
    assert!(rmse > 1e-3 && rmse < 0.1, "rmse {rmse}");
}
