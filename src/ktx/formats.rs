//! The texel formats a KTX or KTX2 container may hold that specula uploads: their sizes
//! (texel or block), their sRGB twins, and a decoder to linear RGBA for the uncompressed ones
//! (the CPU mip fallback, environment faces, height channels).

use ash::vk;

/// How a format stores texels: `bytes` per block of `block` x `block_h` texels (1 x 1 for an
/// uncompressed format).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub block_w: u32,
    pub block_h: u32,
    pub bytes: u32,
    /// Bytes of one component (KTX's glTypeSize / KTX2's typeSize: the unit byte-swapped).
    pub component: u32,
}

impl Layout {
    pub fn compressed(&self) -> bool {
        self.block_w > 1 || self.block_h > 1
    }

    /// Bytes of a w x h image, tightly packed (whole blocks at the edges).
    pub fn image_bytes(&self, w: u32, h: u32) -> u64 {
        let bw = w.div_ceil(self.block_w) as u64;
        let bh = h.div_ceil(self.block_h) as u64;
        bw * bh * self.bytes as u64
    }
}

const fn plain(bytes: u32, component: u32) -> Layout {
    Layout {
        block_w: 1,
        block_h: 1,
        bytes,
        component,
    }
}

const fn block(w: u32, h: u32, bytes: u32) -> Layout {
    Layout {
        block_w: w,
        block_h: h,
        bytes,
        component: 1,
    }
}

/// The layout of `format`, or None for a format specula does not upload.
pub fn layout(format: vk::Format) -> Option<Layout> {
    use vk::Format as F;
    Some(match format {
        F::R8_UNORM => plain(1, 1),
        F::R8G8_UNORM => plain(2, 1),
        F::R8G8B8A8_UNORM | F::R8G8B8A8_SRGB => plain(4, 1),
        F::R16_UNORM | F::R16_SFLOAT => plain(2, 2),
        F::R16G16_UNORM | F::R16G16_SFLOAT => plain(4, 2),
        F::R16G16B16A16_UNORM | F::R16G16B16A16_SFLOAT => plain(8, 2),
        F::R32_SFLOAT => plain(4, 4),
        F::R32G32_SFLOAT => plain(8, 4),
        F::R32G32B32A32_SFLOAT => plain(16, 4),
        f => {
            let (w, h, bytes) = crate::graph::format_block(f)?;
            block(w, h, bytes)
        }
    })
}

/// Which ASTC block size `f` is (its index in [`crate::graph::ASTC_BLOCKS`]).
fn astc_index(f: vk::Format) -> Option<usize> {
    let i = i64::from(f.as_raw()) - i64::from(vk::Format::ASTC_4X4_UNORM_BLOCK.as_raw());
    (0..28).contains(&i).then_some(i as usize / 2)
}

/// The (UNORM, SRGB) pair `format` belongs to, if it has an sRGB twin.
fn srgb_pair(format: vk::Format) -> Option<(vk::Format, vk::Format)> {
    use vk::Format as F;
    let pairs = [
        (F::R8G8B8A8_UNORM, F::R8G8B8A8_SRGB),
        (F::BC1_RGB_UNORM_BLOCK, F::BC1_RGB_SRGB_BLOCK),
        (F::BC1_RGBA_UNORM_BLOCK, F::BC1_RGBA_SRGB_BLOCK),
        (F::BC2_UNORM_BLOCK, F::BC2_SRGB_BLOCK),
        (F::BC3_UNORM_BLOCK, F::BC3_SRGB_BLOCK),
        (F::BC7_UNORM_BLOCK, F::BC7_SRGB_BLOCK),
        (F::ETC2_R8G8B8_UNORM_BLOCK, F::ETC2_R8G8B8_SRGB_BLOCK),
        (F::ETC2_R8G8B8A1_UNORM_BLOCK, F::ETC2_R8G8B8A1_SRGB_BLOCK),
        (F::ETC2_R8G8B8A8_UNORM_BLOCK, F::ETC2_R8G8B8A8_SRGB_BLOCK),
    ];
    if let Some(p) = pairs.iter().find(|(u, s)| *u == format || *s == format) {
        return Some(*p);
    }
    astc_index(format).map(|i| {
        let unorm = vk::Format::from_raw(vk::Format::ASTC_4X4_UNORM_BLOCK.as_raw() + 2 * i as i32);
        (unorm, vk::Format::from_raw(unorm.as_raw() + 1))
    })
}

