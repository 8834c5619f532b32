//! What `check` refuses before any case runs: output paths it could not write at the end
//! (`--report`, `--junit`, `--csv`, for a run and a merge), and case names too long to
//! name files or with control characters.

use crate::check::{check, fresh, write, FLAT};
use crate::common::*;

#[test]
fn unwritable_outputs_and_bad_case_names_are_refused_before_any_case_runs() {
    let dir = fresh("outputs");
    write(&dir.join("flat.toml"), FLAT);
    let s = dir.join("suite.toml");
    // A case that would hang for an hour: reaching it means the check came too late.
    write(
        &s,
        "[suite]\ntimeout = 30\n[[case]]\nname = \"a\"\nscene = \"flat.toml\"\n",
    );
    let hang = [("SPECULA_CHECK_INJECT", "a:hang")];
    let report = dir.join("report");
    let file = dir.join("a-file");
    write(&file, "x");
    let missing = dir.join("no-such-dir/junit.xml");
    for (args, what) in [
        (vec!["--junit", path_str(&missing)], "--junit"),
        (vec!["--csv", path_str(&dir)], "--csv"),
        (
            vec!["--csv", path_str(&dir.join("no-such-dir/x.csv"))],
            "--csv",
        ),
    ] {
        let mut a = vec![path_str(&s), "--report", path_str(&report)];
        a.extend(args.iter().copied());
        let t = std::time::Instant::now();
        let (code, out, err) = check(&a, &hang);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(what), "{err}");
        assert!(t.elapsed().as_secs() < 60, "{args:?}: a case ran first");
    }
    // A report "directory" that is a file.
    let (code, out, err) = check(&[path_str(&s), "--report", path_str(&file)], &hang);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("--report"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // The same for a merge (of a result with no cases).
    let shard = dir.join("shard");
    write(
        &shard.join("results.json"),
        r#"{"suite":"s","suite_path":"s.toml","device":"d","driver":"dr","jobs":1,"shard":null,"wall_s":0.0,"cases":[],"bless_command":null}"#,
    );
    for args in [
        vec!["--report", path_str(&file)],
        vec!["--report", path_str(&report), "--junit", path_str(&missing)],
    ] {
        let mut a = vec!["--merge", path_str(&shard)];
        a.extend(args.iter().copied());
        let (code, out, err) = check(&a, &[]);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(args[args.len() - 2]), "{err}");
    }
    // A case name of 201 characters, or with a control character: refused at parse, naming
    // case[i].name.
    for (name, want) in [
        ("n".repeat(201), "201 characters"),
        ("a\\u0001b".to_string(), "use letters"),
    ] {
        let p = dir.join("names.toml");
        write(
            &p,
            &format!(
                "[[case]]\nname = \"ok\"\nscene = \"flat.toml\"\n[[case]]\nname = \"{name}\"\nscene = \"flat.toml\"\n"
            ),
        );
        let (code, out, err) = check(&[path_str(&p), "--report", path_str(&report)], &hang);
        assert_eq!(code, 2, "{out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains("case[1].name") && err.contains(want), "{err}");
    }
}
