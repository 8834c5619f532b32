//! The accumulation resolve (glAccum's RETURN): output = scale * accumulation, with
//! scale = 1 / samples, the one division, written in the output's format. A view's
//! refinement step resolves a sum that started at all samples x background (the samples
//! add their colour less it) but holds only the first `end`: it takes the background of the
//! samples still to come back out first (`less`; zero elsewhere, which leaves the sum's bits
//! as they are). The result is clamped to the output format's finite range ([`limit`]), which
//! changes nothing for a mean of shaded samples but keeps a filter's or a composite's sum
//! past 65504 from becoming Inf in a half-float output.

use crate::features::SharedWindow;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

/// A refinement frame's resolve (`RenderOptions::sample_window`): each run divides the sum of
/// the window's first `end` samples by `end`; where the sum started at `total` x `background`
/// (folded), the `total - end` samples still to come take theirs back out.
#[derive(Clone, Debug)]
pub struct Refine {
    pub window: SharedWindow,
    pub total: u32,
    /// The background folded into the sum per sample ([0; 4] where it is not).
    pub background: [f32; 4],
}

impl Refine {
    /// This run's (scale, less).
    fn scale_less(&self) -> (f32, [f32; 4]) {
        let end = self.window.0.end().max(1);
        let to_come = self.total.saturating_sub(end) as f32;
        (1.0 / end as f32, self.background.map(|c| c * to_come))
    }
}

pub struct ResolvePass {
    pub accum: ImageId,
    pub output: ImageId,
    pub scale: f32,
    pub less: [f32; 4],
    /// Where set, each run's scale and less instead.
    pub refine: Option<Refine>,
    /// The output format's largest finite value.
    pub limit: f32,
    pipeline: FullscreenPipeline,
}

/// The largest finite value `format` stores: 65504 for 16-bit floats, f32::MAX otherwise
/// (normalized formats clamp to [0, 1] as they store).
pub fn limit(format: vk::Format) -> f32 {
    match format {
        vk::Format::R16G16B16A16_SFLOAT | vk::Format::R16_SFLOAT | vk::Format::R16G16_SFLOAT => {
            65504.0
        }
        _ => f32::MAX,
    }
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
            48,
        )?;
        Ok(ResolvePass {
            accum,
            output,
            scale,
            less,
            refine: None,
            limit: limit(output_format),
            pipeline,
        })
    }
}

impl Pass for ResolvePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // Every pixel is written: the old contents need not be loaded.
        let (scale, less) = match &self.refine {
            Some(r) => r.scale_less(),
            None => (self.scale, self.less),
        };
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
    pub scale: f32,
    pub less: [f32; 4],
    /// A refinement frame's: the window's scale and less, each run.
    pub refine: Option<Refine>,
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
        Ok(Box::new(ResolvePass {
            refine: self.refine.clone(),
            ..pass
        }))
    }
}
