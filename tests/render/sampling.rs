//! Texture sampling against a CPU reference sampler in f64 that implements Vulkan's filtering
//! (nearest/linear, the three wrap modes, LOD and mip selection), with CTS-style bounds from the
//! device's subTexelPrecisionBits and mipmapPrecisionBits; and hard cases 1 to 7 of
//! ../shared/HARD-CASES.md.
//!
//! Each test draws a custom screen-filling quad (object space = view space: the camera sits at
//! the origin looking down -Z with a 90 degree field of view, the quad at z = -1 spans NDC
//! [-1, 1]^2) whose UVs run over a chosen range, so pixel (i, j) samples at a known (u, v) with a
//! known LOD. Output is rgba32f, unlit: nothing is quantised after the sampler.

use crate::common;
use common::*;
use specula::assets::Vertex;
use specula::assets::{self, Assets, MeshData};
use specula::image_io::Rgba32f;
use specula::render::Renderer;
use specula::vk::Gpu;

const W: u32 = 64;

/// A texture as f64 RGBA levels, level 0 first.
#[derive(Clone)]
struct Tex {
    levels: Vec<Level>,
}

#[derive(Clone)]
struct Level {
    w: usize,
    h: usize,
    px: Vec<[f64; 4]>,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Wrap {
    Repeat,
    Mirror,
    Clamp,
}

impl Wrap {
    fn name(self) -> &'static str {
        match self {
            Wrap::Repeat => "repeat",
            Wrap::Mirror => "mirror",
            Wrap::Clamp => "clamp",
        }
    }
    fn apply(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        (match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let t = i.rem_euclid(2 * n);
                if t >= n {
                    2 * n - 1 - t
                } else {
                    t
                }
            }
        }) as usize
    }
}

impl Level {
    fn texel(&self, i: i64, j: i64, wrap: Wrap) -> [f64; 4] {
        self.px[wrap.apply(j, self.h) * self.w + wrap.apply(i, self.w)]
    }

    /// Vulkan's nearest or linear filter at normalised (u, v); `shift` moves the unnormalised
    /// coordinate (in texels) and `frac_err` the linear weights, for the precision bounds.
    fn sample(
        &self,
        u: f64,
        v: f64,
        linear: bool,
        wrap: Wrap,
        shift: [f64; 2],
        werr: f64,
    ) -> [f64; 4] {
        let x = u * self.w as f64 + shift[0];
        let y = v * self.h as f64 + shift[1];
        if !linear {
            return self.texel(x.floor() as i64, y.floor() as i64, wrap);
        }
        let (x0, y0) = ((x - 0.5).floor(), (y - 0.5).floor());
        let a = ((x - 0.5 - x0) + werr).clamp(0.0, 1.0);
        let b = ((y - 0.5 - y0) + werr).clamp(0.0, 1.0);
        let (i, j) = (x0 as i64, y0 as i64);
        let t = |di, dj| self.texel(i + di, j + dj, wrap);
        let (t00, t10, t01, t11) = (t(0, 0), t(1, 0), t(0, 1), t(1, 1));
        std::array::from_fn(|c| {
            (1.0 - a) * (1.0 - b) * t00[c]
                + a * (1.0 - b) * t10[c]
                + (1.0 - a) * b * t01[c]
                + a * b * t11[c]
        })
    }
}

#[derive(Clone, Copy, Debug)]
struct Filter {
    mag_linear: bool,
    min_linear: bool,
    /// None, Some(false) nearest, Some(true) linear.
    mip: Option<bool>,
    wrap: Wrap,
}

impl Filter {
    fn toml(&self) -> String {
        let f = |l| if l { "linear" } else { "nearest" };
        format!(
            "{{ mag = \"{}\", min = \"{}\", mip = \"{}\", wrap = \"{}\" }}",
            f(self.mag_linear),
            f(self.min_linear),
            match self.mip {
                None => "none",
                Some(l) => f(l),
            },
            self.wrap.name()
        )
    }
}

