//! The command line as a user meets it: exit codes, one-line errors, outputs.

use crate::common;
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

/// `--json` takes an optional file, so `graph --json scene.toml` reads the scene as the JSON's
/// destination: it used to replace the scene with JSON. A text output named `.toml` is refused
/// (one line naming the flag and file, exit 2) and the file is left as it was.
#[test]
fn a_scene_file_is_never_overwritten_by_a_text_output() {
    let dir = out_dir("scene_as_output");
    let scene = dir.join("keep.toml");
    let text = std::fs::read_to_string(manifest().join("scenes/simple.toml")).unwrap();
    std::fs::write(&scene, &text).unwrap();
    for args in [
        vec!["graph", "--json", path_str(&scene)],
        vec!["graph", "--dot", path_str(&scene)],
        vec!["bench", "--json", path_str(&scene)],
        vec!["bench", "--csv", path_str(&scene)],
        vec!["bench", "--trace", path_str(&scene)],
    ] {
        let (code, _, err) = specula(&args, &[]);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(args[1]) && err.contains("keep.toml"), "{err}");
        assert_eq!(std::fs::read_to_string(&scene).unwrap(), text, "{args:?}");
    }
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
    // The showcase accumulates: its shading passes are the samples' (kind accumulate, with no
    // depth pre-pass where the painter's order holds).
    assert!(
        kinds.contains(&"mipgen")
            && (kinds.contains(&"shade") || kinds.contains(&"accumulate"))
            && kinds.contains(&"output"),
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
    assert!(dot.contains("accumulate") || dot.contains("shade"), "{dot}");
}

