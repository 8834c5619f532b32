//! Loading builds what the scene's materials read: tangents only for meshes drawn with a
//! normal map (the only shading variant that reads the tangent attribute), and where they are
//! built they are MikkTSpace's, compared with the `mikktspace` crate called here directly.
//! No GPU: these check the loaded assets.

use crate::common;
use common::*;
use specula::assets::{self, MeshData, UNUSED_TANGENT};
use std::path::{Path, PathBuf};

/// A curved grid of `k` x `k` cells as a glTF file with POSITION, NORMAL and TEXCOORD_0
/// (mirrored in s on the right half, so MikkTSpace splits the seam's vertices), indexed, no
/// TANGENT and no material. Returns the .gltf path.
fn write_grid(dir: &Path, name: &str, k: u32) -> PathBuf {
    write_grid_with(dir, name, k, true, 0.2)
}

/// [`write_grid`] with or without NORMAL, with height `amplitude` (0: flat).
fn write_grid_with(dir: &Path, name: &str, k: u32, normals: bool, amplitude: f32) -> PathBuf {
    let n = k + 1;
    let (mut pos, mut nrm, mut uv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (
                i as f32 / k as f32 * 2.0 - 1.0,
                j as f32 / k as f32 * 2.0 - 1.0,
            );
            // y = 0.2 sin(2x) cos(z): a smooth surface, so tangents vary per vertex.
            let y = amplitude * (2.0 * x).sin() * z.cos();
            let (dx, dz) = (
                2.0 * amplitude * (2.0 * x).cos() * z.cos(),
                -amplitude * (2.0 * x).sin() * z.sin(),
            );
            let l = (dx * dx + 1.0 + dz * dz).sqrt();
            pos.push([x, y, z]);
            nrm.push([-dx / l, 1.0 / l, -dz / l]);
            let s = if x <= 0.0 {
                (x + 1.0) * 0.5
            } else {
                (1.0 - x) * 0.5
            };
            uv.push([s, (z + 1.0) * 0.5]);
        }
    }
    let mut idx: Vec<u32> = Vec::new();
    for j in 0..k {
        for i in 0..k {
            let a = j * n + i;
            idx.extend([a, a + n, a + 1, a + 1, a + n, a + n + 1]);
        }
    }
    let mut bin: Vec<u8> = Vec::new();
    let mut view = |bytes: &[u8]| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        (offset, bytes.len())
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let p = view(&f32s(&pos.concat()));
    let q = view(&f32s(&nrm.concat()));
    let t = view(&f32s(&uv.concat()));
    let i = view(
        &idx.iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    let count = n * n;
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
"nodes": [{{"mesh": 0}}],
"meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, {normal}"TEXCOORD_0": 2}}, "indices": 3}}]}}],
"buffers": [{{"uri": "{name}.bin", "byteLength": {len}}}],
"bufferViews": [
 {{"buffer": 0, "byteOffset": {}, "byteLength": {}}}, {{"buffer": 0, "byteOffset": {}, "byteLength": {}}},
 {{"buffer": 0, "byteOffset": {}, "byteLength": {}}}, {{"buffer": 0, "byteOffset": {}, "byteLength": {}}}],
"accessors": [
 {{"bufferView": 0, "componentType": 5126, "count": {count}, "type": "VEC3", "min": [-1, -1, -1], "max": [1, 1, 1]}},
 {{"bufferView": 1, "componentType": 5126, "count": {count}, "type": "VEC3"}},
 {{"bufferView": 2, "componentType": 5126, "count": {count}, "type": "VEC2"}},
 {{"bufferView": 3, "componentType": 5125, "count": {}, "type": "SCALAR"}}]}}"#,
        p.0,
        p.1,
        q.0,
        q.1,
        t.0,
        t.1,
        i.0,
        i.1,
        idx.len(),
        len = bin.len(),
        normal = if normals { "\"NORMAL\": 1, " } else { "" },
    );
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

