//! The accumulation resolve (glAccum's RETURN): output = scale * (sum - less), the one
//! division, written in the output's format ([`Scale`]). An accumulation's mean has
//! scale = 1 / samples; a view's refinement step resolves a sum that started at all samples x
//! background (the samples add their colour less it) but holds only the first `end`, so it
//! takes the background of the samples still to come back out first (`less`; zero elsewhere,
//! which leaves the sum's bits as they are). The result is clamped to the output format's
//! finite range (`range::format_max`), which changes nothing for a mean of shaded samples
//! but keeps a filter's or a composite's sum past 65504 from becoming Inf in a half-float
//! output.

use crate::graph::execute::{Pass, RecordCtx, SampleWindow};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::Gpu;
use anyhow::Result;

/// What a RETURN multiplies the sum by, and takes out of it first.
#[derive(Clone, Debug)]
pub enum Scale {
    /// `value * sum`: glAccum's RETURN with its value (filters, composites).
    By(f32),
    /// The mean of the first `end` samples of an accumulation sum of `total`; where the sum
    /// started at `total` x `background` (folded; [0; 4] where not), the `total - end`
    /// samples still to come take theirs back out.
    Mean {
        end: End,
        total: u32,
        background: [f32; 4],
    },
}

/// How many samples a mean's sum holds.
#[derive(Clone, Debug)]
pub enum End {
    Fixed(u32),
    /// A refinement frame's: each run's window (`RenderOptions::windowed`) gives it.
    Window,
}

impl Scale {
    /// The (scale, less) of a run given `window`.
    fn scale_less(&self, window: Option<SampleWindow>) -> (f32, [f32; 4]) {
        match self {
            Scale::By(value) => (*value, [0.0; 4]),
            Scale::Mean {
                end,
                total,
                background,
            } => {
                let end = match end {
                    End::Fixed(n) => *n,
                    End::Window => window.unwrap_or_default().end,
                }
                .max(1);
                let to_come = total.saturating_sub(end) as f32;
                (1.0 / end as f32, background.map(|c| c * to_come))
            }
        }
    }
}

pub struct ResolvePass {
    accum: ImageId,
    output: ImageId,
    scale: Scale,
    /// The output format's largest finite value.
    limit: f32,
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
}

impl Pass for ResolvePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // Every pixel is written: the old contents need not be loaded.
        let (scale, less) = self.scale.scale_less(ctx.window);
        let push = [[scale; 4], less, [self.limit; 4]];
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
    pub scale: Scale,
}

impl Node for Resolve {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        ResolvePass::declare(frame, self.sum, self.output)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(self.output).format;
        let pipeline = FullscreenPipeline::new(
            ctx.gpu,
            "resolve",
            crate::shaders::ACCUM_RESOLVE_FRAG,
            format,
            None,
            None,
            48,
        )?;
        Ok(Box::new(ResolvePass {
            accum: self.sum,
            output: self.output,
            scale: self.scale.clone(),
            limit: crate::range::format_max(format),
            pipeline,
        }))
    }
}
