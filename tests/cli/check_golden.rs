//! A golden's provenance (what made it, kept in its PNG text chunks and shown in the
//! report), several accepted references and ignored regions, and `--bless`'s noise floor
//! (a case rendered twice whose image differs from itself is not blessed).

use crate::check::{check, flat_golden, fresh, outcome, results, write, FLAT};
use crate::common::*;
use specula::image_io::{self, Rgba32f};
use std::path::Path;

fn case_json<'a>(r: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no case {name}"))
}

/// The report's provenance line of one case.
fn provenance_html(report: &Path, case: &str) -> String {
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    let at = html
        .find(&format!("data-case=\"{case}\""))
        .unwrap_or_else(|| panic!("no case {case} in the report"));
    let rest = &html[at..];
    let end = rest.find("</div>\n").unwrap();
    let block = &rest[..end];
    let p = block
        .find("golden made by:")
        .unwrap_or_else(|| panic!("{case}: no provenance line in {block}"));
    block[p..p + block[p..].find("</p>").unwrap()].to_string()
}

#[test]
fn blessed_goldens_keep_their_provenance_and_a_nondeterministic_image_is_not_blessed() {
    let dir = fresh("provenance");
    write(&dir.join("flat.toml"), FLAT);
    write(
        &dir.join("suite.toml"),
        "[[case]]\nname = \"new\"\nscene = \"flat.toml\"\n\
         [[case]]\nname = \"old\"\nscene = \"flat.toml\"\n\
         [[case]]\nname = \"noisy\"\nscene = \"flat.toml\"\n",
    );
    // "old" has a golden made before goldens carried provenance: pixels only.
    let old = dir.join("golden/old.png");
    flat_golden(&old);
    let old_bytes = std::fs::read(&old).unwrap();
    assert!(specula::provenance::read(&old).is_empty());
    let s = dir.join("suite.toml");
    let report = dir.join("report");
    let inject = [("SPECULA_CHECK_INJECT", "noisy:nondeterministic")];
    let (code, out, err) = check(
        &[path_str(&s), "--report", path_str(&report), "--bless"],
        &inject,
    );
    // "noisy" stays a missing golden: exit 1.
    assert_eq!(code, 1, "{out}{err}");
    let refusals: Vec<&str> = err.lines().filter(|l| l.contains("not blessed")).collect();
    assert_eq!(refusals.len(), 1, "{err}");
    assert!(
        refusals[0].contains("noisy") && refusals[0].contains("differs from itself"),
        "{err}"
    );
    assert!(!dir.join("golden/noisy.png").exists());
    let res = results(&report);
    assert_eq!(case_json(&res, "noisy")["nondeterministic"], true);
    assert_eq!(case_json(&res, "new")["blessed"], true);
    // The old golden is untouched, bit for bit, and its provenance reads "unknown".
    assert_eq!(std::fs::read(&old).unwrap(), old_bytes);
    assert_eq!(outcome(&res, "old").0, "pass");
    let line = provenance_html(&report, "old");
    assert!(
        line.contains("device <b>unknown</b>") && line.contains("revision unknown"),
        "{line}"
    );
    // The blessed golden says what made it: this device and driver, specula, a revision.
    let p = specula::provenance::read(&dir.join("golden/new.png"));
    assert_eq!(p["device"], res["device"].as_str().unwrap());
    assert_eq!(p["driver"], res["driver"].as_str().unwrap());
    assert!(p["software"].starts_with("specula "), "{p:?}");
    assert!(!p["revision"].is_empty(), "{p:?}");
    assert!(p["sceneFile"].ends_with("flat.toml"), "{p:?}");
    // Its pixels are the analytic background (the provenance is beside them, not in them).
    let want = image_io::load_linear(&old).unwrap();
    assert_eq!(
        image_io::load_linear(&dir.join("golden/new.png"))
            .unwrap()
            .pixels,
        want.pixels
    );
    // The next run compares with it and the report shows where it came from.
    let (code, out, err) = check(&[path_str(&s), "--report", path_str(&report)], &[]);
    assert_eq!(code, 1, "{out}{err}"); // noisy: still missing
    let line = provenance_html(&report, "new");
    let device = res["device"].as_str().unwrap();
    assert!(line.contains(&format!("device <b>{device}</b>")), "{line}");
    assert!(
        line.contains(&format!("revision {}", p["revision"])),
        "{line}"
    );
    // Told, it blesses the nondeterministic image, saying so.
    let (code, out, err) = check(
        &[
            path_str(&s),
            "--report",
            path_str(&report),
            "--bless",
            "^noisy$",
            "--bless-nondeterministic",
        ],
        &inject,
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(err.contains("blessed anyway"), "{err}");
    assert!(dir.join("golden/noisy.png").exists());
    // A deterministic case is blessed with the same second render: no refusal.
    std::fs::remove_file(dir.join("golden/new.png")).unwrap();
    let (code, out, err) = check(
        &[
            path_str(&s),
            "--report",
            path_str(&report),
            "--bless",
            "^new$",
        ],
        &[],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(!err.contains("not blessed"), "{err}");
}

/// A flat image of the FLAT scene's size with a `w` x `h` block of another colour at (x, y).
fn flat_with_block(path: &Path, x: usize, y: usize, w: usize, h: usize) {
    let mut img = Rgba32f::filled(64, 36, [0.2, 0.4, 0.6, 1.0]);
    for j in y..y + h {
        for i in x..x + w {
            img.pixels[j * 64 + i] = [0.9, 0.9, 0.1, 1.0];
        }
    }
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image_io::save_png_srgb(path, &img).unwrap();
}

#[test]
fn any_of_several_goldens_passes_and_ignored_regions_count_for_nothing() {
    let dir = fresh("references");
    write(&dir.join("flat.toml"), FLAT);
    // wrong.png: another colour everywhere; right.png: the background.
    std::fs::create_dir_all(dir.join("golden")).unwrap();
    image_io::save_png_srgb(
        &dir.join("golden/wrong.png"),
        &Rgba32f::filled(64, 36, [0.9, 0.1, 0.1, 1.0]),
    )
    .unwrap();
    std::fs::copy(dir.join("golden/wrong.png"), dir.join("golden/wrong2.png")).unwrap();
    flat_golden(&dir.join("golden/right.png"));
    // block.png: the background with a 6x4 block at (20, 12); block2.png the same.
    flat_with_block(&dir.join("golden/block.png"), 20, 12, 6, 4);
    flat_with_block(&dir.join("golden/block2.png"), 20, 12, 6, 4);
    write(
        &dir.join("suite.toml"),
        r#"
[defaults]
max_mean_flip = 0.02
max_pixels = 0
[[case]]
name = "either"
scene = "flat.toml"
golden = ["wrong.png", "right.png"]
[[case]]
name = "only-wrong"
scene = "flat.toml"
golden = ["wrong2.png"]
[[case]]
name = "block"
scene = "flat.toml"
golden = "block.png"
[[case]]
name = "block-ignored"
scene = "flat.toml"
golden = "block2.png"
ignore = [{ x = 8, y = 0, w = 30, h = 28 }]
[[case]]
name = "off-the-edge"
scene = "flat.toml"
golden = ["off.png", "right.png"]
ignore = [{ x = 60, y = 0, w = 10, h = 1 }]
"#,
    );
    let s = dir.join("suite.toml");
    let report = dir.join("report");
    let (code, out, err) = check(&[path_str(&s), "--report", path_str(&report)], &[]);
    assert_eq!(code, 1, "{out}{err}");
    let res = results(&report);
    // Any accepted reference that matches passes, and the report names the one it matched.
    assert_eq!(outcome(&res, "either").0, "pass");
    assert!(
        case_json(&res, "either")["golden_path"]
            .as_str()
            .unwrap()
            .ends_with("right.png"),
        "{res}"
    );
    let (o, m) = outcome(&res, "only-wrong");
    assert_eq!(o, "fail", "{m}");
    // The block fails where it counts, and passes where its region is ignored; the ignored
    // pixels are not counted at all.
    let (o, m) = outcome(&res, "block");
    assert_eq!(o, "fail", "{m}");
    assert!(m.contains("pixels over FLIP"), "{m}");
    assert_eq!(case_json(&res, "block")["figures"]["pixels"], 64 * 36);
    let (o, m) = outcome(&res, "block-ignored");
    assert_eq!(o, "pass", "{m}");
    let f = &case_json(&res, "block-ignored")["figures"];
    assert_eq!(f["pixels"], 64 * 36 - 30 * 28, "{f}");
    assert_eq!(f["pixels_over"], 0, "{f}");
    assert_eq!(f["rmse"], 0.0, "{f}");
    // A region past the image's edge is the case's input error, named.
    let (o, m) = outcome(&res, "off-the-edge");
    assert_eq!(o, "error", "{m}");
    assert!(
        m.contains("ignore") && m.contains("outside the 64x36 image"),
        "{m}"
    );
    // A golden outside golden_dir, in a list, is refused at parse with its index.
    let bad = dir.join("bad.toml");
    write(
        &bad,
        "[[case]]\nname = \"x\"\nscene = \"flat.toml\"\ngolden = [\"right.png\", \"../x.png\"]\n",
    );
    let (code, _, err) = check(&[path_str(&bad), "--report", path_str(&report)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("case[0].golden[1]"), "{err}");
}
