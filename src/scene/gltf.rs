//! glTF 2.0 loading (through the `gltf` crate): every triangle primitive of
//! the default scene, node transforms baked in, with its material and the
//! decoded images.
//!
//! Baking: positions by the node's world matrix M; normals by its inverse
//! transpose, renormalised; tangents' xyz by M, renormalised, w negated into
//! the mesh convention (B = cross(N, T) * w along increasing t; glTF's runs up
//! the image), and flipped again where
//! det M < 0 (a mirroring node), and there the triangles' winding is reversed
//! too, so front faces stay counter-clockwise. Missing normals: flat (the
//! primitive is de-indexed, one normal per triangle; where no tangents are built, a
//! vertex whose triangles all have bitwise the same normal stays one vertex). Missing
//! TEXCOORD_0: zeros. Tangents are built only for a primitive whose material reads them
//! (`load_gltf_with`; `Scene::load_gltf` asks the draw's material: a normal map), the
//! others carry none (`Mesh::tangents` empty): the file's where it gives them, else
//! MikkTSpace (`mesh::generate_tangents`, counted in `GltfModel::generated_tangents`).
//! Strips and fans become lists; points and lines are skipped (counted in
//! `GltfModel::skipped_primitives`). Images decode, and primitives build, in parallel
//! (rayon); the first error in the file's order is the one reported.
//!
//! KHR_texture_transform: the base colour texture's transform, when it reads
//! TEXCOORD_0, is applied to the primitive's UVs at load (and the tangents
//! regenerated where it rotates or mirrors); the material's other textures then
//! read the same transformed UVs, which is how such assets are authored (the
//! `gltf` crate does not expose a normal texture's own transform). A transform
//! that cannot be baked (it reads another set) stays in
//! `GltfTextureRef::transform` for the shader.
//!
//! Hostile files: the file, its buffers and its images are read here (not by
//! `gltf::import`): each file through `image_io::open_input` (a regular file, or
//! refused), a buffer's file only up to its `byteLength` (and refused when shorter),
//! images decoded within `image_io::check_image_size`. The node graph must be a
//! tree, as glTF requires (no node its own child, none with two parents, a scene's
//! nodes roots), and is walked without recursion. Every accessor a primitive uses is
//! checked before the `gltf` crate's reader sees it: its type (POSITION and NORMAL
//! float VEC3, TANGENT float VEC4, TEXCOORD_0 float or normalised VEC2, indices
//! unsigned integer SCALAR), no sparse storage, and its bytes inside its buffer
//! view and buffer; TRIANGLES need a multiple of 3 indices, and every value must be
//! finite (before and after the node transform). Triangles of zero area (collapsed
//! by the file or by a zero scale) are dropped before MikkTSpace sees them, counted
//! in `GltfModel::degenerate_triangles`; a primitive left with none is skipped.

use std::path::Path;

use glam::{Mat3, Mat4, Vec3};
use rayon::prelude::*;

use crate::scene::error::SceneError;
use crate::scene::gltf_files::*;
use crate::scene::mesh::{generate_tangents, Mesh};
use crate::scene::types::{FilterMode, MipFilter, Scene, Shape, WrapMode};

/// What a glTF file holds, ready to upload.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfModel {
    pub primitives: Vec<GltfPrimitive>,
    /// The file's images in its own order (`GltfTextureRef::image` indexes them).
    pub images: Vec<GltfImage>,
    /// Point and line primitives, and triangle primitives with no triangle of nonzero
    /// area, which are not drawn.
    pub skipped_primitives: usize,
    /// Triangles of zero area dropped (module docs).
    pub degenerate_triangles: usize,
    /// Primitives whose tangents MikkTSpace generated (those whose material reads tangents
    /// and whose file gives none it can use); the others carry none (`Mesh::tangents` empty).
    pub generated_tangents: usize,
}

/// One triangle primitive in the scene's object space (node transforms baked).
#[derive(Clone, Debug, PartialEq)]
pub struct GltfPrimitive {
    /// The glTF mesh's name, if any.
    pub name: Option<String>,
    pub mesh: Mesh,
    pub material: GltfMaterial,
}

/// The part of a glTF material the renderer uses.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfMaterial {
    /// Index into the file's materials; `None` for glTF's default material.
    pub index: Option<usize>,
    pub name: Option<String>,
    /// Linear RGBA, multiplies the base colour texture.
    pub base_color_factor: [f32; 4],
    /// sRGB-encoded.
    pub base_color_texture: Option<GltfTextureRef>,
    /// Tangent-space normal map (linear).
    pub normal_texture: Option<GltfTextureRef>,
    /// Scales the normal map's x and y.
    pub normal_scale: f32,
    pub alpha_mode: AlphaMode,
    pub double_sided: bool,
    /// Whether a KHR_texture_transform was baked into this primitive's UVs.
    pub uv_transform_applied: bool,
}

/// glTF's alpha modes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    Opaque,
    /// Alpha-tested at this cutoff (0.5 when the file gives none).
    Mask(f32),
    Blend,
}

/// A texture as a material uses it.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfTextureRef {
    /// Index into `GltfModel::images`.
    pub image: usize,
    /// The TEXCOORD set it reads (only set 0 is loaded).
    pub tex_coord: u32,
    /// Whether the file gave it a KHR_texture_transform.
    pub has_transform: bool,
    /// A transform that was not baked into the UVs (`None` when there is none or
    /// it was baked).
    pub transform: Option<UvTransform>,
    pub sampler: GltfSampler,
}

/// KHR_texture_transform: uv' = T(offset) * R(rotation) * S(scale) * uv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: [f32; 2],
    /// Radians, counter-clockwise in UV space.
    pub rotation: f32,
    pub scale: [f32; 2],
}

