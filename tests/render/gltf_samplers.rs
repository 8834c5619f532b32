//! Each glTF texture is sampled with its own sampler: a quad whose base colour is filtered
//! LINEAR and whose normal texture is NEAREST, lit by one light, against Blinn-Phong computed
//! on the CPU (in f64) from the texels, at pixels where the two filters give different normals.

use crate::common;
use common::*;

const SIZE: u32 = 128;
const BASE: [[u8; 4]; 4] = [
    [230, 40, 40, 255],
    [40, 200, 60, 255],
    [50, 60, 220, 255],
    [220, 210, 50, 255],
];

/// The normal texture's texel (x, y) of a 4 x 4 map: columns tilted alternately towards +x
/// and -x in tangent space (x only, so the bitangent's sign does not enter).
fn normal_texel(x: usize, _y: usize) -> [u8; 4] {
    if x.is_multiple_of(2) {
        [230, 128, 200, 255]
    } else {
        [25, 128, 200, 255]
    }
}

/// Writes the quad's glTF (a 2 x 2 base colour, LINEAR; a 4 x 4 normal texture, NEAREST; both
/// clamped) and its two PNG images into `dir`.
fn write_quad(dir: &std::path::Path) -> std::path::PathBuf {
    let base: Vec<u8> = BASE.iter().flatten().copied().collect();
    image::save_buffer(
        dir.join("base.png"),
        &base,
        2,
        2,
        image::ExtendedColorType::Rgba8,
    )
    .unwrap();
    let normal: Vec<u8> = (0..16).flat_map(|i| normal_texel(i % 4, i / 4)).collect();
    image::save_buffer(
        dir.join("normal.png"),
        &normal,
        4,
        4,
        image::ExtendedColorType::Rgba8,
    )
    .unwrap();
    // The quad [-1, 1]^2 at z = 0 facing +z; glTF's v runs down the image.
    let positions: [[f32; 3]; 4] = [[-1., -1., 0.], [1., -1., 0.], [1., 1., 0.], [-1., 1., 0.]];
    let normals = [[0f32, 0., 1.]; 4];
    let uvs: [[f32; 2]; 4] = [[0., 1.], [1., 1.], [1., 0.], [0., 0.]];
    let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin: Vec<u8> = Vec::new();
    bin.extend(positions.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bin.extend(normals.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bin.extend(uvs.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bin.extend(indices.iter().flat_map(|v| v.to_le_bytes()));
    let doc = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2 },
            "indices": 3, "material": 0 }] }],
        "materials": [{
            "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } },
            "normalTexture": { "index": 1 },
            "doubleSided": true }],
        "textures": [{ "sampler": 0, "source": 0 }, { "sampler": 1, "source": 1 }],
        "samplers": [
            { "magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071 },
            { "magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071 }],
        "images": [{ "uri": "base.png" }, { "uri": "normal.png" }],
        "buffers": [{ "byteLength": bin.len(), "uri": format!(
            "data:application/octet-stream;base64,{}", base64::encode(&bin)) }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 96, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 128, "byteLength": 24 }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 4,
              "min": [-1, -1, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "type": "VEC3", "count": 4 },
            { "bufferView": 2, "componentType": 5126, "type": "VEC2", "count": 4 },
            { "bufferView": 3, "componentType": 5125, "type": "SCALAR", "count": 6 }],
    });
    let p = dir.join("quad.gltf");
    std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    p
}

fn srgb_decode(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Bilinear filtering of an n x n map at (u, v), clamped to the edge, of `texel` (decoded).
fn bilinear(n: usize, uv: [f64; 2], texel: impl Fn(usize, usize) -> [f64; 3]) -> [f64; 3] {
    let x = uv[0] * n as f64 - 0.5;
    let y = uv[1] * n as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |i: f64, j: f64| {
        let c = |k: f64| k.clamp(0.0, n as f64 - 1.0) as usize;
        texel(c(i), c(j))
    };
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = (1.0 - fy) * ((1.0 - fx) * at(x0, y0)[k] + fx * at(x0 + 1.0, y0)[k])
            + fy * ((1.0 - fx) * at(x0, y0 + 1.0)[k] + fx * at(x0 + 1.0, y0 + 1.0)[k]);
    }
    out
}

