//! Surface detail: bump mapping (hard case 12), normal mapping (hard case 13), the orange.

use crate::common;
use common::*;
use specula::image_io::{save_exr, Rgba32f};

type V3 = [f64; 3];
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn normalize(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}
fn angle_deg(a: V3, b: V3) -> f64 {
    dot(normalize(a), normalize(b))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// A 256x256 float height map (EXR, so it is filtered in float: lavapipe filters 8-bit
/// texels to 8-bit results, which would quantise the derivatives), texel (x, y) = f(x, y).
fn height_map(name: &str, f: impl Fn(u32, u32) -> f32) -> std::path::PathBuf {
    let path = out_dir("surface").join(format!("{name}.exr"));
    let pixels = (0..256 * 256)
        .map(|i| {
            let v = f(i % 256, i / 256);
            [v, v, v, 1.0]
        })
        .collect();
    save_exr(
        &path,
        &Rgba32f {
            width: 256,
            height: 256,
            pixels,
        },
    )
    .unwrap();
    path
}

/// The quad (x, y in [-1, 1], z = 0, facing +Z; s = (1 + x)/2, t = (1 - y)/2) seen head-on,
/// white, lit only by one directional light arriving from `to_light`: each pixel is max(n'.l, 0).
fn bumped_quad(height: &std::path::Path, scale: f64, to_light: V3) -> Rgba32f {
    let l = normalize(to_light);
    let toml = format!(
        r#"
[output]
width = 64
height = 64
color = "rgba32f"
depth = "d32f"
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
color = [1.0, 1.0, 1.0]
intensity = 1.0
[[textures]]
name = "h"
path = "{}"
color_space = "linear"
mipmaps = false
[[materials]]
name = "bumped"
specular = [0.0, 0.0, 0.0]
filter = {{ mag = "linear", min = "linear", mip = "none", wrap = "clamp" }}
bump = {{ height = "h", scale = {scale} }}
[[objects]]
mesh = "quad"
material = "bumped"
"#,
        -l[0],
        -l[1],
        -l[2],
        height.display()
    );
    render(&scene_from_str(&toml))
}

/// The shaded normal at the image centre region, recovered from three renders with lights
/// along +Z, (+X+Z)/sqrt2 and (+Y+Z)/sqrt2 (every normal here faces all three).
fn recovered_normals(height: &std::path::Path, scale: f64) -> Vec<V3> {
    let z = bumped_quad(height, scale, [0.0, 0.0, 1.0]);
    let x = bumped_quad(height, scale, [1.0, 0.0, 1.0]);
    let y = bumped_quad(height, scale, [0.0, 1.0, 1.0]);
    let s2 = 2f64.sqrt();
    let mut out = Vec::new();
    for py in 20..44 {
        for px in 20..44 {
            let i = (py * 64 + px) as usize;
            let nz = z.pixels[i][0] as f64;
            let nx = s2 * x.pixels[i][0] as f64 - nz;
            let ny = s2 * y.pixels[i][0] as f64 - nz;
            out.push([nx, ny, nz]);
        }
    }
    out
}

/// The exact normal of p' = p + d n for the quad with d = scale * h(s, t), from
/// p'_s x p'_t in f64, turned to n's side: the independent reference.
fn displaced_quad_normal(scale: f64, dh_ds: f64, dh_dt: f64) -> V3 {
    let n = [0.0, 0.0, 1.0];
    let p_s = [2.0, 0.0, 0.0];
    let p_t = [0.0, -2.0, 0.0];
    let ps = [p_s[0], p_s[1], scale * dh_ds];
    let pt = [p_t[0], p_t[1], scale * dh_dt];
    let c = cross(ps, pt);
    let side = dot(cross(p_s, p_t), n).signum();
    normalize(c.map(|x| x * side))
}

#[test]
fn bump_ramp_in_s_tilts_the_normal_against_the_slope() {
    // Hard case 12: d = a*u on z = 0. Texel x holds h = (x + 1/2)/256 = s at its centre.
    let h = height_map("ramp_s", |x, _| (x as f32 + 0.5) / 256.0);
    let scale = 0.8;
    let expect = displaced_quad_normal(scale, 1.0, 0.0);
    // In the quad's own units u = x: n' along (-a, 0, 1) with a = dd/dx.
    let a = scale * (1.0) / 2.0;
    assert!(angle_deg(expect, [-a, 0.0, 1.0]) < 1e-5);
    for n in recovered_normals(&h, scale) {
        let e = angle_deg(n, expect);
        assert!(e < 1.0, "normal {n:?} is {e} degrees from {expect:?}");
    }
}

#[test]
fn bump_ramp_in_t_tilts_along_y() {
    // d = a*t; t grows downwards (y = 1 - 2t), so dd/dy = -a/2 and n' leans towards +Y.
    let h = height_map("ramp_t", |_, y| (y as f32 + 0.5) / 256.0);
    let scale = 0.8;
    let expect = displaced_quad_normal(scale, 0.0, 1.0);
    assert!(expect[1] > 0.3, "{expect:?}");
    for n in recovered_normals(&h, scale) {
        let e = angle_deg(n, expect);
        assert!(e < 1.0, "normal {n:?} is {e} degrees from {expect:?}");
    }
}

#[test]
fn constant_bump_leaves_the_normal_unchanged() {
    let h = height_map("flat", |_, _| 0.5);
    for n in recovered_normals(&h, 5.0) {
        let e = angle_deg(n, [0.0, 0.0, 1.0]);
        assert!(e < 0.5, "normal {n:?} is {e} degrees from +Z");
    }
}

#[test]
fn orange_matches_golden() {
    let mut scene = specula::scene::load(&manifest().join("scenes/orange.toml")).unwrap();
    scene.output.width = 320;
    scene.output.height = 180;
    check_golden("orange", &render(&scene), 0.02);
}

/// A constant tangent-space normal map texel: c in [-1, 1]^3 stored as 8 bits; returns the
/// file and the normal its bytes decode to.
fn normal_png(name: &str, c: V3) -> (std::path::PathBuf, V3) {
    let b = c.map(|x| ((x * 0.5 + 0.5) * 255.0).round() as u8);
    let path = out_dir("surface").join(format!("{name}.png"));
    let img = specula::image_io::Rgba8 {
        width: 4,
        height: 4,
        pixels: vec![[b[0], b[1], b[2], 255]; 16],
    };
    specula::image_io::save_png8(&path, &img).unwrap();
    (path, normalize(b.map(|v| v as f64 / 255.0 * 2.0 - 1.0)))
}

/// The quad's area (x, y in [-1, 1], z = 0, facing +Z) as two halves that meet at x = 0, with
/// the vertices `half(x0, x1)` makes.
fn two_halves(
    half: impl Fn(f32, f32) -> Vec<specula::assets::Vertex>,
) -> specula::assets::MeshData {
    let mut vertices = half(-1.0, 0.0);
    vertices.extend(half(0.0, 1.0));
    let indices = [0u32, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7].to_vec();
    specula::assets::MeshData { vertices, indices }
}

/// Renders the quad object of a normal-mapped scene with `mesh` in its place, lit from
/// `to_light`.
fn normal_mapped(
    mesh: &dyn Fn() -> specula::assets::MeshData,
    map: &std::path::Path,
    to_light: V3,
) -> Rgba32f {
    let l = normalize(to_light);
    let toml = format!(
        r#"
[output]
width = 64
height = 64
color = "rgba32f"
depth = "d32f"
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
color = [1.0, 1.0, 1.0]
intensity = 1.0
[[textures]]
name = "n"
path = "{}"
color_space = "linear"
mipmaps = false
[[materials]]
name = "mapped"
specular = [0.0, 0.0, 0.0]
filter = {{ mag = "nearest", min = "nearest", mip = "none", wrap = "clamp" }}
normal_map = "n"
[[objects]]
mesh = "quad"
material = "mapped"
"#,
        -l[0],
        -l[1],
        -l[2],
        map.display()
    );
    let scene = scene_from_str(&toml);
    let mut assets = specula::assets::load(&scene).unwrap();
    assets.meshes[0] = mesh();
    let gpu = gpu();
    let img = {
        let r = specula::render::Renderer::with_assets(&gpu, &scene, &assets).unwrap();
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    img
}

/// Shaded normals of every pixel inside the quad (None outside), from three lights.
fn normals_of(
    mesh: &dyn Fn() -> specula::assets::MeshData,
    map: &std::path::Path,
) -> Vec<Option<V3>> {
    let z = normal_mapped(mesh, map, [0.0, 0.0, 1.0]);
    let x = normal_mapped(mesh, map, [1.0, 0.0, 1.0]);
    let y = normal_mapped(mesh, map, [0.0, 1.0, 1.0]);
    let s2 = 2f64.sqrt();
    (0..64 * 64)
        .map(|i| {
            let nz = z.pixels[i][0] as f64;
            if nz <= 0.0 {
                return None;
            }
            let nx = s2 * x.pixels[i][0] as f64 - nz;
            let ny = s2 * y.pixels[i][0] as f64 - nz;
            Some([nx, ny, nz])
        })
        .collect()
}

fn vertex(p: [f32; 2], uv: [f32; 2], t: [f32; 4]) -> specula::assets::Vertex {
    specula::assets::Vertex {
        position: [p[0], p[1], 0.0],
        normal: [0.0, 0.0, 1.0],
        uv,
        tangent: t,
    }
}

#[test]
fn mirrored_uvs_shade_both_halves_alike() {
    // Hard case 13. Left half: s = 1 + x (T = +X); right half mirrored: s = 1 - x
    // (T = -X). t = (1 - y)/2 on both, so B = cross(N, T) * w must point along +t (-Y):
    // w = -1 on the left, +1 on the right (src/scene/mesh.rs convention).
    let mesh = || {
        two_halves(|x0, x1| {
            let mirrored = x0 >= 0.0;
            let s = |x: f32| if mirrored { 1.0 - x } else { 1.0 + x };
            let t = if mirrored {
                [-1.0, 0.0, 0.0, 1.0]
            } else {
                [1.0, 0.0, 0.0, -1.0]
            };
            vec![
                vertex([x0, 1.0], [s(x0), 0.0], t),
                vertex([x0, -1.0], [s(x0), 1.0], t),
                vertex([x1, -1.0], [s(x1), 1.0], t),
                vertex([x1, 1.0], [s(x1), 0.0], t),
            ]
        })
    };
    // Tilted towards +s and up the image (+Y in glTF's convention).
    let (map, c) = normal_png("tilted", [0.35, 0.3, 0.887]);
    let ns = normals_of(&mesh, &map);
    let mut checked = 0;
    for y in 0..64 {
        for x in 0..32 {
            let (Some(l), Some(r)) = (ns[y * 64 + x], ns[y * 64 + 63 - x]) else {
                continue;
            };
            // Left: T = +X, up = +Y: the texel's normal as is; right: mirrored in X.
            let e_l = angle_deg(l, c);
            let e_r = angle_deg(r, [-c[0], c[1], c[2]]);
            let e_mirror = angle_deg(l, [-r[0], r[1], r[2]]);
            assert!(e_l < 0.5 && e_r < 0.5 && e_mirror < 0.5, "pixel ({x}, {y}): left {l:?} right {r:?} want {c:?}: {e_l} {e_r} {e_mirror} degrees");
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked}");
}

#[test]
fn zero_area_uvs_get_a_finite_orthonormal_frame() {
    // Every vertex at uv (0.5, 0.5) with a zero tangent: the frame falls back to any tangent
    // perpendicular to N; the mapped normal stays finite and keeps its angle to N.
    let mesh = || {
        two_halves(|x0, x1| {
            let t = [0.0, 0.0, 0.0, 1.0];
            vec![
                vertex([x0, 1.0], [0.5, 0.5], t),
                vertex([x0, -1.0], [0.5, 0.5], t),
                vertex([x1, -1.0], [0.5, 0.5], t),
                vertex([x1, 1.0], [0.5, 0.5], t),
            ]
        })
    };
    let (map, c) = normal_png("tilted_small", [0.2, 0.1, 0.975]);
    let ns = normals_of(&mesh, &map);
    let want = c[2].acos().to_degrees();
    let mut checked = 0;
    for n in ns.iter().flatten() {
        assert!(n.iter().all(|v| v.is_finite()), "{n:?}");
        let a = angle_deg(*n, [0.0, 0.0, 1.0]);
        assert!(
            (a - want).abs() < 0.5,
            "{n:?}: {a} degrees from N, want {want}"
        );
        checked += 1;
    }
    assert!(checked > 1000, "{checked}");
}
