//! The main shading pass: every object, depth-tested (reversed Z), Blinn-Phong lit,
//! textured through its material's mapping and sampler, with fog.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::vk::pipeline::{BlendState, GraphicsDesc, Vertex, VertexInput};
use crate::vk::{Buffer, Gpu};
use anyhow::Result;
use ash::vk;
use std::cell::Cell;

pub const MAX_LIGHTS: usize = 8;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightUniform {
    pub position: [f32; 4],
    pub color: [f32; 4],
}

/// Mirrors `FrameUniforms` in shaders/common/frame.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub view: [[f32; 4]; 4],
    pub camera_pos: [f32; 4],
    pub ambient: [f32; 4],
    pub fog_color: [f32; 4],
    pub fog_params: [f32; 4],
    pub counts: [u32; 4],
    pub lights: [LightUniform; MAX_LIGHTS],
}

/// Mirrors `MaterialUniforms` in shaders/common/material.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialUniforms {
    pub color: [f32; 4],
    pub specular: [f32; 4],
    pub mapping: [f32; 4],
    pub flags: [u32; 4],
    /// x: bump scale, y: normal map scale.
    pub surface: [f32; 4],
    /// x reflectivity, y lookup (crate::envmap::material_reflection).
    pub reflection: [f32; 4],
    /// x: glTF alpha mode (0 none, 1 OPAQUE, 2 MASK), y: MASK's alphaCutoff.
    pub alpha: [f32; 4],
}

/// Mirrors `ObjectPush` in shaders/common/object.glsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ObjectPush {
    pub model: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 4],
}

/// A material as the pass draws it.
pub struct ShadeMaterial {
    pub uniforms: MaterialUniforms,
    /// The base texture; None samples the 1x1 white texture.
    pub texture: Option<ImageId>,
    pub sampler: vk::SamplerCreateInfo<'static>,
    /// The bump's height map and the normal map; None binds the white texture (unused).
    pub height: Option<ImageId>,
    pub normal: Option<ImageId>,
}

/// A mesh in GPU buffers.
pub struct GpuMesh {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
}

