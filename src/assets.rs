//! Asset loading: the scene's textures as texel bytes ready to upload, and its meshes as
//! interleaved vertices. No GPU here.

use crate::image_io::{self, LoadedImage};
use crate::scene::{self, Scene};
use crate::InputError;
use anyhow::Result;
use ash::vk;
use rayon::prelude::*;
use std::path::Path;

pub use crate::texels::{to_half, TextureData, HALF_MAX};

pub struct Assets {
    /// One per scene texture (loaded even if unused, so errors surface the same way), then
    /// the images of the glTF files (sRGB), which only [`GltfDraw::texture`] refers to.
    pub textures: Vec<TextureData>,
    /// One per scene object (empty for a glTF object: its meshes are in `gltf`).
    pub meshes: Vec<MeshData>,
    /// One per triangle primitive of the scene's glTF objects.
    pub gltf: Vec<GltfDraw>,
    /// The `[environment]` map, when the scene has one.
    pub environment: Option<crate::envmap::EnvAsset>,
    /// glTF primitives whose tangents MikkTSpace generated (only those drawn with a material
    /// that reads tangents; `GltfModel::generated_tangents`).
    pub generated_tangents: usize,
    /// What the run plans to hold on the host (`crate::budget::Ledger`), written from the
    /// scene before anything large was made; the frame adds its device memory to it.
    pub ledger: crate::budget::Ledger,
    /// For each scene texture, the entry that holds its texels (itself, or the first entry
    /// the same as it: [`Assets::texture`]); glTF images each hold their own.
    shared: Vec<usize>,
}

impl Assets {
    /// The texels of texture `t` (an index into [`Assets::textures`]): an entry the same as
    /// one before it holds its size and format only, and reads the texels of that one.
    pub fn texture(&self, t: usize) -> &TextureData {
        &self.textures[self.shared.get(t).copied().unwrap_or(t)]
    }
}

/// One glTF primitive to draw: its mesh (node transforms baked) and base colour.
pub struct GltfDraw {
    /// The scene object it belongs to (its transform applies).
    pub object: usize,
    pub mesh: MeshData,
    /// Linear RGBA; multiplies the texture.
    pub color: [f32; 4],
    /// Index into [`Assets::textures`] of its base colour texture.
    pub texture: Option<usize>,
    /// Index into [`Assets::textures`] of its normal texture (a linear copy of the image),
    /// when it reads TEXCOORD_0 (the only set loaded).
    pub normal: Option<usize>,
    /// The base colour texture's sampler (wrap_s in `filter.wrap`, wrap_t beside it).
    pub filter: scene::Filter,
    pub wrap_t: scene::WrapMode,
    /// The normal texture's own sampler, the same way.
    pub normal_filter: scene::Filter,
    pub normal_wrap_t: scene::WrapMode,
    /// The whole material (alpha mode, normal map, ...), carried for later passes.
    pub material: scene::GltfMaterial,
}

/// The tangent a vertex of a mesh without tangents carries (never read: module docs of
/// `passes::shade::variant`, `ShadeVariant::attributes`).
pub const UNUSED_TANGENT: [f32; 4] = [1.0, 0.0, 0.0, 1.0];

/// The interleaved vertex every mesh is drawn with (shaders/shade.vert's inputs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    pub tangent: [f32; 4],
}

impl Vertex {
    /// The bytes from one vertex to the next.
    pub const STRIDE: u32 = std::mem::size_of::<Vertex>() as u32;
    /// Each attribute as a pipeline reads it, (location, float components, byte offset):
    /// 0 position, 1 normal, 2 uv, 3 tangent (the vk layer takes this description,
    /// `vk::pipeline::VertexLayout`).
    pub const ATTRIBUTES: [(u32, u32, u32); 4] = [
        (0, 3, std::mem::offset_of!(Vertex, position) as u32),
        (1, 3, std::mem::offset_of!(Vertex, normal) as u32),
        (2, 2, std::mem::offset_of!(Vertex, uv) as u32),
        (3, 4, std::mem::offset_of!(Vertex, tangent) as u32),
    ];
}

