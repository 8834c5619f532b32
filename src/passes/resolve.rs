//! The accumulation resolve (glAccum's RETURN): output = scale * (sum - less), the one
//! division, written in the output's format and clamped to its finite range
//! (`range::format_max`: a filter's or a composite's sum past 65504 stays finite in half
//! float). A view's refinement step resolves a sum that started at all samples x background
//! but holds only the first `end`: the background of the samples still to come goes first.

use crate::graph::execute::RecordCtx;
use crate::graph::{FrameDesc, ImageId, PassKind};
use crate::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use anyhow::Result;

/// What a RETURN multiplies the sum by, and takes out of it first.
#[derive(Clone, Debug)]
pub enum Scale {
    /// `value * sum`: glAccum's RETURN with its value (filters, composites).
    By(f32),
    /// The mean of the first `end` of `total` samples; a sum that started at `total` x
    /// `background` (folded; else [0; 4]) takes the `total - end` still to come back out.
    Mean {
        end: End,
        total: u32,
        background: [f32; 4],
    },
}

/// How many samples a mean's sum holds: fixed, or each run's window's (a refinement frame).
#[derive(Clone, Debug)]
pub enum End {
    Fixed(u32),
    Window,
}

/// The shader's push constants.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ResolvePush {
    scale: [f32; 4],
    less: [f32; 4],
    /// The output format's largest finite value.
    limit: [f32; 4],
}

/// glAccum's RETURN: `output = scale * (sum - less)`.
#[derive(Clone)]
pub struct Resolve {
    pub sum: ImageId,
    pub output: ImageId,
    pub scale: Scale,
}

impl FullscreenPass for Resolve {
    type Push = ResolvePush;

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        let frag = crate::shaders::ACCUM_RESOLVE_FRAG;
        Fullscreen::new("resolve", PassKind::Resolve, frag)
            .input(self.sum)
            .target(self.output)
    }

    fn record(&self, ctx: &RecordCtx, r: &Drawing<ResolvePush>) -> Result<()> {
        let (scale, less) = match &self.scale {
            Scale::By(value) => (*value, [0.0; 4]),
            Scale::Mean {
                end,
                total,
                background,
            } => {
                let end = match end {
                    End::Fixed(n) => *n,
                    End::Window => ctx.window.unwrap_or_default().end,
                }
                .max(1);
                let to_come = total.saturating_sub(end) as f32;
                (1.0 / end as f32, background.map(|c| c * to_come))
            }
        };
        let limit = [crate::range::format_max(ctx.desc.image(self.output).format); 4];
        r.draw(&ResolvePush {
            scale: [scale; 4],
            less,
            limit,
        });
        Ok(())
    }
}
