//! The depth pre-pass of one accumulation sample: every object at that sample's camera and
//! time into the depth image, so the sample's shading (src/passes/accumulate.rs) adds only
//! the front-most fragment of each pixel (EQUAL test).

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::shade::node::{accumulating, destroy_shared};
use crate::passes::shade::{ShadePass, ShadeView};
use crate::vk::Gpu;
use anyhow::Result;
use std::rc::Rc;

/// Sample `sample`'s depth pre-pass into `view`'s depth target.
pub struct SampleDepth {
    pub sample: usize,
    pub view: Rc<ShadeView>,
    /// Some draw alpha-tests (a glTF MASK material): the pass samples the view's textures.
    pub alpha_tested: bool,
    /// Each run's window moves the sample (`RenderOptions::windowed`).
    pub windowed: bool,
}

pub struct DepthPass {
    shade: Rc<ShadePass>,
    sample: SampleSlot,
}

impl Node for SampleDepth {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let (depth, sample) = (self.view.targets.depth, self.sample);
        let mut uses = vec![ImageUse {
            image: depth,
            range: Subresource::mip(0),
            access: Access::DepthAttachmentWrite,
            discard: true, // cleared
        }];
        if self.alpha_tested {
            let sampled = self.view.sampled.iter();
            uses.extend(sampled.map(|&t| ImageUse::sampled(frame, t)));
        }
        PassDesc {
            name: format!("depth {sample}"),
            kind: PassKind::Shade,
            uses,
            root: false,
            disabled: None,
            pure: false,
        }
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(DepthPass {
            shade: accumulating(ctx, &self.view)?,
            sample: SampleSlot {
                slot: self.sample,
                windowed: self.windowed,
            },
        }))
    }
}

impl Pass for DepthPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        match self.sample.sample(ctx.window) {
            Some(sample) => self.shade.record_depth(ctx, sample),
            None => Ok(()), // past the window's end this run
        }
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        destroy_shared(self.shade, gpu);
    }
}
