//! `--shard auto` (GitLab's CI_NODE_INDEX/CI_NODE_TOTAL), `--shard auto/N` (Kubernetes'
//! JOB_COMPLETION_INDEX) and `--balance` (an earlier run's durations): three balanced shards,
//! merged, are the unsharded run.

use crate::check::{check, fresh, results, write, FLAT};
use crate::common::*;
use std::collections::BTreeMap;
use std::path::Path;

/// name -> (outcome, hash) of a report's cases.
fn verdicts(report: &Path) -> BTreeMap<String, (String, String)> {
    results(report)["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                (
                    c["outcome"].as_str().unwrap().to_string(),
                    c["hash"].as_str().unwrap_or("").to_string(),
                ),
            )
        })
        .collect()
}

#[test]
fn three_balanced_shards_merge_into_the_unsharded_result() {
    let dir = fresh("balance");
    write(&dir.join("flat.toml"), FLAT);
    // Seven cases: six flat ones (each a different background, so each a different hash)
    // and one that draws many more samples, the long one. Hashes: every case fails its
    // placeholder hash, the same way sharded or not.
    let mut suite = String::new();
    for i in 0..6 {
        suite += &format!(
            "[[case]]\nname = \"c{i}\"\nscene = \"flat.toml\"\nset = [\"output.background=[0.{i}, 0.5, 0.5]\"]\nhash = \"fnv1a64:000000000000000{i}\"\n"
        );
    }
    suite += "[[case]]\nname = \"long\"\nscene = \"flat.toml\"\nset = [\"output.width=256\", \"output.height=256\", \"output.samples=64\"]\nhash = \"fnv1a64:00000000000000ff\"\n";
    write(&dir.join("suite.toml"), &suite);
    let s = dir.join("suite.toml");
    let all = dir.join("all");
    let (code, out, err) = check(
        &[path_str(&s), "--report", path_str(&all), "--reruns", "0"],
        &[],
    );
    assert_eq!(code, 1, "{out}{err}");
    let want = verdicts(&all);
    assert_eq!(want.len(), 7);
    // The durations of "an earlier run", made up so the split is known by hand: "long"
    // took 10 s, c0..c4 1 s each, and c5 is not in it (a case added since).
    let mut earlier = results(&all);
    let cases: Vec<serde_json::Value> = earlier["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["name"] != "c5")
        .map(|c| {
            let mut c = c.clone();
            c["wall_s"] = serde_json::json!(if c["name"] == "long" { 10.0 } else { 1.0 });
            c
        })
        .collect();
    earlier["cases"] = serde_json::Value::Array(cases);
    let recorded = dir.join("earlier.json");
    write(&recorded, &earlier.to_string());

    // GitLab: CI_NODE_INDEX 1..3 of CI_NODE_TOTAL 3, balanced by that run.
    let mut shards = Vec::new();
    for k in 1..=3 {
        let r = dir.join(format!("shard{k}"));
        let idx = k.to_string();
        let (code, out, err) = check(
            &[
                path_str(&s),
                "--report",
                path_str(&r),
                "--reruns",
                "0",
                "--shard",
                "auto",
                "--balance",
                path_str(&recorded),
            ],
            &[("CI_NODE_INDEX", &idx), ("CI_NODE_TOTAL", "3")],
        );
        assert_eq!(code, 1, "{out}{err}");
        let shard = results(&r)["shard"].as_str().unwrap().to_string();
        assert_eq!(shard, format!("{k}/3 (auto), balanced"));
        shards.push(r);
    }
    // By hand, longest first into the lightest shard (ties: the lower): long -> 1 (10 s);
    // c0 -> 2, c1 -> 3, c2 -> 2, c3 -> 3, c4 -> 2; then c5, unknown, into the shard with the
    // fewest cases: 1. By count the shards would be c0 c3 long | c1 c4 | c2 c5.
    let names: Vec<Vec<String>> = shards
        .iter()
        .map(|r| verdicts(r).into_keys().collect())
        .collect();
    assert_eq!(
        names,
        [
            vec!["c5".to_string(), "long".into()],
            vec!["c0".into(), "c2".into(), "c4".into()],
            vec!["c1".into(), "c3".into()],
        ]
    );

    // Merged, the three are the unsharded run: the same cases, outcomes and hashes.
    let merged = dir.join("merged");
    let mut args = vec!["--merge"];
    args.extend(shards.iter().map(|r| path_str(r)));
    args.extend(["--report", path_str(&merged)]);
    let (code, out, err) = check(&args, &[]);
    assert_eq!(code, 1, "{out}{err}");
    assert_eq!(verdicts(&merged), want);

    // Kubernetes: JOB_COMPLETION_INDEX (0-based) with --shard auto/3 is shard index+1.
    let k8s = dir.join("k8s");
    let (code, out, err) = check(
        &[
            path_str(&s),
            "--report",
            path_str(&k8s),
            "--reruns",
            "0",
            "--shard",
            "auto/3",
        ],
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert!(code <= 1, "{out}{err}");
    // Unbalanced, shard 2/3 by count: cases 1 and 4 of the suite.
    let got: Vec<String> = verdicts(&k8s).into_keys().collect();
    assert_eq!(got, ["c1", "c4"]);

    // Missing or bad variables: one line, exit 2, before any case runs.
    for (shard, env, what) in [
        (
            "auto",
            vec![("CI_NODE_TOTAL", "3")],
            "CI_NODE_INDEX is not set",
        ),
        (
            "auto",
            vec![("CI_NODE_INDEX", "4"), ("CI_NODE_TOTAL", "3")],
            "CI_NODE_INDEX",
        ),
        (
            "auto",
            vec![("CI_NODE_INDEX", "one"), ("CI_NODE_TOTAL", "3")],
            "not a whole number",
        ),
        ("auto/3", vec![], "JOB_COMPLETION_INDEX is not set"),
        (
            "auto/3",
            vec![("JOB_COMPLETION_INDEX", "3")],
            "expected 0 to 2",
        ),
    ] {
        let r = dir.join("bad");
        let (code, out, err) = check(
            &[path_str(&s), "--report", path_str(&r), "--shard", shard],
            &env,
        );
        assert_eq!(code, 2, "{shard} {env:?}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(what), "{shard} {env:?}: {err}");
        assert!(!r.join("results.json").exists());
    }
    // A --balance file that is not a result.
    let (code, _, err) = check(
        &[
            path_str(&s),
            "--shard",
            "1/3",
            "--balance",
            path_str(&s),
            "--report",
            path_str(&dir.join("bad")),
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--balance") && err.contains("not a specula check result"),
        "{err}"
    );
}