/// `format` read as the scene's `color_space` says: the sRGB or UNORM twin where it has one
/// (as for a PNG, the scene decides how 8-bit colour values are read), else itself.
pub fn with_color_space(format: vk::Format, srgb: bool) -> vk::Format {
    match srgb_pair(format) {
        Some((unorm, s)) => {
            if srgb {
                s
            } else {
                unorm
            }
        }
        None => format,
    }
}

/// Channels of an uncompressed format (1, 2 or 4).
pub fn channels(format: vk::Format) -> Option<usize> {
    use vk::Format as F;
    Some(match format {
        F::R8_UNORM | F::R16_UNORM | F::R16_SFLOAT | F::R32_SFLOAT => 1,
        F::R8G8_UNORM | F::R16G16_UNORM | F::R16G16_SFLOAT | F::R32G32_SFLOAT => 2,
        F::R8G8B8A8_UNORM
        | F::R8G8B8A8_SRGB
        | F::R16G16B16A16_UNORM
        | F::R16G16B16A16_SFLOAT
        | F::R32G32B32A32_SFLOAT => 4,
        _ => return None,
    })
}

/// Whether the format's components are floats.
pub fn is_float(format: vk::Format) -> bool {
    use vk::Format as F;
    matches!(
        format,
        F::R16_SFLOAT
            | F::R16G16_SFLOAT
            | F::R16G16B16A16_SFLOAT
            | F::R32_SFLOAT
            | F::R32G32_SFLOAT
            | F::R32G32B32A32_SFLOAT
    )
}

/// One component of an uncompressed format as the sampler returns it (sRGB colour decoded).
fn component(format: vk::Format, b: &[u8], c: usize) -> f32 {
    use vk::Format as F;
    match format {
        F::R8G8B8A8_SRGB if c < 3 => crate::image_io::srgb8_to_linear(b[c]),
        F::R8_UNORM | F::R8G8_UNORM | F::R8G8B8A8_UNORM | F::R8G8B8A8_SRGB => b[c] as f32 / 255.0,
        F::R16_UNORM | F::R16G16_UNORM | F::R16G16B16A16_UNORM => {
            u16::from_le_bytes([b[2 * c], b[2 * c + 1]]) as f32 / 65535.0
        }
        F::R16_SFLOAT | F::R16G16_SFLOAT | F::R16G16B16A16_SFLOAT => {
            half::f16::from_le_bytes([b[2 * c], b[2 * c + 1]]).to_f32()
        }
        _ => f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]]),
    }
}

/// Texels of an uncompressed format as linear RGBA (missing colour channels 0, alpha 1);
/// None for a block-compressed or unknown format.
pub fn decode(format: vk::Format, bytes: &[u8]) -> Option<Vec<[f32; 4]>> {
    let n = channels(format)?;
    let size = layout(format)?.bytes as usize;
    Some(
        bytes
            .chunks_exact(size)
            .map(|t| {
                let mut p = [0.0, 0.0, 0.0, 1.0];
                for (c, v) in p.iter_mut().enumerate().take(n) {
                    *v = component(format, t, c);
                }
                p
            })
            .collect(),
    )
}

