//! A scene prepared on a device: the compiled plan, its images and its passes, ready to run
//! once (a render) or many times (a benchmark).

use crate::assets::{self, Assets, TextureData};
use crate::frame::{self, FrameLayout, Role};
use crate::graph::execute::{Executor, FrameStats, Pass};
use crate::graph::{self, Plan};
use crate::image_io::Rgba32f;
use crate::passes::encode::EncodePass;
use crate::passes::mipfallback;
use crate::passes::mipgen::{can_blit_linear, MipPass};
use crate::passes::output::{readback_buffer, OutputPass};
use crate::passes::overlay::OverlayPass;
use crate::passes::shade::{self, ShadeMaterial, ShadePass, ShadeSetup};
use crate::passes::upload::UploadPass;
use crate::scene::{self, Scene};
use crate::vk::{Buffer, Gpu};
use crate::InputError;
use anyhow::{Context as _, Result};
use ash::vk;
use glam::{Mat4, Vec3};
use std::time::Instant;

pub struct Renderer<'g> {
    gpu: &'g Gpu,
    pub layout: FrameLayout,
    pub plan: Plan,
    /// Time `graph::compile` took for this frame, in microseconds.
    pub compile_us: f64,
    exec: Option<Executor>,
    passes: Vec<Box<dyn Pass>>,
    readback: Option<Buffer>,
}

/// The camera's view and reversed-Z projection (near maps to depth 1, far to 0).
pub fn camera_matrices(scene: &Scene) -> (Mat4, Mat4) {
    let c = &scene.camera;
    let view = Mat4::look_at_rh(
        Vec3::from(c.position),
        Vec3::from(c.look_at),
        Vec3::from(c.up),
    );
    let aspect = scene.output.width as f32 / scene.output.height as f32;
    // glam's perspective_rh maps z_near to 0 and z_far to 1: swapping them reverses Z.
    let proj = Mat4::perspective_rh(c.fov_y.to_radians(), aspect, c.far, c.near);
    (view, proj)
}

fn frame_uniforms(scene: &Scene) -> Result<shade::FrameUniforms> {
    let (view, proj) = camera_matrices(scene);
    let mut u = shade::FrameUniforms {
        view_proj: (proj * view).to_cols_array_2d(),
        view: view.to_cols_array_2d(),
        camera_pos: [
            scene.camera.position[0],
            scene.camera.position[1],
            scene.camera.position[2],
            1.0,
        ],
        ambient: [
            scene.ambient.color[0],
            scene.ambient.color[1],
            scene.ambient.color[2],
            0.0,
        ],
        ..Default::default()
    };
    if scene.lights.len() > shade::MAX_LIGHTS {
        return Err(InputError(format!(
            "{}: lights: at most {} lights are supported, the scene has {}",
            scene.path.display(),
            shade::MAX_LIGHTS,
            scene.lights.len()
        ))
        .into());
    }
    for (i, l) in scene.lights.iter().enumerate() {
        let c = l.color.map(|c| c * l.intensity);
        let position = match l.kind {
            scene::LightKind::Directional { direction } => {
                let d = Vec3::from(direction).normalize();
                [d.x, d.y, d.z, 0.0]
            }
            scene::LightKind::Point { position } => [position[0], position[1], position[2], 1.0],
        };
        u.lights[i] = shade::LightUniform {
            position,
            color: [c[0], c[1], c[2], 0.0],
        };
    }
    u.counts[0] = scene.lights.len() as u32;
    if let Some(f) = &scene.fog {
        let mode = match f.mode {
            scene::FogMode::Linear => 1.0,
            scene::FogMode::Exp => 2.0,
            scene::FogMode::Exp2 => 3.0,
        };
        let distance = match f.distance {
            scene::FogDistance::Radial => 0.0,
            scene::FogDistance::Depth => 1.0,
        };
        u.fog_color = [f.color[0], f.color[1], f.color[2], mode];
        u.fog_params = [f.density, f.start, f.end, distance];
    }
    Ok(u)
}

/// Each accumulation sample's frame uniforms and object matrices.
fn sample_data(scene: &Scene, draws: &[shade::Draw]) -> Result<shade::SampleData> {
    let base = frame_uniforms(scene)?;
    let cams = camera_matrices(scene);
    let jitter = crate::accum::Jitter::of(scene);
    let mut frames = Vec::new();
    let mut pushes = Vec::new();
    for s in crate::accum::scene_samples(scene) {
        let c = crate::accum::camera_sample(scene, cams, jitter, &s);
        let mut u = base;
        if jitter.lens || jitter.pixel {
            u.view_proj = c.view_proj().to_cols_array_2d();
            u.view = c.view.to_cols_array_2d();
            u.camera_pos = [c.eye.x, c.eye.y, c.eye.z, 1.0];
        }
        frames.push(u);
        pushes.push(
            draws
                .iter()
                .map(|d| {
                    let o = &scene.objects[d.object];
                    shade::ObjectPush {
                        model: o.model_matrix(c.time).to_cols_array_2d(),
                        normal_matrix: Mat4::from_mat3(o.normal_matrix(c.time)).to_cols_array_2d(),
                    }
                })
                .collect(),
        );
    }
    let bg = scene.output.background;
    Ok(shade::SampleData {
        frames,
        pushes,
        background: [bg[0], bg[1], bg[2], 1.0],
        env_background: None,
        pingpong: false,
    })
}

