//! The built-in showcase renders, validated, and matches its golden image.

mod common;
use common::*;

#[test]
fn showcase_matches_golden() {
    let mut scene = specula::cli::load_scene(None).unwrap();
    scene.output.width = 640;
    scene.output.height = 360;
    let img = render(&scene);
    assert_eq!((img.width, img.height), (640, 360));
    check_golden("showcase", &img, 0.02);
}

#[test]
fn showcase_plan_has_mips_shade_output_and_no_hazards() {
    let scene = specula::cli::load_scene(None).unwrap();
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    let kinds: Vec<&str> = plan
        .order
        .iter()
        .map(|p| layout.desc.pass(*p).kind.as_str())
        .collect();
    // 512x512 checker: 9 blits down to 1x1.
    assert_eq!(kinds.iter().filter(|k| **k == "mipgen").count(), 9);
    assert!(kinds.contains(&"shade") && kinds.last() == Some(&"output"));
}
