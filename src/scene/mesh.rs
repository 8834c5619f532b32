//! The built-in meshes with the texture coordinates SCENE-FORMAT.md gives,
//! a subdivided plane, and MikkTSpace tangents.
//!
//! Conventions, in object space (right-handed, +Y up), before any projection:
//! - Front faces wind counter-clockwise seen from outside (from the side the
//!   normal points to), in object space with the right-handed convention.
//!   With a projection that shows world +Y up on screen (in Vulkan one that
//!   negates y, clip space being y-down) they stay counter-clockwise on screen,
//!   which is `VK_FRONT_FACE_COUNTER_CLOCKWISE` (Vulkan's orientation formula
//!   already accounts for the y-down framebuffer); a projection that does not
//!   flip y draws the image upside down and sees them clockwise.
//! - `tangents[i].xyz` is the unit direction of increasing s; `w` = +-1 is the
//!   handedness, so that `B = cross(N, T) * w` points along increasing t
//!   (t grows downwards in the image: row 0 is t = 0).
//! - Along a seam vertices are duplicated: the far side carries s = 1 (and,
//!   on the torus, t = 1), the near side 0. Pole vertices of the sphere are
//!   one per segment, at the segment's centre s = (i + 1/2) / n.
//! - lon(p) = atan2(p.x, -p.z) / (2 pi) in [0, 1): 0 towards -Z, 1/4 towards +X.
//!   Seen from outside, s on the sphere, cylinder and torus therefore runs to
//!   the viewer's left (as an environment map's does); their w is +1, and the
//!   cube's, quad's and plane's (upright, unmirrored) is -1.

use std::f64::consts::PI;

use crate::scene::types::MeshKind;

/// Indexed triangles with per-vertex attributes; all vectors have one entry
/// per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    /// Unit, outward.
    pub normals: Vec<[f32; 3]>,
    /// (s, t); (0, 0) is the image's top-left corner.
    pub uvs: Vec<[f32; 2]>,
    /// xyz along +s, w = handedness so that B = cross(N, T) * w points along +t.
    pub tangents: Vec<[f32; 4]>,
    /// Triangle list, counter-clockwise front faces.
    pub indices: Vec<u32>,
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// Segments of the curved built-ins.
pub const SPHERE_SEGMENTS: (u32, u32) = (64, 32);
pub const CYLINDER_SEGMENTS: u32 = 64;
pub const TORUS_SEGMENTS: (u32, u32) = (64, 24);
/// The torus's ring and tube radii.
pub const TORUS_RING_RADIUS: f64 = 1.0;
pub const TORUS_TUBE_RADIUS: f64 = 0.25;

