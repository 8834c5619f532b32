//! The accumulation resolve (glAccum's RETURN): output = scale * accumulation, with
//! scale = 1 / samples, the one division, written in the output's format. A view's
//! refinement step resolves a sum that started at all samples x background (the samples
//! add their colour less it) but holds only the first `end`: it takes the background of the
//! samples still to come back out first (`less`; zero elsewhere, which leaves the sum's bits
//! as they are).

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

pub struct ResolvePass {
    pub accum: ImageId,
    pub output: ImageId,
    pub scale: f32,
    pub less: [f32; 4],
    pipeline: FullscreenPipeline,
}

impl ResolvePass {
    pub fn declare(frame: &FrameDesc, accum: ImageId, output: ImageId) -> PassDesc {
        PassDesc {
            name: "resolve".into(),
            kind: PassKind::Resolve,
            uses: vec![
                ImageUse::sampled(frame, accum),
                ImageUse {
                    image: output,
                    range: Subresource::mip(0),
                    access: Access::ColorAttachmentWrite,
                    discard: true, // every pixel written
                },
            ],
            root: false,
            disabled: None,
            pure: false,
        }
    }

    pub fn new(
        gpu: &Gpu,
        accum: ImageId,
        output: ImageId,
        output_format: vk::Format,
        scale: f32,
        less: [f32; 4],
    ) -> Result<Self> {
        let pipeline = crate::passes::fullscreen::FullscreenPipeline::new(
            gpu,
            "resolve",
            crate::shaders::ACCUM_RESOLVE_FRAG,
            output_format,
            None,
            None,
            32,
        )?;
        Ok(ResolvePass {
            accum,
            output,
            scale,
            less,
            pipeline,
        })
    }
}

impl Pass for ResolvePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // Every pixel is written: the old contents need not be loaded.
        let push = [[self.scale; 4], self.less];
        self.pipeline.draw(
            ctx,
            &[self.accum],
            self.output,
            false,
            bytemuck::bytes_of(&push),
        )
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipeline.destroy(gpu);
    }
}

/// glAccum's RETURN: `output = scale * (sum - less)`.
pub struct Resolve {
    pub sum: ImageId,
    pub output: ImageId,
    pub scale: f32,
    pub less: [f32; 4],
}

impl Node for Resolve {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        ResolvePass::declare(frame, self.sum, self.output)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(self.output).format;
        let pass = ResolvePass::new(
            ctx.gpu,
            self.sum,
            self.output,
            format,
            self.scale,
            self.less,
        )?;
        Ok(Box::new(pass))
    }
}
