//! Translucent materials: drawn after the opaque ones, back to front, with the scene's blend.

use crate::common;
use common::*;

/// Two unlit quads facing the camera, `near` at z = 0.5 and `far` at z = 0, over the
/// background; each material is (rgb, opacity, blend).
fn layers(
    near: (&str, [f64; 3], f64, &str),
    far: (&str, [f64; 3], f64, &str),
    far_z: f64,
) -> String {
    let mut s = String::from(
        r#"
[output]
width = 32
height = 32
color = "rgba32f"
depth = "d32f"
background = [0.2, 0.6, 0.3]
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 30.0
"#,
    );
    for (name, c, a, blend) in [near, far] {
        s += &format!(
            "[[materials]]\nname = \"{name}\"\nshading = \"unlit\"\ncolor = [{}, {}, {}]\nopacity = {a}\nblend = \"{blend}\"\n",
            c[0], c[1], c[2]
        );
    }
    // The far layer is listed first: drawing in scene order would be back to front by luck
    // only if sorting were skipped, so list the near one first.
    s += &format!(
        "[[objects]]\nmesh = \"quad\"\nmaterial = \"{}\"\ntranslate = [0.0, 0.0, 0.5]\n",
        near.0
    );
    s += &format!(
        "[[objects]]\nmesh = \"quad\"\nmaterial = \"{}\"\ntranslate = [0.0, 0.0, {far_z}]\n",
        far.0
    );
    s
}

const BG: [f64; 3] = [0.2, 0.6, 0.3];

fn centre(img: &specula::image_io::Rgba32f) -> [f64; 3] {
    let p = img.pixels[(16 * 32 + 16) as usize];
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

/// C = a*Cs + (1 - a)*Cd, in f64.
fn over(c: [f64; 3], a: f64, d: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a * c[i] + (1.0 - a) * d[i])
}