fn address_mode(w: scene::WrapMode) -> vk::SamplerAddressMode {
    match w {
        scene::WrapMode::Repeat => vk::SamplerAddressMode::REPEAT,
        scene::WrapMode::Mirror => vk::SamplerAddressMode::MIRRORED_REPEAT,
        scene::WrapMode::Clamp => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    }
}

fn filter(f: scene::FilterMode) -> vk::Filter {
    match f {
        scene::FilterMode::Nearest => vk::Filter::NEAREST,
        scene::FilterMode::Linear => vk::Filter::LINEAR,
    }
}

/// The sampler for a material's filter: exactly Vulkan's semantics. `mip = "none"` is
/// maxLod 0.25 with nearest mip selection, the spec's way to sample level 0 only while still
/// choosing between the magnification and minification filters by the LOD.
pub fn sampler_info(f: &scene::Filter, gpu_anisotropy: bool) -> vk::SamplerCreateInfo<'static> {
    let wrap = address_mode(f.wrap);
    let (mipmap_mode, max_lod) = match f.mip {
        scene::MipFilter::None => (vk::SamplerMipmapMode::NEAREST, 0.25),
        scene::MipFilter::Nearest => (vk::SamplerMipmapMode::NEAREST, vk::LOD_CLAMP_NONE),
        scene::MipFilter::Linear => (vk::SamplerMipmapMode::LINEAR, vk::LOD_CLAMP_NONE),
    };
    vk::SamplerCreateInfo::default()
        .mag_filter(filter(f.mag))
        .min_filter(filter(f.min))
        .mipmap_mode(mipmap_mode)
        .address_mode_u(wrap)
        .address_mode_v(wrap)
        .address_mode_w(wrap)
        .min_lod(0.0)
        .max_lod(max_lod)
        .anisotropy_enable(gpu_anisotropy && f.anisotropy > 1)
        .max_anisotropy(f.anisotropy as f32)
}

fn material_uniforms(m: &scene::Material) -> shade::MaterialUniforms {
    let mapping = match m.mapping {
        scene::Mapping::Uv => 0.0,
        scene::Mapping::Planar => 1.0,
        scene::Mapping::Cylindrical => 2.0,
        scene::Mapping::Spherical => 3.0,
        scene::Mapping::Box => 4.0,
    };
    let affine = if m.interpolation == scene::Interpolation::Affine {
        1.0
    } else {
        0.0
    };
    shade::MaterialUniforms {
        color: [m.color[0], m.color[1], m.color[2], m.opacity],
        specular: [m.specular[0], m.specular[1], m.specular[2], m.shininess],
        mapping: [m.mapping_scale[0], m.mapping_scale[1], mapping, affine],
        flags: [
            u32::from(m.shading == scene::Shading::Unlit),
            u32::from(m.bump.is_some()),
            u32::from(m.normal_map.is_some()),
            u32::from(m.logic_op.is_some()),
        ],
        surface: [m.bump.as_ref().map_or(0.0, |b| b.scale), 1.0, 0.0, 0.0],
        reflection: [0.0; 4],
        alpha: [0.0; 4],
    }
}

/// The centre of a mesh's bounding box (zero for an empty one).
fn bounds_centre(m: &assets::MeshData) -> Vec3 {
    let mut it = m.vertices.iter().map(|v| Vec3::from(v.position));
    let Some(first) = it.next() else {
        return Vec3::ZERO;
    };
    let (lo, hi) = it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
    (lo + hi) * 0.5
}

/// Opaque draws first in scene order, then the translucent ones back to front by the view
/// depth of their object's centre (`view_z[mesh]`, more negative is farther). The sort is
/// stable: layers at equal depth keep scene order, so a tie resolves the same every run.
pub fn translucent_order(draws: Vec<shade::Draw>, view_z: &[f32]) -> Vec<shade::Draw> {
    let (opaque, mut translucent): (Vec<_>, Vec<_>) =
        draws.into_iter().partition(|d| d.pipeline == 0);
    translucent.sort_by(|a, b| view_z[a.mesh].total_cmp(&view_z[b.mesh]));
    opaque.into_iter().chain(translucent).collect()
}

