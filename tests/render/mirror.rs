//! The curved mirror pre-pass: a mirror sphere in a box of six coloured walls against a CPU
//! ray tracer, its golden image, and the plan with and without mirrors.

use crate::common;
use common::*;
use glam::DVec3;

/// name, rotate, translate, colour.
type Wall = (&'static str, [f64; 3], [f64; 3], [f32; 3]);

const WALLS: [Wall; 6] = [
    ("px", [0.0, 90.0, 0.0], [10.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ("nx", [0.0, -90.0, 0.0], [-10.0, 0.0, 0.0], [0.0, 1.0, 1.0]),
    ("py", [-90.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 1.0, 0.0]),
    ("ny", [90.0, 0.0, 0.0], [0.0, -10.0, 0.0], [1.0, 0.0, 1.0]),
    ("pz", [0.0, 0.0, 0.0], [0.0, 0.0, 10.0], [0.0, 0.0, 1.0]),
    ("nz", [0.0, 0.0, 0.0], [0.0, 0.0, -10.0], [1.0, 1.0, 0.0]),
];

fn box_scene(size: u32, mirror: bool) -> String {
    let mut s = format!(
        "[output]\nwidth = {size}\nheight = {size}\ncolor = \"rgba32f\"\n[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y = 30.0\n[[materials]]\nname = \"mirror\"\nshading = \"unlit\"\ncolor = [0.0, 0.0, 0.0]\nreflect = \"{}\"\nreflectivity = 1.0\n",
        if mirror { "mirror" } else { "none" }
    );
    for (n, _, _, c) in WALLS {
        s += &format!("[[materials]]\nname = \"{n}\"\nshading = \"unlit\"\ncolor = {c:?}\n");
    }
    s += "[[objects]]\nmesh = \"sphere\"\nmaterial = \"mirror\"\n";
    for (n, r, t, _) in WALLS {
        s += &format!(
            "[[objects]]\nmesh = \"quad\"\nmaterial = \"{n}\"\nrotate = {r:?}\ntranslate = {t:?}\nscale = 10.0\n"
        );
    }
    s
}

/// The wall a ray from `o` along `d` (inside the box) hits first, by colour.
fn wall(o: DVec3, d: DVec3) -> [f32; 3] {
    let mut best = (f64::INFINITY, [0.0f32; 3]);
    for (k, (_, _, t, c)) in WALLS.iter().enumerate() {
        let axis = k / 2;
        let plane = t[axis];
        let dd = d[axis];
        if dd.abs() < 1e-12 {
            continue;
        }
        let s = (plane - o[axis]) / dd;
        if s > 0.0 && s < best.0 {
            best = (s, *c);
        }
    }
    best.1
}

#[test]
fn mirror_sphere_matches_a_cpu_ray_tracer() {
    let size = 96;
    let image = render(&scene_from_str(&box_scene(size, true)));
    check_golden("mirror-sphere-box", &image, 0.02);
    let eye = DVec3::new(0.0, 0.0, 5.0);
    let th = (15f64).to_radians().tan();
    let (mut on_sphere, mut matching) = (0, 0);
    for y in 0..size {
        for x in 0..size {
            let px = ((x as f64 + 0.5) / size as f64 * 2.0 - 1.0) * th;
            let py = (1.0 - (y as f64 + 0.5) / size as f64 * 2.0) * th;
            let d = DVec3::new(px, py, -1.0).normalize();
            // Unit sphere at the origin.
            let b = eye.dot(d);
            let disc = b * b - (eye.length_squared() - 1.0);
            let got = image.pixels[(y * size + x) as usize];
            let want = if disc > 0.0 {
                let t = -b - disc.sqrt();
                let p = eye + t * d;
                let n = p.normalize();
                if n.dot(-d) < 0.3 {
                    continue; // near the silhouette the tessellated sphere differs
                }
                on_sphere += 1;
                wall(p, d - 2.0 * d.dot(n) * n)
            } else {
                wall(eye, d)
            };
            let ok = (0..3).all(|k| (got[k] - want[k]).abs() < 0.1);
            if disc > 0.0 && ok {
                matching += 1;
            }
            if disc <= 0.0 {
                assert!(ok, "background pixel ({x}, {y}): {got:?} vs {want:?}");
            }
        }
    }
    let fraction = matching as f64 / on_sphere as f64;
    println!(
        "mirror sphere: {matching} of {on_sphere} pixels match the ray tracer ({fraction:.3})"
    );
    // The cube map is seen from the centre, the ray tracer reflects from the surface: the
    // walls' borders shift by the parallax (radius 1 against walls at 10) and blur by the mips.
    assert!(fraction > 0.9, "{fraction}");
}

fn plan(toml: &str) -> (Vec<String>, Vec<String>) {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    (
        plan.order
            .iter()
            .map(|p| layout.desc.pass(*p).name.clone())
            .collect(),
        layout.desc.images.iter().map(|i| i.name.clone()).collect(),
    )
}

#[test]
fn plan_has_a_mirror_pre_pass_only_for_mirrors() {
    let (passes, images) = plan(&box_scene(64, false));
    assert!(!passes.iter().any(|p| p.contains("mirror")), "{passes:?}");
    assert!(!images.iter().any(|i| i.contains("mirror")), "{images:?}");
    let (passes, images) = plan(&box_scene(64, true));
    let faces: Vec<&String> = passes.iter().filter(|p| p.contains(" face ")).collect();
    assert_eq!(faces.len(), 6, "{passes:?}");
    assert!(images.iter().any(|i| i == "mirror 0 cube"));
    // The pre-pass and its mips come before the main shading pass.
    let shade = passes.iter().position(|p| p == "shade").unwrap();
    let last_mirror = passes.iter().rposition(|p| p.contains("mirror 0")).unwrap();
    assert!(last_mirror < shade);
}

/// A lone mirror sphere under a shown constant-colour environment, `samples` per pixel.
fn sky_scene(samples: u32) -> String {
    format!(
        "[output]\nwidth = 64\nheight = 64\ncolor = \"rgba32f\"\nbackground = [0.0, 0.0, 0.0]\nsamples = {samples}\nantialias = {}\n[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y = 30.0\n[environment]\ncolor = [0.2, 0.7, 0.4]\nshow = true\n[[materials]]\nname = \"mirror\"\nshading = \"unlit\"\ncolor = [0.0, 0.0, 0.0]\nreflect = \"mirror\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"mirror\"\n",
        samples > 1
    )
}

#[test]
fn mirror_pre_pass_and_accumulated_samples_show_the_environment() {
    let sky = [0.2f32, 0.7, 0.4];
    for samples in [1, 4] {
        let image = render(&scene_from_str(&sky_scene(samples)));
        // Every pixel, on the sphere (its pre-pass sees only sky) or not, is the sky's colour:
        // output.background (black) must show nowhere.
        for (i, p) in image.pixels.iter().enumerate() {
            for c in 0..3 {
                assert!(
                    (p[c] - sky[c]).abs() < 2e-3,
                    "samples {samples}: pixel {i} is {p:?}, not the sky {sky:?}"
                );
            }
        }
    }
}

/// (name, width, height) of the frame's images whose name starts with "mirror 0".
fn mirror_images(toml: &str) -> Vec<(String, u32, u32)> {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    layout
        .desc
        .images
        .iter()
        .filter(|d| d.name.starts_with("mirror 0 "))
        .map(|d| (d.name.clone(), d.width, d.height))
        .collect()
}

#[test]
fn mirror_size_overrides_the_pre_pass_size() {
    // Curved: automatic is from the sphere's size on screen; the key sets the face size.
    let auto = mirror_images(&box_scene(64, true));
    assert!(
        auto.iter()
            .any(|(n, w, _)| n == "mirror 0 cube" && *w != 96),
        "{auto:?}"
    );
    let sized = box_scene(64, true).replace(
        "reflectivity = 1.0\n",
        "reflectivity = 1.0\nmirror_size = 96\n",
    );
    let sized = mirror_images(&sized);
    assert!(
        sized.contains(&("mirror 0 cube".into(), 96, 96)),
        "{sized:?}"
    );
    // Flat: the longer side of the image becomes the key's value, the aspect kept.
    let flat = |extra: &str| {
        format!(
            "[output]\nwidth = 320\nheight = 180\n[camera]\nposition = [0.0, 0.5, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"mirror\"\nreflect = \"mirror\"\nreflectivity = 1.0\n{extra}[[objects]]\nmesh = \"quad\"\nmaterial = \"mirror\"\nscale = [1.5, 0.75, 1.0]\n[[objects]]\nmesh = \"cube\"\ntranslate = [0.0, 0.0, 1.5]\nscale = 0.3\n"
        )
    };
    let (_, w0, h0) = mirror_images(&flat(""))
        .into_iter()
        .find(|(n, _, _)| n == "mirror 0 image")
        .expect("a flat pre-pass image");
    let (_, w, h) = mirror_images(&flat("mirror_size = 64\n"))
        .into_iter()
        .find(|(n, _, _)| n == "mirror 0 image")
        .unwrap();
    assert_eq!(w.max(h), 64);
    let (a0, a) = (w0 as f64 / h0 as f64, w as f64 / h as f64);
    assert!((a - a0).abs() / a0 < 0.05, "aspect {a0} -> {a}");
}

/// The GPU scene is built once: a curved mirror's six face passes and the main pass draw the
/// same uploaded meshes, one per object (the mirror's passes skip it, they do not copy).
#[test]
fn a_curved_mirror_uploads_each_mesh_once() {
    let scene = specula::scene::load(&manifest().join("scenes/envmap-room.toml")).unwrap();
    let gpu = gpu();
    {
        let r = specula::render::Renderer::new(&gpu, &scene).unwrap();
        let faces = r
            .plan()
            .order
            .iter()
            .filter(|p| r.desc().pass(**p).name.contains(" face "))
            .count();
        assert_eq!(faces, 6, "six face passes draw the scene");
        let s = r.gpu_scene();
        assert_eq!(s.meshes.len(), scene.objects.len(), "one upload per object");
        assert_eq!(s.meshes.len(), s.draws.items.len());
        r.run().unwrap();
    }
    assert_clean(&gpu);
}