pub struct MeshData {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

impl MeshData {
    pub fn from_mesh(m: &scene::Mesh) -> Self {
        // A mesh without tangents (nothing it is drawn with reads them: only the NORMAL_MAP
        // shading variant binds location 3) gets a constant in the unchanged vertex layout.
        let tangent = |i: usize| m.tangents.get(i).copied().unwrap_or(UNUSED_TANGENT);
        let vertices = (0..m.positions.len())
            .map(|i| Vertex {
                position: m.positions[i],
                normal: m.normals[i],
                uv: m.uvs[i],
                tangent: tangent(i),
            })
            .collect();
        MeshData {
            vertices,
            indices: m.indices.clone(),
        }
    }

    /// [`MeshData::from_mesh`] of a mesh no longer needed: its indices move (no copy) and its
    /// attributes are freed as soon as the vertices are built.
    pub fn from_owned(mut m: scene::Mesh) -> Self {
        let indices = std::mem::take(&mut m.indices);
        let mut d = MeshData::from_mesh(&m);
        drop(m);
        d.indices = indices;
        d
    }
}

/// The most triangles all subdivided meshes of a scene make together (4 times one mesh's
/// limit): 24 objects each within the per-mesh limit asked for 3.6 GB.
pub const MAX_SUBDIVIDED_TOTAL: usize = 4 * scene::subdivide::MAX_SUBDIVIDED_TRIANGLES;

/// The triangles subdivision has made so far over all objects, and the object that made most.
#[derive(Default)]
struct SubdividedTotal {
    triangles: usize,
    largest: (usize, usize),
    /// The run's ledger, which the glTF meshes' subdivision adds to as each is made.
    ledger: crate::budget::Ledger,
}

impl SubdividedTotal {
    /// Counts `triangles` made by object `i`; over [`MAX_SUBDIVIDED_TOTAL`], the error names
    /// the object's `subdivide` that makes the most.
    fn add(&mut self, scene: &Scene, i: usize, triangles: usize) -> Result<()> {
        self.triangles = self.triangles.saturating_add(triangles);
        if i == self.largest.0 {
            self.largest.1 += triangles;
        } else if triangles > self.largest.1 {
            self.largest = (i, triangles);
        }
        if self.triangles <= MAX_SUBDIVIDED_TOTAL {
            return Ok(());
        }
        let (o, t) = self.largest;
        let key = format!("objects[{o}].subdivide");
        let e = scene.error_at(
            &key,
            format!(
                "the subdivided meshes make {} triangles or more together (this object {t}), more than the {MAX_SUBDIVIDED_TOTAL} a scene may have",
                self.triangles
            ),
        );
        Err(InputError(e.to_string()).into())
    }
}

/// Object `i`'s mesh `m` split by its `subdivide` level; a result over
/// [`scene::subdivide::MAX_SUBDIVIDED_TRIANGLES`] is bad input naming the key. Level 1 is
/// the mesh itself, of any size the loaders accept (no copy, no limit).
fn subdivided<'m>(
    scene: &Scene,
    i: usize,
    m: &'m scene::Mesh,
    total: &mut SubdividedTotal,
) -> Result<std::borrow::Cow<'m, scene::Mesh>> {
    let n = scene.objects[i].subdivide;
    if n <= 1 {
        return Ok(std::borrow::Cow::Borrowed(m));
    }
    let triangles = m.triangle_count().saturating_mul((n as usize).pow(2));
    if triangles > scene::subdivide::MAX_SUBDIVIDED_TRIANGLES {
        let key = format!("objects[{i}].subdivide");
        let e = scene.error_at(
            &key,
            format!(
                "{n} makes {triangles} triangles of {} (at most {} per mesh)",
                m.triangle_count(),
                scene::subdivide::MAX_SUBDIVIDED_TRIANGLES
            ),
        );
        return Err(InputError(e.to_string()).into());
    }
    total.add(scene, i, triangles)?;
    if matches!(scene.objects[i].shape, scene::Shape::Builtin(_)) {
        // Planned from the scene already (`plan`).
        return Ok(std::borrow::Cow::Owned(scene::subdivide(m, n)));
    }
    total.ledger.host(
        "meshes",
        format!("objects[{i}].subdivide"),
        (triangles as u64).saturating_mul(crate::budget::SUBDIVIDED_TRIANGLE_BYTES),
    );
    host_check(scene, &total.ledger)?;
    Ok(std::borrow::Cow::Owned(scene::subdivide(m, n)))
}

pub fn load_texture(t: &scene::Texture) -> Result<TextureData> {
    let data = decode_texture(t).map_err(InputError)?;
    finish_texture(t, data).map_err(|(_, e)| InputError(e).into())
}

