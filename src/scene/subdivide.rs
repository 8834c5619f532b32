//! `objects[].subdivide = n`: every triangle split into n^2 on a barycentric grid, the lecture's
//! answer to affine flaws ("subdivide the texture-mapped triangles into smaller triangles").
//!
//! A new vertex at barycentric (i, j, k) / n of a triangle (a, b, c), i + j + k = n, carries
//! (i a + j b + k c) / n of every attribute (position, normal, uv, tangent), computed in f64.
//! Vertices on an edge are made once per edge of the original index buffer, so neighbours share
//! them; and as each weight is an integer over n and a two-term sum does not depend on its order,
//! the edge vertices of two triangles whose edge has different indices (a seam, a flattened
//! glTF primitive) still land on the same bits: no cracks either way.

use std::collections::HashMap;

use crate::scene::mesh::Mesh;

/// The largest `subdivide` (n^2 = 4096 triangles for each one of the mesh).
pub const MAX_SUBDIVIDE: u32 = 64;
/// The most triangles a subdivided mesh may have (the key's error beyond).
pub const MAX_SUBDIVIDED_TRIANGLES: usize = 1 << 22;

/// `mesh` with each triangle split into n^2 (n >= 1; 1 returns it unchanged). Triangles keep
/// their winding: sub-triangles are listed in the order of their parent's corners.
pub fn subdivide(mesh: &Mesh, n: u32) -> Mesh {
    if n <= 1 {
        return mesh.clone();
    }
    let mut out = Mesh {
        positions: mesh.positions.clone(),
        normals: mesh.normals.clone(),
        uvs: mesh.uvs.clone(),
        tangents: mesh.tangents.clone(),
        indices: Vec::with_capacity(mesh.indices.len() * (n * n) as usize),
    };
    // Edge (lo, hi) -> the index of its first interior vertex (counting from lo); n - 1 of them.
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    let n_us = n as usize;
    for f in mesh.indices.chunks_exact(3) {
        // grid[row][col]: the vertex with weights (n - row - col, col, row) on (a, b, c).
        let mut grid: Vec<Vec<u32>> = (0..=n_us).map(|r| vec![0; n_us + 1 - r]).collect();
        for row in 0..=n {
            for col in 0..=n - row {
                let w = [n - row - col, col, row];
                grid[row as usize][col as usize] = vertex(&mut out, &mut edges, f, w, n);
            }
        }
        // Upward triangles (a-side corner first), then the downward ones between them.
        for row in 0..n_us {
            for col in 0..n_us - row {
                let (p, q, r) = (grid[row][col], grid[row][col + 1], grid[row + 1][col]);
                out.indices.extend([p, q, r]);
                if col + 1 < n_us - row {
                    let s = grid[row + 1][col + 1];
                    out.indices.extend([q, s, r]);
                }
            }
        }
    }
    out
}

/// The vertex with integer weights `w` (summing to n) on the corners `f`: a corner itself, a
/// vertex shared along an edge, or a new interior vertex.
fn vertex(
    out: &mut Mesh,
    edges: &mut HashMap<(u32, u32), u32>,
    f: &[u32],
    w: [u32; 3],
    n: u32,
) -> u32 {
    let nonzero: Vec<usize> = (0..3).filter(|&k| w[k] > 0).collect();
    match nonzero[..] {
        [k] => f[k],
        [k0, k1] => {
            let (a, b, wb) = if f[k0] < f[k1] {
                (f[k0], f[k1], w[k1])
            } else {
                (f[k1], f[k0], w[k0])
            };
            // The edge's n - 1 vertices are made in one go, ordered from a to b.
            let first = *edges.entry((a, b)).or_insert_with(|| {
                let first = out.positions.len() as u32;
                for s in 1..n {
                    push(out, &[(a, n - s), (b, s)], n);
                }
                first
            });
            first + wb - 1
        }
        _ => {
            push(out, &[(f[0], w[0]), (f[1], w[1]), (f[2], w[2])], n);
            (out.positions.len() - 1) as u32
        }
    }
}

