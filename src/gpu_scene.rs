//! The scene as every pass that draws objects sees it, built once per prepared scene: the
//! materials (uniforms, textures, samplers), the draw items (object, mesh, material, blend,
//! logic op) and, on the GPU, each item's mesh uploaded once. The main pass, each mirror
//! face, the accumulation samples, the logic ops and OIT are filters over the same list.

use crate::assets::Vertex;
use crate::assets::{Assets, MeshData};
use crate::camera::View;
use crate::envmap::EnvLayout;
use crate::features::Features;
use crate::graph::ImageId;
use crate::scene::{self, Scene};
use crate::shading::{address_mode, material_uniforms, sampler_info, MaterialUniforms};
pub use crate::visibility::BackFaces;
use crate::vk::{Buffer, Gpu};
use anyhow::Result;
use ash::vk;
use glam::Vec3;

/// A material as the passes draw it.
#[derive(Clone)]
pub struct ShadeMaterial {
    /// Its uniforms as the main view reads them.
    pub uniforms: MaterialUniforms,
    /// Its reflection inside a mirror's pre-pass, where a mirror shows the environment (one
    /// bounce); the main view reads a mirror's own pre-pass instead.
    pub pre_pass_reflection: [f32; 4],
    /// The base texture; None samples the 1x1 white texture.
    pub texture: Option<ImageId>,
    pub sampler: vk::SamplerCreateInfo<'static>,
    /// The bump's height map and the normal map; None binds the base (or white) texture, unused.
    pub height: Option<ImageId>,
    pub normal: Option<ImageId>,
    /// The height and normal maps' own samplers (a scene material's filter samples all its
    /// textures; a glTF file gives each texture its own).
    pub height_sampler: vk::SamplerCreateInfo<'static>,
    pub normal_sampler: vk::SamplerCreateInfo<'static>,
    /// `filter.footprint`: the most taps of the shader's footprint lookups (0: the sampler's
    /// own lookups). A specialization of the shader, not a uniform.
    pub footprint: u32,
}

/// Where an item's vertices come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MeshSource {
    /// `Assets::meshes[object]`, a built-in shape.
    Builtin,
    /// `Assets::gltf[k]`, one glTF primitive.
    Gltf(usize),
}

/// One thing to draw: a built-in object, or one primitive of a glTF object.
#[derive(Clone, Debug)]
pub struct DrawItem {
    /// The scene object (its transform and motion apply; a mirror pass skips its own).
    pub object: usize,
    pub source: MeshSource,
    /// Index into [`DrawList::materials`].
    pub material: usize,
    /// How a translucent item blends (a translucent scene material, or glTF BLEND); None opaque.
    pub blend: Option<scene::Blend>,
    /// A logic-op material's op: drawn onto the stored bits by the logic-op pass only.
    pub logic_op: Option<vk::LogicOp>,
    /// The view depth, from the scene's camera, of the point translucent items sort by (the
    /// object's centre, or a glTF primitive's own bounding-box centre).
    pub view_z: f32,
    /// That point in object space (opaque items draw nearest first from each pass's eye).
    pub centre: Vec3,
    pub back_faces: BackFaces,
}

/// The scene's materials and draw items, decided once (no GPU objects).
pub struct DrawList {
    pub materials: Vec<ShadeMaterial>,
    pub items: Vec<DrawItem>,
}

