//! Mip generation by a chain of blits: level N is a linear blit of level N-1.
//!
//! Each level is its own graph pass, so the barrier between reading level N-1 (transfer
//! source) and writing level N (transfer destination) is an ordinary graph barrier.
//! Level sizes are max(floor(w/2), 1) x max(floor(h/2), 1): 5x3 -> 2x1 -> 1x1.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    mip_extent, Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::node::{BuildCtx, Node};
use crate::vk::Gpu;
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

impl Node for MipPass {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let (image, level) = (self.image, self.level);
        let d = frame.image(image);
        let range = |mip| Subresource {
            base_mip: mip,
            mip_count: 1,
            base_layer: 0,
            layer_count: d.layers,
        };
        PassDesc {
            name: format!("mip {} {}", d.name, level),
            kind: PassKind::Mipgen,
            uses: vec![
                ImageUse {
                    image,
                    range: range(level - 1),
                    access: Access::BlitSrc,
                    discard: false,
                },
                ImageUse {
                    image,
                    range: range(level),
                    access: Access::BlitDst,
                    discard: true, // the blit covers the whole level
                },
            ],
            root: false,
            disabled: None,
            pure: true, // its output depends on its inputs alone
        }
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        if !can_blit_linear(ctx.gpu.format_features(d.format)) {
            anyhow::bail!("the device cannot build mips of {} by linear blits", d.name);
        }
        Ok(Box::new(MipPass {
            image: self.image,
            level: self.level,
        }))
    }
}

impl Pass for MipPass {
    fn destroy(self: Box<Self>, _gpu: &Gpu) {}

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.desc.image(self.image);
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
        let image = ctx.image(self.image);
        let regions = [blit];
        let info = vk::BlitImageInfo2::default()
            .src_image(image)
            .src_image_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .dst_image(image)
            .dst_image_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .regions(&regions)
            .filter(vk::Filter::LINEAR);
        unsafe { ctx.gpu.device.cmd_blit_image2(ctx.cmd, &info) };
        Ok(())
    }
}
