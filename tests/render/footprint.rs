//! `filter.footprint`: the shader's own footprint filter (shaders/common/footprint.glsl).
//! Against independent references: the filter study's supersampled image (mipmapping off,
//! box-averaged), and a texture constant along one axis under a footprint magnified across
//! it, where averaging along the footprint's major axis must give the level-0 lookup itself.

use crate::common;
use common::*;
use specula::bench::filters;
use specula::image_io::Rgba32f;

#[test]
fn footprint_is_nearer_the_supersampled_reference_than_trilinear() {
    // The filter study's scene (receding checker strips) at half size; the study renders
    // each mode on this validated device and compares it with the 8x8 supersampled reference.
    let mut scene = specula::scene::load(&manifest().join("scenes/filtering.toml")).unwrap();
    scene.output.width = 320;
    scene.output.height = 180;
    let gpu = gpu();
    let rows = filters::run(&gpu, &scene, 1, 8).unwrap();
    assert_clean(&gpu);
    let row = |name: &str| rows.iter().find(|r| r.mode == name).unwrap();
    let tri = &row("trilinear").stats;
    let aniso = &row("trilinear+aniso16").stats;
    for name in ["footprint4", "footprint16"] {
        let fp = &row(name).stats;
        assert!(
            fp.psnr > tri.psnr + 2.0 && fp.psnr > aniso.psnr + 2.0,
            "{name}: PSNR {} vs trilinear {}, aniso16 {}",
            fp.psnr,
            tri.psnr,
            aniso.psnr
        );
        assert!(fp.mean_flip < tri.mean_flip, "{name}: {fp:?} vs {tri:?}");
    }
}

/// A 64 x 64 texture of alternating black and white columns: constant along t.
fn columns_png() -> std::path::PathBuf {
    let (w, h) = (64, 64);
    let img = Rgba32f {
        width: w,
        height: h,
        pixels: (0..w * h)
            .map(|i| {
                let v = (i % w % 2) as f32;
                [v, v, v, 1.0]
            })
            .collect(),
    };
    let path = out_dir("footprint").join("columns.png");
    specula::image_io::save_png_srgb(&path, &img).unwrap();
    path
}

/// A quad facing the camera, 128 px square in a 160 px image, turned `turn` degrees about the
/// view axis: with mapping_scale (1, 8) on the 64-texel texture every pixel's footprint has
/// axes of 0.5 texels along s and 4 along t (whatever the turn), the same everywhere.
fn quad_scene(png: &std::path::Path, filter: &str, turn: f32) -> specula::scene::Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 160
height = 160
color = "rgba32f"
background = [0.0, 0.0, 1.0]
[camera]
position = [0.0, 0.0, 1.25]
look_at = [0.0, 0.0, 0.0]
fov_y = 90.0
[[textures]]
name = "columns"
path = {png:?}
color_space = "linear"
[[materials]]
name = "m"
shading = "unlit"
texture = "columns"
mapping_scale = [1.0, 8.0]
filter = {filter}
[[objects]]
mesh = "quad"
material = "m"
rotate = [0.0, 0.0, {turn}]
"#
    ))
}

/// The mean absolute difference of the first channel over the central 80 x 80 pixels (inside
/// the quad at any turn).
fn central_difference(a: &Rgba32f, b: &Rgba32f) -> f64 {
    let mut sum = 0.0;
    for y in 40..120 {
        for x in 40..120 {
            let i = (y * a.width + x) as usize;
            sum += f64::from((a.pixels[i][0] - b.pixels[i][0]).abs());
        }
    }
    sum / 6400.0
}

