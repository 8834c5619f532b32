//! Whether an accumulation sample can do without its depth pre-pass: an order of the opaque
//! objects in which, from every sample's eye and at every sample's time, no object drawn
//! later covers one drawn earlier, and no object covers itself. Drawn in that order with
//! the depth test on, the first fragment that reaches a pixel is its front-most one, so each
//! pixel adds exactly the fragment the pre-pass and EQUAL test would have let through. The
//! pre-pass cost about 20% of a main pass on llvmpipe.
//!
//! The proof is the painter's order of separating planes: where a plane has A on one side
//! and B on the other, a ray from an eye on A's side meets A (if at all) before it crosses
//! the plane and B after, so B never covers A. An object covers itself nowhere when it is
//! flat (a ray meets a plane once), or convex with its back faces culled (a ray enters a
//! convex body once). Anything else (a glTF model, a two-sided or non-convex mesh, objects
//! that no plane separates) keeps the pre-pass.

use crate::assets::Assets;
use crate::scene::{self, Scene, Shape};
use glam::{Mat4, Vec3};

/// Above this many vertex-against-face tests for one object's convexity, the mesh counts as
/// not convex (the pre-pass stays) rather than delaying the frame's preparation.
const MAX_CONVEXITY_TESTS: usize = 50_000_000;
/// Above this many vertex-against-face tests for separating one pair of objects by the faces
/// of one of them, only cheaper planes are tried.
const MAX_FACE_PLANE_TESTS: usize = 2_000_000;
/// Above this many distinct sample times (motion blur), the pre-pass stays.
const MAX_TIMES: usize = 64;

/// Whether a pass may cull an item's back faces (they cost rasterisation and, drawn before
/// the front ones, shading that is then overwritten).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BackFaces {
    /// Drawn and lit two-sided: open meshes, translucent items, double-sided glTF materials.
    Shown,
    /// A closed, opaque mesh wound counter-clockwise outside: its back faces are hidden
    /// behind its front ones while the eye is outside the sphere of this radius about the
    /// object-space origin.
    HiddenOutside(f32),
    /// A single-sided glTF material: the file asks for them to be culled.
    Culled,
}

impl BackFaces {
    /// A built-in shape's: the closed ones (sphere, cube) hide their back faces unless
    /// translucent; the rest are open and drawn two-sided.
    pub fn of_builtin(shape: &scene::Shape, translucent: bool) -> Self {
        match (shape, translucent) {
            (scene::Shape::Builtin(scene::MeshKind::Sphere), false) => {
                BackFaces::HiddenOutside(1.0)
            }
            (scene::Shape::Builtin(scene::MeshKind::Cube), false) => {
                BackFaces::HiddenOutside(3f32.sqrt())
            }
            _ => BackFaces::Shown,
        }
    }

    /// Whether back faces are culled for an eye at `eye` (world) and the object at `model`.
    pub fn cull(self, model: Mat4, eye: Vec3) -> bool {
        match self {
            BackFaces::Shown => false,
            BackFaces::Culled => true,
            BackFaces::HiddenOutside(r) => {
                let local = model.inverse().transform_point3(eye);
                local.is_finite() && local.length() > r * 1.0001
            }
        }
    }
}

/// How an object can cover itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layers {
    /// Every vertex on one plane (object space): each ray meets it once.
    Flat,
    /// A convex mesh: each ray meets its front faces once.
    Convex,
    /// Anything else.
    Many,
}

/// The layers of a mesh (positions and a triangle list) up to a tolerance relative to its
/// size.
pub fn layers_of(positions: &[Vec3], indices: &[u32]) -> Layers {
    let eps = tolerance(positions);
    let planes: Vec<(Vec3, f32)> = indices
        .chunks_exact(3)
        .filter_map(|t| plane_of(positions, t))
        .collect();
    let Some(&(n0, d0)) = planes.first() else {
        return Layers::Many;
    };
    if positions.iter().all(|&p| (n0.dot(p) - d0).abs() <= eps) {
        return Layers::Flat;
    }
    if planes.len().saturating_mul(positions.len()) > MAX_CONVEXITY_TESTS {
        return Layers::Many;
    }
    // Convex: every vertex on the inner side of every face's plane (faces wound outwards).
    let convex = planes
        .iter()
        .all(|&(n, d)| positions.iter().all(|&p| n.dot(p) - d <= eps));
    if convex {
        Layers::Convex
    } else {
        Layers::Many
    }
}

