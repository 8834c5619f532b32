//! Texels ready to upload: mip 0 of a texture in the format it is uploaded in (and the levels
//! a file stored, for `mipmaps = "file"`), from 8-bit or float images and KTX containers.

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
    /// Levels 1.. as the file stored them (KTX, KTX2, EXR mipmaps), each tightly packed in
    /// `format`; empty when it stored none (or they are not used: mips are then generated).
    pub mips: Vec<Vec<u8>>,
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
            mips: Vec::new(),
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
            mips: Vec::new(),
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
            mips: Vec::new(),
        }
    }

    /// A 2D texture from a container, its levels as stored; `srgb` picks the sRGB or UNORM
    /// twin of formats that have both (as for a PNG, the scene says how colour is read).
    pub fn from_container(c: crate::ktx::Container, srgb: bool) -> Self {
        let mut levels = c.levels.into_iter();
        TextureData {
            width: c.width,
            height: c.height,
            format: crate::ktx::formats::with_color_space(c.format, srgb),
            bytes: levels.next().unwrap_or_default(),
            sanitized: c.sanitized,
            mips: levels.collect(),
        }
    }

    /// Every stored level, level 0 first.
    pub fn levels(&self) -> impl Iterator<Item = &[u8]> {
        std::iter::once(&self.bytes[..]).chain(self.mips.iter().map(|m| &m[..]))
    }

    /// How many levels the file stored (1: only level 0).
    pub fn stored_levels(&self) -> u32 {
        1 + self.mips.len() as u32
    }

    /// Bytes of one texel, or of one block of a block-compressed format.
    pub fn block_bytes(&self) -> u64 {
        crate::ktx::formats::layout(self.format).map_or(4, |l| l.bytes as u64)
    }

    /// Whether the format is block-compressed (its mips cannot be generated here).
    pub fn compressed(&self) -> bool {
        crate::ktx::formats::layout(self.format).is_some_and(|l| l.compressed())
    }

    /// One channel (0 to 3: r, g, b, a) of every level as a one-channel texture: 16-bit
    /// UNORM stays R16_UNORM (filtered at 16 bits), anything else becomes R32_SFLOAT holding
    /// what the sampler returned (sRGB colour decoded, alpha linear), as [`Self::to_height`].
    /// Errors name the format when it is compressed or lacks the channel.
    pub fn channel(&self, c: usize) -> Result<TextureData, String> {
        use crate::ktx::formats;
        let n = formats::channels(self.format).ok_or_else(|| {
            format!(
                "a channel of {:?} cannot be taken (block-compressed)",
                self.format
            )
        })?;
        if c >= n {
            return Err(format!(
                "{:?} has no channel {}",
                self.format,
                ["r", "g", "b", "a"][c]
            ));
        }
        let unorm16 = matches!(
            self.format,
            vk::Format::R16_UNORM | vk::Format::R16G16_UNORM | vk::Format::R16G16B16A16_UNORM
        );
        let format = if unorm16 {
            vk::Format::R16_UNORM
        } else {
            vk::Format::R32_SFLOAT
        };
        let pick = |level: &[u8]| -> Vec<u8> {
            let px = formats::decode(self.format, level).unwrap_or_default();
            let one: Vec<[f32; 4]> = px.iter().map(|p| [p[c], 0.0, 0.0, 1.0]).collect();
            formats::encode(format, &one).unwrap_or_default()
        };
        Ok(TextureData {
            width: self.width,
            height: self.height,
            format,
            bytes: pick(&self.bytes),
            sanitized: self.sanitized,
            mips: self.mips.iter().map(|m| pick(m)).collect(),
        })
    }
}

pub use crate::range::{to_half, HALF_MAX};

impl TextureData {
    /// A bump height map at full precision: its first channel as R32_SFLOAT, the value the
    /// sampler would have returned (sRGB-decoded for an sRGB texture). Filtered and
    /// mipmapped in f32, the central differences of an 8-bit ramp stay exact: lavapipe filters
    /// 8-bit texels to 8-bit results, which quantised them into stripes (issue 11 item 3), and
    /// RGBA16F would still leave 6% steps near h = 1. Formats it does not know stay as they are
    /// (a one-channel R16_UNORM, R32_SFLOAT or R8 map is already what the sampler reads).
    /// Stored mip levels are converted the same way.
    pub fn to_height(&self) -> TextureData {
        let Some(bytes) = self.height_values(&self.bytes) else {
            return self.clone();
        };
        TextureData {
            width: self.width,
            height: self.height,
            format: vk::Format::R32_SFLOAT,
            bytes,
            sanitized: self.sanitized,
            mips: self
                .mips
                .iter()
                .filter_map(|m| self.height_values(m))
                .collect(),
        }
    }

    /// One level's first channel as R32_SFLOAT bytes (None for a format left as it is).
    fn height_values(&self, level: &[u8]) -> Option<Vec<u8>> {
        let values: Vec<f32> = match self.format {
            vk::Format::R8G8B8A8_UNORM => {
                level.chunks_exact(4).map(|t| t[0] as f32 / 255.0).collect()
            }
            vk::Format::R8G8B8A8_SRGB => level
                .chunks_exact(4)
                .map(|t| image_io::srgb8_to_linear(t[0]))
                .collect(),
            vk::Format::R16G16B16A16_SFLOAT => level
                .chunks_exact(8)
                .map(|t| half::f16::from_le_bytes([t[0], t[1]]).to_f32())
                .collect(),
            _ => return None,
        };
        Some(values.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
}