/// A texture's source decoded as its `color_space` reads it (the file's stored levels kept
/// when `mipmaps = "file"` reads an EXR's): what entries naming the same source share.
fn decode_texture(t: &scene::Texture) -> Result<TextureData, String> {
    let srgb = t.color_space == scene::ColorSpace::Srgb;
    if let Some(p) = scene::generate_procedural(&t.source) {
        // Procedural texels are values as a file would store them: 8 bits, read per color_space.
        let pixels = p
            .texels
            .iter()
            .map(|c| c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8))
            .collect();
        let img = image_io::Rgba8 {
            width: p.width,
            height: p.height,
            pixels,
        };
        return Ok(TextureData::from_rgba8(&img, srgb));
    }
    let scene::TextureSource::Path(path) = &t.source else {
        unreachable!("generate_procedural covers every procedural source")
    };
    load_file(path, srgb, t.mipmaps)
}

/// What [`decode_texture`] depends on: entries with the same key share one decode.
fn decode_key(t: &scene::Texture) -> (&scene::TextureSource, scene::ColorSpace, bool) {
    (&t.source, t.color_space, t.mipmaps == scene::Mipmaps::File)
}

/// An entry's texels from its decoded source, or the error with the key it concerns
/// (`mipmaps`, `channel`).
fn finish_texture(
    t: &scene::Texture,
    mut data: TextureData,
) -> Result<TextureData, (&'static str, String)> {
    let levels = data.stored_levels();
    match t.mipmaps {
        scene::Mipmaps::File if levels == 1 && data.width.max(data.height) > 1 => {
            return Err((
                "mipmaps",
                "mipmaps = \"file\": the file stores no mip levels (only level 0); use true to generate them".into(),
            ))
        }
        scene::Mipmaps::File => {}
        // Stored levels unused: level 0 only, or a chain generated from it.
        _ => data.mips.clear(),
    }
    if t.mipmaps == scene::Mipmaps::Generate && data.compressed() {
        return Err((
            "mipmaps",
            format!(
                "mipmaps = true: the mips of block-compressed {:?} cannot be generated; use \"file\" (its stored levels) or false",
                data.format
            ),
        ));
    }
    if let Some(c) = t.channel {
        let index = scene::Channel::ALL
            .iter()
            .position(|&x| x == c)
            .unwrap_or(0);
        data = data.channel(index).map_err(|e| ("channel", e))?;
    }
    Ok(data)
}

/// A texture file: a KTX or KTX2 container (as stored), an EXR's mip levels (for
/// `mipmaps = "file"`), or level 0 of a PNG, JPEG, EXR or HDR file.
fn load_file(path: &Path, srgb: bool, mipmaps: scene::Mipmaps) -> Result<TextureData, String> {
    if crate::ktx::is_container(path) {
        let c = crate::ktx::load(path).map_err(|e| e.to_string())?;
        if c.faces != 1 {
            return Err(format!(
                "{}: a cube map (6 faces) is an environment (environment.cube), not a texture",
                path.display()
            ));
        }
        return Ok(TextureData::from_container(c, srgb));
    }
    let exr = image::ImageFormat::from_path(path).ok() == Some(image::ImageFormat::OpenExr);
    if mipmaps == scene::Mipmaps::File && exr {
        let levels = crate::exr_levels::load(path).map_err(|e| e.to_string())?;
        let mut data = TextureData::from_rgba32f(&levels[0]);
        for l in &levels[1..] {
            let d = TextureData::from_rgba32f(l);
            data.sanitized += d.sanitized;
            data.mips.push(d.bytes);
        }
        return Ok(data);
    }
    Ok(match image_io::load(path).map_err(|e| e.to_string())? {
        LoadedImage::Ldr(img) => TextureData::from_rgba8(&img, srgb),
        LoadedImage::Hdr(img) => TextureData::from_rgba32f(&img),
    })
}

/// The ledger against the host's memory alone (no device is chosen yet): over it, one line
/// naming the key that takes most.
fn host_check(scene: &Scene, ledger: &crate::budget::Ledger) -> Result<()> {
    ledger
        .check(&crate::budget::Pools::host_only())
        .map_err(|over| InputError(scene.error_at(&over.key, over.to_string()).to_string()).into())
}

