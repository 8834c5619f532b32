//! The flat mirror pre-pass (the camera mirrored in the mirror's plane, projected onto the
//! mirror): the plan with and without one, a mirror floor against a CPU ray tracer, nothing
//! behind the mirror in the reflection, and the example scene's golden image.

use crate::common;
use common::*;
use glam::{DMat4, DVec3};

const W: u32 = 120;
const H: u32 = 90;
const EYE: [f64; 3] = [0.0, 1.6, 4.0];
const LOOK_AT: [f64; 3] = [0.0, 0.3, 0.0];
const FOV_Y: f64 = 40.0;

/// An axis-aligned box: centre, half size, colour (unlit `cube`s).
type Cube = ([f64; 3], f64, [f32; 3]);

const CUBES: [Cube; 3] = [
    ([-1.0, 0.5, -0.8], 0.5, [1.0, 0.1, 0.1]),
    ([1.1, 0.4, 0.2], 0.4, [0.1, 1.0, 0.2]),
    ([0.0, 1.2, -2.0], 0.6, [0.2, 0.3, 1.0]),
];
/// A wall behind the cubes: a quad at z = -3, x and y in [-3, 3].
const WALL: [f32; 3] = [1.0, 0.9, 0.2];
/// Under the floor, right in front of the mirrored camera: it must never show.
const HIDDEN: Cube = ([0.0, -0.6, 0.5], 0.4, [1.0, 0.0, 1.0]);
/// The `[environment] color` of [`sky_scene`]: what reflected rays that leave the scene see.
const SKY: [f32; 3] = [0.2, 0.4, 0.9];
/// The mirror floor: y = 0, x and z in [-3, 3].
const FLOOR: f64 = 3.0;

fn unlit(name: &str, c: [f32; 3]) -> String {
    format!("[[materials]]\nname = \"{name}\"\nshading = \"unlit\"\ncolor = {c:?}\n")
}

fn cube(material: &str, (t, s, _): Cube) -> String {
    format!("[[objects]]\nmesh = \"cube\"\nmaterial = \"{material}\"\ntranslate = {t:?}\nscale = {s:?}\n")
}

/// The mirror floor among unlit cubes and a wall; `mirror: false` makes the floor matt black.
fn floor_scene(mirror: bool, hidden: bool, samples: u32) -> String {
    let mut s = format!(
        "[output]\nwidth = {W}\nheight = {H}\ncolor = \"rgba32f\"\nsamples = {samples}\nantialias = {}\n[camera]\nposition = {EYE:?}\nlook_at = {LOOK_AT:?}\nfov_y = {FOV_Y:?}\n",
        samples > 1
    );
    s += &format!(
        "[[materials]]\nname = \"mirror\"\nshading = \"unlit\"\ncolor = [0.0, 0.0, 0.0]\nreflect = \"{}\"\nreflectivity = 1.0\n",
        if mirror { "mirror" } else { "none" }
    );
    for (k, c) in CUBES.iter().enumerate() {
        s += &unlit(&format!("c{k}"), c.2);
    }
    s += &unlit("wall", WALL);
    s += &unlit("hidden", HIDDEN.2);
    s += &format!("[[objects]]\nmesh = \"plane\"\nmaterial = \"mirror\"\nscale = {FLOOR:?}\n");
    for (k, c) in CUBES.iter().enumerate() {
        s += &cube(&format!("c{k}"), *c);
    }
    s += "[[objects]]\nmesh = \"quad\"\nmaterial = \"wall\"\ntranslate = [0.0, 0.0, -3.0]\nscale = 3.0\n";
    if hidden {
        s += &cube("hidden", HIDDEN);
    }
    s
}

/// The nearest hit (distance, colour) of the ray o + t d, t > 1e-9, among the cubes and the
/// wall (and the hidden cube when `hidden`).
fn trace(o: DVec3, d: DVec3, hidden: bool) -> Option<(f64, [f32; 3])> {
    let mut best: Option<(f64, [f32; 3])> = None;
    let mut take = |t: f64, c: [f32; 3]| {
        if t > 1e-9 && best.is_none_or(|b| t < b.0) {
            best = Some((t, c));
        }
    };
    let boxes = CUBES.iter().chain(hidden.then_some(&HIDDEN));
    for (centre, half, colour) in boxes {
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            let (a, b) = (
                (centre[k] - half - o[k]) / d[k],
                (centre[k] + half - o[k]) / d[k],
            );
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        if t0 <= t1 && t0 > 0.0 {
            take(t0, *colour);
        }
    }
    let t = (-3.0 - o.z) / d.z;
    let p = o + t * d;
    if p.x.abs() <= 3.0 && p.y.abs() <= 3.0 {
        take(t, WALL);
    }
    best
}

