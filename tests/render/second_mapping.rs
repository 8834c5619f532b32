//! The two-part mapping's second step (`materials[].mapping_rule`, README "The second
//! mapping"): every rule of every intermediate surface, rendered on a torus and a cube with the
//! test-only (s, t) output, against an f64 ray cast of the exact surfaces (not their meshes)
//! through each pixel centre with the rule applied there.
//!
//! The mesh is not the surface: the rasteriser's point lies on a triangle along the pixel's ray
//! and its normal is interpolated. So each pixel's tolerance is the change of the reference's
//! (s, t) when its point moves along the ray by the mesh's measured distance from the surface
//! (over the cosine of the view angle) and its normal tilts by the mesh's measured normal error
//! (plus the curvature times that move), with a floor for f32 arithmetic. The same comparison
//! against each other rule's reference must fail, so the test can tell the rules apart.

use crate::common;
use common::*;
use glam::{DMat3, DVec3};
use specula::assets::{self, MeshData};
use specula::image_io::Rgba32f;
use specula::render::Renderer;
use specula::scene::{Mapping, MappingRule, MeshKind};
use std::f64::consts::TAU;

const W: u32 = 640;
const H: u32 = 320;
/// The built-in torus (ring 1, tube 0.25) scaled in object space: its tube's centre circle
/// then lies off the unit cylinder and sphere, which every one of its normal lines crosses
/// (with ring radius 1 the actual-normal rule would send the whole torus to t = 1/2).
const TORUS_SCALE: f64 = 1.2;
const RING: f64 = 1.0 * TORUS_SCALE;
const TUBE: f64 = 0.25 * TORUS_SCALE;
/// f32 arithmetic on the GPU: Vulkan allows atan (so lon and acos) 4096 ULP, 2.4e-4 of a turn.
const FLOAT_ST: f64 = 2.5e-4;
/// ... and the interpolated object-space position some 1e-6 relative error.
const FLOAT_P: f64 = 2e-5;
/// Pixels whose tolerance is larger are not compared (the rule is ill-conditioned there).
const MAX_TOLERANCE: f64 = 0.05;
const ROTATE: [f32; 3] = [35.0, 25.0, 0.0];
const MAPPINGS: [Mapping; 4] = [
    Mapping::Planar,
    Mapping::Cylindrical,
    Mapping::Spherical,
    Mapping::Box,
];
const RULES: [MappingRule; 3] = [
    MappingRule::IntermediateNormal,
    MappingRule::ActualNormal,
    MappingRule::Centre,
];

#[derive(Clone, Copy, PartialEq)]
enum Shape {
    Torus,
    Cube,
}

/// Object k: shape row (tori above, cubes below), mapping column.
fn object(k: usize) -> (Shape, Mapping, DVec3) {
    let shape = if k < 4 { Shape::Torus } else { Shape::Cube };
    let x = -5.1 + 3.4 * (k % 4) as f64;
    let y = if k < 4 { 2.0 } else { -2.0 };
    (shape, MAPPINGS[k % 4], DVec3::new(x, y, 0.0))
}

fn scene_text(rule: MappingRule) -> String {
    let mut s = format!(
        "[output]\nwidth = {W}\nheight = {H}\ncolor = \"rgba32f\"\n\
         [camera]\nposition = [0.0, 0.0, 16.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\
         [[textures]]\nname = \"c\"\nprocedural = {{ kind = \"checker\", size = 16, cells = 2 }}\n"
    );
    for m in MAPPINGS {
        s += &format!(
            "[[materials]]\nname = \"{m}\"\nshading = \"unlit\"\ntexture = \"c\"\n\
             mapping = \"{m}\"\nmapping_rule = \"{rule}\"\n"
        );
    }
    for k in 0..8 {
        let (shape, m, t) = object(k);
        let mesh = if shape == Shape::Torus {
            "torus"
        } else {
            "cube"
        };
        s += &format!(
            "[[objects]]\nmesh = \"{mesh}\"\nmaterial = \"{m}\"\ntranslate = [{}, {}, {}]\n\
             rotate = [{}, {}, {}]\n",
            t.x, t.y, t.z, ROTATE[0], ROTATE[1], ROTATE[2]
        );
    }
    s
}

