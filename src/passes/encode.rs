//! Encode: the linear shading target -> an RGBA8_UNORM image holding the bits the PNG stores
//! (sRGB-encoded colour), so logic ops and overlays can work on those bits. Declared only when
//! the scene has logic-op materials or overlays.

use crate::graph::execute::RecordCtx;
use crate::graph::{FrameDesc, ImageId, PassKind};
use crate::passes::fullscreen::{Drawing, Fullscreen, FullscreenPass};
use anyhow::Result;
use ash::vk;

/// The format of the bits image.
pub const BITS_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

/// The shading target `color` encoded into the stored `bits` (every pixel written).
#[derive(Clone)]
pub struct Encode {
    pub color: ImageId,
    pub bits: ImageId,
}

impl FullscreenPass for Encode {
    type Push = ();

    fn describe(&self, _: &FrameDesc) -> Fullscreen {
        Fullscreen::new("encode", PassKind::Encode, crate::shaders::ENCODE_FRAG)
            .input_level(self.color, 0)
            .target(self.bits)
    }

    fn record(&self, _: &RecordCtx, r: &Drawing<()>) -> Result<()> {
        r.draw(&());
        Ok(())
    }
}