impl Tex {
    /// Vulkan's sampling at (u, v) with LOD `lambda`, perturbed by `shift`/`werr`/`lerr`.
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &self,
        u: f64,
        v: f64,
        lambda: f64,
        f: &Filter,
        shift: [f64; 2],
        werr: f64,
        lerr: f64,
    ) -> [f64; 4] {
        let lambda = lambda + lerr;
        let q = (self.levels.len() - 1) as f64;
        let linear = if lambda <= 0.0 {
            f.mag_linear
        } else {
            f.min_linear
        };
        match f.mip {
            // maxLod 0.25, nearest: level 0 only.
            None => self.levels[0].sample(u, v, linear, f.wrap, shift, werr),
            Some(false) => {
                let d = if lambda <= 0.5 {
                    0.0
                } else {
                    ((lambda + 0.5).ceil() - 1.0).min(q)
                };
                self.levels[d as usize].sample(u, v, linear, f.wrap, shift, werr)
            }
            Some(true) => {
                let l = lambda.clamp(0.0, q);
                let d0 = l.floor();
                let d1 = (d0 + 1.0).min(q);
                let delta = ((l - d0) + werr).clamp(0.0, 1.0);
                let a = self.levels[d0 as usize].sample(u, v, linear, f.wrap, shift, werr);
                let b = self.levels[d1 as usize].sample(u, v, linear, f.wrap, shift, werr);
                std::array::from_fn(|c| (1.0 - delta) * a[c] + delta * b[c])
            }
        }
    }

    /// Bounds over coordinate, weight and LOD errors (CTS style): the min and max per channel.
    fn bounds(
        &self,
        u: f64,
        v: f64,
        lambda: f64,
        f: &Filter,
        p: &Precision,
    ) -> ([f64; 4], [f64; 4]) {
        let mut lo = [f64::INFINITY; 4];
        let mut hi = [f64::NEG_INFINITY; 4];
        let s = p.coord;
        for sx in [-s, 0.0, s] {
            for sy in [-s, 0.0, s] {
                for werr in [-p.weight, 0.0, p.weight] {
                    for lerr in [-p.lod, 0.0, p.lod] {
                        let c = self.sample(u, v, lambda, f, [sx, sy], werr, lerr);
                        for k in 0..4 {
                            lo[k] = lo[k].min(c[k]);
                            hi[k] = hi[k].max(c[k]);
                        }
                    }
                }
            }
        }
        (lo, hi)
    }
}

/// Error allowances from the device limits.
struct Precision {
    /// Texel-space coordinate error: 2^-subTexelPrecisionBits.
    coord: f64,
    /// Linear filter and mip weights: 2^-mipmapPrecisionBits.
    weight: f64,
    /// LOD error.
    lod: f64,
    /// The texel format's own quantisation after filtering (8-bit UNORM).
    abs: f64,
}

fn precision(gpu: &Gpu) -> Precision {
    let l = gpu.limits();
    eprintln!(
        "subTexelPrecisionBits {} mipmapPrecisionBits {}",
        l.sub_texel_precision_bits, l.mipmap_precision_bits
    );
    Precision {
        coord: 2f64.powi(-(l.sub_texel_precision_bits as i32)),
        weight: 2f64.powi(-(l.mipmap_precision_bits as i32)),
        // The CTS allows LOD errors of a few ULP of its 4-bit fraction; 2^-4 is that order.
        lod: 1.0 / 16.0,
        // 8-bit UNORM texels, plus one step where a blit rounds a level differently.
        abs: 2.0 / 255.0,
    }
}

/// Deterministic pseudo-random texel bytes.
fn noise(w: u32, h: u32, seed: u32) -> Vec<[u8; 4]> {
    let mut s = seed.wrapping_mul(747796405).wrapping_add(2891336453);
    (0..w * h)
        .map(|_| {
            std::array::from_fn(|c| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                if c == 3 {
                    255
                } else {
                    (s >> 24) as u8
                }
            })
        })
        .collect()
}

