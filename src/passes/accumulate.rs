//! The accumulation buffer: an RGBA32F image that sub-frames are added into.
//!
//! Two things live here:
//! - [`SamplePass`]: one sample of the scene shaded straight into the accumulation image with
//!   ONE/ONE blending (after that sample's depth pre-pass, src/passes/depth.rs, with an EQUAL
//!   test so each pixel adds exactly its front-most fragment once). The 32-bit accumulator is
//!   touched once per covered pixel per sample, and no sub-frame image exists at all.
//! - [`AccumOpPass`]: the glAccum operations as full-screen passes on the accumulation image,
//!   the building block: ACCUM (acc += s src), LOAD (acc = s src), MULT (acc *= s) and
//!   ADD (acc += v); RETURN is the resolve (src/passes/resolve.rs).

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node, NodeGraph, Prepared};
use crate::passes::fullscreen::{constant_pipeline, scaled_pipeline, FullscreenPipeline};
use crate::passes::shade::node::{accumulating, destroy_shared};
use crate::passes::shade::{ShadePass, ShadeView};
use crate::vk::pipeline::BlendState;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

use std::rc::Rc;

pub use crate::features::{can_blend, ACCUM_FORMAT};

const ADD: BlendState =
    BlendState::same(vk::BlendFactor::ONE, vk::BlendFactor::ONE, vk::BlendOp::ADD);

/// Begin rendering to `target` alone, loading it, or clearing it to `clear`.
pub(crate) fn begin_color(ctx: &RecordCtx, target: ImageId, clear: Option<[f32; 4]>) -> Result<()> {
    let color = [vk::RenderingAttachmentInfo::default()
        .image_view(ctx.attachment_view(target, 0, 0)?)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(if clear.is_some() {
            vk::AttachmentLoadOp::CLEAR
        } else {
            vk::AttachmentLoadOp::LOAD
        })
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue {
            color: vk::ClearColorValue {
                float32: clear.unwrap_or([0.0; 4]),
            },
        })];
    let info = vk::RenderingInfo::default()
        .render_area(vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: ctx.extent(target, 0),
        })
        .layer_count(1)
        .color_attachments(&color);
    unsafe { ctx.gpu.device.cmd_begin_rendering(ctx.cmd, &info) };
    Ok(())
}

/// One glAccum operation on the accumulation image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AccumOp {
    /// `GL_ACCUM`: acc += scale * source.
    Accumulate { source: ImageId, scale: f32 },
    /// `GL_LOAD`: acc = scale * source.
    Load { source: ImageId, scale: f32 },
    /// `GL_MULT`: acc *= scale.
    Multiply { scale: f32 },
    /// `GL_ADD`: acc += value.
    Add { value: [f32; 4] },
}

/// A glAccum operation as a full-screen pass (fixed-function blending does the arithmetic
/// in the accumulation image's 32-bit float).
pub struct AccumOpPass {
    pub accum: ImageId,
    pub op: AccumOp,
    scaled: Option<FullscreenPipeline>,
    constant: Option<(vk::PipelineLayout, vk::Pipeline)>,
}

impl AccumOpPass {
    pub fn declare(frame: &FrameDesc, accum: ImageId, op: AccumOp) -> PassDesc {
        let (access, discard) = match op {
            AccumOp::Load { .. } => (Access::ColorAttachmentWrite, true),
            _ => (Access::ColorAttachmentBlend, false),
        };
        let mut uses = vec![ImageUse {
            image: accum,
            range: Subresource::mip(0),
            access,
            discard,
        }];
        if let AccumOp::Accumulate { source, .. } | AccumOp::Load { source, .. } = op {
            uses.push(ImageUse::sampled(frame, source));
        }
        let name = match op {
            AccumOp::Accumulate { .. } => "accum",
            AccumOp::Load { .. } => "accum load",
            AccumOp::Multiply { .. } => "accum mult",
            AccumOp::Add { .. } => "accum add",
        };
        PassDesc {
            name: name.into(),
            kind: PassKind::Accumulate,
            uses,
            root: false,
            disabled: None,
            pure: false,
        }
    }