fn blend_factor(f: scene::BlendFactor) -> vk::BlendFactor {
    use scene::BlendFactor as F;
    match f {
        F::Zero => vk::BlendFactor::ZERO,
        F::One => vk::BlendFactor::ONE,
        F::SrcColor => vk::BlendFactor::SRC_COLOR,
        F::OneMinusSrcColor => vk::BlendFactor::ONE_MINUS_SRC_COLOR,
        F::DstColor => vk::BlendFactor::DST_COLOR,
        F::OneMinusDstColor => vk::BlendFactor::ONE_MINUS_DST_COLOR,
        F::SrcAlpha => vk::BlendFactor::SRC_ALPHA,
        F::OneMinusSrcAlpha => vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
        F::DstAlpha => vk::BlendFactor::DST_ALPHA,
        F::OneMinusDstAlpha => vk::BlendFactor::ONE_MINUS_DST_ALPHA,
    }
}

/// The scene's blending equation as the pipeline's (colour and alpha alike).
pub fn blend_state(b: &scene::Blend) -> crate::vk::pipeline::BlendState {
    use scene::BlendOp as O;
    crate::vk::pipeline::BlendState {
        src: blend_factor(b.src),
        dst: blend_factor(b.dst),
        op: match b.op {
            O::Add => vk::BlendOp::ADD,
            O::Subtract => vk::BlendOp::SUBTRACT,
            O::ReverseSubtract => vk::BlendOp::REVERSE_SUBTRACT,
            O::Min => vk::BlendOp::MIN,
            O::Max => vk::BlendOp::MAX,
        },
    }
}

/// The material objects without one are drawn with: plain white Phong.
fn default_material() -> scene::Material {
    scene::Material::default()
}

/// View, projection and eye of face `face` of a mirror's pre-pass: a cube face from a curved
/// mirror's centre, or the camera mirrored in a flat mirror's plane (face 0).
fn mirror_matrices(scene: &Scene, mm: &frame::MirrorLayout, face: u32) -> (Mat4, Mat4, Vec3) {
    match &mm.flat {
        Some(v) => (v.view, v.proj, v.eye),
        None => {
            let eye = crate::envmap::object_centre(scene, mm.object);
            let (view, proj) =
                crate::envmap::cube_face_matrices(eye, face, scene.camera.near, scene.camera.far);
            (view, proj, eye)
        }
    }
}

/// Which of the passes that draw the scene's objects a [`ShadePass`] is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ShadeKind {
    /// The main pass: every object but the logic-op ones, into the colour image.
    Main,
    /// The main pass's objects, each accumulation sample added into the accumulation image.
    Accumulate,
    /// Face `face` of mirror `mirror`'s pre-pass: the scene without the mirror, from its centre.
    MirrorFace { mirror: usize, face: u32 },
    /// Flat mirror `mirror`'s pre-pass: the scene without the mirror, from the camera
    /// mirrored in its plane.
    FlatMirror { mirror: usize },
    /// Only the logic-op objects, onto the stored bits, depth-tested against the kept depth.
    LogicOps,
    /// Only the translucent objects, into the weighted blended OIT targets, depth-tested
    /// against the kept depth (the main pass then draws only opaque ones).
    Oit,
}

/// The index of `v` in `list`, appended when absent (one pipeline per distinct state).
fn index_of<T: PartialEq>(list: &mut Vec<T>, v: T) -> usize {
    list.iter().position(|x| *x == v).unwrap_or_else(|| {
        list.push(v);
        list.len() - 1
    })
}