/// Write `px` (bytes, w x h) as a PNG for a scene to read as `color_space = "linear"`.
fn write_png(name: &str, w: u32, h: u32, px: &[[u8; 4]]) -> std::path::PathBuf {
    let path = out_dir("sampling").join(format!("{name}.png"));
    let img = image::RgbaImage::from_raw(w, h, px.iter().flatten().copied().collect()).unwrap();
    img.save(&path).unwrap();
    path
}

fn level0(w: u32, h: u32, px: &[[u8; 4]]) -> Level {
    Level {
        w: w as usize,
        h: h as usize,
        px: px.iter().map(|p| p.map(|b| b as f64 / 255.0)).collect(),
    }
}

/// The mip chain a linear blit builds: each level texel is a bilinear (clamp-to-edge) sample of
/// the previous level at its centre, scaled; quantised to 8 bits as the UNORM level stores it.
fn blit_chain(l0: Level, levels: usize) -> Tex {
    let mut out = vec![l0];
    while out.len() < levels {
        let p = out.last().unwrap();
        let (w, h) = ((p.w / 2).max(1), (p.h / 2).max(1));
        let mut px = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let u = (i as f64 + 0.5) / w as f64;
                let v = (j as f64 + 0.5) / h as f64;
                let c = p.sample(u, v, true, Wrap::Clamp, [0.0; 2], 0.0);
                px.push(c.map(|x| (x * 255.0).round() / 255.0));
            }
        }
        out.push(Level { w, h, px });
    }
    Tex { levels: out }
}

/// A quad filling the screen with UVs (u0, v0) at the top left to (u1, v1) at the bottom right.
fn screen_quad(u0: f32, v0: f32, u1: f32, v1: f32) -> MeshData {
    let v = |x: f32, y: f32, u: f32, t: f32| Vertex {
        position: [x, y, -1.0],
        normal: [0.0, 0.0, 1.0],
        uv: [u, t],
        tangent: [1.0, 0.0, 0.0, 1.0],
    };
    MeshData {
        vertices: vec![
            v(-1.0, 1.0, u0, v0),
            v(1.0, 1.0, u1, v0),
            v(1.0, -1.0, u1, v1),
            v(-1.0, -1.0, u0, v1),
        ],
        indices: vec![0, 2, 1, 0, 3, 2],
    }
}

fn scene_toml(texture: &str, filter: &str) -> String {
    format!(
        r#"
[output]
width = {W}
height = {W}
color = "rgba32f"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
fov_y = 90.0
near = 0.5
far = 200.0
[[textures]]
name = "t"
{texture}
color_space = "linear"
[[materials]]
name = "m"
shading = "unlit"
texture = "t"
filter = {filter}
[[objects]]
mesh = "quad"
material = "m"
"#
    )
}

/// Render `scene` with object 0's mesh replaced by `mesh`.
fn render_mesh(
    gpu: &Gpu,
    scene: &specula::scene::Scene,
    mesh: MeshData,
    show_uv: bool,
) -> (Rgba32f, Vec<&'static str>) {
    let mut a: Assets = assets::load(scene).unwrap();
    a.meshes[0] = mesh;
    let options = specula::features::RenderOptions {
        show_uv,
        ..Default::default()
    };
    let r = Renderer::with_options(gpu, scene, &a, options).unwrap_or_else(|e| panic!("{e:#}"));
    r.run().unwrap();
    let kinds = r
        .plan()
        .order
        .iter()
        .map(|p| r.layout.desc.pass(*p).kind.as_str())
        .collect();
    (r.read_output().unwrap(), kinds)
}

/// Pixel (i, j) of a W x W screen quad from (u0, v0) to (u1, v1): its (u, v) and LOD.
fn at(i: u32, j: u32, uv: [f64; 4], tw: usize, th: usize) -> (f64, f64, f64) {
    let u = uv[0] + (uv[2] - uv[0]) * (i as f64 + 0.5) / W as f64;
    let v = uv[1] + (uv[3] - uv[1]) * (j as f64 + 0.5) / W as f64;
    let rx = ((uv[2] - uv[0]) * tw as f64 / W as f64).abs();
    let ry = ((uv[3] - uv[1]) * th as f64 / W as f64).abs();
    (u, v, rx.max(ry).log2())
}

