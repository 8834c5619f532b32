//! The CPU forms of the lookups shaders/common/envmap.glsl does on the GPU (tests compare
//! the two), and the resampling of an OpenEXR cube strip into Vulkan's faces.

use crate::image_io::Rgba32f;
use glam::DVec3;

/// Vulkan's cube-face table: the direction through (s, t) in [0, 1] of face f (+X -X +Y -Y +Z -Z).
pub fn vulkan_face_dir(f: usize, s: f64, t: f64) -> DVec3 {
    let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
    match f {
        0 => DVec3::new(1.0, -b, -a),
        1 => DVec3::new(-1.0, -b, a),
        2 => DVec3::new(a, 1.0, b),
        3 => DVec3::new(a, -1.0, -b),
        4 => DVec3::new(a, -b, 1.0),
        _ => DVec3::new(-a, -b, -1.0),
    }
}

/// Vulkan's major-axis selection: (face, s, t).
pub fn vulkan_face_st(r: DVec3) -> (usize, f64, f64) {
    let a = r.abs();
    let (f, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if r.x >= 0.0 {
            (0, -r.z, -r.y, a.x)
        } else {
            (1, r.z, -r.y, a.x)
        }
    } else if a.y >= a.z {
        if r.y >= 0.0 {
            (2, r.x, r.z, a.y)
        } else {
            (3, r.x, -r.z, a.y)
        }
    } else if r.z >= 0.0 {
        (4, r.x, -r.y, a.z)
    } else {
        (5, -r.x, -r.y, a.z)
    };
    (f, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0))
}

/// OpenEXR's `CubeMap::faceAndPixelPosition` then `pixelPosition`: the continuous pixel
/// position (x, y) in the vertical strip of faces of size `n` for direction `r`.
pub fn openexr_cube_pixel(r: DVec3, n: u32) -> (f64, f64) {
    let m = (n.max(1) - 1) as f64;
    let a = r.abs();
    let (face, px, py) = if a.x >= a.y && a.x >= a.z {
        if a.x == 0.0 {
            return (0.0, m);
        }
        (if r.x > 0.0 { 0 } else { 1 }, r.y / a.x, r.z / a.x)
    } else if a.y >= a.z {
        (if r.y > 0.0 { 2 } else { 3 }, r.x / a.y, r.z / a.y)
    } else {
        (if r.z > 0.0 { 4 } else { 5 }, r.x / a.z, r.y / a.z)
    };
    let (pifx, pify) = ((px + 1.0) / 2.0 * m, (py + 1.0) / 2.0 * m);
    let y0 = (face * n) as f64;
    let (x, y) = match face {
        0 => (pify, m - pifx),
        1 => (m - pify, m - pifx),
        2 => (pifx, m - pify),
        3 => (pifx, pify),
        4 => (m - pifx, m - pify),
        _ => (pifx, m - pify),
    };
    (x, y0 + y)
}

/// OpenEXR's lat-long (s, t) in [0, 1] of a direction (s over pixel centres for EXR).
pub fn latlong_st(r: DVec3) -> (f64, f64) {
    let r = r.normalize();
    let s = if r.x == 0.0 && r.z == 0.0 {
        0.5
    } else {
        0.5 - r.x.atan2(r.z) / (2.0 * std::f64::consts::PI)
    };
    (s, r.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI)
}

/// The sphere map's (s, t) (see envmap.glsl); straight back gives (1, 1/2), on the rim.
pub fn sphere_st(r: DVec3) -> (f64, f64) {
    let e = DVec3::new(r.x, r.y, -r.z).normalize();
    let m = (e.x * e.x + e.y * e.y + (e.z - 1.0) * (e.z - 1.0)).sqrt();
    if m < 1e-7 {
        return (1.0, 0.5);
    }
    (e.x / (2.0 * m) + 0.5, 0.5 - e.y / (2.0 * m))
}

/// Bilinear sample of `img` at continuous pixel position (x, y) (pixel centres at integers),
/// clamped to the rectangle [x0, x1] x [y0, y1] of pixel indices.
fn bilinear(img: &Rgba32f, x: f64, y: f64, rect: (u32, u32, u32, u32)) -> [f32; 4] {
    let (x0, y0, x1, y1) = rect;
    let x = x.clamp(x0 as f64, x1 as f64);
    let y = y.clamp(y0 as f64, y1 as f64);
    let (ix, iy) = (x.floor() as u32, y.floor() as u32);
    let (fx, fy) = (x - ix as f64, y - iy as f64);
    let (jx, jy) = ((ix + 1).min(x1), (iy + 1).min(y1));
    let p = |x: u32, y: u32| img.pixels[(y * img.width + x) as usize];
    let mut out = [0.0; 4];
    for (c, o) in out.iter_mut().enumerate() {
        let v = (1.0 - fx) * (1.0 - fy) * p(ix, iy)[c] as f64
            + fx * (1.0 - fy) * p(jx, iy)[c] as f64
            + (1.0 - fx) * fy * p(ix, jy)[c] as f64
            + fx * fy * p(jx, jy)[c] as f64;
        *o = v as f32;
    }
    out
}

/// Resample an OpenEXR cube strip (n x 6n) into six Vulkan faces of n x n, each texel read
/// at the pixel position OpenEXR gives its direction (bilinear within that face).
pub fn openexr_cube_to_vulkan(strip: &Rgba32f) -> Vec<Rgba32f> {
    let n = strip.width;
    (0..6)
        .map(|f| {
            let mut pixels = Vec::with_capacity((n * n) as usize);
            for j in 0..n {
                for i in 0..n {
                    let s = (i as f64 + 0.5) / n as f64;
                    let t = (j as f64 + 0.5) / n as f64;
                    let r = vulkan_face_dir(f, s, t);
                    let (x, y) = openexr_cube_pixel(r, n);
                    let face = (y / n as f64).floor().clamp(0.0, 5.0) as u32;
                    pixels.push(bilinear(
                        strip,
                        x,
                        y,
                        (0, face * n, n - 1, face * n + n - 1),
                    ));
                }
            }
            Rgba32f {
                width: n,
                height: n,
                pixels,
            }
        })
        .collect()
}
