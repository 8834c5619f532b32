//! The shading passes: the scene's draw list, depth-tested (reversed Z), Blinn-Phong lit,
//! textured through each material's mapping and sampler, with fog. One `ShadePass` draws the
//! main view, a mirror's face, the logic-op objects or the OIT layers (`node.rs` says which);
//! an accumulating one draws every sample (`samples.rs`).

pub mod node;
mod samples;
pub mod variant;

pub use crate::shading::{FrameUniforms, LightUniform, MaterialUniforms, ObjectPush, MAX_LIGHTS};
pub use node::{DrawFilter, ShadeNode, ShadeOutput, ShadeView};
pub use samples::{folds_background, SampleData};

use crate::gpu_scene::{MeshRef, ShadeMaterial};
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, ImageId, Subresource};
use crate::graph::{AnyAccess, ImageRef, PassBuilder, ReadSet};
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::{Buffer, Gpu, Owned};
use anyhow::Result;
use ash::vk;
use std::cell::Cell;
use variant::ShadeVariant;

/// How the mesh passes read a vertex buffer: `assets::Vertex`'s layout.
pub(crate) const MESH_LAYOUT: crate::vk::pipeline::VertexLayout =
    crate::vk::pipeline::VertexLayout {
        stride: crate::assets::Vertex::STRIDE,
        attributes: &crate::assets::Vertex::ATTRIBUTES,
    };

pub struct Draw {
    /// The scene object drawn (its motion moves it across accumulation samples).
    pub object: usize,
    pub mesh: usize,
    pub material: usize,
    pub push: ObjectPush,
    /// 0: the opaque pipeline; i > 0: translucent, blended with `ShadeSetup::blends[i - 1]`.
    pub pipeline: usize,
    /// Its index in the draw list.
    pub item: usize,
    /// Cull its back faces in this pass (`gpu_scene::BackFaces`).
    pub cull_back: bool,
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
    /// Every pipeline the draws use, and each draw's (`draw_pipelines[k]` for `draws[k]`).
    _pipelines: Vec<(PipelineKey, Owned<vk::Pipeline>)>,
    draw_pipelines: Vec<vk::Pipeline>,
    layout: Owned<vk::PipelineLayout>,
    _set_layouts: [Owned<vk::DescriptorSetLayout>; 2],
    /// The sets are freed with their pool.
    frame_set: vk::DescriptorSet,
    material_sets: Vec<vk::DescriptorSet>,
    _pool: Owned<vk::DescriptorPool>,
    /// Per material: the base, height and normal textures' samplers (bindings 2, 5, 6).
    samplers: Vec<[vk::Sampler; 3]>,
    /// Every sampler made (a material without a height or normal map reuses its base one).
    _owned_samplers: Vec<Owned<vk::Sampler>>,
    frame_ubo: Option<Buffer>,
    material_ubos: Vec<Buffer>,
    materials_tex: Vec<Option<ImageId>>,
    /// Per material: (height map, normal map).
    materials_surface: Vec<(Option<ImageId>, Option<ImageId>)>,
    /// Per material: a glTF MASK material (alpha-tested, in the depth pre-pass too).
    materials_mask: Vec<bool>,
    /// The meshes the draws bind (the GPU scene owns their buffers).
    pub meshes: Vec<MeshRef>,
    pub draws: Vec<Draw>,
    written: Cell<bool>,
    frame_written: Cell<bool>,
    /// Set when the pass adds accumulation samples (see `new_accumulating`).
    accum: Option<samples::AccumState>,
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
    sky: Option<(Sky, crate::passes::envset::EnvPipeline)>,
}

/// The environment drawn first in a pass, behind everything (src/passes/envset.rs's set and
/// shaders/env_background.frag).
pub struct Sky {
    pub set: crate::passes::envset::EnvSet,
    pub inv_view_proj: [[f32; 4]; 4],
}