impl GpuMesh {
    pub fn new(gpu: &Gpu, vertices: &[Vertex], indices: &[u32], name: &str) -> Result<Self> {
        Ok(GpuMesh {
            vertices: gpu.upload_buffer(
                bytemuck::cast_slice(vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                &format!("{name} vertices"),
            )?,
            indices: gpu.upload_buffer(
                bytemuck::cast_slice(indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
                &format!("{name} indices"),
            )?,
            index_count: indices.len() as u32,
        })
    }

    pub fn destroy(self, gpu: &Gpu) {
        gpu.destroy_buffer(self.vertices);
        gpu.destroy_buffer(self.indices);
    }
}

pub struct Draw {
    /// The scene object drawn (its motion moves it across accumulation samples).
    pub object: usize,
    pub mesh: usize,
    pub material: usize,
    pub push: ObjectPush,
    /// 0: the opaque pipeline; i > 0: translucent, blended with `ShadeSetup::blends[i - 1]`.
    pub pipeline: usize,
}

/// What the pass draws into.
#[derive(Clone, Copy, Debug)]
pub struct Targets {
    pub color: ImageId,
    pub depth: ImageId,
    pub clear: [f32; 4],
    /// Load the colour target (a background pass drew it) instead of clearing it.
    pub load: bool,
    /// The colour target's layer (a cube face of a mirror pre-pass).
    pub layer: u32,
}

pub struct ShadePass {
    targets: Targets,
    white: ImageId,
    set_layouts: [vk::DescriptorSetLayout; 2],
    layout: vk::PipelineLayout,
    /// Every pipeline the draws use, and each draw's (`draw_pipelines[k]` for `draws[k]`).
    pipelines: Vec<((usize, usize), vk::Pipeline)>,
    draw_pipelines: Vec<vk::Pipeline>,
    pool: vk::DescriptorPool,
    frame_set: vk::DescriptorSet,
    material_sets: Vec<vk::DescriptorSet>,
    samplers: Vec<vk::Sampler>,
    frame_ubo: Buffer,
    material_ubos: Vec<Buffer>,
    materials_tex: Vec<Option<ImageId>>,
    /// Per material: (height map, normal map).
    materials_surface: Vec<(Option<ImageId>, Option<ImageId>)>,
    pub meshes: Vec<GpuMesh>,
    pub draws: Vec<Draw>,
    written: Cell<bool>,
    /// Set when the pass adds accumulation samples (see `new_accumulating`).
    accum: Option<AccumState>,
    /// The environment (set 2) when some material reflects it.
    env: Option<crate::passes::envset::EnvSet>,
    /// Per mesh: its own set 2 (a mirror's cube), bound in place of `env`.
    draw_env: Vec<Option<crate::passes::envset::EnvSet>>,
    /// Draw onto what the targets hold (load colour, read depth): the logic-op pass.
    load: bool,
    /// Store the depth for a later pass (the logic-op and OIT draws test against it).
    pub keep_depth: bool,
    /// The revealage target of an OIT accumulation pass (`ShadeSetup::oit`).
    oit: Option<ImageId>,
}

/// What an accumulating shade pass draws per sample (src/passes/accumulate.rs records it).
pub struct SampleData {
    /// Each sample's frame uniforms (camera on the lens, sub-pixel jitter).
    pub frames: Vec<FrameUniforms>,
    /// `pushes[sample][draw]`: each draw's matrices at the sample's time.
    pub pushes: Vec<Vec<ObjectPush>>,
    /// Added where no object covers the pixel.
    pub background: [f32; 4],
    /// With `[environment] show`: each sample's inverse view-projection, for the environment
    /// background drawn (instead of `background`) where no object covers the pixel.
    pub env_background: Option<Vec<[[f32; 4]; 4]>>,
    /// Write each sample into its own image without blending (the device cannot blend into
    /// RGBA32F; an add pass sums the samples): every draw overwrites, every sample clears.
    pub pingpong: bool,
}

struct AccumState {
    /// Bytes between samples' frame uniforms (a dynamic offset).
    stride: u32,
    depth_pipeline: vk::Pipeline,
    background_pipeline: vk::Pipeline,
    background_layout: vk::PipelineLayout,
    pushes: Vec<Vec<ObjectPush>>,
    background: [f32; 4],
    /// Samples overwrite their own image (see `SampleData::pingpong`).
    pingpong: bool,
    /// The environment background's pipeline and each sample's inverse view-projection.
    env_background: Option<(crate::passes::envset::EnvPipeline, Vec<[[f32; 4]; 4]>)>,
}

pub struct ShadeSetup<'a> {
    pub targets: Targets,
    /// A 1x1 white texture, sampled where a material has none.
    pub white: ImageId,
    pub color_format: vk::Format,
    pub depth_format: vk::Format,
    pub frame: FrameUniforms,
    pub materials: &'a [ShadeMaterial],
    pub meshes: Vec<GpuMesh>,
    pub draws: Vec<Draw>,
    /// The environment's set, bound as set 2 (the REFLECT variant reads it).
    pub env: Option<crate::passes::envset::EnvSet>,
    /// Per mesh (or empty): a set 2 of its own (a mirror's cube map).
    pub draw_env: Vec<Option<crate::passes::envset::EnvSet>>,
    /// The blend state of each translucent pipeline; draws come opaque first, then
    /// translucent back to front (the caller sorts).
    pub blends: Vec<BlendState>,
    /// The logic op of each logic-op pipeline (`Draw::pipeline` - 1 - blends.len()): drawn
    /// onto the stored bits (an RGBA8_UNORM target), depth-tested, not depth-writing.
    pub logic_ops: Vec<vk::LogicOp>,
    /// Draw onto what the targets hold (load colour, read depth) instead of clearing them.
    pub load: bool,
    /// Weighted blended OIT accumulation (src/passes/oit.rs): `targets.color` is the
    /// accumulation target, this the revealage target; depth is read, not written.
    pub oit: Option<ImageId>,
}

impl ShadePass {
    /// The logic-op pass: draws the scene's logic-op objects onto `bits`, depth-tested
    /// against the shade pass's depth.
    pub fn declare_logic(
        frame: &FrameDesc,
        bits: ImageId,
        depth: ImageId,
        textures: &[ImageId],
    ) -> PassDesc {
        let mut uses = vec![
            ImageUse {
                image: bits,
                range: Subresource::mip(0),
                access: Access::ColorAttachmentBlend, // the logic op reads the bits
                discard: false,
            },
            ImageUse {
                image: depth,
                range: Subresource::mip(0),
                access: Access::DepthAttachmentRead,
                discard: false,
            },
        ];
        uses.extend(textures.iter().map(|&t| ImageUse::sampled(frame, t)));
        PassDesc {
            name: "logic ops".into(),
            kind: PassKind::Shade,
            uses,
            root: false,
            disabled: None,
        }
    }