/// Linear RGBA texels encoded in an uncompressed format (rounded; UNORM clamped to [0, 1],
/// halves clamped to their finite range); None for a format [`decode`] does not know.
pub fn encode(format: vk::Format, px: &[[f32; 4]]) -> Option<Vec<u8>> {
    use vk::Format as F;
    let n = channels(format)?;
    let mut out = Vec::with_capacity(px.len() * layout(format)?.bytes as usize);
    for p in px {
        for (c, &v) in p.iter().enumerate().take(n) {
            match format {
                F::R8G8B8A8_SRGB if c < 3 => out.push(crate::image_io::linear_to_srgb8(v)),
                F::R8_UNORM | F::R8G8_UNORM | F::R8G8B8A8_UNORM | F::R8G8B8A8_SRGB => {
                    out.push((v.clamp(0.0, 1.0) * 255.0).round() as u8)
                }
                F::R16_UNORM | F::R16G16_UNORM | F::R16G16B16A16_UNORM => {
                    out.extend(((v.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes())
                }
                F::R16_SFLOAT | F::R16G16_SFLOAT | F::R16G16B16A16_SFLOAT => {
                    out.extend(crate::range::to_half(v).to_le_bytes())
                }
                _ => out.extend(v.to_le_bytes()),
            }
        }
    }
    Some(out)
}

/// Replaces NaN by 0 and Inf by the format's largest finite value in float texels, in place;
/// returns how many components it replaced (hard case 20: none reaches the output).
pub fn sanitize(format: vk::Format, bytes: &mut [u8]) -> usize {
    use vk::Format as F;
    let mut n = 0;
    match format {
        F::R16_SFLOAT | F::R16G16_SFLOAT | F::R16G16B16A16_SFLOAT => {
            for c in bytes.chunks_exact_mut(2) {
                let v = half::f16::from_le_bytes([c[0], c[1]]);
                if !v.is_finite() {
                    let fixed = if v.is_nan() {
                        half::f16::ZERO
                    } else if v.is_sign_negative() {
                        half::f16::MIN
                    } else {
                        half::f16::MAX
                    };
                    c.copy_from_slice(&fixed.to_le_bytes());
                    n += 1;
                }
            }
        }
        F::R32_SFLOAT | F::R32G32_SFLOAT | F::R32G32B32A32_SFLOAT => {
            for c in bytes.chunks_exact_mut(4) {
                let v = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                if !v.is_finite() {
                    let fixed = if v.is_nan() {
                        0.0
                    } else {
                        v.signum() * f32::MAX
                    };
                    c.copy_from_slice(&fixed.to_le_bytes());
                    n += 1;
                }
            }
        }
        _ => {}
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_of_blocks_and_texels() {
        let bc1 = layout(vk::Format::BC1_RGBA_UNORM_BLOCK).unwrap();
        assert_eq!(bc1.image_bytes(5, 3), 2 * 8);
        let astc = layout(vk::Format::ASTC_12X10_SRGB_BLOCK).unwrap();
        assert_eq!((astc.block_w, astc.block_h), (12, 10));
        assert_eq!(astc.image_bytes(13, 10), 2 * 16);
        assert_eq!(layout(vk::Format::R16_UNORM).unwrap().image_bytes(3, 3), 18);
        assert!(layout(vk::Format::R8G8B8_UNORM).is_none());
    }

    #[test]
    fn srgb_twins_follow_the_color_space() {
        use vk::Format as F;
        assert_eq!(with_color_space(F::R8G8B8A8_UNORM, true), F::R8G8B8A8_SRGB);
        assert_eq!(
            with_color_space(F::BC7_SRGB_BLOCK, false),
            F::BC7_UNORM_BLOCK
        );
        assert_eq!(
            with_color_space(F::ASTC_6X5_UNORM_BLOCK, true),
            F::ASTC_6X5_SRGB_BLOCK
        );
        assert_eq!(with_color_space(F::R16_UNORM, true), F::R16_UNORM);
    }

    #[test]
    fn decode_and_encode_round_trip() {
        let px = [[0.25, 0.5, 0.0, 1.0], [1.0, 0.0, 0.75, 0.5]];
        for f in [
            vk::Format::R16G16B16A16_UNORM,
            vk::Format::R16G16B16A16_SFLOAT,
            vk::Format::R32G32B32A32_SFLOAT,
        ] {
            let b = encode(f, &px).unwrap();
            let back = decode(f, &b).unwrap();
            for (p, q) in back.iter().zip(&px) {
                for c in 0..4 {
                    assert!((p[c] - q[c]).abs() < 1e-4, "{f:?}: {back:?}");
                }
            }
        }
        let r16 = encode(vk::Format::R16_UNORM, &px).unwrap();
        assert_eq!(r16, vec![0x00, 0x40, 0xff, 0xff]);
        let mut bad = [f32::NAN, f32::INFINITY, 1.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<_>>();
        assert_eq!(sanitize(vk::Format::R32_SFLOAT, &mut bad), 2);
        assert_eq!(
            decode(vk::Format::R32_SFLOAT, &bad).unwrap()[1][0],
            f32::MAX
        );
    }
}