/// The camera ray through the centre of pixel (x, y).
fn camera_ray(x: u32, y: u32) -> DVec3 {
    let view = DMat4::look_at_rh(DVec3::from(EYE), DVec3::from(LOOK_AT), DVec3::Y);
    let th = (FOV_Y / 2.0).to_radians().tan();
    let px = ((x as f64 + 0.5) / W as f64 * 2.0 - 1.0) * th * W as f64 / H as f64;
    let py = (1.0 - (y as f64 + 0.5) / H as f64 * 2.0) * th;
    view.inverse()
        .transform_vector3(DVec3::new(px, py, -1.0))
        .normalize()
}

/// Where the camera ray of (x, y) meets the mirror floor before anything else: the colour the
/// reflection shows there (black where the reflected ray leaves the scene).
fn reflection(x: u32, y: u32, hidden: bool) -> Option<[f32; 3]> {
    reflection_with(x, y, hidden, [0.0; 3])
}

fn reflection_with(x: u32, y: u32, hidden: bool, sky: [f32; 3]) -> Option<[f32; 3]> {
    let (o, d) = (DVec3::from(EYE), camera_ray(x, y));
    let t = -o.y / d.y;
    let p = o + t * d;
    if t <= 0.0 || p.x.abs() > FLOOR || p.z.abs() > FLOOR {
        return None;
    }
    if trace(o, d, false).is_some_and(|(s, _)| s < t) {
        return None; // a cube in front of the mirror
    }
    let r = DVec3::new(d.x, -d.y, d.z);
    Some(trace(p, r, hidden).map_or(sky, |h| h.1))
}

fn pixel(img: &specula::image_io::Rgba32f, x: u32, y: u32) -> [f32; 4] {
    img.pixels[(y * img.width + x) as usize]
}

/// The fraction of the mirror's pixels in `image` within 0.05 of the ray tracer.
fn match_fraction(image: &specula::image_io::Rgba32f) -> f64 {
    match_fraction_with(image, [0.0; 3])
}

fn match_fraction_with(image: &specula::image_io::Rgba32f, sky: [f32; 3]) -> f64 {
    let (mut on_mirror, mut matching) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            let Some(want) = reflection_with(x, y, false, sky) else {
                continue;
            };
            on_mirror += 1;
            let got = pixel(image, x, y);
            if (0..3).all(|k| (got[k] - want[k]).abs() < 0.05) {
                matching += 1;
            }
        }
    }
    println!("flat mirror: {matching} of {on_mirror} pixels match the ray tracer");
    assert!(
        on_mirror > W * H / 4,
        "the mirror covers {on_mirror} pixels"
    );
    matching as f64 / on_mirror as f64
}

#[test]
fn flat_mirror_floor_matches_a_cpu_ray_tracer() {
    let fraction = match_fraction(&render(&scene_from_str(&floor_scene(true, false, 1))));
    // The pre-pass image is read bilinearly at about one texel a pixel, and the rasterizer and
    // the ray tracer may disagree on a pixel whose centre lies on an edge: pixels along the
    // reflected edges (about 5% of the mirror here) may differ, nothing else.
    assert!(fraction > 0.93, "{fraction}");
}

#[test]
fn nothing_behind_the_mirror_shows_in_it() {
    // The hidden cube sits under the floor between the mirror and the mirrored camera: without
    // the oblique near plane it would cover much of the reflection.
    let with = render(&scene_from_str(&floor_scene(true, true, 1)));
    let without = render(&scene_from_str(&floor_scene(true, false, 1)));
    let mut magenta = 0;
    let mut max_diff = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (pixel(&with, x, y), pixel(&without, x, y));
            max_diff = (0..3).map(|k| (a[k] - b[k]).abs()).fold(max_diff, f32::max);
            if a[0] > 0.5 && a[2] > 0.5 && a[1] < 0.2 {
                magenta += 1;
            }
        }
    }
    assert_eq!(
        magenta, 0,
        "the cube behind the mirror shows in {magenta} pixels"
    );
    assert!(max_diff < 1e-3, "{max_diff}");
    // The camera mirrored in the floor sees the hidden cube in front of the mirror over many
    // of its pixels, so the test would notice a pre-pass that drew it.
    let mirrored_eye = DVec3::new(EYE[0], -EYE[1], EYE[2]);
    let seen = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let d = camera_ray(x, y);
            let t = -EYE[1] / d.y;
            let r = DVec3::new(d.x, -d.y, d.z);
            reflection(x, y, false).is_some()
                && trace(mirrored_eye, r, true).is_some_and(|(s, c)| c == HIDDEN.2 && s < t)
        })
        .count();
    assert!(
        seen > 50,
        "the hidden cube would cover {seen} mirror pixels"
    );
}