#[test]
fn the_lod_comes_from_the_minor_axis_and_the_taps_lie_along_the_major() {
    let png = columns_png();
    // The CPU twin of the tap formula for this footprint: 8 taps one half texel apart along t
    // at LOD -1 (level 0); capped at 2 taps, each covers 2 texels along t: LOD 1.
    let taps = specula::footprint::taps([0.5, 0.0], [0.0, 4.0], 16);
    assert_eq!(taps.len(), 8);
    assert!(taps.iter().all(|t| t.lod <= 0.0 && t.offset[0] == 0.0));
    let capped = specula::footprint::taps([0.5, 0.0], [0.0, 4.0], 2);
    assert!(capped.iter().all(|t| (t.lod - 1.0).abs() < 1e-9));
    for turn in [0.0, 30.0, 45.0] {
        let level0 = render(&quad_scene(&png, r#"{ mip = "none" }"#, turn));
        let footprint = render(&quad_scene(&png, "{ footprint = 16 }", turn));
        let trilinear = render(&quad_scene(&png, "{}", turn));
        let capped = render(&quad_scene(&png, "{ footprint = 2 }", turn));
        // Across the footprint (0.5 texels along s) the texture is magnified: level 0,
        // bilinear. Along it the texture is constant: every tap on the major axis (t) reads
        // that same lookup, whatever the turn. Taps along the longer gradient instead (the
        // parallelogram's edge, which leans into s at a turn) differ by 0.008 at 30 degrees
        // and 0.02 at 45 (tried); this lavapipe gives 2e-8.
        let d = central_difference(&footprint, &level0);
        assert!(d < 0.002, "turn {turn}: footprint vs level 0: {d}");
        // Trilinear takes its LOD from the longer gradient (level 2, grey): the columns are
        // lost. So is the capped footprint's level 1.
        let t = central_difference(&trilinear, &level0);
        assert!(
            t > 0.15,
            "turn {turn}: trilinear vs level 0: {t} (the case is vacuous)"
        );
        let grey = Rgba32f {
            width: 160,
            height: 160,
            pixels: vec![[0.5, 0.5, 0.5, 1.0]; 160 * 160],
        };
        let c = central_difference(&capped, &grey);
        assert!(
            c < 0.01,
            "turn {turn}: capped footprint vs level 1 (0.5): {c}"
        );
    }
}

#[test]
fn degenerate_footprints_give_finite_pixels() {
    // A checker plane seen from 1e-3 above it out to 1000 units (near edge-on: huge gradients
    // along t, ratios far beyond the cap), and the same with mapping_scale 1e-30 (gradients of
    // 0 after rounding) and 1e30 (gradients beyond the clamp).
    for scale in ["[1.0, 1.0]", "[1e-30, 1e-30]", "[1e30, 1e30]"] {
        let scene = scene_from_str(&format!(
            r#"
[output]
width = 96
height = 64
color = "rgba32f"
background = [0.3, 0.4, 0.6]
[camera]
position = [0.0, 0.001, 0.0]
look_at = [0.0, 0.0, -1000.0]
fov_y = 40.0
near = 0.0001
far = 5000.0
[[textures]]
name = "checker"
procedural = {{ kind = "checker", size = 256, cells = 16 }}
[[materials]]
name = "m"
shading = "unlit"
texture = "checker"
mapping_scale = {scale}
filter = {{ footprint = 16 }}
[[objects]]
mesh = "plane"
material = "m"
translate = [0.0, 0.0, -1000.0]
scale = [1000.0, 1.0, 1000.0]
"#
        ));
        let img = render(&scene);
        let bad = img
            .pixels
            .iter()
            .filter(|p| p.iter().any(|c| !c.is_finite()))
            .count();
        assert_eq!(bad, 0, "mapping_scale {scale}: {bad} non-finite pixels");
        // The plane covers the lower half of the view: grey checker there, not the background.
        let plane = img.pixels[((img.height - 2) * img.width) as usize];
        assert!(plane[0] == plane[2], "mapping_scale {scale}: {plane:?}");
    }
}

#[test]
fn the_normal_map_is_read_through_the_footprint_too() {
    // A constant, tilted normal map on a receding lit quad (footprints of several taps): any
    // filter whose weights sum to one reads the same normal, so the footprint's shading equals
    // trilinear's. A wrong texture, or weights off one, tilts the normal and the shading.
    let (w, h) = (32, 32);
    let img = Rgba32f {
        width: w,
        height: h,
        pixels: vec![[0.8, 0.55, 0.9, 1.0]; (w * h) as usize],
    };
    let path = out_dir("footprint").join("tilted-normal.png");
    specula::image_io::save_png_srgb(&path, &img).unwrap();
    let scene = |filter: &str| {
        scene_from_str(&format!(
            r#"
[output]
width = 96
height = 96
color = "rgba32f"
[camera]
position = [0.0, 0.0, 2.5]
look_at = [0.0, 0.0, 0.0]
[ambient]
color = [0.0, 0.0, 0.0]
[[lights]]
kind = "directional"
direction = [-0.3, -0.2, -1.0]
[[textures]]
name = "n"
path = {path:?}
color_space = "linear"
[[materials]]
name = "m"
specular = [0.0, 0.0, 0.0]
mapping_scale = [6.0, 6.0]
normal_map = "n"
filter = {filter}
[[objects]]
mesh = "quad"
material = "m"
rotate = [-75.0, 0.0, 0.0]
"#
        ))
    };
    let trilinear = render(&scene("{}"));
    let footprint = render(&scene("{ footprint = 16 }"));
    let lit = trilinear.pixels.iter().filter(|p| p[0] > 0.05).count();
    assert!(lit > 500, "the quad covers {lit} lit pixels");
    let worst = trilinear
        .pixels
        .iter()
        .zip(&footprint.pixels)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[2] - b[2]).abs()))
        .fold(0f32, f32::max);
    assert!(worst < 2e-3, "largest difference {worst}");
}
