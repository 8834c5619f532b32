//! Weighted blended order-independent transparency (McGuire and Bavoil, JCGT 2013), for
//! `output.transparency = "weighted"`: after the shade pass has drawn the opaque objects, the
//! translucent ones are drawn in any order into an RGBA16F accumulation target (ONE, ONE:
//! sum of (C a, a) w) and an R16F revealage target (ZERO, ONE_MINUS_SRC_COLOR: prod(1 - a)),
//! depth-tested against the opaque depth without writing it (the shading pass in OIT mode,
//! `passes::shade`); then [`CompositePass`] blends the weighted average over the opaque
//! colour. An accumulation sample's own OIT pass is `passes::oit_sample`.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    Access, FrameDesc, ImageDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

pub const ACCUM_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Half float rather than the paper's R8: a product of many (1 - a) keeps its precision.
pub const REVEALAGE_FORMAT: vk::Format = vk::Format::R16_SFLOAT;

/// 0 * src + 1 * dst: the destination kept, exactly (the sources are finite). The composite
/// blends all four components this way rather than masking some: a partial write mask costs
/// llvmpipe about twice the pass.
const KEEP: (vk::BlendFactor, vk::BlendFactor, vk::BlendOp) = (
    vk::BlendFactor::ZERO,
    vk::BlendFactor::ONE,
    vk::BlendOp::ADD,
);

/// The two targets' blends, in attachment order.
pub const BLENDS: [BlendState; 2] = [
    BlendState::same(vk::BlendFactor::ONE, vk::BlendFactor::ONE, vk::BlendOp::ADD),
    BlendState::same(
        vk::BlendFactor::ZERO,
        vk::BlendFactor::ONE_MINUS_SRC_COLOR,
        vk::BlendOp::ADD,
    ),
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
    uses.extend(textures.iter().map(|&t| ImageUse::sampled(frame, t)));
    PassDesc {
        name: "oit accumulate".into(),
        kind: PassKind::Oit,
        uses,
        root: false,
        disabled: None,
        pure: false,
    }
}

/// The composite: C = (1 - r) avg + r Cd over the shade pass's colour.
pub struct CompositePass {
    images: OitImages,
    color: ImageId,
    /// The colour: C = (1 - r) avg + r Cd, the stored alpha kept.
    pipe: FullscreenPipeline,
    /// Then the alpha, as coverage: "over" of 1 - r, A = (1 - r) + r Ad (its own draw, so the
    /// colour's factors and bits stay those of the revealage itself).
    alpha: vk::Pipeline,
}

impl CompositePass {
    pub fn declare(frame: &FrameDesc, images: OitImages, color: ImageId) -> PassDesc {
        let mut uses: Vec<ImageUse> = [images.accum, images.revealage]
            .into_iter()
            .map(|image| ImageUse::sampled(frame, image))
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
            pure: false,
        }
    }

    pub fn new(gpu: &Gpu, images: OitImages, color: ImageId, format: vk::Format) -> Result<Self> {
        // C = (1 - r) avg + r Cd: the shader writes alpha = r (push constant 0).
        let mut over = BlendState::same(
            vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
            vk::BlendFactor::SRC_ALPHA,
            vk::BlendOp::ADD,
        );
        over.alpha = Some(KEEP);
        let pipe = FullscreenPipeline::with_sources(
            gpu,
            "oit composite",
            crate::shaders::OIT_COMPOSITE_FRAG,
            format,
            Some(over),
            None,
            4,
            2,
        )?;
        // A = 1 * (1 - r) + (1 - (1 - r)) Ad: the shader writes alpha = 1 - r (push constant 1).
        let coverage = BlendState {
            src: vk::BlendFactor::ZERO,
            dst: vk::BlendFactor::ONE,
            op: vk::BlendOp::ADD,
            alpha: Some((
                vk::BlendFactor::ONE,
                vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
                vk::BlendOp::ADD,
            )),
            mask: vk::ColorComponentFlags::RGBA,
        };
        let alpha = gpu.create_graphics_pipeline(&GraphicsDesc {
            name: "oit composite alpha",
            vert: crate::shaders::FULLSCREEN_VERT,
            frag: crate::shaders::OIT_COMPOSITE_FRAG,
            layout: pipe.layout,
            color_formats: &[format],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend: Some(coverage),
            logic_op: None,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        });
        let alpha = match alpha {
            Ok(p) => p,
            Err(e) => {
                pipe.destroy(gpu);
                return Err(e);
            }
        };
        Ok(CompositePass {
            images,
            color,
            pipe,
            alpha,
        })
    }
}

impl Pass for CompositePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let sources = [self.images.accum, self.images.revealage];
        let _extent = self.pipe.begin(ctx, &sources, self.color, true)?;
        let dev = &ctx.gpu.device;
        let stage = vk::ShaderStageFlags::FRAGMENT;
        // Both draws in one rendering: rasterization order puts the alpha after the colour.
        unsafe {
            dev.cmd_push_constants(ctx.cmd, self.pipe.layout, stage, 0, &0u32.to_ne_bytes());
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, self.alpha);
            dev.cmd_push_constants(ctx.cmd, self.pipe.layout, stage, 0, &1u32.to_ne_bytes());
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            dev.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        unsafe { gpu.device.destroy_pipeline(self.alpha, None) };
        self.pipe.destroy(gpu);
    }
}

/// The OIT targets composited over `color`.
pub struct OitComposite {
    pub images: OitImages,
    pub color: ImageId,
}

impl Node for OitComposite {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        CompositePass::declare(frame, self.images, self.color)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(self.color).format;
        let pass = CompositePass::new(ctx.gpu, self.images, self.color, format)?;
        Ok(Box::new(pass))
    }
}
