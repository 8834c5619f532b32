//! Present: the frame's output blitted into the acquired swapchain image (`specula view`).
//! The swapchain image is an external image of the graph, imported acquired and left
//! presented ([`Access::Present`], PRESENT_SRC_KHR), so its barriers come from the compiler
//! like every other image's. A blit converts the format (linear float or sRGB into an sRGB
//! swapchain; the stored bits, already sRGB-encoded, into a UNORM one) and scales when the
//! window has been resized since the frame was declared.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, ImageDesc, ImageId, ImageRef, PassBuilder};
use crate::graph::{PassKind, Read, Subresource, Write};
use crate::node::{BuildCtx, Node};
use anyhow::Result;
use ash::vk;

/// The swapchain image as the graph declares it: supplied by the caller at each run.
pub fn swapchain_image(format: vk::Format, width: u32, height: u32) -> ImageDesc {
    let present = Some(Access::Present);
    ImageDesc::imported("swapchain", format, width, height, present, present).external()
}

/// Blit `source` (all of it) over all of `target`.
pub struct Present {
    pub source: ImageId,
    pub target: ImageId,
}

impl Node for Present {
    type Io = PresentPass;

    fn declare(&self, frame: &FrameDesc) -> Declared<PresentPass> {
        let one = Subresource::mip(0);
        let mut p = PassBuilder::new(frame, "present", PassKind::Present);
        let source = p.read(self.source, one, Access::BlitSrc);
        let target = p.discard_write(self.target, one, Access::BlitDst);
        p.root();
        p.finish(PresentPass { source, target })
    }

    fn build(&self, io: &PresentPass, _ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(*io))
    }
}

/// The blit's handles.
#[derive(Clone, Copy)]
pub struct PresentPass {
    source: ImageRef<Read>,
    target: ImageRef<Write>,
}

fn corner(e: vk::Extent2D) -> vk::Offset3D {
    vk::Offset3D {
        x: e.width as i32,
        y: e.height as i32,
        z: 1,
    }
}

impl Pass for PresentPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let layers = vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let (from, to) = (ctx.extent(&self.source, 0), ctx.extent(&self.target, 0));
        let region = [vk::ImageBlit2::default()
            .src_subresource(layers)
            .src_offsets([vk::Offset3D::default(), corner(from)])
            .dst_subresource(layers)
            .dst_offsets([vk::Offset3D::default(), corner(to)])];
        // Nearest: the same size is a copy, and a scaled frame is only shown until the next.
        let info = vk::BlitImageInfo2::default()
            .src_image(ctx.image(&self.source)?)
            .src_image_layout(Access::BlitSrc.info().layout)
            .dst_image(ctx.image(&self.target)?)
            .dst_image_layout(Access::BlitDst.info().layout)
            .regions(&region)
            .filter(vk::Filter::NEAREST);
        unsafe { ctx.gpu.device.cmd_blit_image2(ctx.cmd, &info) };
        Ok(())
    }
}
