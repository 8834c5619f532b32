//! Shared test helpers: a validated device, golden images compared with FLIP, data paths.
#![allow(dead_code)]

use specula::image_io::{self, Rgba32f};
use specula::vk::{Gpu, GpuOptions};
use std::path::{Path, PathBuf};

/// A device with the validation layer and synchronization validation on. Tests fail on any
/// message it reports: call [`assert_clean`] at the end.
pub fn gpu() -> Gpu {
    let opts = GpuOptions {
        validate: true,
        device: std::env::var("SPECULA_DEVICE").ok(),
    };
    Gpu::new(&opts).unwrap_or_else(|e| {
        panic!("cannot open a validated Vulkan device: {e:#} (run scripts/setup.sh)")
    })
}

/// Fail if the validation layer reported anything.
pub fn assert_clean(gpu: &Gpu) {
    let m = gpu.messages();
    assert!(
        m.is_empty(),
        "the validation layer reported {} message(s):\n{}",
        m.len(),
        m.iter()
            .map(|m| m.to_string())
            .collect::<Vec<_>>()
            .join("\n")
    );
}

pub fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// ../shared/data, or $SPECULA_DATA. None (with the reason printed) when absent.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("SPECULA_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest().join("../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "skipped: test data not found at {} (set SPECULA_DATA)",
            dir.display()
        );
        None
    }
}

