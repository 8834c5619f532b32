//! `specula bench` across machines and runs: the machine each JSON records, a baseline from
//! another machine (a warning, or with `--strict` a refusal), `--versus` a copy of the same
//! scene (within noise on every row), and `--history` (runs kept per revision, the trend, a
//! lasting change flagged where the history has one).

use crate::common;
use common::*;
use serde_json::Value;
use std::path::Path;

const FOG: &str = "scenes/fog-linear.toml";

fn json_of(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The JSON names the machine; a baseline whose machine or driver differs warns in one line
/// naming what differs, and `--strict` refuses it (one line, exit 2) before measuring.
#[test]
fn bench_records_the_machine_and_a_baseline_from_another_is_named() {
    let dir = out_dir("bench_machine");
    let json = dir.join("run.json");
    let small = ["--width", "64", "--height", "36", "--frames", "2"];
    let mut args = vec!["bench", FOG, "--json", path_str(&json)];
    args.extend_from_slice(&small);
    let (code, _, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    let v = json_of(&json);
    let m = &v["machine"];
    assert!(m["cores"].as_u64().is_some_and(|n| n >= 1), "{m}");
    assert_eq!(
        m["cpu"].as_str().map(str::to_string),
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| t.lines().find_map(|l| l
                .strip_prefix("model name")
                .map(|r| r.trim_start_matches([' ', '\t', ':']).trim().to_string()))),
        "{m}"
    );
    for k in ["load_before", "load_after"] {
        let l = m[k].as_array().unwrap_or_else(|| panic!("{k}: {m}"));
        assert_eq!(l.len(), 3, "{m}");
        assert!(
            l.iter().all(|x| x.as_f64().is_some_and(|x| x >= 0.0)),
            "{m}"
        );
    }
    assert_eq!(
        m["kernel"].as_str(),
        Some(
            std::fs::read_to_string("/proc/sys/kernel/osrelease")
                .unwrap()
                .trim()
        )
    );
    // The same run, as if from a machine of 999 cores and another driver.
    let mut other = v.clone();
    other["machine"]["cores"] = 999.into();
    other["driver"] = "Mesa 99.0".into();
    let base = dir.join("other.json");
    std::fs::write(&base, serde_json::to_string(&other).unwrap()).unwrap();
    let mut args = vec!["bench", FOG, "--baseline", path_str(&base)];
    args.extend_from_slice(&small);
    let (code, out, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    let warned: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("another machine"))
        .collect();
    assert_eq!(warned.len(), 1, "{err}");
    assert!(
        warned[0].contains("cores: 999 ->") && warned[0].contains("driver: \"Mesa 99.0\" ->"),
        "{err}"
    );
    assert!(out.contains("against baseline"), "{out}");
    args.push("--strict");
    let (code, out, err) = specula(&args, &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("--strict") && err.contains("--baseline") && err.contains("cores: 999"),
        "{err}"
    );
    assert!(
        !out.contains("gpu total"),
        "measured before refusing: {out}"
    );
    // The run's own JSON as the baseline: the same machine, no warning.
    let mut args = vec!["bench", FOG, "--strict", "--baseline", path_str(&json)];
    args.extend_from_slice(&small);
    let (code, _, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("another machine"), "{err}");
}

/// A scene against a copy of itself: nothing differs but the order, so every row, the CPU's
/// recording included, must be within noise. (With A always first, and with one pair of
/// renderers whose first frames ran in one order, `cpu record` came out 8 to 14% "improved".)
#[test]
fn a_scene_against_a_copy_of_itself_is_within_noise_on_every_row() {
    let dir = out_dir("bench_fair");
    let copy = dir.join("fog-copy.toml");
    std::fs::copy(manifest().join(FOG), &copy).unwrap();
    let (code, out, err) = specula(
        &[
            "bench",
            FOG,
            "--versus",
            path_str(&copy),
            "--frames",
            "40",
            "--json",
            "-",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["frames"], 40);
    let rows = v["comparisons"][0]["rows"].as_array().unwrap();
    assert!(rows.len() >= 5, "{v}");
    for r in rows {
        assert_eq!(
            r["change"]["verdict"], "within_noise",
            "{} against its own copy: {}",
            r["name"], r["change"]
        );
    }
}

/// `--history DIR`: each run is kept under its revision; the trend is printed per pass; a
/// history with a lasting step in one pass flags it at the run where it happened, and leaves
/// the runs of another machine out.
#[test]
fn bench_history_keeps_runs_and_flags_a_lasting_change() {
    let dir = out_dir("bench_history");
    let hist = dir.join("hist");
    let _ = std::fs::remove_dir_all(&hist);
    let run = || {
        specula(
            &[
                "bench",
                FOG,
                "--width",
                "64",
                "--height",
                "36",
                "--frames",
                "3",
                "--history",
                path_str(&hist),
            ],
            &[],
        )
    };
    let (code, out, err) = run();
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("1 run(s) of this scene at 64x36")
            && out.contains("a change-point test needs at least 6 runs"),
        "{out}"
    );
    let files: Vec<_> = std::fs::read_dir(&hist)
        .unwrap()
        .flatten()
        .flat_map(|d| std::fs::read_dir(d.path()).unwrap().flatten())
        .map(|e| e.path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let real = json_of(&files[0]);
    let shade = |v: &Value| -> f64 {
        v["passes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "shade")
            .unwrap()["median_ms"]
            .as_f64()
            .unwrap()
    };
    let level = shade(&real);
    // Older runs, before the real one: eight at a quarter of its shade time, then four at
    // its time; every other pass as it is. The step is at run 9 of the 14 with the next run.
    let fake = hist.join("older-rev");
    std::fs::create_dir_all(&fake).unwrap();
    for i in 0..12 {
        let mut v = real.clone();
        v["timestamp"] = (1000.0 + i as f64).into();
        v["revision"] = format!("older{i}").into();
        let factor = if i < 8 { 0.25 } else { 1.0 } * (1.0 + 0.01 * (i % 3) as f64);
        for p in v["passes"].as_array_mut().unwrap() {
            if p["name"] == "shade" {
                p["median_ms"] = (level * factor).into();
            }
        }
        std::fs::write(
            fake.join(format!("{i}.json")),
            serde_json::to_string(&v).unwrap(),
        )
        .unwrap();
    }
    // Another machine's run, and a file that is no run.
    let mut elsewhere = real.clone();
    elsewhere["machine"]["cores"] = 999.into();
    std::fs::write(fake.join("elsewhere.json"), elsewhere.to_string()).unwrap();
    std::fs::write(fake.join("junk.json"), "{").unwrap();
    let (code, out, err) = run();
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("14 run(s) of this scene")
            && out.contains("(1 from another machine or driver left out)"),
        "{out}"
    );
    let trend = out
        .split("  lasting change")
        .nth(1)
        .unwrap_or_else(|| panic!("no trend table: {out}"));
    let row = trend
        .lines()
        .find(|l| l.starts_with("shade "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(row.contains("from run 9 (revision older8)"), "{row}");
    assert!(
        err.lines()
            .any(|l| l.contains("lasting change") && l.contains("shade +")),
        "{err}"
    );
    assert!(err.contains("junk.json"), "{err}");
    // The flat passes are not flagged: the output pass kept its time in every run. (Its own
    // two real runs may differ by the machine's load; its fake runs are the first's.)
    let output = trend
        .lines()
        .find(|l| l.starts_with("output color"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(output.contains("none (p"), "{output}");
    let kept = std::fs::read_dir(&hist).unwrap().count();
    assert_eq!(kept, 2, "the real runs' revision and the fake one");
    // A history that is a file: one line, exit 2, and the file left as it was.
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let (code, out, err) = specula(&["bench", FOG, "--history", path_str(&file)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--history") && err.contains("a-file"), "{err}");
    assert!(!out.contains("gpu total"), "measured: {out}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