/// Compare every pixel with the reference bounds; returns the worst excess.
fn compare(img: &Rgba32f, tex: &Tex, uv: [f64; 4], f: &Filter, p: &Precision, what: &str) {
    let l0 = &tex.levels[0];
    let mut bad = 0;
    let mut first = String::new();
    for j in 0..W {
        for i in 0..W {
            let (u, v, lambda) = at(i, j, uv, l0.w, l0.h);
            let (lo, hi) = tex.bounds(u, v, lambda, f, p);
            let got = img.pixels[(j * W + i) as usize];
            for c in 0..3 {
                let g = got[c] as f64;
                if !(g >= lo[c] - p.abs && g <= hi[c] + p.abs) {
                    if bad == 0 {
                        first = format!("pixel ({i}, {j}) u {u:.5} v {v:.5} lod {lambda:.3} channel {c}: {g} not in [{}, {}]", lo[c], hi[c]);
                    }
                    bad += 1;
                }
            }
        }
    }
    assert_eq!(
        bad, 0,
        "{what}: {bad} channel values outside the reference bounds; first {first}"
    );
}

#[test]
fn sampling_matches_cpu_reference_with_cts_bounds() {
    // Hard case 5: every filter combination at magnification, minification and in between.
    let gpu = gpu();
    let p = precision(&gpu);
    let (tw, th) = (8u32, 8u32);
    let px = noise(tw, th, 7);
    let path = write_png("noise8", tw, th, &px);
    let tex = blit_chain(level0(tw, th, &px), 4);
    let texture = format!("path = {:?}", path.to_str().unwrap());
    let mut n = 0;
    for wrap in [Wrap::Repeat, Wrap::Mirror, Wrap::Clamp] {
        for mip in [None, Some(false), Some(true)] {
            for (mag_linear, min_linear) in
                [(false, false), (true, true), (true, false), (false, true)]
            {
                let f = Filter {
                    mag_linear,
                    min_linear,
                    mip,
                    wrap,
                };
                let scene = scene_from_str(&scene_toml(&texture, &f.toml()));
                // Magnified 3.7x off-centre, minified 2.6x (LOD 1.38) and 5.3x across repeats.
                for uv in [
                    [-0.13, 0.21, 0.92, 1.26],
                    [-1.3, -0.7, 19.5, 20.1],
                    [0.3, 3.05, 42.7, -2.2],
                ] {
                    let mesh = screen_quad(uv[0] as f32, uv[1] as f32, uv[2] as f32, uv[3] as f32);
                    let (img, _) = render_mesh(&gpu, &scene, mesh, false);
                    compare(&img, &tex, uv, &f, &p, &format!("{f:?} uv {uv:?}"));
                    n += 1;
                }
            }
        }
    }
    eprintln!("{n} renders matched the reference");
    assert_clean(&gpu);
}

#[test]
fn case1_5x3_has_three_levels_and_level2_matches_blit_reference() {
    let gpu = gpu();
    let px = noise(5, 3, 11);
    let path = write_png("noise5x3", 5, 3, &px);
    let scene = scene_from_str(&scene_toml(
        &format!("path = {:?}", path.to_str().unwrap()),
        "{ mag = \"nearest\", min = \"nearest\", mip = \"nearest\", wrap = \"repeat\" }",
    ));
    assert_eq!(specula::graph::mip_count(5, 3), 3);
    let sizes: Vec<_> = (0..3)
        .map(|l| specula::graph::mip_extent(5, 3, l))
        .collect();
    assert_eq!(sizes, [(5, 3), (2, 1), (1, 1)]);
    // LOD log2(5 * 64 / 64 * ...) >= 2: every pixel reads the 1x1 level 2.
    let (img, kinds) = render_mesh(&gpu, &scene, screen_quad(0.0, 0.0, 64.0, 64.0), false);
    assert_eq!(
        kinds.iter().filter(|k| **k == "mipgen").count(),
        2,
        "{kinds:?}"
    );
    let tex = blit_chain(level0(5, 3, &px), 3);
    let want = tex.levels[2].px[0];
    for p in &img.pixels {
        for c in 0..3 {
            assert!(
                (p[c] as f64 - want[c]).abs() <= 1.5 / 255.0,
                "level 2 {p:?} != reference {want:?}"
            );
        }
    }
    assert_clean(&gpu);
}

