//! Encode: the linear shading target -> an RGBA8_UNORM image holding the bits the PNG stores
//! (sRGB-encoded colour), so logic ops and overlays can work on those bits. Declared only when
//! the scene has logic-op materials or overlays.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::vk::pipeline::{GraphicsDesc, VertexInput};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;
use std::cell::Cell;

/// The format of the bits image.
pub const BITS_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

/// A fullscreen-triangle pipeline reading one texture (texelFetch) into one colour target.
pub struct FullscreenPipeline {
    set_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub pipeline: vk::Pipeline,
    pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
    sampler: vk::Sampler,
    written: Cell<bool>,
}

impl FullscreenPipeline {
    pub fn new(
        gpu: &Gpu,
        name: &str,
        frag: &[u8],
        target: vk::Format,
        logic_op: Option<vk::LogicOp>,
        push_size: u32,
    ) -> Result<Self> {
        let dev = &gpu.device;
        let bindings = [
            vk::DescriptorSetLayoutBinding::default()
                .binding(0)
                .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
            vk::DescriptorSetLayoutBinding::default()
                .binding(1)
                .descriptor_type(vk::DescriptorType::SAMPLER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT),
        ];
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
            vert: crate::shaders::FULLSCREEN_POS_VERT,
            frag,
            layout,
            color_formats: &[target],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend: None,
            logic_op,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        })?;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: 1,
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
            written: Cell::new(false),
        })
    }

    /// Point the set at `source` (once), begin rendering into `target` (loaded or not) and
    /// bind; the caller pushes constants, sets the scissor and draws 3 vertices.
    pub fn begin(
        &self,
        ctx: &RecordCtx,
        source: ImageId,
        target: ImageId,
        load: bool,
    ) -> Result<vk::Extent2D> {
        let dev = &ctx.gpu.device;
        if !self.written.get() {
            let image = [vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: ctx.sampled_view(source)?,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }];
            let sampler = [vk::DescriptorImageInfo {
                sampler: self.sampler,
                image_view: vk::ImageView::null(),
                image_layout: vk::ImageLayout::UNDEFINED,
            }];
            let writes = [
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(0)
                    .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                    .image_info(&image),
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(1)
                    .descriptor_type(vk::DescriptorType::SAMPLER)
                    .image_info(&sampler),
            ];
            unsafe { dev.update_descriptor_sets(&writes, &[]) };
            self.written.set(true);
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

pub struct EncodePass {
    pub source: ImageId,
    pub bits: ImageId,
    pipe: FullscreenPipeline,
}

impl EncodePass {
    pub fn declare(frame: &FrameDesc, source: ImageId, bits: ImageId) -> PassDesc {
        let _ = frame;
        PassDesc {
            name: "encode".into(),
            kind: PassKind::Encode,
            uses: vec![
                ImageUse {
                    image: source,
                    range: Subresource::mip(0),
                    access: Access::FragmentSampled,
                    discard: false,
                },
                ImageUse {
                    image: bits,
                    range: Subresource::mip(0),
                    access: Access::ColorAttachmentWrite,
                    discard: true, // every pixel written
                },
            ],
            root: false,
            disabled: None,
        }
    }

    pub fn new(gpu: &Gpu, source: ImageId, bits: ImageId) -> Result<Self> {
        Ok(EncodePass {
            source,
            bits,
            pipe: FullscreenPipeline::new(
                gpu,
                "encode",
                crate::shaders::ENCODE_FRAG,
                BITS_FORMAT,
                None,
                0,
            )?,
        })
    }
}

impl Pass for EncodePass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipe.destroy(gpu);
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let _extent = self.pipe.begin(ctx, self.source, self.bits, false)?;
        unsafe {
            ctx.gpu.device.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            ctx.gpu.device.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }
}
