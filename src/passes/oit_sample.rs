//! Accumulation sample N's weighted blended OIT accumulation (`passes::oit`): the shared
//! accumulating shading pass draws the sample's translucent objects into the OIT targets.

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{FrameDesc, PassDesc};
use crate::node::{BuildCtx, Node};
use crate::passes::oit::{declare_accumulate, OitImages};
use crate::vk::Gpu;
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
    sample: SampleSlot,
}

impl Node for OitSample {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let v = &self.view;
        let mut p = declare_accumulate(frame, self.images, v.targets.depth, &v.sampled);
        p.name = format!("oit accumulate {}", self.sample);
        p
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(OitSamplePass {
            shade: crate::passes::shade::node::accumulating(ctx, &self.view)?,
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
            Some(sample) => self.shade.record_view(ctx, Some(sample)),
            None => Ok(()), // past the window's end this run
        }
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        crate::passes::shade::node::destroy_shared(self.shade, gpu);
    }
}