/// lon(p) of the format: atan2(x, -z) / (2 pi) taken into [0, 1).
pub fn lon(p: [f32; 3]) -> f32 {
    let l = (p[0] as f64).atan2(-(p[2] as f64)) / (2.0 * PI);
    let l = l.rem_euclid(1.0) as f32;
    if l >= 1.0 {
        0.0
    } else {
        l
    }
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn normalize(a: V3) -> V3 {
    let l = length(a);
    if l > 0.0 {
        scale(a, 1.0 / l)
    } else {
        a
    }
}
fn to32(a: V3) -> [f32; 3] {
    a.map(|x| x as f32)
}
fn to64(a: [f32; 3]) -> V3 {
    a.map(|x| x as f64)
}

/// w for a surface with normal n, s-tangent t and t-derivative dpdt.
fn handedness(n: V3, t: V3, dpdt: V3) -> f32 {
    if dot(cross(n, t), dpdt) >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

struct Builder {
    m: Mesh,
}

impl Builder {
    fn new() -> Self {
        Builder { m: Mesh::default() }
    }

    fn vertex(&mut self, p: V3, n: V3, uv: [f64; 2], t: V3, w: f32) -> u32 {
        let t = normalize(t);
        self.m.positions.push(to32(p));
        self.m.normals.push(to32(normalize(n)));
        self.m.uvs.push([uv[0] as f32, uv[1] as f32]);
        self.m
            .tangents
            .push([t[0] as f32, t[1] as f32, t[2] as f32, w]);
        (self.m.positions.len() - 1) as u32
    }

    /// A triangle, wound counter-clockwise seen from the side its vertex
    /// normals point to.
    fn tri(&mut self, a: u32, b: u32, c: u32) {
        let p = |i: u32| to64(self.m.positions[i as usize]);
        let n = |i: u32| to64(self.m.normals[i as usize]);
        let g = cross(sub(p(b), p(a)), sub(p(c), p(a)));
        let ns = add(add(n(a), n(b)), n(c));
        if dot(g, ns) >= 0.0 {
            self.m.indices.extend([a, b, c]);
        } else {
            self.m.indices.extend([a, c, b]);
        }
    }

    /// Two triangles of the cell with corners a (s0,t0), b (s1,t0), c (s0,t1), d (s1,t1).
    fn cell(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.tri(a, b, d);
        self.tri(a, d, c);
    }

    /// A flat face p = o + s*ds + t*dt over (s, t) in [0, 1]^2, `n` segments a side.
    fn face(&mut self, o: V3, ds: V3, dt: V3, normal: V3, n: u32) {
        let w = handedness(normal, ds, dt);
        let base = self.m.positions.len() as u32;
        for j in 0..=n {
            for i in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let p = add(o, add(scale(ds, s), scale(dt, t)));
                self.vertex(p, normal, [s, t], ds, w);
            }
        }
        let row = n + 1;
        for j in 0..n {
            for i in 0..n {
                let a = base + j * row + i;
                self.cell(a, a + 1, a + row, a + row + 1);
            }
        }
    }
}

/// One of the built-in meshes.
pub fn builtin(kind: MeshKind) -> Mesh {
    match kind {
        MeshKind::Quad => quad(),
        MeshKind::Plane => grid(1),
        MeshKind::Cube => cube(),
        MeshKind::Sphere => sphere(SPHERE_SEGMENTS.0, SPHERE_SEGMENTS.1),
        MeshKind::Cylinder => cylinder(CYLINDER_SEGMENTS),
        MeshKind::Torus => torus(TORUS_SEGMENTS.0, TORUS_SEGMENTS.1),
    }
}

/// `quad`: x, y in [-1, 1], z = 0, facing +Z; s = (1 + x)/2, t = (1 - y)/2.
fn quad() -> Mesh {
    let mut b = Builder::new();
    b.face(
        [-1.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, -2.0, 0.0],
        [0.0, 0.0, 1.0],
        1,
    );
    b.m
}

/// `plane` subdivided into n x n cells ((n + 1)^2 vertices): x, z in [-1, 1],
/// y = 0, facing +Y; s = (1 + x)/2, t = (1 + z)/2. `grid(1)` is `plane`.
pub fn grid(n: u32) -> Mesh {
    let mut b = Builder::new();
    b.face(
        [-1.0, 0.0, -1.0],
        [2.0, 0.0, 0.0],
        [0.0, 0.0, 2.0],
        [0.0, 1.0, 0.0],
        n.max(1),
    );
    b.m
}

/// `cube`: [-1, 1]^3, four vertices per face, each face the whole texture,
/// upright seen from outside (the format's per-face formulas).
fn cube() -> Mesh {
    let mut b = Builder::new();
    // (origin at s = t = 0, d/ds, d/dt, normal) for +X, -X, +Y, -Y, +Z, -Z.
    let faces: [(V3, V3, V3, V3); 6] = [
        (
            [1.0, 1.0, 1.0],
            [0.0, 0.0, -2.0],
            [0.0, -2.0, 0.0],
            [1.0, 0.0, 0.0],
        ),
        (
            [-1.0, 1.0, -1.0],
            [0.0, 0.0, 2.0],
            [0.0, -2.0, 0.0],
            [-1.0, 0.0, 0.0],
        ),
        (
            [-1.0, 1.0, -1.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, 2.0],
            [0.0, 1.0, 0.0],
        ),
        (
            [-1.0, -1.0, 1.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, -2.0],
            [0.0, -1.0, 0.0],
        ),
        (
            [-1.0, 1.0, 1.0],
            [2.0, 0.0, 0.0],
            [0.0, -2.0, 0.0],
            [0.0, 0.0, 1.0],
        ),
        (
            [1.0, 1.0, -1.0],
            [-2.0, 0.0, 0.0],
            [0.0, -2.0, 0.0],
            [0.0, 0.0, -1.0],
        ),
    ];
    for (o, ds, dt, n) in faces {
        b.face(o, ds, dt, n, 1);
    }
    b.m
}

/// Angle of longitude step i of n (the seam's far side repeats i = 0's position exactly).
fn phi(i: u32, n: u32) -> f64 {
    2.0 * PI * ((i % n) as f64) / n as f64
}

/// Outward radial unit vector at longitude phi: lon((sin phi, 0, -cos phi)) = phi / 2pi.
fn radial(phi: f64) -> V3 {
    [phi.sin(), 0.0, -phi.cos()]
}

/// Direction of increasing longitude.
fn along_lon(phi: f64) -> V3 {
    [phi.cos(), 0.0, phi.sin()]
}

/// `sphere`: radius 1; s = lon(p), t = acos(y)/pi; `nu` x `nv` segments.
fn sphere(nu: u32, nv: u32) -> Mesh {
    let mut b = Builder::new();
    let point = |i: u32, j: u32| -> (V3, V3) {
        let theta = PI * j as f64 / nv as f64;
        let f = phi(i, nu);
        let r = radial(f);
        let p = [theta.sin() * r[0], theta.cos(), theta.sin() * r[2]];
        // d p / d theta, for the handedness.
        let dpdt = [theta.cos() * r[0], -theta.sin(), theta.cos() * r[2]];
        (p, dpdt)
    };
    // Pole vertices, one per segment at its centre longitude.
    let pole = |b: &mut Builder, north: bool| -> Vec<u32> {
        (0..nu)
            .map(|i| {
                let s = (i as f64 + 0.5) / nu as f64;
                let f = 2.0 * PI * s;
                let y = if north { 1.0 } else { -1.0 };
                let n = [0.0, y, 0.0];
                let r = radial(f);
                let dpdt = [y * r[0], 0.0, y * r[2]];
                let t = along_lon(f);
                b.vertex(
                    n,
                    n,
                    [s, if north { 0.0 } else { 1.0 }],
                    t,
                    handedness(n, t, dpdt),
                )
            })
            .collect()
    };
    let north = pole(&mut b, true);
    let row0 = b.m.positions.len() as u32;
    let row = nu + 1;
    for j in 1..nv {
        for i in 0..=nu {
            let (p, dpdt) = point(i, j);
            let t = along_lon(phi(i, nu));
            let uv = [i as f64 / nu as f64, j as f64 / nv as f64];
            b.vertex(p, p, uv, t, handedness(p, t, dpdt));
        }
    }
    let south = pole(&mut b, false);
    let v = |i: u32, j: u32| row0 + (j - 1) * row + i;
    for i in 0..nu {
        b.tri(north[i as usize], v(i, 1), v(i + 1, 1));
        for j in 1..nv - 1 {
            b.cell(v(i, j), v(i + 1, j), v(i, j + 1), v(i + 1, j + 1));
        }
        b.tri(v(i, nv - 1), v(i + 1, nv - 1), south[i as usize]);
    }
    b.m
}

/// `cylinder`: radius 1 about Y, y in [-1, 1]; side s = lon(p), t = (1 - y)/2;
/// caps as the cube's +Y and -Y faces.
fn cylinder(n: u32) -> Mesh {
    let mut b = Builder::new();
    let side0 = b.m.positions.len() as u32;
    for (k, y) in [1.0f64, -1.0].into_iter().enumerate() {
        for i in 0..=n {
            let f = phi(i, n);
            let r = radial(f);
            let t = along_lon(f);
            let p = [r[0], y, r[2]];
            b.vertex(
                p,
                r,
                [i as f64 / n as f64, k as f64],
                t,
                handedness(r, t, [0.0, -1.0, 0.0]),
            );
        }
    }
    for i in 0..n {
        let a = side0 + i;
        b.cell(a, a + 1, a + n + 1, a + n + 2);
    }
    for y in [1.0f64, -1.0] {
        let normal = [0.0, y, 0.0];
        // +Y: t = (1 + z)/2; -Y: t = (1 - z)/2.
        let uv = |x: f64, z: f64| [(1.0 + x) / 2.0, (1.0 + y * z) / 2.0];
        let tangent = [1.0, 0.0, 0.0];
        let w = handedness(normal, tangent, [0.0, 0.0, y]);
        let centre = b.vertex([0.0, y, 0.0], normal, uv(0.0, 0.0), tangent, w);
        let rim: Vec<u32> = (0..n)
            .map(|i| {
                let r = radial(phi(i, n));
                b.vertex([r[0], y, r[2]], normal, uv(r[0], r[2]), tangent, w)
            })
            .collect();
        for i in 0..n as usize {
            b.tri(centre, rim[i], rim[(i + 1) % n as usize]);
        }
    }
    b.m
}

/// Tube angle of a torus point: 0 at the top of the tube, pi/2 on the outer
/// equator, pi at the bottom, 3pi/2 on the inner equator; t = angle / 2pi.
fn torus_point(f: f64, psi: f64) -> (V3, V3, V3) {
    let r = radial(f);
    let y = [0.0, 1.0, 0.0];
    let n = add(scale(r, psi.sin()), scale(y, psi.cos()));
    let p = add(scale(r, TORUS_RING_RADIUS), scale(n, TORUS_TUBE_RADIUS));
    let dpdpsi = add(scale(r, psi.cos()), scale(y, -psi.sin()));
    (p, n, dpdpsi)
}

/// `torus`: about Y, ring radius 1, tube radius 0.25; s = lon(p), t round the
/// tube from its top (t = 0) over the outside (1/4), the bottom (1/2) and the
/// inside (3/4).
fn torus(nu: u32, nv: u32) -> Mesh {
    let mut b = Builder::new();
    let row = nu + 1;
    for j in 0..=nv {
        let psi = 2.0 * PI * ((j % nv) as f64) / nv as f64;
        for i in 0..=nu {
            let f = phi(i, nu);
            let (p, n, dpdt) = torus_point(f, psi);
            let t = along_lon(f);
            b.vertex(
                p,
                n,
                [i as f64 / nu as f64, j as f64 / nv as f64],
                t,
                handedness(n, t, dpdt),
            );
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let a = j * row + i;
            b.cell(a, a + 1, a + row, a + row + 1);
        }
    }
    b.m
}

// ---------------------------------------------------------------------------
// Tangents.

/// A unit vector orthogonal to the unit vector n (Duff et al. 2017).
fn any_perpendicular(n: V3) -> V3 {
    let sign = if n[2] >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]]
}

