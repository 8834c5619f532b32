//! The accumulation buffer: an RGBA32F image that sub-frames are added into.
//!
//! Two things live here:
//! - [`SamplePass`]: one sample of the scene shaded straight into the accumulation image with
//!   ONE/ONE blending (after that sample's depth pre-pass, src/passes/depth.rs, with an EQUAL
//!   test so each pixel adds exactly its front-most fragment once). The 32-bit accumulator is
//!   touched once per covered pixel per sample, and no sub-frame image exists at all.
//! - [`AccumStep`]: the glAccum operations as full-screen passes on the accumulation image,
//!   the building block: ACCUM (acc += s src), LOAD (acc = s src), MULT (acc *= s) and
//!   ADD (acc += v); RETURN is the resolve (src/passes/resolve.rs).

use crate::features::SampleSlot;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder, PassKind};
use crate::graph::{Subresource, Write};
use crate::node::{BuildCtx, Node, NodeGraph, Prepared};
use crate::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use crate::passes::shade::node::accumulating;
use crate::passes::shade::{ShadeIo, ShadePass, ShadeView};
use crate::vk::pipeline::BlendState;
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

use std::rc::Rc;

pub use crate::features::{can_blend, ACCUM_FORMAT};

const ADD: BlendState =
    BlendState::same(vk::BlendFactor::ONE, vk::BlendFactor::ONE, vk::BlendOp::ADD);

/// Begin rendering to `target` alone, loading it, or clearing it to `clear`.
pub(crate) fn begin_color(
    ctx: &RecordCtx,
    target: &ImageRef<Write>,
    clear: Option<[f32; 4]>,
) -> Result<()> {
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

/// A glAccum operation on `accum` as a fullscreen pass (fixed-function blending does the
/// arithmetic in the accumulation image's 32-bit float): ACCUM and LOAD draw
/// scale * source, MULT multiplies by the scale (dst * src), ADD adds the value.
#[derive(Clone)]
pub struct AccumStep {
    pub accum: ImageId,
    pub op: AccumOp,
}

impl FullscreenPass for AccumStep {
    /// The scale (ACCUM, LOAD, MULT) or the value (ADD), per component.
    type Push = [f32; 4];

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        let scaled = crate::shaders::ACCUM_SCALED_FRAG;
        let constant = crate::shaders::ACCUM_CONST_FRAG;
        let kind = PassKind::Accumulate;
        let (accum, mult) = (
            self.accum,
            BlendState::same(
                vk::BlendFactor::ZERO,
                vk::BlendFactor::SRC_COLOR,
                vk::BlendOp::ADD,
            ),
        );
        match self.op {
            AccumOp::Accumulate { source, .. } => Fullscreen::new("accum", kind, scaled)
                .blend_onto(accum, ADD)
                .input(source),
            AccumOp::Load { source, .. } => Fullscreen::new("accum load", kind, scaled)
                .target(accum)
                .input(source),
            AccumOp::Multiply { .. } => {
                Fullscreen::new("accum mult", kind, constant).blend_onto(accum, mult)
            }
            AccumOp::Add { .. } => {
                Fullscreen::new("accum add", kind, constant).blend_onto(accum, ADD)
            }
        }
    }

    fn record(&self, _: &RecordCtx, r: &Drawing<[f32; 4]>) -> Result<()> {
        r.draw(&match self.op {
            AccumOp::Accumulate { scale, .. }
            | AccumOp::Load { scale, .. }
            | AccumOp::Multiply { scale } => [scale; 4],
            AccumOp::Add { value } => value,
        });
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
    io: ShadeIo,
    sample: SampleSlot,
    keep_depth: bool,
}

impl Node for Sample {
    type Io = ShadeIo;

    /// The sample reads the pre-pass depth (EQUAL test), or without one clears and writes
    /// its own, and adds into the accumulation image; the first sample clears it (so it
    /// discards the old contents). With `pingpong` (no blending) it clears and writes its
    /// own image.
    fn declare(&self, frame: &FrameDesc) -> Declared<ShadeIo> {
        let (sample, pingpong) = (self.sample, self.pingpong);
        let targets = self.view.targets;
        let mut p = PassBuilder::new(frame, format!("accumulate {sample}"), PassKind::Accumulate);
        let one = Subresource::mip(0);
        let access = match pingpong {
            true => Access::ColorAttachmentWrite,
            false => Access::ColorAttachmentBlend,
        };
        let color = p.write_use(targets.color, one, access, sample == 0 || pingpong); // cleared
        let depth = match self.pre_pass {
            true => p
                .read(targets.depth, one, Access::DepthAttachmentRead)
                .any(),
            false => p
                .discard_write(targets.depth, one, Access::DepthAttachmentWrite)
                .any(),
        };
        let sampled = crate::passes::shade::sample_all(&mut p, &self.view.sampled);
        let io = ShadeIo {
            color: Some(color.any()),
            depth,
            revealage: None,
            sampled,
        };
        p.finish(io)
    }

    fn build(&self, io: &ShadeIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(SamplePass {
            shade: accumulating(ctx, &self.view)?,
            io: io.clone(),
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
            .record_sample(ctx, &self.io, sample, sample == 0, self.keep_depth)
    }
}

/// Without RGBA32F blending: sample `sample`'s image added to the previous sum into
/// `target` (the first sample copied, scale 1, exact), alternating between two RGBA32F
/// images so that no pass reads what it writes.
#[derive(Clone)]
pub struct AccumAdd {
    pub sample_image: ImageId,
    /// None for the first sample.
    pub previous: Option<ImageId>,
    pub target: ImageId,
    pub sample: usize,
}

impl FullscreenPass for AccumAdd {
    /// The first sample's scale (the add shader reads none).
    type Push = [f32; 4];

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        let frag = match self.previous {
            None => crate::shaders::ACCUM_SCALED_FRAG,
            Some(_) => crate::shaders::ACCUM_ADD_FRAG,
        };
        let name = format!("accumulate add {}", self.sample);
        let o = Fullscreen::new(name, PassKind::Accumulate, frag);
        let o = self.previous.into_iter().fold(o, Fullscreen::input);
        o.input(self.sample_image).target(self.target) // every pixel written
    }

    fn record(&self, _: &RecordCtx, r: &Drawing<[f32; 4]>) -> Result<()> {
        r.draw(&[1.0; 4]);
        Ok(())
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
    prepared.run(gpu).map(|_| {
        let bytes = prepared.readback().expect("an output pass");
        crate::passes::output::decode_texels(ACCUM_FORMAT, width, height, bytes)
    })
}

/// Clears `image` to zero (glClear of the accumulation buffer).
pub struct Clear {
    pub image: ImageId,
}

impl Node for Clear {
    type Io = ImageRef<Write>;

    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Write>> {
        let mut p = PassBuilder::new(frame, "accum clear", PassKind::Accumulate);
        let image = p.discard_write(
            self.image,
            Subresource::mip(0),
            Access::ColorAttachmentWrite,
        );
        p.finish(image)
    }

    fn build(&self, io: &ImageRef<Write>, _ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(ClearPass { image: *io }))
    }
}

/// Clears an image to zero through a render pass's load op.
struct ClearPass {
    image: ImageRef<Write>,
}

impl Pass for ClearPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        begin_color(ctx, &self.image, Some([0.0; 4]))?;
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
        Ok(())
    }
}
