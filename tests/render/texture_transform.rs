//! The texture transform (`materials[].mapping_offset`, `mapping_rotation`, `mapping_scale`
//! or `mapping_matrix`: the lecture's linear map u = a s + b t + c, v = d s + e t + f) against
//! an f64 computation of KHR_texture_transform's T * R * S per pixel, its gradients, and the
//! keys' errors.

use crate::common;
use common::*;
use specula::assets;
use specula::image_io::Rgba32f;
use specula::render::Renderer;

const W: u32 = 200;
const H: u32 = 100;

/// Two quads side by side facing a camera on +Z: the left with its own (s, t), the right
/// with the planar mapping (the same (s, t) on a quad), both with `transform`.
fn quads(transform: &str) -> String {
    format!(
        r#"
[output]
width = {W}
height = {H}
color = "rgba32f"
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 45.0
[[textures]]
name = "c"
procedural = {{ kind = "checker", size = 16, cells = 2 }}
[[materials]]
name = "uv"
shading = "unlit"
texture = "c"
{transform}
[[materials]]
name = "planar"
shading = "unlit"
texture = "c"
mapping = "planar"
{transform}
[[objects]]
mesh = "quad"
material = "uv"
translate = [-1.1, 0.0, 0.0]
scale = 0.9
[[objects]]
mesh = "quad"
material = "planar"
translate = [1.1, 0.0, 0.0]
scale = 0.9
"#
    )
}