    /// The pass's accesses: it clears and draws the targets and samples every texture.
    pub fn declare(frame: &FrameDesc, targets: Targets, textures: &[ImageId]) -> PassDesc {
        let mut uses = vec![
            ImageUse {
                image: targets.color,
                range: Subresource::mip(0),
                access: Access::ColorAttachmentWrite,
                discard: !targets.load, // cleared unless a background pass drew it
            },
            ImageUse {
                image: targets.depth,
                range: Subresource::mip(0),
                access: Access::DepthAttachmentWrite,
                discard: true, // cleared
            },
        ];
        uses.extend(textures.iter().map(|&t| ImageUse::sampled(frame, t)));
        PassDesc {
            name: "shade".into(),
            kind: PassKind::Shade,
            uses,
            root: false,
            disabled: None,
        }
    }

    pub fn new(gpu: &Gpu, s: ShadeSetup) -> Result<Self> {
        Self::build(gpu, s, None)
    }

    /// A pass that adds samples into `s.targets.color` (the accumulation image) with additive
    /// blending after a depth pre-pass (EQUAL test), one sample's uniforms at a time.
    pub fn new_accumulating(gpu: &Gpu, s: ShadeSetup, samples: SampleData) -> Result<Self> {
        Self::build(gpu, s, Some(samples))
    }

