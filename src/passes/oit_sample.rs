//! Accumulation sample N's weighted blended OIT accumulation (`passes::oit`): the shared
//! accumulating shading pass draws the sample's translucent objects into the OIT targets.

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Declared, FrameDesc, PassBuilder, PassKind};
use crate::node::{BuildCtx, Node};
use crate::passes::oit::OitImages;
use crate::passes::shade::{ShadeIo, ShadePass};
use anyhow::Result;

/// Accumulation sample `sample`'s OIT accumulation: `view` (an [`ShadeOutput::OitSamples`]
/// view) draws its translucent objects with the sample's camera and matrices into the OIT
/// targets, tested against the sample's pre-pass depth.
///
/// [`ShadeOutput::OitSamples`]: crate::passes::shade::ShadeOutput::OitSamples
pub struct OitSample {
    pub sample: usize,
    pub images: OitImages,
    pub view: std::rc::Rc<crate::passes::shade::ShadeView>,
    /// Each run's window moves the sample (`RenderOptions::windowed`).
    pub windowed: bool,
}

struct OitSamplePass {
    shade: std::rc::Rc<crate::passes::shade::ShadePass>,
    io: ShadeIo,
    sample: SampleSlot,
}

impl Node for OitSample {
    type Io = ShadeIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<ShadeIo> {
        let v = &self.view;
        let name = format!("oit accumulate {}", self.sample);
        let mut p = PassBuilder::new(frame, name, PassKind::Oit);
        let io = ShadePass::declare_oit(&mut p, self.images, v.targets.depth, &v.sampled);
        p.finish(io)
    }

    fn build(&self, io: &ShadeIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(OitSamplePass {
            shade: crate::passes::shade::node::accumulating(ctx, &self.view)?,
            io: io.clone(),
            sample: SampleSlot {
                slot: self.sample,
                windowed: self.windowed,
            },
        }))
    }
}

impl Pass for OitSamplePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        match self.sample.sample(ctx.window) {
            Some(sample) => self.shade.record_view(ctx, &self.io, Some(sample)),
            None => Ok(()), // past the window's end this run
        }
    }
}