impl<'g> Renderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene) -> Result<Self> {
        let assets = assets::load(scene)?;
        Self::with_assets(gpu, scene, &assets)
    }

    pub fn with_assets(gpu: &'g Gpu, scene: &Scene, assets: &Assets) -> Result<Self> {
        check_device(gpu, scene, assets)?;
        let blits = |f| !assets.force_mip_fallback && can_blit_linear(gpu.format_features(f));
        // Where RGBA32F does not blend, add passes sum the samples at the same precision.
        let pingpong = assets.force_accum_pingpong
            || !crate::passes::accumulate::can_blend(
                gpu.format_features(crate::passes::accumulate::ACCUM_FORMAT),
            );
        let layout = frame::describe_with(scene, assets, &blits, pingpong);
        let t0 = Instant::now();
        let plan = graph::compile(&layout.desc).context("compiling the frame graph")?;
        let compile_us = t0.elapsed().as_secs_f64() * 1e6;
        // Debug builds (every test) replay each plan against its declared accesses.
        if cfg!(debug_assertions) {
            if let Err(problems) = graph::check_hazards(&layout.desc, &plan) {
                anyhow::bail!(
                    "the frame graph's plan has hazards:\n{}",
                    problems.join("\n")
                );
            }
        }
        let mut r = Renderer {
            gpu,
            layout,
            plan,
            compile_us,
            exec: None,
            passes: Vec::new(),
            readback: None,
        };
        r.build_passes(scene, assets)?;
        r.exec = Some(Executor::new(gpu, &r.layout.desc, &r.plan)?);
        Ok(r)
    }

    fn build_passes(&mut self, scene: &Scene, assets: &Assets) -> Result<()> {
        let gpu = self.gpu;
        let desc = &self.layout.desc;
        let white = TextureData::white();
        let mut shared = None;
        for role in self.layout.roles.clone() {
            let pass: Box<dyn Pass> = match role {
                Role::Upload { image, texture } => {
                    let data = texture.map(|t| &assets.textures[t]).unwrap_or(&white);
                    let name = &desc.image(image).name;
                    Box::new(UploadPass::new(
                        gpu,
                        image,
                        1,
                        &data.bytes,
                        &format!("staging {name}"),
                    )?)
                }
                Role::Mip { image, level } => Box::new(MipPass { image, level }),
                Role::MipFallback { image, level } => {
                    // No linear blits: box-filtered levels built on the CPU, copied in.
                    let d = desc.image(image);
                    let t = self.layout.textures.iter().position(|t| *t == Some(image));
                    let data = &assets.textures[t.expect("a texture image")];
                    let chain = mipfallback::cpu_chain(
                        data.format,
                        data.width,
                        data.height,
                        level + 1,
                        &data.bytes,
                    )?;
                    Box::new(mipfallback::MipFallbackPass::new(
                        gpu,
                        image,
                        level,
                        &chain[level as usize - 1],
                        &format!("staging {} mip {level}", d.name),
                    )?)
                }
                Role::SampleDepth { sample } => {
                    if sample == 0 {
                        shared = Some(std::rc::Rc::new(self.shade_pass(
                            scene,
                            assets,
                            ShadeKind::Accumulate,
                        )?));
                    }
                    let shade = shared.clone().expect("sample 0 comes first");
                    Box::new(crate::passes::depth::DepthPass { shade, sample })
                }
                Role::Sample { sample } => {
                    let shade = shared.clone().expect("declared after its depth pass");
                    Box::new(crate::passes::accumulate::SamplePass { shade, sample })
                }
                Role::AccumAdd { previous, target } => {
                    let sample = self.layout.accum.expect("a sample image");
                    Box::new(crate::passes::accumulate::AddPass::new(
                        gpu, sample, previous, target,
                    )?)
                }
                Role::Resolve { sum } => {
                    let n = crate::accum::sample_count(scene);
                    Box::new(crate::passes::resolve::ResolvePass::new(
                        gpu,
                        sum,
                        self.layout.color,
                        desc.image(self.layout.color).format,
                        1.0 / n as f32,
                    )?)
                }
                Role::Env(r) => crate::envmap::build_pass(gpu, desc, &r, assets)?,
                Role::MirrorFace { mirror, face } => Box::new(self.shade_pass(
                    scene,
                    assets,
                    ShadeKind::MirrorFace { mirror, face },
                )?),
                Role::FlatMirror { mirror } => {
                    Box::new(self.shade_pass(scene, assets, ShadeKind::FlatMirror { mirror })?)
                }
                Role::Background => {
                    let (view, proj) = camera_matrices(scene);
                    Box::new(self.background_pass(self.layout.color, 0, proj * view)?)
                }
                Role::MirrorSky { mirror, face } => {
                    let mm = &self.layout.mirrors[mirror];
                    let (view, proj, _) = mirror_matrices(scene, mm, face);
                    let proj = mm.flat.map_or(proj, |v| v.ray_proj);
                    Box::new(self.background_pass(mm.color, face, proj * view)?)
                }
                Role::Shade => {
                    let mut p = self.shade_pass(scene, assets, ShadeKind::Main)?;
                    p.keep_depth = frame::has_logic_ops(scene) || self.layout.oit.is_some();
                    Box::new(p)
                }
                Role::LogicOps => Box::new(self.shade_pass(scene, assets, ShadeKind::LogicOps)?),
                Role::Oit => Box::new(self.shade_pass(scene, assets, ShadeKind::Oit)?),
                Role::OitComposite => {
                    let images = self.layout.oit.expect("OIT targets");
                    Box::new(crate::passes::oit::CompositePass::new(
                        gpu,
                        images,
                        self.layout.color,
                        desc.image(self.layout.color).format,
                    )?)
                }
                Role::Encode => {
                    let bits = self.layout.bits.expect("encode writes the bits image");
                    Box::new(EncodePass::new(gpu, self.layout.color, bits)?)
                }
                Role::Overlay { index, image } => {
                    let o = &scene.overlays[index];
                    let srgb = desc.image(image).format == vk::Format::R8G8B8A8_SRGB;
                    Box::new(OverlayPass::new(
                        gpu,
                        image,
                        self.layout.bits.expect("overlays write the bits image"),
                        o.at,
                        srgb,
                        vk::LogicOp::from_raw(o.op as i32),
                    )?)
                }
                Role::Output => {
                    let out = self.layout.bits.unwrap_or(self.layout.color);
                    let buffer = readback_buffer(gpu, desc, out)?;
                    let pass = OutputPass {
                        image: out,
                        buffer: buffer.handle,
                    };
                    self.readback = Some(buffer);
                    Box::new(pass)
                }
            };
            self.passes.push(pass);
        }
        Ok(())
    }

    /// The environment as the background of layer `layer` of `target`, seen through
    /// `view_proj`.
    fn background_pass(
        &self,
        target: graph::ImageId,
        layer: u32,
        view_proj: Mat4,
    ) -> Result<crate::passes::background::BackgroundPass> {
        let e = self
            .layout
            .env
            .as_ref()
            .expect("background without environment");
        let set = crate::passes::envset::EnvSet::new(self.gpu, e.images, e.uniforms)?;
        crate::passes::background::BackgroundPass::new(
            self.gpu,
            target,
            layer,
            self.layout.desc.image(target).format,
            set,
            view_proj.inverse().to_cols_array_2d(),
        )
    }

    /// A pass that draws the scene's objects; `kind` says which one (see [`ShadeKind`]).
    fn shade_pass(&self, scene: &Scene, assets: &Assets, kind: ShadeKind) -> Result<ShadePass> {
        let gpu = self.gpu;
        let mirror = match kind {
            ShadeKind::MirrorFace { mirror, face } => Some((&self.layout.mirrors[mirror], face)),
            ShadeKind::FlatMirror { mirror } => Some((&self.layout.mirrors[mirror], 0)),
            _ => None,
        };
        let logic = kind == ShadeKind::LogicOps;
        let has_pre_pass = |mi: usize| {
            self.layout
                .mirrors
                .iter()
                .any(|mm| scene.objects[mm.object].material == Some(mi))
        };
        let anisotropy = gpu.features.sampler_anisotropy == vk::TRUE;
        let mut materials: Vec<ShadeMaterial> = scene
            .materials
            .iter()
            .enumerate()
            .map(|(mi, m)| ShadeMaterial {
                uniforms: shade::MaterialUniforms {
                    // A mirror reads its own pre-pass (its draw's set 2 holds a curved mirror's
                    // cube, or a flat mirror's image and the flag that reads it); inside a
                    // pre-pass it shows the environment (one bounce).
                    reflection: if mirror.is_none() && has_pre_pass(mi) {
                        [
                            m.reflectivity,
                            crate::passes::envset::LAYOUT_CUBE as f32,
                            0.0,
                            0.0,
                        ]
                    } else {
                        crate::envmap::material_reflection(scene, m)
                    },
                    ..material_uniforms(m)
                },
                texture: m.texture.and_then(|t| self.layout.textures[t]),
                sampler: sampler_info(&m.filter, anisotropy),
                height: m.bump.as_ref().and_then(|b| self.layout.textures[b.height]),
                normal: m.normal_map.and_then(|t| self.layout.textures[t]),
            })
            .collect();
        let default_index = materials.len();
        let fallback = default_material();
        // Only where an object uses it: its descriptor needs the white texture.
        if scene
            .objects
            .iter()
            .any(|o| o.material.is_none() && matches!(o.shape, scene::Shape::Builtin(_)))
        {
            materials.push(ShadeMaterial {
                uniforms: material_uniforms(&fallback),
                texture: None,
                sampler: sampler_info(&fallback.filter, anisotropy),
                height: None,
                normal: None,
            });
        }
        let env_uniforms = self
            .layout
            .env
            .as_ref()
            .map(|e| e.uniforms)
            .unwrap_or_default();
        let (view, _) = camera_matrices(scene);
        let mut meshes = Vec::new();
        let mut draws = Vec::new();
        // Per mesh: the set 2 of a mirror (its own pre-pass image), and the view depth of its
        // object's centre (for sorting translucent draws).
        let mut draw_env = Vec::new();
        let mut view_z = Vec::new();
        let mut blends: Vec<scene::Blend> = Vec::new();
        let mut logic_ops: Vec<vk::LogicOp> = Vec::new();
        // Built-in shapes and glTF primitives alike: (object, vertices, indices, material, the
        // file's blend, the centre translucent draws sort by in object space).
        let mut items = Vec::new();
        for (i, m) in assets.meshes.iter().enumerate() {
            if !m.indices.is_empty() {
                let material = scene.objects[i].material.unwrap_or(default_index);
                items.push((i, m, material, None, Vec3::ZERO));
            }
        }
        for g in &assets.gltf {
            let (material, blend) = match scene.objects[g.object].material {
                Some(m) => (m, None),
                None => {
                    // The file's base colour, sampler, normal texture and alpha mode.
                    let mut sampler = sampler_info(&g.filter, anisotropy);
                    sampler.address_mode_v = address_mode(g.wrap_t);
                    let normal = g.normal.and_then(|t| self.layout.textures[t]);
                    let mut uniforms = shade::MaterialUniforms {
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
                    materials.push(ShadeMaterial {
                        uniforms,
                        texture: g.texture.and_then(|t| self.layout.textures[t]),
                        sampler,
                        height: None,
                        normal,
                    });
                    (materials.len() - 1, blend)
                }
            };
            // One object holds many primitives: each sorts by its own centre.
            let centre = bounds_centre(&g.mesh);
            items.push((g.object, &g.mesh, material, blend, centre));
        }
        for (i, mesh, material, file_blend, centre) in items {
            let o = &scene.objects[i];
            if mirror.is_some_and(|(mm, _)| mm.object == i) {
                continue;
            }
            let sm = o.material.map(|m| &scene.materials[m]);
            let op = sm.and_then(|m| m.logic_op);
            if op.is_some() != logic {
                continue; // logic-op objects are drawn by their own pass only
            }
            let blend = match sm {
                Some(m) => Some(m.blend).filter(|_| m.is_translucent()),
                None => file_blend,
            };
            // Weighted OIT: translucent draws belong to its pass alone, blended by its targets.
            let oit = self.layout.oit.is_some();
            match kind {
                ShadeKind::Oit if blend.is_none() => continue,
                ShadeKind::Main if oit && blend.is_some() => continue,
                _ => {}
            }
            let blend = blend.filter(|_| kind != ShadeKind::Oit);
            // A pass holds either logic-op draws or opaque and translucent ones.
            let pipeline = match (op, blend) {
                (Some(op), _) => 1 + index_of(&mut logic_ops, vk::LogicOp::from_raw(op as i32)),
                (None, Some(b)) => 1 + index_of(&mut blends, b),
                (None, None) => 0,
            };
            meshes.push(shade::GpuMesh::new(
                gpu,
                &mesh.vertices,
                &mesh.indices,
                &format!("object {i}"),
            )?);
            let model = o.model_matrix(0.0);
            view_z.push((view * model).transform_point3(centre).z);
            let own = self
                .layout
                .mirrors
                .iter()
                .find(|mm| mm.object == i && mirror.is_none());
            draw_env.push(match own {
                Some(mm) => {
                    let base = self.layout.env.as_ref().map(|e| e.images);
                    let (images, uniforms) = match &mm.flat {
                        None => (
                            crate::passes::envset::EnvImages {
                                cube: mm.color,
                                latlong: base.map_or(mm.dummy2d, |b| b.latlong),
                                sphere: base.map_or(mm.dummy2d, |b| b.sphere),
                            },
                            env_uniforms,
                        ),
                        Some(f) => {
                            let mut u = env_uniforms;
                            u.params[1] = 1.0;
                            u.mirror_view_proj = (f.proj * f.view).to_cols_array_2d();
                            let images = crate::passes::envset::EnvImages {
                                cube: mm.dummycube,
                                latlong: mm.color,
                                sphere: mm.dummy2d,
                            };
                            (images, u)
                        }
                    };
                    Some(crate::passes::envset::EnvSet::new(gpu, images, uniforms)?)
                }
                None => None,
            });
            draws.push(shade::Draw {
                object: i,
                mesh: meshes.len() - 1,
                material,
                push: shade::ObjectPush {
                    model: model.to_cols_array_2d(),
                    normal_matrix: Mat4::from_mat3(o.normal_matrix(0.0)).to_cols_array_2d(),
                },
                pipeline,
            });
        }
        let draws = translucent_order(draws, &view_z);
        if assets.show_uv {
            for m in &mut materials {
                m.uniforms.surface[3] = 1.0;
            }
        }
        let bg = scene.output.background;
        let mut frame = frame_uniforms(scene)?;
        let mut targets = shade::Targets {
            color: self.layout.color,
            depth: self.layout.depth,
            clear: [bg[0], bg[1], bg[2], 1.0],
            load: false,
            layer: 0,
        };
        let env_layout = self.layout.env.as_ref();
        let accumulating = kind == ShadeKind::Accumulate;
        // Accumulated samples draw the environment background themselves (no background pass).
        let env_background = accumulating && env_layout.is_some_and(|e| e.show);
        match kind {
            ShadeKind::MirrorFace { .. } | ShadeKind::FlatMirror { .. } => {
                let (mm, f) = mirror.expect("a mirror pre-pass");
                let (view, proj, eye) = mirror_matrices(scene, mm, f);
                frame.view_proj = (proj * view).to_cols_array_2d();
                frame.view = view.to_cols_array_2d();
                frame.camera_pos = [eye.x, eye.y, eye.z, 1.0];
                // Both views are mirrored: the winding flips (two-sided lighting reads it).
                frame.counts[1] = 1;
                targets = shade::Targets {
                    color: mm.color,
                    depth: mm.depth,
                    clear: [bg[0], bg[1], bg[2], 1.0],
                    load: env_layout.is_some_and(|e| e.show), // a sky pass drew it
                    layer: f,
                };
            }
            ShadeKind::Accumulate => {
                targets.color = self.layout.accum.expect("an accumulation image");
            }
            ShadeKind::LogicOps => {
                targets.color = self.layout.bits.expect("logic ops draw onto the bits");
            }
            ShadeKind::Oit => {
                targets.color = self.layout.oit.expect("OIT targets").accum;
            }
            ShadeKind::Main => targets.load = env_layout.is_some_and(|e| e.show),
        }
        let mut env = match env_layout.filter(|e| e.shade || env_background) {
            Some(e) => Some(crate::passes::envset::EnvSet::new(
                gpu, e.images, e.uniforms,
            )?),
            None => None,
        };
        if env.is_none() && draw_env.iter().any(|e| e.is_some()) {
            // Draws without a cube of their own still need a set 2 bound.
            let mm = &self.layout.mirrors[0];
            let images = crate::passes::envset::EnvImages {
                cube: mm.dummycube,
                latlong: mm.dummy2d,
                sphere: mm.dummy2d,
            };
            env = Some(crate::passes::envset::EnvSet::new(
                gpu,
                images,
                env_uniforms,
            )?);
        }
        let samples = if accumulating {
            let mut d = sample_data(scene, &draws)?;
            d.pingpong = self
                .layout
                .roles
                .iter()
                .any(|r| matches!(r, Role::AccumAdd { .. }));
            if env_background {
                d.env_background = Some(
                    d.frames
                        .iter()
                        .map(|f| {
                            Mat4::from_cols_array_2d(&f.view_proj)
                                .inverse()
                                .to_cols_array_2d()
                        })
                        .collect(),
                );
            }
            Some(d)
        } else {
            None
        };
        let setup = ShadeSetup {
            targets,
            white: self.layout.white.unwrap_or(self.layout.color),
            color_format: self.layout.desc.image(targets.color).format,
            depth_format: self.layout.desc.image(targets.depth).format,
            frame,
            materials: &materials,
            meshes,
            draws,
            env,
            draw_env,
            blends: blends.iter().map(blend_state).collect(),
            logic_ops,
            load: logic || kind == ShadeKind::Oit,
            oit: self
                .layout
                .oit
                .filter(|_| kind == ShadeKind::Oit)
                .map(|o| o.revealage),
        };
        match samples {
            Some(d) => ShadePass::new_accumulating(gpu, setup, d),
            None => ShadePass::new(gpu, setup),
        }
    }

    /// Run the plan once.
    pub fn run(&self) -> Result<FrameStats> {
        self.exec.as_ref().expect("executor").run(
            self.gpu,
            &self.layout.desc,
            &self.plan,
            &self.passes,
        )
    }

    /// Run the plan once in `chunk`-pass submissions, calling `progress(done, total)` after
    /// each (see [`Executor::run_chunked`]).
    pub fn run_with_progress(
        &self,
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        self.exec.as_ref().expect("executor").run_chunked(
            self.gpu,
            &self.layout.desc,
            &self.plan,
            &self.passes,
            chunk,
            progress,
        )
    }

    /// The output image as linear float, after [`Renderer::run`].
    pub fn read_output(&self) -> Result<Rgba32f> {
        let bytes = self.readback.as_ref().expect("readback buffer").bytes();
        if let Some(bits) = self.layout.bits {
            // The stored bits are sRGB-encoded colour: decode them as such.
            let d = self.layout.desc.image(bits);
            return Ok(decode_texels(
                vk::Format::R8G8B8A8_SRGB,
                d.width,
                d.height,
                bytes,
            ));
        }
        let d = self.layout.desc.image(self.layout.color);
        Ok(decode_texels(d.format, d.width, d.height, bytes))
    }

    /// The 8-bit output's stored bits (what the PNG holds), when the scene works on them
    /// (overlays); None otherwise.
    pub fn read_output_bits(&self) -> Option<crate::image_io::Rgba8> {
        let bits = self.layout.bits?;
        let d = self.layout.desc.image(bits);
        let bytes = self.readback.as_ref().expect("readback buffer").bytes();
        let n = (d.width * d.height) as usize;
        Some(crate::image_io::Rgba8 {
            width: d.width,
            height: d.height,
            pixels: bytes[..n * 4]
                .chunks_exact(4)
                .map(|p| [p[0], p[1], p[2], p[3]])
                .collect(),
        })
    }

    /// Image memory the plan allocated, in bytes.
    pub fn image_bytes(&self) -> u64 {
        self.exec.as_ref().map_or(0, |e| e.image_bytes)
    }
}

