//! `interpolation = "affine"` right on every driver (issue 27, item 1): a floor crossing all
//! four frame edges (to NDC about +-1.7), seen straight down and at a grazing angle, through
//! each mapping that reads an affine varying (`uv`: the mesh's (s, t); `planar`, `cylindrical`,
//! `spherical`, `box`: the object position), with the test-only (s, t) output, against an f64
//! model of screen-space interpolation on the same (sub-)triangles: each pixel centre's
//! screen-space barycentrics in the projected triangle, the varying interpolated with them,
//! the mapping applied in f64.
//!
//! On lavapipe (Mesa 22.3.6) the driver's own `noperspective` fails this (off by 0.20 straight
//! down, NaN at the grazing view): `SPECULA_NATIVE_NOPERSPECTIVE=1` selects it
//! (docs/scene-format.md, materials[].interpolation).

use crate::common;
use common::*;
use glam::{DMat4, DVec3, DVec4};
use specula::image_io::Rgba32f;
use specula::scene::MeshKind;

const W: u32 = 64;
const H: u32 = 64;

/// A camera and the floor: the built-in quad (x, y in [-1, 1], z = 0) scaled by `scale` and
/// moved by `translate` (no rotation, so the model matrix is this alone).
struct View {
    eye: [f64; 3],
    look_at: [f64; 3],
    up: [f64; 3],
    fov_y: f64,
    scale: [f64; 2],
    translate: [f64; 2],
}

/// Straight down: w varies by about 0.3% over the floor, whose corners reach NDC +-1.7.
const DOWN: View = View {
    eye: [0.0, -0.015, 10.0],
    look_at: [0.0, 0.0, 0.0],
    up: [0.0, 1.0, 0.0],
    fov_y: 60.0,
    scale: [9.81, 9.81],
    translate: [0.0, 0.0],
};

/// Grazing: eye 1 above the floor, pitched 25 degrees down (fov 40: the frame's top row looks
/// 5 degrees below the horizon), the floor from 0.5 to 30 ahead and 15 to either side.
fn grazing() -> View {
    let p = 25f64.to_radians();
    View {
        eye: [0.0, 0.0, 1.0],
        look_at: [0.0, p.cos(), 1.0 - p.sin()],
        up: [0.0, 0.0, 1.0],
        fov_y: 40.0,
        scale: [15.0, 14.75],
        translate: [0.0, 15.25],
    }
}