impl UvTransform {
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        let (u, v) = (uv[0] * self.scale[0], uv[1] * self.scale[1]);
        [
            c * u + s * v + self.offset[0],
            -s * u + c * v + self.offset[1],
        ]
    }

    /// Whether it keeps the orientation of the (s, t) axes (so tangents stay valid).
    pub fn keeps_tangents(&self) -> bool {
        self.rotation == 0.0 && self.scale[0] > 0.0 && self.scale[1] > 0.0
    }
}

/// A glTF sampler in the scene format's terms (glTF's defaults: linear,
/// linear with linear mips, repeat).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GltfSampler {
    pub mag: FilterMode,
    pub min: FilterMode,
    pub mip: MipFilter,
    pub wrap_s: WrapMode,
    pub wrap_t: WrapMode,
}

pub use crate::scene::gltf_files::{GltfError, GltfImage};

impl Scene {
    /// Load object `object`'s glTF file; an error names `objects[i].gltf`.
    /// Panics if the object is not a glTF object.
    pub fn load_gltf(&self, object: usize) -> Result<GltfModel, SceneError> {
        self.load_gltf_within(object, u64::MAX)
    }

    /// [`Scene::load_gltf`], its images' decoded texels (from their headers, before any is
    /// decoded) held to `host_bytes`: what the run has left of its host budget
    /// (`crate::budget`).
    pub fn load_gltf_within(
        &self,
        object: usize,
        host_bytes: u64,
    ) -> Result<GltfModel, SceneError> {
        let Shape::Gltf(path) = &self.objects[object].shape else {
            panic!("objects[{object}] is not a glTF object");
        };
        let key = format!("objects[{object}].gltf");
        // Tangents only where the draw's material reads them (a normal map: the shading's
        // NORMAL_MAP variant is the only one that reads the tangent attribute).
        let scene_material = self.objects[object].material.map(|m| &self.materials[m]);
        let reads = |m: &GltfMaterial| match scene_material {
            Some(sm) => sm.normal_map.is_some(),
            None => reads_tangents(m),
        };
        load_gltf_budgeted(path, &reads, host_bytes).map_err(|e| {
            let mut err = self.error_at(&key, format!("{}: {}", path.display(), e.message()));
            err.kind = crate::scene::error::ErrorKind::Asset;
            err
        })
    }
}