    pub fn new(gpu: &Gpu, accum: ImageId, format: vk::Format, op: AccumOp) -> Result<Self> {
        let (scaled, constant) = match op {
            AccumOp::Accumulate { .. } => (Some(scaled_pipeline(gpu, format, Some(ADD))?), None),
            AccumOp::Load { .. } => (Some(scaled_pipeline(gpu, format, None)?), None),
            AccumOp::Multiply { .. } => {
                // dst * src, src = the scale.
                let mult = BlendState::same(
                    vk::BlendFactor::ZERO,
                    vk::BlendFactor::SRC_COLOR,
                    vk::BlendOp::ADD,
                );
                (
                    None,
                    Some(constant_pipeline(gpu, format, None, Some(mult))?),
                )
            }
            AccumOp::Add { .. } => (None, Some(constant_pipeline(gpu, format, None, Some(ADD))?)),
        };
        Ok(AccumOpPass {
            accum,
            op,
            scaled,
            constant,
        })
    }
}

/// A glAccum operation on `accum` as a node.
pub struct AccumStep {
    pub accum: ImageId,
    pub op: AccumOp,
}

impl Node for AccumStep {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        AccumOpPass::declare(frame, self.accum, self.op)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(self.accum).format;
        Ok(Box::new(AccumOpPass::new(
            ctx.gpu, self.accum, format, self.op,
        )?))
    }
}

impl Pass for AccumOpPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        match self.op {
            AccumOp::Accumulate { source, scale } | AccumOp::Load { source, scale } => {
                self.scaled.as_ref().expect("scaled pipeline").draw(
                    ctx,
                    &[source],
                    self.accum,
                    true,
                    bytemuck::bytes_of(&[scale; 4]),
                )
            }
            AccumOp::Multiply { scale } => self.constant_draw(ctx, [scale; 4]),
            AccumOp::Add { value } => self.constant_draw(ctx, value),
        }
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        if let Some(s) = self.scaled {
            s.destroy(gpu);
        }
        if let Some((layout, pipeline)) = self.constant {
            unsafe {
                gpu.device.destroy_pipeline(pipeline, None);
                gpu.device.destroy_pipeline_layout(layout, None);
            }
        }
    }
}

impl AccumOpPass {
    fn constant_draw(&self, ctx: &RecordCtx, value: [f32; 4]) -> Result<()> {
        let (layout, pipeline) = self.constant.expect("constant pipeline");
        let dev = &ctx.gpu.device;
        begin_color(ctx, self.accum, None)?;
        unsafe {
            ctx.gpu.set_viewport(ctx.cmd, ctx.extent(self.accum, 0));
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            dev.cmd_push_constants(
                ctx.cmd,
                layout,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&value),
            );
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
            dev.cmd_end_rendering(ctx.cmd);
        }
        Ok(())
    }
}

/// Sample `sample` of `view` (an accumulating shade view): shaded and added into
/// `view.targets.color`, the accumulation image (with `pingpong`, the sample's own image,
/// which an [`AccumAdd`] then adds in).
pub struct Sample {
    pub sample: usize,
    pub pingpong: bool,
    /// The sample's depth pre-pass ran (EQUAL test); else the sample writes its own depth,
    /// its objects drawn in the painter's order (`Features::sample_order`).
    pub pre_pass: bool,
    /// Without the pre-pass: store the depth for a later pass (the sample's OIT).
    pub keep_depth: bool,
    pub view: Rc<ShadeView>,
    /// Each run's window moves the sample (`RenderOptions::windowed`).
    pub windowed: bool,
}

pub struct SamplePass {
    shade: Rc<ShadePass>,
    sample: SampleSlot,
    keep_depth: bool,
}

