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
    let recorded = all.join("results.json");

    // GitLab: CI_NODE_INDEX 1..3 of CI_NODE_TOTAL 3, balanced by the run above.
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
        assert!(code <= 1, "{out}{err}");
        let shard = results(&r)["shard"].as_str().unwrap().to_string();
        assert_eq!(shard, format!("{k}/3 (auto), balanced"));
        shards.push(r);
    }
    // Each case in exactly one shard, and the split is what --balance computes from the
    // durations the first run recorded.
    let names: Vec<Vec<String>> = shards
        .iter()
        .map(|r| verdicts(r).into_keys().collect())
        .collect();
    let mut every: Vec<&String> = names.iter().flatten().collect();
    every.sort();
    every.dedup();
    assert_eq!(every.len(), 7, "{names:?}");
    assert_eq!(names.iter().map(Vec::len).sum::<usize>(), 7, "{names:?}");
    let durations: std::collections::HashMap<String, f64> = results(&all)["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["wall_s"].as_f64().unwrap(),
            )
        })
        .collect();
    let order: Vec<String> = (0..6)
        .map(|i| format!("c{i}"))
        .chain(["long".to_string()])
        .collect();
    let refs: Vec<&str> = order.iter().map(String::as_str).collect();
    let to = specula::check::balance(&refs, &durations, 3);
    for (k, got) in names.iter().enumerate() {
        let mut expect: Vec<String> = refs
            .iter()
            .zip(&to)
            .filter(|(_, s)| **s == k)
            .map(|(n, _)| n.to_string())
            .collect();
        expect.sort();
        assert_eq!(got, &expect, "shard {}", k + 1);
    }
    // The longest case the first run recorded is alone in its shard: with 7 cases in 3
    // shards it takes the first, and the others fill the two lighter ones.
    let longest = durations
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap()
        .0
        .clone();
    let slowest_shard = names.iter().find(|n| n.contains(&longest)).unwrap();
    let rest: f64 = durations.values().sum::<f64>() - durations[&longest];
    if durations[&longest] > rest / 2.0 {
        assert_eq!(
            slowest_shard,
            &vec![longest.clone()],
            "{names:?} {durations:?}"
        );
    }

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
