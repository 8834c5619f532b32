//! The LOD test: `ColorCodedLevels.exr` (each mip level a checkerboard of black and its own
//! colour) with its stored levels (`mipmaps = "file"`) on a receding plane, nearest filtering
//! and nearest mip selection. Every pixel's level, told by its colour, must be one the Vulkan
//! LOD formula allows there: the CPU reference sampler's lambda = log2(max(rho_x, rho_y))
//! (tests/sampling.rs), with the spec's allowed approximations of rho (between the largest
//! component and the sum of components of each derivative), derivatives taken anywhere in
//! the pixel's 2x2 quad, and 1/16 of LOD error; the mip level picked from lambda as Vulkan's
//! nearest mip mode does (d = 0 at lambda <= 1/2, else ceil(lambda + 1/2) - 1).

use crate::common;
use common::*;

const W: u32 = 256;
const H: u32 = 192;
/// The camera: at (0, EYE_Y, 0) looking at (0, 0, -LOOK_Z), 60 degrees vertically.
const EYE_Y: f64 = 1.0;
const LOOK_Z: f64 = 6.0;
const FOV_Y: f64 = 60.0;
/// The plane: the `plane` mesh scaled by (SX, 1, SZ), moved to (0, 0, TZ); mapping_scale (MU, MV).
const SX: f64 = 10.0;
const SZ: f64 = 40.0;
const TZ: f64 = -40.0;
const MU: f64 = 8.0;
const MV: f64 = 32.0;
/// ColorCodedLevels.exr is 512 x 512 with 10 levels.
const SIZE: f64 = 512.0;
const LEVELS: usize = 10;