pub struct ShadeSetup<'a> {
    pub targets: Targets,
    /// Draw the environment before the draws, where the colour target would be cleared.
    pub sky: Option<Sky>,
    /// A 1x1 white texture, sampled where a material has none.
    pub white: ImageId,
    pub color_format: vk::Format,
    pub depth_format: vk::Format,
    pub frame: FrameUniforms,
    pub materials: &'a [ShadeMaterial],
    pub meshes: Vec<MeshRef>,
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

/// A shading pass's handles: its targets and every image its draws sample (textures, the
/// environment, mirrors' pre-pass images). Each pass that records a shared accumulating
/// shade pass (a sample's depth, shading, OIT) brings its own.
#[derive(Clone, Debug)]
pub struct ShadeIo {
    /// None in a depth pre-pass.
    pub color: Option<ImageRef<AnyAccess>>,
    pub depth: ImageRef<AnyAccess>,
    /// An OIT pass's revealage target.
    pub revealage: Option<ImageRef<AnyAccess>>,
    pub sampled: ReadSet,
}

impl ShadeIo {
    pub fn color(&self) -> Result<&ImageRef<AnyAccess>> {
        self.color
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("a shading pass without a colour target"))
    }
}

/// Every image of `textures` sampled.
pub fn sample_all(p: &mut PassBuilder, textures: &[ImageId]) -> ReadSet {
    ReadSet::new(textures.iter().map(|&t| p.sampled(t)).collect())
}

impl ShadePass {
    /// The weighted-OIT accumulation pass: clears and blends into both of `images`' targets
    /// (`passes::oit`), tests against `depth`.
    pub fn declare_oit(
        p: &mut PassBuilder,
        images: crate::passes::oit::OitImages,
        depth: ImageId,
        textures: &[ImageId],
    ) -> ShadeIo {
        let one = Subresource::mip(0);
        let blend = Access::ColorAttachmentBlend;
        let accum = p.discard_write(images.accum, one, blend); // cleared
        let revealage = p.discard_write(images.revealage, one, blend);
        let depth = p.read(depth, one, Access::DepthAttachmentRead);
        ShadeIo {
            color: Some(accum.any()),
            depth: depth.any(),
            revealage: Some(revealage.any()),
            sampled: sample_all(p, textures),
        }
    }

    /// The logic-op pass: draws the scene's logic-op objects onto `bits`, depth-tested
    /// against the shade pass's depth.
    pub fn declare_logic(
        p: &mut PassBuilder,
        bits: ImageId,
        depth: ImageId,
        textures: &[ImageId],
    ) -> ShadeIo {
        let one = Subresource::mip(0);
        // The logic op reads the bits.
        let color = p.write(bits, one, Access::ColorAttachmentBlend).any();
        let depth = p.read(depth, one, Access::DepthAttachmentRead).any();
        ShadeIo {
            color: Some(color),
            depth,
            revealage: None,
            sampled: sample_all(p, textures),
        }
    }

