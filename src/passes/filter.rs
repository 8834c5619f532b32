//! `[filter]`: the image convolved by the accumulation buffer, as the OpenGL Programming Guide
//! filters an image: per tap one `glAccum(GL_ACCUM, w)` of the image shifted by whole pixels
//! (clamped to the edge), then RETURN. One pass, one full-screen draw per tap, each added by
//! ONE/ONE blending into the RGBA32F accumulation image (primitive order keeps the adds in the
//! taps' order); a last draw adds the unshifted alpha, so the image keeps its own.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    Access, FrameDesc, ImageDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::node::{BuildCtx, Node, NodeGraph};
use crate::passes::accumulate::{Clear, ACCUM_FORMAT};
use crate::passes::fullscreen::FullscreenPipeline;
use crate::passes::resolve::{Resolve, Scale};
use crate::scene::image_filter::{ImageFilter, Tap};
use crate::vk::pipeline::BlendState;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

/// The shader's push constants: one tap.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TapPush {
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

/// The taps of a filter, accumulated from `source` into `accum` (already cleared).
pub struct FilterNode {
    pub source: ImageId,
    pub accum: ImageId,
    pub taps: Vec<Tap>,
}

impl Node for FilterNode {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        PassDesc {
            name: format!("filter {} taps", self.taps.len()),
            kind: PassKind::Accumulate,
            uses: vec![
                ImageUse::sampled(frame, self.source),
                ImageUse {
                    image: self.accum,
                    range: Subresource::mip(0),
                    access: Access::ColorAttachmentBlend,
                    discard: false,
                },
            ],
            root: false,
            disabled: None,
            pure: false,
        }
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let add = BlendState::same(vk::BlendFactor::ONE, vk::BlendFactor::ONE, vk::BlendOp::ADD);
        let pipe = FullscreenPipeline::new(
            ctx.gpu,
            "filter tap",
            crate::shaders::ACCUM_SHIFT_FRAG,
            ctx.desc.image(self.accum).format,
            Some(add),
            None,
            std::mem::size_of::<TapPush>() as u32,
        )?;
        Ok(Box::new(FilterPass {
            source: self.source,
            accum: self.accum,
            taps: self.taps.clone(),
            bound: crate::scene::image_filter::bound(&self.taps),
            pipe,
        }))
    }
}

struct FilterPass {
    source: ImageId,
    accum: ImageId,
    taps: Vec<Tap>,
    /// What the taps clamp their texels to (`image_filter::bound`).
    bound: f32,
    pipe: FullscreenPipeline,
}

impl Pass for FilterPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let dev = &ctx.gpu.device;
        let _extent = self.pipe.begin(ctx, &[self.source], self.accum, true)?;
        let draw = |p: TapPush| unsafe {
            dev.cmd_push_constants(
                ctx.cmd,
                self.pipe.layout,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&p),
            );
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
        };
        for t in &self.taps {
            draw(TapPush {
                weight: t.weight,
                alpha_only: 0,
                offset: [t.dx, t.dy],
                bound: self.bound,
            });
        }
        draw(TapPush {
            weight: 0.0,
            alpha_only: 1,
            offset: [0, 0],
            bound: self.bound,
        });
        unsafe { dev.cmd_end_rendering(ctx.cmd) };
        Ok(())
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipe.destroy(gpu);
    }
}