/// A triangle's unit normal (counter-clockwise front) and offset; None when degenerate.
fn plane_of(p: &[Vec3], t: &[u32]) -> Option<(Vec3, f32)> {
    let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
    let n = (b - a).cross(c - a);
    let len = n.length();
    (len > 1e-12 * (b - a).length_squared().max((c - a).length_squared()) && len.is_finite()).then(
        || {
            let n = n / len;
            (n, n.dot(a))
        },
    )
}

/// Distances below this count as on a plane: f32 rounding of the vertices, relative to the
/// points' extent.
fn tolerance(points: &[Vec3]) -> f32 {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    1e-5 * (hi - lo).length().max(1e-30)
}

/// One opaque object in world space at one sample's time.
pub struct Placed<'a> {
    pub points: Vec<Vec3>,
    pub layers: Layers,
    /// Its triangles (indices into `points`), whose planes may separate it from another.
    pub indices: &'a [u32],
}

/// A plane `n . x = d` with `a` on the side `n . x <= d` and `b` on the other, if one of
/// the candidates separates them: a flat object's own plane, the plane between their
/// bounding spheres, or a face of a convex one.
pub fn separating_plane(a: &Placed, b: &Placed) -> Option<(Vec3, f32)> {
    let eps = tolerance(&a.points).max(tolerance(&b.points));
    // Whether all of `b` lies on the far side of (n, d), up to eps, with `a` on the near.
    let sides = |n: Vec3, d: f32, near: &Placed, far: &Placed| {
        near.points.iter().all(|&p| n.dot(p) - d <= eps)
            && far.points.iter().all(|&p| n.dot(p) - d >= -eps)
    };
    let try_plane = |n: Vec3, d: f32| {
        if sides(n, d, a, b) {
            Some((n, d))
        } else if sides(-n, -d, a, b) {
            Some((-n, -d))
        } else {
            None
        }
    };
    for o in [a, b] {
        if o.layers == Layers::Flat {
            let plane = o
                .indices
                .chunks_exact(3)
                .find_map(|t| plane_of(&o.points, t))?;
            if let Some(p) = try_plane(plane.0, plane.1) {
                return Some(p);
            }
        }
    }
    let (ca, ra) = bounding_sphere(&a.points);
    let (cb, rb) = bounding_sphere(&b.points);
    let gap = ca.distance(cb) - ra - rb;
    if gap > 0.0 {
        let n = (cb - ca).normalize();
        return Some((n, n.dot(ca) + ra + 0.5 * gap));
    }
    // A face of a convex object has the whole object on its inner side.
    for (near, far, flip) in [(a, b, 1.0), (b, a, -1.0)] {
        let tests = (near.indices.len() / 3).saturating_mul(far.points.len());
        if near.layers != Layers::Convex || tests > MAX_FACE_PLANE_TESTS {
            continue;
        }
        for t in near.indices.chunks_exact(3) {
            let Some((n, d)) = plane_of(&near.points, t) else {
                continue;
            };
            if far.points.iter().all(|&p| n.dot(p) - d >= -eps) {
                return Some((n * flip, d * flip));
            }
        }
    }
    None
}

fn bounding_sphere(points: &[Vec3]) -> (Vec3, f32) {
    let c = points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32;
    let r = points.iter().map(|p| p.distance(c)).fold(0.0, f32::max);
    (c, r)
}

/// An order of the objects such that, for every group (the objects placed at one time, and
/// the eyes of the samples at that time), each object can be drawn before every later one;
/// None when there is none. `distance` breaks ties: nearest first, so the depth test rejects
/// more.
pub fn painter_order(groups: &[(Vec<Placed>, Vec<Vec3>)], distance: &[f32]) -> Option<Vec<usize>> {
    let n = distance.len();
    // before[i][j]: i may be drawn before j (j never covers i) from every sample's eye.
    let mut before = vec![vec![true; n]; n];
    for (objects, eyes) in groups {
        for i in 0..n {
            for j in i + 1..n {
                // i is on the side n . x <= d: drawn first where the eye is on its side.
                let (normal, d) = separating_plane(&objects[i], &objects[j])?;
                for &eye in eyes {
                    let side = normal.dot(eye) - d;
                    before[i][j] &= side <= 0.0;
                    before[j][i] &= side >= 0.0;
                }
            }
        }
    }
    // Greedy: any object that may precede all the others left can go first (moving it to
    // the front of a valid order keeps the order valid).
    let mut left: Vec<usize> = (0..n).collect();
    left.sort_by(|&a, &b| distance[a].total_cmp(&distance[b]));
    let mut order = Vec::with_capacity(n);
    while !left.is_empty() {
        let k = left
            .iter()
            .position(|&i| left.iter().all(|&j| j == i || before[i][j]))?;
        order.push(left.remove(k));
    }
    Some(order)
}