#[test]
fn bench_writes_per_pass_json() {
    let json = out_dir("cli").join("bench.json");
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/simple.toml",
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

/// `bench --trace` writes Chrome trace JSON whose GPU events are the compiled plan's passes,
/// in order, once per measured frame; `--csv` has a row per frame and pass; the JSON carries
/// its schema, raw samples and provenance.
#[test]
fn bench_trace_csv_and_json_match_the_plan() {
    let dir = out_dir("bench_trace");
    let (trace, csv, json) = (dir.join("t.json"), dir.join("t.csv"), dir.join("b.json"));
    let (code, _, err) = specula(
        &[
            "bench",
            "scenes/simple.toml",
            "--frames",
            "3",
            "--warmup",
            "1",
            "--width",
            "160",
            "--height",
            "90",
            "--trace",
            path_str(&trace),
            "--csv",
            path_str(&csv),
            "--json",
            path_str(&json),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    // The steady frame the simple scene compiles to at that size (the measured frames come
    // after the first, which alone uploads and mip-maps the textures).
    let mut scene = simple_scene();
    (scene.output.width, scene.output.height) = (160, 90);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    let (_, steady) = specula::graph::steady_state(&layout.desc, &plan).expect("a steady frame");
    let plan = specula::graph::compile(&steady).unwrap();
    assert!(!plan
        .order
        .iter()
        .any(|p| steady.pass(*p).kind == specula::graph::PassKind::Upload));
    let order: Vec<String> = plan
        .order
        .iter()
        .map(|p| steady.pass(*p).name.clone())
        .collect();
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    let gpu: Vec<&serde_json::Value> = t["traceEvents"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["ph"] == "X" && e["pid"] == 1)
        .collect();
    assert_eq!(gpu.len(), 3 * order.len(), "one event per pass per frame");
    for (k, e) in gpu.iter().enumerate() {
        assert_eq!(e["name"], order[k % order.len()].as_str(), "event {k}");
        assert_eq!(e["args"]["frame"], k / order.len());
        assert!(e["dur"].as_f64().unwrap() >= 0.0);
    }
    // Within a frame the passes start in plan order.
    for f in gpu.chunks(order.len()) {
        let ts: Vec<f64> = f.iter().map(|e| e["ts"].as_f64().unwrap()).collect();
        assert!(ts.windows(2).all(|w| w[0] <= w[1]), "{ts:?}");
    }
    let shade = gpu.iter().find(|e| e["name"] == "shade").unwrap();
    assert!(shade["args"]["writes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w == "color"));
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(rows, 1 + 3 * order.len());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["schema"], "specula-bench/2");
    assert_eq!(v["frames"], 3);
    assert!(v["timestamp_period_ns"].as_f64().unwrap() > 0.0);
    let shade = v["passes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "shade")
        .unwrap();
    assert_eq!(shade["samples_ms"].as_array().unwrap().len(), 3);
    let p = |k: &str| shade[k].as_f64().unwrap();
    assert!(p("p5_ms") <= p("median_ms") && p("median_ms") <= p("p95_ms"));
}

/// `--versus` interleaves two scenes: eight lights instead of one make the shade pass (and the
/// frame) regress by about 2.5x, far past any noise; the upload is reported once, not compared per
/// frame; every pass gets an interval and a verdict; a saved baseline compared
/// with a run of the same scene names a verdict per pass; a missing baseline is one line, exit 2.
#[test]
fn bench_versus_and_baselines_give_verdicts() {
    let dir = out_dir("bench_versus");
    let one = "[output]\nwidth = 160\nheight = 90\n[camera]\nposition = [0.0, 2.0, 6.0]\nlook_at = [0.0, 0.5, 0.0]\n[[lights]]\nkind = \"point\"\nposition = [0.0, 4.0, 2.0]\n[[materials]]\nname = \"red\"\ncolor = [0.9, 0.2, 0.1]\n[[objects]]\nmesh = \"plane\"\nmaterial = \"red\"\nscale = 8.0\n";
    let lights: String = (1..8)
        .map(|i| format!("[[lights]]\nkind = \"point\"\nposition = [{i}.0, 4.0, 2.0]\n"))
        .collect();
    let eight = one.replace("[[materials]]", &format!("{lights}[[materials]]"));
    let (a, b) = (dir.join("one.toml"), dir.join("eight.toml"));
    std::fs::write(&a, one).unwrap();
    std::fs::write(&b, eight).unwrap();
    let (code, out, err) = specula(
        &[
            "bench",
            path_str(&a),
            "--frames",
            "15",
            "--versus",
            path_str(&b),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let verdict = |out: &str, pass: &str| {
        let tail = out
            .split("against this scene")
            .nth(1)
            .expect("a comparison");
        let line = tail
            .lines()
            .find(|l| l.split("  ").next() == Some(pass))
            .unwrap_or_else(|| panic!("no {pass} in {tail}"))
            .to_string();
        line
    };
    assert!(verdict(&out, "shade").ends_with("regressed"), "{out}");
    // The output pass is the same in both scenes, but its verdict is a measurement, not a
    // property of the code: on CI's machine the 0.07 ms copy interleaved beside the heavier
    // shade pass once measured -9% [-13%, -6%]. Assert that it is compared, with an interval
    // and one of the three verdicts; bench::compare's unit tests pin the verdict rule itself.
    let output = verdict(&out, "output color");
    assert!(output.contains('[') && output.contains('%'), "{out}");
    assert!(
        ["regressed", "improved", "within noise"]
            .iter()
            .any(|v| output.ends_with(v)),
        "{out}"
    );
    // The upload runs in the first frame only: reported once, not compared per frame.
    let once = out
        .split("once per scene")
        .nth(1)
        .expect("a once-per-scene section");
    assert!(
        once.lines()
            .any(|l| l.trim_start().starts_with("upload white")),
        "{out}"
    );
    // A saved baseline, then the same scene against it.
    let run = |args: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_specula"));
        cmd.current_dir(&dir).args(args);
        let o = cmd.output().unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, out, err) = run(&[
        "bench",
        "one.toml",
        "--frames",
        "8",
        "--save-baseline",
        "one",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("saved baseline one"), "{out}");
    assert!(dir.join("specula-baselines/one.json").is_file());
    let (code, out, err) = run(&[
        "bench",
        "one.toml",
        "--validate",
        "--frames",
        "8",
        "--baseline",
        "one",
    ]);
    assert_eq!(code, 0, "{err}");
    let tail = out
        .split("against baseline one")
        .nth(1)
        .expect("a comparison");
    let shade = tail
        .lines()
        .find(|l| l.starts_with("shade "))
        .expect("shade");
    assert!(shade.contains('[') && shade.contains('%'), "{shade}");
    let (code, _, err) = run(&["bench", "one.toml", "--frames", "2", "--baseline", "nope"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("nope.json") && err.contains("--baseline"),
        "{err}"
    );
}
