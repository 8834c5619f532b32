//! Issue 25: one override path. `--width`, `--height`, `--samples` and `--seed` are the
//! `--set` of their keys (`output.width`, ...), for every kind of scene, `[[composite]]`
//! files included (their renders are scenes of their own, parsed from the overridden text);
//! and `--set` keys are parsed in one pass, their depth bounded.

mod common;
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
