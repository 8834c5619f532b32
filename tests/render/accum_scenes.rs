//! The accumulation example scenes in scenes/ match their golden images.

use crate::common;
use common::*;

fn golden(name: &str) {
    let path = manifest().join("scenes").join(format!("{name}.toml"));
    let scene = specula::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.output.samples > 1);
    let img = render(&scene);
    check_golden(name, &img, 0.02);
}

#[test]
fn depth_of_field_matches_golden() {
    golden("depth_of_field");
}

#[test]
fn motion_blur_matches_golden() {
    golden("motion_blur");
}

#[test]
fn antialias_matches_golden() {
    golden("antialias");
}
