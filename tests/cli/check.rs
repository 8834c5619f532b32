//! `specula check` end to end, through the binary: outcomes, exit status, JUnit / CSV / HTML,
//! blessing, sharding and merging, bad suites, `diff`'s new limits, and the HTML report in
//! headless Chromium. Every case renders in a child process with the validation layer on
//! (a message there is the `validation` outcome, which these tests assert against).

use crate::common;
use common::*;
use specula::image_io::{self, Rgba32f};
use std::path::{Path, PathBuf};

/// A fresh scratch directory.
pub(crate) fn fresh(name: &str) -> PathBuf {
    let d = manifest().join("target/test-out/check").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn write(p: &Path, s: &str) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, s).unwrap();
}

/// Run `specula check` with these arguments (and environment).
/// `specula check ARGS` with `env`. CI's own `CI=true` is removed first: these tests bless
/// suites of their own under target/ (the refusal under CI=true has a test that sets it);
/// so are the shard variables CI systems set.
pub(crate) fn check(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_specula"));
    cmd.arg("check")
        .args(args)
        .current_dir(manifest())
        .env_remove("CI")
        // A CI system's own shard variables would reach `--shard auto` (tests/cli/check_shards.rs).
        .env_remove("CI_NODE_INDEX")
        .env_remove("CI_NODE_TOTAL")
        .env_remove("JOB_COMPLETION_INDEX");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run specula");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

pub(crate) fn results(report: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(report.join("results.json")).unwrap()).unwrap()
}

pub(crate) fn outcome(r: &serde_json::Value, case: &str) -> (String, String) {
    let c = r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == case)
        .unwrap_or_else(|| panic!("no case {case} in {r}"));
    (
        c["outcome"].as_str().unwrap().to_string(),
        c["message"].as_str().unwrap().to_string(),
    )
}

/// The names of the JUnit test cases that have a <failure> or an <error>.
fn junit_failing(xml: &str) -> Vec<String> {
    let mut v: Vec<String> = xml
        .split("<testcase ")
        .skip(1)
        .filter(|t| t.contains("<failure") || t.contains("<error"))
        .map(|t| {
            let n = t.split(" name=\"").nth(1).unwrap();
            n[..n.find('"').unwrap()].to_string()
        })
        .collect();
    v.sort();
    v
}

/// A background-only scene: every pixel is the background, so its golden is analytic.
pub(crate) const FLAT: &str = "[output]\nwidth = 64\nheight = 36\nbackground = [0.2, 0.4, 0.6]\n";

pub(crate) fn flat_golden(path: &Path) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image_io::save_png_srgb(path, &Rgba32f::filled(64, 36, [0.2, 0.4, 0.6, 1.0])).unwrap();
}

/// A lit sphere over a floor at 320x180: enough structure for FLIP.
pub(crate) const SPHERE: &str = r#"
[output]
width = 320
height = 180
background = [0.1, 0.1, 0.15]
[camera]
position = [0.0, 1.0, 4.0]
look_at = [0.0, 0.3, 0.0]
fov_y = 45.0
[[lights]]
kind = "directional"
direction = [-0.4, -1.0, -0.5]
[[materials]]
name = "red"
color = [0.8, 0.2, 0.1]
[[materials]]
name = "grey"
color = [0.5, 0.5, 0.5]
[[objects]]
mesh = "sphere"
material = "red"
translate = [0.0, 0.5, 0.0]
scale = 0.6
[[objects]]
mesh = "plane"
material = "grey"
scale = 3.0
"#;