impl Node for Sample {
    /// The sample reads the pre-pass depth (EQUAL test), or without one clears and writes
    /// its own, and adds into the accumulation image; the first sample clears it (so it
    /// discards the old contents). With `pingpong` (no blending) it clears and writes its
    /// own image.
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let (sample, pingpong) = (self.sample, self.pingpong);
        let targets = self.view.targets;
        let mut uses = vec![
            ImageUse {
                image: targets.color,
                range: Subresource::mip(0),
                access: if pingpong {
                    Access::ColorAttachmentWrite
                } else {
                    Access::ColorAttachmentBlend
                },
                discard: sample == 0 || pingpong, // cleared
            },
            ImageUse {
                image: targets.depth,
                range: Subresource::mip(0),
                access: match self.pre_pass {
                    true => Access::DepthAttachmentRead,
                    false => Access::DepthAttachmentWrite,
                },
                discard: !self.pre_pass, // cleared
            },
        ];
        uses.extend(
            self.view
                .sampled
                .iter()
                .map(|&t| ImageUse::sampled(frame, t)),
        );
        PassDesc {
            name: format!("accumulate {sample}"),
            kind: PassKind::Accumulate,
            uses,
            root: false,
            disabled: None,
            pure: false,
        }
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(SamplePass {
            shade: accumulating(ctx, &self.view)?,
            sample: SampleSlot {
                slot: self.sample,
                windowed: self.windowed,
            },
            keep_depth: self.keep_depth,
        }))
    }
}

impl Pass for SamplePass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let Some(sample) = self.sample.sample(ctx.window) else {
            return Ok(()); // past the window's end this run
        };
        self.shade
            .record_sample(ctx, sample, sample == 0, self.keep_depth)
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        destroy_shared(self.shade, gpu);
    }
}

/// Without RGBA32F blending: `target = previous + sample` (or `sample` alone for the first),
/// alternating between two RGBA32F images so that no pass reads what it writes.
pub struct AddPass {
    pub sources: Vec<ImageId>,
    pub target: ImageId,
    pipe: FullscreenPipeline,
}

/// Without RGBA32F blending: sample `sample`'s image added to the previous sum into `target`.
pub struct AccumAdd {
    pub sample_image: ImageId,
    /// None for the first sample.
    pub previous: Option<ImageId>,
    pub target: ImageId,
    pub sample: usize,
}

impl Node for AccumAdd {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        AddPass::declare(
            frame,
            self.sample_image,
            self.previous,
            self.target,
            self.sample,
        )
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let pass = AddPass::new(ctx.gpu, self.sample_image, self.previous, self.target)?;
        Ok(Box::new(pass))
    }
}

impl AddPass {
    /// `previous` is None for the first sample.
    pub fn declare(
        frame: &FrameDesc,
        sample_image: ImageId,
        previous: Option<ImageId>,
        target: ImageId,
        sample: usize,
    ) -> PassDesc {
        let mut uses: Vec<ImageUse> = previous
            .into_iter()
            .chain([sample_image])
            .map(|image| ImageUse::sampled(frame, image))
            .collect();
        uses.push(ImageUse {
            image: target,
            range: Subresource::mip(0),
            access: Access::ColorAttachmentWrite,
            discard: true, // every pixel written
        });
        PassDesc {
            name: format!("accumulate add {sample}"),
            kind: PassKind::Accumulate,
            uses,
            root: false,
            disabled: None,
            pure: false,
        }
    }

    pub fn new(
        gpu: &Gpu,
        sample_image: ImageId,
        previous: Option<ImageId>,
        target: ImageId,
    ) -> Result<Self> {
        let (sources, pipe) = match previous {
            None => (
                vec![sample_image],
                scaled_pipeline(gpu, ACCUM_FORMAT, None)?,
            ),
            Some(p) => (
                vec![p, sample_image],
                FullscreenPipeline::with_sources(
                    gpu,
                    "accumulate add",
                    crate::shaders::ACCUM_ADD_FRAG,
                    ACCUM_FORMAT,
                    None,
                    None,
                    0,
                    2,
                )?,
            ),
        };
        Ok(AddPass {
            sources,
            target,
            pipe,
        })
    }
}