/// The bytes one texel of an image file takes decoded and held (its header's, an upper bound),
/// over all faces and, for a KTX container, all levels (a full chain is under 4/3 of level
/// 0); 0 when the header cannot be read (decoding then says why).
fn file_bytes(path: &Path) -> u64 {
    let level0 = image_io::header_texels(path).map_or(0, |(n, b)| n.saturating_mul(b));
    if crate::ktx::is_container(path) {
        level0.saturating_add(level0.div_ceil(3))
    } else {
        level0
    }
}

/// What the run will hold on the host, from the scene alone, before anything is decoded or
/// made (`crate::budget::Ledger`): every texture entry's decoded texels (each file from its
/// header, each procedural texture from its size): each source decoded once however many
/// entries name it, and each entry that reads it differently (channel, mipmaps, colour
/// space) held again for the device, an entry the same as one before not held again
/// ([`shared_textures`]); the environment's images from their headers; the built-in meshes'
/// subdivision; the overlays' passes (a composite's renders are `frame::composite::ledger`'s). Over 3/4 of the host's
/// memory, the error names the key that takes most (the entry, in the part that takes most).
pub fn plan(scene: &Scene) -> Result<crate::budget::Ledger> {
    let mut ledger = crate::budget::Ledger::default();
    let shared = shared_textures(scene);
    for (i, t) in scene.textures.iter().enumerate() {
        if shared[i] != i {
            continue;
        }
        let (key, one) = match &t.source {
            scene::TextureSource::Path(p) => (format!("textures[{i}].path"), file_bytes(p)),
            scene::TextureSource::Checker { size, .. }
            | scene::TextureSource::Dimples { size, .. } => (
                format!("textures[{i}].procedural.size"),
                // Float texels as generated, then 8-bit ones.
                u64::from(*size) * u64::from(*size) * 20,
            ),
        };
        // The decode, unless an entry before decoded the same source.
        let decoded = (0..i).all(|u| decode_key(&scene.textures[u]) != decode_key(t));
        ledger.host(
            "textures",
            key,
            one.saturating_mul(if decoded { 2 } else { 1 }),
        );
    }
    if let Some(env) = &scene.environment {
        use scene::EnvironmentSource as E;
        let files: Vec<(&str, &Path)> = match &env.source {
            E::Cube6(paths) => paths.iter().map(|p| ("cube", p.as_path())).collect(),
            E::CubeFile(p, _) => vec![("cube", p.as_path())],
            E::Equirect(p) => vec![("equirect", p.as_path())],
            E::Sphere(p) => vec![("sphere", p.as_path())],
            E::Color(_) | E::Sky(_) => Vec::new(),
        };
        for (key, p) in files {
            // Decoded, then held as the upload's texels.
            let bytes = file_bytes(p).saturating_mul(2);
            ledger.host("environment", format!("environment.{key}"), bytes);
        }
    }
    // The built-in meshes' subdivision over all objects, before any is made: first the
    // scene's triangle limit, then their bytes in the ledger.
    let mut total = SubdividedTotal::default();
    for (i, o) in scene.objects.iter().enumerate() {
        if let (scene::Shape::Builtin(kind), n) = (&o.shape, o.subdivide) {
            if n > 1 {
                let t = scene::builtin(*kind).triangle_count();
                total.add(scene, i, t.saturating_mul((n as usize).pow(2)))?;
            }
        }
    }
    for (i, o) in scene.objects.iter().enumerate() {
        if let (scene::Shape::Builtin(kind), n) = (&o.shape, o.subdivide) {
            if n > 1 {
                let t = scene::builtin(*kind).triangle_count();
                let t = (t as u64).saturating_mul(u64::from(n).pow(2));
                ledger.host(
                    "meshes",
                    format!("objects[{i}].subdivide"),
                    t.saturating_mul(crate::budget::SUBDIVIDED_TRIANGLE_BYTES),
                );
            }
        }
    }
    for i in 0..scene.overlays.len() {
        ledger.host(
            "overlays",
            format!("overlays[{i}]"),
            crate::budget::OVERLAY_HOST_BYTES,
        );
    }
    host_check(scene, &ledger)?;
    Ok(ledger)
}

/// Whether scene texture `t` is kept as a full-precision height map
/// ([`TextureData::to_height`]): a material's bump height that no material also reads as a
/// colour or normal map (then it keeps its 8-bit texels).
fn is_height_map(scene: &Scene, t: usize) -> bool {
    let height = scene
        .materials
        .iter()
        .any(|m| m.bump.as_ref().is_some_and(|b| b.height == t));
    let other = scene
        .materials
        .iter()
        .any(|m| m.texture == Some(t) || m.normal_map == Some(t));
    height && !other
}