fn torus_mesh() -> specula::scene::Mesh {
    let mut m = specula::scene::builtin(MeshKind::Torus);
    for p in &mut m.positions {
        *p = p.map(|c| c * TORUS_SCALE as f32);
    }
    m
}

/// The world direction through the centre of pixel (x, y), row 0 at the top (fov 40, up +Y,
/// looking down -Z from (0, 0, 16)).
fn ray(x: u32, y: u32) -> DVec3 {
    let t = (20f64).to_radians().tan();
    let nx = 2.0 * (x as f64 + 0.5) / W as f64 - 1.0;
    let ny = 1.0 - 2.0 * (y as f64 + 0.5) / H as f64;
    DVec3::new(nx * t * (W as f64 / H as f64), ny * t, -1.0).normalize()
}

fn rotation() -> DMat3 {
    specula::scene::rotation_xyz(ROTATE).as_dmat3()
}

/// The exact torus's signed distance and its nearest point's outward normal.
fn torus_sdf(p: DVec3) -> (f64, DVec3) {
    let h = DVec3::new(p.x, 0.0, p.z);
    let c = h.normalize_or_zero() * RING;
    let q = p - c;
    (q.length() - TUBE, q.normalize_or_zero())
}

/// Object-space hit (distance along the unit ray, point, outward normal, face id).
struct Hit {
    t: f64,
    p: DVec3,
    n: DVec3,
    face: usize,
}

fn hit(shape: Shape, o: DVec3, d: DVec3) -> Option<Hit> {
    match shape {
        Shape::Torus => {
            // Sphere tracing of the exact distance, from the bounding sphere.
            let b = o.dot(d);
            let disc = b * b - (o.length_squared() - (RING + TUBE).powi(2));
            if disc < 0.0 {
                return None;
            }
            let (mut t, end) = ((-b - disc.sqrt()).max(0.0), -b + disc.sqrt());
            for _ in 0..2000 {
                let (dist, n) = torus_sdf(o + d * t);
                if dist < 1e-12 {
                    return Some(Hit {
                        t,
                        p: o + d * t,
                        n,
                        face: 0,
                    });
                }
                t += dist;
                if t > end {
                    return None;
                }
            }
            None
        }
        Shape::Cube => {
            let (mut near, mut far, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0);
            for a in 0..3 {
                let (t0, t1) = ((-1.0 - o[a]) / d[a], (1.0 - o[a]) / d[a]);
                let (t0, t1) = (t0.min(t1), t0.max(t1));
                if t0 > near {
                    near = t0;
                    axis = a;
                }
                far = far.min(t1);
            }
            if near > far || near < 0.0 {
                return None;
            }
            let p = o + d * near;
            let mut n = DVec3::ZERO;
            n[axis] = p[axis].signum();
            let face = axis * 2 + usize::from(n[axis] < 0.0);
            Some(Hit {
                t: near,
                p,
                n,
                face,
            })
        }
    }
}

// ---------------------------------------------------------------------------
// The rules, from their definitions in the README (not from the shader).

/// lon(p) = atan2(x, -z) / 2 pi in [0, 1).
fn lon(p: DVec3) -> f64 {
    (p.x.atan2(-p.z) / TAU).rem_euclid(1.0)
}

/// The cube face of v's largest component and the face's (s, t) at p (SCENE-FORMAT.md).
fn box_st(p: DVec3, v: DVec3) -> [f64; 2] {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        if v.x > 0.0 {
            [(1.0 - p.z) / 2.0, (1.0 - p.y) / 2.0]
        } else {
            [(1.0 + p.z) / 2.0, (1.0 - p.y) / 2.0]
        }
    } else if a.y >= a.z {
        if v.y > 0.0 {
            [(1.0 + p.x) / 2.0, (1.0 + p.z) / 2.0]
        } else {
            [(1.0 + p.x) / 2.0, (1.0 - p.z) / 2.0]
        }
    } else if v.z > 0.0 {
        [(1.0 + p.x) / 2.0, (1.0 - p.y) / 2.0]
    } else {
        [(1.0 - p.x) / 2.0, (1.0 - p.y) / 2.0]
    }
}

