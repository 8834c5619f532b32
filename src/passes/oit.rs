//! Weighted blended order-independent transparency (McGuire and Bavoil, JCGT 2013), for
//! `output.transparency = "weighted"`: after the shade pass has drawn the opaque objects, the
//! translucent ones are drawn in any order into an RGBA16F accumulation target (ONE, ONE:
//! sum of (C a, a) w) and an R16F revealage target (ZERO, ONE_MINUS_SRC_COLOR: prod(1 - a)),
//! depth-tested against the opaque depth without writing it (a [`ShadePass`] in OIT mode);
//! then [`CompositePass`] blends the weighted average over the opaque colour.
//!
//! [`ShadePass`]: crate::passes::shade::ShadePass

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    Access, FrameDesc, ImageDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;
use std::cell::Cell;

pub const ACCUM_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Half float rather than the paper's R8: a product of many (1 - a) keeps its precision.
pub const REVEALAGE_FORMAT: vk::Format = vk::Format::R16_SFLOAT;

/// The two targets' blends, in attachment order.
pub const BLENDS: [BlendState; 2] = [
    BlendState {
        src: vk::BlendFactor::ONE,
        dst: vk::BlendFactor::ONE,
        op: vk::BlendOp::ADD,
    },
    BlendState {
        src: vk::BlendFactor::ZERO,
        dst: vk::BlendFactor::ONE_MINUS_SRC_COLOR,
        op: vk::BlendOp::ADD,
    },
];

/// What the accumulation targets are cleared to: nothing added, everything revealed.
pub const CLEARS: [[f32; 4]; 2] = [[0.0; 4], [1.0; 4]];

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OitImages {
    pub accum: ImageId,
    pub revealage: ImageId,
}

impl OitImages {
    pub fn declare(frame: &mut FrameDesc, width: u32, height: u32) -> Self {
        OitImages {
            accum: frame.add_image(ImageDesc::transient(
                "oit accum",
                ACCUM_FORMAT,
                width,
                height,
            )),
            revealage: frame.add_image(ImageDesc::transient(
                "oit revealage",
                REVEALAGE_FORMAT,
                width,
                height,
            )),
        }
    }
}

/// The accumulation pass: clears and blends into both targets, tests against `depth`.
pub fn declare_accumulate(
    frame: &FrameDesc,
    images: OitImages,
    depth: ImageId,
    textures: &[ImageId],
) -> PassDesc {
    let mut uses: Vec<ImageUse> = [images.accum, images.revealage]
        .into_iter()
        .map(|image| ImageUse {
            image,
            range: Subresource::mip(0),
            access: Access::ColorAttachmentBlend,
            discard: true, // cleared
        })
        .collect();
    uses.push(ImageUse {
        image: depth,
        range: Subresource::mip(0),
        access: Access::DepthAttachmentRead,
        discard: false,
    });
    for &t in textures {
        uses.push(ImageUse {
            image: t,
            range: Subresource::all(frame.image(t)),
            access: Access::FragmentSampled,
            discard: false,
        });
    }
    PassDesc {
        name: "oit accumulate".into(),
        kind: PassKind::Oit,
        uses,
        root: false,
        disabled: None,
    }
}

/// The composite: C = (1 - r) avg + r Cd over the shade pass's colour.
pub struct CompositePass {
    images: OitImages,
    color: ImageId,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    sampler: vk::Sampler,
    written: Cell<bool>,
}

impl CompositePass {
    pub fn declare(frame: &FrameDesc, images: OitImages, color: ImageId) -> PassDesc {
        let mut uses: Vec<ImageUse> = [images.accum, images.revealage]
            .into_iter()
            .map(|image| ImageUse {
                image,
                range: Subresource::all(frame.image(image)),
                access: Access::FragmentSampled,
                discard: false,
            })
            .collect();
        uses.push(ImageUse {
            image: color,
            range: Subresource::mip(0),
            access: Access::ColorAttachmentBlend,
            discard: false,
        });
        PassDesc {
            name: "oit composite".into(),
            kind: PassKind::Oit,
            uses,
            root: false,
            disabled: None,
        }
    }

    pub fn new(gpu: &Gpu, images: OitImages, color: ImageId, format: vk::Format) -> Result<Self> {
        let dev = &gpu.device;
        let binding = |b: u32, ty| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        };
        let bindings = [
            binding(0, vk::DescriptorType::SAMPLED_IMAGE),
            binding(1, vk::DescriptorType::SAMPLED_IMAGE),
            binding(2, vk::DescriptorType::SAMPLER),
        ];
        let set_layout = unsafe {
            dev.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )?
        };
        let set_layouts = [set_layout];
        let layout = unsafe {
            dev.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts),
                None,
            )?
        };
        let pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
            name: "oit composite",
            vert: crate::shaders::FULLSCREEN_VERT,
            frag: crate::shaders::OIT_COMPOSITE_FRAG,
            layout,
            color_formats: &[format],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend: Some(BlendState {
                src: vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
                dst: vk::BlendFactor::SRC_ALPHA,
                op: vk::BlendOp::ADD,
            }),
            logic_op: None,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        })?;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: 2,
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
                    .set_layouts(&set_layouts),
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
        Ok(CompositePass {
            images,
            color,
            set_layout,
            layout,
            pipeline,
            pool,
            set,
            sampler,
            written: Cell::new(false),
        })
    }

    fn write_descriptors(&self, ctx: &RecordCtx) -> Result<()> {
        let view = |image| -> Result<_> {
            Ok([vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: ctx.sampled_view(image)?,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }])
        };
        let (accum, revealage) = (view(self.images.accum)?, view(self.images.revealage)?);
        let sampler = [vk::DescriptorImageInfo {
            sampler: self.sampler,
            image_view: vk::ImageView::null(),
            image_layout: vk::ImageLayout::UNDEFINED,
        }];
        fn write<'a>(
            set: vk::DescriptorSet,
            binding: u32,
            ty: vk::DescriptorType,
            info: &'a [vk::DescriptorImageInfo],
        ) -> vk::WriteDescriptorSet<'a> {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(binding)
                .descriptor_type(ty)
                .image_info(info)
        }
        let writes = [
            write(self.set, 0, vk::DescriptorType::SAMPLED_IMAGE, &accum),
            write(self.set, 1, vk::DescriptorType::SAMPLED_IMAGE, &revealage),
            write(self.set, 2, vk::DescriptorType::SAMPLER, &sampler),
        ];
        unsafe { ctx.gpu.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }
}

impl Pass for CompositePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        if !self.written.get() {
            self.write_descriptors(ctx)?;
            self.written.set(true);
        }
        let dev = &ctx.gpu.device;
        crate::passes::accumulate::begin_color(ctx, self.color, None)?;
        unsafe {
            ctx.gpu.set_viewport(ctx.cmd, ctx.extent(self.color, 0));
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            dev.cmd_bind_descriptor_sets(
                ctx.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &[self.set],
                &[],
            );
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            dev.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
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
