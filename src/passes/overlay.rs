//! Overlay: the lecture's write_block, a texture written at a pixel position of the 8-bit
//! output's stored bits with one of the 16 writing modes (the pipeline's logic op; `copy` is a
//! plain blit). One pass per `[[overlays]]` entry, after everything else.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::encode::BITS_FORMAT;
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

pub struct OverlayPass {
    pub block: ImageId,
    pub bits: ImageId,
    /// The output pixel of the block's texel (0, 0).
    pub at: [i32; 2],
    /// Whether the block's texture is sRGB (its texels are re-encoded to their stored values).
    pub srgb: bool,
    pipe: FullscreenPipeline,
}

/// The rectangle of `bits` (width x height) a block of `size` at `at` covers; None if none.
pub fn clip(at: [i32; 2], size: [u32; 2], extent: [u32; 2]) -> Option<vk::Rect2D> {
    let x0 = at[0].max(0) as i64;
    let y0 = at[1].max(0) as i64;
    let x1 = (at[0] as i64 + size[0] as i64).min(extent[0] as i64);
    let y1 = (at[1] as i64 + size[1] as i64).min(extent[1] as i64);
    (x1 > x0 && y1 > y0).then(|| vk::Rect2D {
        offset: vk::Offset2D {
            x: x0 as i32,
            y: y0 as i32,
        },
        extent: vk::Extent2D {
            width: (x1 - x0) as u32,
            height: (y1 - y0) as u32,
        },
    })
}

impl OverlayPass {
    pub fn declare(frame: &FrameDesc, index: usize, block: ImageId, bits: ImageId) -> PassDesc {
        let _ = frame;
        PassDesc {
            name: format!("overlay {index}"),
            kind: PassKind::Overlay,
            uses: vec![
                ImageUse {
                    image: block,
                    range: Subresource::mip(0),
                    access: Access::FragmentSampled,
                    discard: false,
                },
                ImageUse {
                    image: bits,
                    range: Subresource::mip(0),
                    access: Access::ColorAttachmentBlend, // the logic op reads the bits
                    discard: false,
                },
            ],
            root: false,
            disabled: None,
            pure: false,
        }
    }

    pub fn new(
        gpu: &Gpu,
        block: ImageId,
        bits: ImageId,
        at: [i32; 2],
        srgb: bool,
        op: vk::LogicOp,
    ) -> Result<Self> {
        Ok(OverlayPass {
            block,
            bits,
            at,
            srgb,
            pipe: FullscreenPipeline::new(
                gpu,
                "overlay",
                crate::shaders::OVERLAY_FRAG,
                BITS_FORMAT,
                None,
                Some(op),
                16,
            )?,
        })
    }
}

impl Pass for OverlayPass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipe.destroy(gpu);
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let extent = self.pipe.begin(ctx, &[self.block], self.bits, true)?;
        let b = ctx.desc.image(self.block);
        let dev = &ctx.gpu.device;
        unsafe {
            if let Some(rect) = clip(self.at, [b.width, b.height], [extent.width, extent.height]) {
                dev.cmd_set_scissor(ctx.cmd, 0, &[rect]);
                let push = [self.at[0], self.at[1], i32::from(self.srgb), 0];
                dev.cmd_push_constants(
                    ctx.cmd,
                    self.pipe.layout,
                    vk::ShaderStageFlags::FRAGMENT,
                    0,
                    bytemuck::bytes_of(&push),
                );
                dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            }
            dev.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }
}

/// `scene.overlays[index]`, its texture in `image`, written onto `bits`.
pub struct Overlay {
    pub index: usize,
    pub image: ImageId,
    pub bits: ImageId,
}

impl Node for Overlay {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        OverlayPass::declare(frame, self.index, self.image, self.bits)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let o = &ctx.scene().scene.overlays[self.index];
        let srgb = ctx.desc.image(self.image).format == vk::Format::R8G8B8A8_SRGB;
        let op = vk::LogicOp::from_raw(o.op as i32);
        let pass = OverlayPass::new(ctx.gpu, self.image, self.bits, o.at, srgb, op)?;
        Ok(Box::new(pass))
    }
}