fn render_st(scene: &specula::scene::Scene) -> Rgba32f {
    let a = assets::load(scene).unwrap();
    let gpu = gpu();
    let options = specula::features::RenderOptions {
        show_st: true,
        ..Default::default()
    };
    let img = {
        let r =
            Renderer::with_options(&gpu, scene, &a, options).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    img
}

/// (s, t) of the quads at pixel (x, y), from the ray through its centre; None off them.
fn quad_st(x: u32, y: u32) -> Option<[f64; 2]> {
    let t = (22.5f64).to_radians().tan();
    let dx = (2.0 * (x as f64 + 0.5) / W as f64 - 1.0) * t * (W as f64 / H as f64);
    let dy = (1.0 - 2.0 * (y as f64 + 0.5) / H as f64) * t;
    // The plane z = 0 from (0, 0, 3) along (dx, dy, -1).
    let (px, py) = (3.0 * dx, 3.0 * dy);
    for centre in [-1.1, 1.1] {
        let (qx, qy) = ((px - centre) / 0.9, py / 0.9);
        if qx.abs() < 0.98 && qy.abs() < 0.98 {
            return Some([(1.0 + qx) / 2.0, (1.0 - qy) / 2.0]);
        }
    }
    None
}

/// KHR_texture_transform in f64: T(offset) * R(rotation, radians) * S(scale) as rows.
fn khr(offset: [f64; 2], rotation: f64, scale: [f64; 2]) -> [[f64; 3]; 2] {
    let (s, c) = rotation.sin_cos();
    [
        [c * scale[0], s * scale[1], offset[0]],
        [-s * scale[0], c * scale[1], offset[1]],
    ]
}

/// The largest difference between the rendered (u, v) and `m` applied to each pixel's (s, t);
/// and how many pixels were compared.
fn worst(img: &Rgba32f, m: [[f64; 3]; 2]) -> (f64, usize) {
    let (mut worst, mut n) = (0.0f64, 0);
    for y in 0..H {
        for x in 0..W {
            let Some([s, t]) = quad_st(x, y) else {
                continue;
            };
            let p = img.pixels[(y * W + x) as usize];
            assert_eq!(p[3], 3.0, "({x}, {y}) is on a quad");
            let (u, v) = (
                m[0][0] * s + m[0][1] * t + m[0][2],
                m[1][0] * s + m[1][1] * t + m[1][2],
            );
            worst = worst
                .max((p[0] as f64 - u).abs())
                .max((p[1] as f64 - v).abs());
            n += 1;
        }
    }
    (worst, n)
}

#[test]
fn offset_rotation_scale_are_khr_texture_transforms_t_r_s() {
    let scene = scene_from_str(&quads(
        "mapping_offset = [0.3, -0.2]\nmapping_rotation = 30.0\nmapping_scale = [2.0, 0.5]",
    ));
    let img = render_st(&scene);
    let want = khr([0.3, -0.2], 30f64.to_radians(), [2.0, 0.5]);
    let (err, n) = worst(&img, want);
    eprintln!("offset, rotation, scale: worst |(u, v) - f64| {err:.2e} over {n} pixels");
    assert!(n > 8000, "{n} pixels compared");
    // Interpolated (s, t) on an exact quad and one f32 multiply-add: a few f32 ulps of 2.
    assert!(err < 2e-5, "worst error {err}");
    // Not another order or sense: R * T * S, S * R * T, the opposite rotation.
    let (r, o) = (30f64.to_radians(), [0.3, -0.2]);
    let opposite = khr(o, -r, [2.0, 0.5]);
    let (sr, cr) = r.sin_cos();
    let r_t_s = [
        [cr * 2.0, sr * 0.5, cr * o[0] + sr * o[1]],
        [-sr * 2.0, cr * 0.5, -sr * o[0] + cr * o[1]],
    ];
    let s_r_t = [
        [cr * 2.0, sr * 2.0, 2.0 * (cr * o[0] + sr * o[1])],
        [-sr * 0.5, cr * 0.5, 0.5 * (-sr * o[0] + cr * o[1])],
    ];
    for (what, m) in [
        ("opposite rotation", opposite),
        ("R T S", r_t_s),
        ("S R T", s_r_t),
    ] {
        let (e, _) = worst(&img, m);
        assert!(e > 0.1, "{what} matches too ({e})");
    }

    // The six coefficients written out give the same image, bit for bit.
    let rows = scene.materials[0].texture_transform();
    let matrix = scene_from_str(&quads(&format!(
        "mapping_matrix = [[{:?}, {:?}, {:?}], [{:?}, {:?}, {:?}]]",
        rows[0][0], rows[0][1], rows[0][2], rows[1][0], rows[1][1], rows[1][2]
    )));
    assert_eq!(render_st(&matrix).pixels, img.pixels);
}

#[test]
fn the_linear_map_and_its_min_max_form() {
    // The lecture's min/max form: [s_min, s_max] x [t_min, t_max] = [0.25, 0.75] x [0, 1]
    // onto [u_min, u_max] x [v_min, v_max] = [-1, 3] x [2, 2.5]: a = 4 / 0.5, c = -1 - a s_min,
    // e = 0.5, f = 2.
    let (a, c) = (8.0, -1.0 - 8.0 * 0.25);
    let scene = scene_from_str(&quads(&format!(
        "mapping_matrix = [[{a:?}, 0.0, {c:?}], [0.0, 0.5, 2.0]]"
    )));
    let img = render_st(&scene);
    let (err, _) = worst(&img, [[a, 0.0, c], [0.0, 0.5, 2.0]]);
    assert!(err < 4e-5, "worst error {err}");
    // A shear too (b != 0): u = s + 2 t.
    let sheared = scene_from_str(&quads(
        "mapping_matrix = [[1.0, 2.0, 0.0], [0.0, 1.0, 0.0]]",
    ));
    let (err, _) = worst(&render_st(&sheared), [[1.0, 2.0, 0.0], [0.0, 1.0, 0.0]]);
    assert!(err < 2e-5, "worst error {err}");
}

#[test]
fn explicit_gradients_follow_the_linear_part() {
    // The cylindrical mapping samples with textureGrad (its seam-safe gradients): a checker of
    // one-texel cells whose every mip from level 1 is 0.5 grey. Scaled by 8 (and turned) the
    // texture is minified some 5 texels a pixel here (down t), so trilinear reads grey only; with
    // gradients left at the untransformed (s, t)'s it would magnify level 0's black and white.
    let scene = scene_from_str(
        r#"
[output]
width = 160
height = 160
color = "rgba32f"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 40.0
[[textures]]
name = "fine"
procedural = { kind = "checker", size = 64, cells = 64 }
[[materials]]
name = "m"
shading = "unlit"
texture = "fine"
mapping = "cylindrical"
mapping_rotation = 30.0
mapping_scale = [8.0, 8.0]
filter = { mag = "linear", min = "linear", mip = "linear" }
[[objects]]
mesh = "cylinder"
material = "m"
"#,
    );
    let img = render(&scene);
    let (mut n, mut worst) = (0, 0.0f32);
    // The middle of the cylinder's front, rows and columns well inside its outline.
    for y in 50..110 {
        for x in 50..110 {
            let p = img.pixels[(y * 160 + x) as usize];
            worst = worst.max((p[0] - 0.5).abs());
            n += 1;
        }
    }
    eprintln!("cylindrical, scale 8: worst |c - 0.5| {worst:.4} over {n} pixels");
    assert!(worst < 0.05, "worst {worst}: a level below 1 was read");
}

#[test]
fn bad_transform_keys_are_one_line_exit_2() {
    let dir = out_dir("texture_transform");
    let cases = [
        (
            "mapping_scale = [2.0, 2.0]\nmapping_matrix = [[1, 0, 0], [0, 1, 0]]",
            "materials[0].mapping_matrix: give either mapping_matrix or mapping_offset",
        ),
        (
            "mapping_offset = [nan, 0.0]",
            "materials[0].mapping_offset[0]: must be finite",
        ),
        (
            "mapping_transform = { offset = [1, 0] }",
            "mapping_transform",
        ),
        ("mapping_rule = \"center\"", "materials[0].mapping_rule"),
    ];
    for (i, (keys, want)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(
            &path,
            format!("[[materials]]\nname = \"m\"\nmapping = \"planar\"\n{keys}\n[[objects]]\nmesh = \"quad\"\nmaterial = \"m\"\n"),
        )
        .unwrap();
        let out = dir.join(format!("bad{i}.png"));
        let (code, _, stderr) = specula(
            &["render", path_str(&path), "-o", path_str(&out), "--quiet"],
            &[],
        );
        assert_eq!(code, 2, "{keys}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{keys}: {stderr}");
        assert!(
            lines[0].contains(path_str(&path)) && lines[0].contains(want),
            "{keys}: {stderr}"
        );
        assert!(!out.exists());
    }
}
