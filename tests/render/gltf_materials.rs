//! glTF materials drawn from the file: alpha modes (AlphaBlendModeTest) and normal textures
//! (FlightHelmet), read from ../shared/data (skipped with a reason when absent).

use crate::common;
use common::*;
use specula::assets::{self, Assets};
use specula::image_io::Rgba32f;
use specula::scene::{AlphaMode, Scene};

/// The asset at `rel` under the data directory, or None (reason printed).
fn asset(rel: &str) -> Option<std::path::PathBuf> {
    let p = data_dir()?.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

/// The model alone, lit by a white ambient only, so the file's material shows its base colour
/// (C = ambient * base; no lights, so no specular).
fn model_scene(path: &std::path::Path, camera: &str, size: (u32, u32)) -> Scene {
    scene_from_str(&format!(
        r#"
[output]
width = {}
height = {}
color = "rgba32f"
depth = "d32f"
background = [0.2, 0.3, 0.8]
[camera]
{camera}
[ambient]
color = [1.0, 1.0, 1.0]
[[objects]]
gltf = "{}"
"#,
        size.0,
        size.1,
        path.display()
    ))
}

fn render_assets(scene: &Scene, assets: &Assets) -> Rgba32f {
    render_with(scene, assets, Default::default())
}

fn render_with(
    scene: &Scene,
    assets: &Assets,
    options: specula::features::RenderOptions,
) -> Rgba32f {
    let gpu = gpu();
    let img = {
        let r = specula::render::Renderer::with_options(&gpu, scene, assets, options)
            .unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    img
}

/// The test panels of AlphaBlendModeTest: 1.1 x 1.87 quads in a row at x = -3 .. 3.
fn is_panel(g: &assets::GltfDraw) -> bool {
    let (lo, hi) = g
        .mesh
        .vertices
        .iter()
        .fold(([f32::MAX; 2], [f32::MIN; 2]), |(lo, hi), v| {
            (
                [lo[0].min(v.position[0]), lo[1].min(v.position[1])],
                [hi[0].max(v.position[0]), hi[1].max(v.position[1])],
            )
        });
    (hi[0] - lo[0] - 1.1).abs() < 0.01 && (hi[1] - lo[1] - 1.87).abs() < 0.01
}

fn panel_x(g: &assets::GltfDraw) -> f32 {
    let xs = g.mesh.vertices.iter().map(|v| v.position[0]);
    let (lo, hi) = xs.fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(x), b.max(x)));
    (lo + hi) / 2.0
}

