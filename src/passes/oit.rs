//! Weighted blended order-independent transparency (McGuire and Bavoil, JCGT 2013), for
//! `output.transparency = "weighted"`: after the shade pass has drawn the opaque objects, the
//! translucent ones are drawn in any order into an RGBA16F accumulation target (ONE, ONE:
//! sum of (C a, a) w) and an R16F revealage target (ZERO, ONE_MINUS_SRC_COLOR: prod(1 - a)),
//! depth-tested against the opaque depth without writing it (the shading pass in OIT mode,
//! `passes::shade`); then [`CompositePass`] blends the weighted average over the opaque
//! colour. An accumulation sample's own OIT pass is `passes::oit_sample`.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Declared, FrameDesc, ImageDesc, ImageId, PassKind};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::{Fullscreen, FullscreenIo, FullscreenPipeline};
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::{Gpu, Owned};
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

/// The composite: C = (1 - r) avg + r Cd over the shade pass's colour (the stored alpha
/// kept), then the alpha as coverage: "over" of 1 - r, A = (1 - r) + r Ad, in a second draw
/// of its own pipeline (so the colour's factors and bits stay those of the revealage itself).
pub struct CompositePass {
    io: FullscreenIo,
    pipe: FullscreenPipeline<u32>,
    alpha: Owned<vk::Pipeline>,
}

/// The options of the composite's colour draw: C = (1 - r) avg + r Cd, the shader writing
/// alpha = r (push constant 0).
fn composite(images: OitImages, color: ImageId) -> Fullscreen {
    let mut over = BlendState::same(
        vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
        vk::BlendFactor::SRC_ALPHA,
        vk::BlendOp::ADD,
    );
    over.alpha = Some(KEEP);
    let frag = crate::shaders::OIT_COMPOSITE_FRAG;
    Fullscreen::new("oit composite", PassKind::Oit, frag)
        .input(images.accum)
        .input(images.revealage)
        .blend_onto(color, over)
}

impl CompositePass {
    pub fn new(gpu: &Gpu, io: FullscreenIo, format: vk::Format) -> Result<Self> {
        let pipe = FullscreenPipeline::new(gpu, io.options(), format)?;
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
            layout: *pipe.layout,
            color_formats: &[format],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend: Some(coverage),
            logic_op: None,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        });
        Ok(CompositePass {
            io,
            alpha: alpha?,
            pipe,
        })
    }
}

impl Pass for CompositePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // Both draws in one rendering: rasterization order puts the alpha after the colour.
        self.pipe
            .record(ctx, &self.io.inputs, &self.io.target, |r| {
                r.draw(&0);
                r.bind(*self.alpha);
                r.draw(&1);
                Ok(())
            })
    }
}

/// The OIT targets composited over `color`.
pub struct OitComposite {
    pub images: OitImages,
    pub color: ImageId,
}

impl Node for OitComposite {
    type Io = FullscreenIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<FullscreenIo> {
        composite(self.images, self.color).declare(frame)
    }

    fn build(&self, io: &FullscreenIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(self.color).format;
        Ok(Box::new(CompositePass::new(ctx.gpu, io.clone(), format)?))
    }
}