    fn build(gpu: &Gpu, s: ShadeSetup, samples: Option<SampleData>) -> Result<Self> {
        let dev = &gpu.device;
        let frame_type = if samples.is_some() {
            vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC
        } else {
            vk::DescriptorType::UNIFORM_BUFFER
        };
        let frame_bindings = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(frame_type)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)];
        let material_bindings = [
            vk::DescriptorSetLayoutBinding::default()
                .binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
            vk::DescriptorSetLayoutBinding::default()
                .binding(1)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
            vk::DescriptorSetLayoutBinding::default()
                .binding(2)
                .descriptor_type(vk::DescriptorType::SAMPLER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
            // 3: bump height map, 4: normal map (shaders/common/material.glsl).
            vk::DescriptorSetLayoutBinding::default()
                .binding(3)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
            vk::DescriptorSetLayoutBinding::default()
                .binding(4)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
        ];
        let set_layouts = unsafe {
            [
                dev.create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&frame_bindings),
                    None,
                )?,
                dev.create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&material_bindings),
                    None,
                )?,
            ]
        };
        let push_ranges = [vk::PushConstantRange {
            // The fragment stage reads the normal matrix for bump mapping.
            stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: std::mem::size_of::<ObjectPush>() as u32,
        }];
        let mut all_layouts = set_layouts.to_vec();
        let env_layout = s
            .env
            .as_ref()
            .or(s.draw_env.iter().flatten().next())
            .map(|e| e.layout);
        all_layouts.extend(env_layout);
        let layout = unsafe {
            dev.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&all_layouts)
                    .push_constant_ranges(&push_ranges),
                None,
            )?
        };
        // One pipeline per (state, shader variant) the draws use. State 0 is opaque (or, when
        // accumulating, additive with an EQUAL test against the depth pre-pass); 1.. are the
        // blend states, then the logic ops. The variant is the material's features.
        let has_env = env_layout.is_some();
        let oit = s.oit.is_some();
        // An OIT pass draws its (translucent) draws with state 0 into both targets, blended.
        let oit_formats = [s.color_format, crate::passes::oit::REVEALAGE_FORMAT];
        let oit_blends = crate::passes::oit::BLENDS.map(Some);
        let mut keys: Vec<(usize, usize)> = s
            .draws
            .iter()
            .map(|d| {
                (
                    d.pipeline,
                    variant(&s.materials[d.material].uniforms, has_env, oit),
                )
            })
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let mut pipelines = Vec::new();
        for &(state, var) in &keys {
            let mut g = GraphicsDesc {
                name: "shade opaque",
                vert: crate::shaders::SHADE_VERT,
                frag: crate::shaders::SHADE_FRAG_VARIANTS[var],
                layout,
                color_formats: &[s.color_format],
                depth_format: Some(s.depth_format),
                depth_test: Some(vk::CompareOp::GREATER), // reversed Z: near is 1
                depth_write: false,
                blend: None,
                logic_op: None,
                input: VertexInput::Mesh,
                cull: vk::CullModeFlags::NONE,
            };
            match state {
                0 if oit => g.color_formats = &oit_formats,
                0 if samples.is_some() => {
                    g.depth_test = Some(vk::CompareOp::EQUAL); // the pre-pass's front-most
                    g.blend = additive(samples.as_ref().is_some_and(|d| d.pingpong));
                }
                0 => g.depth_write = true,
                i if i <= s.blends.len() => {
                    g.name = "shade translucent";
                    g.blend = Some(s.blends[i - 1]);
                }
                i => {
                    g.name = "shade logic op";
                    g.logic_op = Some(s.logic_ops[i - 1 - s.blends.len()]);
                }
            }
            let p = if oit && state == 0 {
                gpu.create_graphics_pipeline_blends(&g, &oit_blends)?
            } else {
                gpu.create_graphics_pipeline(&g)?
            };
            pipelines.push(((state, var), p));
        }
        let draw_pipelines: Vec<vk::Pipeline> = s
            .draws
            .iter()
            .map(|d| {
                let key = (
                    d.pipeline,
                    variant(&s.materials[d.material].uniforms, has_env, oit),
                );
                pipelines
                    .iter()
                    .find(|(k, _)| *k == key)
                    .expect("made above")
                    .1
            })
            .collect();

        let n = s.materials.len() as u32;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: n + 1,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
                descriptor_count: 1,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: 3 * n.max(1),
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLER,
                descriptor_count: n.max(1),
            },
        ];
        let pool = unsafe {
            dev.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(n + 1)
                    .pool_sizes(&sizes),
                None,
            )?
        };
        let mut layouts = vec![set_layouts[0]];
        layouts.extend(std::iter::repeat_n(set_layouts[1], n as usize));
        let sets = unsafe {
            dev.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )?
        };
        let (frame_ubo, accum) = match samples {
            None => (
                gpu.upload_buffer(
                    bytemuck::bytes_of(&s.frame),
                    vk::BufferUsageFlags::UNIFORM_BUFFER,
                    "frame uniforms",
                )?,
                None,
            ),
            Some(d) => {
                let (ubo, state) = AccumState::new(gpu, &s, layout, d)?;
                (ubo, Some(state))
            }
        };
        let mut material_ubos = Vec::new();
        let mut samplers = Vec::new();
        for (i, m) in s.materials.iter().enumerate() {
            material_ubos.push(gpu.upload_buffer(
                bytemuck::bytes_of(&m.uniforms),
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                &format!("material {i} uniforms"),
            )?);
            samplers.push(unsafe { dev.create_sampler(&m.sampler, None)? });
        }
        Ok(ShadePass {
            targets: s.targets,
            white: s.white,
            set_layouts,
            layout,
            pipelines,
            draw_pipelines,
            pool,
            frame_set: sets[0],
            material_sets: sets[1..].to_vec(),
            samplers,
            frame_ubo,
            material_ubos,
            materials_tex: s.materials.iter().map(|m| m.texture).collect(),
            materials_surface: s.materials.iter().map(|m| (m.height, m.normal)).collect(),
            meshes: s.meshes,
            draws: s.draws,
            written: Cell::new(false),
            accum,
            env: s.env,
            draw_env: s.draw_env,
            load: s.load,
            keep_depth: false,
            oit: s.oit,
        })
    }

    /// Point the descriptor sets at the executor's image views (once).
    fn write_descriptors(&self, ctx: &RecordCtx) -> Result<()> {
        let frame_info = [vk::DescriptorBufferInfo {
            buffer: self.frame_ubo.handle,
            offset: 0,
            range: if self.accum.is_some() {
                std::mem::size_of::<FrameUniforms>() as u64
            } else {
                vk::WHOLE_SIZE
            },
        }];
        let mut buffer_infos = Vec::new();
        let mut image_infos = Vec::new();
        let mut sampler_infos = Vec::new();
        let mut surface_infos = Vec::new();
        for (i, tex) in self.materials_tex.iter().enumerate() {
            buffer_infos.push([vk::DescriptorBufferInfo {
                buffer: self.material_ubos[i].handle,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }]);
            image_infos.push([vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: ctx.sampled_view(tex.unwrap_or(self.white))?,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }]);
            let (height, normal) = self.materials_surface[i];
            let mut pair = Vec::new();
            for t in [height, normal] {
                // Unused slots (flags off) still need a sampled image: the base texture is
                // one, so the white texture is only needed where a material has neither.
                pair.push([vk::DescriptorImageInfo {
                    sampler: vk::Sampler::null(),
                    image_view: ctx.sampled_view(t.or(*tex).unwrap_or(self.white))?,
                    image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                }]);
            }
            surface_infos.push(pair);
            sampler_infos.push([vk::DescriptorImageInfo {
                sampler: self.samplers[i],
                image_view: vk::ImageView::null(),
                image_layout: vk::ImageLayout::UNDEFINED,
            }]);
        }
        let mut writes = vec![vk::WriteDescriptorSet::default()
            .dst_set(self.frame_set)
            .dst_binding(0)
            .descriptor_type(if self.accum.is_some() {
                vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC
            } else {
                vk::DescriptorType::UNIFORM_BUFFER
            })
            .buffer_info(&frame_info)];
        for (i, set) in self.material_sets.iter().enumerate() {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(*set)
                    .dst_binding(0)
                    .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                    .buffer_info(&buffer_infos[i]),
            );
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(*set)
                    .dst_binding(1)
                    .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                    .image_info(&image_infos[i]),
            );
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(*set)
                    .dst_binding(2)
                    .descriptor_type(vk::DescriptorType::SAMPLER)
                    .image_info(&sampler_infos[i]),
            );
            for (k, info) in surface_infos[i].iter().enumerate() {
                writes.push(
                    vk::WriteDescriptorSet::default()
                        .dst_set(*set)
                        .dst_binding(3 + k as u32)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(info),
                );
            }
        }
        unsafe { ctx.gpu.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }
}