/// Gram-Schmidt `t` against the unit normal `n`; a finite orthonormal frame
/// where `t` is degenerate (zero-area UVs).
pub(crate) fn orthonormal_tangent(n: [f32; 3], t: [f32; 4]) -> [f32; 4] {
    let mut nn = to64(n);
    let usable = length(nn) > 1e-12 && nn.iter().all(|x| x.is_finite());
    if !usable {
        nn = [0.0, 0.0, 1.0];
    }
    let nn = normalize(nn);
    let tt = to64([t[0], t[1], t[2]]);
    let w = if t[3] < 0.0 { -1.0 } else { 1.0 };
    let ortho = sub(tt, scale(nn, dot(nn, tt)));
    let l = length(ortho);
    let dir = if l.is_finite() && l > 1e-6 {
        scale(ortho, 1.0 / l)
    } else {
        any_perpendicular(nn)
    };
    [dir[0] as f32, dir[1] as f32, dir[2] as f32, w]
}

/// Area-weighted vertex normals (for meshes that have none).
pub(crate) fn smooth_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0f64; 3]; positions.len()];
    for f in indices.chunks_exact(3) {
        let p = |k: usize| to64(positions[f[k] as usize]);
        let g = cross(sub(p(1), p(0)), sub(p(2), p(0)));
        for &v in f {
            acc[v as usize] = add(acc[v as usize], g);
        }
    }
    acc.into_iter()
        .map(|a| {
            if length(a) > 0.0 {
                to32(normalize(a))
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect()
}

struct MikkGeometry<'a> {
    mesh: &'a Mesh,
    corners: Vec<Option<[f32; 4]>>,
}

impl MikkGeometry<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.indices[face * 3 + vert] as usize
    }
}