fn scene_toml(v: &View, mapping: &str, subdivide: u32) -> String {
    let f = |a: &[f64]| {
        a.iter()
            .map(|x| format!("{x:.17}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        r#"
[output]
width = {W}
height = {H}
color = "rgba32f"
depth = "d32f"
background = [0.0, 0.0, 0.0]
[camera]
position = [{}]
look_at = [{}]
up = [{}]
fov_y = {}
near = 0.05
far = 100.0
[[textures]]
name = "checker"
procedural = {{ kind = "checker", size = 64, cells = 8, colors = [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]] }}
[[materials]]
name = "floor"
shading = "unlit"
texture = "checker"
mapping = "{mapping}"
interpolation = "affine"
[[objects]]
mesh = "quad"
material = "floor"
scale = [{}, {}, 1.0]
translate = [{}, {}, 0.0]
subdivide = {subdivide}
"#,
        f(&v.eye),
        f(&v.look_at),
        f(&v.up),
        v.fov_y,
        v.scale[0],
        v.scale[1],
        v.translate[0],
        v.translate[1],
    )
}

/// The shade pass's (s, t) output (u, v, 0, 3) of `toml`.
fn render_st(toml: &str) -> Rgba32f {
    let scene = scene_from_str(toml);
    let assets = specula::assets::load(&scene).unwrap();
    let options = specula::features::RenderOptions {
        show_st: true,
        ..Default::default()
    };
    render_opts(&scene, &assets, options).0
}

/// Per pixel, the f64 model: (screen-space interpolated uv, screen-space interpolated object
/// position, perspective-correct object position), None where no triangle covers the centre.
type Model = Vec<Option<([f64; 2], [f64; 3], [f64; 3])>>;

fn model(v: &View, subdivide: u32) -> Model {
    let mesh = specula::scene::subdivide(&specula::scene::builtin(MeshKind::Quad), subdivide);
    let view = DMat4::look_at_rh(v.eye.into(), v.look_at.into(), v.up.into());
    let proj = DMat4::perspective_rh(v.fov_y.to_radians(), W as f64 / H as f64, 100.0, 0.05);
    let vp = proj * view;
    // Pixel position and 1 / w of each vertex.
    let screen: Vec<([f64; 2], f64)> = mesh
        .positions
        .iter()
        .map(|p| {
            let world = DVec3::new(
                p[0] as f64 * v.scale[0] + v.translate[0],
                p[1] as f64 * v.scale[1] + v.translate[1],
                p[2] as f64,
            );
            let c: DVec4 = vp * world.extend(1.0);
            assert!(c.w > 0.0, "every vertex in front of the eye");
            let (x, y) = (c.x / c.w, c.y / c.w);
            (
                [(x + 1.0) * 0.5 * W as f64, (1.0 - y) * 0.5 * H as f64],
                1.0 / c.w,
            )
        })
        .collect();
    let mut out: Model = vec![None; (W * H) as usize];
    let mut reach = 0f64;
    for tri in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| tri[k] as usize);
        let (pa, pb, pc) = (screen[a].0, screen[b].0, screen[c].0);
        let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
        for q in [pa, pb, pc] {
            reach = reach.max((q[0] / W as f64 * 2.0 - 1.0).abs());
            reach = reach.max((q[1] / H as f64 * 2.0 - 1.0).abs());
        }
        for j in 0..H {
            for i in 0..W {
                let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
                let e = |p: [f64; 2], q: [f64; 2]| {
                    ((q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])) / area
                };
                let (wa, wb, wc) = (e(pb, pc), e(pc, pa), e(pa, pb));
                if wa < -1e-9 || wb < -1e-9 || wc < -1e-9 {
                    continue;
                }
                let k = (j * W + i) as usize;
                if out[k].is_some() {
                    continue; // a shared edge: the same value from either side
                }
                let uv = [0, 1].map(|d| {
                    wa * mesh.uvs[a][d] as f64
                        + wb * mesh.uvs[b][d] as f64
                        + wc * mesh.uvs[c][d] as f64
                });
                let p = [0, 1, 2].map(|d| {
                    wa * mesh.positions[a][d] as f64
                        + wb * mesh.positions[b][d] as f64
                        + wc * mesh.positions[c][d] as f64
                });
                // Perspective-correct: weights over w, renormalised.
                let (ia, ib, ic) = (wa * screen[a].1, wb * screen[b].1, wc * screen[c].1);
                let s = ia + ib + ic;
                let pp = [0, 1, 2].map(|d| {
                    (ia * mesh.positions[a][d] as f64
                        + ib * mesh.positions[b][d] as f64
                        + ic * mesh.positions[c][d] as f64)
                        / s
                });
                out[k] = Some((uv, p, pp));
            }
        }
    }
    assert!(
        reach > 1.5,
        "the floor reaches NDC {reach:.2}: past the frame"
    );
    out
}

/// (s, t) of `mapping` (its default rule) at uv / object position p, and which of s and t to
/// compare (None: skip this pixel, where the f64 and f32 sides may fall apart by rounding).
fn mapping_st(mapping: &str, uv: [f64; 2], p: [f64; 3]) -> Option<([f64; 2], [bool; 2])> {
    let (x, y) = (p[0], p[1]);
    match mapping {
        "uv" => Some((uv, [true, true])),
        "planar" => Some(([(1.0 + x) * 0.5, (1.0 - y) * 0.5], [true, true])),
        // s = lon(p) is 1/4 or 3/4 on the plane z = 0, switching at x = 0: compare t.
        "cylindrical" => Some(([0.0, (1.0 - y) * 0.5], [false, true])),
        "spherical" => {
            let r = (x * x + y * y + p[2] * p[2]).sqrt();
            // acos is steep where y / |p| is near +-1 (x near 0).
            (x.abs() > 0.05).then(|| {
                (
                    [0.0, (y / r).clamp(-1.0, 1.0).acos() / std::f64::consts::PI],
                    [false, true],
                )
            })
        }
        // The default rule, the actual normal: the quad's +Z picks the face z = 1.
        "box" => Some(([(1.0 + x) * 0.5, (1.0 - y) * 0.5], [true, true])),
        _ => unreachable!(),
    }
}

