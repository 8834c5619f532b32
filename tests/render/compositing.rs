//! Writing modes on the 8-bit output's stored bits: the encode pass and [[overlays]].

use crate::common;
use common::*;
use specula::image_io::{save_png8, Rgba8};

/// A w x h PNG of one RGBA value.
fn block_png(name: &str, w: u32, h: u32, v: [u8; 4]) -> std::path::PathBuf {
    let path = out_dir("compositing").join(format!("{name}.png"));
    let img = Rgba8 {
        width: w,
        height: h,
        pixels: vec![v; (w * h) as usize],
    };
    save_png8(&path, &img).unwrap();
    path
}

/// A 64x16 image of background `bg` (linear float) and the overlays given as TOML.
fn scene(bg: f32, texture: &std::path::Path, srgb: bool, overlays: &str) -> specula::scene::Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 64
height = 16
color = "rgba32f"
depth = "d32f"
background = [{bg}, {bg}, {bg}]
[[textures]]
name = "block"
path = "{}"
color_space = "{}"
mipmaps = false
{overlays}
"#,
        texture.display(),
        if srgb { "srgb" } else { "linear" }
    ))
}

/// Render on a validated device and return the stored bits.
fn bits(scene: &specula::scene::Scene) -> Rgba8 {
    let gpu = gpu();
    let b = {
        let r = specula::render::Renderer::new(&gpu, scene).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        r.read_output_bits()
            .expect("a scene with overlays has bits")
    };
    assert_clean(&gpu);
    b
}

const MODES: [&str; 16] = [
    "clear",
    "and",
    "and_reverse",
    "copy",
    "and_inverted",
    "no_op",
    "xor",
    "or",
    "nor",
    "equivalent",
    "invert",
    "or_reverse",
    "copy_inverted",
    "or_inverted",
    "nand",
    "set",
];

#[test]
fn sixteen_modes_of_0xca_over_0xa6() {
    // Hard case 18: the background encodes to 0xA6 exactly; each mode writes a 4x4 block of
    // 0xCA (a linear texture: its stored value is the source) at x = 4 * mode.
    let bg = specula::image_io::srgb8_to_linear(0xA6);
    assert_eq!(specula::image_io::linear_to_srgb8(bg), 0xA6);
    let tex = block_png("ca", 4, 4, [0xCA, 0xCA, 0xCA, 0xCA]);
    let overlays: String = MODES
        .iter()
        .enumerate()
        .map(|(i, m)| {
            format!(
                "[[overlays]]\nimage = \"block\"\nat = [{}, 6]\nop = \"{m}\"\n",
                4 * i
            )
        })
        .collect();
    let b = bits(&scene(bg, &tex, false, &overlays));
    let want = [
        0x00, 0x82, 0x48, 0xCA, 0x24, 0xA6, 0x6C, 0xEE, 0x11, 0x93, 0x59, 0xDB, 0x35, 0xB7, 0x7D,
        0xFF,
    ];
    for (i, w) in want.iter().enumerate() {
        for y in 6..10 {
            for x in 4 * i..4 * i + 4 {
                let p = b.pixels[y * 64 + x];
                assert_eq!(
                    [p[0], p[1], p[2]],
                    [*w; 3],
                    "mode {} ({}) at ({x}, {y}): {p:02X?}",
                    i,
                    MODES[i]
                );
            }
        }
    }
    // Outside the blocks the background's bits are untouched.
    assert_eq!(b.pixels[0], [0xA6, 0xA6, 0xA6, 0xFF]);
    assert_eq!(b.pixels[15 * 64 + 63], [0xA6, 0xA6, 0xA6, 0xFF]);
}

#[test]
fn xor_twice_restores_the_image_bit_for_bit() {
    let tex = block_png("pattern", 8, 8, [0x5A, 0xC3, 0x0F, 0x81]);
    let one = "[[overlays]]\nimage = \"block\"\nat = [10, 3]\nop = \"xor\"\n";
    let none = "[[overlays]]\nimage = \"block\"\nat = [10, 3]\nop = \"no_op\"\n";
    let base = bits(&scene(0.3, &tex, false, none));
    let once = bits(&scene(0.3, &tex, false, one));
    let twice = bits(&scene(0.3, &tex, false, &format!("{one}{one}")));
    assert_ne!(base.pixels, once.pixels, "one xor changes the block");
    assert_eq!(base.pixels, twice.pixels, "two xors restore it");
}

#[test]
fn encoded_bits_equal_the_png_writer_and_blocks_clip_at_the_edges() {
    // The encode pass stores what the float path's PNG would (sRGB curve, rounded); an sRGB
    // block is written as its file's stored values; a block past the edge is clipped.
    let tex = block_png("srgb", 8, 8, [0x10, 0x80, 0xF0, 0xFF]);
    let ov = "[[overlays]]\nimage = \"block\"\nat = [-4, 12]\nop = \"copy\"\n";
    let s = scene(0.3, &tex, true, ov);
    let b = bits(&s);
    let plain = specula::image_io::linear_to_srgb8(0.3);
    assert_eq!(b.pixels[0], [plain, plain, plain, 0xFF]);
    for y in 12..16 {
        for x in 0..4 {
            assert_eq!(b.pixels[y * 64 + x], [0x10, 0x80, 0xF0, 0xFF], "({x}, {y})");
        }
        assert_eq!(b.pixels[y * 64 + 4][0], plain);
    }
    assert_eq!(b.pixels[11 * 64][0], plain);
}