/// Append the vertex sum(w_k / n * v_k) of every attribute.
fn push(out: &mut Mesh, corners: &[(u32, u32)], n: u32) {
    fn mix<const N: usize>(v: &[[f32; N]], corners: &[(u32, u32)], n: u32) -> [f32; N] {
        let mut acc = [0f64; N];
        for &(i, w) in corners {
            let w = w as f64 / n as f64;
            for (a, x) in acc.iter_mut().zip(v[i as usize]) {
                *a += w * x as f64;
            }
        }
        acc.map(|a| a as f32)
    }
    out.positions.push(mix(&out.positions, corners, n));
    if !out.normals.is_empty() {
        out.normals.push(mix(&out.normals, corners, n));
    }
    if !out.uvs.is_empty() {
        out.uvs.push(mix(&out.uvs, corners, n));
    }
    if !out.tangents.is_empty() {
        out.tangents.push(mix(&out.tangents, corners, n));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mesh::builtin;
    use crate::scene::MeshKind;

    type V3 = [f64; 3];
    fn p64(m: &Mesh, i: u32) -> V3 {
        m.positions[i as usize].map(|x| x as f64)
    }
    fn area(m: &Mesh) -> f64 {
        m.indices
            .chunks_exact(3)
            .map(|f| {
                let (a, b, c) = (p64(m, f[0]), p64(m, f[1]), p64(m, f[2]));
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let x = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
            })
            .sum()
    }

    /// Barycentric coordinates of p in triangle (a, b, c), in f64.
    fn barycentric(p: V3, a: V3, b: V3, c: V3) -> [f64; 3] {
        let sub = |x: V3, y: V3| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
        let dot = |x: V3, y: V3| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let (v0, v1, v2) = (sub(b, a), sub(c, a), sub(p, a));
        let (d00, d01, d11) = (dot(v0, v0), dot(v0, v1), dot(v1, v1));
        let (d20, d21) = (dot(v2, v0), dot(v2, v1));
        let den = d00 * d11 - d01 * d01;
        let v = (d11 * d20 - d01 * d21) / den;
        let w = (d00 * d21 - d01 * d20) / den;
        [1.0 - v - w, v, w]
    }

    #[test]
    fn one_triangle_every_attribute_is_the_barycentric_mix() {
        let m = Mesh {
            positions: vec![[0.0, 0.0, 0.0], [3.0, 0.0, 0.5], [0.5, 2.0, -1.0]],
            normals: vec![[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
            uvs: vec![[0.0, 0.0], [1.0, 0.25], [0.3, 1.0]],
            tangents: vec![
                [1.0, 0.0, 0.0, 1.0],
                [0.0, 1.0, 0.0, -1.0],
                [0.0, 0.0, 1.0, 1.0],
            ],
            indices: vec![0, 1, 2],
        };
        for n in [1u32, 2, 3, 7, 16] {
            let s = subdivide(&m, n);
            assert_eq!(s.triangle_count(), (n * n) as usize, "n = {n}");
            // (n + 1)(n + 2) / 2 grid points, each once.
            assert_eq!(s.vertex_count(), ((n + 1) * (n + 2) / 2) as usize);
            assert!(
                (area(&s) - area(&m)).abs() < 1e-5 * area(&m),
                "area at n = {n}"
            );
            let (a, b, c) = (p64(&m, 0), p64(&m, 1), p64(&m, 2));
            for v in 0..s.vertex_count() as u32 {
                let l = barycentric(p64(&s, v), a, b, c);
                // On the grid: each coordinate a multiple of 1/n.
                for x in l {
                    assert!((x * n as f64 - (x * n as f64).round()).abs() < 1e-5);
                }
                let mix =
                    |get: &dyn Fn(usize) -> f64| l[0] * get(0) + l[1] * get(1) + l[2] * get(2);
                let i = v as usize;
                for k in 0..3 {
                    let want = mix(&|c| m.normals[c][k] as f64);
                    assert!((s.normals[i][k] as f64 - want).abs() < 1e-5, "normal {v}");
                }
                for k in 0..2 {
                    let want = mix(&|c| m.uvs[c][k] as f64);
                    assert!((s.uvs[i][k] as f64 - want).abs() < 1e-5, "uv {v}");
                }
                for k in 0..4 {
                    let want = mix(&|c| m.tangents[c][k] as f64);
                    assert!((s.tangents[i][k] as f64 - want).abs() < 1e-5, "tangent {v}");
                }
            }
            // Winding kept: every sub-triangle's geometric normal along the parent's.
            let g = |m: &Mesh, f: &[u32]| {
                let (a, b, c) = (p64(m, f[0]), p64(m, f[1]), p64(m, f[2]));
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ]
            };
            let parent = g(&m, &m.indices);
            for f in s.indices.chunks_exact(3) {
                let x = g(&s, f);
                assert!(x[0] * parent[0] + x[1] * parent[1] + x[2] * parent[2] > 0.0);
            }
        }
    }

    #[test]
    fn built_in_meshes_keep_area_and_share_edge_vertices() {
        for kind in [
            MeshKind::Plane,
            MeshKind::Cube,
            MeshKind::Sphere,
            MeshKind::Torus,
        ] {
            let m = builtin(kind);
            let n = 4;
            let s = subdivide(&m, n);
            assert_eq!(s.triangle_count(), m.triangle_count() * 16, "{kind:?}");
            assert!(
                (area(&s) - area(&m)).abs() < 1e-5 * area(&m),
                "{kind:?} area"
            );
            // Every edge of the result is used by two triangles, or lies on an edge the
            // original had only once (a boundary or seam): no T-junctions.
            let count = |m: &Mesh| {
                let mut e: HashMap<(u32, u32), u32> = HashMap::new();
                for f in m.indices.chunks_exact(3) {
                    for k in 0..3 {
                        let (a, b) = (f[k], f[(k + 1) % 3]);
                        *e.entry((a.min(b), a.max(b))).or_default() += 1;
                    }
                }
                e
            };
            let single = |e: &HashMap<(u32, u32), u32>| e.values().filter(|&&c| c == 1).count();
            assert_eq!(
                single(&count(&s)),
                single(&count(&m)) * n as usize,
                "{kind:?}"
            );
        }
    }

    #[test]
    fn a_flattened_edge_lands_on_the_same_bits_from_both_sides() {
        // Two triangles sharing the edge (1, 2) by position, not by index.
        let m = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.1, 0.3, 0.0],
                [0.2, 0.9, 0.1],
                [0.2, 0.9, 0.1],
                [1.1, 0.3, 0.0],
                [1.3, 1.7, 0.2],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 6],
            uvs: vec![[0.0; 2]; 6],
            tangents: vec![[1.0, 0.0, 0.0, 1.0]; 6],
            indices: vec![0, 1, 2, 3, 4, 5],
        };
        let s = subdivide(&m, 5);
        let mut on_edge: Vec<[u32; 3]> = s
            .positions
            .iter()
            .skip(6)
            .filter(|p| {
                let t = (p[0] - 1.1) / (0.2 - 1.1);
                let q = [1.1 + t * (0.2 - 1.1), 0.3 + t * 0.6, t * 0.1];
                (0..3).all(|k| (p[k] - q[k]).abs() < 1e-5)
            })
            .map(|p| p.map(f32::to_bits))
            .collect();
        assert_eq!(on_edge.len(), 8, "4 per side");
        on_edge.sort();
        on_edge.dedup();
        assert_eq!(
            on_edge.len(),
            4,
            "both sides' edge vertices are the same bits"
        );
    }
}