    /// The pass's accesses: it clears (or draws the sky over) and draws the targets (the
    /// colour target's `targets.layer`) and samples every texture.
    pub fn declare(
        p: &mut PassBuilder,
        targets: Targets,
        textures: &[ImageId],
        sky: bool,
    ) -> ShadeIo {
        let layer = Subresource::mip_layer(0, targets.layer);
        let access = Access::ColorAttachmentWrite;
        // Cleared unless it draws onto what is there.
        let color = p.write_use(targets.color, layer, access, sky || !targets.load);
        let depth = Subresource::mip(0);
        let depth = p.discard_write(targets.depth, depth, Access::DepthAttachmentWrite); // cleared
        ShadeIo {
            color: Some(color.any()),
            depth: depth.any(),
            revealage: None,
            sampled: sample_all(p, textures),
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

    /// The pass, its objects owned as each is made: a step that fails (a full device, a
    /// driver error) drops what the steps before it made, and the setup's own sets with it.
    fn build(gpu: &Gpu, s: ShadeSetup, samples: Option<SampleData>) -> Result<Self> {
        let (set_layouts, layout) = layouts(gpu, &s, samples.is_some())?;
        let (pipelines, draw_pipelines) = pipelines(gpu, &s, *layout, samples.as_ref())?;
        let raw_layouts = [*set_layouts[0], *set_layouts[1]];
        let (pool, sets) = descriptor_sets(gpu, raw_layouts, s.materials.len() as u32)?;
        let (frame_ubo, accum) = match samples {
            None => {
                let ubo = gpu.upload_buffer(
                    bytemuck::bytes_of(&s.frame),
                    vk::BufferUsageFlags::UNIFORM_BUFFER,
                    "frame uniforms",
                )?;
                (ubo, None)
            }
            Some(d) => {
                let (ubo, state) = samples::AccumState::new(gpu, &s, *layout, d)?;
                (ubo, Some(state))
            }
        };
        let mut material_ubos = Vec::new();
        let mut samplers = Vec::new();
        let mut owned_samplers = Vec::new();
        for (i, m) in s.materials.iter().enumerate() {
            material_ubos.push(gpu.upload_buffer(
                bytemuck::bytes_of(&m.uniforms),
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                &format!("material {i} uniforms"),
            )?);
            let mut make = |info: &vk::SamplerCreateInfo| -> Result<vk::Sampler> {
                let s = gpu.own(unsafe { gpu.device.create_sampler(info, None)? });
                let raw = *s;
                owned_samplers.push(s);
                Ok(raw)
            };
            let base = make(&m.sampler)?;
            let height = match m.height {
                Some(_) => make(&m.height_sampler)?,
                None => base,
            };
            let normal = match m.normal {
                Some(_) => make(&m.normal_sampler)?,
                None => base,
            };
            samplers.push([base, height, normal]);
        }
        let sky_pipeline = s
            .sky
            .as_ref()
            .map(|sky| {
                crate::passes::envset::EnvPipeline::with_state(
                    gpu,
                    "sky",
                    &sky.set,
                    &crate::passes::envset::background_frag(&sky.set)?,
                    64,
                    s.color_format,
                    Some((s.depth_format, vk::CompareOp::ALWAYS)),
                    None,
                )
            })
            .transpose()?;
        Ok(ShadePass {
            targets: s.targets,
            white: s.white,
            _set_layouts: set_layouts,
            layout,
            _pipelines: pipelines,
            draw_pipelines,
            frame_set: sets[0],
            material_sets: sets[1..].to_vec(),
            _pool: pool,
            samplers,
            _owned_samplers: owned_samplers,
            frame_ubo: Some(frame_ubo),
            material_ubos,
            materials_tex: s.materials.iter().map(|m| m.texture).collect(),
            materials_surface: s.materials.iter().map(|m| (m.height, m.normal)).collect(),
            materials_mask: s
                .materials
                .iter()
                .map(|m| m.uniforms.alpha[0] == 2.0)
                .collect(),
            meshes: s.meshes,
            draws: s.draws,
            written: Cell::new(false),
            frame_written: Cell::new(false),
            accum,
            env: s.env,
            draw_env: s.draw_env,
            load: s.load,
            keep_depth: false,
            oit: s.oit,
            sky: s.sky.zip(sky_pipeline),
        })
    }

    /// Write the frame set the first time the pass records.
    fn ensure_frame_set(&self, ctx: &RecordCtx) {
        if self.frame_written.get() {
            return;
        }
        let frame_info = [vk::DescriptorBufferInfo {
            buffer: self
                .frame_ubo
                .as_ref()
                .map_or(vk::Buffer::null(), |b| b.handle),
            offset: 0,
            range: if self.accum.is_some() {
                std::mem::size_of::<FrameUniforms>() as u64
            } else {
                vk::WHOLE_SIZE
            },
        }];
        let writes = [vk::WriteDescriptorSet::default()
            .dst_set(self.frame_set)
            .dst_binding(0)
            .descriptor_type(if self.accum.is_some() {
                vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC
            } else {
                vk::DescriptorType::UNIFORM_BUFFER
            })
            .buffer_info(&frame_info)];
        unsafe { ctx.gpu.device.update_descriptor_sets(&writes, &[]) };
        self.frame_written.set(true);
    }

    /// Write the material sets the first time a draw binds one, with views of the textures
    /// through the recording pass's handles (`io`; a depth pre-pass without alpha-tested
    /// draws binds none and samples none).
    fn ensure_material_sets(&self, ctx: &RecordCtx, io: &ShadeIo) -> Result<()> {
        if !self.written.get() {
            self.write_descriptors(ctx, io)?;
            self.written.set(true);
        }
        Ok(())
    }

    /// Point the material sets at the executor's image views (once).
    fn write_descriptors(&self, ctx: &RecordCtx, io: &ShadeIo) -> Result<()> {
        let view = |id: ImageId| ctx.sampled_view(io.sampled.get(id)?);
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
                image_view: view(tex.unwrap_or(self.white))?,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }]);
            let (height, normal) = self.materials_surface[i];
            let mut pair = Vec::new();
            for t in [height, normal] {
                // Unused slots (flags off) still need a sampled image: the base texture is
                // one, so the white texture is only needed where a material has neither.
                pair.push([vk::DescriptorImageInfo {
                    sampler: vk::Sampler::null(),
                    image_view: view(t.or(*tex).unwrap_or(self.white))?,
                    image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                }]);
            }
            surface_infos.push(pair);
            sampler_infos.push(self.samplers[i].map(|sampler| {
                [vk::DescriptorImageInfo {
                    sampler,
                    image_view: vk::ImageView::null(),
                    image_layout: vk::ImageLayout::UNDEFINED,
                }]
            }));
        }
        let mut writes = Vec::new();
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
            // 2: the base texture's sampler, 5 the height map's, 6 the normal map's.
            for (binding, info) in [2, 5, 6].into_iter().zip(&sampler_infos[i]) {
                writes.push(
                    vk::WriteDescriptorSet::default()
                        .dst_set(*set)
                        .dst_binding(binding)
                        .descriptor_type(vk::DescriptorType::SAMPLER)
                        .image_info(info),
                );
            }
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
    fn record(&self, _: &RecordCtx) -> Result<()> {
        anyhow::bail!("a shading pass records through its node's handles (ShadeRun)")
    }
}