#[test]
fn case2_1x1_texture_has_no_blits_and_any_lod_returns_the_texel() {
    let gpu = gpu();
    let px = vec![[200u8, 100, 30, 255]];
    let path = write_png("one", 1, 1, &px);
    let scene = scene_from_str(&scene_toml(
        &format!("path = {:?}", path.to_str().unwrap()),
        "{ mag = \"linear\", min = \"linear\", mip = \"linear\", wrap = \"repeat\" }",
    ));
    for uv in [
        [0.0, 0.0, 0.01, 0.01],
        [0.0, 0.0, 1.0, 1.0],
        [-3.0, 2.0, 500.0, -400.0],
    ] {
        let (img, kinds) =
            render_mesh(&gpu, &scene, screen_quad(uv[0], uv[1], uv[2], uv[3]), false);
        assert!(!kinds.contains(&"mipgen"), "{kinds:?}");
        for p in &img.pixels {
            for c in 0..3 {
                assert!((p[c] - px[0][c] as f32 / 255.0).abs() < 1e-5, "{p:?}");
            }
        }
    }
    assert_clean(&gpu);
}

#[test]
fn case3_wrap_at_the_edge_and_texel_centres() {
    let gpu = gpu();
    let px = vec![[0u8, 0, 0, 255], [255, 255, 255, 255]];
    let path = write_png("two", 2, 1, &px);
    let texture = format!("path = {:?}", path.to_str().unwrap());
    // u from -1 to 1 over 64 pixels: pixel i is at u = (i + 0.5)/32 - 1, so pixel 31.5 would be
    // u = 0; use v = 0.5 and a half-pixel-shifted range so pixel 32 sits exactly at u = 0.
    let uv = [-1.0 - 1.0 / 64.0, 0.0, 1.0 - 1.0 / 64.0, 1.0];
    for (wrap, at0) in [("repeat", 0.5), ("clamp", 0.0), ("mirror", 0.0)] {
        let scene = scene_from_str(&scene_toml(
            &texture,
            &format!("{{ mag = \"linear\", min = \"linear\", mip = \"none\", wrap = \"{wrap}\" }}"),
        ));
        let (img, _) = render_mesh(&gpu, &scene, screen_quad(uv[0], uv[1], uv[2], uv[3]), false);
        let row = |i: u32| img.pixels[(32 * W + i) as usize][0] as f64;
        // Pixel i: u = -1 - 1/64 + (i + 0.5)/32 -> u = 0 at i = 32.
        // 8-bit weights: 128/255 for 0.5 (within the filter precision bound).
        assert!(
            (row(32) - at0).abs() < 2.0 / 255.0,
            "{wrap}: u = 0 gives {} not {at0}",
            row(32)
        );
        // Texel centres u = 0.25 (i = 40) and 0.75 (i = 56) return the texels.
        assert!(
            row(40).abs() < 2f64.powi(-6),
            "{wrap}: centre of texel 0 gives {}",
            row(40)
        );
        assert!(
            (row(56) - 1.0).abs() < 2f64.powi(-6),
            "{wrap}: centre of texel 1 gives {}",
            row(56)
        );
    }
    assert_clean(&gpu);
}