/// The scene objects an accumulating frame's samples can draw without a depth pre-pass, in
/// the order to draw them; None where the pre-pass stays (see the module's comment).
pub fn sample_order(scene: &Scene, assets: &Assets) -> Option<Vec<usize>> {
    let opaque: Vec<usize> = (0..scene.objects.len())
        .filter(|&i| {
            let m = scene.objects[i].material.map(|m| &scene.materials[m]);
            // Translucent objects draw after the opaque ones, testing without writing depth;
            // logic-op objects belong to their own pass.
            !m.is_some_and(|m| m.is_translucent() || m.logic_op.is_some())
        })
        .collect();
    if opaque
        .iter()
        .any(|&i| !matches!(scene.objects[i].shape, Shape::Builtin(_)))
    {
        return None; // glTF primitives: not proved (alpha tests, many layers)
    }
    // Per scene object (empty for the ones not drawn here).
    let positions: Vec<Vec<Vec3>> = (0..scene.objects.len())
        .map(|i| match opaque.contains(&i) {
            true => assets.meshes[i]
                .vertices
                .iter()
                .map(|v| Vec3::from(v.position))
                .collect(),
            false => Vec::new(),
        })
        .collect();
    let layers: Vec<Layers> = (0..scene.objects.len())
        .map(|i| match positions[i].is_empty() {
            true => Layers::Many,
            false => layers_of(&positions[i], &assets.meshes[i].indices),
        })
        .collect();
    let camera = crate::camera::View::camera(scene);
    let jitter = crate::accum::Jitter::of(scene);
    // Samples at the same time see the objects at the same places: one group each.
    let mut groups: Vec<(f32, Vec<Placed>, Vec<Vec3>)> = Vec::new();
    for s in crate::accum::scene_samples(scene) {
        let c = crate::accum::camera_sample(scene, (camera.view, camera.proj), jitter, &s);
        for &i in &opaque {
            let o = &scene.objects[i];
            let culled = BackFaces::of_builtin(&o.shape, false).cull(o.model_matrix(c.time), c.eye);
            if layers[i] == Layers::Many || (layers[i] == Layers::Convex && !culled) {
                return None;
            }
        }
        match groups
            .iter_mut()
            .find(|g| g.0.to_bits() == c.time.to_bits())
        {
            Some(g) => g.2.push(c.eye),
            None => {
                let placed = opaque
                    .iter()
                    .map(|&i| Placed {
                        points: world(scene.objects[i].model_matrix(c.time), &positions[i]),
                        layers: layers[i],
                        indices: &assets.meshes[i].indices,
                    })
                    .collect();
                groups.push((c.time, placed, vec![c.eye]));
            }
        }
        if groups.len() > MAX_TIMES {
            return None;
        }
    }
    let groups: Vec<_> = groups.into_iter().map(|(_, p, e)| (p, e)).collect();
    let distance: Vec<f32> = opaque
        .iter()
        .map(|&i| {
            scene.objects[i]
                .model_matrix(0.0)
                .transform_point3(Vec3::ZERO)
                .distance(camera.eye)
        })
        .collect();
    let order = painter_order(&groups, &distance)?;
    Some(order.into_iter().map(|k| opaque[k]).collect())
}