/// The images' decoded bytes from their headers against `host_bytes`: over it, the error
/// names the image that takes most. An image whose header cannot be read counts 0 here
/// (decoding it then says why).
fn check_image_budget(
    images: &[gltf::Image<'_>],
    base: &Path,
    buffers: &[Vec<u8>],
    host_bytes: u64,
) -> Result<(), String> {
    if host_bytes == u64::MAX {
        return Ok(());
    }
    let sizes: Vec<u64> = images
        .iter()
        .map(|img| super::gltf_files::image_bytes(img, base, buffers))
        .collect();
    let total = sizes.iter().fold(0u64, |t, &b| t.saturating_add(b));
    if total <= host_bytes {
        return Ok(());
    }
    let (i, one) = sizes.iter().enumerate().fold(
        (0, 0),
        |(i, m), (k, &b)| if b > m { (k, b) } else { (i, m) },
    );
    let mib = |b: u64| b.div_ceil(1 << 20);
    Err(format!(
        "images[{i}]: the file's images need about {} MiB of host memory decoded (this one {} MiB), more than the {} MiB the run has left of {}/{} of the host's memory",
        mib(total),
        mib(one),
        host_bytes >> 20,
        crate::budget::HEAP_SHARE.0,
        crate::budget::HEAP_SHARE.1
    ))
}

/// The largest .gltf or .glb file read (the GLB format's own limit).
pub const MAX_GLTF_BYTES: u64 = u32::MAX as u64;

/// Whether a draw with the file's own material `m` reads tangents: a normal texture on
/// TEXCOORD_0 (the only set loaded; `assets` binds no other).
pub fn reads_tangents(m: &GltfMaterial) -> bool {
    m.normal_texture.as_ref().is_some_and(|n| n.tex_coord == 0)
}

/// Load a .gltf or .glb file with every attribute (tangents for every primitive): see the
/// module docs.
pub fn load_gltf(path: &Path) -> Result<GltfModel, GltfError> {
    load_gltf_with(path, &|_| true)
}

/// Load a .gltf or .glb file, building tangents only for the primitives whose material
/// `tangents` says reads them (the others' `Mesh::tangents` is empty).
pub fn load_gltf_with(
    path: &Path,
    tangents: &(dyn Fn(&GltfMaterial) -> bool + Sync),
) -> Result<GltfModel, GltfError> {
    load_gltf_budgeted(path, tangents, u64::MAX)
}

/// [`load_gltf_with`], the images' decoded bytes (every image, whether a file, a bufferView
/// of the buffers or a data URI, counted from its header: [`super::gltf_files::image_bytes`])
/// at most `host_bytes` together, checked before any is decoded.
pub fn load_gltf_budgeted(
    path: &Path,
    tangents: &(dyn Fn(&GltfMaterial) -> bool + Sync),
    host_bytes: u64,
) -> Result<GltfModel, GltfError> {
    let invalid = |message: String| GltfError::Invalid {
        path: path.to_path_buf(),
        message,
    };
    let bytes = crate::image_io::read_input(path, MAX_GLTF_BYTES, "glTF file")
        .map_err(|e| invalid(format!("cannot read: {e}")))?;
    let import = |source| GltfError::Import {
        path: path.to_path_buf(),
        source,
    };
    // The gltf crate underflows on a GLB header whose length is under the header's own
    // 12 bytes (a panic the fuzzer found).
    if bytes.starts_with(b"glTF") {
        let length = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if length.is_none_or(|l| l < 12) {
            return Err(invalid(format!(
                "GLB header: length {} is less than the 12-byte header",
                length.map_or("missing".to_owned(), |l| l.to_string())
            )));
        }
    }
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(import)?;
    drop(bytes);
    // The gltf crate's own validation indexes accessors by POSITION unchecked (a panic
    // the fuzzer found): check that first.
    let root = document.into_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for index in prim.attributes.values() {
                if index.value() >= root.accessors.len() {
                    return Err(invalid(format!(
                        "meshes[{m}].primitives[{p}].attributes: accessor {} does not exist \
                         ({} accessors)",
                        index.value(),
                        root.accessors.len()
                    )));
                }
            }
        }
    }
    for (i, img) in root.images.iter().enumerate() {
        let problem = match (&img.uri, &img.buffer_view, &img.mime_type) {
            (Some(_), None, _) | (None, Some(_), Some(_)) => None,
            (None, None, _) => Some("has neither uri nor bufferView"),
            (Some(_), Some(_), _) => Some("has both uri and bufferView"),
            (None, Some(_), None) => Some("has a bufferView but no mimeType"),
        };
        if let Some(problem) = problem {
            return Err(invalid(format!("images[{i}]: {problem}")));
        }
    }
    let doc = gltf::Document::from_json(root).map_err(import)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&doc, base, blob).map_err(invalid)?;
    // Images decode in parallel; the first failure in the file's order is the one reported.
    let images: Vec<gltf::Image<'_>> = doc.images().collect();
    check_image_budget(&images, base, &buffers, host_bytes).map_err(invalid)?;
    let images = images
        .par_iter()
        .map(|img| load_image(img, base, &buffers, path))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    let mut model = GltfModel {
        primitives: Vec::new(),
        images,
        skipped_primitives: 0,
        degenerate_triangles: 0,
        generated_tangents: 0,
    };
    // The meshes to build with their node's transform, in the walk's order.
    let mut jobs: Vec<(gltf::Mesh<'_>, Mat4)> = Vec::new();
    match check_tree(&doc).map_err(invalid)? {
        Some(roots) => {
            // Depth first, without recursion (a legal chain may be 100,000 nodes deep).
            let mut stack: Vec<(gltf::Node<'_>, Mat4)> = roots
                .into_iter()
                .rev()
                .map(|n| (n, Mat4::IDENTITY))
                .collect();
            while let Some((node, parent)) = stack.pop() {
                let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
                if !world.is_finite() {
                    return Err(invalid(format!(
                        "nodes[{}]: its transform (with its parents') is not finite",
                        node.index()
                    )));
                }
                if let Some(mesh) = node.mesh() {
                    jobs.push((mesh, world));
                }
                let children: Vec<_> = node.children().collect();
                stack.extend(children.into_iter().rev().map(|c| (c, world)));
            }
        }
        // No scene: every mesh, untransformed.
        None => {
            jobs.extend(doc.meshes().map(|m| (m, Mat4::IDENTITY)));
        }
    }
    add_meshes(&jobs, &buffers, &mut model, path, tangents)?;
    if model.degenerate_triangles > 0 {
        log::warn!(
            "{}: skipped {} triangle(s) of zero area",
            path.display(),
            model.degenerate_triangles
        );
    }
    Ok(model)
}

/// The root nodes of the scene to draw (`None` when the file has no scene), after checking
/// that the node graph is a tree (module docs).
fn check_tree(doc: &gltf::Document) -> Result<Option<Vec<gltf::Node<'_>>>, String> {
    let mut parent: Vec<Option<usize>> = vec![None; doc.nodes().len()];
    for node in doc.nodes() {
        let i = node.index();
        for child in node.children() {
            let c = child.index();
            if c == i {
                return Err(format!(
                    "nodes[{i}].children: node {i} is its own child (glTF requires a tree)"
                ));
            }
            if let Some(p) = parent[c] {
                return Err(if p == i {
                    format!("nodes[{i}].children: lists node {c} twice (glTF requires a tree)")
                } else {
                    format!(
                        "nodes[{c}] is a child of both nodes[{p}] and nodes[{i}] (glTF requires \
                         a tree: one parent at most)"
                    )
                });
            }
            parent[c] = Some(i);
        }
    }
    // With one parent at most, a cycle is a set of nodes that all have parents: walking
    // up from each node must end at a root. 0: not seen, 1: on this walk, 2: reaches a root.
    let mut state = vec![0u8; parent.len()];
    for start in 0..parent.len() {
        let mut walk = Vec::new();
        let mut n = start;
        loop {
            match state[n] {
                2 => break,
                1 => {
                    return Err(format!(
                        "nodes[{n}]: is its own ancestor (a cycle; glTF requires a tree)"
                    ))
                }
                _ => {}
            }
            state[n] = 1;
            walk.push(n);
            match parent[n] {
                Some(p) => n = p,
                None => break,
            }
        }
        for w in walk {
            state[w] = 2;
        }
    }
    let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) else {
        return Ok(None);
    };
    let mut seen = vec![false; parent.len()];
    let mut roots = Vec::new();
    for node in scene.nodes() {
        let i = node.index();
        if let Some(p) = parent[i] {
            return Err(format!(
                "scenes[{}].nodes: nodes[{i}] is not a root (it is a child of nodes[{p}])",
                scene.index()
            ));
        }
        if std::mem::replace(&mut seen[i], true) {
            return Err(format!(
                "scenes[{}].nodes: lists nodes[{i}] twice",
                scene.index()
            ));
        }
        roots.push(node);
    }
    Ok(Some(roots))
}

