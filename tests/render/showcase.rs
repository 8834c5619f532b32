//! The simple scene (the built-in showcase until issue 15) renders, validated, and matches its
//! golden image; the new built-in showcase is in tests/gallery.rs.

use crate::common;
use common::*;

#[test]
fn simple_matches_golden() {
    let mut scene = simple_scene();
    scene.output.width = 640;
    scene.output.height = 360;
    let img = render(&scene);
    assert_eq!((img.width, img.height), (640, 360));
    check_golden("simple", &img, 0.02);
}

#[test]
fn simple_plan_has_mips_shade_output_and_no_hazards() {
    let scene = simple_scene();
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

/// The built-in showcase (embedded, nothing read from disk) has every technique the README
/// promises: a mip-mapped textured floor, a procedural sky, a curved mirror, a bump map, fog,
/// a translucent pane and antialiasing (which then takes the per-sample image path).
#[test]
fn showcase_has_every_technique_in_its_plan() {
    use specula::scene::{EnvironmentSource, Reflect, Shape};
    let scene = specula::cli::load_scene(None).unwrap();
    let m = |o: &specula::scene::Object| &scene.materials[o.material.unwrap()];
    assert!(matches!(
        scene.environment.as_ref().unwrap().source,
        EnvironmentSource::Sky(_)
    ));
    assert!(scene.fog.is_some());
    assert!(scene.output.samples > 1 && scene.output.antialias);
    assert!(scene.objects.iter().any(|o| m(o).bump.is_some()));
    assert!(scene.objects.iter().any(|o| m(o).reflect == Reflect::Mirror
        && o.shape != Shape::Builtin(specula::scene::MeshKind::Plane)));
    assert!(scene.objects.iter().any(|o| m(o).is_translucent()));
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    let kinds: Vec<&str> = plan
        .order
        .iter()
        .map(|p| layout.desc.pass(*p).kind.as_str())
        .collect();
    assert!(kinds.contains(&"mipgen"), "{kinds:?}");
    assert!(kinds.contains(&"resolve"), "{kinds:?}");
    assert!(layout.accum.is_some() && !layout.mirrors.is_empty());
}

/// The showcase at 640x360 against its own golden (SPECULA_BLESS=1 rewrites it).
#[test]
fn showcase_matches_golden() {
    let mut scene = specula::cli::load_scene(None).unwrap();
    scene.output.width = 640;
    scene.output.height = 360;
    let img = render(&scene);
    check_golden("showcase", &img, 0.02);
}