/// Read back texels of `format` as linear RGBA float.
pub fn decode_texels(format: vk::Format, width: u32, height: u32, bytes: &[u8]) -> Rgba32f {
    let n = (width * height) as usize;
    let pixels = match format {
        vk::Format::R8G8B8A8_SRGB => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| {
                [
                    crate::image_io::srgb8_to_linear(p[0]),
                    crate::image_io::srgb8_to_linear(p[1]),
                    crate::image_io::srgb8_to_linear(p[2]),
                    p[3] as f32 / 255.0,
                ]
            })
            .collect(),
        vk::Format::R8G8B8A8_UNORM => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| [0, 1, 2, 3].map(|i| p[i] as f32 / 255.0))
            .collect(),
        vk::Format::R16G16B16A16_SFLOAT => bytes[..n * 8]
            .chunks_exact(8)
            .map(|p| {
                [0, 1, 2, 3].map(|i| half::f16::from_le_bytes([p[2 * i], p[2 * i + 1]]).to_f32())
            })
            .collect(),
        vk::Format::R32G32B32A32_SFLOAT => bytes[..n * 16]
            .chunks_exact(16)
            .map(|p| {
                [0, 1, 2, 3].map(|i| {
                    f32::from_le_bytes([p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]])
                })
            })
            .collect(),
        other => panic!("no decoder for {other:?}"),
    };
    Rgba32f {
        width,
        height,
        pixels,
    }
}