/// A shading pass with the handles of the node that declared it.
pub struct ShadeRun {
    pub pass: ShadePass,
    pub io: ShadeIo,
}

impl Pass for ShadeRun {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        self.pass.record_view(ctx, &self.io, None)
    }
}

impl ShadePass {
    /// The pass: its targets cleared (or loaded, or the sky drawn), then every draw, with the
    /// pass's own uniforms, or with accumulation sample `sample`'s (an OIT pass of samples).
    pub fn record_view(&self, ctx: &RecordCtx, io: &ShadeIo, sample: Option<usize>) -> Result<()> {
        self.ensure_frame_set(ctx);
        let dev = &ctx.gpu.device;
        let cmd = ctx.cmd;
        let extent = ctx.extent(io.color()?, 0);
        let attachment = |image: &ImageRef<AnyAccess>, clear| -> Result<_> {
            Ok(vk::RenderingAttachmentInfo::default()
                .image_view(ctx.attachment_view(image, 0, self.targets.layer)?)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(if self.sky.is_some() {
                    vk::AttachmentLoadOp::DONT_CARE // the sky covers every pixel
                } else if (self.targets.load || self.load) && self.oit.is_none() {
                    vk::AttachmentLoadOp::LOAD
                } else {
                    vk::AttachmentLoadOp::CLEAR
                })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue { float32: clear },
                }))
        };
        let color = match (self.oit, &io.revealage) {
            (Some(_), Some(revealage)) => vec![
                attachment(io.color()?, crate::passes::oit::CLEARS[0])?,
                attachment(revealage, crate::passes::oit::CLEARS[1])?,
            ],
            (Some(_), None) => anyhow::bail!("an OIT pass without its revealage handle"),
            (None, _) => vec![attachment(io.color()?, self.targets.clear)?],
        };
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(&io.depth, 0, 0)?)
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
        if let Some((sky, pipeline)) = &self.sky {
            let area = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent,
            };
            unsafe {
                dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, *pipeline.pipeline);
            }
            sky.set.bind(ctx, &io.sampled, *pipeline.layout, 2)?;
            pipeline.draw(ctx, area, bytemuck::bytes_of(&sky.inv_view_proj));
            // Back to the shading passes' y-flipped viewport.
            ctx.gpu.set_viewport(cmd, extent);
        }
        let accum = sample.and_then(|s| Some((s, self.accum.as_ref()?)));
        let offsets: Vec<u32> = accum.iter().map(|(s, a)| a.stride * *s as u32).collect();
        unsafe {
            dev.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                *self.layout,
                0,
                &[self.frame_set],
                &offsets,
            );
            let mut bound = vk::Pipeline::null();
            for (k, d) in self.draws.iter().enumerate() {
                bind_if_new(ctx, &mut bound, self.draw_pipelines[k]);
                let push = accum.map_or(&d.push, |(s, a)| &a.pushes[s][k]);
                self.draw(ctx, io, d, push, true)?;
            }
            dev.cmd_end_rendering(cmd);
        }
        Ok(())
    }
}

