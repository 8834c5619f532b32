//! Adding a pass (docs/architecture.md, "Adding a pass"): passes declared and built in one
//! place, added to a frame graph with an output, run, and their result read back.
//!
//! Two passes, the two ways to write one:
//! - `Fill`, a [`Node`]: clears an image to a colour with `vkCmdClearColorImage` (what glClear
//!   does to a buffer). Its `declare` says what it writes and how (`Access::ClearDst`) and
//!   returns the handle of that use; the graph compiler turns the use into the image's layout
//!   and every barrier around the pass, and the hazard check replays them in debug builds.
//!   Its `build` gets the handle back and makes the pass that records with it (debug builds
//!   check that it records only what it declared); it runs only if the compiled plan keeps
//!   the pass.
//! - `Scale`, a [`FullscreenPass`]: one fragment shader over the target, its input and
//!   target named by options, its push constants a `#[repr(C)]` Pod struct. The node, the
//!   handles, the pipeline and the descriptor set come from `passes::fullscreen`.
//!
//! Run: `cargo run --example add_pass` (with `SPECULA_VALIDATE=1`: the validation layer and
//! synchronization validation on; the example fails on any message).

use anyhow::{ensure, Result};
use ash::vk;
use specula::graph::execute::{Pass, RecordCtx};
use specula::graph::{Access, Declared, FrameDesc, ImageDesc, ImageId, ImageRef, PassBuilder};
use specula::graph::{PassKind, Subresource, Write};
use specula::node::{BuildCtx, Node, NodeGraph, Prepared};
use specula::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use specula::passes::output::{decode_texels, Output};
use specula::vk::{Gpu, GpuOptions};

/// The node: what the frame declares. Plain data, no GPU objects.
struct Fill {
    image: ImageId,
    color: [f32; 4],
}

impl Node for Fill {
    /// The handle the declaration returns and the built pass records with.
    type Io = ImageRef<Write>;

    /// Pure: the pass as the graph sees it (`specula graph` calls this without a GPU).
    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Write>> {
        // The kind groups passes in `specula graph` and `bench`; a clear goes with the
        // accumulation passes, as the accumulation buffer's own clear does.
        let mut pass = PassBuilder::new(frame, "fill", PassKind::Accumulate);
        // Every texel is written: the old contents need not be kept.
        let image = pass.discard_write(self.image, Subresource::mip(0), Access::ClearDst);
        pass.finish(image)
    }

    /// The pass's GPU objects (none here), only for a pass the plan keeps.
    fn build(&self, image: &ImageRef<Write>, _ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(FillPass {
            image: *image,
            color: self.color,
        }))
    }
}

/// The built pass: records its commands each frame, naming the image by its handle.
struct FillPass {
    image: ImageRef<Write>,
    color: [f32; 4],
}

impl Pass for FillPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        // The barrier before this pass has put the image in TRANSFER_DST_OPTIMAL, as
        // `Access::ClearDst` asks.
        let range = vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .level_count(1)
            .layer_count(1);
        let color = vk::ClearColorValue {
            float32: self.color,
        };
        let image = ctx.image(&self.image)?;
        let layout = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
        let cmd = ctx.cmd;
        unsafe { (ctx.gpu.device).cmd_clear_color_image(cmd, image, layout, &color, &[range]) };
        Ok(())
    }
}

/// A fullscreen pass: `output = scale * input`, through the accumulation buffer's scaled
/// shader (it reads its texel at the pixel and multiplies by a vec4 push constant).
#[derive(Clone)]
struct Scale {
    input: ImageId,
    output: ImageId,
    scale: f32,
}

/// The shader's push constants, as it declares them.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ScalePush {
    scale: [f32; 4],
}

impl FullscreenPass for Scale {
    type Push = ScalePush;

    fn describe(&self, _frame: &FrameDesc) -> Fullscreen {
        let frag = specula::shaders::ACCUM_SCALED_FRAG;
        Fullscreen::new("scale", PassKind::Resolve, frag)
            .input(self.input) // binding 0, sampled whole
            .target(self.output) // every pixel written
    }

    fn record(&self, _ctx: &RecordCtx, r: &Drawing<ScalePush>) -> Result<()> {
        r.draw(&ScalePush {
            scale: [self.scale; 4],
        });
        Ok(())
    }
}

fn main() -> Result<()> {
    let gpu = Gpu::new(&GpuOptions::from_env())?;
    let (width, height) = (16, 8);
    let format = vk::Format::R32G32B32A32_SFLOAT;
    let color = [0.25, 0.5, 1.0, 1.0];

    // The frame: an image, the pass that writes it, and the output pass that reads it back
    // (a root: the only reason anything runs).
    let mut g = NodeGraph::new();
    let image = g
        .desc
        .add_image(ImageDesc::transient("filled", format, width, height));
    let scaled = g
        .desc
        .add_image(ImageDesc::transient("scaled", format, width, height));
    g.add(Fill { image, color });
    g.add(Scale {
        input: image,
        output: scaled,
        scale: 0.5,
    });
    g.add(Output {
        image: scaled,
        band_bytes: None,
    });

    // Compile (barriers, lifetimes), check for hazards, build the kept passes, run.
    let prepared = Prepared::new(&gpu, g, None)?;
    println!(
        "{}",
        specula::graph::to_json(&prepared.desc, &prepared.plan)
    );
    let pixels = prepared.run(&gpu).map(|_| {
        let bytes = prepared.readback().expect("an output pass");
        decode_texels(format, width, height, bytes)
    })?;
    // Everything the passes and the executor made is released as `prepared` drops.
    drop(prepared);
    let half = color.map(|c| c * 0.5);
    ensure!(
        pixels.pixels.iter().all(|p| *p == half),
        "the filled and scaled image is not {half:?}"
    );
    let messages = gpu.messages();
    ensure!(
        messages.is_empty(),
        "the validation layer reported: {:?}",
        messages.iter().map(|m| m.to_string()).collect::<Vec<_>>()
    );
    println!(
        "{width}x{height} texels filled with {color:?}, scaled to {half:?}, read back exactly"
    );
    Ok(())
}