/// Check what the scene asks of the device: sizes, formats, anisotropy (exit 2 when it can't).
fn check_device(gpu: &Gpu, scene: &Scene, assets: &Assets) -> Result<()> {
    let l = gpu.limits();
    let limits = scene::DeviceLimits {
        max_image_dimension_2d: l.max_image_dimension2_d,
        max_sampler_anisotropy: if gpu.features.sampler_anisotropy == vk::TRUE {
            l.max_sampler_anisotropy
        } else {
            1.0
        },
        max_framebuffer_width: l.max_framebuffer_width,
        max_framebuffer_height: l.max_framebuffer_height,
    };
    scene::check_limits(scene, &limits).map_err(|e| InputError(e.to_string()))?;
    let checks = [
        (
            frame::color_format(scene.output.color),
            vk::FormatFeatureFlags::COLOR_ATTACHMENT,
            "output.color",
        ),
        (
            frame::depth_format(scene.output.depth),
            vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT,
            "output.depth",
        ),
    ];
    if crate::accum::needs_accumulation(scene)
        && !gpu
            .format_features(crate::passes::accumulate::ACCUM_FORMAT)
            .contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT)
    {
        // Even the add passes (no blending) need to render into RGBA32F.
        return Err(InputError(format!(
            "{}: output.samples: the device cannot render into the RGBA32F accumulation image",
            scene.path.display()
        ))
        .into());
    }
    if crate::accum::needs_accumulation(scene) {
        // Samples are added into one image; a translucent draw would blend with the sum.
        if let Some(i) = scene.objects.iter().position(|o| {
            o.material
                .is_some_and(|m| scene.materials[m].is_translucent())
        }) {
            return Err(InputError(format!(
                "{}: output.samples: object {i} is translucent; translucent materials are not accumulated (use samples = 1)",
                scene.path.display()
            ))
            .into());
        }
        // The depth pre-pass neither blends nor alpha-tests: glTF BLEND and MASK need one sample.
        let file_material = |g: &&assets::GltfDraw| scene.objects[g.object].material.is_none();
        if let Some(g) = assets
            .gltf
            .iter()
            .filter(file_material)
            .find(|g| g.material.alpha_mode != scene::AlphaMode::Opaque)
        {
            return Err(InputError(format!(
                "{}: output.samples: object {} has a glTF material with alphaMode {:?}; only OPAQUE is accumulated (use samples = 1)",
                scene.path.display(),
                g.object,
                g.material.alpha_mode
            ))
            .into());
        }
    }
    for (format, need, key) in checks {
        if !gpu.format_features(format).contains(need) {
            return Err(InputError(format!(
                "{}: {key}: the device cannot render to {format:?}",
                scene.path.display()
            ))
            .into());
        }
    }
    Ok(())
}

impl Drop for Renderer<'_> {
    fn drop(&mut self) {
        unsafe {
            let _ = self.gpu.device.device_wait_idle();
        }
        for p in self.passes.drain(..) {
            p.destroy(self.gpu);
        }
        if let Some(b) = self.readback.take() {
            self.gpu.destroy_buffer(b);
        }
        if let Some(e) = self.exec.take() {
            e.destroy(self.gpu);
        }
    }
}