impl ShadePass {
    /// Draw `d` with matrices `push`, binding its material and environment sets when
    /// `materials` (the depth pre-pass binds none).
    fn draw(
        &self,
        ctx: &RecordCtx,
        io: &ShadeIo,
        d: &Draw,
        push: &ObjectPush,
        materials: bool,
    ) -> Result<()> {
        let (dev, cmd) = (&ctx.gpu.device, ctx.cmd);
        let mesh = &self.meshes[d.mesh];
        if materials {
            self.ensure_material_sets(ctx, io)?;
            self.bind_draw_env(ctx, io, d)?;
            unsafe {
                dev.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    *self.layout,
                    1,
                    &[self.material_sets[d.material]],
                    &[],
                )
            };
        }
        unsafe {
            dev.cmd_push_constants(
                cmd,
                *self.layout,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(push),
            );
            dev.cmd_bind_vertex_buffers(cmd, 0, &[mesh.vertices], &[0]);
            dev.cmd_bind_index_buffer(cmd, mesh.indices, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(cmd, mesh.index_count, 1, 0, 0, 0);
        }
        Ok(())
    }

    /// Bind draw `d`'s environment set (a mirror's own cube, else the scene's), if any.
    fn bind_draw_env(&self, ctx: &RecordCtx, io: &ShadeIo, d: &Draw) -> Result<()> {
        match (
            self.draw_env.get(d.mesh).and_then(|e| e.as_ref()),
            &self.env,
        ) {
            (Some(e), _) | (None, Some(e)) => e.bind(ctx, &io.sampled, *self.layout, 2),
            (None, None) => Ok(()),
        }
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

/// ONE + ONE: a sample added into the accumulation image; None (overwrite) with `pingpong`.
fn additive(pingpong: bool) -> Option<BlendState> {
    (!pingpong).then_some(BlendState::same(
        vk::BlendFactor::ONE,
        vk::BlendFactor::ONE,
        vk::BlendOp::ADD,
    ))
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

/// The frame and material set layouts, and the pipeline layout (with the environment's set 2
/// where the pass binds one).
fn layouts(
    gpu: &Gpu,
    s: &ShadeSetup,
    accumulating: bool,
) -> Result<(
    [Owned<vk::DescriptorSetLayout>; 2],
    Owned<vk::PipelineLayout>,
)> {
    let dev = &gpu.device;
    let frame_type = if accumulating {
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
        // 5, 6: the height and normal maps' own samplers.
        vk::DescriptorSetLayoutBinding::default()
            .binding(5)
            .descriptor_type(vk::DescriptorType::SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT),
        vk::DescriptorSetLayoutBinding::default()
            .binding(6)
            .descriptor_type(vk::DescriptorType::SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT),
    ];
    let set_layout = |bindings: &[vk::DescriptorSetLayoutBinding]| -> Result<_> {
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
        Ok(gpu.own(unsafe { dev.create_descriptor_set_layout(&info, None)? }))
    };
    let set_layouts = [
        set_layout(&frame_bindings)?,
        set_layout(&material_bindings)?,
    ];
    let push_ranges = [vk::PushConstantRange {
        // The fragment stage reads the normal matrix for bump mapping.
        stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        offset: 0,
        size: std::mem::size_of::<ObjectPush>() as u32,
    }];
    let mut all_layouts = vec![*set_layouts[0], *set_layouts[1]];
    let env_layout = s
        .env
        .as_ref()
        .or(s.draw_env.iter().flatten().next())
        .map(|e| *e.layout);
    all_layouts.extend(env_layout);
    let layout = gpu.own(unsafe {
        dev.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default()
                .set_layouts(&all_layouts)
                .push_constant_ranges(&push_ranges),
            None,
        )?
    });
    Ok((set_layouts, layout))
}

/// A pipeline's (state, shader variant, cull mode): state 0 opaque (or the accumulation's
/// additive state), then the blend states, then the logic ops.
type PipelineKey = (usize, ShadeVariant, u32);

/// The faces draw `d` culls: the back ones where it may, which are the clockwise ones unless
/// the view or the model matrix mirrors the winding.
fn cull_mode(s: &ShadeSetup, d: &Draw) -> vk::CullModeFlags {
    if !d.cull_back {
        return vk::CullModeFlags::NONE;
    }
    let model = glam::Mat4::from_cols_array_2d(&d.push.model);
    let flipped = (s.frame.counts[1] == 1) != (model.determinant() < 0.0);
    if flipped {
        vk::CullModeFlags::FRONT
    } else {
        vk::CullModeFlags::BACK
    }
}

/// Every pipeline by key, and each draw's.
type Pipelines = (Vec<(PipelineKey, Owned<vk::Pipeline>)>, Vec<vk::Pipeline>);

/// The variant draw `d` uses: its material's features, the frame's lights and fog, and the
/// lookup its set 2 serves.
fn draw_variant(s: &ShadeSetup, d: &Draw) -> ShadeVariant {
    let m = &s.materials[d.material];
    let set = s
        .draw_env
        .get(d.mesh)
        .and_then(|e| e.as_ref())
        .or(s.env.as_ref());
    let reflect = match set {
        Some(e) if e.flat_mirror => variant::REFLECT_FLAT_MIRROR,
        Some(_) => m.uniforms.reflection[1] as u32,
        None => 0,
    };
    // With its back faces culled, every fragment of a draw whose model keeps the winding
    // faces the eye by winding, so the two-sided flip never fires (a mirrored view culls the
    // other faces and flips the test with them); a model that turns the winding over keeps it.
    let keeps_winding = glam::Mat4::from_cols_array_2d(&d.push.model).determinant() >= 0.0;
    ShadeVariant {
        one_sided: d.cull_back && keeps_winding,
        footprint: m.footprint,
        sun: set.is_some_and(|e| e.sun) && (1..=3).contains(&reflect),
        ..ShadeVariant::of(
            &s.frame,
            &m.uniforms,
            m.texture.is_some(),
            reflect,
            s.oit.is_some(),
        )
    }
}

/// One pipeline per (state, shader variant) the draws use, and each draw's.
fn pipelines(
    gpu: &Gpu,
    s: &ShadeSetup,
    layout: vk::PipelineLayout,
    samples: Option<&SampleData>,
) -> Result<Pipelines> {
    // State 0 is opaque (or, when accumulating, additive with an EQUAL test against the
    // depth pre-pass); 1.. are the blend states, then the logic ops.
    let oit = s.oit.is_some();
    // An OIT pass draws its (translucent) draws with state 0 into both targets, blended.
    let oit_formats = [s.color_format, crate::passes::oit::REVEALAGE_FORMAT];
    let oit_blends = crate::passes::oit::BLENDS.map(Some);
    let folds_background = samples.is_some_and(|d| d.folds_background());
    let draw_keys: Vec<PipelineKey> = s
        .draws
        .iter()
        .map(|d| {
            let v = ShadeVariant {
                minus_background: folds_background && d.pipeline == 0,
                ..draw_variant(s, d)
            };
            (d.pipeline, v, cull_mode(s, d).as_raw())
        })
        .collect();
    let mut keys = draw_keys.clone();
    keys.sort_unstable();
    keys.dedup();
    // On a failure the pipelines made before drop.
    let mut pipelines: Vec<(PipelineKey, Owned<vk::Pipeline>)> = Vec::new();
    for &(state, var, cull) in &keys {
        let (vert, frag) = var.modules()?;
        let mut g = GraphicsDesc {
            name: "shade opaque",
            vert: &vert,
            frag: &frag,
            layout,
            color_formats: &[s.color_format],
            depth_format: Some(s.depth_format),
            depth_test: Some(vk::CompareOp::GREATER), // reversed Z: near is 1
            depth_write: false,
            blend: None,
            logic_op: None,
            input: VertexInput::Attributes(MESH_LAYOUT, var.attributes()),
            cull: vk::CullModeFlags::from_raw(cull),
        };
        match state {
            0 if oit => g.color_formats = &oit_formats,
            0 if samples.is_some() => {
                match samples.is_some_and(|d| d.pre_pass) {
                    true => g.depth_test = Some(vk::CompareOp::EQUAL), // the pre-pass's front-most
                    false => g.depth_write = true, // the painter's order: the first is front-most
                }
                g.blend = additive(samples.is_some_and(|d| d.pingpong));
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
        let made = if oit && state == 0 {
            gpu.create_graphics_pipeline_blends(&g, &oit_blends)
        } else {
            gpu.create_graphics_pipeline(&g)
        };
        pipelines.push(((state, var, cull), made?));
    }
    let draw_pipelines = draw_keys
        .iter()
        .map(|key| {
            pipelines
                .iter()
                .find(|(k, _)| k == key)
                .expect("made above")
                .1
                .raw()
        })
        .collect();
    Ok((pipelines, draw_pipelines))
}

/// The pool, the frame set and one set per material.
fn descriptor_sets(
    gpu: &Gpu,
    set_layouts: [vk::DescriptorSetLayout; 2],
    n: u32,
) -> Result<(Owned<vk::DescriptorPool>, Vec<vk::DescriptorSet>)> {
    let dev = &gpu.device;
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
            descriptor_count: 3 * n.max(1),
        },
    ];
    let pool = gpu.own(unsafe {
        dev.create_descriptor_pool(
            &vk::DescriptorPoolCreateInfo::default()
                .max_sets(n + 1)
                .pool_sizes(&sizes),
            None,
        )?
    });
    let mut layouts = vec![set_layouts[0]];
    layouts.extend(std::iter::repeat_n(set_layouts[1], n as usize));
    let sets = unsafe {
        dev.allocate_descriptor_sets(
            &vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(*pool)
                .set_layouts(&layouts),
        )?
    };
    Ok((pool, sets))
}
