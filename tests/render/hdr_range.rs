//! Issue 11 item 1: valid HDR input above half-float range (65504) must never become Inf or
//! NaN. The real beach sky (spiaggia_di_mondello_1k.hdr, whose sun is above 65504) seen
//! directly, through `reflect = "environment"`, a curved and a flat mirror, with 1 and 16
//! samples, and through `envmap` to each layout; and a built EXR of 0.5 with one texel of
//! 70000 as an environment, a mip-mapped texture and through `envmap`.

use crate::common;
use common::*;
use glam::DVec3;
use specula::cli::{convert_envmap, ToLayout};
use specula::envmap;
use specula::image_io::{self, Rgba32f};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Pixels with any non-finite channel.
fn non_finite(img: &Rgba32f) -> usize {
    img.pixels
        .iter()
        .filter(|p| p.iter().any(|v| !v.is_finite()))
        .count()
}

fn sky() -> Option<PathBuf> {
    let p = data_dir()?.join("bevy-assets/spiaggia_di_mondello_1k.hdr");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

/// The direction of the brightest texel of a lat-long .hdr (pixel centres at (x + 0.5) / w,
/// the layout SCENE-FORMAT.md gives non-EXR lat-long maps), with its value.
fn sun(path: &Path) -> (DVec3, f32) {
    let img = image_io::load_linear(path).unwrap();
    let (i, v) = img
        .pixels
        .iter()
        .map(|p| p[0].max(p[1]).max(p[2]))
        .enumerate()
        .fold((0, 0.0f32), |a, (i, v)| if v > a.1 { (i, v) } else { a });
    let (x, y) = (i as u32 % img.width, i as u32 / img.width);
    let s = (x as f64 + 0.5) / img.width as f64;
    let t = (y as f64 + 0.5) / img.height as f64;
    let lon = 2.0 * PI * (0.5 - s);
    let theta = PI * t;
    (
        DVec3::new(
            theta.sin() * lon.sin(),
            theta.cos(),
            theta.sin() * lon.cos(),
        ),
        v,
    )
}

fn v3(d: DVec3) -> String {
    format!("[{}, {}, {}]", d.x, d.y, d.z)
}

#[derive(Clone, Copy, Debug)]
enum View {
    /// The camera looks straight at the sun.
    Direct,
    /// A sphere with `reflect = "environment"`, the sun behind the camera.
    Environment,
    /// A sphere with `reflect = "mirror"` (a cube-map pre-pass).
    CurvedMirror,
    /// A floor plane with `reflect = "mirror"` (the mirrored camera), seen at the sun's angle.
    FlatMirror,
}

fn scene(env: &Path, sun: DVec3, view: View, samples: u32) -> String {
    let (camera, object) = match view {
        View::Direct => (
            format!("position = [0, 0, 0]\nlook_at = {}", v3(sun)),
            String::new(),
        ),
        View::Environment | View::CurvedMirror => (
            format!("position = {}\nlook_at = [0, 0, 0]", v3(sun * 3.0)),
            format!(
                "[[materials]]\nname = \"m\"\nshading = \"unlit\"\ncolor = [0, 0, 0]\nreflect = \"{}\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"m\"\n",
                if matches!(view, View::Environment) { "environment" } else { "mirror" }
            ),
        ),
        View::FlatMirror => (
            format!(
                "position = {}\nlook_at = [0, 0, 0]",
                v3(DVec3::new(-sun.x, sun.y, -sun.z) * 3.0)
            ),
            "[[materials]]\nname = \"m\"\nshading = \"unlit\"\ncolor = [0, 0, 0]\nreflect = \"mirror\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"plane\"\nmaterial = \"m\"\nscale = 4.0\n".into(),
        ),
    };
    format!(
        "[output]\nwidth = 96\nheight = 64\nsamples = {samples}\n[camera]\n{camera}\nfov_y = 40.0\n[[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0]\n[environment]\nequirect = \"{}\"\nshow = true\n{object}",
        env.display()
    )
}

#[test]
fn beach_sky_renders_finite_in_every_view() {
    let Some(path) = sky() else { return };
    let (dir, peak) = sun(&path);
    println!("sun at {dir:?}, peak {peak}");
    assert!(peak > 65504.0, "the sky's sun is above half range: {peak}");
    let gpu = gpu();
    let mut bad = Vec::new();
    for view in [
        View::Direct,
        View::Environment,
        View::CurvedMirror,
        View::FlatMirror,
    ] {
        for samples in [1, 16] {
            let s = scene_from_str(&scene(&path, dir, view, samples));
            let r = specula::render::Renderer::new(&gpu, &s).unwrap_or_else(|e| panic!("{e:#}"));
            r.run().unwrap();
            let img = r.read_output().unwrap();
            drop(r);
            let n = non_finite(&img);
            // The sun reaches the image: its brightest pixel keeps what the format holds
            // (the clamp does not darken it more than RGBA16F forces).
            let max = img
                .pixels
                .iter()
                .flat_map(|p| p[..3].iter().copied())
                .filter(|v| v.is_finite())
                .fold(0.0f32, f32::max);
            println!("{view:?}, {samples} samples: {n} non-finite pixels, brightest {max}");
            if n > 0 {
                bad.push(format!("{view:?} x{samples}: {n}"));
            }
            // (Elsewhere the sky is below 100; the reflections minify the sun's few texels.)
            assert!(
                max > 100.0,
                "{view:?} x{samples}: the sun is not seen ({max})"
            );
        }
    }
    assert_clean(&gpu);
    assert!(bad.is_empty(), "non-finite pixels: {bad:?}");
}

/// A 64x32 lat-long EXR of 0.5 with one texel of 70000 (written here with the `exr` crate).
fn hot_exr(value: f32) -> PathBuf {
    use exr::prelude::write_rgba_file;
    let p = out_dir("hdr_range").join(format!("hot-{value}.exr"));
    let (w, h) = (64usize, 32usize);
    write_rgba_file(&p, w, h, |x, y| {
        if (x, y) == (20, 12) {
            (value, value, value, 1.0f32)
        } else {
            (0.5, 0.5, 0.5, 1.0)
        }
    })
    .unwrap();
    p
}

#[test]
fn exr_texel_of_70000_stays_finite_as_environment_texture_and_conversion() {
    let hot = hot_exr(70000.0);
    let gpu = gpu();
    let mut bad = Vec::new();
    // As an environment, seen directly and reflected by a sphere, 1 and 16 samples.
    for samples in [1, 16] {
        let toml = format!(
            "[output]\nwidth = 64\nheight = 64\nsamples = {samples}\n[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov_y = 60.0\n[environment]\nequirect = \"{}\"\nshow = true\n[[materials]]\nname = \"m\"\nshading = \"unlit\"\ncolor = [0, 0, 0]\nreflect = \"environment\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"m\"\n",
            hot.display()
        );
        let s = scene_from_str(&toml);
        let r = specula::render::Renderer::new(&gpu, &s).unwrap();
        r.run().unwrap();
        let n = non_finite(&r.read_output().unwrap());
        println!("environment x{samples}: {n} non-finite pixels");
        if n > 0 {
            bad.push(format!("environment x{samples}: {n}"));
        }
    }
    // As a mip-mapped texture on a quad that is minified (the mips average the hot texel).
    for samples in [1, 16] {
        let toml = format!(
            "[output]\nwidth = 48\nheight = 48\nsamples = {samples}\n[camera]\nposition = [0, 0, 6]\nlook_at = [0, 0, 0]\nfov_y = 30.0\n[[textures]]\nname = \"t\"\npath = \"{}\"\ncolor_space = \"linear\"\nmipmaps = true\n[[materials]]\nname = \"m\"\nshading = \"unlit\"\ntexture = \"t\"\nfilter = {{ mag = \"linear\", min = \"linear\", mip = \"linear\" }}\n[[objects]]\nmesh = \"quad\"\nmaterial = \"m\"\nrotate = [60, 0, 0]\n",
            hot.display()
        );
        let s = scene_from_str(&toml);
        let r = specula::render::Renderer::new(&gpu, &s).unwrap();
        r.run().unwrap();
        let n = non_finite(&r.read_output().unwrap());
        println!("texture x{samples}: {n} non-finite pixels");
        if n > 0 {
            bad.push(format!("texture x{samples}: {n}"));
        }
    }
    // Through `envmap` (the same conversion the command runs) to each layout, and the sky too.
    let mut sources = vec![hot.clone()];
    sources.extend(sky());
    for src in &sources {
        let asset = envmap::load_file(src).unwrap();
        for to in [ToLayout::Cube, ToLayout::Latlong, ToLayout::Sphere] {
            let exr_latlong = true;
            let img = convert_envmap(&gpu, &asset, to, None, exr_latlong).unwrap();
            let n = non_finite(&img);
            let name = src.file_name().unwrap().to_string_lossy();
            println!("envmap {name} --to {to:?}: {n} non-finite pixels");
            if n > 0 {
                bad.push(format!("envmap {name} {to:?}: {n}"));
            }
        }
    }
    assert_clean(&gpu);
    assert!(bad.is_empty(), "non-finite pixels: {bad:?}");
}

#[test]
fn clamp_keeps_finite_values_and_the_largest_half() {
    // The upload rule: finite values above the format's range become its largest value
    // (65504 for RGBA16F), never Inf; values inside keep their nearest half.
    let img = Rgba32f {
        width: 4,
        height: 1,
        pixels: vec![
            [70000.0, 65504.0, 65519.0, 1.0],
            [-70000.0, 0.5, 1e30, 1.0],
            [f32::INFINITY, f32::NAN, f32::NEG_INFINITY, 1.0],
            [65520.0, 60000.0, 1.0e-8, 1.0],
        ],
    };
    let t = specula::assets::TextureData::from_rgba32f(&img);
    let halves: Vec<f32> = t
        .bytes
        .chunks(2)
        .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
        .collect();
    assert!(halves.iter().all(|v| v.is_finite()), "{halves:?}");
    assert_eq!(&halves[0..3], &[65504.0, 65504.0, 65504.0]);
    assert_eq!(&halves[4..7], &[-65504.0, 0.5, 65504.0]);
    assert_eq!(&halves[8..11], &[65504.0, 0.0, 0.0]);
    assert_eq!(halves[12], 65504.0);
    assert_eq!(halves[13], half::f16::from_f32(60000.0).to_f32());
}
