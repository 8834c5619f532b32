//! A fullscreen-triangle pipeline that reads N textures (set 0: bindings 0..N the images,
//! binding N a nearest sampler) into one colour target, with optional blending or logic op and
//! fragment push constants: the encode, overlay, glAccum, resolve and OIT composite passes
//! share it.

use crate::graph::execute::RecordCtx;
use crate::graph::ImageId;
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;
use std::cell::RefCell;

/// A fullscreen-triangle pipeline reading one texture (texelFetch) into one colour target.
pub struct FullscreenPipeline {
    set_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub pipeline: vk::Pipeline,
    pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
    sampler: vk::Sampler,
    /// How many images the set holds (bindings 0..sources).
    sources: u32,
    /// The views the set holds: written again when a source's view changes (an external
    /// image bound to another handle gets a new view, and its old one is destroyed).
    written: RefCell<Vec<vk::ImageView>>,
}

impl FullscreenPipeline {
    pub fn new(
        gpu: &Gpu,
        name: &str,
        frag: &[u8],
        target: vk::Format,
        blend: Option<BlendState>,
        logic_op: Option<vk::LogicOp>,
        push_size: u32,
    ) -> Result<Self> {
        Self::with_sources(gpu, name, frag, target, blend, logic_op, push_size, 1)
    }

    /// [`FullscreenPipeline::new`] reading `sources` images.
    #[allow(clippy::too_many_arguments)]
    pub fn with_sources(
        gpu: &Gpu,
        name: &str,
        frag: &[u8],
        target: vk::Format,
        blend: Option<BlendState>,
        logic_op: Option<vk::LogicOp>,
        push_size: u32,
        sources: u32,
    ) -> Result<Self> {
        let dev = &gpu.device;
        let binding = |b: u32, ty| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        };
        let mut bindings: Vec<_> = (0..sources)
            .map(|b| binding(b, vk::DescriptorType::SAMPLED_IMAGE))
            .collect();
        bindings.push(binding(sources, vk::DescriptorType::SAMPLER));
        let set_layout = unsafe {
            dev.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )?
        };
        let ranges = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: push_size,
        }];
        let layouts = [set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts);
        if push_size > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        let layout = unsafe { dev.create_pipeline_layout(&info, None)? };
        let pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
            name,
            vert: crate::shaders::FULLSCREEN_VERT,
            frag,
            layout,
            color_formats: &[target],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend,
            logic_op,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        })?;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: sources,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLER,
                descriptor_count: 1,
            },
        ];
        let pool = unsafe {
            dev.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1)
                    .pool_sizes(&sizes),
                None,
            )?
        };
        let set = unsafe {
            dev.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )?[0]
        };
        let sampler = unsafe {
            dev.create_sampler(
                &vk::SamplerCreateInfo::default()
                    .mag_filter(vk::Filter::NEAREST)
                    .min_filter(vk::Filter::NEAREST)
                    .max_lod(0.0),
                None,
            )?
        };
        Ok(FullscreenPipeline {
            set_layout,
            layout,
            pipeline,
            pool,
            set,
            sampler,
            sources,
            written: RefCell::new(Vec::new()),
        })
    }

    /// Point the set at `sources` (once), begin rendering into `target` (loaded or not) and
    /// bind; the caller pushes constants, sets the scissor and draws 3 vertices.
    pub fn begin(
        &self,
        ctx: &RecordCtx,
        sources: &[ImageId],
        target: ImageId,
        load: bool,
    ) -> Result<vk::Extent2D> {
        let dev = &ctx.gpu.device;
        assert_eq!(
            sources.len(),
            self.sources as usize,
            "one image per binding"
        );
        let views = sources
            .iter()
            .map(|&s| ctx.sampled_view(s))
            .collect::<Result<Vec<_>>>()?;
        if *self.written.borrow() != views {
            let images: Vec<_> = views
                .iter()
                .map(|&v| {
                    [vk::DescriptorImageInfo {
                        sampler: vk::Sampler::null(),
                        image_view: v,
                        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    }]
                })
                .collect();
            let sampler = [vk::DescriptorImageInfo {
                sampler: self.sampler,
                image_view: vk::ImageView::null(),
                image_layout: vk::ImageLayout::UNDEFINED,
            }];
            let mut writes: Vec<_> = images
                .iter()
                .enumerate()
                .map(|(b, info)| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(self.set)
                        .dst_binding(b as u32)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(info)
                })
                .collect();
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(self.sources)
                    .descriptor_type(vk::DescriptorType::SAMPLER)
                    .image_info(&sampler),
            );
            // The last run that read the set has finished (each run waits for its fence).
            unsafe { dev.update_descriptor_sets(&writes, &[]) };
            *self.written.borrow_mut() = views;
        }
        let extent = ctx.extent(target, 0);
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(target, 0, 0)?)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if load {
                vk::AttachmentLoadOp::LOAD
            } else {
                vk::AttachmentLoadOp::DONT_CARE
            })
            .store_op(vk::AttachmentStoreOp::STORE)];
        let info = vk::RenderingInfo::default()
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent,
            })
            .layer_count(1)
            .color_attachments(&color);
        unsafe {
            dev.cmd_begin_rendering(ctx.cmd, &info);
            ctx.gpu.set_viewport(ctx.cmd, extent);
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            dev.cmd_bind_descriptor_sets(
                ctx.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &[self.set],
                &[],
            );
        }
        Ok(extent)
    }

    /// One fullscreen triangle from `sources` into `target` (loaded or not) with `push`.
    pub fn draw(
        &self,
        ctx: &RecordCtx,
        sources: &[ImageId],
        target: ImageId,
        load: bool,
        push: &[u8],
    ) -> Result<()> {
        let _extent = self.begin(ctx, sources, target, load)?;
        let dev = &ctx.gpu.device;
        unsafe {
            if !push.is_empty() {
                dev.cmd_push_constants(
                    ctx.cmd,
                    self.layout,
                    vk::ShaderStageFlags::FRAGMENT,
                    0,
                    push,
                );
            }
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            dev.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }

    pub fn destroy(self, gpu: &Gpu) {
        let dev = &gpu.device;
        unsafe {
            dev.destroy_pipeline(self.pipeline, None);
            dev.destroy_pipeline_layout(self.layout, None);
            dev.destroy_descriptor_set_layout(self.set_layout, None);
            dev.destroy_descriptor_pool(self.pool, None);
            dev.destroy_sampler(self.sampler, None);
        }
    }
}