/// Of the points of the line p + l d on the unit sphere |x| = 1, the l of the nearest; where
/// the line misses, the l of its point nearest the centre; 0 for d = 0.
fn unit_hit(p: DVec3, d: DVec3) -> f64 {
    let (a, b, c) = (d.dot(d), p.dot(d), p.dot(p) - 1.0);
    if a == 0.0 {
        return 0.0;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return -b / a;
    }
    let (l0, l1) = ((-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a);
    if l0.abs() <= l1.abs() {
        l0
    } else {
        l1
    }
}

/// (s, t) of `mapping` under `rule` at p with normal n; None where the rule degenerates
/// (its line parallel to the plane, or p on the cylinder's axis).
fn reference(mapping: Mapping, rule: MappingRule, p: DVec3, n: DVec3) -> Option<[f64; 2]> {
    use MappingRule as R;
    match mapping {
        Mapping::Planar => {
            // The plane z = 1.
            let m = match rule {
                R::IntermediateNormal => p,
                R::ActualNormal if n.z.abs() > 1e-3 => p + n * ((1.0 - p.z) / n.z),
                R::Centre if p.z.abs() > 1e-3 => p / p.z,
                _ => return None,
            };
            Some([(1.0 + m.x) / 2.0, (1.0 - m.y) / 2.0])
        }
        Mapping::Cylindrical => {
            let horizontal = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
            let rho = horizontal(p).length();
            match rule {
                R::IntermediateNormal => Some([lon(p), (1.0 - p.y) / 2.0]),
                R::ActualNormal => {
                    let m = p + n * unit_hit(horizontal(p), horizontal(n));
                    Some([lon(m), (1.0 - m.y) / 2.0])
                }
                R::Centre if rho > 1e-3 => Some([lon(p), (1.0 - p.y / rho) / 2.0]),
                R::Centre => None,
            }
        }
        Mapping::Spherical => {
            let m = match rule {
                R::IntermediateNormal | R::Centre => p,
                R::ActualNormal => p + n * unit_hit(p, n),
            };
            Some([
                lon(m),
                (m.y / m.length()).clamp(-1.0, 1.0).acos() / std::f64::consts::PI,
            ])
        }
        Mapping::Box => Some(match rule {
            R::ActualNormal => box_st(p, n),
            R::IntermediateNormal => box_st(p, p),
            R::Centre => box_st(p / p.abs().max_element(), p),
        }),
        Mapping::Uv => unreachable!(),
    }
}

/// The difference of two (s, t), s taken round the turn where the mapping's s is a longitude.
fn st_error(mapping: Mapping, a: [f64; 2], b: [f64; 2]) -> f64 {
    let mut ds = a[0] - b[0];
    if matches!(mapping, Mapping::Cylindrical | Mapping::Spherical) {
        ds -= ds.round();
    }
    ds.abs().max((a[1] - b[1]).abs())
}

/// The torus mesh's largest distance from the exact surface and largest angle (radians)
/// between its interpolated normal and the exact normal at the nearest surface point, over a
/// grid of barycentric samples on every triangle.
fn tessellation_error(mesh: &specula::scene::Mesh) -> (f64, f64) {
    let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let (mut ep, mut en) = (0.0f64, 0.0f64);
    const K: usize = 8;
    for f in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [f[0], f[1], f[2]].map(|i| i as usize);
        for i in 0..=K {
            for j in 0..=K - i {
                let (u, w) = (i as f64 / K as f64, j as f64 / K as f64);
                let bary = |x: DVec3, y: DVec3, z: DVec3| x * (1.0 - u - w) + y * u + z * w;
                let p = bary(
                    v(mesh.positions[a]),
                    v(mesh.positions[b]),
                    v(mesh.positions[c]),
                );
                let n = bary(v(mesh.normals[a]), v(mesh.normals[b]), v(mesh.normals[c]));
                let (dist, exact) = torus_sdf(p);
                ep = ep.max(dist.abs());
                en = en.max(n.normalize().dot(exact).clamp(-1.0, 1.0).acos());
            }
        }
    }
    (ep, en)
}

/// Pixel data of one covered pixel: the object, the exact hit, and the tolerance per
/// reference rule (None where that rule degenerates here).
struct Sample {
    k: usize,
    gpu: [f64; 2],
    refs: [Option<([f64; 2], f64)>; 3],
}

