//! `[filter]`: the image convolved by the accumulation buffer, as the OpenGL Programming Guide
//! filters an image: per tap one `glAccum(GL_ACCUM, w)` of the image shifted by whole pixels
//! (clamped to the edge), then RETURN. One pass, one full-screen draw per tap, each added by
//! ONE/ONE blending into the RGBA32F accumulation image (primitive order keeps the adds in the
//! taps' order); a last draw adds the unshifted alpha, so the image keeps its own.

use crate::graph::execute::RecordCtx;
use crate::graph::{FrameDesc, ImageDesc, ImageId, PassKind};
use crate::node::NodeGraph;
use crate::passes::accumulate::{Clear, ACCUM_FORMAT};
use crate::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use crate::passes::resolve::{Resolve, Scale};
use crate::scene::image_filter::{ImageFilter, Tap};
use crate::vk::pipeline::BlendState;
use anyhow::Result;
use ash::vk;

/// The shader's push constants: one tap.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TapPush {
    weight: f32,
    alpha_only: i32,
    offset: [i32; 2],
    /// Texels are clamped to +-bound before the multiply (`ImageFilter::bound`).
    bound: f32,
}

/// Declare the filter of `source` (the shaded image): clear, the taps, RETURN into a new
/// image of `source`'s format, which it returns (the frame's output from then on).
pub fn declare(g: &mut NodeGraph, filter: &ImageFilter, source: ImageId) -> ImageId {
    let d = g.desc.image(source).clone();
    let accum = g.desc.add_image(ImageDesc::transient(
        "filter accumulation",
        ACCUM_FORMAT,
        d.width,
        d.height,
    ));
    let out = g.desc.add_image(ImageDesc::transient(
        "filtered", d.format, d.width, d.height,
    ));
    g.add(Clear { image: accum });
    g.add(FilterNode {
        source,
        accum,
        taps: filter.taps(),
    });
    g.add(Resolve {
        sum: accum,
        output: out,
        scale: Scale::By(1.0),
    });
    out
}

/// The taps of a filter, accumulated from `source` into `accum` (already cleared) by ONE/ONE
/// blending.
#[derive(Clone)]
pub struct FilterNode {
    pub source: ImageId,
    pub accum: ImageId,
    pub taps: Vec<Tap>,
}

impl FullscreenPass for FilterNode {
    type Push = TapPush;

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        let add = BlendState::same(vk::BlendFactor::ONE, vk::BlendFactor::ONE, vk::BlendOp::ADD);
        let name = format!("filter {} taps", self.taps.len());
        Fullscreen::new(name, PassKind::Accumulate, crate::shaders::ACCUM_SHIFT_FRAG)
            .input(self.source)
            .blend_onto(self.accum, add)
    }

    fn record(&self, _: &RecordCtx, r: &Drawing<TapPush>) -> Result<()> {
        let bound = crate::scene::image_filter::bound(&self.taps);
        for t in &self.taps {
            r.draw(&TapPush {
                weight: t.weight,
                alpha_only: 0,
                offset: [t.dx, t.dy],
                bound,
            });
        }
        r.draw(&TapPush {
            weight: 0.0,
            alpha_only: 1,
            offset: [0, 0],
            bound,
        });
        Ok(())
    }
}
