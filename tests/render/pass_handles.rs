//! A pass records only what it declared: the executor checks every image and view a pass
//! records with against the pass's declared uses (debug builds, every test), so a pass that
//! clears an image through a handle it did not declare fails with an error naming it, and
//! the same pass recording through its own handle runs.

use crate::common;
use anyhow::Result;
use ash::vk;
use specula::graph::execute::{Pass, RecordCtx};
use specula::graph::{Access, Declared, FrameDesc, ImageDesc, ImageId, ImageRef, PassBuilder};
use specula::graph::{PassKind, Subresource, Write};
use specula::node::{BuildCtx, Node, NodeGraph, Prepared};
use specula::passes::output::Output;

/// Clears `image`; with `cheat`, clears `other` instead, through a handle minted by a
/// declaration that is not this pass's.
struct Clear {
    name: &'static str,
    image: ImageId,
    other: ImageId,
    cheat: bool,
}

impl Node for Clear {
    type Io = ImageRef<Write>;

    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Write>> {
        let mut p = PassBuilder::new(frame, self.name, PassKind::Accumulate);
        let image = p.discard_write(self.image, Subresource::mip(0), Access::ClearDst);
        p.finish(image)
    }

    fn build(&self, io: &ImageRef<Write>, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let target = match self.cheat {
            false => *io,
            true => {
                let mut elsewhere = PassBuilder::new(ctx.desc, "elsewhere", PassKind::Accumulate);
                elsewhere.discard_write(self.other, Subresource::mip(0), Access::ClearDst)
            }
        };
        Ok(Box::new(ClearPass { target }))
    }
}

struct ClearPass {
    target: ImageRef<Write>,
}

impl Pass for ClearPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let range = vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .level_count(1)
            .layer_count(1);
        let color = vk::ClearColorValue { float32: [1.0; 4] };
        let image = ctx.image(&self.target)?;
        let layout = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
        unsafe { (ctx.gpu.device).cmd_clear_color_image(ctx.cmd, image, layout, &color, &[range]) };
        Ok(())
    }
}

fn run(gpu: &specula::vk::Gpu, cheat: bool) -> Result<()> {
    let mut g = NodeGraph::new();
    let format = vk::Format::R8G8B8A8_UNORM;
    let image = g
        .desc
        .add_image(ImageDesc::transient("declared", format, 4, 4));
    let other = g
        .desc
        .add_image(ImageDesc::transient("other", format, 4, 4));
    // `other` has a writer of its own; the pass under test declares only `image`.
    g.add(Clear {
        name: "clear other",
        image: other,
        other: image,
        cheat: false,
    });
    g.add(Clear {
        name: "clear",
        image,
        other,
        cheat,
    });
    // Both images are read back, so the plan allocates both and keeps both clears.
    for image in [image, other] {
        g.add(Output {
            image,
            band_bytes: None,
        });
    }
    let prepared = Prepared::new(gpu, g, None)?;
    prepared.run(gpu).map(|_| ())
}

#[test]
#[cfg(debug_assertions)]
fn a_pass_recording_an_image_it_did_not_declare_fails() {
    let gpu = common::gpu();
    run(&gpu, false).expect("the honest pass runs");
    let err = format!(
        "{:#}",
        run(&gpu, true).expect_err("the cheating pass is refused")
    );
    assert!(
        err.contains("pass clear records image 1") && err.contains("did not declare"),
        "{err}"
    );
    common::assert_clean(&gpu);
}