/// A scratch directory for this test's outputs.
pub fn out_dir(test: &str) -> PathBuf {
    let d = manifest().join("target/test-out").join(test);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Compare `actual` with tests/golden/NAME.png by mean FLIP. A missing golden is written only
/// when SPECULA_BLESS=1, and fails under CI=true; on a mismatch NAME-actual.png and
/// NAME-diff.png are written beside the golden's output directory.
pub fn check_golden(name: &str, actual: &Rgba32f, max_flip: f64) {
    let golden = manifest().join("tests/golden").join(format!("{name}.png"));
    let bless = std::env::var("SPECULA_BLESS").is_ok_and(|v| v == "1");
    if bless {
        image_io::save_png_srgb(&golden, actual).unwrap();
        eprintln!("blessed {}", golden.display());
        return;
    }
    if !golden.exists() {
        let out = out_dir("golden").join(format!("{name}-actual.png"));
        image_io::save_png_srgb(&out, actual).unwrap();
        panic!(
            "missing golden {} (wrote {}); re-run with SPECULA_BLESS=1 to create it",
            golden.display(),
            out.display()
        );
    }
    let expected = image_io::load_linear(&golden).unwrap();
    // Compare what a PNG holds: quantise the actual image the same way.
    let quantised = roundtrip_png(actual);
    let stats = specula::metrics::compare(&expected, &quantised).unwrap();
    if stats.mean_flip > max_flip {
        let dir = out_dir("golden");
        image_io::save_png_srgb(&dir.join(format!("{name}-actual.png")), actual).unwrap();
        let (_, map) = specula::metrics::flip(&expected, &quantised).unwrap();
        image_io::save_png_srgb(&dir.join(format!("{name}-diff.png")), &map).unwrap();
        panic!(
            "{name}: mean FLIP {:.5} > {max_flip} (rmse {:.5}); see {}",
            stats.mean_flip,
            stats.rmse,
            dir.display()
        );
    }
}

/// The image after an sRGB 8-bit round trip, as a PNG golden stores it.
pub fn roundtrip_png(img: &Rgba32f) -> Rgba32f {
    Rgba32f {
        width: img.width,
        height: img.height,
        pixels: img
            .pixels
            .iter()
            .map(|p| {
                [
                    image_io::srgb8_to_linear(image_io::linear_to_srgb8(p[0])),
                    image_io::srgb8_to_linear(image_io::linear_to_srgb8(p[1])),
                    image_io::srgb8_to_linear(image_io::linear_to_srgb8(p[2])),
                    p[3],
                ]
            })
            .collect(),
    }
}

/// scenes/simple.toml, the scene most tests and benches use (the built-in showcase until
/// issue 15; its golden is tests/golden/simple.png).
pub fn simple_scene() -> specula::scene::Scene {
    specula::scene::load(&manifest().join("scenes/simple.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// Run the specula binary; returns (status, stdout, stderr).
pub fn specula(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    specula_in(&manifest(), args, env)
}

/// As [`specula`], in the working directory `dir`. The validation layer and synchronization
/// validation are on (`SPECULA_VALIDATE=1`, exit 3 on any message) unless `env` says otherwise.
pub fn specula_in(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_specula"));
    cmd.args(args).current_dir(dir).env("SPECULA_VALIDATE", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run specula");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

pub fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Parse a scene from TOML text (relative paths resolve against tests/).
pub fn scene_from_str(toml: &str) -> specula::scene::Scene {
    specula::scene::parse_str(toml, &manifest().join("tests/inline.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Render `scene` once on a validated device; fails on any validation message.
pub fn render(scene: &specula::scene::Scene) -> Rgba32f {
    let gpu = gpu();
    let img = {
        let r = specula::render::Renderer::new(&gpu, scene).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    img
}

/// Render `scene` with `options` on a validated device: the image and the plan's pass names
/// in order.
pub fn render_opts(
    scene: &specula::scene::Scene,
    assets: &specula::assets::Assets,
    options: specula::features::RenderOptions,
) -> (Rgba32f, Vec<String>) {
    let gpu = gpu();
    let (img, names) = {
        let r = specula::render::Renderer::with_options(&gpu, scene, assets, options)
            .unwrap_or_else(|e| panic!("{e:#}"));
        let names = r
            .plan()
            .order
            .iter()
            .map(|id| r.layout.desc.pass(*id).name.clone())
            .collect();
        r.run().unwrap();
        (r.read_output().unwrap(), names)
    };
    assert_clean(&gpu);
    (img, names)
}

/// The mean, in f64, of the scene's samples each rendered alone as a single-sample frame.
pub fn mean_of_single_samples(
    scene: &specula::scene::Scene,
    assets: &specula::assets::Assets,
) -> Vec<[f64; 4]> {
    let n = scene.output.samples as usize;
    let mut sum = vec![[0.0f64; 4]; (scene.output.width * scene.output.height) as usize];
    for k in 0..n {
        let options = specula::features::RenderOptions {
            only_sample: Some(k),
            ..Default::default()
        };
        let (img, names) = render_opts(scene, assets, options);
        assert!(
            !names.iter().any(|n| n.starts_with("accumulate")),
            "sample {k} alone is the single-sample plan: {names:?}"
        );
        for (s, p) in sum.iter_mut().zip(&img.pixels) {
            for c in 0..4 {
                s[c] += p[c] as f64;
            }
        }
    }
    sum.iter().map(|s| s.map(|v| v / n as f64)).collect()
}

/// The largest difference, over pixels and channels, between `a` and an f64 reference.
pub fn max_difference(a: &Rgba32f, mean: &[[f64; 4]]) -> f64 {
    a.pixels
        .iter()
        .zip(mean)
        .flat_map(|(p, m)| (0..4).map(move |c| (p[c] as f64 - m[c]).abs()))
        .fold(0.0, f64::max)
}

/// A PNG header claiming `w` x `h` (grey, 8 bits) with one empty IDAT: never decodable, so an
/// error from anything that reads only the header (the size rule, the budget) shows.
pub fn png_header(w: u32, h: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut c = kind.to_vec();
        c.extend_from_slice(data);
        out.extend_from_slice(&c);
        out.extend_from_slice(&crc32(&c).to_be_bytes());
    }
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(
        &mut out,
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    );
    chunk(&mut out, b"IEND", &[]);
    out
}

/// The CRC-32 of PNG chunks (ISO 3309, as zlib's).
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