fn scene_toml(exr: &str) -> String {
    format!(
        r#"
[output]
width = {W}
height = {H}
color = "rgba32f"
background = [0.0, 0.0, 0.0]
[camera]
position = [0.0, {EYE_Y}, 0.0]
look_at = [0.0, 0.0, -{LOOK_Z}]
fov_y = {FOV_Y}
near = 0.1
far = 200.0
[[textures]]
name = "levels"
path = {exr:?}
mipmaps = "file"
[[materials]]
name = "levels"
texture = "levels"
shading = "unlit"
mapping_scale = [{MU}, {MV}]
filter = {{ mag = "nearest", min = "nearest", mip = "nearest" }}
[[objects]]
mesh = "plane"
material = "levels"
translate = [0.0, 0.0, {TZ}]
scale = [{SX}, 1.0, {SZ}]
"#
    )
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> V3 {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// Texel-space (u, v) (level 0 texels) where the view ray through screen point (x, y)
/// (pixels, from the top left) meets the plane; None where it misses it.
fn uv_at(x: f64, y: f64) -> Option<(f64, f64)> {
    let eye = [0.0, EYE_Y, 0.0];
    let f = norm(sub([0.0, 0.0, -LOOK_Z], eye));
    let r = norm(cross(f, [0.0, 1.0, 0.0]));
    let u = cross(r, f);
    let t = (FOV_Y.to_radians() / 2.0).tan();
    let nx = (2.0 * x / W as f64 - 1.0) * t * W as f64 / H as f64;
    let ny = (1.0 - 2.0 * y / H as f64) * t;
    let d: V3 = std::array::from_fn(|k| f[k] + nx * r[k] + ny * u[k]);
    if d[1] >= -1e-9 {
        return None;
    }
    let s = -eye[1] / d[1];
    let (px, pz) = (eye[0] + s * d[0], eye[2] + s * d[2]);
    // Object space of the plane mesh: s = (1 + x)/2, t = (1 + z)/2, times mapping_scale.
    let (ox, oz) = (px / SX, (pz - TZ) / SZ);
    if ox.abs() > 1.0 || oz.abs() > 1.0 {
        return None;
    }
    Some(((1.0 + ox) / 2.0 * MU * SIZE, (1.0 + oz) / 2.0 * MV * SIZE))
}

/// The range of lambda the spec allows at screen point (x, y): rho from the largest
/// component (low) to the sum of components (high) of the one-pixel differences.
fn lambda_range(x: f64, y: f64) -> Option<(f64, f64)> {
    let c = uv_at(x, y)?;
    let dx = uv_at(x + 1.0, y)?;
    let dy = uv_at(x, y + 1.0)?;
    let (ux, vx) = ((dx.0 - c.0).abs(), (dx.1 - c.1).abs());
    let (uy, vy) = ((dy.0 - c.0).abs(), (dy.1 - c.1).abs());
    let lo = ux.max(vx).max(uy.max(vy));
    let hi = (ux + vx).max(uy + vy);
    Some((lo.log2(), hi.log2()))
}

/// The reference's own lambda at pixel (i, j): log2(max(rho_x, rho_y)), rho the length of
/// the one-pixel differences between the centres of its 2x2 quad (coarse derivatives).
fn lambda_exact(i: u32, j: u32) -> Option<f64> {
    let (x, y) = ((i & !1) as f64 + 0.5, (j & !1) as f64 + 0.5);
    let c = uv_at(x, y)?;
    let dx = uv_at(x + 1.0, y)?;
    let dy = uv_at(x, y + 1.0)?;
    let rx = (dx.0 - c.0).hypot(dx.1 - c.1);
    let ry = (dy.0 - c.0).hypot(dy.1 - c.1);
    Some(rx.max(ry).log2())
}

/// Vulkan's mip level for `mip = "nearest"` at LOD `lambda`.
fn nearest_level(lambda: f64) -> usize {
    let q = (LEVELS - 1) as f64;
    if lambda <= 0.5 {
        0
    } else {
        ((lambda + 0.5).ceil() - 1.0).min(q) as usize
    }
}

/// The levels the reference allows at pixel (i, j): over its 2x2 quad's derivative points
/// and the LOD error. None where some point misses the plane.
fn allowed(i: u32, j: u32) -> Option<(usize, usize, f64)> {
    let (qx, qy) = ((i & !1) as f64, (j & !1) as f64);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    // Differences between the quad's pixel centres, and one pixel beyond (fine or coarse).
    for ox in [-0.5, 0.5, 1.5] {
        for oy in [-0.5, 0.5, 1.5] {
            let (a, b) = lambda_range(qx + ox, qy + oy)?;
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    let (a, b) = lambda_range(i as f64, j as f64)?;
    let centre = (a + b) / 2.0;
    let err = 1.0 / 16.0;
    Some((nearest_level(lo - err), nearest_level(hi + err), centre))
}

/// The level a pixel's colour says (None for black cells, digits, and ambiguous hues):
/// 0 white, 1 cyan, 2 magenta, 3 blue, 4 yellow, 5 green, 6 red; 7 (grey), 8 (cyan) and 9
/// (magenta) share the hues of 0, 1 and 2: [`candidates`] gives both.
fn level_of(p: [f32; 4]) -> Option<usize> {
    let m = p[0].max(p[1]).max(p[2]);
    if m < 0.5 {
        return None;
    }
    let on = p.map(|c| {
        if c > 0.75 * m {
            Some(true)
        } else if c < 0.25 * m {
            Some(false)
        } else {
            None
        }
    });
    Some(match (on[0]?, on[1]?, on[2]?) {
        (true, true, true) => 0,
        (false, true, true) => 1,
        (true, false, true) => 2,
        (false, false, true) => 3,
        (true, true, false) => 4,
        (false, true, false) => 5,
        (true, false, false) => 6,
        _ => return None,
    })
}

/// The levels a colour class may be.
fn candidates(class: usize) -> Vec<usize> {
    if class < 3 {
        vec![class, class + 7]
    } else {
        vec![class]
    }
}

#[test]
fn color_coded_levels_sit_where_the_reference_lod_puts_them() {
    let Some(data) = data_dir() else { return };
    let exr = data.join("openexr-images/ColorCodedLevels.exr");
    let scene = scene_from_str(&scene_toml(path_str(&exr)));
    let img = render(&scene);
    let (mut checked, mut unique, mut exact, mut bad) = (0, 0, 0, Vec::new());
    let mut seen = [0usize; LEVELS];
    for j in 0..H {
        for i in 0..W {
            let Some((lo, hi, lambda)) = allowed(i, j) else {
                continue;
            };
            let Some(got) = level_of(img.pixels[(j * W + i) as usize]) else {
                continue;
            };
            checked += 1;
            seen[got] += 1;
            if lo == hi {
                unique += 1;
            }
            if lambda_exact(i, j).is_some_and(|l| candidates(got).contains(&nearest_level(l))) {
                exact += 1;
            }
            if !candidates(got).iter().any(|l| (lo..=hi).contains(l)) {
                bad.push(format!(
                    "({i}, {j}): level {got}, the reference allows {lo}..={hi} (lambda {lambda:.3})"
                ));
            }
        }
    }
    eprintln!(
        "{checked} pixels classified, {unique} with one allowed level, {exact} at the level of \
         the exact formula; per level {seen:?}"
    );
    assert!(
        bad.is_empty(),
        "{} of {checked} pixels show a level the LOD formula does not allow; first: {}",
        bad.len(),
        bad[..bad.len().min(5)].join("; ")
    );
    // The plane must show levels 0 to 6, and the exact formula's level at nearly every pixel
    // (the allowed ranges alone are up to a level wide where derivatives are diagonal).
    assert!(checked > 5000, "{checked}");
    assert!(
        exact * 100 > checked * 95,
        "{exact} of {checked} at the exact level"
    );
    for (level, n) in seen.iter().enumerate().take(7) {
        assert!(*n > 50, "level {level} seen at {n} pixels: {seen:?}");
    }
    band_boundaries(&img);
}

/// Down the centre column: the row where each level begins, on the GPU and where the
/// reference's lambda crosses k - 1/2 (printed for the closing note, and within 2 rows).
fn band_boundaries(img: &specula::image_io::Rgba32f) {
    let i = W / 2 + 3;
    let mut last_ref = None;
    let mut rows = Vec::new();
    for j in (0..H).rev() {
        let Some((a, b)) = lambda_range(i as f64 + 0.5, j as f64 + 0.5) else {
            continue;
        };
        let level = nearest_level((a + b) / 2.0);
        if last_ref.is_some_and(|l| l != level) && level < 7 {
            rows.push((level, j));
        }
        last_ref = Some(level);
    }
    for (level, j) in rows {
        // The first GPU row (going up) within 6 rows that shows this level.
        let gpu = (j.saturating_sub(6)..=(j + 6).min(H - 1)).rev().find(|&r| {
            (0..8).any(|di| {
                level_of(img.pixels[(r * W + i - 4 + di) as usize])
                    .is_some_and(|c| candidates(c).contains(&level))
            })
        });
        eprintln!(
            "level {level}: the reference's band starts at row {j}, the GPU's near row {gpu:?}"
        );
        assert!(
            gpu.is_some_and(|g| g.abs_diff(j) <= 2),
            "level {level}'s band starts at row {gpu:?}, the reference's at {j}"
        );
    }
}