fn nearest(n: usize, uv: [f64; 2], texel: impl Fn(usize, usize) -> [f64; 3]) -> [f64; 3] {
    let c = |t: f64| ((t * n as f64).floor() as usize).min(n - 1);
    texel(c(uv[0]), c(uv[1]))
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / l)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Blinn-Phong (ambient 0.2, one white directional light, the glTF fallback's specular 0.5
/// and shininess 32) at world point p with base colour `base` and the decoded normal map
/// value m (tangent +x, normal +z).
fn shade(p: [f64; 3], base: [f64; 3], m: [f64; 3]) -> [f64; 3] {
    let c = m.map(|v| v * 2.0 - 1.0);
    let n = normalize(c); // t = +x, b = +y (c.y is the texel's 128: about 0), n = +z
    let l = normalize([0.6, 0.0, 0.8]);
    let v = normalize([-p[0], -p[1], 2.0 - p[2]]);
    let h = normalize([l[0] + v[0], l[1] + v[1], l[2] + v[2]]);
    let spec = 0.5 * dot(n, h).max(0.0).powf(32.0);
    [0, 1, 2].map(|k| 0.2 * base[k] + base[k] * dot(n, l).max(0.0) + spec)
}

#[test]
fn normal_texture_uses_its_own_nearest_sampler() {
    let dir = out_dir("gltf_samplers");
    let gltf = write_quad(&dir);
    // The quad fills the view exactly: half-height 1 at distance 2.
    let fov = 2.0 * (0.5f64).atan().to_degrees();
    let scene = scene_from_str(&format!(
        r#"
[output]
width = {SIZE}
height = {SIZE}
color = "rgba32f"
[camera]
position = [0.0, 0.0, 2.0]
look_at = [0.0, 0.0, 0.0]
fov_y = {fov}
[ambient]
color = [0.2, 0.2, 0.2]
[[lights]]
kind = "directional"
direction = [-0.6, 0.0, -0.8]
[[objects]]
gltf = "{}"
"#,
        gltf.display()
    ));
    let img = render(&scene);
    let base_texel = |x: usize, y: usize| BASE[y * 2 + x].map(srgb_decode);
    let base_texel = |x, y| {
        let c = base_texel(x, y);
        [c[0], c[1], c[2]]
    };
    let normal_value = |x, y| {
        let t: [u8; 4] = normal_texel(x, y);
        [t[0], t[1], t[2]].map(|c| c as f64 / 255.0)
    };
    let mut checked = 0;
    // A quarter texel of the normal map in from its vertical texel edges (32 px per texel, edges
    // at 32, 64, 96): NEAREST gives that texel's normal, LINEAR a quarter of the way to the next.
    for py in [20u32, 52, 84, 108] {
        for px in [24u32, 40, 56, 72, 88, 104] {
            let uv = [
                (px as f64 + 0.5) / SIZE as f64,
                (py as f64 + 0.5) / SIZE as f64,
            ];
            let p = [uv[0] * 2.0 - 1.0, 1.0 - uv[1] * 2.0, 0.0];
            let base = bilinear(2, uv, base_texel);
            let want = shade(p, base, nearest(4, uv, normal_value));
            let wrong = shade(p, base, bilinear(4, uv, normal_value));
            let got = img.pixels[(py * SIZE + px) as usize];
            let far = (0..3)
                .map(|k| (want[k] - wrong[k]).abs())
                .fold(0.0, f64::max);
            assert!(far > 0.05, "({px}, {py}): the filters hardly differ here");
            for k in 0..3 {
                assert!(
                    (got[k] as f64 - want[k]).abs() < 0.01,
                    "({px}, {py}) channel {k}: {} vs {:.4} (NEAREST normal), {:.4} if LINEAR",
                    got[k],
                    want[k],
                    wrong[k]
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 24);
}