/// For each scene texture, the first entry whose texels are the same (itself when none
/// before is): the same source, `color_space`, `channel` and `mipmaps`, and the same use as a
/// height map. Only the first of each is held ([`Assets::texture`]).
fn shared_textures(scene: &Scene) -> Vec<usize> {
    let same = |a: usize, b: usize| {
        let (x, y) = (&scene.textures[a], &scene.textures[b]);
        x.source == y.source
            && x.color_space == y.color_space
            && x.channel == y.channel
            && x.mipmaps == y.mipmaps
            && is_height_map(scene, a) == is_height_map(scene, b)
    };
    let mut first: Vec<usize> = Vec::with_capacity(scene.textures.len());
    for t in 0..scene.textures.len() {
        let f = (0..t).find(|&u| first[u] == u && same(u, t)).unwrap_or(t);
        first.push(f);
    }
    first
}

pub fn load(scene: &Scene) -> Result<Assets> {
    let mut ledger = plan(scene)?;
    let shared = shared_textures(scene);
    // An image that does not load names the scene key that named it. Each source is decoded
    // once however many entries name it (16 entries naming one 8192x8192 PNG decoded it 16
    // times); the entries that read it differently (channel, mipmaps) are made from that
    // decode. Decoded in parallel; the first failure in the scene's order is the one reported.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for t in (0..scene.textures.len()).filter(|&t| shared[t] == t) {
        let key = decode_key(&scene.textures[t]);
        match groups
            .iter_mut()
            .find(|g| decode_key(&scene.textures[g[0]]) == key)
        {
            Some(g) => g.push(t),
            None => groups.push(vec![t]),
        }
    }
    let key_of = |t: usize, what: &str| match (what, &scene.textures[t].source) {
        ("path", scene::TextureSource::Path(_)) => format!("textures[{t}].path"),
        ("path", _) => format!("textures[{t}]"),
        (what, _) => format!("textures[{t}].{what}"),
    };
    let made: Vec<Vec<(usize, Result<TextureData>)>> = groups
        .par_iter()
        .map(|g| match decode_texture(&scene.textures[g[0]]) {
            Err(e) => {
                let e = scene.error_at(&key_of(g[0], "path"), e);
                vec![(g[0], Err(anyhow::Error::from(e)))]
            }
            Ok(decoded) => {
                let mut decoded = Some(decoded);
                g.iter()
                    .enumerate()
                    .map(|(k, &t)| {
                        // The last entry of the source takes the decode itself (no copy).
                        let data = if k + 1 == g.len() {
                            decoded.take().expect("taken by the last entry only")
                        } else {
                            decoded.clone().expect("taken by the last entry only")
                        };
                        let st = &scene.textures[t];
                        let r = finish_texture(st, data)
                            .map(|d| {
                                if is_height_map(scene, t) {
                                    d.to_height()
                                } else {
                                    d
                                }
                            })
                            .map_err(|(what, e)| scene.error_at(&key_of(t, what), e).into());
                        (t, r)
                    })
                    .collect()
            }
        })
        .collect();
    let mut made: Vec<(usize, Result<TextureData>)> = made.into_iter().flatten().collect();
    made.sort_by_key(|(t, _)| *t);
    let mut held: Vec<Option<TextureData>> = (0..scene.textures.len()).map(|_| None).collect();
    for (t, r) in made {
        held[t] = Some(r?);
    }
    // An entry the same as one before holds its size and format only (no texels).
    let mut textures: Vec<TextureData> = Vec::with_capacity(scene.textures.len());
    for (t, &f) in shared.iter().enumerate() {
        let data = match held[t].take() {
            Some(d) => d,
            None => {
                let d: &TextureData = &textures[f];
                TextureData {
                    width: d.width,
                    height: d.height,
                    format: d.format,
                    bytes: Vec::new(),
                    sanitized: 0,
                    mips: vec![Vec::new(); d.mips.len()],
                }
            }
        };
        textures.push(data);
    }
    let mut meshes = Vec::new();
    let mut gltf = Vec::new();
    let mut total = SubdividedTotal {
        ledger: std::mem::take(&mut ledger),
        ..SubdividedTotal::default()
    };
    let mut generated_tangents = 0;
    for (i, o) in scene.objects.iter().enumerate() {
        match &o.shape {
            scene::Shape::Builtin(kind) => meshes.push(MeshData::from_mesh(&*subdivided(
                scene,
                i,
                &scene::builtin(*kind),
                &mut total,
            )?)),
            scene::Shape::Gltf(_) => {
                // The file's images are held to what the run has left of the host's budget,
                // from their headers, before any is decoded.
                let left = total.ledger.host_left(&crate::budget::Pools::host_only());
                let model = scene
                    .load_gltf_within(i, left)
                    .map_err(|e| crate::InputError(e.to_string()))?;
                generated_tangents += model.generated_tangents;
                let first = textures.len();
                let count = model.images.len();
                let image = |img: &scene::GltfImage, bytes: Vec<u8>, format| TextureData {
                    width: img.width,
                    height: img.height,
                    format,
                    bytes,
                    sanitized: 0,
                    mips: Vec::new(),
                };
                // Normal maps hold vectors, not colours: a UNORM copy of each image one uses,
                // so the sampler does not sRGB-decode it; the copies follow the file's images.
                let mut linear: Vec<Option<usize>> = vec![None; count];
                let mut copies = Vec::new();
                for p in &model.primitives {
                    let Some(n) = p
                        .material
                        .normal_texture
                        .as_ref()
                        .filter(|n| n.tex_coord == 0)
                    else {
                        continue;
                    };
                    if linear[n.image].is_none() {
                        linear[n.image] = Some(first + count + copies.len());
                        let img = &model.images[n.image];
                        copies.push(image(img, img.rgba8.clone(), vk::Format::R8G8B8A8_UNORM));
                    }
                }
                let scene::GltfModel {
                    primitives, images, ..
                } = model;
                // The file's images move in (no copy).
                textures.extend(images.into_iter().map(|mut img| {
                    let bytes = std::mem::take(&mut img.rgba8);
                    image(&img, bytes, vk::Format::R8G8B8A8_SRGB)
                }));
                textures.extend(copies);
                let held: usize = textures[first..].iter().map(|t| t.bytes.len()).sum();
                total
                    .ledger
                    .host("textures", format!("objects[{i}].gltf"), held as u64);
                host_check(scene, &total.ledger)?;
                // A texture's sampler as a filter (wrap_s) and its wrap_t.
                let sampler = |t: Option<&scene::GltfTextureRef>| {
                    let filter = t.map_or_else(scene::Filter::default, |t| scene::Filter {
                        mag: t.sampler.mag,
                        min: t.sampler.min,
                        mip: t.sampler.mip,
                        anisotropy: 1,
                        wrap: t.sampler.wrap_s,
                        footprint: 0,
                    });
                    (
                        filter,
                        t.map_or(scene::WrapMode::Repeat, |t| t.sampler.wrap_t),
                    )
                };
                // The model's meshes become upload data one at a time, each freed once built.
                for p in primitives {
                    let t = p.material.base_color_texture.as_ref();
                    let (filter, wrap_t) = sampler(t);
                    let (normal_filter, normal_wrap_t) =
                        sampler(p.material.normal_texture.as_ref());
                    gltf.push(GltfDraw {
                        object: i,
                        mesh: if scene.objects[i].subdivide <= 1 {
                            MeshData::from_owned(p.mesh)
                        } else {
                            MeshData::from_mesh(&*subdivided(scene, i, &p.mesh, &mut total)?)
                        },
                        color: p.material.base_color_factor,
                        texture: t.map(|t| first + t.image),
                        normal: p
                            .material
                            .normal_texture
                            .as_ref()
                            .filter(|n| n.tex_coord == 0)
                            .and_then(|n| linear[n.image]),
                        filter,
                        wrap_t,
                        normal_filter,
                        normal_wrap_t,
                        material: p.material.clone(),
                    });
                }
                meshes.push(MeshData {
                    vertices: Vec::new(),
                    indices: Vec::new(),
                });
            }
        }
    }
    let environment = crate::envmap::load(scene)?;
    let ledger = total.ledger;
    Ok(Assets {
        ledger,
        textures,
        meshes,
        gltf,
        environment,
        generated_tangents,
        shared,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The subdivision limit bounds what `subdivide` makes, not what a file holds: a mesh over
    /// it at level 1 is used as it is (a 10^7-triangle glTF was refused), at level 2 refused.
    #[test]
    fn the_subdivision_limit_applies_to_subdivided_meshes_only() {
        let text = "[[objects]]\nmesh = \"plane\"\n";
        let mut scene = scene::parse_str(text, std::path::Path::new("s.toml")).unwrap();
        let triangles = scene::subdivide::MAX_SUBDIVIDED_TRIANGLES + 1;
        let mesh = scene::Mesh {
            positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: vec![[0.0; 2]; 3],
            tangents: vec![[1.0, 0.0, 0.0, 1.0]; 3],
            indices: [0, 1, 2].repeat(triangles),
        };
        let same = subdivided(&scene, 0, &mesh, &mut SubdividedTotal::default()).unwrap();
        assert!(matches!(same, std::borrow::Cow::Borrowed(_)));
        scene.objects[0].subdivide = 2;
        let e = subdivided(&scene, 0, &mesh, &mut SubdividedTotal::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("objects[0].subdivide"), "{e}");
    }

    /// The plan counts a source's decode once and each entry that reads it differently once
    /// more (an entry the same as one before not at all), the subdivided built-in meshes, the
    /// overlays' passes; and names the key of the part that takes most.
    #[test]
    fn the_plan_writes_the_scenes_host_memory_into_the_ledger() {
        let checker = "procedural = { kind = \"checker\", size = 64, cells = 4 }";
        let text = format!(
            "[[textures]]\nname = \"a\"\n{checker}\n\n[[textures]]\nname = \"b\"\n{checker}\nchannel = \"r\"\n\n\
             [[textures]]\nname = \"c\"\n{checker}\n\n\
             [[objects]]\nmesh = \"cube\"\nsubdivide = 3\n\n\
             [[overlays]]\nimage = \"a\"\n\n[[overlays]]\nimage = \"a\"\n"
        );
        let scene = scene::parse_str(&text, std::path::Path::new("s.toml")).unwrap();
        let l = plan(&scene).unwrap();
        let host = |key: &str| {
            l.entries
                .iter()
                .find(|e| e.key == key)
                .map(|e| (e.part, e.host, e.device))
        };
        let one = 64 * 64 * 20;
        assert_eq!(
            host("textures[0].procedural.size"),
            Some(("textures", 2 * one, 0))
        );
        assert_eq!(
            host("textures[1].procedural.size"),
            Some(("textures", one, 0))
        );
        assert_eq!(host("textures[2].procedural.size"), None);
        let cube = scene::builtin(scene::MeshKind::Cube).triangle_count() as u64;
        assert_eq!(
            host("objects[0].subdivide"),
            Some((
                "meshes",
                cube * 9 * crate::budget::SUBDIVIDED_TRIANGLE_BYTES,
                0
            ))
        );
        let overlay = crate::budget::OVERLAY_HOST_BYTES;
        assert_eq!(host("overlays[1]"), Some(("overlays", overlay, 0)));
        assert_eq!(l.host_total(), 3 * one + cube * 9 * 120 + 2 * overlay);
        assert_eq!(l.largest(|e| e.host).0, "overlays");
    }

    #[test]
    fn height_maps_keep_what_the_sampler_returned_in_f32() {
        let img = image_io::Rgba8 {
            width: 3,
            height: 1,
            pixels: vec![[0, 9, 9, 9], [128, 0, 0, 0], [255, 1, 2, 3]],
        };
        let read = |t: &TextureData| -> Vec<f32> {
            assert_eq!(t.format, vk::Format::R32_SFLOAT);
            t.bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        };
        let unorm = TextureData::from_rgba8(&img, false).to_height();
        assert_eq!(read(&unorm), vec![0.0, 128.0 / 255.0, 1.0]);
        let srgb = TextureData::from_rgba8(&img, true).to_height();
        let want = [0.0, ((128.0 / 255.0 + 0.055) / 1.055f64).powf(2.4), 1.0];
        for (g, w) in read(&srgb).iter().zip(want) {
            assert!((*g as f64 - w).abs() < 1e-6, "{g} vs {w}");
        }
        let f = image_io::Rgba32f {
            width: 1,
            height: 1,
            pixels: vec![[0.3, 0.0, 0.0, 1.0]],
        };
        let half = TextureData::from_rgba32f(&f).to_height();
        assert_eq!(read(&half), vec![half::f16::from_f32(0.3).to_f32()]);
    }
}
