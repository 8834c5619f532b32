//! Environment mapping: orientation of every layout, the hard cases 8 to 11, reflection
//! mixing, the `envmap` conversion, and the plan with and without an environment.

use crate::common;
use common::*;
use glam::DVec3;
use specula::envmap::{self, latlong_st, sphere_st, vulkan_face_dir, vulkan_face_st};
use specula::image_io::{self, Rgba32f};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn img(width: u32, height: u32, f: impl Fn(u32, u32) -> [f32; 4]) -> Rgba32f {
    let mut pixels = Vec::new();
    for y in 0..height {
        for x in 0..width {
            pixels.push(f(x, y));
        }
    }
    Rgba32f {
        width,
        height,
        pixels,
    }
}

fn dir_texel(d: DVec3) -> [f32; 4] {
    let d = d.normalize();
    [d.x as f32, d.y as f32, d.z as f32, 1.0]
}

/// OpenEXR's direction for pixel (x, y) of a cube strip with faces of n (CubeMap::direction
/// through pixelPosition's face orientations, written out independently of src/envmap.rs).
fn openexr_cube_dir(x: u32, y: u32, n: u32) -> DVec3 {
    let face = y / n;
    let (xl, yl) = (x as f64, (y - face * n) as f64);
    let m = (n - 1) as f64;
    let (pifx, pify) = match face {
        0 => (m - yl, xl),
        1 => (m - yl, m - xl),
        2 => (xl, m - yl),
        3 => (xl, yl),
        4 => (m - xl, m - yl),
        _ => (xl, m - yl),
    };
    let (a, b) = (pifx / m * 2.0 - 1.0, pify / m * 2.0 - 1.0);
    match face {
        0 => DVec3::new(1.0, a, b),
        1 => DVec3::new(-1.0, a, b),
        2 => DVec3::new(a, 1.0, b),
        3 => DVec3::new(a, -1.0, b),
        4 => DVec3::new(a, b, 1.0),
        _ => DVec3::new(a, b, -1.0),
    }
}

/// OpenEXR's LatLongMap::direction for pixel (x, y) of a w x h map.
fn openexr_latlong_dir(x: u32, y: u32, w: u32, h: u32) -> DVec3 {
    let lat = -PI * (y as f64 / (h - 1) as f64 - 0.5);
    let lon = -2.0 * PI * (x as f64 / (w - 1) as f64 - 0.5);
    DVec3::new(lon.sin() * lat.cos(), lat.sin(), lon.cos() * lat.cos())
}

/// The sphere map's direction at image position (s, t) (inverse of the lookup).
fn sphere_dir(s: f64, t: f64) -> DVec3 {
    let (x, y) = (2.0 * s - 1.0, 1.0 - 2.0 * t);
    let d2 = (x * x + y * y).min(1.0);
    let n = DVec3::new(x, y, -(1.0 - d2).sqrt());
    let e = DVec3::Z - 2.0 * n.z * n;
    DVec3::new(e.x, e.y, -e.z)
}

/// A scene with the camera at the origin looking along `dir`, showing `env`.
fn background_scene(env: &str, dir: DVec3, size: (u32, u32), fov: f64) -> String {
    let up = if dir.y.abs() > 0.9 {
        "[0.0, 0.0, -1.0]"
    } else {
        "[0.0, 1.0, 0.0]"
    };
    format!(
        r#"
[output]
width = {}
height = {}
color = "rgba32f"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [{}, {}, {}]
up = {up}
fov_y = {fov}
near = 0.01
far = 10.0
[environment]
{env}
show = true
"#,
        size.0, size.1, dir.x, dir.y, dir.z
    )
}

/// The view ray through pixel (x, y) of the background scene (as the renderer builds it).
fn view_ray(dir: DVec3, size: (u32, u32), fov: f64, x: u32, y: u32) -> DVec3 {
    let f = dir.normalize();
    let upv = if dir.y.abs() > 0.9 {
        DVec3::new(0.0, 0.0, -1.0)
    } else {
        DVec3::Y
    };
    let right = f.cross(upv).normalize();
    let up = right.cross(f);
    let th = (fov.to_radians() / 2.0).tan();
    let aspect = size.0 as f64 / size.1 as f64;
    let px = ((x as f64 + 0.5) / size.0 as f64 * 2.0 - 1.0) * th * aspect;
    let py = (1.0 - (y as f64 + 0.5) / size.1 as f64 * 2.0) * th;
    (f + px * right + py * up).normalize()
}