/// The texture's alpha at (u, v), bilinear over level 0 in f64, and its spread over `r`
/// texels around (large at the atlas's borders and labels, small inside the gradient).
fn texel_alpha(t: &assets::TextureData, uv: [f32; 2], r: i64) -> (f64, f64) {
    let (w, h) = (t.width as i64, t.height as i64);
    let at = |x: i64, y: i64| {
        let (x, y) = (x.rem_euclid(w), y.rem_euclid(h));
        t.bytes[((y * w + x) * 4 + 3) as usize] as f64 / 255.0
    };
    let x = uv[0] as f64 * w as f64 - 0.5;
    let y = uv[1] as f64 * h as f64 - 0.5;
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let a = (1.0 - fy) * ((1.0 - fx) * at(x0, y0) + fx * at(x0 + 1, y0))
        + fy * ((1.0 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
    let mut lo: f64 = 1.0;
    let mut hi: f64 = 0.0;
    for dy in -r..=r {
        for dx in -r..=r {
            let v = at(x0 + dx, y0 + dy);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (a, hi - lo)
}

fn rgb(p: [f32; 4]) -> [f64; 3] {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

fn near(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

#[test]
fn alpha_modes_follow_the_gltf_spec() {
    let Some(path) = asset("trimesh-models/AlphaBlendModeTest.glb") else {
        return;
    };
    let camera = "position = [0.0, 1.05, 7.0]\nlook_at = [0.0, 1.05, 0.0]\nfov_y = 30.0";
    let scene = model_scene(&path, camera, (480, 180));
    let mut a = assets::load(&scene).unwrap();
    let panels: Vec<usize> = (0..a.gltf.len())
        .filter(|&i| is_panel(&a.gltf[i]))
        .collect();
    assert_eq!(panels.len(), 5, "the five test panels");
    let modes: Vec<(f32, AlphaMode)> = panels
        .iter()
        .map(|&i| (panel_x(&a.gltf[i]), a.gltf[i].material.alpha_mode))
        .collect();
    let full = render_assets(&scene, &a);
    // The same with the panels drawn OPAQUE: each pixel's material colour Cs.
    for &i in &panels {
        a.gltf[i].material.alpha_mode = AlphaMode::Opaque;
    }
    let colour = render_assets(&scene, &a);
    // Only the panels, OPAQUE, writing their UVs: which panel covers a pixel, and where.
    let mut only = assets::load(&scene).unwrap();
    only.gltf.retain(is_panel);
    for g in &mut only.gltf {
        g.material.alpha_mode = AlphaMode::Opaque;
    }
    let show_uv = specula::features::RenderOptions {
        show_uv: true,
        ..Default::default()
    };
    let uvs = render_with(&scene, &only, show_uv);
    // Without the panels: what lies behind them, Cd.
    a.gltf = a
        .gltf
        .into_iter()
        .enumerate()
        .filter(|(i, _)| !panels.contains(i))
        .map(|(_, g)| g)
        .collect();
    let behind = render_assets(&scene, &a);
    let dir = out_dir("gltf_alpha_modes");
    for (name, img) in [("full", &full), ("colour", &colour), ("behind", &behind)] {
        specula::image_io::save_png_srgb(&dir.join(format!("{name}.png")), img).unwrap();
    }

    let texture = &only.textures[only.gltf[0].texture.expect("a base colour texture")];
    let (w, h) = (scene.output.width as i32, scene.output.height as i32);
    // Screen x of each panel's centre: the camera is centred, looking down -Z at z = 0.
    let f = h as f64 / 2.0 / (15.0f64).to_radians().tan() / 7.0;
    let mut checked = [0usize; 5];
    let mut kept = [0usize; 5];
    for y in 0..h {
        for x in 0..w {
            let k = (y * w + x) as usize;
            let u = uvs.pixels[k];
            if u[3] != 2.0 {
                continue; // no panel here
            }
            let wx = (x as f64 + 0.5 - w as f64 / 2.0) / f;
            let (p, &(_, mode)) = modes
                .iter()
                .enumerate()
                .min_by(|a, b| ((a.1 .0 as f64 - wx).abs()).total_cmp(&(b.1 .0 as f64 - wx).abs()))
                .unwrap();
            // Inside the gradient only: its alpha changes by ~0.0013 a texel, and the pass's
            // trilinear footprint here is under 16 texels, so the texel alpha is known to 0.03.
            let (alpha, spread) = texel_alpha(texture, [u[0], u[1]], 16);
            if spread > 0.05 {
                continue;
            }
            let (got, cs, cd) = (
                rgb(full.pixels[k]),
                rgb(colour.pixels[k]),
                rgb(behind.pixels[k]),
            );
            if near(cs, cd, 0.02) {
                continue; // something opaque in front (the green arrows): nothing to tell
            }
            checked[p] += 1;
            match mode {
                AlphaMode::Opaque => {
                    // Alpha ignored: the colour, even where the texture is nearly clear.
                    assert!(
                        near(got, cs, 1e-6),
                        "opaque at ({x}, {y}): {got:?} vs {cs:?}"
                    );
                    assert_eq!(full.pixels[k][3], 1.0, "opaque writes alpha 1");
                    kept[p] += 1;
                }
                AlphaMode::Mask(cutoff) => {
                    // All or nothing: the colour (alpha >= cutoff) or what is behind.
                    let is_kept = near(got, cs, 1e-6);
                    assert!(
                        is_kept || near(got, cd, 1e-6),
                        "mask {cutoff} at ({x}, {y}): {got:?} is neither {cs:?} nor {cd:?}"
                    );
                    if (alpha - cutoff as f64).abs() > 0.03 {
                        assert_eq!(
                            is_kept,
                            alpha >= cutoff as f64,
                            "mask {cutoff} at ({x}, {y}): texel alpha {alpha:.3}"
                        );
                    }
                    kept[p] += usize::from(is_kept);
                }
                AlphaMode::Blend => {
                    // C = a Cs + (1 - a) Cd, with a known to 0.03: that much of |Cs - Cd|, plus
                    // the 8-bit texels' rounding.
                    let want = [0, 1, 2].map(|i| alpha * cs[i] + (1.0 - alpha) * cd[i]);
                    for i in 0..3 {
                        let tol = 0.03 * (cs[i] - cd[i]).abs() + 2e-3;
                        assert!(
                            (got[i] - want[i]).abs() <= tol,
                            "blend at ({x}, {y}), alpha {alpha:.3}: {got:?} vs {want:?}"
                        );
                    }
                }
            }
        }
    }
    for (p, (x, mode)) in modes.iter().enumerate() {
        eprintln!(
            "panel at x = {x}: {mode:?}, {} pixels, {} kept",
            checked[p], kept[p]
        );
        assert!(
            checked[p] > 500,
            "panel {mode:?}: only {} pixels",
            checked[p]
        );
        if let AlphaMode::Mask(c) = mode {
            // Both sides of the cutoff are on the panel, in quantity.
            assert!(
                kept[p] > 200 && checked[p] - kept[p] > 200,
                "mask {c}: {} of {} kept",
                kept[p],
                checked[p]
            );
        }
    }
}

#[test]
fn flight_helmet_normal_maps_change_the_shading() {
    let Some(path) = asset("bevy-assets/FlightHelmet/FlightHelmet.gltf") else {
        return;
    };
    let camera = "position = [0.35, 0.5, 0.9]\nlook_at = [0.0, 0.36, 0.0]\nfov_y = 35.0";
    let mut scene = model_scene(&path, camera, (160, 200));
    scene.ambient.color = [0.05; 3];
    scene.lights.push(specula::scene::Light {
        kind: specula::scene::LightKind::Directional {
            direction: [-1.0, -0.4, -0.6], // grazing from the right: relief shows
        },
        color: [1.0; 3],
        intensity: 2.0,
    });
    let mut a = assets::load(&scene).unwrap();
    assert!(
        a.gltf.iter().all(|g| g.normal.is_some()),
        "every primitive has its normal map"
    );
    let mapped = render_assets(&scene, &a);
    for g in &mut a.gltf {
        g.normal = None;
    }
    let plain = render_assets(&scene, &a);
    let dir = out_dir("gltf_normal_maps");
    for (name, img) in [("mapped", &mapped), ("plain", &plain)] {
        specula::image_io::save_png_srgb(&dir.join(format!("{name}.png")), img).unwrap();
    }
    let bg = [0.2f32, 0.3, 0.8];
    let (mut covered, mut changed, mut black, mut sum) = (0usize, 0usize, 0usize, 0.0f64);
    for (m, p) in mapped.pixels.iter().zip(&plain.pixels) {
        assert!(m.iter().all(|v| v.is_finite()), "a non-finite pixel: {m:?}");
        if (0..3).all(|i| (p[i] - bg[i]).abs() < 1e-6) {
            continue; // background in the plain render
        }
        covered += 1;
        let d: f64 = (0..3).map(|i| (m[i] - p[i]).abs() as f64).sum::<f64>() / 3.0;
        sum += d;
        changed += usize::from(d > 0.01);
        // A hole: black where the plain shading is lit (a NaN normal, a zero frame).
        let lum = |c: &[f32; 4]| c[0] + c[1] + c[2];
        black += usize::from(lum(m) < 1e-4 && lum(p) > 0.05);
    }
    let mean = sum / covered as f64;
    eprintln!("{covered} pixels on the model: {changed} changed by > 0.01, mean |diff| {mean:.4}, {black} black");
    assert!(covered > 5000, "the helmet fills the view: {covered}");
    assert!(
        changed * 5 > covered,
        "normal maps changed only {changed} of {covered} pixels"
    );
    assert!(mean > 0.01, "mean difference {mean}");
    assert!(black * 1000 <= covered, "{black} black pixels");
}
