//! Translucent materials: drawn after the opaque ones, back to front, with the scene's blend.

mod common;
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