/// A scene drawing the glTF file once per entry of `materials` (a material name, or none for
/// the file's own): "plain" is Blinn-Phong, "mapped" has a normal map, "bumped" a bump map.
fn scene_with(gltf: &Path, materials: &[Option<&str>]) -> specula::scene::Scene {
    let mut s = String::from(
        r#"
[output]
width = 32
height = 18
[camera]
position = [0.0, 2.0, 2.0]
look_at = [0.0, 0.0, 0.0]
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.4]
[[textures]]
name = "n"
color_space = "linear"
procedural = { kind = "checker", size = 16, cells = 2 }
[[materials]]
name = "plain"
[[materials]]
name = "mapped"
normal_map = "n"
[[materials]]
name = "bumped"
bump = { height = "n", scale = 0.1 }
"#,
    );
    for m in materials {
        s.push_str(&format!("[[objects]]\ngltf = {:?}\n", path_str(gltf)));
        if let Some(m) = m {
            s.push_str(&format!("material = {m:?}\n"));
        }
    }
    scene_from_str(&s)
}

fn has_no_tangents(m: &MeshData) -> bool {
    m.vertices.iter().all(|v| v.tangent == UNUSED_TANGENT)
}

#[test]
fn a_mesh_whose_material_reads_no_tangent_builds_none() {
    let dir = out_dir("loading");
    let gltf = write_grid(&dir, "plain_grid", 8);
    // The file's own (default) material, a plain scene material and a bump map (which
    // perturbs the normal by screen derivatives, not the tangent): no MikkTSpace for any.
    let scene = scene_with(&gltf, &[None, Some("plain"), Some("bumped")]);
    let a = assets::load(&scene).unwrap();
    assert_eq!(a.gltf.len(), 3);
    assert_eq!(
        a.generated_tangents, 0,
        "MikkTSpace ran for a mesh nothing reads tangents of"
    );
    for g in &a.gltf {
        assert!(has_no_tangents(&g.mesh));
        // Not split at the mirrored seam either: one vertex per file vertex.
        assert_eq!(g.mesh.vertices.len(), 81);
        assert_eq!(g.mesh.indices.len(), 8 * 8 * 6);
    }
    // The library's own loader says the same for the file's material.
    let model = specula::scene::load_gltf_with(&gltf, &specula::scene::reads_tangents).unwrap();
    assert_eq!(model.generated_tangents, 0);
    assert!(model.primitives[0].mesh.tangents.is_empty());
}

#[test]
fn a_primitive_drawn_with_two_materials_is_built_for_each() {
    let dir = out_dir("loading");
    let gltf = write_grid(&dir, "two_materials", 8);
    let scene = scene_with(&gltf, &[Some("plain"), Some("mapped"), None]);
    let a = assets::load(&scene).unwrap();
    assert_eq!(a.gltf.len(), 3);
    assert_eq!(
        a.generated_tangents, 1,
        "tangents once, for the normal-mapped draw"
    );
    assert!(has_no_tangents(&a.gltf[0].mesh));
    assert!(!has_no_tangents(&a.gltf[1].mesh));
    assert!(has_no_tangents(&a.gltf[2].mesh));
    // The mirrored seam splits the normal-mapped copy's vertices only.
    assert!(a.gltf[1].mesh.vertices.len() > 81);
    assert_eq!(a.gltf[0].mesh.vertices.len(), 81);
}

/// Gram-Schmidt of MikkTSpace's tangent against the normal, in f64 (the mesh convention,
/// src/scene/mesh.rs `orthonormal_tangent`, for non-degenerate UVs as here).
fn orthonormalised(n: [f32; 3], t: [f32; 4]) -> [f32; 4] {
    let nn = n.map(|x| x as f64);
    let l = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
    let nn = nn.map(|x| x * (1.0 / l));
    let tt = [t[0], t[1], t[2]].map(|x| x as f64);
    let d = nn[0] * tt[0] + nn[1] * tt[1] + nn[2] * tt[2];
    let o = [tt[0] - nn[0] * d, tt[1] - nn[1] * d, tt[2] - nn[2] * d];
    let lo = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
    assert!(lo > 1e-6, "degenerate tangent {t:?}");
    let o = o.map(|x| x * (1.0 / lo));
    [
        o[0] as f32,
        o[1] as f32,
        o[2] as f32,
        if t[3] < 0.0 { -1.0 } else { 1.0 },
    ]
}