fn assert_close(got: [f64; 3], want: [f64; 3], what: &str) {
    for i in 0..3 {
        assert!(
            (got[i] - want[i]).abs() < 1e-5,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

const RED: [f64; 3] = [0.9, 0.1, 0.05];
const BLUE: [f64; 3] = [0.05, 0.2, 0.95];

#[test]
fn two_alpha_layers_blend_back_to_front_in_either_order() {
    let red_near = render(&scene_from_str(&layers(
        ("red", RED, 0.5, "alpha"),
        ("blue", BLUE, 0.25, "alpha"),
        0.0,
    )));
    let want = over(RED, 0.5, over(BLUE, 0.25, BG));
    assert_close(centre(&red_near), want, "red over blue");

    let blue_near = render(&scene_from_str(&layers(
        ("blue", BLUE, 0.25, "alpha"),
        ("red", RED, 0.5, "alpha"),
        0.0,
    )));
    let want2 = over(BLUE, 0.25, over(RED, 0.5, BG));
    assert_close(centre(&blue_near), want2, "blue over red");
    // The order matters (the lecture's point): the two results differ clearly.
    assert!((want[0] - want2[0]).abs() > 0.1);
}

#[test]
fn additive_and_multiply_presets_follow_their_formulas() {
    let img = render(&scene_from_str(&layers(
        ("a", [0.3, 0.2, 0.1], 0.5, "additive"),
        ("m", [0.5, 0.25, 1.0], 1.0, "multiply"),
        0.0,
    )));
    // multiply: C = Cs*Cd; additive: C = a*Cs + Cd.
    let m = [0.5 * BG[0], 0.25 * BG[1], 1.0 * BG[2]];
    let want = [0.5 * 0.3 + m[0], 0.5 * 0.2 + m[1], 0.5 * 0.1 + m[2]];
    assert_close(centre(&img), want, "additive over multiply");
}

#[test]
fn coplanar_layers_equal_one_order_every_run() {
    // Hard case 19: both layers at z = 0.5 (equal view depth): the stable sort keeps scene
    // order, so the second listed is drawn last, every run the same.
    let toml = layers(
        ("red", RED, 0.5, "alpha"),
        ("blue", BLUE, 0.25, "alpha"),
        0.5,
    );
    let first = render(&scene_from_str(&toml));
    let a = over(RED, 0.5, over(BLUE, 0.25, BG));
    let b = over(BLUE, 0.25, over(RED, 0.5, BG));
    let got = centre(&first);
    assert_close(got, b, "coplanar: blue (listed second) drawn last");
    assert!((a[0] - b[0]).abs() > 0.1);
    for _ in 0..2 {
        let again = render(&scene_from_str(&toml));
        assert!(
            again.pixels == first.pixels,
            "coplanar layers differ between runs"
        );
    }
}

#[test]
fn translucent_scene_plan_is_unchanged() {
    // Sorting and blending are per draw: no extra passes or images.
    let opaque = scene_from_str(&layers(
        ("red", RED, 1.0, "alpha"),
        ("blue", BLUE, 1.0, "alpha"),
        0.0,
    ));
    let mut opaque = opaque;
    for m in &mut opaque.materials {
        m.blend_explicit = false;
    }
    assert!(opaque.materials.iter().all(|m| !m.is_translucent()));
    let mut translucent = opaque.clone();
    translucent.materials[0].opacity = 0.5;
    let d = |s: &specula::scene::Scene| {
        let a = specula::assets::load(s).unwrap();
        let l = specula::frame::describe(s, &a);
        (l.desc.passes.len(), l.desc.images.len())
    };
    assert_eq!(d(&opaque), d(&translucent));
}

#[test]
fn transparency_example_matches_golden() {
    let mut scene = specula::scene::load(&manifest().join("scenes/transparency.toml")).unwrap();
    scene.output.width = 320;
    scene.output.height = 180;
    check_golden("transparency", &render(&scene), 0.02);
}

/// The same scene composited with weighted blended OIT.
fn weighted(toml: &str) -> specula::scene::Scene {
    let mut s = scene_from_str(toml);
    s.output.transparency = specula::scene::Transparency::Weighted;
    s
}

/// McGuire and Bavoil's eq. 7 weight of a layer at view depth z with alpha a, in f64.
fn oit_weight(z: f64, a: f64) -> f64 {
    a * (10.0 / (1e-5 + (z / 5.0).powi(2) + (z / 200.0).powi(6))).clamp(1e-2, 3e3)
}

/// Weighted blended OIT of `layers` (colour, alpha, view depth) over `bg`, in f64.
fn oit(layers: &[([f64; 3], f64, f64)], bg: [f64; 3]) -> [f64; 3] {
    let wsum: f64 = layers.iter().map(|l| l.1 * oit_weight(l.2, l.1)).sum();
    let reveal: f64 = layers.iter().map(|l| 1.0 - l.1).product();
    [0, 1, 2].map(|i| {
        let c: f64 = layers
            .iter()
            .map(|l| l.0[i] * l.1 * oit_weight(l.2, l.1))
            .sum();
        c / wsum * (1.0 - reveal) + bg[i] * reveal
    })
}

#[test]
fn weighted_equals_sorted_for_one_layer() {
    // One translucent quad over an opaque one: (C a w) / (a w) = C and revealage 1 - a, so
    // the composite is a C + (1 - a) Cd, what sorting gives. Half floats hold C a w and a w
    // to 2^-11 relative and 1 - a to 2^-12: the colour agrees to 2e-3.
    let toml = layers(
        ("red", RED, 0.5, "alpha"),
        ("blue", BLUE, 1.0, "alpha"),
        0.0,
    );
    let opaque_far = |mut s: specula::scene::Scene| {
        s.materials[1].blend_explicit = false;
        assert!(!s.materials[1].is_translucent());
        s
    };
    let sorted = centre(&render(&opaque_far(scene_from_str(&toml))));
    let w = centre(&render(&opaque_far(weighted(&toml))));
    let want = over(RED, 0.5, BLUE);
    assert_close(sorted, want, "sorted");
    for i in 0..3 {
        assert!(
            (w[i] - want[i]).abs() < 2e-3,
            "weighted {w:?}, want {want:?}"
        );
    }
    eprintln!(
        "one layer: weighted - sorted = {:?}",
        [0, 1, 2].map(|i| w[i] - sorted[i])
    );
}

#[test]
fn weighted_two_layers_follow_the_oit_formula() {
    // Near red (a = 0.5) at view depth 2.5 over far blue (a = 0.25) at 3: the weighted
    // formula in f64 to half-float rounding (2e-3), and within 0.1 of the sorted result
    // (the formula's own error here, about 0.07 in red).
    let toml = layers(
        ("red", RED, 0.5, "alpha"),
        ("blue", BLUE, 0.25, "alpha"),
        0.0,
    );
    let w = centre(&render(&weighted(&toml)));
    let want = oit(&[(RED, 0.5, 2.5), (BLUE, 0.25, 3.0)], BG);
    let sorted = over(RED, 0.5, over(BLUE, 0.25, BG));
    for i in 0..3 {
        assert!(
            (w[i] - want[i]).abs() < 2e-3,
            "weighted {w:?}, formula {want:?}"
        );
        assert!(
            (w[i] - sorted[i]).abs() < 0.1,
            "weighted {w:?}, sorted {sorted:?}"
        );
    }
    eprintln!("two layers: weighted {w:?}, sorted {sorted:?}");
}

#[test]
fn weighted_plan_adds_the_oit_passes_only_when_needed() {
    let toml = layers(
        ("red", RED, 0.5, "alpha"),
        ("blue", BLUE, 0.25, "alpha"),
        0.0,
    );
    let names = |s: &specula::scene::Scene| {
        let a = specula::assets::load(s).unwrap();
        let l = specula::frame::describe(s, &a);
        let passes: Vec<String> = l.desc.passes.iter().map(|p| p.name.clone()).collect();
        let images: Vec<String> = l.desc.images.iter().map(|i| i.name.clone()).collect();
        (passes, images)
    };
    let (p, i) = names(&weighted(&toml));
    assert!(p.iter().any(|n| n == "oit accumulate") && p.iter().any(|n| n == "oit composite"));
    assert!(i.iter().any(|n| n == "oit accum") && i.iter().any(|n| n == "oit revealage"));
    // Sorted, or nothing translucent: no OIT passes or images.
    let (p, i) = names(&scene_from_str(&toml));
    assert!(!p.iter().any(|n| n.starts_with("oit")) && !i.iter().any(|n| n.starts_with("oit")));
    let mut opaque = weighted(&toml);
    for m in &mut opaque.materials {
        m.opacity = 1.0;
        m.blend_explicit = false;
    }
    let (p, i) = names(&opaque);
    assert!(!p.iter().any(|n| n.starts_with("oit")) && !i.iter().any(|n| n.starts_with("oit")));
}

#[test]
fn transparency_switch_errors_name_file_and_key() {
    let bad = "[output]\ntransparency = \"depth_peeling\"\n";
    let e = specula::scene::parse_str(bad, std::path::Path::new("scenes/t.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("scenes/t.toml:2:") && msg.contains("output.transparency"),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "{msg}");
    let additive = "[output]\ntransparency = \"weighted\"\n[[materials]]\nname = \"a\"\nopacity = 0.5\nblend = \"additive\"\n";
    let e = specula::scene::parse_str(additive, std::path::Path::new("scenes/t.toml")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("materials[0].blend") && msg.contains("weighted"),
        "{msg}"
    );
}