#[test]
fn scenes_without_overlays_keep_their_plan() {
    let tex = block_png("plan", 4, 4, [1, 2, 3, 4]);
    let with = scene(0.3, &tex, false, "[[overlays]]\nimage = \"block\"\n");
    let mut without = with.clone();
    without.overlays.clear();
    let kinds = |s: &specula::scene::Scene| {
        let a = specula::assets::load(s).unwrap();
        let l = specula::frame::describe(s, &a);
        let names: Vec<String> = l.desc.passes.iter().map(|p| p.name.clone()).collect();
        (names, l.desc.images.len(), l.bits.is_some())
    };
    let (names, images, has_bits) = kinds(&without);
    assert!(!has_bits);
    assert_eq!(names.last().map(String::as_str), Some("output color"));
    assert!(!names
        .iter()
        .any(|n| n.starts_with("encode") || n.starts_with("overlay")));
    let (names2, images2, has_bits2) = kinds(&with);
    assert!(has_bits2);
    assert_eq!(
        images2,
        images + 2,
        "the bits image and the block's texture"
    );
    assert!(names2.contains(&"encode".to_string()) && names2.contains(&"overlay 0".to_string()));
    assert_eq!(names2.last().map(String::as_str), Some("output bits"));
}

#[test]
fn overlays_with_an_exr_output_are_an_input_error() {
    let dir = out_dir("compositing");
    let tex = block_png("exr", 4, 4, [1, 2, 3, 4]);
    let toml = dir.join("overlay_exr.toml");
    std::fs::write(
        &toml,
        format!(
            "[output]\nwidth = 16\nheight = 16\n[[textures]]\nname = \"cursor\"\npath = \"{}\"\n[[overlays]]\n",
            tex.display()
        ),
    )
    .unwrap();
    let out = dir.join("overlay.exr");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(&["render", path_str(&toml), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("overlay_exr.toml") && err.contains("overlays"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn overlays_example_matches_golden() {
    // At its own size: overlays are placed in pixels.
    let scene = specula::scene::load(&manifest().join("scenes/overlays.toml")).unwrap();
    let gpu = gpu();
    let img = {
        let r = specula::render::Renderer::new(&gpu, &scene).unwrap();
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    check_golden("overlays", &img, 0.02);
}

#[test]
fn writing_modes_keep_the_stored_alpha() {
    let tex = block_png("alpha", 4, 4, [0xFF, 0x00, 0xFF, 0xFF]);
    let ov = "[[overlays]]\nimage = \"block\"\nat = [0, 0]\nop = \"xor\"\n[[overlays]]\nimage = \"block\"\nat = [8, 0]\nop = \"clear\"\n";
    let b = bits(&scene(0.3, &tex, false, ov));
    let plain = specula::image_io::linear_to_srgb8(0.3);
    assert_eq!(b.pixels[0], [!plain, plain, !plain, 0xFF]);
    assert_eq!(b.pixels[8], [0, 0, 0, 0xFF]);
}

/// 32x16: an opaque quad at z = 0.5 over the left half, a logic-op quad at z = 0 behind it
/// covering the whole view, colour `c` (unlit).
fn logic_scene(bg: f32, c: f32, op: &str) -> specula::scene::Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 32
height = 16
color = "rgba32f"
depth = "d32f"
background = [{bg}, {bg}, {bg}]
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 20.0
[[materials]]
name = "wall"
shading = "unlit"
color = [0.5, 0.5, 0.5]
[[materials]]
name = "ink"
shading = "unlit"
color = [{c}, {c}, {c}]
logic_op = "{op}"
[[objects]]
mesh = "quad"
material = "wall"
scale = [2.0, 2.0, 1.0]
translate = [-2.0, 0.0, 0.5]
[[objects]]
mesh = "quad"
material = "ink"
scale = [8.0, 8.0, 1.0]
"#
    ))
}

#[test]
fn logic_op_material_draws_onto_the_stored_bits_depth_tested() {
    let bg = specula::image_io::srgb8_to_linear(0xA6);
    let ink = specula::image_io::srgb8_to_linear(0xCA);
    let wall = specula::image_io::linear_to_srgb8(0.5);
    let b = bits(&logic_scene(bg, ink, "xor"));
    // Right: the ink's stored value 0xCA XOR the background's 0xA6; left: the nearer wall
    // hides the ink (depth test), its bits untouched.
    assert_eq!(b.pixels[8 * 32 + 28], [0x6C, 0x6C, 0x6C, 0xFF]);
    assert_eq!(b.pixels[8 * 32 + 2], [wall, wall, wall, 0xFF]);
    let and = bits(&logic_scene(bg, ink, "and"));
    assert_eq!(and.pixels[8 * 32 + 28][0], 0x82);
}