/// The loaded triangles, as MikkTSpace sees them, with its tangent per corner.
struct Corners<'a> {
    mesh: &'a MeshData,
    tangents: Vec<Option<[f32; 4]>>,
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _: usize) -> usize {
        3
    }
    fn position(&self, f: usize, v: usize) -> [f32; 3] {
        self.mesh.vertices[self.mesh.indices[f * 3 + v] as usize].position
    }
    fn normal(&self, f: usize, v: usize) -> [f32; 3] {
        self.mesh.vertices[self.mesh.indices[f * 3 + v] as usize].normal
    }
    fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
        self.mesh.vertices[self.mesh.indices[f * 3 + v] as usize].uv
    }
    fn set_tangent_encoded(&mut self, t: [f32; 4], f: usize, v: usize) {
        self.tangents[f * 3 + v] = Some(t);
    }
}

#[test]
fn a_normal_mapped_meshs_tangents_are_mikktspaces_bit_for_bit() {
    let dir = out_dir("loading");
    let gltf = write_grid(&dir, "mapped_grid", 12);
    let scene = scene_with(&gltf, &[Some("mapped")]);
    let a = assets::load(&scene).unwrap();
    assert_eq!(a.generated_tangents, 1);
    let mesh = &a.gltf[0].mesh;
    let mut c = Corners {
        mesh,
        tangents: vec![None; mesh.indices.len()],
    };
    assert!(mikktspace::generate_tangents(&mut c));
    // Each vertex carries the tangent of the first corner that uses it; a vertex's other
    // corners agree with it within the loader's split threshold (else they were split off).
    let mut first = vec![true; mesh.vertices.len()];
    let mut exact = 0;
    for (k, t) in c.tangents.iter().enumerate() {
        let v = mesh.indices[k] as usize;
        let vert = &mesh.vertices[v];
        let want = orthonormalised(vert.normal, t.expect("a tangent for every corner"));
        if std::mem::replace(&mut first[v], false) {
            assert_eq!(
                vert.tangent.map(f32::to_bits),
                want.map(f32::to_bits),
                "vertex {v} (corner {k}): {:?} vs MikkTSpace {want:?}",
                vert.tangent
            );
            exact += 1;
        } else {
            let dot: f32 = (0..3).map(|i| vert.tangent[i] * want[i]).sum();
            assert!(vert.tangent[3] == want[3] && dot > 0.9999, "corner {k}");
        }
    }
    assert_eq!(exact, mesh.vertices.len(), "a vertex no corner uses");
}

#[test]
fn flat_normals_share_the_vertices_of_flat_regions_where_no_tangents_are_built() {
    let dir = out_dir("loading");
    let flat = write_grid_with(&dir, "flat_no_normals", 8, false, 0.0);
    let curved = write_grid_with(&dir, "curved_no_normals", 8, false, 0.2);
    let scene = scene_with(&flat, &[Some("plain"), Some("mapped")]);
    let a = assets::load(&scene).unwrap();
    let (shared, corners) = (&a.gltf[0].mesh, &a.gltf[1].mesh);
    // A plane: every triangle's normal is +Y, so every vertex stays one vertex ...
    assert_eq!(shared.vertices.len(), 81);
    assert!(shared.vertices.iter().all(|v| v.normal == [0.0, 1.0, 0.0]));
    // ... except where tangents are built from the corners (one vertex per corner).
    assert!(corners.vertices.len() >= 8 * 8 * 6);
    // The same triangles either way: equal corner positions, uvs and normals, in order.
    assert_eq!(shared.indices.len(), corners.indices.len());
    for (&i, &j) in shared.indices.iter().zip(&corners.indices) {
        let (a, b) = (shared.vertices[i as usize], corners.vertices[j as usize]);
        assert_eq!((a.position, a.normal, a.uv), (b.position, b.normal, b.uv));
    }
    // A curved surface: neighbouring triangles' normals differ, so (almost) every corner is
    // its own vertex.
    let scene = scene_with(&curved, &[Some("plain")]);
    let a = assets::load(&scene).unwrap();
    assert!(a.gltf[0].mesh.vertices.len() > 8 * 8 * 5);
}
