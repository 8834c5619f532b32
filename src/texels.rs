//! Texels ready to upload: mip 0 of a texture in the format it is uploaded in, from 8-bit or
//! float images.

use crate::image_io;
use ash::vk;

/// Mip 0 of a texture, in the format it is uploaded in.
#[derive(Clone, Debug)]
pub struct TextureData {
    pub width: u32,
    pub height: u32,
    pub format: vk::Format,
    pub bytes: Vec<u8>,
    /// How many NaN/Inf texels were replaced on load (hard case 20: none reaches the output).
    pub sanitized: usize,
}

impl TextureData {
    pub const WHITE_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

    pub fn white() -> Self {
        TextureData {
            width: 1,
            height: 1,
            format: Self::WHITE_FORMAT,
            bytes: vec![255; 4],
            sanitized: 0,
        }
    }

    /// 8-bit texels: stored values, decoded by the sampler when the format is sRGB.
    pub fn from_rgba8(img: &image_io::Rgba8, srgb: bool) -> Self {
        TextureData {
            width: img.width,
            height: img.height,
            format: if srgb {
                vk::Format::R8G8B8A8_SRGB
            } else {
                vk::Format::R8G8B8A8_UNORM
            },
            bytes: img.pixels.iter().flatten().copied().collect(),
            sanitized: 0,
        }
    }

    /// Linear float texels as RGBA16F, with NaN and Inf replaced so filtering stays finite.
    pub fn from_rgba32f(img: &image_io::Rgba32f) -> Self {
        let mut img = img.clone();
        let sanitized = image_io::sanitize(&mut img);
        let bytes = img
            .pixels
            .iter()
            .flatten()
            .flat_map(|&v| half::f16::from_f32(v).to_le_bytes())
            .collect();
        TextureData {
            width: img.width,
            height: img.height,
            format: vk::Format::R16G16B16A16_SFLOAT,
            bytes,
            sanitized,
        }
    }
}
