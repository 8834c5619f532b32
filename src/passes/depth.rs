//! The depth pre-pass of one accumulation sample: every object at that sample's camera and
//! time into the depth image, so the sample's shading (src/passes/accumulate.rs) adds only
//! the front-most fragment of each pixel (EQUAL test).

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::passes::accumulate::destroy_shared;
use crate::passes::shade::ShadePass;
use crate::vk::Gpu;
use anyhow::Result;
use std::rc::Rc;

pub struct DepthPass {
    pub shade: Rc<ShadePass>,
    pub sample: usize,
}

impl DepthPass {
    pub fn declare(depth: ImageId, sample: usize) -> PassDesc {
        PassDesc {
            name: format!("depth {sample}"),
            kind: PassKind::Shade,
            uses: vec![ImageUse {
                image: depth,
                range: Subresource::mip(0),
                access: Access::DepthAttachmentWrite,
                discard: true, // cleared
            }],
            root: false,
            disabled: None,
        }
    }
}

impl Pass for DepthPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        self.shade.record_depth(ctx, self.sample)
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        destroy_shared(self.shade, gpu);
    }
}