impl DrawList {
    /// `textures[t]`: the frame's image of texture `t` (None where nothing samples it);
    /// `mirrored_materials`: the materials of objects that have a mirror pre-pass.
    pub fn new(
        scene: &Scene,
        assets: &Assets,
        features: &Features,
        textures: &[Option<ImageId>],
        mirrored_materials: &[usize],
    ) -> Self {
        let aniso = features.anisotropy;
        let mut materials: Vec<ShadeMaterial> = scene
            .materials
            .iter()
            .enumerate()
            .map(|(mi, m)| {
                let own = crate::envmap::material_reflection(scene, m);
                ShadeMaterial {
                    uniforms: MaterialUniforms {
                        // A mirror reads its own pre-pass (its draw's set 2 holds a curved
                        // mirror's cube, or a flat mirror's image and the flag that reads it).
                        reflection: if mirrored_materials.contains(&mi) {
                            [m.reflectivity, EnvLayout::Cube.code() as f32, 0.0, 0.0]
                        } else {
                            own
                        },
                        ..material_uniforms(m)
                    },
                    pre_pass_reflection: own,
                    texture: m.texture.and_then(|t| textures[t]),
                    sampler: sampler_info(&m.filter, aniso),
                    height: m.bump.as_ref().and_then(|b| textures[b.height]),
                    normal: m.normal_map.and_then(|t| textures[t]),
                    height_sampler: sampler_info(&m.filter, aniso),
                    normal_sampler: sampler_info(&m.filter, aniso),
                    footprint: m.filter.footprint,
                }
            })
            .collect();
        let default_material = features.default_material.then(|| {
            // Objects without a material: plain white Phong.
            let fallback = scene::Material::default();
            materials.push(ShadeMaterial {
                uniforms: material_uniforms(&fallback),
                pre_pass_reflection: [0.0; 4],
                texture: None,
                sampler: sampler_info(&fallback.filter, aniso),
                height: None,
                normal: None,
                height_sampler: sampler_info(&fallback.filter, aniso),
                normal_sampler: sampler_info(&fallback.filter, aniso),
                footprint: 0,
            });
            materials.len() - 1
        });
        let camera = View::camera(scene).view;
        let view_z = |object: usize, centre: Vec3| {
            let model = scene.objects[object].model_matrix(0.0);
            (camera * model).transform_point3(centre).z
        };
        let mut items = Vec::new();
        for (i, m) in assets.meshes.iter().enumerate() {
            if m.indices.is_empty() {
                continue;
            }
            let o = &scene.objects[i];
            let sm = o.material.map(|m| &scene.materials[m]);
            items.push(DrawItem {
                object: i,
                source: MeshSource::Builtin,
                material: o
                    .material
                    .or(default_material)
                    .expect("a default material where an object has none"),
                blend: sm.filter(|m| m.is_translucent()).map(|m| m.blend),
                logic_op: sm
                    .and_then(|m| m.logic_op)
                    .map(|op| vk::LogicOp::from_raw(op as i32)),
                view_z: view_z(i, Vec3::ZERO),
                centre: Vec3::ZERO,
                back_faces: BackFaces::of_builtin(&o.shape, sm.is_some_and(|m| m.is_translucent())),
            });
        }
        for (k, g) in assets.gltf.iter().enumerate() {
            let o = &scene.objects[g.object];
            let (material, blend) = match o.material {
                Some(m) => {
                    let sm = &scene.materials[m];
                    (m, Some(sm.blend).filter(|_| sm.is_translucent()))
                }
                None => {
                    let (m, blend) = gltf_material(g, textures, aniso);
                    materials.push(m);
                    (materials.len() - 1, blend)
                }
            };
            let logic_op = o
                .material
                .and_then(|m| scene.materials[m].logic_op)
                .map(|op| vk::LogicOp::from_raw(op as i32));
            items.push(DrawItem {
                object: g.object,
                source: MeshSource::Gltf(k),
                material,
                blend,
                logic_op,
                // One object holds many primitives: each sorts by its own centre.
                view_z: view_z(g.object, bounds_centre(&g.mesh)),
                centre: bounds_centre(&g.mesh),
                back_faces: if g.material.double_sided || blend.is_some() {
                    BackFaces::Shown
                } else {
                    BackFaces::Culled
                },
            });
        }
        if features.options.show_uv || features.options.show_st {
            let show = if features.options.show_st { 2.0 } else { 1.0 };
            for m in &mut materials {
                m.uniforms.surface[3] = show;
            }
        }
        DrawList { materials, items }
    }
}

