//! The gallery (docs/gallery.md): docs/gallery/NAME.png is what scenes/NAME.toml renders at
//! 480x270 (docs/gallery/gallery.toml, a `specula check` suite; `make gallery` re-blesses it),
//! every scene has a case there and a picture on the gallery page; the README shows the
//! showcase and the first scene.

use crate::common;
use common::*;

fn scene_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(manifest().join("scenes"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().into())
        })
        .collect();
    names.sort();
    names
}

#[test]
fn every_scene_has_a_gallery_case_and_a_picture_on_the_gallery_page() {
    let suite: toml::Table = toml::from_str(
        &std::fs::read_to_string(manifest().join("docs/gallery/gallery.toml")).unwrap(),
    )
    .unwrap();
    let cases: Vec<String> = suite["case"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect();
    let page = std::fs::read_to_string(manifest().join("docs/gallery.md")).unwrap();
    let readme = std::fs::read_to_string(manifest().join("README.md")).unwrap();
    for pic in ["docs/gallery/showcase.png", "docs/gallery/first.png"] {
        assert!(readme.contains(pic), "the README does not show {pic}");
    }
    for name in scene_names() {
        assert!(
            cases.contains(&name),
            "scenes/{name}.toml has no case in docs/gallery/gallery.toml"
        );
        let pic = format!("docs/gallery/{name}.png");
        // The page links its pictures relative to docs/.
        assert!(
            page.contains(&format!("(gallery/{name}.png)"))
                || page.contains(&format!("\"gallery/{name}.png\"")),
            "docs/gallery.md does not show {pic}"
        );
        if name != "helmet" {
            // The helmet reads ../shared/data; its picture is made where that exists.
            assert!(
                manifest().join(&pic).is_file(),
                "{pic} is missing: run `make gallery`"
            );
        }
    }
}

/// Every committed picture still matches what its scene renders (mean FLIP 0.02, as the
/// goldens), each case in a child process with the validation layer on. With
/// SPECULA_BLESS=1 the pictures that fail or are missing are rewritten.
#[test]
fn gallery_pictures_match_their_scenes() {
    let report = out_dir("gallery");
    let mut args = vec![
        "check",
        "docs/gallery/gallery.toml",
        "--report",
        path_str(&report),
        "--jobs",
        "2",
    ];
    let bless = std::env::var("SPECULA_BLESS").is_ok_and(|v| v == "1");
    if bless {
        args.push("--bless");
    }
    let (code, out, err) = specula(&args, &[]);
    assert_eq!(code, 0, "docs/gallery/gallery.toml: {out}{err}");
    if bless {
        return; // the blessed cases report as failures that were rewritten
    }
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("results.json")).unwrap())
            .unwrap();
    let cases = results["cases"].as_array().unwrap();
    assert_eq!(cases.len(), scene_names().len());
    for c in cases {
        let o = c["outcome"].as_str().unwrap();
        assert!(
            o == "pass" || o == "skip",
            "{}: {o}: {}",
            c["name"],
            c["message"]
        );
    }
}