/// The reference and its tolerance for `rule` at hit h seen along d.
fn reference_with_tolerance(
    mapping: Mapping,
    rule: MappingRule,
    h: &Hit,
    d: DVec3,
    (ep, en, curvature): (f64, f64, f64),
) -> Option<([f64; 2], f64)> {
    let st = reference(mapping, rule, h.p, h.n)?;
    let cos = d.dot(h.n).abs();
    let along = ep / cos + FLOAT_P;
    let tilt = en + curvature * along;
    let t1 = h.n.any_orthonormal_vector();
    let t2 = h.n.cross(t1);
    let tilts = (0..8).map(|i| {
        let a = i as f64 * std::f64::consts::FRAC_PI_4;
        t1 * a.cos() + t2 * a.sin()
    });
    let mut moved = 0.0f64;
    for s in [-along, along] {
        moved = moved.max(st_error(
            mapping,
            reference(mapping, rule, h.p + d * s, h.n)?,
            st,
        ));
    }
    let mut tilted = 0.0f64;
    for u in tilts {
        let n = (h.n + u * tilt.tan()).normalize();
        tilted = tilted.max(st_error(mapping, reference(mapping, rule, h.p, n)?, st));
    }
    Some((st, moved + tilted + FLOAT_ST))
}

fn render_st(rule: MappingRule, torus: &specula::scene::Mesh) -> Rgba32f {
    let scene = scene_from_str(&scene_text(rule));
    let mut a = assets::load(&scene).unwrap();
    for k in 0..4 {
        a.meshes[k] = MeshData::from_mesh(torus);
    }
    let gpu = gpu();
    let options = specula::features::RenderOptions {
        show_st: true,
        ..Default::default()
    };
    let img = {
        let r =
            Renderer::with_options(&gpu, &scene, &a, options).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        r.read_output().unwrap()
    };
    assert_clean(&gpu);
    img
}