/// A full-screen pipeline that writes a push-constant colour, blended with `blend`, optionally
/// depth-tested (read only) against `depth`.
pub fn constant_pipeline(
    gpu: &Gpu,
    color_format: vk::Format,
    depth: Option<(vk::Format, vk::CompareOp)>,
    blend: Option<BlendState>,
) -> Result<(vk::PipelineLayout, vk::Pipeline)> {
    let push = [vk::PushConstantRange {
        stage_flags: vk::ShaderStageFlags::FRAGMENT,
        offset: 0,
        size: 16,
    }];
    let layout = unsafe {
        gpu.device.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&push),
            None,
        )?
    };
    let pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
        name: "accumulate constant",
        vert: crate::shaders::FULLSCREEN_VERT,
        frag: crate::shaders::ACCUM_CONST_FRAG,
        layout,
        color_formats: &[color_format],
        depth_format: depth.map(|d| d.0),
        depth_test: depth.map(|d| d.1),
        depth_write: false,
        blend,
        logic_op: None,
        input: VertexInput::None,
        cull: vk::CullModeFlags::NONE,
    })?;
    Ok((layout, pipeline))
}

/// A fullscreen pipeline writing scale * (the source's texel at the pixel) into `format`,
/// with `blend` (None: overwrite); the scale is a vec4 push constant.
pub fn scaled_pipeline(
    gpu: &Gpu,
    format: vk::Format,
    blend: Option<BlendState>,
) -> Result<FullscreenPipeline> {
    FullscreenPipeline::new(
        gpu,
        "accumulate scaled",
        crate::shaders::ACCUM_SCALED_FRAG,
        format,
        blend,
        None,
        16,
    )
}