#[test]
fn wrong_and_locally_changed_goldens_fail_and_bless_rewrites_only_them() {
    let dir = fresh("bless");
    write(&dir.join("sphere.toml"), SPHERE);
    write(
        &dir.join("suite.toml"),
        r#"
[suite]
name = "mine"
[[case]]
name = "plain"
scene = "sphere.toml"
[[case]]
name = "wider"
scene = "sphere.toml"
set = ["camera.fov_y=60"]
[[case]]
name = "wrong"
scene = "sphere.toml"
set = ["camera.position=[0.5, 1.0, 4.0]"]
[[case]]
name = "small"
scene = "sphere.toml"
set = ["camera.position=[-0.5, 1.0, 4.0]"]
max_mean_flip = 0.02
max_pixels = 100
"#,
    );
    let suite = dir.join("suite.toml");
    let report = dir.join("report");
    let (s, r) = (path_str(&suite), path_str(&report));
    // No goldens yet: every case fails as missing, and the report names the command.
    let (code, out, err) = check(&[s, "--report", r, "--jobs", "2"], &[]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("missing golden"), "{out}");
    assert!(
        out.contains("--bless '^(plain|wider|wrong|small)$'"),
        "{out}"
    );
    // Blessing writes the four.
    let (code, out, err) = check(&[s, "--report", r, "--bless"], &[]);
    assert_eq!(code, 0, "{out}{err}");
    let golden = |n: &str| dir.join("golden").join(format!("{n}.png"));
    for n in ["plain", "wider", "wrong", "small"] {
        assert!(golden(n).exists(), "{n}");
    }
    // Make two goldens wrong: one entirely (its colours inverted), one by a 300-pixel
    // change (20x15, a yellow patch on the floor) that the mean lets through.
    let mut inv = image_io::load_linear(&golden("wrong")).unwrap();
    for p in &mut inv.pixels {
        for v in &mut p[..3] {
            *v = 1.0 - *v;
        }
    }
    image_io::save_png_srgb(&golden("wrong"), &inv).unwrap();
    let mut img = image_io::load_linear(&golden("small")).unwrap();
    for y in 140..155 {
        for x in 40..60 {
            img.pixels[y * 320 + x] = [0.9, 0.9, 0.2, 1.0];
        }
    }
    image_io::save_png_srgb(&golden("small"), &img).unwrap();
    let before: Vec<Vec<u8>> = ["plain", "wider", "wrong", "small"]
        .iter()
        .map(|n| std::fs::read(golden(n)).unwrap())
        .collect();

    let junit = dir.join("junit.xml");
    let (code, out, err) = check(&[s, "--report", r, "--junit", path_str(&junit)], &[]);
    assert_eq!(code, 1, "{out}{err}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert_eq!(junit_failing(&xml), ["small", "wrong"], "{xml}");
    let res = results(&report);
    let (o, m) = outcome(&res, "small");
    assert_eq!(o, "fail");
    assert!(
        m.contains("pixels over FLIP") && !m.contains("mean FLIP"),
        "{m}"
    );
    let small = res["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "small")
        .unwrap();
    let mean = small["figures"]["mean_flip"].as_f64().unwrap();
    let over = small["figures"]["pixels_over"].as_u64().unwrap();
    assert!(mean < 0.02 && over >= 300, "mean {mean} pixels over {over}");
    assert_eq!(outcome(&res, "plain").0, "pass");
    // The CSV has a row per case with its outcome and GPU time.
    let csv = std::fs::read_to_string(report.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(csv.lines().any(|l| l.starts_with("wrong,fail,")), "{csv}");
    // The HTML lists the two failures first.
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    let order: Vec<&str> = html
        .split("data-case=\"")
        .skip(1)
        .map(|t| &t[..t.find('"').unwrap()])
        .collect();
    assert_eq!(order, ["small", "wrong", "plain", "wider"]);
    assert!(out.contains("--bless '^(wrong|small)$'"), "{out}");

    // Never under CI=true.
    let (code, _, err) = check(&[s, "--report", r, "--bless"], &[("CI", "true")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("CI=true"), "{err}");
    // Bless: only the failing two change, to exactly the actual images.
    let (code, out, err) = check(&[s, "--report", r, "--bless"], &[]);
    assert_eq!(code, 0, "{out}{err}");
    let after: Vec<Vec<u8>> = ["plain", "wider", "wrong", "small"]
        .iter()
        .map(|n| std::fs::read(golden(n)).unwrap())
        .collect();
    assert_eq!(after[0], before[0]);
    assert_eq!(after[1], before[1]);
    assert_ne!(after[2], before[2]);
    assert_ne!(after[3], before[3]);
    assert_eq!(
        after[3],
        std::fs::read(report.join("images/small-actual.png")).unwrap()
    );
    let (code, out, err) = check(&[s, "--report", r], &[]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn crash_validation_skip_flake_and_known_failures_are_kept_apart() {
    let dir = fresh("outcomes");
    write(&dir.join("flat.toml"), FLAT);
    write(&dir.join("malformed.toml"), "[output\nwidth = 3\n");
    for n in ["flat", "flaky", "val", "known", "badkey", "panics", "quits"] {
        flat_golden(&dir.join(format!("golden/{n}.png")));
    }
    write(&dir.join("known-lp.txt"), "# fails on purpose\nknown\n");
    write(
        &dir.join("suite.toml"),
        r#"
[suite]
reruns = 2
known_failures = { "*" = "known-lp.txt" }
[[case]]
name = "flat"
scene = "flat.toml"
[[case]]
name = "malformed"
scene = "malformed.toml"
[[case]]
name = "badkey"
scene = "flat.toml"
set = ["output.samples=0"]
[[case]]
name = "elsewhere"
scene = "flat.toml"
[case.expect."no-such-gpu*"]
max_mean_flip = 0.0
[[case]]
name = "val"
scene = "flat.toml"
[[case]]
name = "flaky"
scene = "flat.toml"
[[case]]
name = "panics"
scene = "flat.toml"
[[case]]
name = "quits"
scene = "flat.toml"
[[case]]
name = "known"
scene = "flat.toml"
set = ["output.background=[0.9, 0.1, 0.1]"]
"#,
    );
    let report = dir.join("report");
    let junit = dir.join("j.xml");
    let (code, out, err) = check(
        &[
            path_str(&dir.join("suite.toml")),
            "--report",
            path_str(&report),
            "--junit",
            path_str(&junit),
        ],
        &[(
            "SPECULA_CHECK_INJECT",
            "val:validation,flaky:panic-once,panics:panic,quits:exit",
        )],
    );
    assert_eq!(code, 1, "{out}{err}");
    let r = results(&report);
    assert_eq!(outcome(&r, "flat").0, "pass");
    // A scene that does not load is the case's input error, not a crash (issue 25).
    let (o, m) = outcome(&r, "malformed");
    assert_eq!(o, "error");
    assert!(
        m.contains("malformed.toml:1:8"),
        "the scene's error line: {m}"
    );
    let (o, m) = outcome(&r, "badkey");
    assert_eq!(o, "error");
    assert!(
        m.contains("flat.toml") && m.contains("output.samples"),
        "{m}"
    );
    let (o, m) = outcome(&r, "elsewhere");
    assert_eq!(o, "skip");
    assert!(m.contains("no expectation for this device"), "{m}");
    let (o, m) = outcome(&r, "val");
    assert_eq!(o, "validation");
    assert!(m.contains("[injected]"), "{m}");
    let (o, m) = outcome(&r, "flaky");
    assert_eq!(o, "flake");
    assert!(
        m.contains("crash on attempt 1, then passed on rerun 1"),
        "{m}"
    );
    let (o, m) = outcome(&r, "panics");
    assert_eq!(o, "crash");
    // The binary's panic hook says a panic in one line (issue 12).
    assert!(
        m.contains("internal error (a bug)") && m.contains("injected panic"),
        "{m}"
    );
    let (o, m) = outcome(&r, "quits");
    assert_eq!(o, "crash");
    assert!(
        m.contains("injected failure") && m.contains("exit status 1"),
        "{m}"
    );
    let (o, m) = outcome(&r, "known");
    assert_eq!(o, "fail");
    assert!(m.starts_with("expected failure"), "{m}");
    // Reruns: the crashing ones ran three times, the flake twice.
    let attempts = |n: &str| {
        r["cases"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == n)
            .unwrap()["attempts"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(
        (attempts("panics"), attempts("flaky"), attempts("flat")),
        (3, 2, 1)
    );
    // An input error is not rerun.
    assert_eq!((attempts("malformed"), attempts("badkey")), (1, 1));
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert_eq!(
        junit_failing(&xml),
        ["badkey", "malformed", "panics", "quits", "val"],
        "{xml}"
    );
    // Without the unexpected ones the run is clean: the flake and the known failure pass.
    let (code, out, err) = check(
        &[
            path_str(&dir.join("suite.toml")),
            "--report",
            path_str(&report),
            "--filter",
            "^(flat|flaky|known|elsewhere)$",
        ],
        &[("SPECULA_CHECK_INJECT", "flaky:panic-once")],
    );
    assert_eq!(code, 0, "{out}{err}");
    // A listed case that passes is unexpected.
    write(&dir.join("known-lp.txt"), "flat\n");
    let (code, out, _) = check(
        &[
            path_str(&dir.join("suite.toml")),
            "--report",
            path_str(&report),
            "--filter",
            "^flat$",
        ],
        &[],
    );
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("unexpected pass"), "{out}");
}

/// FNV-1a 64 of bytes, written out here from its definition.
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
    }
    h
}

#[test]
fn hash_expectations_and_shards_merge_into_one_report() {
    let dir = fresh("shards");
    write(&dir.join("flat.toml"), FLAT);
    // The background's sRGB 8-bit value, opaque, in every pixel: the 8-bit output exactly.
    let px = [
        image_io::linear_to_srgb8(0.2),
        image_io::linear_to_srgb8(0.4),
        image_io::linear_to_srgb8(0.6),
        255,
    ];
    let bytes: Vec<u8> = (0..64 * 36).flat_map(|_| px).collect();
    let hash = format!("fnv1a64:{:016x}", fnv1a64(&bytes));
    let mut suite = String::new();
    for i in 0..5 {
        flat_golden(&dir.join(format!("golden/c{i}.png")));
        suite += &format!("[[case]]\nname = \"c{i}\"\nscene = \"flat.toml\"\n");
    }
    suite += &format!("[[case]]\nname = \"hashed\"\nscene = \"flat.toml\"\nhash = \"{hash}\"\n");
    suite += "[[case]]\nname = \"hash-wrong\"\nscene = \"flat.toml\"\nhash = \"fnv1a64:0000000000000000\"\n";
    write(&dir.join("suite.toml"), &suite);
    let s = dir.join("suite.toml");
    let (a, b, m) = (dir.join("a"), dir.join("b"), dir.join("merged"));
    let (code1, out1, err1) = check(
        &[path_str(&s), "--shard", "1/2", "--report", path_str(&a)],
        &[],
    );
    let (code2, out2, err2) = check(
        &[path_str(&s), "--shard", "2/2", "--report", path_str(&b)],
        &[],
    );
    // c0 c2 c4 hash-wrong | c1 c3 hashed
    assert_eq!(code1, 1, "{out1}{err1}");
    assert_eq!(code2, 0, "{out2}{err2}");
    let names = |d: &Path| -> Vec<String> {
        results(d)["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["name"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names(&a), ["c0", "c2", "c4", "hash-wrong"]);
    assert_eq!(names(&b), ["c1", "c3", "hashed"]);
    assert_eq!(outcome(&results(&b), "hashed").0, "pass");
    let (o, msg) = outcome(&results(&a), "hash-wrong");
    assert_eq!(o, "fail");
    assert!(msg.contains(&format!("hash {hash} != expected")), "{msg}");

    let junit = dir.join("merged.xml");
    let (code, out, err) = check(
        &[
            "--merge",
            path_str(&a),
            path_str(&b),
            "--report",
            path_str(&m),
            "--junit",
            path_str(&junit),
        ],
        &[],
    );
    assert_eq!(code, 1, "{out}{err}");
    assert_eq!(names(&m).len(), 7);
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert_eq!(xml.matches("<testcase ").count(), 7);
    assert_eq!(junit_failing(&xml), ["hash-wrong"]);
    let csv = std::fs::read_to_string(m.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 8);
    let html = std::fs::read_to_string(m.join("index.html")).unwrap();
    assert!(html.contains("data-case=\"c3\"") && html.contains("data-case=\"c0\""));
    assert!(m.join("images/c3-actual.png").exists() && m.join("images/c0-flip.png").exists());
    // The same shard twice is refused.
    let (code, _, err) = check(
        &[
            "--merge",
            path_str(&a),
            path_str(&a),
            "--report",
            path_str(&m),
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
}

#[test]
fn bad_suites_and_arguments_exit_2_with_one_line() {
    let dir = fresh("bad");
    write(&dir.join("flat.toml"), FLAT);
    let cases = [
        (
            "unknown-key",
            "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\nsamples = 4\n",
            "unknown-key.toml:4:1",
            "samples",
        ),
        (
            "bad-limit",
            "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\npercentile = \"99\"\n",
            "bad-limit.toml:4:14",
            "case[0].percentile",
        ),
        ("syntax", "[[case]\n", "syntax.toml:1:", ""),
        (
            "bad-delta",
            "[defaults]\ndelta = 2.0\n",
            "bad-delta.toml:2:9",
            "defaults.delta",
        ),
    ];
    for (name, toml, at, key) in cases {
        let p = dir.join(format!("{name}.toml"));
        write(&p, toml);
        let (code, out, err) = check(&[path_str(&p), "--report", path_str(&dir.join("r"))], &[]);
        assert_eq!(code, 2, "{name}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(at) && err.contains(key), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let good = dir.join("good.toml");
    write(&good, "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\n");
    for (args, what) in [
        (vec!["--filter", "(unclosed"], "--filter"),
        (vec!["--shard", "3/2"], "--shard"),
        (vec!["--jobs", "0"], "--jobs"),
    ] {
        let mut a = vec![path_str(&good)];
        a.extend(args);
        let (code, _, err) = check(&a, &[]);
        assert_eq!(code, 2, "{what}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{what}: {err}");
        assert!(err.contains(what), "{err}");
    }
    let (code, _, err) = check(&[path_str(&dir.join("absent.toml"))], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("absent.toml"), "{err}");
    // A known-failures file naming a case the suite does not have.
    write(&dir.join("kf.txt"), "a\nnot-a-case\n");
    let kf = dir.join("kf.toml");
    write(&kf, "[suite]\nknown_failures = { \"*\" = \"kf.txt\" }\n[[case]]\nname = \"a\"\nscene = \"flat.toml\"\n");
    let (code, _, err) = check(&[path_str(&kf), "--report", path_str(&dir.join("r"))], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("kf.txt:2") && err.contains("not-a-case"),
        "{err}"
    );
}

/// A 320x180 image and a copy with a w x h yellow block at (150, 80).
fn block_pair(dir: &Path, w: usize, h: usize) -> (PathBuf, PathBuf) {
    let mut a = Rgba32f::filled(320, 180, [0.2, 0.3, 0.4, 1.0]);
    for (i, p) in a.pixels.iter_mut().enumerate() {
        // A gentle ramp so the image is not flat.
        p[0] = 0.1 + 0.3 * (i % 320) as f32 / 320.0;
    }
    let mut b = a.clone();
    for y in 80..80 + h {
        for x in 150..150 + w {
            b.pixels[y * 320 + x] = [1.0, 1.0, 0.0, 1.0];
        }
    }
    let (pa, pb) = (dir.join("a.png"), dir.join("b.png"));
    image_io::save_png_srgb(&pa, &a).unwrap();
    image_io::save_png_srgb(&pb, &b).unwrap();
    (pa, pb)
}

#[test]
fn diff_percentile_fails_a_small_local_change_that_the_mean_lets_through() {
    let dir = fresh("diff");
    let (a, b) = block_pair(&dir, 25, 24); // 600 pixels, about 1% of the image
    let (a, b) = (path_str(&a).to_string(), path_str(&b).to_string());
    let diff = |extra: &[&str]| {
        let mut args = vec!["diff", &a, &b];
        args.extend_from_slice(extra);
        specula(&args, &[])
    };
    let (code, out, err) = diff(&["--max-flip", "0.02"]);
    assert_eq!(code, 0, "the mean lets it through: {out}{err}");
    let (code, out, _) = diff(&["--max-flip", "0.02", "--percentile", "99:0.1"]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("p99") && out.contains("over the limit: p99 FLIP"),
        "{out}"
    );
    let (code, out, _) = diff(&["--max-pixels", "300"]);
    assert_eq!(code, 1, "{out}");
    let (code, out, _) = diff(&["--max-pixels", "5%"]);
    assert_eq!(code, 0, "{out}");
    // Cropped to the left half, away from the block: nothing differs.
    let (code, out, _) = diff(&["--percentile", "99:0.1", "--crop", "0,0,100,180"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("flip 0.000000"), "{out}");
    // Cropped to the block's neighbourhood: the mean sees it too.
    let (code, out, _) = diff(&["--max-flip", "0.02", "--crop", "140x44+140+70"]);
    assert_eq!(code, 1, "{out}");
    for (bad, what) in [
        (vec!["--crop", "300,0,100,10"], "does not fit"),
        (vec!["--percentile", "99"], "P:T"),
        (vec!["--max-pixels", "lots"], "pixel count"),
    ] {
        let (code, _, err) = diff(&bad);
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(err.contains(what), "{err}");
    }
}

/// Chromium, when installed (scripts/setup.sh installs Debian's package).
fn chromium() -> Option<PathBuf> {
    for p in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if Path::new(p).exists() {
            return Some(PathBuf::from(p));
        }
    }
    eprintln!("skipped: chromium not found at /usr/bin/chromium (scripts/setup.sh installs it)");
    None
}

fn chromium_run(bin: &Path, profile: &Path, args: &[&str]) -> std::process::Output {
    let mut cmd = std::process::Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--virtual-time-budget=5000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(args);
    cmd.output().expect("run chromium")
}

#[test]
fn html_report_loads_in_chromium_with_the_failure_first_and_its_images() {
    let Some(bin) = chromium() else { return };
    let dir = fresh("html");
    write(&dir.join("flat.toml"), FLAT);
    write(&dir.join("sphere.toml"), SPHERE);
    flat_golden(&dir.join("golden/a-flat.png"));
    // z-wrong's golden is the flat image: a size mismatch would hide the images, so give it
    // a golden of the right size but the wrong content.
    std::fs::create_dir_all(dir.join("golden")).unwrap();
    image_io::save_png_srgb(
        &dir.join("golden/z-wrong.png"),
        &Rgba32f::filled(320, 180, [0.1, 0.1, 0.15, 1.0]),
    )
    .unwrap();
    write(
        &dir.join("suite.toml"),
        "[[case]]\nname = \"a-flat\"\nscene = \"flat.toml\"\n[[case]]\nname = \"z-wrong\"\nscene = \"sphere.toml\"\n",
    );
    let report = dir.join("report");
    let (code, out, err) = check(
        &[
            path_str(&dir.join("suite.toml")),
            "--report",
            path_str(&report),
        ],
        &[],
    );
    assert_eq!(code, 1, "{out}{err}");
    let url = format!("file://{}", report.join("index.html").display());
    let profile = dir.join("profile");
    let o = chromium_run(&bin, &profile, &["--dump-dom", &url]);
    let dom = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The load handler counted the images: 3 for the failing case (actual, golden, FLIP),
    // 3 for the passing one, none broken.
    assert!(
        dom.contains("data-images-loaded=\"6\"") && dom.contains("data-images-broken=\"0\""),
        "{}",
        &dom[..dom.len().min(600)]
    );
    let first = dom.find("data-case=\"").expect("cases in the DOM");
    assert!(
        dom[first..].starts_with("data-case=\"z-wrong\""),
        "failing case first"
    );
    // A screenshot to look at (target/test-out/check/html/report.png).
    let shot = dir.join("report.png");
    let o = chromium_run(
        &bin,
        &profile,
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=1280,900",
            &url,
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image_io::load_linear(&shot).unwrap();
    assert_eq!((img.width, img.height), (1280, 900));
}

#[test]
fn bless_on_another_device_writes_that_devices_own_golden() {
    let dir = fresh("own-golden");
    write(&dir.join("flat.toml"), FLAT);
    flat_golden(&dir.join("golden/x.png"));
    // The default goldens belong to another device; here the background differs from it.
    write(
        &dir.join("suite.toml"),
        "[suite]\ndefault_device = \"no-such-gpu*\"\n[[case]]\nname = \"x\"\nscene = \"flat.toml\"\nset = [\"output.background=[0.6, 0.4, 0.2]\"]\n",
    );
    let s = dir.join("suite.toml");
    let report = dir.join("report");
    let r = path_str(&report);
    let default_bytes = std::fs::read(dir.join("golden/x.png")).unwrap();
    let (code, out, _) = check(&[path_str(&s), "--report", r], &[]);
    assert_eq!(code, 1, "{out}");
    let (code, out, err) = check(&[path_str(&s), "--report", r, "--bless", "^x$"], &[]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        std::fs::read(dir.join("golden/x.png")).unwrap(),
        default_bytes
    );
    let own: Vec<PathBuf> = std::fs::read_dir(dir.join("golden"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(own.len(), 1, "one directory for this device: {own:?}");
    assert!(own[0].join("x.png").exists());
    // The device's own golden is used from now on; the default one is left as it was.
    let (code, out, err) = check(&[path_str(&s), "--report", r], &[]);
    assert_eq!(code, 0, "{out}{err}");
    let res = results(&report);
    let entry = res["cases"][0]["entry"].as_str().unwrap();
    assert!(entry.ends_with("(own golden)"), "{entry}");
}

#[test]
fn a_case_past_the_timeout_is_a_crash_and_the_others_still_run() {
    let dir = fresh("timeout");
    write(&dir.join("flat.toml"), FLAT);
    flat_golden(&dir.join("golden/ok.png"));
    write(
        &dir.join("suite.toml"),
        "[suite]\ntimeout = 3\nreruns = 0\n[[case]]\nname = \"stuck\"\nscene = \"flat.toml\"\n[[case]]\nname = \"ok\"\nscene = \"flat.toml\"\n",
    );
    let report = dir.join("report");
    let t = std::time::Instant::now();
    let (code, out, err) = check(
        &[
            path_str(&dir.join("suite.toml")),
            "--report",
            path_str(&report),
            "--jobs",
            "2",
        ],
        &[("SPECULA_CHECK_INJECT", "stuck:hang")],
    );
    assert_eq!(code, 1, "{out}{err}");
    assert!(t.elapsed().as_secs() < 60, "the hung child was killed");
    let r = results(&report);
    let (o, m) = outcome(&r, "stuck");
    assert_eq!((o.as_str(), m.as_str()), ("crash", "timed out after 3 s"));
    assert_eq!(outcome(&r, "ok").0, "pass");
}

/// A case whose scene cannot load (missing, a FIFO read through `set`, an override the
/// scene refuses) is `error`: run once, not rerun, unexpected (exit 1) unless it is a known
/// failure, `<error type="error">` in JUnit; nothing waits on the FIFO (issue 25 item 6,
/// issue 29's trust rule for a case's scene when it has `set`).
#[test]
fn a_case_whose_scene_cannot_load_is_an_error_not_a_crash() {
    let dir = fresh("input-error");
    write(&dir.join("flat.toml"), FLAT);
    flat_golden(&dir.join("golden/ok.png"));
    let fifo = dir.join("fifo.toml");
    let c = std::ffi::CString::new(path_str(&fifo)).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    write(&dir.join("known.txt"), "");
    let suite = dir.join("suite.toml");
    write(
        &suite,
        r#"
[suite]
reruns = 2
timeout = 30
known_failures = { "*" = "known.txt" }
[[case]]
name = "ok"
scene = "flat.toml"
[[case]]
name = "missing"
scene = "no-such-scene.toml"
[[case]]
name = "fifo"
scene = "fifo.toml"
set = ["output.width=32"]
[[case]]
name = "zero"
scene = "flat.toml"
set = ["output.samples=0"]
"#,
    );
    let report = dir.join("report");
    let junit = dir.join("j.xml");
    let t = std::time::Instant::now();
    let args = [
        path_str(&suite),
        "--report",
        path_str(&report),
        "--junit",
        path_str(&junit),
    ];
    let (code, out, err) = check(&args, &[]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(t.elapsed().as_secs() < 25, "the FIFO was waited on");
    let r = results(&report);
    assert_eq!(outcome(&r, "ok").0, "pass");
    for (name, needle) in [
        ("missing", "no-such-scene.toml"),
        ("fifo", "FIFO"),
        ("zero", "output.samples"),
    ] {
        let (o, m) = outcome(&r, name);
        assert_eq!(o, "error", "{name}: {m}");
        assert!(m.contains(needle), "{name}: {m}");
        let c = r["cases"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap();
        assert_eq!(c["attempts"], 1, "{name} was rerun");
    }
    assert!(out.contains("3 error"), "{out}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert_eq!(junit_failing(&xml), ["fifo", "missing", "zero"], "{xml}");
    assert!(xml.contains("<error type=\"error\""), "{xml}");
    // Known, they are expected: the run is clean.
    write(&dir.join("known.txt"), "missing\nfifo\nzero\n");
    let (code, out, err) = check(&args, &[]);
    assert_eq!(code, 0, "{out}{err}");
}

/// Two cases that would write the same golden on this device are a suite error: exit 2,
/// one line naming both, before any case runs (the second bless replaced the first's).
#[test]
fn two_cases_writing_one_golden_are_a_suite_error() {
    let dir = fresh("shared-golden");
    write(&dir.join("flat.toml"), FLAT);
    let suite = dir.join("suite.toml");
    let report = dir.join("report");
    for text in [
        "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\ngolden = \"x.png\"\n[[case]]\nname = \"b\"\nscene = \"flat.toml\"\ngolden = \"./x.png\"\n",
        // b's default golden is a.png.
        "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\n[[case]]\nname = \"b\"\nscene = \"flat.toml\"\n[case.expect.\"*\"]\ngolden = \"a.png\"\n",
    ] {
        write(&suite, text);
        let (code, out, err) = check(
            &[path_str(&suite), "--bless", "--report", path_str(&report)],
            &[],
        );
        assert_eq!(code, 2, "{out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("cases \"a\" and \"b\" both write the golden"),
            "{err}"
        );
        assert!(!dir.join("golden").exists(), "something was blessed");
    }
    // A golden per case (even one device's entry beside another's default) is fine.
    write(
        &suite,
        "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\n[[case]]\nname = \"b\"\nscene = \"flat.toml\"\n[case.expect.\"no-such-gpu*\"]\ngolden = \"a.png\"\n[case.expect.\"*\"]\ngolden = \"b2.png\"\n",
    );
    let (code, out, err) = check(
        &[path_str(&suite), "--bless", "--report", path_str(&report)],
        &[],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(dir.join("golden/a.png").is_file() && dir.join("golden/b2.png").is_file());
}

/// The processes whose parent is `pid` (from /proc/*/stat).
fn children_of(pid: u32) -> Vec<u32> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so split after its ')'.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.get(1).and_then(|p| p.parse::<u32>().ok()) == Some(pid) {
            if let Ok(c) = e.file_name().to_string_lossy().parse() {
                v.push(c);
            }
        }
    }
    v
}

/// Whether process `pid` is still alive (not gone, not a zombie).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .map(|(_, r)| r.split_whitespace().next() != Some("Z"))
        })
        .unwrap_or(false)
}

/// SIGTERM, SIGINT or SIGHUP to `check` ends its running cases too: a hung case (its own
/// device, a timeout of 600 s) was orphaned and kept running (issue 29).
#[test]
fn a_signal_to_check_ends_its_cases() {
    for sig in [libc::SIGTERM, libc::SIGINT, libc::SIGHUP] {
        let dir = fresh(&format!("signal-{sig}"));
        write(&dir.join("flat.toml"), FLAT);
        write(
            &dir.join("suite.toml"),
            "[[case]]\nname = \"stuck\"\nscene = \"flat.toml\"\n",
        );
        let mut parent = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
            .arg("check")
            .arg(dir.join("suite.toml"))
            .arg("--report")
            .arg(dir.join("report"))
            .env_remove("CI")
            .env("SPECULA_CHECK_INJECT", "stuck:hang")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let t = std::time::Instant::now();
        let child = loop {
            if let Some(c) = children_of(parent.id()).first() {
                break *c;
            }
            assert!(t.elapsed().as_secs() < 60, "no case started");
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        // Let the case reach its hang (past its own start-up).
        std::thread::sleep(std::time::Duration::from_millis(500));
        unsafe { libc::kill(parent.id() as i32, sig) };
        let status = parent.wait().unwrap();
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(sig), "{status:?}");
        let t = std::time::Instant::now();
        while alive(child) && t.elapsed().as_secs() < 10 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let left = alive(child);
        if left {
            unsafe { libc::kill(child as i32, libc::SIGKILL) };
        }
        assert!(!left, "signal {sig}: case {child} outlived check");
    }
}

/// A glTF file is a case's scene like a scene file, with or without `set`: the case's
/// overrides go through the scene loader's one override path (a `set` once made `check` read
/// the binary file as scene text: "not UTF-8").
#[test]
fn a_gltf_case_with_set_renders_and_blesses() {
    let Some(data) = data_dir() else { return };
    let model = data.join("gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb");
    if !model.is_file() {
        eprintln!("skipped: {} not found", model.display());
        return;
    }
    let dir = fresh("gltf-case");
    let suite = dir.join("suite.toml");
    let report = dir.join("report");
    write(
        &suite,
        &format!(
            "[[case]]\nname = \"box\"\nscene = {:?}\nset = [\"output.width=48\", \"output.height=32\"]\n\
             [[case]]\nname = \"box-plain\"\nscene = {:?}\n",
            path_str(&model),
            path_str(&model)
        ),
    );
    let (code, out, err) = check(
        &[path_str(&suite), "--bless", "--report", path_str(&report)],
        &[],
    );
    assert_eq!(code, 0, "{out}{err}");
    let golden = image_io::load_linear(&dir.join("golden/box.png")).unwrap();
    assert_eq!(
        (golden.width, golden.height),
        (48, 32),
        "the case's set sized it"
    );
    let (code, out, err) = check(&[path_str(&suite), "--report", path_str(&report)], &[]);
    assert_eq!(code, 0, "{out}{err}");
    let r = results(&report);
    assert_eq!(outcome(&r, "box").0, "pass", "{r}");
    assert_eq!(outcome(&r, "box-plain").0, "pass", "{r}");
}