impl Pass for ShadePass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        let dev = &gpu.device;
        if let Some(a) = self.accum {
            unsafe {
                dev.destroy_pipeline(a.depth_pipeline, None);
                dev.destroy_pipeline(a.background_pipeline, None);
                dev.destroy_pipeline_layout(a.background_layout, None);
            }
            if let Some((p, _)) = a.env_background {
                p.destroy(gpu);
            }
        }
        unsafe {
            for (_, p) in self.pipelines {
                dev.destroy_pipeline(p, None);
            }
            dev.destroy_pipeline_layout(self.layout, None);
            for l in self.set_layouts {
                dev.destroy_descriptor_set_layout(l, None);
            }
            dev.destroy_descriptor_pool(self.pool, None);
            for s in self.samplers {
                dev.destroy_sampler(s, None);
            }
        }
        gpu.destroy_buffer(self.frame_ubo);
        for b in self.material_ubos {
            gpu.destroy_buffer(b);
        }
        for m in self.meshes {
            m.destroy(gpu);
        }
        if let Some(e) = self.env {
            e.destroy(gpu);
        }
        for e in self.draw_env.into_iter().flatten() {
            e.destroy(gpu);
        }
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        if !self.written.get() {
            self.write_descriptors(ctx)?;
            self.written.set(true);
        }
        let dev = &ctx.gpu.device;
        let cmd = ctx.cmd;
        let extent = ctx.extent(self.targets.color, 0);
        let attachment = |image, clear| -> Result<_> {
            Ok(vk::RenderingAttachmentInfo::default()
                .image_view(ctx.attachment_view(image, 0, self.targets.layer)?)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(if (self.targets.load || self.load) && self.oit.is_none() {
                    vk::AttachmentLoadOp::LOAD
                } else {
                    vk::AttachmentLoadOp::CLEAR
                })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue { float32: clear },
                }))
        };
        let color = match self.oit {
            Some(revealage) => vec![
                attachment(self.targets.color, crate::passes::oit::CLEARS[0])?,
                attachment(revealage, crate::passes::oit::CLEARS[1])?,
            ],
            None => vec![attachment(self.targets.color, self.targets.clear)?],
        };
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(self.targets.depth, 0, 0)?)
            .image_layout(if self.load {
                vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL
            } else {
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL
            })
            .load_op(if self.load {
                vk::AttachmentLoadOp::LOAD
            } else {
                vk::AttachmentLoadOp::CLEAR
            })
            .store_op(if self.keep_depth {
                vk::AttachmentStoreOp::STORE
            } else if self.load {
                vk::AttachmentStoreOp::NONE
            } else {
                vk::AttachmentStoreOp::DONT_CARE
            })
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 0.0,
                    stencil: 0,
                },
            });
        begin_rendering(ctx, extent, &color, &depth);
        unsafe {
            dev.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &[self.frame_set],
                &[],
            );
            let mut bound = vk::Pipeline::null();
            for (k, d) in self.draws.iter().enumerate() {
                bind_if_new(ctx, &mut bound, self.draw_pipelines[k]);
                self.draw(ctx, d, &d.push, true)?;
            }
            dev.cmd_end_rendering(cmd);
        }
        Ok(())
    }
}