/// Every primitive of every (mesh, transform), built in parallel (independent meshes) and
/// added in order; the first error in that order is the one reported.
fn add_meshes(
    jobs: &[(gltf::Mesh<'_>, Mat4)],
    buffers: &[Vec<u8>],
    model: &mut GltfModel,
    path: &Path,
    tangents: &(dyn Fn(&GltfMaterial) -> bool + Sync),
) -> Result<(), GltfError> {
    let prims: Vec<(&gltf::Mesh<'_>, gltf::Primitive<'_>, Mat4)> = jobs
        .iter()
        .flat_map(|(mesh, world)| mesh.primitives().map(move |p| (mesh, p, *world)))
        .collect();
    let built = prims
        .par_iter()
        .map(|(mesh, prim, world)| {
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            let mut counts = PrimitiveCounts::default();
            let m = load_primitive(prim, *world, buffers, path, &at, tangents, &mut counts)?;
            Ok((m, counts))
        })
        .collect::<Vec<Result<_, GltfError>>>();
    for ((mesh, _, _), b) in prims.iter().zip(built) {
        let (m, counts) = b?;
        model.degenerate_triangles += counts.degenerate;
        model.generated_tangents += counts.generated;
        match m {
            Some((m, material)) => model.primitives.push(GltfPrimitive {
                name: mesh.name().map(str::to_string),
                mesh: m,
                material,
            }),
            None => model.skipped_primitives += 1,
        }
    }
    Ok(())
}

fn sampler_of(t: &gltf::Texture<'_>) -> GltfSampler {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let s = t.sampler();
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => WrapMode::Clamp,
        WrappingMode::MirroredRepeat => WrapMode::Mirror,
        WrappingMode::Repeat => WrapMode::Repeat,
    };
    let mag = match s.mag_filter() {
        Some(MagFilter::Nearest) => FilterMode::Nearest,
        _ => FilterMode::Linear,
    };
    let (min, mip) = match s.min_filter() {
        Some(MinFilter::Nearest) => (FilterMode::Nearest, MipFilter::None),
        Some(MinFilter::Linear) => (FilterMode::Linear, MipFilter::None),
        Some(MinFilter::NearestMipmapNearest) => (FilterMode::Nearest, MipFilter::Nearest),
        Some(MinFilter::LinearMipmapNearest) => (FilterMode::Linear, MipFilter::Nearest),
        Some(MinFilter::NearestMipmapLinear) => (FilterMode::Nearest, MipFilter::Linear),
        Some(MinFilter::LinearMipmapLinear) | None => (FilterMode::Linear, MipFilter::Linear),
    };
    GltfSampler {
        mag,
        min,
        mip,
        wrap_s: wrap(s.wrap_s()),
        wrap_t: wrap(s.wrap_t()),
    }
}

fn material_of(m: &gltf::Material<'_>) -> GltfMaterial {
    let pbr = m.pbr_metallic_roughness();
    let base_color_texture = pbr.base_color_texture().map(|info| {
        let transform = info.texture_transform().map(|t| UvTransform {
            offset: t.offset(),
            rotation: t.rotation(),
            scale: t.scale(),
        });
        let tex_coord = info
            .texture_transform()
            .and_then(|t| t.tex_coord())
            .unwrap_or(info.tex_coord());
        GltfTextureRef {
            image: info.texture().source().index(),
            tex_coord,
            has_transform: transform.is_some(),
            transform,
            sampler: sampler_of(&info.texture()),
        }
    });
    let normal = m.normal_texture();
    GltfMaterial {
        index: m.index(),
        name: m.name().map(str::to_string),
        base_color_factor: pbr.base_color_factor(),
        base_color_texture,
        normal_scale: normal.as_ref().map_or(1.0, |n| n.scale()),
        normal_texture: normal.map(|n| GltfTextureRef {
            image: n.texture().source().index(),
            tex_coord: n.tex_coord(),
            has_transform: false,
            transform: None,
            sampler: sampler_of(&n.texture()),
        }),
        alpha_mode: match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask(m.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        },
        double_sided: m.double_sided(),
        uv_transform_applied: false,
    }
}

fn normalize_or(v: Vec3, fallback: Vec3) -> Vec3 {
    let l = v.length();
    if l.is_finite() && l > 1e-20 {
        v / l
    } else {
        fallback
    }
}

/// Checks what the `gltf` crate's reader assumes of an accessor (module docs): `types` are
/// the (dimensions, component types) allowed, `what` names it in the message.
fn check_accessor(
    acc: &gltf::Accessor<'_>,
    buffers: &[Vec<u8>],
    what: &str,
    dims: gltf::accessor::Dimensions,
    types: &[gltf::accessor::DataType],
) -> Result<(), String> {
    let name = format!("{what} (accessors[{}])", acc.index());
    if acc.dimensions() != dims || !types.contains(&acc.data_type()) {
        return Err(format!(
            "{name}: is {:?} {:?}, must be {dims:?} of {types:?}",
            acc.dimensions(),
            acc.data_type()
        ));
    }
    if acc.sparse().is_some() {
        return Err(format!("{name}: sparse accessors are not supported"));
    }
    let Some(view) = acc.view() else {
        return Err(format!("{name}: has no bufferView"));
    };
    let data = view_bytes(&view, buffers).map_err(|e| format!("{name}: {e}"))?;
    let count = acc.count() as u64;
    if count == 0 {
        return Ok(());
    }
    let size = acc.size() as u64;
    let stride = view.stride().map_or(size, |s| s as u64);
    if stride < size {
        return Err(format!(
            "{name}: bufferViews[{}].byteStride {stride} is less than an element ({size} bytes)",
            view.index()
        ));
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(acc.offset() as u64 + size));
    match end {
        Some(end) if end <= data.len() as u64 => Ok(()),
        _ => Err(format!(
            "{name}: {count} elements from byte {} run past the end of bufferViews[{}] ({} bytes)",
            acc.offset(),
            view.index(),
            data.len()
        )),
    }
}

fn check_finite<const N: usize>(what: &str, values: &[[f32; N]]) -> Result<(), String> {
    match values.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
        Some(k) => Err(format!(
            "{what}: element {k} is not finite ({:?})",
            values[k]
        )),
        None => Ok(()),
    }
}

