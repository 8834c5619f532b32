//! Overlay: the lecture's write_block, a texture written at a pixel position of the 8-bit
//! output's stored bits with one of the 16 writing modes (the pipeline's logic op; `copy` is a
//! plain blit). One pass per `[[overlays]]` entry, after everything else.

use crate::graph::execute::RecordCtx;
use crate::graph::{FrameDesc, ImageId, PassKind};
use crate::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use anyhow::Result;
use ash::vk;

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

/// `scene.overlays[index]`, its texture in `image` (mip 0 read), written onto `bits` at the
/// output pixel `at` (the block's texel (0, 0)) with the logic op `op`.
#[derive(Clone)]
pub struct Overlay {
    pub index: usize,
    pub image: ImageId,
    pub bits: ImageId,
    pub at: [i32; 2],
    pub op: vk::LogicOp,
}

impl FullscreenPass for Overlay {
    /// The block's position, and whether its texture is sRGB (its texels are re-encoded to
    /// their stored values).
    type Push = [i32; 4];

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        let frag = crate::shaders::OVERLAY_FRAG;
        Fullscreen::new(format!("overlay {}", self.index), PassKind::Overlay, frag)
            .input_level(self.image, 0)
            .logic_op_onto(self.bits, self.op) // the logic op reads the bits
    }

    fn record(&self, ctx: &RecordCtx, r: &Drawing<[i32; 4]>) -> Result<()> {
        let b = ctx.desc.image(self.image);
        let srgb = b.format == vk::Format::R8G8B8A8_SRGB;
        let extent = r.extent();
        if let Some(rect) = clip(self.at, [b.width, b.height], [extent.width, extent.height]) {
            r.scissor(rect);
            r.draw(&[self.at[0], self.at[1], i32::from(srgb), 0]);
        }
        Ok(())
    }
}