impl AccumState {
    /// The per-sample uniform buffer and the pre-pass and background pipelines.
    fn new(
        gpu: &Gpu,
        s: &ShadeSetup,
        layout: vk::PipelineLayout,
        d: SampleData,
    ) -> Result<(Buffer, AccumState)> {
        let align = gpu.limits().min_uniform_buffer_offset_alignment.max(16) as usize;
        let size = std::mem::size_of::<FrameUniforms>();
        let stride = size.div_ceil(align) * align;
        let mut bytes = vec![0u8; stride * d.frames.len()];
        for (i, f) in d.frames.iter().enumerate() {
            bytes[i * stride..i * stride + size].copy_from_slice(bytemuck::bytes_of(f));
        }
        let ubo = gpu.upload_buffer(
            &bytes,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            "sample frame uniforms",
        )?;
        let depth_pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
            name: "depth pre-pass",
            vert: crate::shaders::DEPTH_VERT,
            frag: crate::shaders::DEPTH_FRAG,
            layout,
            color_formats: &[],
            depth_format: Some(s.depth_format),
            depth_test: Some(vk::CompareOp::GREATER),
            depth_write: true,
            blend: None,
            logic_op: None,
            input: VertexInput::MeshPosition,
            cull: vk::CullModeFlags::NONE,
        })?;
        let (background_layout, background_pipeline) =
            crate::passes::accumulate::constant_pipeline(
                gpu,
                s.color_format,
                Some((s.depth_format, vk::CompareOp::EQUAL)),
                additive(d.pingpong),
            )?;
        let env_background = match (d.env_background, s.env.as_ref()) {
            (Some(m), Some(env)) => Some((
                crate::passes::envset::EnvPipeline::with_state(
                    gpu,
                    "environment background (accumulated)",
                    env,
                    crate::shaders::ENV_BACKGROUND_FRAG,
                    64,
                    s.color_format,
                    Some((s.depth_format, vk::CompareOp::EQUAL)),
                    additive(d.pingpong),
                )?,
                m,
            )),
            (Some(_), None) => {
                anyhow::bail!("an environment background without an environment set")
            }
            (None, _) => None,
        };
        Ok((
            ubo,
            AccumState {
                pingpong: d.pingpong,
                env_background,
                stride: stride as u32,
                depth_pipeline,
                background_pipeline,
                background_layout,
                pushes: d.pushes,
                background: d.background,
            },
        ))
    }
}