fn out(name: &str) -> PathBuf {
    out_dir("envmap").join(name)
}

fn p(path: &Path) -> String {
    path_str(path).to_string()
}

/// Every pixel of the background shows the texel whose stored direction is the view ray.
fn assert_directions(env: &str, max_deg: f64, skip: impl Fn(DVec3) -> bool) {
    let size = (24, 16);
    for dir in [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
        DVec3::new(1.0, 1.0, 1.0),
    ] {
        let scene = scene_from_str(&background_scene(env, dir, size, 60.0));
        let image = render(&scene);
        let mut worst: f64 = 0.0;
        let mut at = String::new();
        for y in 0..size.1 {
            for x in 0..size.0 {
                let ray = view_ray(dir, size, 60.0, x, y);
                if skip(ray) {
                    continue;
                }
                let c = image.pixels[(y * size.0 + x) as usize];
                let got = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
                assert!(
                    got.is_finite() && got.length() > 0.5,
                    "{env}: {got} at {ray}"
                );
                let angle = got
                    .normalize()
                    .dot(ray)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                if angle > worst {
                    worst = angle;
                    at = format!("pixel ({x}, {y}): got {got}, ray {ray}");
                }
            }
        }
        assert!(
            worst < max_deg,
            "{env} looking along {dir}: worst {worst:.3} degrees at {at}"
        );
    }
}

#[test]
fn cube_faces_vulkan_table_round_trips() {
    for f in 0..6 {
        for (s, t) in [(0.1, 0.2), (0.7, 0.4), (0.5, 0.5), (0.9, 0.95)] {
            let (g, s2, t2) = vulkan_face_st(vulkan_face_dir(f, s, t));
            assert_eq!(g, f);
            assert!((s - s2).abs() < 1e-12 && (t - t2).abs() < 1e-12);
        }
    }
}