/// (max, RMS) of |GPU - model| over the compared pixels, and the largest |affine - perspective|
/// of the model there (how far the two interpolations are apart on this view).
fn compare(img: &Rgba32f, m: &Model, mapping: &str) -> (f64, f64, f64, usize, usize) {
    let (mut max, mut sum, mut n, mut apart, mut nan) = (0f64, 0f64, 0usize, 0f64, 0usize);
    for (k, (px, r)) in img.pixels.iter().zip(m).enumerate() {
        let (uv, p, pp) = r.unwrap_or_else(|| panic!("pixel {k}: the floor covers the frame"));
        assert_eq!(px[3], 3.0, "pixel {k}: the (s, t) output covers the frame");
        let Some((st, use_)) = mapping_st(mapping, uv, p) else {
            continue;
        };
        if let Some((pst, _)) = mapping_st(mapping, uv, pp) {
            for c in 0..2 {
                if use_[c] && mapping != "uv" {
                    apart = apart.max((pst[c] - st[c]).abs());
                }
            }
        }
        for c in 0..2 {
            if use_[c] {
                let d = (px[c] as f64 - st[c]).abs();
                // NaN (which the driver's noperspective gives here) counts as infinitely wrong.
                nan += usize::from(d.is_nan());
                let d = if d.is_nan() { f64::INFINITY } else { d };
                max = max.max(d);
                sum += d * d;
                n += 1;
            }
        }
    }
    assert!(n > (W * H) as usize / 8, "{mapping}: {n} values compared");
    (max, (sum / n as f64).sqrt(), apart, n, nan)
}

fn check(name: &str, v: &View, levels: &[u32], tolerance: f64) -> Vec<String> {
    let mut failures = Vec::new();
    for &n in levels {
        let m = model(v, n);
        for mapping in ["uv", "planar", "cylindrical", "spherical", "box"] {
            let img = render_st(&scene_toml(v, mapping, n));
            let (max, rms, apart, count, nan) = compare(&img, &m, mapping);
            eprintln!(
                "{name} subdivide {n:2} {mapping:11}: max {max:.2e} RMS {rms:.2e} over {count} \
                 values, {nan} NaN (affine vs perspective model: {apart:.3})"
            );
            if max > tolerance {
                failures.push(format!(
                    "{name} subdivide {n} {mapping}: max {max:.4} RMS {rms:.4} > {tolerance}"
                ));
            }
        }
    }
    failures
}

#[test]
fn affine_floor_past_all_four_edges_matches_screen_space_interpolation() {
    let mut failures = check("straight down", &DOWN, &[1], 1e-3);
    failures.extend(check("grazing", &grazing(), &[1, 2, 4], 1e-3));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_grazing_model_tells_affine_from_perspective() {
    // The reference must be able to fail a perspective-correct render: on the grazing view the
    // two interpolations differ by far more than the tolerance, and less with subdivision.
    let v = grazing();
    let apart = |n: u32| {
        model(&v, n)
            .iter()
            .flatten()
            .map(|(_, p, pp)| (p[0] - pp[0]).abs().max((p[1] - pp[1]).abs()) * 0.5)
            .fold(0.0, f64::max)
    };
    let (a1, a4) = (apart(1), apart(4));
    eprintln!(
        "grazing: affine vs perspective planar (s, t) up to {a1:.3} (n = 1), {a4:.3} (n = 4)"
    );
    assert!(a1 > 0.05 && a4 < a1, "{a1} {a4}");
}