impl ShadePass {
    /// Draw `d` with matrices `push`, binding its material and environment sets when
    /// `materials` (the depth pre-pass binds none).
    fn draw(&self, ctx: &RecordCtx, d: &Draw, push: &ObjectPush, materials: bool) -> Result<()> {
        let (dev, cmd) = (&ctx.gpu.device, ctx.cmd);
        let mesh = &self.meshes[d.mesh];
        if materials {
            self.bind_draw_env(ctx, d)?;
            unsafe {
                dev.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.layout,
                    1,
                    &[self.material_sets[d.material]],
                    &[],
                )
            };
        }
        unsafe {
            dev.cmd_push_constants(
                cmd,
                self.layout,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(push),
            );
            dev.cmd_bind_vertex_buffers(cmd, 0, &[mesh.vertices.handle], &[0]);
            dev.cmd_bind_index_buffer(cmd, mesh.indices.handle, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(cmd, mesh.index_count, 1, 0, 0, 0);
        }
        Ok(())
    }

    /// Bind draw `d`'s environment set (a mirror's own cube, else the scene's), if any.
    fn bind_draw_env(&self, ctx: &RecordCtx, d: &Draw) -> Result<()> {
        match (
            self.draw_env.get(d.mesh).and_then(|e| e.as_ref()),
            &self.env,
        ) {
            (Some(e), _) | (None, Some(e)) => e.bind(ctx, self.layout, 2),
            (None, None) => Ok(()),
        }
    }

    /// The number of samples an accumulating pass holds (0 for a plain pass).
    pub fn sample_count(&self) -> usize {
        self.accum.as_ref().map_or(0, |a| a.pushes.len())
    }