#[test]
fn case4_lod_ties_and_magnification() {
    let gpu = gpu();
    // 16x16 one-texel checker: level 0 alternates 0/1, level 1 is all 0.5.
    let px: Vec<[u8; 4]> = (0..256)
        .map(|k| {
            if (k % 16 + k / 16) % 2 == 0 {
                [0, 0, 0, 255]
            } else {
                [255, 255, 255, 255]
            }
        })
        .collect();
    let path = write_png("checker16", 16, 16, &px);
    let texture = format!("path = {:?}", path.to_str().unwrap());
    let tex = blit_chain(level0(16, 16, &px), 5);
    let nearest = "{ mag = \"linear\", min = \"nearest\", mip = \"nearest\", wrap = \"repeat\" }";
    let scene = scene_from_str(&scene_toml(&texture, nearest));
    // LOD 0.5: 16 * span / 64 = sqrt 2 texels a pixel.
    let span = 4.0 * 2f64.sqrt();
    let uv = [0.013, 0.029, 0.013 + span, 0.029 + span];
    let (img, _) = render_mesh(
        &gpu,
        &scene,
        screen_quad(uv[0] as f32, uv[1] as f32, uv[2] as f32, uv[3] as f32),
        false,
    );
    for j in 0..W {
        for i in 0..W {
            let (u, v, _) = at(i, j, uv, 16, 16);
            let g = img.pixels[(j * W + i) as usize][0] as f64;
            let l0 = tex.levels[0].sample(u, v, false, Wrap::Repeat, [0.0; 2], 0.0)[0];
            let l1 = tex.levels[1].sample(u, v, false, Wrap::Repeat, [0.0; 2], 0.0)[0];
            assert!(
                (g - l0).abs() < 1e-2 || (g - l1).abs() < 1e-2,
                "pixel ({i}, {j}): {g} is neither level 0 ({l0}) nor 1 ({l1})"
            );
        }
    }
    // LOD -0.5 (magnified): the linear magnification filter, not the nearest minification one.
    let span = 4.0 / 2f64.sqrt();
    let uv = [0.013, 0.029, 0.013 + span, 0.029 + span];
    let (img, _) = render_mesh(
        &gpu,
        &scene,
        screen_quad(uv[0] as f32, uv[1] as f32, uv[2] as f32, uv[3] as f32),
        false,
    );
    let p = precision(&gpu);
    let f = Filter {
        mag_linear: true,
        min_linear: false,
        mip: Some(false),
        wrap: Wrap::Repeat,
    };
    compare(&img, &tex, uv, &f, &p, "LOD -0.5");
    assert_clean(&gpu);
}

fn uv_scene() -> specula::scene::Scene {
    scene_from_str(
        r#"
[output]
width = 64
height = 64
color = "rgba32f"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
fov_y = 90.0
near = 0.5
far = 200.0
[[materials]]
name = "m"
shading = "unlit"
[[objects]]
mesh = "quad"
material = "m"
"#,
    )
}

fn vtx(p: [f32; 3], uv: [f32; 2]) -> Vertex {
    Vertex {
        position: p,
        normal: [0.0, 0.0, 1.0],
        uv,
        tangent: [1.0, 0.0, 0.0, 1.0],
    }
}

#[test]
fn case6_perspective_and_affine_interpolation_from_w1_to_w100() {
    let gpu = gpu();
    // Left edge at w = 1 (view z = -1, NDC x = a), right edge at w = 100 (NDC x = b), u from 0
    // to 1. The screen midpoint (a + b)/2 = 1/64 is the centre of pixel 32.
    let (a, b) = (-0.75 + 1.0 / 64.0, 0.75 + 1.0 / 64.0);
    let mesh = MeshData {
        vertices: vec![
            vtx([a, 0.5, -1.0], [0.0, 0.0]),
            vtx([100.0 * b, 50.0, -100.0], [1.0, 0.0]),
            vtx([100.0 * b, -50.0, -100.0], [1.0, 1.0]),
            vtx([a, -0.5, -1.0], [0.0, 1.0]),
        ],
        indices: vec![0, 3, 2, 0, 2, 1],
    };
    let (img, _) = render_mesh(&gpu, &uv_scene(), mesh, true);
    for j in 28..36 {
        let p = img.pixels[(j * W + 32) as usize];
        assert_eq!(p[3], 2.0, "pixel (32, {j}) not covered");
        assert!(
            (p[0] as f64 - 1.0 / 101.0).abs() < 1e-4,
            "perspective u {} != 1/101",
            p[0]
        );
        assert!((p[2] as f64 - 0.5).abs() < 1e-4, "affine u {} != 0.5", p[2]);
    }
    assert_clean(&gpu);
}