fn plan(toml: &str) -> Vec<(String, String)> {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    plan.order
        .iter()
        .map(|p| {
            let p = layout.desc.pass(*p);
            (p.name.clone(), p.kind.as_str().to_string())
        })
        .collect()
}

fn image_names(toml: &str) -> Vec<(String, u32, u32)> {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    layout
        .desc
        .images
        .iter()
        .map(|i| (i.name.clone(), i.width, i.height))
        .collect()
}

#[test]
fn plan_has_a_flat_mirror_pre_pass_only_for_flat_mirrors() {
    let passes = plan(&floor_scene(false, false, 1));
    assert!(!passes.iter().any(|p| p.1 == "mirror"), "{passes:?}");
    let images = image_names(&floor_scene(false, false, 1));
    assert!(!images.iter().any(|i| i.0.contains("mirror")), "{images:?}");

    let passes = plan(&floor_scene(true, false, 1));
    let mirror: Vec<_> = passes.iter().filter(|p| p.1 == "mirror").collect();
    assert_eq!(mirror.len(), 1, "{passes:?}");
    assert_eq!(mirror[0].0, "mirror 0");
    let shade = passes.iter().position(|p| p.0 == "shade").unwrap();
    let pre = passes.iter().position(|p| p.0 == "mirror 0").unwrap();
    assert!(pre < shade, "{passes:?}");
    let images = image_names(&floor_scene(true, false, 1));
    for name in ["mirror 0 image", "mirror 0 depth"] {
        let (_, w, h) = images.iter().find(|i| i.0 == name).unwrap_or_else(|| {
            panic!("no {name} in {images:?}");
        });
        // The floor's rectangle on screen: at most the output, at least 16.
        assert!(
            (16..=W).contains(w) && (16..=H).contains(h),
            "{name}: {w}x{h}"
        );
    }
    assert!(!images.iter().any(|i| i.0 == "mirror 0 cube"), "{images:?}");

    // Accumulated: the pre-pass still runs once, before the per-sample passes.
    let passes = plan(&floor_scene(true, false, 4));
    let mirror: Vec<_> = passes.iter().filter(|p| p.1 == "mirror").collect();
    assert_eq!(mirror.len(), 1, "{passes:?}");
    let first_sample = passes.iter().position(|p| p.1 == "accumulate").unwrap();
    assert!(passes.iter().position(|p| p.1 == "mirror").unwrap() < first_sample);
}

#[test]
fn accumulated_flat_mirror_matches_the_cpu_ray_tracer() {
    // Jittered samples read the one pre-pass image at their own points of the mirror; only
    // the antialiased edges differ from the ray tracer's pixel centres.
    let fraction = match_fraction(&render(&scene_from_str(&floor_scene(true, false, 8))));
    assert!(fraction > 0.85, "{fraction}");
}

#[test]
fn flat_mirror_scene_matches_golden() {
    let mut scene = specula::scene::load(&manifest().join("scenes/flat-mirror.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    scene.output.width = 320;
    scene.output.height = 200;
    let img = render(&scene);
    check_golden("flat-mirror", &img, 0.02);
}

#[test]
fn flat_mirror_reflects_the_shown_environment() {
    // With `show = true` the pre-pass draws the environment behind the scene (its sky pass):
    // reflected rays that leave the scene see it, as the ray tracer says.
    let toml = floor_scene(true, false, 1).replace(
        "[camera]",
        &format!("[environment]\ncolor = {SKY:?}\nshow = true\n[camera]"),
    );
    let fraction = match_fraction_with(&render(&scene_from_str(&toml)), SKY);
    assert!(fraction > 0.93, "{fraction}");
    let sky = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .filter(|&(x, y)| reflection_with(x, y, false, SKY) == Some(SKY))
        .count();
    assert!(sky > 200, "only {sky} mirror pixels reflect the sky");
}