    /// Sample `sample`'s draws with its matrices: all through `pipeline` (the depth
    /// pre-pass), or each through its own with its material (`pipeline` None).
    fn draw_sample(
        &self,
        ctx: &RecordCtx,
        pipeline: Option<vk::Pipeline>,
        sample: usize,
    ) -> Result<()> {
        if !self.written.get() {
            self.write_descriptors(ctx)?;
            self.written.set(true);
        }
        let a = self.accum.as_ref().expect("an accumulating shade pass");
        let dev = &ctx.gpu.device;
        let cmd = ctx.cmd;
        let mut bound = vk::Pipeline::null();
        unsafe {
            dev.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &[self.frame_set],
                &[a.stride * sample as u32],
            );
            for (k, d) in self.draws.iter().enumerate() {
                bind_if_new(ctx, &mut bound, pipeline.unwrap_or(self.draw_pipelines[k]));
                self.draw(ctx, d, &a.pushes[sample][k], pipeline.is_none())?;
            }
        }
        Ok(())
    }

    /// Sample `sample`'s depth pre-pass: clears and fills the depth target.
    pub fn record_depth(&self, ctx: &RecordCtx, sample: usize) -> Result<()> {
        let a = self.accum.as_ref().expect("an accumulating shade pass");
        let extent = ctx.extent(self.targets.depth, 0);
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(self.targets.depth, 0, 0)?)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 0.0,
                    stencil: 0,
                },
            });
        begin_rendering(ctx, extent, &[], &depth);
        self.draw_sample(ctx, Some(a.depth_pipeline), sample)?;
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
        Ok(())
    }

    /// Sample `sample`'s shading, added into the accumulation image (cleared first when
    /// `clear`), the background added where the pre-pass left the far plane.
    pub fn record_sample(&self, ctx: &RecordCtx, sample: usize, clear: bool) -> Result<()> {
        let clear = clear || self.accum.as_ref().is_some_and(|a| a.pingpong);
        let a = self.accum.as_ref().expect("an accumulating shade pass");
        let dev = &ctx.gpu.device;
        let cmd = ctx.cmd;
        let extent = ctx.extent(self.targets.color, 0);
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(self.targets.color, 0, 0)?)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if clear {
                vk::AttachmentLoadOp::CLEAR
            } else {
                vk::AttachmentLoadOp::LOAD
            })
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                color: vk::ClearColorValue { float32: [0.0; 4] },
            })];
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(self.targets.depth, 0, 0)?)
            .image_layout(vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::LOAD)
            .store_op(vk::AttachmentStoreOp::NONE);
        begin_rendering(ctx, extent, &color, &depth);
        self.draw_sample(ctx, None, sample)?;
        if let (Some((p, inv)), Some(env)) = (&a.env_background, &self.env) {
            unsafe {
                dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.pipeline);
            }
            env.bind(ctx, p.layout, 2)?;
            let area = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent,
            };
            p.draw(ctx, area, bytemuck::bytes_of(&inv[sample]));
            unsafe { dev.cmd_end_rendering(cmd) };
            return Ok(());
        }
        unsafe {
            dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, a.background_pipeline);
            dev.cmd_push_constants(
                cmd,
                a.background_layout,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&a.background),
            );
            dev.cmd_draw(cmd, 3, 1, 0, 0);
            dev.cmd_end_rendering(cmd);
        }
        Ok(())
    }
}

/// Bind `p` unless it is the one bound already.
fn bind_if_new(ctx: &RecordCtx, bound: &mut vk::Pipeline, p: vk::Pipeline) {
    if *bound != p {
        unsafe {
            ctx.gpu
                .device
                .cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, p)
        };
        *bound = p;
    }
}

/// The shader variant (`SHADE_FRAG_VARIANTS` index) for a material: bit 0 REFLECT (only
/// where the pass binds an environment set), bit 1 BUMP, bit 2 NORMAL_MAP, bit 3 GRAD (the
/// cylindrical and spherical mappings, whose longitude wraps), bit 4 OIT (the pass writes the
/// weighted blended OIT targets).
pub fn variant(m: &MaterialUniforms, has_env: bool, oit: bool) -> usize {
    let reflect = has_env && m.reflection[1] != 0.0;
    let grad = m.mapping[2] == 2.0 || m.mapping[2] == 3.0;
    usize::from(reflect)
        | (m.flags[1] as usize) << 1
        | (m.flags[2] as usize) << 2
        | usize::from(grad) << 3
        | usize::from(oit) << 4
}

/// ONE + ONE: a sample added into the accumulation image; None (overwrite) with `pingpong`.
fn additive(pingpong: bool) -> Option<BlendState> {
    (!pingpong).then_some(BlendState {
        src: vk::BlendFactor::ONE,
        dst: vk::BlendFactor::ONE,
        op: vk::BlendOp::ADD,
    })
}

/// Begin rendering `extent` into `color` and `depth`, with the shading passes' y-flipped
/// viewport.
fn begin_rendering(
    ctx: &RecordCtx,
    extent: vk::Extent2D,
    color: &[vk::RenderingAttachmentInfo],
    depth: &vk::RenderingAttachmentInfo,
) {
    let info = vk::RenderingInfo::default()
        .render_area(vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        })
        .layer_count(1)
        .color_attachments(color)
        .depth_attachment(depth);
    unsafe {
        ctx.gpu.device.cmd_begin_rendering(ctx.cmd, &info);
        ctx.gpu.set_viewport(ctx.cmd, extent);
    }
}