#[test]
fn each_rule_matches_an_f64_ray_cast_of_the_exact_surfaces_and_no_other_rule_does() {
    let torus = torus_mesh();
    let (ep, en) = tessellation_error(&torus);
    eprintln!(
        "torus mesh: {ep:.5} from the surface, normals within {:.3} degrees",
        en.to_degrees()
    );
    // The ring of 64 and tube of 24 segments: about r (1 - cos(pi/24)) + R (1 - cos(pi/64)).
    assert!(ep > 1e-3 && ep < 6e-3 && en < 0.2, "{ep} {en}");
    let rotation = rotation();
    let camera = DVec3::new(0.0, 0.0, 16.0);

    // The exact hits, shared by the three renders: per pixel the nearest object's.
    let hits: Vec<Option<(usize, Hit, DVec3)>> = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| {
            let dw = ray(x, y);
            (0..8)
                .filter_map(|k| {
                    let (shape, _, t) = object(k);
                    let (o, d) = (
                        rotation.transpose() * (camera - t),
                        rotation.transpose() * dw,
                    );
                    hit(shape, o, d).map(|h| (k, h, d))
                })
                .min_by(|a, b| a.1.t.total_cmp(&b.1.t))
        })
        .collect();
    // Compared: away from silhouettes (the mesh's outline is not the surface's), cube edges
    // and objects' borders (all eight neighbours on the same object and face).
    let interior = |x: u32, y: u32| -> bool {
        let at = |x: u32, y: u32| hits[(y * W + x) as usize].as_ref();
        let Some((k, h, d)) = at(x, y) else {
            return false;
        };
        if x == 0 || y == 0 || x + 1 == W || y + 1 == H || d.dot(h.n).abs() < 0.3 {
            return false;
        }
        (0..9).all(|i| {
            let (nx, ny) = (x + i % 3 - 1, y + i / 3 - 1);
            at(nx, ny).is_some_and(|(k2, h2, _)| k2 == k && h2.face == h.face)
        })
    };

    // stats[k][rendered][reference]: (compared, failed, worst error / tolerance, worst error,
    // sum of tolerances).
    let mut stats = [[[(0usize, 0usize, 0.0f64, 0.0f64, 0.0f64); 3]; 3]; 8];
    let mut covered = 0;
    for (ri, &rule) in RULES.iter().enumerate() {
        let img = render_st(rule, &torus);
        for y in 0..H {
            for x in 0..W {
                let px = img.pixels[(y * W + x) as usize];
                if px[3] != 3.0 {
                    continue;
                }
                covered += 1;
                // Every rule is finite everywhere, degenerate places included.
                assert!(
                    px.iter().all(|c| c.is_finite()),
                    "{rule}: ({x}, {y}) {px:?}"
                );
                if !interior(x, y) {
                    continue;
                }
                let (k, h, d) = hits[(y * W + x) as usize].as_ref().unwrap();
                let (shape, mapping, _) = object(*k);
                // The cube's faces are its mesh: only f32 error there.
                let mesh_error = if shape == Shape::Torus {
                    (ep, en, 1.0 / TUBE)
                } else {
                    (0.0, 0.0, 0.0)
                };
                let sample = Sample {
                    k: *k,
                    gpu: [px[0] as f64, px[1] as f64],
                    refs: RULES.map(|r| reference_with_tolerance(mapping, r, h, *d, mesh_error)),
                };
                for (qi, r) in sample.refs.iter().enumerate() {
                    // Where the mesh's error alone moves (s, t) by more than 1/20 of the
                    // texture (near a rule's degenerate places) the pixel tells nothing.
                    let Some((st, tol)) = r.filter(|r| r.1 <= MAX_TOLERANCE) else {
                        continue;
                    };
                    let e = st_error(mapping, sample.gpu, st);
                    let s = &mut stats[sample.k][ri][qi];
                    s.0 += 1;
                    if e > tol {
                        s.1 += 1;
                    }
                    if qi == ri {
                        s.2 = s.2.max(e / tol);
                        s.3 = s.3.max(e);
                        s.4 += tol;
                    }
                }
            }
        }
    }
    assert!(covered > 30_000, "{covered} covered pixels");

    // Rules that are one and the same on that shape, by their definitions.
    let same = |k: usize, a: usize, b: usize| -> bool {
        let (shape, mapping, _) = object(k);
        let (a, b) = (RULES[a.min(b)], RULES[a.max(b)]);
        use MappingRule as R;
        match (shape, mapping) {
            // The sphere's normals are the rays from its centre.
            (_, Mapping::Spherical) => (a, b) == (R::IntermediateNormal, R::Centre),
            // On its own faces p's face is n's and p / max|p_i| is p.
            (Shape::Cube, Mapping::Box) => true,
            // The plane z = 1 is the cube's front face, where all three agree; the sides'
            // normals never meet it (skipped as degenerate) and the back face is out of view:
            // only the centre's rule differs, on the sides.
            (Shape::Cube, Mapping::Planar) => a == R::ActualNormal || b == R::ActualNormal,
            _ => false,
        }
    };
    let mut failures = Vec::new();
    for (k, per_object) in stats.iter().enumerate() {
        let (shape, mapping, _) = object(k);
        let name = if shape == Shape::Torus {
            "torus"
        } else {
            "cube"
        };
        for (ri, per_rule) in per_object.iter().enumerate() {
            let (n, bad, worst, worst_abs, tol_sum) = per_rule[ri];
            let wrong: Vec<String> = (0..3)
                .filter(|&qi| qi != ri)
                .map(|qi| {
                    let (m, b, ..) = per_rule[qi];
                    format!("{}: {:.0}%", RULES[qi], 100.0 * b as f64 / m.max(1) as f64)
                })
                .collect();
            eprintln!(
                "{name} {mapping} {}: {n} pixels, {bad} over tolerance, worst error {worst_abs:.1e} \
                 ({worst:.3} of its tolerance; mean tolerance {:.1e}); failing other rules' \
                 references: {}",
                RULES[ri],
                tol_sum / n.max(1) as f64,
                wrong.join(", ")
            );
            if n < 400 {
                failures.push(format!(
                    "{name} {mapping} {}: only {n} pixels compared",
                    RULES[ri]
                ));
            }
            if bad > 0 {
                failures.push(format!(
                    "{name} {mapping} {}: {bad} of {n} pixels over tolerance",
                    RULES[ri]
                ));
            }
            for qi in (0..3).filter(|&qi| qi != ri && !same(k, ri, qi)) {
                let (m, b, ..) = per_rule[qi];
                if (b as f64) < 0.2 * m as f64 {
                    failures.push(format!(
                        "{name} {mapping} {}: matches {}'s reference ({b} of {m} pixels fail it)",
                        RULES[ri], RULES[qi]
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
