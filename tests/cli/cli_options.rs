//! Issue 25: one override path. `--width`, `--height`, `--samples` and `--seed` are the
//! `--set` of their keys (`output.width`, ...), for every kind of scene, `[[composite]]`
//! files included (their renders are scenes of their own, parsed from the overridden text);
//! and `--set` keys are parsed in one pass, their depth bounded.

use crate::common;
use common::*;
use std::path::{Path, PathBuf};

fn fresh(dir: &str) -> PathBuf {
    let d = out_dir("cli-options").join(dir);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every example scene (scenes/*.toml).
fn example_scenes() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(manifest().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| format!("scenes/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    v.sort();
    assert!(v.len() >= 20, "the example scenes: {v:?}");
    v
}

/// The decoded pixels of a PNG (the provenance chunks, which name the flags, left out).
fn pixels(p: &Path) -> (u32, u32, Vec<u8>) {
    let img = image::open(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_rgba8();
    (img.width(), img.height(), img.into_raw())
}

/// One process renders every example scene at 96x54 (none is that size), 1 sample, seed 7,
/// through the flags; another through `--set` of their keys. Each pair of images is the
/// same, pixel for pixel, at the size asked for, and not all one colour.
#[test]
fn the_size_flags_are_the_set_of_their_keys_on_every_example_scene() {
    let scenes = example_scenes();
    let flags = fresh("flags");
    let sets = fresh("sets");
    let run = |dir: &Path, extra: &[&str]| {
        let pattern = dir.join("{stem}.png");
        let mut args = vec!["render", "--validate", "--quiet", "-o", path_str(&pattern)];
        args.extend(scenes.iter().map(String::as_str));
        args.extend(extra);
        let (code, out, err) = specula(&args, &[]);
        assert_eq!(code, 0, "{args:?}\n{out}\n{err}");
    };
    run(
        &flags,
        &[
            "--width",
            "96",
            "--height",
            "54",
            "--samples",
            "1",
            "--seed",
            "7",
        ],
    );
    run(
        &sets,
        &[
            "--set",
            "output.width=96",
            "--set",
            "output.height=54",
            "--set",
            "output.samples=1",
            "--set",
            "output.seed=7",
        ],
    );
    let mut differ = Vec::new();
    for s in &scenes {
        let stem = Path::new(s)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let a = pixels(&flags.join(format!("{stem}.png")));
        let b = pixels(&sets.join(format!("{stem}.png")));
        assert_eq!((a.0, a.1), (96, 54), "{s}: the size asked for");
        assert_eq!((b.0, b.1), (96, 54), "{s}: the size asked for");
        let first = &b.2[..4];
        assert!(
            b.2.chunks_exact(4).any(|p| p != first),
            "{s}: --set gives a picture of one colour"
        );
        if a.2 != b.2 {
            let n =
                a.2.chunks_exact(4)
                    .zip(b.2.chunks_exact(4))
                    .filter(|(x, y)| x != y)
                    .count();
            differ.push(format!("{s} ({n} pixels)"));
        }
    }
    assert!(
        differ.is_empty(),
        "--width/--height/--samples/--seed and --set of their keys differ on: {differ:?}"
    );
}

/// The composite scene's renders each take the size, at odd sizes and either way round
/// (321x181 was blank, 320x360 interleaved scanlines).
#[test]
fn composite_scenes_take_the_size_flags_at_odd_sizes() {
    let dir = fresh("composite");
    for (w, h) in [(33, 61), (61, 33)] {
        let (ws, hs) = (w.to_string(), h.to_string());
        let a = dir.join(format!("flags-{w}x{h}.png"));
        let b = dir.join(format!("sets-{w}x{h}.png"));
        let (code, _, err) = specula(
            &[
                "render",
                "--quiet",
                "scenes/composite.toml",
                "--width",
                &ws,
                "--height",
                &hs,
                "-o",
                path_str(&a),
            ],
            &[],
        );
        assert_eq!(code, 0, "{err}");
        let (ow, oh) = (format!("output.width={w}"), format!("output.height={h}"));
        let (code, _, err) = specula(
            &[
                "render",
                "--quiet",
                "scenes/composite.toml",
                "--set",
                &ow,
                "--set",
                &oh,
                "-o",
                path_str(&b),
            ],
            &[],
        );
        assert_eq!(code, 0, "{err}");
        assert_eq!(pixels(&a), pixels(&b), "{w}x{h}");
    }
}

/// A bad size given by a flag is blamed on the flag, not on the scene file's line.
#[test]
fn a_bad_size_names_the_flag() {
    let dir = fresh("bad-size");
    let out = dir.join("x.png");
    let (code, _, err) = specula(
        &[
            "render",
            "scenes/simple.toml",
            "--width",
            "100000",
            "--height",
            "100",
            "-o",
            path_str(&out),
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("output.width") && err.contains("(from --width 100000)"),
        "{err}"
    );
    assert!(
        !err.contains("simple.toml:4:"),
        "blamed on the file's line: {err}"
    );
    let (code, _, err) = specula(
        &[
            "render",
            "scenes/simple.toml",
            "--samples",
            "0",
            "-o",
            path_str(&out),
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("output.samples") && err.contains("(from --samples 0)"),
        "{err}"
    );
    assert!(!out.exists());
}

/// The provenance's `overrides` holds the flags as the keys they set.
#[test]
fn the_provenance_names_the_flags_as_keys() {
    let dir = fresh("provenance");
    let out = dir.join("p.png");
    let (code, stdout, err) = specula(
        &[
            "render",
            "--quiet",
            "--json",
            "scenes/simple.toml",
            "--width",
            "40",
            "--height",
            "30",
            "--samples",
            "2",
            "--seed",
            "3",
            "-o",
            path_str(&out),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    for k in [
        "output.width=40",
        "output.height=30",
        "output.samples=2",
        "output.seed=3",
    ] {
        assert!(stdout.contains(k), "{k} in {stdout}");
    }
}

fn deep_key(segments: usize) -> String {
    let mut k = String::from("output");
    for _ in 1..segments {
        k.push_str(".a");
    }
    k
}

/// A `--set` key of 10,000 segments (it used to overflow the stack; 5,000 took 0.72 GB) is
/// refused in one line naming the bound, exit 2, nothing written.
#[test]
fn a_ten_thousand_segment_key_is_refused_in_one_line() {
    let dir = fresh("deep-key");
    let out = dir.join("x.png");
    for (n, sep) in [(10_000, "."), (10_000, "[")] {
        let key = if sep == "." {
            deep_key(n)
        } else {
            format!("objects{}", "[0]".repeat(n - 1))
        };
        let set = format!("{key}=1");
        let (code, stdout, err) = specula(
            &[
                "render",
                "scenes/simple.toml",
                "--set",
                &set,
                "-o",
                path_str(&out),
            ],
            &[],
        );
        assert_eq!(code, 2, "{}", &err[..err.len().min(500)]);
        assert_eq!(err.lines().count(), 1, "{}", &err[..err.len().min(500)]);
        assert!(err.len() < 400, "a readable line: {} bytes", err.len());
        assert!(
            err.contains("10000 segments") && err.contains("at most 32"),
            "{err}"
        );
        assert!(!err.contains("internal error"), "{err}");
        assert!(stdout.is_empty());
        assert!(!out.exists());
    }
    // The bound is no lower than it says: 32 segments are taken (and rejected by the scene's
    // own check of the key, not by the bound).
    let set = format!("{}=1", deep_key(32));
    let (code, _, err) = specula(
        &[
            "render",
            "scenes/simple.toml",
            "--set",
            &set,
            "-o",
            path_str(&out),
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("segments"), "{err}");
    assert!(err.contains("output.a"), "{err}");
}

// ---------------------------------------------------------------------------
// Usage errors as clap writes them (issue 25, item 2)

fn no_internal_error(err: &str) {
    assert!(!err.contains("internal error"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A usage error says what is missing or wrong, the valid values, a suggestion for a near
/// miss, and "try '--help'"; exit 2.
#[test]
fn usage_errors_are_shown_whole() {
    let cases: [(&[&str], &[&str]); 8] = [
        (&["envmap", "a.exr", "b.exr"], &["--to <TO>"]),
        (&["diff", "a.png"], &["<TEST>"]),
        (&["view"], &["<SCENE>"]),
        (&["render", "--width", "320"], &["--height <HEIGHT>"]),
        (
            &["envmap", "a.exr", "b.exr", "--to", "foo"],
            &["foo", "cube", "latlong", "sphere"],
        ),
        (&["rendr"], &["rendr", "render"]),
        (&["render", "--sampls", "4"], &["--sampls", "--samples"]),
        (
            &[
                "bench",
                "scenes/simple.toml",
                "--convergence",
                "--seeds",
                "x",
            ],
            &["--seeds", "x"],
        ),
    ];
    for (args, says) in cases {
        let (code, out, err) = specula(args, &[]);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}: {out}");
        for s in says {
            assert!(err.contains(s), "{args:?}: wanted {s:?} in: {err}");
        }
        assert!(err.contains("--help"), "{args:?}: no \"try --help\": {err}");
        if err.contains("required arguments were not provided") {
            assert!(err.contains("Usage:"), "{args:?}: no usage: {err}");
        }
        no_internal_error(&err);
    }
}

/// Bare `specula` prints the help (its commands), not one line.
#[test]
fn bare_specula_prints_the_help() {
    let (code, out, err) = specula(&[], &[]);
    let text = format!("{out}{err}");
    assert_eq!(code, 2, "{text}");
    for s in [
        "Usage:",
        "Commands:",
        "render",
        "bench",
        "view",
        "check",
        "--help",
    ] {
        assert!(text.contains(s), "{s:?} in {text}");
    }
}

/// The subcommands `specula --help` lists.
fn commands() -> Vec<String> {
    let (code, out, _) = specula(&["--help"], &[]);
    assert_eq!(code, 0);
    let list = out.split("Commands:").nth(1).expect("a command list");
    let v: Vec<String> = list
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .filter(|c| c != "help")
        .collect();
    assert!(v.len() >= 8, "{v:?}");
    v
}

/// Every argument of every command has a help line: in `specula CMD --help`, each entry of
/// its Arguments and Options sections has text beside it.
#[test]
fn every_argument_has_a_help_line() {
    let mut bare = Vec::new();
    for cmd in commands() {
        let (code, out, err) = specula(&[cmd.as_str(), "-h"], &[]);
        assert_eq!(code, 0, "{cmd}: {err}");
        let mut section = false;
        for line in out.lines() {
            if line == "Arguments:" || line == "Options:" {
                section = true;
                continue;
            }
            if !line.starts_with(' ') {
                section = false;
                continue;
            }
            let entry = line.trim_start();
            let indent = line.len() - entry.len();
            // An entry is indented by two (`  <SCENE>`, `  -o, --output <OUTPUT>`).
            if section && indent == 2 && entry.starts_with(['-', '<', '[']) {
                let has_text = entry
                    .split_once("  ")
                    .is_some_and(|(_, t)| !t.trim().is_empty());
                if !has_text {
                    bare.push(format!("{cmd}: {entry}"));
                }
            }
        }
    }
    assert!(bare.is_empty(), "arguments without a help line: {bare:?}");
}

// ---------------------------------------------------------------------------
// Standard output that cannot be written (item 3)

/// Run specula with its standard output closed by its reader before it writes (`| head`
/// having read what it wanted): (status, stderr).
fn with_stdout_closed(args: &[&str]) -> (i32, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(args)
        .current_dir(manifest())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_standard_output_ends_quietly() {
    for args in [
        &["graph", "scenes/simple.toml"][..],
        &["graph", "scenes/simple.toml", "--dot"],
        &["graph", "scenes/composite.toml", "--json"],
        &["devices"],
        // Text printed by println! (the bench's tables): the same ending.
        &[
            "bench",
            "scenes/simple.toml",
            "--frames",
            "1",
            "--width",
            "16",
            "--height",
            "9",
        ],
    ] {
        let (code, err) = with_stdout_closed(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// Run specula with standard output on /dev/full: (status, stderr).
fn into_dev_full(args: &[&str]) -> (i32, String) {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(args)
        .current_dir(manifest())
        .stdout(full)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_full_standard_output_is_one_line() {
    let dir = fresh("dev-full");
    let png = dir.join("j.png");
    for args in [
        vec!["devices"],
        vec!["devices", "--json"],
        vec!["graph", "scenes/simple.toml"],
        vec![
            "bench",
            "scenes/simple.toml",
            "--frames",
            "1",
            "--width",
            "16",
            "--height",
            "9",
        ],
        vec![
            "render",
            "--quiet",
            "--json",
            "scenes/simple.toml",
            "--width",
            "16",
            "--height",
            "9",
            "--samples",
            "1",
            "-o",
            path_str(&png),
        ],
    ] {
        let (code, err) = into_dev_full(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert_eq!(
            err.trim(),
            "specula: cannot write to standard output: No space left on device (os error 28)",
            "{args:?}"
        );
    }
    // The image was written before its summary could not be.
    assert!(png.exists());
}

// ---------------------------------------------------------------------------
// Default output names and what was written (item 4)

/// specula in the working directory `dir`: (status, stdout, stderr).
fn specula_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    common::specula_in(dir, args, &[])
}

/// `wrote NAME (WxH, N sample(s), S s)`, S a number with two decimals.
fn assert_wrote(line: &str, name: &str, size: &str, samples: &str) {
    let want = format!("wrote {name} ({size}, {samples}, ");
    assert!(line.starts_with(&want), "{line:?} is not {want:?}...");
    let secs = line[want.len()..].strip_suffix(" s)").expect("ends in s)");
    let (whole, frac) = secs.split_once('.').expect("seconds with decimals");
    assert!(whole.parse::<u32>().is_ok() && frac.len() == 2, "{line}");
}

#[test]
fn render_writes_stem_png_and_says_so() {
    let dir = fresh("default-name");
    let simple = manifest().join("scenes/simple.toml");
    let orange = manifest().join("scenes/orange.toml");
    let small = ["--width", "32", "--height", "18", "--samples", "1"];
    // One scene: STEM.png, as with several (it was specula.png).
    let mut args = vec!["render", path_str(&simple)];
    args.extend(small);
    let (code, out, err) = specula_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(dir.join("simple.png").exists());
    assert!(!dir.join("specula.png").exists());
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert_wrote(lines[0], "simple.png", "32x18", "1 sample");
    // Two scenes: a line each, in order, the samples as the scene has them.
    let mut args = vec![
        "render",
        path_str(&simple),
        path_str(&orange),
        "--width",
        "32",
        "--height",
        "18",
        "--samples",
        "2",
    ];
    args.push("--quiet");
    let (code, _, err) = specula_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "--quiet: {err}");
    args.pop();
    let (code, _, err) = specula_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "{err}");
    assert_wrote(lines[0], "simple.png", "32x18", "2 samples");
    assert_wrote(lines[1], "orange.png", "32x18", "2 samples");
    assert!(dir.join("orange.png").exists());
    // The built-in showcase: showcase.png.
    let (code, _, err) = specula_in(&dir, &["render", "--width", "32", "--height", "18"]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("showcase.png").exists());
    assert!(
        err.lines()
            .any(|l| l.starts_with("wrote showcase.png (32x18, ")),
        "{err}"
    );
}

/// `-o afile/x.png` where `afile` is a file: said as that, before anything renders.
#[test]
fn an_output_under_a_file_says_so() {
    let dir = fresh("under-a-file");
    std::fs::write(dir.join("afile"), "").unwrap();
    let out = dir.join("afile/x.png");
    let (code, _, err) = specula(&["render", "scenes/simple.toml", "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("afile is a file, not a directory"), "{err}");
    assert!(!err.contains("os error 17"), "{err}");
}

// ---------------------------------------------------------------------------
// bench's studies (item 5)

#[test]
fn two_bench_studies_are_a_usage_error_naming_both() {
    for (a, b) in [
        (&["--filters"][..], &["--convergence"][..]),
        (
            &["--sweep", "output.samples=1,2"],
            &["--accum-overhead", "2"],
        ),
        (&["--precision"], &["--subdivision"]),
        (&["--mirror-sizes"], &["--transparency"]),
    ] {
        let mut args = vec!["bench", "scenes/simple.toml"];
        args.extend(a);
        args.extend(b);
        let (code, out, err) = specula(&args, &[]);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{out}");
        assert!(err.contains(a[0]) && err.contains(b[0]), "{args:?}: {err}");
        assert!(err.contains("cannot be used with"), "{err}");
        no_internal_error(&err);
    }
}

/// `--convergence` prints a table (not JSON lines) and, without --json, writes no file.
#[test]
fn convergence_prints_a_table_and_writes_only_where_asked() {
    let dir = fresh("convergence");
    let simple = manifest().join("scenes/simple.toml");
    let (code, out, err) = specula_in(
        &dir,
        &[
            "bench",
            path_str(&simple),
            "--convergence",
            "--max-samples",
            "2",
            "--width",
            "24",
            "--height",
            "14",
            "--validate",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        !out.lines().any(|l| l.starts_with('{')),
        "JSON lines: {out}"
    );
    let header = out
        .lines()
        .find(|l| l.starts_with("pattern"))
        .unwrap_or_else(|| panic!("a table: {out}"));
    for c in ["samples", "GPU ms", "RMSE", "PSNR dB", "mean FLIP"] {
        assert!(header.contains(c), "{header}");
    }
    // 6 patterns x N = 1, 2.
    let rows = out
        .lines()
        .filter(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() == 6 && f[1].parse::<u32>().is_ok() && f[3].parse::<f64>().is_ok()
        })
        .count();
    assert_eq!(rows, 12, "{out}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "files written without --json: {left:?}");
}

/// `--versus` rows show both scenes' own medians beside the change.
#[test]
fn versus_rows_show_both_scenes_times() {
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/simple.toml",
            "--versus",
            "scenes/orange.toml",
            "--frames",
            "3",
            "--width",
            "24",
            "--height",
            "14",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let tail = out
        .split("frames interleaved")
        .nth(1)
        .expect("the comparison");
    let header = tail.lines().nth(1).unwrap();
    assert!(
        header.contains("this ms") && header.contains("other ms"),
        "{header}"
    );
    let total = tail
        .lines()
        .find(|l| l.starts_with("gpu total") || l.starts_with("GPU total"))
        .unwrap_or_else(|| panic!("a total row: {tail}"));
    let f: Vec<&str> = total.split_whitespace().collect();
    let nums: Vec<f64> = f.iter().filter_map(|x| x.parse().ok()).collect();
    assert!(nums.len() >= 2 && nums[0] > 0.0 && nums[1] > 0.0, "{total}");
}

// ---------------------------------------------------------------------------
// view (item 9)

/// A display that cannot be opened is one line without a path into winit's source.
#[test]
fn view_without_a_display_names_no_source_path() {
    let (code, _, err) = specula(&["view", "scenes/simple.toml"], &[("DISPLAY", ":55")]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(":55"), "{err}");
    assert!(!err.contains(".rs:") && !err.contains(".cargo"), "{err}");
}

// ---------------------------------------------------------------------------
// A glTF file as a scene (item 7)

/// The sample models in ../shared/data render as scenes of their own.
#[test]
fn gltf_sample_models_render_as_scenes() {
    let Some(data) = data_dir() else { return };
    let dir = fresh("gltf-samples");
    for m in [
        "gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb",
        "gltf-samples-via-assimp/TextureTransformTest/TextureTransformTest.gltf",
        "trimesh-models/AlphaBlendModeTest.glb",
        "bevy-assets/FlightHelmet/FlightHelmet.gltf",
    ] {
        let model = data.join(m);
        let stem = model.file_stem().unwrap().to_string_lossy().into_owned();
        let out = dir.join(format!("{stem}.png"));
        let (code, _, err) = specula(
            &[
                "render",
                "--validate",
                "--quiet",
                path_str(&model),
                "--width",
                "64",
                "--height",
                "36",
                "-o",
                path_str(&out),
            ],
            &[],
        );
        assert_eq!(code, 0, "{m}: {err}");
        let (w, h, px) = pixels(&out);
        assert_eq!((w, h), (64, 36));
        // The model is in view: the centre differs from the corner (the sky).
        let at = |x: u32, y: u32| &px[((y * w + x) * 4) as usize..][..4];
        assert_ne!(at(32, 18), at(0, 0), "{m}: nothing at the centre");
    }
}

/// A model without a camera is framed: every corner of its bounds is inside the view.
#[test]
fn a_gltf_without_a_camera_is_framed() {
    let Some(data) = data_dir() else { return };
    let model = data.join("gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb");
    let s = specula::scene::load(&model).unwrap_or_else(|e| panic!("{e}"));
    let (pos, at) = (
        glam::Vec3::from(s.camera.position),
        glam::Vec3::from(s.camera.look_at),
    );
    let fwd = (at - pos).normalize();
    // BoxTextured: the unit cube about the origin (its accessor's min/max; no node transform
    // but a rotation, which keeps the cube's bounding sphere).
    let r = 3f32.sqrt() * 0.5;
    for k in 0..8 {
        let c = glam::Vec3::new(
            if k & 1 == 0 { -0.5 } else { 0.5 },
            if k & 2 == 0 { -0.5 } else { 0.5 },
            if k & 4 == 0 { -0.5 } else { 0.5 },
        );
        let v = c - pos;
        let angle = v.normalize().dot(fwd).acos().to_degrees();
        assert!(
            angle < s.camera.fov_y / 2.0,
            "corner {c} at {angle} degrees"
        );
        let depth = v.dot(fwd);
        assert!(depth > s.camera.near && depth < s.camera.far, "{depth}");
    }
    assert!(at.length() < r, "looks at the centre: {at}");
    assert_eq!(s.lights.len(), 1, "a default light");
    assert!(s.environment.is_some(), "a default environment");
}

/// AlphaBlendModeTest has a camera: the scene's is its node's, its yfov and aspect ratio.
#[test]
fn a_gltf_camera_is_the_scenes() {
    let Some(data) = data_dir() else { return };
    let model = data.join("trimesh-models/AlphaBlendModeTest.glb");
    let bytes = std::fs::read(&model).unwrap();
    let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + n]).unwrap();
    let node = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n.get("camera").is_some())
        .unwrap();
    let m: Vec<f64> = node["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let yfov = doc["cameras"][0]["perspective"]["yfov"].as_f64().unwrap();
    let s = specula::scene::load(&model).unwrap_or_else(|e| panic!("{e}"));
    for k in 0..3 {
        assert!(
            (s.camera.position[k] as f64 - m[12 + k]).abs() < 1e-5,
            "{:?}",
            s.camera.position
        );
        // Looking along the node's -Z, up its +Y.
        let f = (s.camera.look_at[k] - s.camera.position[k]) as f64;
        let len: f64 = (0..3)
            .map(|j| ((s.camera.look_at[j] - s.camera.position[j]) as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((f / len + m[8 + k]).abs() < 1e-4, "forward {k}");
        assert!((s.camera.up[k] as f64 - m[4 + k]).abs() < 1e-4, "up {k}");
    }
    assert!((s.camera.fov_y as f64 - yfov.to_degrees()).abs() < 1e-4);
    assert_eq!(
        (s.output.width, s.output.height),
        (960, 720),
        "its aspect ratio"
    );
}

/// Base64 of `b` (for a data URI).
fn base64(b: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A wall (a 4x4 quad at z = 0 facing +Z), a camera 3 in front of it, a point light and a
/// spot light 1 in front of it: the scene has its camera and both lights (the spot as a
/// point), and the wall is brightest in front of the lights.
#[test]
fn a_gltf_with_a_camera_and_lights() {
    let dir = fresh("gltf-written");
    let mut buf = Vec::new();
    for p in [
        [-2.0f32, -2.0, 0.0],
        [2.0, -2.0, 0.0],
        [2.0, 2.0, 0.0],
        [-2.0, 2.0, 0.0],
    ] {
        for x in p {
            buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "color": [1.0, 0.5, 0.25], "intensity": 2.0},
            {"type": "spot", "intensity": 3.0, "spot": {"outerConeAngle": 0.5}}
        ]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, 0.0, 3.0]},
            {"translation": [-1.0, 0.0, 1.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"translation": [1.0, 0.0, 1.0], "extensions": {"KHR_lights_punctual": {"light": 1}}}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 1.2, "znear": 0.5, "zfar": 20.0}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": buf.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(&buf))}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 12}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-2.0, -2.0, 0.0], "max": [2.0, 2.0, 0.0]},
            {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    });
    let path = dir.join("wall.gltf");
    std::fs::write(&path, serde_json::to_string_pretty(&gltf).unwrap()).unwrap();
    let s = specula::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.camera.position, [0.0, 0.0, 3.0]);
    assert_eq!(s.camera.up, [0.0, 1.0, 0.0]);
    assert!(s.camera.look_at[2] < 3.0 && s.camera.look_at[0] == 0.0 && s.camera.look_at[1] == 0.0);
    assert!((s.camera.fov_y - 1.2f32.to_degrees()).abs() < 1e-4);
    assert_eq!((s.camera.near, s.camera.far), (0.5, 20.0));
    assert_eq!(s.lights.len(), 2);
    let point = |l: &specula::scene::Light| match l.kind {
        specula::scene::LightKind::Point { position } => position,
        _ => panic!("{l:?} is not a point light"),
    };
    assert_eq!(point(&s.lights[0]), [-1.0, 0.0, 1.0]);
    assert_eq!(s.lights[0].color, [1.0, 0.5, 0.25]);
    assert_eq!(s.lights[0].intensity, 2.0);
    assert_eq!(point(&s.lights[1]), [1.0, 0.0, 1.0]);
    assert_eq!(s.lights[1].intensity, 3.0);
    // Rendered (the size a --set of the scene's keys): the wall is lit most in front of the
    // lights, and the spot drawn as a point says so.
    let out = dir.join("wall.png");
    let (code, _, err) = specula(
        &[
            "render",
            "--validate",
            path_str(&path),
            "--set",
            "output.width=96",
            "--set",
            "output.height=54",
            "-o",
            path_str(&out),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("spot light") && err.contains("point light"),
        "{err}"
    );
    let (w, _, px) = pixels(&out);
    let lum = |x: u32, y: u32| {
        let p = &px[((y * w + x) * 4) as usize..][..3];
        p.iter().map(|&c| c as u32).sum::<u32>()
    };
    // In front of the spot (x = +1 at z = 0 is at about 0.3 of the half-width from centre).
    let (left, right, top) = (lum(36, 27), lum(60, 27), lum(48, 4));
    assert!(
        left > top && right > top,
        "left {left} right {right} top {top}"
    );
}

/// A glTF whose camera the scene cannot take (znear past zfar) is one line naming the file and
/// the key, no line number (the scene text is made from the file, its lines are not the
/// file's), exit 2, nothing written.
#[test]
fn a_gltf_camera_the_scene_cannot_take_names_its_key() {
    let dir = fresh("gltf-bad-camera");
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"camera": 0}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 5.0, "zfar": 1.0}}]
    });
    let path = dir.join("bad.gltf");
    std::fs::write(&path, gltf.to_string()).unwrap();
    let out = dir.join("bad.png");
    let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.gltf: camera."), "{err}");
    assert!(!out.exists());
}