impl Pass for AddPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // The first sample is copied (scale 1, exact); later ones added.
        let one = [1.0f32; 4];
        let push: &[u8] = if self.sources.len() == 1 {
            bytemuck::bytes_of(&one)
        } else {
            &[]
        };
        self.pipe.draw(ctx, &self.sources, self.target, false, push)
    }

    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipe.destroy(gpu);
    }
}

/// One step of [`run_ops`]: an operation whose source (if any) is `sources[i]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OpStep {
    Accumulate { source: usize, scale: f32 },
    Load { source: usize, scale: f32 },
    Multiply { scale: f32 },
    Add { value: [f32; 4] },
}

/// Run glAccum operations through the frame graph on a `width` x `height` accumulation image
/// of `accum_format`: upload each `(format, bytes)` source, clear the accumulator to zero, apply `steps` in order, then RETURN with `ret_scale` into an RGBA32F image that is
/// read back. The harness the operations are tested with against [`crate::accum::reference`].
pub fn run_ops(
    gpu: &Gpu,
    width: u32,
    height: u32,
    accum_format: vk::Format,
    sources: &[(vk::Format, Vec<u8>)],
    steps: &[OpStep],
    ret_scale: f32,
) -> Result<crate::image_io::Rgba32f> {
    use crate::graph::ImageDesc;
    use crate::passes::upload::{Texels, Upload};
    let mut g = NodeGraph::new();
    let image = |g: &mut NodeGraph, name: String, format| {
        g.desc
            .add_image(ImageDesc::transient(name, format, width, height))
    };
    let src_ids: Vec<ImageId> = (0..sources.len())
        .map(|i| image(&mut g, format!("source {i}"), sources[i].0))
        .collect();
    let accum = image(&mut g, "accumulation".into(), accum_format);
    let out = image(&mut g, "returned".into(), ACCUM_FORMAT);
    for (i, (_, bytes)) in sources.iter().enumerate() {
        g.add(Upload {
            image: src_ids[i],
            texels: Texels::Owned(bytes.clone()),
        });
    }
    // Start from zero (glClear of the accumulation buffer).
    g.add(Clear { image: accum });
    for s in steps {
        let op = match *s {
            OpStep::Accumulate { source, scale } => AccumOp::Accumulate {
                source: src_ids[source],
                scale,
            },
            OpStep::Load { source, scale } => AccumOp::Load {
                source: src_ids[source],
                scale,
            },
            OpStep::Multiply { scale } => AccumOp::Multiply { scale },
            OpStep::Add { value } => AccumOp::Add { value },
        };
        g.add(AccumStep { accum, op });
    }
    g.add(crate::passes::resolve::Resolve {
        sum: accum,
        output: out,
        scale: crate::passes::resolve::Scale::By(ret_scale),
    });
    g.add(crate::passes::output::Output {
        image: out,
        band_bytes: None,
    });
    let prepared = Prepared::new(gpu, g, None)?;
    let result = prepared.run(gpu).map(|_| {
        let bytes = prepared.readback().expect("an output pass");
        crate::passes::output::decode_texels(ACCUM_FORMAT, width, height, bytes)
    });
    prepared.destroy(gpu);
    result
}

/// Clears `image` to zero (glClear of the accumulation buffer).
pub struct Clear {
    pub image: ImageId,
}

impl Node for Clear {
    fn declare(&self, _frame: &FrameDesc) -> PassDesc {
        PassDesc {
            name: "accum clear".into(),
            kind: PassKind::Accumulate,
            uses: vec![ImageUse {
                image: self.image,
                range: Subresource::mip(0),
                access: Access::ColorAttachmentWrite,
                discard: true,
            }],
            root: false,
            disabled: None,
            pure: false,
        }
    }

    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(ClearPass { image: self.image }))
    }
}

/// Clears an image to zero through a render pass's load op.
struct ClearPass {
    image: ImageId,
}

impl Pass for ClearPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        begin_color(ctx, self.image, Some([0.0; 4]))?;
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
        Ok(())
    }

    fn destroy(self: Box<Self>, _gpu: &Gpu) {}
}
