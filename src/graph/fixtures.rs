//! Small frames shared by the unit tests of several files.

use ash::vk;

use crate::graph::access::Access;
use crate::graph::compile::ImageBarrier;
use crate::graph::declare::{FrameDesc, ImageDesc, ImageId, PassDesc, PassKind, Subresource};

/// Upload level 0 of a 5x3 texture, blit levels 1 and 2 (5x3 -> 2x1 -> 1x1), then a
/// root pass samples every level.
pub fn mip_chain_5x3() -> (FrameDesc, ImageId) {
    let mut f = FrameDesc::new();
    let tex =
        f.add_image(ImageDesc::transient("tex", vk::Format::R8G8B8A8_SRGB, 5, 3).with_full_mips());
    f.add_pass(PassDesc::new("upload", PassKind::Mipgen).discard_write(
        tex,
        Subresource::mip(0),
        Access::CopyDst,
    ));
    for level in 1..3 {
        f.add_pass(
            PassDesc::new(format!("mip {level}"), PassKind::Mipgen)
                .read(tex, Subresource::mip(level - 1), Access::BlitSrc)
                .discard_write(tex, Subresource::mip(level), Access::BlitDst),
        );
    }
    let all = Subresource::all(f.image(tex));
    f.add_pass(
        PassDesc::new("shade", PassKind::Shade)
            .read(tex, all, Access::FragmentSampled)
            .root(),
    );
    (f, tex)
}

/// A frame as `specula view` runs it: shade into `color`, then blit it into the acquired
/// swapchain image (external, imported and left as [`Access::Present`]). Returns the frame,
/// `color` and the swapchain image.
pub fn present_frame() -> (FrameDesc, ImageId, ImageId) {
    let mut f = FrameDesc::new();
    let color = f.add_image(ImageDesc::transient(
        "color",
        vk::Format::R16G16B16A16_SFLOAT,
        4,
        4,
    ));
    let present = Some(Access::Present);
    let swapchain = f.add_image(
        ImageDesc::imported(
            "swapchain",
            vk::Format::B8G8R8A8_SRGB,
            4,
            4,
            present,
            present,
        )
        .external(),
    );
    let one = Subresource::mip(0);
    f.add_pass(PassDesc::new("shade", PassKind::Shade).discard_write(
        color,
        one,
        Access::ColorAttachmentWrite,
    ));
    f.add_pass(
        PassDesc::new("present", PassKind::Present)
            .read(color, one, Access::BlitSrc)
            .discard_write(swapchain, one, Access::BlitDst)
            .root(),
    );
    (f, color, swapchain)
}

/// A barrier literal for assertions.
#[allow(clippy::too_many_arguments)]
pub fn barrier(
    image: ImageId,
    range: Subresource,
    src_stage: vk::PipelineStageFlags2,
    src_access: vk::AccessFlags2,
    dst_stage: vk::PipelineStageFlags2,
    dst_access: vk::AccessFlags2,
    old_layout: vk::ImageLayout,
    new_layout: vk::ImageLayout,
) -> ImageBarrier {
    ImageBarrier {
        image,
        range,
        src_stage,
        src_access,
        dst_stage,
        dst_access,
        old_layout,
        new_layout,
    }
}

/// Mips `base..base + count` of layer 0.
pub fn mips(base: u32, count: u32) -> Subresource {
    Subresource {
        base_mip: base,
        mip_count: count,
        base_layer: 0,
        layer_count: 1,
    }
}
