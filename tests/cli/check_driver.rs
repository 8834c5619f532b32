//! `[suite] require`: a suite pinned to a driver and version runs where the driver meets
//! it and is refused (one line, exit 2, no case run) where it does not, unless
//! `--any-driver` says to run anyway.

use crate::check::{check, fresh, outcome, results, write, FLAT};
use crate::common::*;

#[test]
fn a_suite_runs_on_the_driver_it_requires_and_is_refused_elsewhere() {
    let dir = fresh("driver");
    write(&dir.join("flat.toml"), FLAT);
    // First what this machine's driver is, from a run that requires nothing.
    let free = dir.join("free.toml");
    write(
        &free,
        "[[case]]\nname = \"a\"\nscene = \"flat.toml\"\nhash = \"fnv1a64:0000000000000000\"\n",
    );
    let r0 = dir.join("r0");
    let (code, out, err) = check(&[path_str(&free), "--report", path_str(&r0)], &[]);
    assert_eq!(code, 1, "{out}{err}");
    let driver = results(&r0)["driver"].as_str().unwrap().to_string();
    let name = driver.split_whitespace().next().unwrap().to_string();
    let version = specula::check::suite::driver_version(&driver)
        .map(|v| specula::check::suite::version_text(&v))
        .unwrap_or_else(|| panic!("no version in the driver string {driver:?}"));
    let suite = |req: &str| {
        format!("[suite]\nrequire = {req}\n[[case]]\nname = \"a\"\nscene = \"flat.toml\"\nhash = \"fnv1a64:0000000000000000\"\n")
    };
    // Met: the driver by name and its exact version (and a range around it).
    let met = dir.join("met.toml");
    write(
        &met,
        &suite(&format!(
            "{{ driver = \"{name}\", version = \">= {version}, <= {version}\" }}"
        )),
    );
    let r1 = dir.join("r1");
    let (code, out, err) = check(&[path_str(&met), "--report", path_str(&r1)], &[]);
    // The case ran (and failed its deliberately wrong hash): exit 1, not 2.
    assert_eq!(code, 1, "{out}{err}");
    assert_eq!(outcome(&results(&r1), "a").0, "fail");
    // Not met: a newer version, and another driver. One line, exit 2, no report written.
    for (what, req) in [
        (
            "version",
            format!("{{ driver = \"{name}\", version = \"> {version}\" }}"),
        ),
        ("driver", "{ driver = \"no-such-driver\" }".to_string()),
    ] {
        let p = dir.join(format!("unmet-{what}.toml"));
        write(&p, &suite(&req));
        let r = dir.join(format!("r-{what}"));
        let (code, out, err) = check(&[path_str(&p), "--report", path_str(&r)], &[]);
        assert_eq!(code, 2, "{what}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{what}: {err}");
        assert!(
            err.contains("suite.require") && err.contains("--any-driver"),
            "{what}: {err}"
        );
        if what == "version" {
            assert!(err.contains(&format!("version {version}")), "{err}");
        }
        assert!(!r.join("results.json").exists(), "{what}: a case ran");
        // --any-driver runs it anyway, saying so.
        let (code, out, err) = check(
            &[path_str(&p), "--report", path_str(&r), "--any-driver"],
            &[],
        );
        assert_eq!(code, 1, "{what}: {out}{err}");
        assert!(err.contains("--any-driver:"), "{err}");
        assert_eq!(outcome(&results(&r), "a").0, "fail");
    }
}
