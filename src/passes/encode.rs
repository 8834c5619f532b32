//! Encode: the linear shading target -> an RGBA8_UNORM image holding the bits the PNG stores
//! (sRGB-encoded colour), so logic ops and overlays can work on those bits. Declared only when
//! the scene has logic-op materials or overlays.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

/// The format of the bits image.
pub const BITS_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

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
            pure: false,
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
        self.pipe.draw(ctx, &[self.source], self.bits, false, &[])
    }
}

/// The shading target `color` encoded into the stored `bits`.
pub struct Encode {
    pub color: ImageId,
    pub bits: ImageId,
}

impl Node for Encode {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        EncodePass::declare(frame, self.color, self.bits)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(EncodePass::new(ctx.gpu, self.color, self.bits)?))
    }
}