fn world(model: Mat4, points: &[Vec3]) -> Vec<Vec3> {
    points.iter().map(|&p| model.transform_point3(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{self as mesh, MeshKind};

    fn positions(m: &crate::scene::Mesh) -> Vec<Vec3> {
        m.positions.iter().map(|&p| Vec3::from(p)).collect()
    }

    fn layers_of_kind(kind: MeshKind) -> Layers {
        let m = mesh::builtin(kind);
        layers_of(&positions(&m), &m.indices)
    }

    #[test]
    fn built_in_shapes_have_the_layers_of_their_geometry() {
        assert_eq!(layers_of_kind(MeshKind::Plane), Layers::Flat);
        assert_eq!(layers_of_kind(MeshKind::Quad), Layers::Flat);
        assert_eq!(layers_of_kind(MeshKind::Cube), Layers::Convex);
        assert_eq!(layers_of_kind(MeshKind::Sphere), Layers::Convex);
        assert_eq!(layers_of_kind(MeshKind::Torus), Layers::Many);
        // Split into smaller triangles on the same faces, still convex.
        let cube = mesh::builtin(MeshKind::Cube);
        let fine = crate::scene::subdivide(&cube, 4);
        assert_eq!(layers_of(&positions(&fine), &fine.indices), Layers::Convex);
    }

    #[test]
    fn a_dented_mesh_is_not_convex() {
        let mut m = mesh::builtin(MeshKind::Sphere);
        let top = m
            .positions
            .iter()
            .position(|p| p[1] > 0.999)
            .expect("a pole");
        m.positions[top][1] = 0.5; // pushed in
        assert_eq!(layers_of(&positions(&m), &m.indices), Layers::Many);
    }

    /// A unit sphere at `at`, or the plane y = `at.y` (4 units across).
    fn placed<'a>(m: &'a crate::scene::Mesh, at: Vec3, scale: f32) -> Placed<'a> {
        let model =
            Mat4::from_scale_rotation_translation(Vec3::splat(scale), glam::Quat::IDENTITY, at);
        let points = world(model, &positions(m));
        Placed {
            layers: layers_of(&positions(m), &m.indices),
            points,
            indices: &m.indices,
        }
    }

    #[test]
    fn a_ball_on_the_floor_goes_first_from_above_and_last_from_below() {
        let (sphere, plane) = (
            mesh::builtin(MeshKind::Sphere),
            mesh::builtin(MeshKind::Plane),
        );
        let objects = || {
            vec![
                placed(&plane, Vec3::new(0.0, -1.0, 0.0), 4.0),
                placed(&sphere, Vec3::ZERO, 1.0),
            ]
        };
        // The floor's centre is nearer the eye than the ball's, but from above the ball
        // must come first: drawn after it, the floor would never cover it but the ball
        // would cover floor fragments already added.
        let above = [(objects(), vec![Vec3::new(0.0, 2.0, 6.0)])];
        assert_eq!(painter_order(&above, &[1.0, 2.0]), Some(vec![1, 0]));
        let below = [(objects(), vec![Vec3::new(0.0, -3.0, 6.0)])];
        assert_eq!(painter_order(&below, &[2.0, 1.0]), Some(vec![0, 1]));
        // Eyes on both sides (a lens straddling the floor): no single order serves.
        let both = [(
            objects(),
            vec![Vec3::new(0.0, 2.0, 6.0), Vec3::new(0.0, -3.0, 6.0)],
        )];
        assert_eq!(painter_order(&both, &[1.0, 2.0]), None);
    }

    #[test]
    fn separated_balls_sort_by_the_eye_and_touching_ones_by_a_face() {
        let (sphere, cube) = (
            mesh::builtin(MeshKind::Sphere),
            mesh::builtin(MeshKind::Cube),
        );
        let balls = || {
            vec![
                placed(&sphere, Vec3::new(-3.0, 0.0, 0.0), 1.0),
                placed(&sphere, Vec3::new(3.0, 0.0, 0.0), 1.0),
            ]
        };
        let from_right = [(balls(), vec![Vec3::new(10.0, 0.0, 0.0)])];
        assert_eq!(painter_order(&from_right, &[0.0, 0.0]), Some(vec![1, 0]));
        // Overlapping balls: no plane separates them.
        let overlapping = [(
            vec![
                placed(&sphere, Vec3::ZERO, 1.0),
                placed(&sphere, Vec3::new(1.5, 0.0, 0.0), 1.0),
            ],
            vec![Vec3::new(0.0, 0.0, 10.0)],
        )];
        assert_eq!(painter_order(&overlapping, &[0.0, 0.0]), None);
        // A cube stacked on a cube: their bounding spheres overlap, the shared face's plane
        // separates them.
        let stacked = [(
            vec![
                placed(&cube, Vec3::ZERO, 1.0),
                placed(&cube, Vec3::new(0.0, 2.0, 0.0), 1.0),
            ],
            vec![Vec3::new(0.5, 8.0, 3.0)],
        )];
        assert_eq!(painter_order(&stacked, &[0.0, 0.0]), Some(vec![1, 0]));
    }
}