#[test]
fn openexr_strip_resamples_into_vulkan_faces_by_direction() {
    // Each strip pixel stores its own OpenEXR direction; each Vulkan texel must then hold its own.
    let n = 16;
    let strip = img(n, 6 * n, |x, y| dir_texel(openexr_cube_dir(x, y, n)));
    let faces = envmap::openexr_cube_to_vulkan(&strip);
    for (f, face) in faces.iter().enumerate() {
        for j in 0..n {
            for i in 0..n {
                let want =
                    vulkan_face_dir(f, (i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64)
                        .normalize();
                let c = face.pixels[(j * n + i) as usize];
                let got = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64).normalize();
                // Bilinear between unit vectors: within a small fraction of a texel.
                assert!(
                    got.dot(want) > (0.5f64).to_radians().cos(),
                    "face {f} ({i},{j}): {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn hard_case_8_sphere_map_straight_back_is_finite_and_on_the_rim() {
    let (s, t) = sphere_st(DVec3::new(0.0, 0.0, -1.0));
    assert!(s.is_finite() && t.is_finite());
    assert!(((s - 0.5).hypot(t - 0.5) - 0.5).abs() < 1e-12);
    for eps in [1e-3, 1e-5] {
        let (s, t) = sphere_st(DVec3::new(eps, 0.0, -1.0));
        assert!(
            ((s - 0.5).hypot(t - 0.5) - 0.5).abs() < 1e-6,
            "{eps}: ({s}, {t})"
        );
    }
    // Straight towards the viewer (+Z) is the centre.
    assert_eq!(sphere_st(DVec3::Z), (0.5, 0.5));
    // On the GPU: a sphere map seen straight back gives a finite colour.
    let sp = out("hc8-sphere.exr");
    image_io::save(
        &sp,
        &img(32, 32, |x, y| [x as f32 / 31.0, y as f32 / 31.0, 0.5, 1.0]),
    )
    .unwrap();
    let scene = scene_from_str(&background_scene(
        &format!("sphere = \"{}\"", p(&sp)),
        -DVec3::Z,
        (3, 3),
        1.0,
    ));
    let image = render(&scene);
    assert!(image.pixels.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn hard_case_9_latlong_seam_and_poles() {
    // A smooth map, periodic across the seam: every pixel against the analytic value, the
    // seam column (looking along -Z) included; a wrong LOD there would show the map's mean.
    let (w, h) = (256, 128);
    let f = |s: f64, t: f64| 0.5 + 0.4 * (2.0 * PI * 3.0 * s).cos() * (PI * t).sin();
    let map = img(w, h, |x, y| {
        let (s, t) = (x as f64 / (w - 1) as f64, y as f64 / (h - 1) as f64);
        let v = f(s, t) as f32;
        [v, v, v, 1.0]
    });
    let path = out("hc9-latlong.exr");
    image_io::save(&path, &map).unwrap();
    let env = format!("equirect = \"{}\"", p(&path));
    let size = (64, 48);
    let scene = scene_from_str(&background_scene(&env, -DVec3::Z, size, 40.0));
    let image = render(&scene);
    let mut worst: f64 = 0.0;
    for y in 0..size.1 {
        for x in 0..size.0 {
            let (s, t) = latlong_st(view_ray(-DVec3::Z, size, 40.0, x, y));
            let got = image.pixels[(y * size.0 + x) as usize][0] as f64;
            worst = worst.max((got - f(s, t)).abs());
        }
    }
    assert!(
        worst < 2.0 / 255.0,
        "worst {worst} against the analytic map"
    );
    // The poles: finite.
    for d in [DVec3::Y, -DVec3::Y] {
        let image = render(&scene_from_str(&background_scene(&env, d, (3, 3), 1.0)));
        assert!(image.pixels.iter().flatten().all(|v| v.is_finite()));
    }
    let (s, t) = latlong_st(DVec3::Y);
    assert!(s.is_finite() && t == 0.0);
}

#[test]
fn hard_case_10_cube_corner_is_exact() {
    let c = [0.25f32, 0.5, 0.75, 1.0];
    let other = [1.0f32, 0.0, 0.0, 1.0];
    // The texel at the (1, 1, 1) corner of +X, +Y, +Z in Vulkan's face table.
    let corner = [(0, 0, 0), (2, 1, 1), (4, 1, 0)];
    let mut paths = Vec::new();
    for f in 0..6 {
        let face = img(2, 2, |x, y| {
            if corner.contains(&(f, x, y)) {
                c
            } else {
                other
            }
        });
        let path = out(&format!("hc10-face{f}.exr"));
        image_io::save(&path, &face).unwrap();
        paths.push(format!("\"{}\"", p(&path)));
    }
    let env = format!("cube = [{}]", paths.join(", "));
    let image = render(&scene_from_str(&background_scene(
        &env,
        DVec3::new(1.0, 1.0, 1.0),
        (3, 3),
        0.5,
    )));
    assert_eq!(image.pixels[4], c);
}

#[test]
fn six_coloured_faces_land_on_their_axes() {
    let colours = [
        [1.0f32, 0.0, 0.0, 1.0],
        [0.0, 1.0, 1.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [1.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [1.0, 1.0, 0.0, 1.0],
    ];
    let axes = [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    // Six PNGs in Vulkan's order, and one OpenEXR strip in OpenEXR's.
    let mut paths = Vec::new();
    for (f, c) in colours.iter().enumerate() {
        let path = out(&format!("axis-face{f}.png"));
        image_io::save(&path, &img(8, 8, |_, _| *c)).unwrap();
        paths.push(format!("\"{}\"", p(&path)));
    }
    let strip = out("axis-strip.exr");
    image_io::save(&strip, &img(8, 48, |_, y| colours[(y / 8) as usize])).unwrap();
    for env in [
        format!("cube = [{}]", paths.join(", ")),
        format!("cube = \"{}\"", p(&strip)),
    ] {
        for (axis, c) in axes.iter().zip(colours) {
            let image = render(&scene_from_str(&background_scene(&env, *axis, (3, 3), 1.0)));
            let got = image.pixels[4];
            for k in 0..3 {
                assert!(
                    (got[k] - c[k]).abs() < 1e-3,
                    "{env}: along {axis} got {got:?}, want {c:?}"
                );
            }
        }
    }
}

#[test]
fn direction_maps_in_every_layout_show_the_view_ray() {
    // Texels that store their own direction: the background must show the view ray itself.
    let n = 32;
    let strip = out("dir-strip.exr");
    image_io::save(
        &strip,
        &img(n, 6 * n, |x, y| dir_texel(openexr_cube_dir(x, y, n))),
    )
    .unwrap();
    assert_directions(&format!("cube = \"{}\"", p(&strip)), 3.0, |_| false);
    let (w, h) = (128, 64);
    let ll = out("dir-latlong.exr");
    image_io::save(
        &ll,
        &img(w, h, |x, y| dir_texel(openexr_latlong_dir(x, y, w, h))),
    )
    .unwrap();
    // Near the poles texels shrink to points; their average is not a unit direction.
    assert_directions(&format!("equirect = \"{}\"", p(&ll)), 3.0, |r| {
        r.y.abs() > 0.97
    });
    let s = 128;
    let sp = out("dir-sphere.exr");
    image_io::save(
        &sp,
        &img(s, s, |x, y| {
            dir_texel(sphere_dir(
                (x as f64 + 0.5) / s as f64,
                (y as f64 + 0.5) / s as f64,
            ))
        }),
    )
    .unwrap();
    // The rim (directions near straight back, world -Z) is one point spread over a circle.
    assert_directions(&format!("sphere = \"{}\"", p(&sp)), 4.0, |r| r.z < -0.7);
}

fn reflect_scene(env: &str, lookup: &str, size: u32) -> String {
    format!(
        r#"
[output]
width = {size}
height = {size}
color = "rgba32f"
[camera]
position = [0.0, 0.0, 3.2]
look_at = [0.0, 0.0, 0.0]
fov_y = 40.0
[environment]
{env}
show = false
[[materials]]
name = "mirror"
shading = "unlit"
color = [0.0, 0.0, 0.0]
reflect = "environment"
reflectivity = 1.0
{lookup}
[[objects]]
mesh = "sphere"
material = "mirror"
"#
    )
}

#[test]
fn reflectivity_mixes_shaded_and_reflection() {
    let scene = scene_from_str(
        &reflect_scene("color = [0.2, 0.4, 0.8]", "", 32)
            .replace("color = [0.0, 0.0, 0.0]", "color = [1.0, 0.0, 0.0]")
            .replace("reflectivity = 1.0", "reflectivity = 0.25"),
    );
    let image = render(&scene);
    let centre = image.pixels[(16 * 32 + 16) as usize];
    let want = [0.75 + 0.25 * 0.2, 0.25 * 0.4, 0.25 * 0.8];
    for k in 0..3 {
        assert!((centre[k] - want[k]).abs() < 1e-6, "{centre:?} vs {want:?}");
    }
    // The corner sees the background (no environment shown): output.background, black.
    assert_eq!(image.pixels[0], [0.0, 0.0, 0.0, 1.0]);
}

fn mean_abs(a: &Rgba32f, b: &Rgba32f, mask: impl Fn(u32, u32) -> bool) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for y in 0..a.height {
        for x in 0..a.width {
            if !mask(x, y) {
                continue;
            }
            let i = (y * a.width + x) as usize;
            for k in 0..3 {
                sum += (a.pixels[i][k] - b.pixels[i][k]).abs() as f64;
                n += 1;
            }
        }
    }
    sum / n as f64
}

#[test]
fn hard_case_11_cube_latlong_and_sphere_give_the_same_reflection() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("openexr-images");
    let cube = dir.join("WavyLinesCube.exr");
    let latlong = dir.join("WavyLinesLatLong.exr");
    // Sphere maps converted from either, through the command.
    let mut spheres = Vec::new();
    for (src, name) in [(&cube, "from-cube"), (&latlong, "from-latlong")] {
        let o = out(&format!("hc11-sphere-{name}.exr"));
        let (code, _, err) = specula(
            &[
                "envmap",
                path_str(src),
                path_str(&o),
                "--to",
                "sphere",
                "--size",
                "512",
                "--validate",
            ],
            &[],
        );
        assert_eq!(code, 0, "{err}");
        spheres.push(o);
    }
    let size = 96;
    let renders: Vec<(String, Rgba32f)> = [
        (format!("cube = \"{}\"", p(&cube)), ""),
        (format!("equirect = \"{}\"", p(&latlong)), ""),
        (format!("cube = \"{}\"", p(&cube)), "lookup = \"latlong\""),
        (format!("sphere = \"{}\"", p(&spheres[0])), ""),
        (format!("sphere = \"{}\"", p(&spheres[1])), ""),
    ]
    .into_iter()
    .map(|(env, lookup)| {
        let r = render(&scene_from_str(&reflect_scene(&env, lookup, size)));
        (format!("{env} {lookup}"), r)
    })
    .collect();
    for (i, (name, r)) in renders.iter().enumerate() {
        image_io::save(&out(&format!("hc11-{i}.png")), r).unwrap();
        let _ = name;
    }
    // On the sphere, away from its rim (where the sphere map's straight-back point is spread
    // over the map's edge, and the silhouette's footprint is wide).
    let c = size as f64 / 2.0;
    let radius = c * (1.0f64 / 3.2).asin().tan() / 20f64.to_radians().tan();
    let inner = |x: u32, y: u32| (x as f64 + 0.5 - c).hypot(y as f64 + 0.5 - c) < 0.8 * radius;
    let reference = &renders[0].1;
    for (name, r) in &renders[1..] {
        let e = mean_abs(reference, r, inner);
        println!("{name}: mean |difference| {e:.4}");
        assert!(e < 0.03, "{name}: mean |difference| {e}");
    }
}

#[test]
fn envmap_command_cube_to_latlong_matches_the_latlong_file() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("openexr-images");
    let o = out("wavy-latlong.exr");
    let cube = dir.join("WavyLinesCube.exr");
    let (code, _, err) = specula(
        &[
            "envmap",
            path_str(&cube),
            path_str(&o),
            "--to",
            "latlong",
            "--validate",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let got = image_io::load_linear(&o).unwrap();
    let want = image_io::load_linear(&dir.join("WavyLinesLatLong.exr")).unwrap();
    assert_eq!((got.width, got.height), (want.width, want.height));
    // Away from the poles (where a lat-long row is one point).
    let h = want.height;
    image_io::save(&out("wavy-latlong.png"), &got).unwrap();
    image_io::save(&out("wavy-latlong-want.png"), &want).unwrap();
    let e = mean_abs(&got, &want, |_, y| y > h / 10 && y < h - h / 10);
    println!("cube -> lat-long vs WavyLinesLatLong.exr: mean |difference| {e:.4}");
    // The lines fall in the same places; the conversion's trilinear filter is a little softer.
    assert!(e < 0.05, "mean |difference| {e}");
    // And back to a cube strip in OpenEXR's layout.
    let back = out("wavy-cube.exr");
    let (code, _, err) = specula(
        &[
            "envmap",
            path_str(&o),
            path_str(&back),
            "--to",
            "cube",
            "--validate",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let got = image_io::load_linear(&back).unwrap();
    let want = image_io::load_linear(&cube).unwrap();
    assert_eq!((got.width, got.height), (want.width, want.height));
    let e = mean_abs(&got, &want, |_, _| true);
    println!("lat-long -> cube vs WavyLinesCube.exr: mean |difference| {e:.4}");
    assert!(e < 0.05, "mean |difference| {e}");
}

#[test]
fn orientation_maps_agree_along_the_axes() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("openexr-images");
    let cube = format!("cube = \"{}\"", p(&dir.join("OrientationCube.exr")));
    let ll = format!("equirect = \"{}\"", p(&dir.join("OrientationLatLong.exr")));
    for axis in [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ] {
        let a = render(&scene_from_str(&background_scene(
            &cube,
            axis,
            (16, 16),
            20.0,
        )));
        let b = render(&scene_from_str(&background_scene(
            &ll,
            axis,
            (16, 16),
            20.0,
        )));
        image_io::save(&out(&format!("orient-cube-{axis}.png")), &a).unwrap();
        image_io::save(&out(&format!("orient-latlong-{axis}.png")), &b).unwrap();
        let e = mean_abs(&a, &b, |_, _| true);
        println!("along {axis}: mean |difference| {e:.4}");
        // At the poles a lat-long row is one point: its isotropic footprint blurs (~0.075 here).
        let tol = if axis.y != 0.0 { 0.1 } else { 0.05 };
        assert!(e < tol, "along {axis}: cube and lat-long differ by {e}");
    }
}

#[test]
fn envmap_command_rejects_bad_input() {
    let bad = out("bad.png");
    image_io::save(&bad, &img(3, 5, |_, _| [0.0, 0.0, 0.0, 1.0])).unwrap();
    let o = out("never.exr");
    let _ = std::fs::remove_file(&o);
    let (code, _, err) = specula(
        &["envmap", path_str(&bad), path_str(&o), "--to", "cube"],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.png"), "{err}");
    assert!(!o.exists());
}

fn plan_summary(toml: &str) -> (Vec<String>, Vec<String>) {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    let passes = plan
        .order
        .iter()
        .map(|p| layout.desc.pass(*p).name.clone())
        .collect();
    let images = layout.desc.images.iter().map(|i| i.name.clone()).collect();
    (passes, images)
}

#[test]
fn plan_has_environment_passes_only_when_something_reads_it() {
    let base = r#"
[output]
width = 32
height = 32
[[objects]]
mesh = "sphere"
"#;
    let none = plan_summary(base);
    let unused = plan_summary(&format!(
        "{base}\n[environment]\ncolor = [1.0, 0.0, 0.0]\nshow = false\n"
    ));
    assert_eq!(none, unused, "an environment nothing reads changes nothing");
    assert!(!none
        .0
        .iter()
        .any(|p| p.contains("environment") || p.contains("background")));
    // A shown environment is drawn by the shading pass itself, first: no pass of its own,
    // and a colour environment has no image at all (the set's image slots stay empty).
    let shown = plan_summary(&format!("{base}\n[environment]\ncolor = [1.0, 0.0, 0.0]\n"));
    assert_eq!(
        shown, none,
        "a shown colour environment adds no pass or image"
    );
    // A lat-long map read as a cube: six face passes and the cube's mips.
    let ll = out("plan-latlong.png");
    image_io::save(&ll, &img(16, 8, |x, _| [x as f32 / 15.0, 0.0, 0.0, 1.0])).unwrap();
    let conv = plan_summary(&format!(
        "{base}material = \"m\"\n[environment]\nequirect = \"{}\"\nshow = false\n[[materials]]\nname = \"m\"\nreflect = \"environment\"\nreflectivity = 0.5\nlookup = \"cube\"\n",
        p(&ll)
    ));
    assert_eq!(
        conv.0.iter().filter(|p| p.contains("CubeFace")).count(),
        6,
        "{:?}",
        conv.0
    );
    assert!(conv.1.iter().any(|i| i == "environment cube"));
    assert!(!conv.0.iter().any(|p| p == "background"));
}

#[test]
fn lookups_example_matches_golden() {
    let mut scene = specula::scene::load(&manifest().join("scenes/envmap-lookups.toml")).unwrap();
    scene.output.width = 240;
    scene.output.height = 90;
    let image = render(&scene);
    check_golden("envmap-lookups", &image, 0.02);
}

#[test]
fn cube_faces_of_different_sizes_exit_2_naming_the_face() {
    let mut faces = Vec::new();
    for f in 0..6 {
        let n = if f == 3 { 4 } else { 8 };
        let path = out(&format!("badcube-{f}.png"));
        image_io::save(&path, &img(n, n, |_, _| [0.5, 0.5, 0.5, 1.0])).unwrap();
        faces.push(format!("\"{}\"", p(&path)));
    }
    let scene = out("badcube.toml");
    std::fs::write(
        &scene,
        format!(
            "[output]\nwidth = 8\nheight = 8\n[environment]\ncube = [{}]\n",
            faces.join(", ")
        ),
    )
    .unwrap();
    let o = out("badcube-never.png");
    let _ = std::fs::remove_file(&o);
    let (code, _, err) = specula(&["render", path_str(&scene), "-o", path_str(&o)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("badcube-3.png") && err.contains("environment.cube[3]"),
        "{err}"
    );
    assert!(!o.exists());
}