/// Every attribute and the indices checked (type, bounds, counts) before the gltf crate
/// reads them: the number of vertices (POSITION's count).
fn check_attributes(prim: &gltf::Primitive<'_>, buffers: &[Vec<u8>]) -> Result<usize, String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::mesh::Semantic;
    let Some(pos_acc) = prim.get(&Semantic::Positions) else {
        return Err("has no POSITION attribute".to_owned());
    };
    check_accessor(&pos_acc, buffers, "POSITION", D::Vec3, &[T::F32])?;
    let n = pos_acc.count();
    for (semantic, label, dims, types) in [
        (Semantic::Normals, "NORMAL", D::Vec3, &[T::F32][..]),
        (Semantic::Tangents, "TANGENT", D::Vec4, &[T::F32][..]),
        (
            Semantic::TexCoords(0),
            "TEXCOORD_0",
            D::Vec2,
            &[T::F32, T::U8, T::U16][..],
        ),
    ] {
        if let Some(acc) = prim.get(&semantic) {
            check_accessor(&acc, buffers, label, dims, types)?;
            if acc.count() != n {
                return Err(format!(
                    "{label} has {} elements, POSITION {n}",
                    acc.count()
                ));
            }
            if acc.data_type() != T::F32 && !acc.normalized() {
                return Err(format!("{label}: integer UVs must be normalized"));
            }
        }
    }
    if let Some(acc) = prim.indices() {
        check_accessor(
            &acc,
            buffers,
            "indices",
            D::Scalar,
            &[T::U8, T::U16, T::U32],
        )?;
    }
    Ok(n)
}

