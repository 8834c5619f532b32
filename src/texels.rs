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

    /// Linear float texels as RGBA16F, with NaN and Inf replaced so filtering stays finite,
    /// and finite values clamped to the format's range ([`to_half`]): a valid texel above
    /// 65504 (a real sky's sun) would otherwise become Inf, and Inf NaN once filtered.
    pub fn from_rgba32f(img: &image_io::Rgba32f) -> Self {
        let mut img = img.clone();
        let sanitized = image_io::sanitize(&mut img);
        let bytes = img
            .pixels
            .iter()
            .flatten()
            .flat_map(|&v| to_half(v).to_le_bytes())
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

/// The largest finite value of RGBA16F.
pub const HALF_MAX: f32 = 65504.0;

/// A finite f32 as the nearest half, clamped to [-65504, 65504] first (the README's range
/// rule: a finite value stored in a narrower float format becomes that format's largest
/// finite value, never Inf). NaN stays NaN (callers sanitize first).
pub fn to_half(v: f32) -> half::f16 {
    half::f16::from_f32(v.clamp(-HALF_MAX, HALF_MAX))
}

impl TextureData {
    /// A bump height map at full precision: its first channel as R32_SFLOAT, the value the
    /// sampler would have returned (sRGB-decoded for an sRGB texture). Filtered and
    /// mipmapped in f32, the central differences of an 8-bit ramp stay exact: lavapipe filters
    /// 8-bit texels to 8-bit results, which quantised them into stripes (issue 11 item 3), and
    /// RGBA16F would still leave 6% steps near h = 1. Formats it does not know stay as they are.
    pub fn to_height(&self) -> TextureData {
        let values: Vec<f32> = match self.format {
            vk::Format::R8G8B8A8_UNORM => self
                .bytes
                .chunks_exact(4)
                .map(|t| t[0] as f32 / 255.0)
                .collect(),
            vk::Format::R8G8B8A8_SRGB => self
                .bytes
                .chunks_exact(4)
                .map(|t| image_io::srgb8_to_linear(t[0]))
                .collect(),
            vk::Format::R16G16B16A16_SFLOAT => self
                .bytes
                .chunks_exact(8)
                .map(|t| half::f16::from_le_bytes([t[0], t[1]]).to_f32())
                .collect(),
            _ => return self.clone(),
        };
        TextureData {
            width: self.width,
            height: self.height,
            format: vk::Format::R32_SFLOAT,
            bytes: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            sanitized: self.sanitized,
        }
    }
}
