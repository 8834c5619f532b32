//! The depth pre-pass of one accumulation sample: every object at that sample's camera and
//! time into the depth image, so the sample's shading (src/passes/accumulate.rs) adds only
//! the front-most fragment of each pixel (EQUAL test).

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, PassBuilder, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::shade::node::accumulating;
use crate::passes::shade::{ShadeIo, ShadePass, ShadeView};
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
    io: ShadeIo,
    sample: SampleSlot,
}

impl Node for SampleDepth {
    type Io = ShadeIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<ShadeIo> {
        let mut p = PassBuilder::new(frame, format!("depth {}", self.sample), PassKind::Shade);
        let one = Subresource::mip(0);
        let depth = self.view.targets.depth;
        let depth = p.discard_write(depth, one, Access::DepthAttachmentWrite); // cleared
        let sampled = match self.alpha_tested {
            true => crate::passes::shade::sample_all(&mut p, &self.view.sampled),
            false => Default::default(),
        };
        let io = ShadeIo {
            color: None,
            depth: depth.any(),
            revealage: None,
            sampled,
        };
        p.finish(io)
    }

    fn build(&self, io: &ShadeIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(DepthPass {
            shade: accumulating(ctx, &self.view)?,
            io: io.clone(),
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
            Some(sample) => self.shade.record_depth(ctx, &self.io, sample),
            None => Ok(()), // past the window's end this run
        }
    }
}