/// A glTF primitive's own material: the file's base colour, sampler, normal texture and
/// alpha mode; and its blending when BLEND.
fn gltf_material(
    g: &crate::assets::GltfDraw,
    textures: &[Option<ImageId>],
    aniso: bool,
) -> (ShadeMaterial, Option<scene::Blend>) {
    let fallback = scene::Material::default();
    let mut sampler = sampler_info(&g.filter, aniso);
    sampler.address_mode_v = address_mode(g.wrap_t);
    let mut normal_sampler = sampler_info(&g.normal_filter, aniso);
    normal_sampler.address_mode_v = address_mode(g.normal_wrap_t);
    let normal = g.normal.and_then(|t| textures[t]);
    let mut uniforms = MaterialUniforms {
        color: g.color,
        ..material_uniforms(&fallback)
    };
    uniforms.flags[2] = u32::from(normal.is_some());
    uniforms.surface[1] = g.material.normal_scale;
    let (alpha, blend) = match g.material.alpha_mode {
        scene::AlphaMode::Opaque => ([1.0, 0.0, 0.0, 0.0], None),
        scene::AlphaMode::Mask(cutoff) => ([2.0, cutoff, 0.0, 0.0], None),
        scene::AlphaMode::Blend => ([0.0; 4], Some(scene::Blend::ALPHA)),
    };
    uniforms.alpha = alpha;
    let m = ShadeMaterial {
        uniforms,
        pre_pass_reflection: [0.0; 4],
        texture: g.texture.and_then(|t| textures[t]),
        sampler,
        height: None,
        normal,
        height_sampler: sampler,
        normal_sampler,
        footprint: 0,
    };
    (m, blend)
}

/// The centre of a mesh's bounding box (zero for an empty one).
fn bounds_centre(m: &MeshData) -> Vec3 {
    let mut it = m.vertices.iter().map(|v| Vec3::from(v.position));
    let Some(first) = it.next() else {
        return Vec3::ZERO;
    };
    let (lo, hi) = it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
    (lo + hi) * 0.5
}

/// A mesh in GPU buffers.
pub struct GpuMesh {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
}

/// What a draw binds of a [`GpuMesh`] (the scene owns the buffers).
#[derive(Clone, Copy, Debug)]
pub struct MeshRef {
    pub vertices: vk::Buffer,
    pub indices: vk::Buffer,
    pub index_count: u32,
}

impl GpuMesh {
    pub fn new(gpu: &Gpu, vertices: &[Vertex], indices: &[u32], name: &str) -> Result<Self> {
        let v = gpu.upload_buffer(
            bytemuck::cast_slice(vertices),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            &format!("{name} vertices"),
        )?;
        // On a failure the vertex buffer is released as it drops.
        let i = gpu.upload_buffer(
            bytemuck::cast_slice(indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
            &format!("{name} indices"),
        )?;
        Ok(GpuMesh {
            vertices: v,
            indices: i,
            index_count: indices.len() as u32,
        })
    }

    pub fn handle(&self) -> MeshRef {
        MeshRef {
            vertices: self.vertices.handle,
            indices: self.indices.handle,
            index_count: self.index_count,
        }
    }
}

/// The draw list with each item's mesh uploaded once, shared by every pass that draws.
pub struct GpuScene {
    pub draws: DrawList,
    /// `meshes[k]` holds `draws.items[k]`'s vertices.
    pub meshes: Vec<GpuMesh>,
}

impl GpuScene {
    pub fn upload(gpu: &Gpu, assets: &Assets, draws: DrawList) -> Result<Self> {
        let mut scene = GpuScene {
            draws,
            meshes: Vec::new(),
        };
        for item in &scene.draws.items {
            let mesh = match item.source {
                MeshSource::Builtin => &assets.meshes[item.object],
                MeshSource::Gltf(k) => &assets.gltf[k].mesh,
            };
            let name = format!("object {}", item.object);
            // On a failure the meshes made before are released as `scene` drops.
            scene
                .meshes
                .push(GpuMesh::new(gpu, &mesh.vertices, &mesh.indices, &name)?);
        }
        Ok(scene)
    }
}