impl mikktspace::Geometry for MikkGeometry<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)]
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)]
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.mesh.uvs[self.vertex(face, vert)]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.corners[face * 3 + vert] = Some(tangent);
    }
}

/// MikkTSpace tangents for `mesh` (replacing any it has). Missing normals are
/// made smooth, missing UVs zero. Where a vertex's triangles ask for different
/// tangents (a mirrored UV seam) the vertex is split, so the vertex count may
/// grow; the first `n` vertices keep their order. Degenerate UVs get a finite
/// tangent orthonormal to the normal (w = +1).
pub fn generate_tangents(mesh: &mut Mesh) {
    let n = mesh.positions.len();
    if mesh.normals.len() != n {
        mesh.normals = smooth_normals(&mesh.positions, &mesh.indices);
    }
    if mesh.uvs.len() != n {
        mesh.uvs = vec![[0.0; 2]; n];
    }
    mesh.indices.truncate(mesh.indices.len() / 3 * 3);
    let corners = {
        let mut g = MikkGeometry {
            mesh,
            corners: vec![None; mesh.indices.len()],
        };
        if !mesh.indices.is_empty() {
            mikktspace::generate_tangents(&mut g);
        }
        g.corners
    };

    // Per corner -> per vertex, splitting where corners disagree.
    let mut tangents: Vec<Option<[f32; 4]>> = vec![None; n];
    let mut splits: Vec<Vec<(usize, [f32; 4])>> = vec![Vec::new(); n];
    let same =
        |a: [f32; 4], b: [f32; 4]| a[3] == b[3] && a[0] * b[0] + a[1] * b[1] + a[2] * b[2] > 0.9999;
    for (k, corner) in corners.into_iter().enumerate() {
        let v = mesh.indices[k] as usize;
        let t = orthonormal_tangent(mesh.normals[v], corner.unwrap_or([0.0; 4]));
        match tangents[v] {
            None => tangents[v] = Some(t),
            Some(existing) if same(existing, t) => {}
            Some(_) => {
                let index = match splits[v].iter().find(|(_, s)| same(*s, t)) {
                    Some((i, _)) => *i,
                    None => {
                        let i = mesh.positions.len();
                        mesh.positions.push(mesh.positions[v]);
                        mesh.normals.push(mesh.normals[v]);
                        mesh.uvs.push(mesh.uvs[v]);
                        tangents.push(Some(t));
                        splits[v].push((i, t));
                        i
                    }
                };
                mesh.indices[k] = index as u32;
            }
        }
    }
    mesh.tangents = tangents
        .into_iter()
        .zip(&mesh.normals)
        .map(|(t, &nrm)| t.unwrap_or_else(|| orthonormal_tangent(nrm, [0.0; 4])))
        .collect();
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [MeshKind; 6] = [
        MeshKind::Quad,
        MeshKind::Plane,
        MeshKind::Cube,
        MeshKind::Sphere,
        MeshKind::Cylinder,
        MeshKind::Torus,
    ];

    /// The format's (s, t) for a vertex, from its position (and, where the
    /// formula depends on the face, its normal). `None` where s is undefined
    /// (the sphere's poles, the caps' centres): only t is checked there.
    fn expected_uv(kind: MeshKind, p: [f32; 3], n: [f32; 3]) -> (Option<f32>, f32) {
        let [x, y, z] = p;
        let cube_face = |n: [f32; 3]| -> (f32, f32) {
            let axis = (0..3)
                .max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
                .unwrap();
            let positive = n[axis] > 0.0;
            match (axis, positive) {
                (0, true) => ((1.0 - z) / 2.0, (1.0 - y) / 2.0),
                (0, false) => ((1.0 + z) / 2.0, (1.0 - y) / 2.0),
                (2, true) => ((1.0 + x) / 2.0, (1.0 - y) / 2.0),
                (2, false) => ((1.0 - x) / 2.0, (1.0 - y) / 2.0),
                (1, true) => ((1.0 + x) / 2.0, (1.0 + z) / 2.0),
                _ => ((1.0 + x) / 2.0, (1.0 - z) / 2.0),
            }
        };
        match kind {
            MeshKind::Quad => (Some((1.0 + x) / 2.0), (1.0 - y) / 2.0),
            MeshKind::Plane => (Some((1.0 + x) / 2.0), (1.0 + z) / 2.0),
            MeshKind::Cube => {
                let (s, t) = cube_face(n);
                (Some(s), t)
            }
            MeshKind::Sphere => {
                let s = if y.abs() > 0.999_999 {
                    None
                } else {
                    Some(lon(p))
                };
                (
                    s,
                    (y.clamp(-1.0, 1.0) as f64).acos() as f32 / std::f32::consts::PI,
                )
            }
            MeshKind::Cylinder => {
                if n[1].abs() > 0.5 {
                    let (s, t) = cube_face(n);
                    (Some(s), t)
                } else {
                    (Some(lon(p)), (1.0 - y) / 2.0)
                }
            }
            MeshKind::Torus => {
                let r = radial(lon(p) as f64 * 2.0 * PI);
                let d = sub(to64(p), scale(r, TORUS_RING_RADIUS));
                let psi = dot(d, r).atan2(d[1]);
                let t = (psi / (2.0 * PI)).rem_euclid(1.0) as f32;
                (Some(lon(p)), if t >= 1.0 { 0.0 } else { t })
            }
        }
    }

    /// Equal, or (periodic coordinates) equal modulo 1: the seam duplicates
    /// carry 1 where the formula, which lives in [0, 1), gives 0.
    fn matches(actual: f32, expected: f32, periodic: bool) -> bool {
        let eps = 2e-5;
        let d = (actual - expected).abs();
        d < eps || (periodic && (1.0 - d).abs() < eps)
    }

    #[test]
    fn uvs_follow_the_format() {
        for kind in ALL {
            let m = builtin(kind);
            let periodic_s = matches!(
                kind,
                MeshKind::Sphere | MeshKind::Cylinder | MeshKind::Torus
            );
            let periodic_t = kind == MeshKind::Torus;
            let mut seam = 0;
            for v in 0..m.vertex_count() {
                let (s, t) = expected_uv(kind, m.positions[v], m.normals[v]);
                let [us, ut] = m.uvs[v];
                if let Some(s) = s {
                    assert!(
                        matches(us, s, periodic_s),
                        "{kind}: vertex {v} at {:?}: s = {us}, expected {s}",
                        m.positions[v]
                    );
                }
                assert!(
                    matches(ut, t, periodic_t),
                    "{kind}: vertex {v} at {:?}: t = {ut}, expected {t}",
                    m.positions[v]
                );
                if us == 1.0 && periodic_s {
                    seam += 1;
                }
                assert!((0.0..=1.0).contains(&us) && (0.0..=1.0).contains(&ut));
            }
            if periodic_s {
                assert!(seam > 0, "{kind} has no seam vertices with s = 1");
            }
        }
    }

    #[test]
    fn seam_duplicates_share_positions() {
        for kind in [MeshKind::Sphere, MeshKind::Cylinder, MeshKind::Torus] {
            let m = builtin(kind);
            for v in 0..m.vertex_count() {
                // (The cylinder's caps have no seam.)
                if m.uvs[v][0] == 1.0 && m.normals[v][1].abs() < 0.5 {
                    let twin = (0..m.vertex_count()).find(|&u| {
                        m.uvs[u][0] == 0.0
                            && m.uvs[u][1] == m.uvs[v][1]
                            && m.normals[u] == m.normals[v]
                    });
                    let twin =
                        twin.unwrap_or_else(|| panic!("{kind}: seam vertex {v} has no twin"));
                    assert_eq!(m.positions[twin], m.positions[v], "{kind}");
                }
            }
        }
    }

    /// The outward direction of the surface at p, from the shape alone.
    fn outward(kind: MeshKind, p: [f32; 3], n: [f32; 3]) -> V3 {
        let p = to64(p);
        match kind {
            MeshKind::Quad => [0.0, 0.0, 1.0],
            MeshKind::Plane => [0.0, 1.0, 0.0],
            MeshKind::Sphere => p,
            MeshKind::Cube => {
                // The axis of the face the vertex belongs to, if it lies on it.
                let axis = (0..3)
                    .max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
                    .unwrap();
                let mut o = [0.0; 3];
                if (p[axis] - n[axis].signum() as f64).abs() < 1e-6 {
                    o[axis] = p[axis];
                }
                o
            }
            MeshKind::Cylinder => {
                if n[1].abs() > 0.5 {
                    [0.0, p[1], 0.0]
                } else {
                    [p[0], 0.0, p[2]]
                }
            }
            MeshKind::Torus => {
                let r = normalize([p[0], 0.0, p[2]]);
                sub(p, scale(r, TORUS_RING_RADIUS))
            }
        }
    }

    #[test]
    fn normals_are_unit_and_outward() {
        for kind in ALL {
            let m = builtin(kind);
            for v in 0..m.vertex_count() {
                let n = to64(m.normals[v]);
                assert!(
                    (length(n) - 1.0).abs() < 1e-5,
                    "{kind}: |n| = {}",
                    length(n)
                );
                let o = outward(kind, m.positions[v], m.normals[v]);
                assert!(
                    dot(n, normalize(o)) > 0.99,
                    "{kind}: vertex {v} normal {n:?} not outward {o:?}"
                );
            }
        }
    }

    #[test]
    fn triangles_wind_counter_clockwise_seen_from_outside() {
        for kind in ALL {
            let m = builtin(kind);
            assert_eq!(m.indices.len() % 3, 0);
            for f in m.indices.chunks_exact(3) {
                let p = |k: usize| to64(m.positions[f[k] as usize]);
                let g = cross(sub(p(1), p(0)), sub(p(2), p(0)));
                assert!(length(g) > 1e-9, "{kind}: degenerate triangle {f:?}");
                for &v in f {
                    let n = to64(m.normals[v as usize]);
                    assert!(dot(g, n) > 0.0, "{kind}: triangle {f:?} winds clockwise");
                    let o = outward(kind, m.positions[v as usize], m.normals[v as usize]);
                    assert!(dot(g, o) > 0.0, "{kind}: triangle {f:?} faces inward");
                }
            }
        }
    }

    /// dP/ds and dP/dt of a triangle from its positions and uvs.
    fn triangle_derivatives(m: &Mesh, f: &[u32]) -> Option<(V3, V3)> {
        let p = |k: usize| to64(m.positions[f[k] as usize]);
        let uv = |k: usize| m.uvs[f[k] as usize].map(|x| x as f64);
        let (e1, e2) = (sub(p(1), p(0)), sub(p(2), p(0)));
        let (d1, d2) = (
            [uv(1)[0] - uv(0)[0], uv(1)[1] - uv(0)[1]],
            [uv(2)[0] - uv(0)[0], uv(2)[1] - uv(0)[1]],
        );
        let det = d1[0] * d2[1] - d2[0] * d1[1];
        if det.abs() < 1e-12 {
            return None;
        }
        let r = 1.0 / det;
        let dpds = scale(sub(scale(e1, d2[1]), scale(e2, d1[1])), r);
        let dpdt = scale(sub(scale(e2, d1[0]), scale(e1, d2[0])), r);
        Some((dpds, dpdt))
    }

    fn check_tangents(name: &str, m: &Mesh) {
        assert_eq!(m.tangents.len(), m.vertex_count(), "{name}");
        for v in 0..m.vertex_count() {
            let t = m.tangents[v];
            let tv = to64([t[0], t[1], t[2]]);
            let n = to64(m.normals[v]);
            assert!(
                (length(tv) - 1.0).abs() < 1e-4,
                "{name}: |T| = {}",
                length(tv)
            );
            assert!(dot(tv, n).abs() < 1e-4, "{name}: T . N = {}", dot(tv, n));
            assert!(t[3] == 1.0 || t[3] == -1.0, "{name}: w = {}", t[3]);
        }
        for f in m.indices.chunks_exact(3) {
            let Some((dpds, dpdt)) = triangle_derivatives(m, f) else {
                continue;
            };
            for &v in f {
                let t = m.tangents[v as usize];
                let tv = to64([t[0], t[1], t[2]]);
                let n = to64(m.normals[v as usize]);
                let b = scale(cross(n, tv), t[3] as f64);
                assert!(
                    dot(tv, normalize(dpds)) > 0.5,
                    "{name}: T {tv:?} not along +s {dpds:?}"
                );
                assert!(
                    dot(b, normalize(dpdt)) > 0.5,
                    "{name}: B {b:?} not along +t {dpdt:?}"
                );
            }
        }
    }

    #[test]
    fn tangents_point_along_s_with_consistent_handedness() {
        for kind in ALL {
            let m = builtin(kind);
            check_tangents(kind.as_str(), &m);
            let expected_w = match kind {
                MeshKind::Sphere | MeshKind::Torus => Some(1.0),
                MeshKind::Quad | MeshKind::Plane | MeshKind::Cube => Some(-1.0),
                MeshKind::Cylinder => None,
            };
            if let Some(w) = expected_w {
                assert!(
                    m.tangents.iter().all(|t| t[3] == w),
                    "{kind}: w not all {w}"
                );
            }
        }
        check_tangents("grid(8)", &grid(8));
    }

    #[test]
    fn grid_subdivides_the_plane() {
        let g = grid(4);
        assert_eq!(g.vertex_count(), 25);
        assert_eq!(g.triangle_count(), 32);
        for v in 0..g.vertex_count() {
            let (s, t) = expected_uv(MeshKind::Plane, g.positions[v], g.normals[v]);
            assert!(matches(g.uvs[v][0], s.unwrap(), false));
            assert!(matches(g.uvs[v][1], t, false));
        }
        assert_eq!(grid(1), builtin(MeshKind::Plane));
    }

    #[test]
    fn segment_counts() {
        let s = builtin(MeshKind::Sphere);
        assert_eq!(s.vertex_count(), 65 * 31 + 2 * 64);
        assert_eq!(s.triangle_count(), 2 * 64 * 31);
        let t = builtin(MeshKind::Torus);
        assert_eq!(t.vertex_count(), 65 * 25);
        assert_eq!(t.triangle_count(), 2 * 64 * 24);
        let c = builtin(MeshKind::Cylinder);
        assert_eq!(c.triangle_count(), 2 * 64 + 2 * 64);
        assert_eq!(builtin(MeshKind::Cube).vertex_count(), 24);
    }

    fn angle_deg(a: [f32; 4], b: [f32; 4]) -> f64 {
        let (a, b) = (to64([a[0], a[1], a[2]]), to64([b[0], b[1], b[2]]));
        dot(normalize(a), normalize(b))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn mikktspace_agrees_with_the_analytic_sphere_tangents() {
        let analytic = builtin(MeshKind::Sphere);
        let mut m = analytic.clone();
        m.tangents.clear();
        generate_tangents(&mut m);
        check_tangents("mikktspace sphere", &m);
        let mut worst: f64 = 0.0;
        for v in 0..analytic.vertex_count() {
            if analytic.positions[v][1].abs() > 0.95 {
                continue;
            }
            assert_eq!(m.tangents[v][3], analytic.tangents[v][3], "w at vertex {v}");
            worst = worst.max(angle_deg(m.tangents[v], analytic.tangents[v]));
        }
        println!("mikktspace vs analytic sphere tangents, |y| <= 0.95: worst {worst:.3} degrees");
        assert!(worst < 3.0, "worst angle {worst} degrees");
    }

    #[test]
    fn mikktspace_reproduces_flat_tangents() {
        for kind in [MeshKind::Cube, MeshKind::Quad, MeshKind::Torus] {
            let analytic = builtin(kind);
            let mut m = analytic.clone();
            generate_tangents(&mut m);
            check_tangents(kind.as_str(), &m);
            for v in 0..analytic.vertex_count() {
                assert_eq!(m.tangents[v][3], analytic.tangents[v][3], "{kind}");
                assert!(
                    angle_deg(m.tangents[v], analytic.tangents[v]) < 3.0,
                    "{kind}"
                );
            }
        }
    }

    #[test]
    fn zero_area_uvs_get_a_finite_orthonormal_frame() {
        let n = normalize([0.3, 0.8, -0.5]);
        let mut m = Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            normals: vec![to32(n); 3],
            uvs: vec![[0.5, 0.5]; 3],
            tangents: Vec::new(),
            indices: vec![0, 1, 2],
        };
        generate_tangents(&mut m);
        assert_eq!(m.tangents.len(), m.vertex_count());
        for (t, nrm) in m.tangents.iter().zip(&m.normals) {
            assert!(t.iter().all(|x| x.is_finite()), "{t:?}");
            let tv = to64([t[0], t[1], t[2]]);
            assert!((length(tv) - 1.0).abs() < 1e-5, "{t:?}");
            assert!(dot(tv, to64(*nrm)).abs() < 1e-5, "{t:?}");
            assert!(t[3] == 1.0 || t[3] == -1.0);
        }
        // Straight down the normal: any perpendicular will do, but it must be one.
        for n in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ] {
            let t = orthonormal_tangent(n, [0.0; 4]);
            let tv = to64([t[0], t[1], t[2]]);
            assert!((length(tv) - 1.0).abs() < 1e-6 && dot(tv, to64(n)).abs() < 1e-6);
        }
    }

    #[test]
    fn mirrored_uvs_split_vertices() {
        // Two triangles sharing an edge, the second with its UVs mirrored in s:
        // the shared vertices need a tangent each way.
        let mut m = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [-1.0, 0.0, 0.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            uvs: vec![[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 1.0]],
            tangents: Vec::new(),
            indices: vec![0, 1, 2, 0, 2, 3],
        };
        generate_tangents(&mut m);
        check_tangents("mirrored", &m);
        assert!(m.vertex_count() > 4, "shared vertices were not split");
    }
}