/// The primitive's indices as a triangle list (strips and fans unrolled, each triangle
/// wound as the first); None for points and lines.
fn triangle_list(
    mode: gltf::mesh::Mode,
    raw_indices: Vec<u32>,
) -> Result<Option<Vec<u32>>, String> {
    use gltf::mesh::Mode;
    Ok(Some(match mode {
        Mode::Triangles => {
            if !raw_indices.len().is_multiple_of(3) {
                return Err(format!(
                    "TRIANGLES with {} indices, not a multiple of 3",
                    raw_indices.len()
                ));
            }
            raw_indices
        }
        Mode::TriangleStrip => (2..raw_indices.len())
            .flat_map(|k| {
                let (a, b, c) = (raw_indices[k - 2], raw_indices[k - 1], raw_indices[k]);
                if k % 2 == 0 {
                    [a, b, c]
                } else {
                    [b, a, c]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..raw_indices.len())
            .flat_map(|k| [raw_indices[k - 1], raw_indices[k], raw_indices[0]])
            .collect(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => return Ok(None),
    }))
}

/// What building one primitive dropped and generated (summed into the `GltfModel`).
#[derive(Default)]
struct PrimitiveCounts {
    /// Triangles of zero area dropped.
    degenerate: usize,
    /// 1 where MikkTSpace generated its tangents.
    generated: usize,
}

/// One primitive -> (mesh, material); `None` for points and lines, and for a primitive with
/// no triangle of nonzero area. `at` names it in errors.
fn load_primitive(
    prim: &gltf::Primitive<'_>,
    world: Mat4,
    buffers: &[Vec<u8>],
    path: &Path,
    at: &str,
    reads_tangents: &(dyn Fn(&GltfMaterial) -> bool + Sync),
    counts: &mut PrimitiveCounts,
) -> Result<Option<(Mesh, GltfMaterial)>, GltfError> {
    use gltf::mesh::Mode;
    let invalid = |message: String| GltfError::Invalid {
        path: path.to_path_buf(),
        message: format!("{at}: {message}"),
    };
    if matches!(
        prim.mode(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        return Ok(None);
    }
    let n = check_attributes(prim, buffers).map_err(invalid)?;
    if n == 0 {
        return Ok(None);
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
    let missing = |what: &str| invalid(format!("{what} could not be read"));
    // One pass: read, check, transform and check again (the file's own non-finite value is
    // reported before one the transform makes, as when checked in two passes).
    let linear = Mat3::from_mat4(world);
    let mut world_positions: Vec<[f32; 3]> = Vec::with_capacity(n);
    let mut first_bad_world = None;
    for (k, p) in reader
        .read_positions()
        .ok_or_else(|| missing("POSITION"))?
        .enumerate()
    {
        if !p.iter().all(|x| x.is_finite()) {
            return Err(invalid(format!(
                "POSITION: element {k} is not finite ({p:?})"
            )));
        }
        let w = world.transform_point3(Vec3::from(p)).to_array();
        if first_bad_world.is_none() && !w.iter().all(|x| x.is_finite()) {
            first_bad_world = Some((k, w));
        }
        world_positions.push(w);
    }
    let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(Iterator::collect);
    if let Some(v) = &normals {
        check_finite("NORMAL", v).map_err(invalid)?;
    }
    let uvs: Vec<[f32; 2]> = reader
        .read_tex_coords(0)
        .map(|t| t.into_f32().collect())
        .unwrap_or_else(|| vec![[0.0; 2]; n]);
    check_finite("TEXCOORD_0", &uvs).map_err(invalid)?;
    let tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(Iterator::collect);
    if let Some(v) = &tangents {
        check_finite("TANGENT", v).map_err(invalid)?;
    }
    let raw_indices: Vec<u32> = match prim.indices() {
        // (The reader underflows on an empty accessor.)
        Some(acc) if acc.count() == 0 => Vec::new(),
        Some(_) => reader
            .read_indices()
            .ok_or_else(|| missing("indices"))?
            .into_u32()
            .collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(bad) = raw_indices.iter().find(|&&i| i as usize >= n) {
        return Err(invalid(format!("index {bad} out of range ({n} vertices)")));
    }
    let Some(indices) = triangle_list(prim.mode(), raw_indices).map_err(invalid)? else {
        return Ok(None);
    };
    if world_positions.len() != n
        || uvs.len() != n
        || normals.as_ref().is_some_and(|v| v.len() != n)
        || tangents.as_ref().is_some_and(|v| v.len() != n)
    {
        return Err(invalid("attributes of different lengths".to_owned()));
    }

    // The node transform (positions already baked above).
    let normal_matrix = linear.inverse().transpose();
    let mirrored = linear.determinant() < 0.0;
    if let Some((k, w)) = first_bad_world {
        return Err(invalid(format!(
            "POSITION after the node transform: element {k} is not finite ({w:?})"
        )));
    }
    // Triangles of zero area draw nothing and stall or break MikkTSpace: drop them (in place).
    let before = indices.len() / 3;
    let mut indices = indices;
    let mut kept = 0;
    for t in 0..before {
        let f = [indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]];
        let p = |k: usize| Vec3::from(world_positions[f[k] as usize]).as_dvec3();
        let area2 = (p(1) - p(0)).cross(p(2) - p(0)).length_squared();
        if area2.is_finite() && area2 > 0.0 {
            indices[3 * kept..3 * kept + 3].copy_from_slice(&f);
            kept += 1;
        }
    }
    indices.truncate(3 * kept);
    counts.degenerate += before - indices.len() / 3;
    if indices.is_empty() {
        return Ok(None);
    }
    let mut mesh = Mesh {
        positions: world_positions,
        normals: Vec::new(),
        uvs,
        tangents: Vec::new(),
        indices,
    };
    if mirrored {
        for f in mesh.indices.chunks_exact_mut(3) {
            f.swap(1, 2);
        }
    }
    let has_tangents = tangents.is_some() && normals.is_some();
    match normals {
        Some(ns) => {
            mesh.normals = ns
                .iter()
                .map(|&v| normalize_or(normal_matrix * Vec3::from(v), Vec3::Z).to_array())
                .collect();
            if let Some(ts) = tangents {
                mesh.tangents = ts
                    .iter()
                    .map(|&t| {
                        let xyz = normalize_or(linear * Vec3::new(t[0], t[1], t[2]), Vec3::X);
                        // glTF's B = cross(N, T) * w points up the image (decreasing t,
                        // FlightHelmet's all do); the mesh convention's points down (along
                        // increasing t, as MikkTSpace on these UVs gives): flip w.
                        let w = if t[3] < 0.0 { 1.0 } else { -1.0 };
                        let w = if mirrored { -w } else { w };
                        [xyz.x, xyz.y, xyz.z, w]
                    })
                    .collect();
            }
        }
        // Shared corners only where no tangents are built from them (MikkTSpace's per-vertex
        // split would then merge near-equal corner tangents that were separate before).
        None => flatten(&mut mesh, !reads_tangents(&material_of(&prim.material()))),
    }

    let mut material = material_of(&prim.material());
    let mut tangents_valid = has_tangents;
    if let Some(tex) = &mut material.base_color_texture {
        if let (Some(t), 0) = (tex.transform, tex.tex_coord) {
            for uv in &mut mesh.uvs {
                *uv = t.apply(*uv);
            }
            tangents_valid &= t.keeps_tangents();
            tex.transform = None;
            material.uv_transform_applied = true;
        }
    }
    if !reads_tangents(&material) {
        // Nothing reads them: none built (the upload fills a constant), no MikkTSpace.
        mesh.tangents = Vec::new();
    } else if !tangents_valid {
        generate_tangents(&mut mesh);
        counts.generated += 1;
    }
    Ok(Some((mesh, material)))
}

/// De-index into one vertex per corner with the triangle's own normal. With `share`, a vertex
/// whose triangles' normals are all equal (a flat region; +0 and -0 components count as equal,
/// as the arithmetic that reads them does) stays one vertex: the same values at every corner,
/// so the same image, at a fraction of the vertices.
fn flatten(mesh: &mut Mesh, share: bool) {
    let face = |f: &[u32]| {
        let p = |k: usize| Vec3::from(mesh.positions[f[k] as usize]);
        normalize_or((p(1) - p(0)).cross(p(2) - p(0)), Vec3::Z).to_array()
    };
    // Per vertex: u32::MAX where its triangles disagree (or it is unused), else its new index.
    let mut shared: Vec<u32> = Vec::new();
    let mut out = Mesh::default();
    if share {
        let mut normal: Vec<Option<[f32; 3]>> = vec![None; mesh.positions.len()];
        let mut agree = vec![true; mesh.positions.len()];
        for f in mesh.indices.chunks_exact(3) {
            let g = face(f);
            for &v in f {
                match normal[v as usize] {
                    None => normal[v as usize] = Some(g),
                    Some(h) if h == g => {}
                    Some(_) => agree[v as usize] = false,
                }
            }
        }
        shared = vec![u32::MAX; mesh.positions.len()];
        for v in 0..mesh.positions.len() {
            if let (true, Some(n)) = (agree[v], normal[v]) {
                shared[v] = out.positions.len() as u32;
                out.positions.push(mesh.positions[v]);
                out.uvs.push(mesh.uvs[v]);
                out.normals.push(n);
            }
        }
    }
    out.indices.reserve(mesh.indices.len());
    for f in mesh.indices.chunks_exact(3) {
        let g = face(f);
        for &v in f {
            if share && shared[v as usize] != u32::MAX {
                out.indices.push(shared[v as usize]);
                continue;
            }
            out.indices.push(out.positions.len() as u32);
            out.positions.push(mesh.positions[v as usize]);
            out.uvs.push(mesh.uvs[v as usize]);
            out.normals.push(g);
        }
    }
    *mesh = out;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn data_dir() -> Option<PathBuf> {
        let dir = crate::config::Config::get()
            .data
            .clone()
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
        if dir.is_dir() {
            Some(dir)
        } else {
            println!(
                "skipped: test data not found at {} (set SPECULA_DATA)",
                dir.display()
            );
            None
        }
    }

    fn asset(rel: &str) -> Option<PathBuf> {
        let p = data_dir()?.join(rel);
        if p.is_file() {
            Some(p)
        } else {
            println!("skipped: {} not found", p.display());
            None
        }
    }

    fn check_mesh(name: &str, m: &Mesh) {
        let n = m.positions.len();
        assert!(n > 0 && !m.indices.is_empty(), "{name}: empty");
        assert_eq!(m.normals.len(), n, "{name}");
        assert_eq!(m.uvs.len(), n, "{name}");
        assert_eq!(m.tangents.len(), n, "{name}");
        assert_eq!(m.indices.len() % 3, 0, "{name}");
        assert!(m.indices.iter().all(|&i| (i as usize) < n), "{name}");
        for (k, (nrm, t)) in m.normals.iter().zip(&m.tangents).enumerate() {
            let nv = Vec3::from(*nrm);
            let tv = Vec3::new(t[0], t[1], t[2]);
            assert!((nv.length() - 1.0).abs() < 1e-3, "{name}: normal {k} {nv}");
            assert!((tv.length() - 1.0).abs() < 1e-3, "{name}: tangent {k} {tv}");
            assert!(t[3] == 1.0 || t[3] == -1.0, "{name}: w {}", t[3]);
        }
    }

    #[test]
    fn box_textured() {
        let Some(p) = asset("gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb")
        else {
            return;
        };
        let m = load_gltf(&p).unwrap();
        assert_eq!(m.primitives.len(), 1);
        let prim = &m.primitives[0];
        check_mesh("box", &prim.mesh);
        assert_eq!(prim.mesh.positions.len(), 24);
        assert_eq!(prim.mesh.indices.len(), 36);
        let tex = prim
            .material
            .base_color_texture
            .as_ref()
            .expect("base colour texture");
        assert_eq!(tex.image, 0);
        assert!(!tex.has_transform);
        assert_eq!(prim.material.alpha_mode, AlphaMode::Opaque);
        assert_eq!(m.images.len(), 1);
        let img = &m.images[0];
        assert_eq!(img.rgba8.len(), (img.width * img.height * 4) as usize);
        // The root node turns the box -90 degrees about X: the baked box is still
        // [-0.5, 0.5]^3, and every normal still points out of it.
        for (p, n) in prim.mesh.positions.iter().zip(&prim.mesh.normals) {
            assert!(p.iter().all(|c| (c.abs() - 0.5).abs() < 1e-4), "{p:?}");
            assert!(Vec3::from(*p).dot(Vec3::from(*n)) > 0.0);
        }
        // Counter-clockwise seen from outside.
        for f in prim.mesh.indices.chunks_exact(3) {
            let q = |k: usize| Vec3::from(prim.mesh.positions[f[k] as usize]);
            let g = (q(1) - q(0)).cross(q(2) - q(0));
            assert!(g.dot(q(0) + q(1) + q(2)) > 0.0);
        }
    }

    #[test]
    fn flight_helmet() {
        let Some(p) = asset("bevy-assets/FlightHelmet/FlightHelmet.gltf") else {
            return;
        };
        let m = load_gltf(&p).unwrap();
        assert_eq!(m.primitives.len(), 6);
        assert_eq!(m.images.len(), 15);
        for prim in &m.primitives {
            check_mesh(prim.name.as_deref().unwrap_or("?"), &prim.mesh);
            assert!(prim.material.normal_texture.is_some());
            assert!(prim.material.base_color_texture.is_some());
        }
        let lenses = m
            .primitives
            .iter()
            .find(|p| p.material.name.as_deref() == Some("LensesMat"))
            .unwrap();
        assert_eq!(lenses.material.alpha_mode, AlphaMode::Blend);
        let hose = m
            .primitives
            .iter()
            .find(|p| p.material.name.as_deref() == Some("HoseMat"))
            .unwrap();
        assert!(hose.material.double_sided);
        assert_eq!(hose.material.alpha_mode, AlphaMode::Opaque);
        for img in &m.images {
            assert_eq!(img.rgba8.len(), (img.width * img.height * 4) as usize);
        }
        // The PNGs are RGB: opaque after the conversion.
        assert!(m.images[0].rgba8.chunks_exact(4).all(|p| p[3] == 255));
    }

    #[test]
    fn file_tangents_follow_the_mesh_convention() {
        // B = cross(N, T) * w must run along increasing t (as generated tangents' do, and as
        // shaders/common/surface.glsl reads it), judged by each triangle's own dP/dt.
        let Some(p) = asset("bevy-assets/FlightHelmet/FlightHelmet.gltf") else {
            return;
        };
        for prim in &load_gltf(&p).unwrap().primitives {
            let m = &prim.mesh;
            let (mut along, mut against) = (0, 0);
            for f in m.indices.chunks_exact(3) {
                let [a, b, c] = [0, 1, 2].map(|k| f[k] as usize);
                let p = |i: usize| Vec3::from(m.positions[i]).as_dvec3();
                let uv = |i: usize| glam::Vec2::from(m.uvs[i]).as_dvec2();
                let (e1, e2) = (p(b) - p(a), p(c) - p(a));
                let (d1, d2) = (uv(b) - uv(a), uv(c) - uv(a));
                let det = d1.x * d2.y - d2.x * d1.y;
                if det.abs() < 1e-12 {
                    continue;
                }
                let dp_dt = (e2 * d1.x - e1 * d2.x) / det;
                let t = m.tangents[a];
                let bt = Vec3::from(m.normals[a]).cross(Vec3::new(t[0], t[1], t[2])) * t[3];
                if dp_dt.dot(bt.as_dvec3()) > 0.0 {
                    along += 1;
                } else {
                    against += 1;
                }
            }
            let name = prim.name.as_deref().unwrap_or("?");
            assert!(
                along > 50 * against,
                "{name}: {along} along t, {against} against"
            );
        }
    }

    #[test]
    fn alpha_blend_mode_test() {
        let Some(p) = asset("trimesh-models/AlphaBlendModeTest.glb") else {
            return;
        };
        let m = load_gltf(&p).unwrap();
        assert_eq!(m.primitives.len(), 9);
        let mode = |name: &str| {
            m.primitives
                .iter()
                .find(|p| p.material.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no {name}"))
                .material
                .alpha_mode
        };
        assert_eq!(mode("MatCutoff25"), AlphaMode::Mask(0.25));
        assert_eq!(mode("MatCutoff75"), AlphaMode::Mask(0.75));
        assert_eq!(mode("MatCutoffDefault"), AlphaMode::Mask(0.5));
        assert_eq!(mode("MatBlend"), AlphaMode::Blend);
        assert_eq!(mode("MatOpaque"), AlphaMode::Opaque);
        for prim in &m.primitives {
            check_mesh("alpha", &prim.mesh);
        }
    }

    #[test]
    fn texture_transform_is_baked_into_uvs() {
        let Some(p) =
            asset("gltf-samples-via-assimp/TextureTransformTest/TextureTransformTest.gltf")
        else {
            return;
        };
        let m = load_gltf(&p).unwrap();
        let find = |name: &str| {
            m.primitives
                .iter()
                .find(|p| p.material.name.as_deref() == Some(name))
                .unwrap()
        };
        let plain = find("Correct");
        let offset_u = find("Offset U");
        assert!(offset_u.material.uv_transform_applied);
        let tex = offset_u.material.base_color_texture.as_ref().unwrap();
        assert!(tex.has_transform && tex.transform.is_none());
        assert!(!plain.material.uv_transform_applied);
        // No normals in this file: flat ones, one vertex per corner.
        check_mesh("offset u", &offset_u.mesh);
        assert_eq!(offset_u.mesh.positions.len(), offset_u.mesh.indices.len());
        // Offset U, V and UV share their positions and UVs: the baked UVs differ
        // by exactly the offsets.
        let offset_v = find("Offset V");
        let offset_uv = find("Offset UV");
        assert_eq!(offset_u.mesh.uvs.len(), offset_v.mesh.uvs.len());
        for k in 0..offset_u.mesh.uvs.len() {
            let (u, v, uv) = (
                offset_u.mesh.uvs[k],
                offset_v.mesh.uvs[k],
                offset_uv.mesh.uvs[k],
            );
            assert!(
                (u[0] - 0.5 - v[0]).abs() < 1e-6 && (u[1] - (v[1] - 0.5)).abs() < 1e-6,
                "{u:?} {v:?}"
            );
            assert!(
                (u[0] - uv[0]).abs() < 1e-6 && (u[1] + 0.5 - uv[1]).abs() < 1e-6,
                "{u:?} {uv:?}"
            );
        }
        // Child nodes: "Rotation - Correct" sits at its parent's translation plus its own.
        let rot_correct = m
            .primitives
            .iter()
            .filter(|p| p.material.name.as_deref() == Some("Correct"))
            .map(|p| {
                let c = p
                    .mesh
                    .positions
                    .iter()
                    .fold(Vec3::ZERO, |a, &q| a + Vec3::from(q));
                c / p.mesh.positions.len() as f32
            })
            .find(|c| (c.x - (-1.1 - 0.079)).abs() < 0.01 && (c.y - (-0.55 - 0.516)).abs() < 0.01);
        assert!(
            rot_correct.is_some(),
            "child node not composed with its parent"
        );
    }

    #[test]
    fn uv_transform_matches_the_extension() {
        let t = UvTransform {
            offset: [0.5, 0.0],
            rotation: std::f32::consts::FRAC_PI_2,
            scale: [2.0, 1.0],
        };
        // (1, 0) -> scale (2, 0) -> rotate: (c*2, -s*2) = (0, -2) -> offset (0.5, -2).
        let r = t.apply([1.0, 0.0]);
        assert!(
            (r[0] - 0.5).abs() < 1e-6 && (r[1] + 2.0).abs() < 1e-6,
            "{r:?}"
        );
        assert!(!t.keeps_tangents());
    }

    #[test]
    fn missing_file_is_one_line() {
        let e = load_gltf(Path::new("/nonexistent/x.glb")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("/nonexistent/x.glb: "), "{s}");
        assert!(!s.contains('\n'));
    }
}
