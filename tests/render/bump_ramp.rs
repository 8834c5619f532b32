//! Issue 11 item 3: a bump map from 8-bit heights must shade smoothly. A quad with a linear
//! 8-bit height ramp (texel x holds the byte x, 256 texels wide) under one directional light
//! shades as the tilted plane: one value, computed here analytically, to within 1% at every
//! pixel away from the map's border, minified (mipmapped) and magnified.

use crate::common;
use common::*;
use specula::image_io::{self, Rgba8};

type V3 = [f64; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn normalize(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}

/// The ramp as an 8-bit PNG: texel (x, y) holds x in every colour channel.
fn ramp_png() -> std::path::PathBuf {
    let path = out_dir("bump_ramp").join("ramp8.png");
    let pixels = (0..256 * 16)
        .map(|i| {
            let v = (i % 256) as u8;
            [v, v, v, 255]
        })
        .collect();
    image_io::save_png8(
        &path,
        &Rgba8 {
            width: 256,
            height: 16,
            pixels,
        },
    )
    .unwrap();
    path
}

const SCALE: f64 = 0.5;
const TO_LIGHT: V3 = [0.6, 0.0, 0.8];

/// The exact shade: the quad spans x in [-1, 1] with s = (1 + x)/2, and the texel centred at
/// s = (x + 1/2)/256 holds h = x/255, so between centres dh/ds = 256/255 and the displaced
/// surface z = SCALE * h has dz/dx = SCALE * (256/255) / 2. Its normal is (-dz/dx, 0, 1),
/// normalised; white, no ambient, no specular: the pixel is n'.l.
fn expected() -> f64 {
    let a = SCALE * (256.0 / 255.0) / 2.0;
    dot(normalize([-a, 0.0, 1.0]), normalize(TO_LIGHT))
}

/// Render the quad head-on at `size` x `size` (fov 60 from z = 2: the quad is 0.866 of the
/// image wide) and return the red channel of the pixels whose centre lies at s, t in
/// [0.05, 0.95] (clear of the map's border, where the clamped ramp flattens).
fn shade(size: u32, mipmaps: bool) -> Vec<f64> {
    let l = normalize(TO_LIGHT);
    let toml = format!(
        r#"
[output]
width = {size}
height = {size}
color = "rgba32f"
background = [0.0, 0.0, 0.0]
[camera]
position = [0.0, 0.0, 2.0]
look_at = [0.0, 0.0, 0.0]
fov_y = 60.0
[ambient]
color = [0.0, 0.0, 0.0]
[[lights]]
kind = "directional"
direction = [{}, {}, {}]
[[textures]]
name = "h"
path = "{}"
color_space = "linear"
mipmaps = {mipmaps}
[[materials]]
name = "bumped"
specular = [0.0, 0.0, 0.0]
filter = {{ mag = "linear", min = "linear", mip = "{}", wrap = "clamp" }}
bump = {{ height = "h", scale = {SCALE} }}
[[objects]]
mesh = "quad"
material = "bumped"
"#,
        -l[0],
        -l[1],
        -l[2],
        ramp_png().display(),
        if mipmaps { "linear" } else { "none" },
    );
    let img = render(&scene_from_str(&toml));
    let half = 2.0 * (30f64).to_radians().tan();
    let mut out = Vec::new();
    for py in 0..size {
        for px in 0..size {
            let x = ((px as f64 + 0.5) / size as f64 * 2.0 - 1.0) * half;
            let y = (1.0 - (py as f64 + 0.5) / size as f64 * 2.0) * half;
            let (s, t) = ((1.0 + x) / 2.0, (1.0 - y) / 2.0);
            if (0.05..=0.95).contains(&s) && (0.05..=0.95).contains(&t) {
                out.push(img.pixels[(py * size + px) as usize][0] as f64);
            }
        }
    }
    out
}

fn check(name: &str, v: &[f64]) {
    let want = expected();
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "{name}: {} pixels, min {min:.4}, max {max:.4}, mean {mean:.4}; expected {want:.4}",
        v.len()
    );
    assert!(v.len() > 1000, "{name}: too few pixels ({})", v.len());
    for (lo_hi, x) in [("min", min), ("max", max)] {
        let e = (x - want).abs() / want;
        assert!(
            e < 0.01,
            "{name}: {lo_hi} {x} is {:.2}% from {want}",
            100.0 * e
        );
    }
}

#[test]
fn eight_bit_ramp_shades_flat_when_minified() {
    // 256 texels over about 139 pixels: the footprint is about 1.8 texels, trilinear.
    check("minified (160 px, mipmapped)", &shade(160, true));
}

#[test]
fn eight_bit_ramp_shades_flat_when_magnified() {
    // 256 texels over about 554 pixels: bilinear between texels.
    check("magnified (640 px)", &shade(640, false));
}

#[test]
fn eight_bit_ramp_shades_flat_near_one_texel_per_pixel() {
    // About 0.98 texels per pixel, mipmapped: the footprint straddles mip 0 and 1.
    check("about 1:1 (300 px, mipmapped)", &shade(300, true));
}
