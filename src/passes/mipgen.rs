//! Mip generation by a chain of blits: level N is a linear blit of level N-1.
//!
//! Each level is its own graph pass, so the barrier between reading level N-1 (transfer
//! source) and writing level N (transfer destination) is an ordinary graph barrier.
//! Level sizes are max(floor(w/2), 1) x max(floor(h/2), 1): 5x3 -> 2x1 -> 1x1.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{mip_extent, Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder};
use crate::graph::{PassKind, Read, Subresource, Write};
use crate::node::{BuildCtx, Node};
use anyhow::Result;
use ash::vk;

pub struct MipPass {
    pub image: ImageId,
    pub level: u32,
}

pub use crate::features::can_blit_linear;

impl MipPass {
    /// One pass per level 1..mip_levels of `image`, all layers at once.
    pub fn chain(frame: &FrameDesc, image: ImageId) -> Vec<MipPass> {
        let levels = frame.image(image).mip_levels;
        (1..levels).map(|level| MipPass { image, level }).collect()
    }
}

/// A level's blit: from the level above, into the level.
#[derive(Clone, Copy)]
pub struct MipIo {
    src: ImageRef<Read>,
    dst: ImageRef<Write>,
}

impl Node for MipPass {
    type Io = MipIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<MipIo> {
        let (image, level) = (self.image, self.level);
        let d = frame.image(image);
        let range = |mip| Subresource {
            base_mip: mip,
            mip_count: 1,
            base_layer: 0,
            layer_count: d.layers,
        };
        let mut p = PassBuilder::new(frame, format!("mip {} {}", d.name, level), PassKind::Mipgen);
        let src = p.read(image, range(level - 1), Access::BlitSrc);
        let dst = p.discard_write(image, range(level), Access::BlitDst); // the whole level
        p.pure(); // its output depends on its inputs alone
        p.finish(MipIo { src, dst })
    }

    fn build(&self, io: &MipIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        if !can_blit_linear(ctx.gpu.format_features(d.format)) {
            anyhow::bail!("the device cannot build mips of {} by linear blits", d.name);
        }
        Ok(Box::new(MipBlit {
            io: *io,
            level: self.level,
        }))
    }
}

struct MipBlit {
    io: MipIo,
    level: u32,
}

impl Pass for MipBlit {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.info(&self.io.dst);
        let (sw, sh) = mip_extent(d.width, d.height, self.level - 1);
        let (dw, dh) = mip_extent(d.width, d.height, self.level);
        let layers = |mip| vk::ImageSubresourceLayers {
            aspect_mask: d.aspect(),
            mip_level: mip,
            base_array_layer: 0,
            layer_count: d.layers,
        };
        let blit = vk::ImageBlit2::default()
            .src_subresource(layers(self.level - 1))
            .src_offsets([
                vk::Offset3D::default(),
                vk::Offset3D {
                    x: sw as i32,
                    y: sh as i32,
                    z: 1,
                },
            ])
            .dst_subresource(layers(self.level))
            .dst_offsets([
                vk::Offset3D::default(),
                vk::Offset3D {
                    x: dw as i32,
                    y: dh as i32,
                    z: 1,
                },
            ]);
        let regions = [blit];
        let info = vk::BlitImageInfo2::default()
            .src_image(ctx.image(&self.io.src)?)
            .src_image_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .dst_image(ctx.image(&self.io.dst)?)
            .dst_image_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .regions(&regions)
            .filter(vk::Filter::LINEAR);
        unsafe { ctx.gpu.device.cmd_blit_image2(ctx.cmd, &info) };
        Ok(())
    }
}
