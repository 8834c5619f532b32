//! Surface detail: bump mapping (hard case 12), normal mapping (hard case 13), the orange.

mod common;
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
    dot(normalize(a), normalize(b)).clamp(-1.0, 1.0).acos().to_degrees()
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