#[test]
fn case7_vertex_behind_the_eye_and_at_tiny_w() {
    let gpu = gpu();
    // View space: one vertex behind the eye (w = -1), one at w = 1e-6, one in front.
    let p = [[-0.3f64, -0.2, 1.0], [0.2, 0.3, -1e-6], [0.5, -0.4, -2.0]];
    let uvs = [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let mesh = MeshData {
        vertices: (0..3)
            .map(|k| vtx(p[k].map(|x| x as f32), uvs[k]))
            .collect(),
        indices: vec![0, 1, 2, 0, 2, 1], // both windings: culling cannot hide an inversion
    };
    let (img, _) = render_mesh(&gpu, &uv_scene(), mesh, true);
    // CPU: the ray through each pixel centre against the triangle, kept between near and far.
    let v = |k: usize| glam::DVec3::from(p[k]);
    let (e1, e2) = (v(1) - v(0), v(2) - v(0));
    let mut covered = 0;
    for j in 0..W {
        for i in 0..W {
            let x = -1.0 + (2 * i + 1) as f64 / W as f64;
            let y = 1.0 - (2 * j + 1) as f64 / W as f64;
            let d = glam::DVec3::new(x, y, -1.0);
            // Solve o + t d = v0 + b1 e1 + b2 e2 (o = 0).
            let m = glam::DMat3::from_cols(d, -e1, -e2);
            let s = m.inverse() * v(0);
            let (t, b1, b2) = (s.x, s.y, s.z);
            let inside = (0.5..=200.0).contains(&t) && b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0;
            let margin = b1.min(b2).min(1.0 - b1 - b2).min(t - 0.5);
            let got = img.pixels[(j * W + i) as usize];
            let drawn = got[3] == 2.0;
            if drawn {
                covered += 1;
                assert!(
                    got.iter().all(|c| c.is_finite()),
                    "pixel ({i}, {j}) {got:?}"
                );
                let (u, w) = (got[0] as f64, got[1] as f64);
                assert!(
                    u >= -1e-4 && w >= -1e-4 && u + w <= 1.0 + 1e-4,
                    "pixel ({i}, {j}): ({u}, {w}) outside the hull"
                );
            }
            if margin.abs() > 0.02 {
                assert_eq!(
                    drawn,
                    inside,
                    "pixel ({i}, {j}): drawn {drawn}, the triangle {}",
                    if inside { "covers it" } else { "does not" }
                );
                if inside {
                    assert!(
                        (got[0] as f64 - b1).abs() < 2e-3 && (got[1] as f64 - b2).abs() < 2e-3,
                        "pixel ({i}, {j}): uv {got:?} != ({b1}, {b2})"
                    );
                }
            }
        }
    }
    assert!(
        covered > 20,
        "the visible part of the triangle covers only {covered} pixels"
    );
    assert_clean(&gpu);
}

/// sRGB decode and encode in f64 (IEC 61966-2-1).
fn srgb_to_linear(b: u8) -> f64 {
    let c = b as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb8(v: f64) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let c = if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}

/// Independent reference for the mip fallback: each level the exact area average (in linear
/// light) of the level above, stored back as 8-bit sRGB.
fn box_chain_srgb(
    w: usize,
    h: usize,
    px: &[[u8; 4]],
    levels: usize,
) -> Vec<(usize, usize, Vec<[u8; 4]>)> {
    let mut out = vec![(w, h, px.to_vec())];
    while out.len() < levels {
        let (sw, sh, src) = out.last().unwrap().clone();
        let (dw, dh) = ((sw / 2).max(1), (sh / 2).max(1));
        let mut dst = Vec::new();
        for j in 0..dh {
            for i in 0..dw {
                let (x0, x1) = (
                    i as f64 * sw as f64 / dw as f64,
                    (i + 1) as f64 * sw as f64 / dw as f64,
                );
                let (y0, y1) = (
                    j as f64 * sh as f64 / dh as f64,
                    (j + 1) as f64 * sh as f64 / dh as f64,
                );
                let mut acc = [0f64; 4];
                let mut area = 0.0;
                for y in 0..sh {
                    let fy = (y1.min(y as f64 + 1.0) - y0.max(y as f64)).max(0.0);
                    for x in 0..sw {
                        let fx = (x1.min(x as f64 + 1.0) - x0.max(x as f64)).max(0.0);
                        let p = src[y * sw + x];
                        for c in 0..3 {
                            acc[c] += fx * fy * srgb_to_linear(p[c]);
                        }
                        acc[3] += fx * fy * p[3] as f64 / 255.0;
                        area += fx * fy;
                    }
                }
                let a = acc.map(|v| v / area);
                dst.push([
                    linear_to_srgb8(a[0]),
                    linear_to_srgb8(a[1]),
                    linear_to_srgb8(a[2]),
                    (a[3] * 255.0).round() as u8,
                ]);
            }
        }
        out.push((dw, dh, dst));
    }
    out
}

#[test]
fn mip_fallback_matches_box_filter_reference() {
    let gpu = gpu();
    let (tw, th) = (12u32, 10u32);
    let px = noise(tw, th, 3);
    let path = write_png("noise12x10", tw, th, &px);
    let mut toml = scene_toml(
        &format!("path = {:?}", path.to_str().unwrap()),
        "{ mag = \"nearest\", min = \"nearest\", mip = \"nearest\", wrap = \"repeat\" }",
    );
    toml = toml.replace("color_space = \"linear\"", "color_space = \"srgb\"");
    let scene = scene_from_str(&toml);
    let reference = box_chain_srgb(tw as usize, th as usize, &px, 4);
    let mut a = assets::load(&scene).unwrap();
    let fallback = specula::features::RenderOptions {
        force_mip_fallback: true,
        ..Default::default()
    };
    #[allow(clippy::needless_range_loop)]
    for level in 1..4usize {
        // LOD exactly `level` along u (the larger axis): 12 * s / 64 = 2^level.
        let s = 2f64.powi(level as i32) * 64.0 / 12.0;
        a.meshes[0] = screen_quad(0.0, 0.0, s as f32, s as f32);
        let r = Renderer::with_options(&gpu, &scene, &a, fallback.clone())
            .unwrap_or_else(|e| panic!("{e:#}"));
        let names: Vec<String> = r
            .plan()
            .order
            .iter()
            .map(|p| r.layout.desc.pass(*p).name.clone())
            .collect();
        assert_eq!(
            names
                .iter()
                .filter(|n| n.starts_with("mip fallback"))
                .count(),
            3,
            "{names:?}"
        );
        r.run().unwrap();
        let img = r.read_output().unwrap();
        let (lw, lh, texels) = &reference[level];
        let mut checked = 0;
        for j in 0..W {
            for i in 0..W {
                let u = s * (i as f64 + 0.5) / W as f64;
                let v = s * (j as f64 + 0.5) / W as f64;
                let (x, y) = (u.fract() * *lw as f64, v.fract() * *lh as f64);
                // Skip pixels within a hair of a texel boundary (either texel is right).
                if (x - x.round()).abs() < 1e-3 || (y - y.round()).abs() < 1e-3 {
                    continue;
                }
                let want = texels[y as usize * lw + x as usize];
                let got = img.pixels[(j * W + i) as usize];
                for c in 0..3 {
                    let (lo, hi) = (
                        srgb_to_linear(want[c].saturating_sub(1)),
                        srgb_to_linear(want[c].saturating_add(1)),
                    );
                    assert!(
                        (got[c] as f64) >= lo - 1e-6 && (got[c] as f64) <= hi + 1e-6,
                        "level {level} pixel ({i}, {j}) channel {c}: {} vs reference byte {}",
                        got[c],
                        want[c]
                    );
                }
                checked += 1;
            }
        }
        assert!(checked > 1000, "level {level}: {checked} pixels checked");
    }
    assert_clean(&gpu);
}
