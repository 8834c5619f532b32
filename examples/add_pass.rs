//! Adding a pass (docs/architecture.md, "Adding a pass"): a node declared and built in one
//! place, added to a frame graph with an output, run, and its result read back.
//!
//! The pass, `Fill`, clears an image to a colour with `vkCmdClearColorImage` (what glClear
//! does to a buffer). Its `declare` says what it writes and how (`Access::ClearDst`); the
//! graph compiler turns that into the image's layout and every barrier around the pass, and
//! the hazard check replays them in debug builds. Its `build` makes the pass's GPU objects
//! (none here) and runs only if the compiled plan keeps the pass: nothing reads a culled
//! pass's image, so it is never built.
//!
//! Run: `cargo run --example add_pass` (with `SPECULA_VALIDATE=1`: the validation layer and
//! synchronization validation on; the example fails on any message).

use anyhow::{ensure, Result};
use ash::vk;
use specula::graph::execute::{Pass, RecordCtx};
use specula::graph::Subresource;
use specula::graph::{Access, FrameDesc, ImageDesc, ImageId, ImageUse, PassDesc, PassKind};
use specula::node::{BuildCtx, Node, NodeGraph, Prepared};
use specula::passes::output::{decode_texels, Output};
use specula::vk::{Gpu, GpuOptions};

/// The node: what the frame declares. Plain data, no GPU objects.
struct Fill {
    image: ImageId,
    color: [f32; 4],
}

impl Node for Fill {
    /// Pure: the pass as the graph sees it (`specula graph` calls this without a GPU).
    fn declare(&self, _frame: &FrameDesc) -> PassDesc {
        // The kind groups passes in `specula graph` and `bench`; a clear goes with the
        // accumulation passes, as the accumulation buffer's own clear does.
        let mut pass = PassDesc::new("fill", PassKind::Accumulate);
        pass.uses.push(ImageUse {
            image: self.image,
            range: Subresource::mip(0),
            access: Access::ClearDst,
            discard: true, // every texel is written: the old contents need not be kept
        });
        pass
    }

    /// The pass's GPU objects, only for a pass the plan keeps.
    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(FillPass {
            image: self.image,
            color: self.color,
        }))
    }
}

/// The built pass: records its commands each frame.
struct FillPass {
    image: ImageId,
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
        unsafe {
            ctx.gpu.device.cmd_clear_color_image(
                ctx.cmd,
                ctx.image(self.image),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &color,
                &[range],
            )
        };
        Ok(())
    }

    fn destroy(self: Box<Self>, _gpu: &Gpu) {} // owns no GPU objects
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
    g.add(Fill { image, color });
    g.add(Output {
        image,
        band_bytes: None,
    });

    // Compile (barriers, lifetimes), check for hazards, build the kept passes, run.
    let prepared = Prepared::new(&gpu, g, None)?;
    println!(
        "{}",
        specula::graph::to_json(&prepared.desc, &prepared.plan)
    );
    let result = prepared.run(&gpu).map(|_| {
        let bytes = prepared.readback().expect("an output pass");
        decode_texels(format, width, height, bytes)
    });
    prepared.destroy(&gpu);
    let pixels = result?;
    ensure!(
        pixels.pixels.iter().all(|p| *p == color),
        "the filled image is not {color:?}"
    );
    let messages = gpu.messages();
    ensure!(
        messages.is_empty(),
        "the validation layer reported: {:?}",
        messages.iter().map(|m| m.to_string()).collect::<Vec<_>>()
    );
    println!("{width}x{height} texels filled with {color:?}, read back exactly");
    Ok(())
}
