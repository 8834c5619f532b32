//! Mip fallback for formats the device cannot blit linearly (`can_blit_linear` false, or
//! forced with `SPECULA_MIP_FALLBACK=1`): each level is a box filter of the level above,
//! computed on the CPU in linear space (sRGB texels are decoded first and encoded after), and
//! copied into the level by the same graph pass a blit would use.
//!
//! One graph pass (kind `mipgen`) per level, as with blits, but each only writes its level by a
//! buffer-to-image copy (`CopyDst`): the levels are independent of each other on the GPU.
//!
//! The box filter is area-weighted: destination texel i covers source texels
//! [i * sw / dw, (i + 1) * sw / dw), so odd sizes (5 -> 2) weight the shared texel by halves.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder, PassKind};
use crate::graph::{Subresource, Write};
use crate::node::{BuildCtx, Node};
use crate::vk::Buffer;
use anyhow::{bail, Result};
use ash::vk;

/// A level decoded to linear RGBA (every uncompressed format `ktx::formats` knows).
fn decode(format: vk::Format, bytes: &[u8]) -> Result<Vec<[f32; 4]>> {
    match crate::ktx::formats::decode(format, bytes) {
        Some(px) => Ok(px),
        None => bail!("no mip fallback for {format:?}"),
    }
}

fn encode(format: vk::Format, px: &[[f32; 4]]) -> Vec<u8> {
    crate::ktx::formats::encode(format, px).expect("decode knew the format")
}

/// One level down: the area-weighted box filter of `src` (sw x sh) to dw x dh.
pub fn box_downsample(src: &[[f32; 4]], sw: u32, sh: u32, dw: u32, dh: u32) -> Vec<[f32; 4]> {
    // Weights of source indices for destination index i along an axis of n -> m.
    let weights = |n: u32, m: u32, i: u32| -> Vec<(u32, f64)> {
        let (a, b) = (
            i as f64 * n as f64 / m as f64,
            (i + 1) as f64 * n as f64 / m as f64,
        );
        (a.floor() as u32..(b.ceil() as u32).min(n))
            .map(|s| {
                let w = (b.min(s as f64 + 1.0) - a.max(s as f64)).max(0.0);
                (s, w / (b - a))
            })
            .collect()
    };
    let mut out = Vec::with_capacity((dw * dh) as usize);
    for j in 0..dh {
        let wy = weights(sh, dh, j);
        for i in 0..dw {
            let wx = weights(sw, dw, i);
            let mut acc = [0f64; 4];
            for &(y, fy) in &wy {
                for &(x, fx) in &wx {
                    let p = src[(y * sw + x) as usize];
                    for c in 0..4 {
                        acc[c] += fx * fy * p[c] as f64;
                    }
                }
            }
            out.push(acc.map(|v| v as f32));
        }
    }
    out
}

/// Every level 1.. of a texture, encoded in `format`, each built from the stored (encoded)
/// level above it, as a blit chain would.
pub fn cpu_chain(
    format: vk::Format,
    w: u32,
    h: u32,
    levels: u32,
    bytes: &[u8],
) -> Result<Vec<Vec<u8>>> {
    let mut px = decode(format, bytes)?;
    let (mut cw, mut ch) = (w, h);
    let mut out = Vec::new();
    for _ in 1..levels {
        let (nw, nh) = ((cw / 2).max(1), (ch / 2).max(1));
        let next = box_downsample(&px, cw, ch, nw, nh);
        let enc = encode(format, &next);
        px = decode(format, &enc)?;
        out.push(enc);
        (cw, ch) = (nw, nh);
    }
    Ok(out)
}

/// Copies one CPU-built level into `level` of `image`.
pub struct MipFallbackPass {
    pub image: ImageRef<Write>,
    pub level: u32,
    pub staging: Buffer,
}

/// Level `level` of `image`, which holds `Assets::textures[texture]`, copied in from the
/// CPU-built chain (built once per texture, shared by its levels' passes).
pub struct MipFallback {
    pub image: ImageId,
    pub texture: usize,
    pub level: u32,
}

impl MipFallback {
    /// Levels 1..mip_levels of `image`.
    pub fn chain(frame: &FrameDesc, image: ImageId, texture: usize) -> Vec<MipFallback> {
        let levels = frame.image(image).mip_levels;
        (1..levels)
            .map(|level| MipFallback {
                image,
                texture,
                level,
            })
            .collect()
    }
}

impl Node for MipFallback {
    type Io = ImageRef<Write>;

    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Write>> {
        let d = frame.image(self.image);
        let name = format!("mip fallback {} {}", d.name, self.level);
        let mut p = PassBuilder::new(frame, name, PassKind::Mipgen);
        let range = Subresource {
            base_mip: self.level,
            mip_count: 1,
            base_layer: 0,
            layer_count: d.layers,
        };
        let image = p.discard_write(self.image, range, Access::CopyDst);
        p.pure(); // its output depends on its inputs alone
        p.finish(image)
    }

    fn build(&self, io: &ImageRef<Write>, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        let chain = ctx.shared(&format!("mip fallback chain {}", self.texture), || {
            let data = ctx.scene().assets.texture(self.texture);
            cpu_chain(
                data.format,
                data.width,
                data.height,
                d.mip_levels,
                &data.bytes,
            )
        })?;
        let staging = ctx.gpu.upload_buffer(
            &chain[self.level as usize - 1],
            vk::BufferUsageFlags::TRANSFER_SRC,
            &format!("staging {} mip {}", d.name, self.level),
        )?;
        Ok(Box::new(MipFallbackPass {
            image: *io,
            level: self.level,
            staging,
        }))
    }
}

impl Pass for MipFallbackPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.info(&self.image);
        let (w, h) = crate::graph::mip_extent(d.width, d.height, self.level);
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: d.aspect(),
                mip_level: self.level,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: w,
                height: h,
                depth: 1,
            });
        unsafe {
            ctx.gpu.device.cmd_copy_buffer_to_image(
                ctx.cmd,
                self.staging.handle,
                ctx.image(&self.image)?,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_filter_weights_odd_sizes_by_area_and_keeps_constants() {
        // 5x1 -> 2x1: texel 2 is shared half and half.
        let src: Vec<[f32; 4]> = (0..5).map(|i| [i as f32, 1.0, 1.0, 1.0]).collect();
        let d = box_downsample(&src, 5, 1, 2, 1);
        assert!(
            (d[0][0] - (0.0 + 1.0 + 0.5 * 2.0) / 2.5).abs() < 1e-6,
            "{d:?}"
        );
        assert!(
            (d[1][0] - (0.5 * 2.0 + 3.0 + 4.0) / 2.5).abs() < 1e-6,
            "{d:?}"
        );
        assert!(d.iter().all(|p| (p[1] - 1.0).abs() < 1e-6));
    }

    #[test]
    fn height_chain_averages_in_f32() {
        let bytes: Vec<u8> = [0.0f32, 1.0, 2.0, 3.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let chain = cpu_chain(vk::Format::R32_SFLOAT, 4, 1, 3, &bytes).unwrap();
        let f = |b: &[u8]| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        assert_eq!(f(&chain[0]), vec![0.5, 2.5]);
        assert_eq!(f(&chain[1]), vec![1.5]);
    }

    #[test]
    fn srgb_chain_averages_in_linear_light() {
        // Black and white average to linear 0.5, which sRGB stores as 188, not 128.
        let bytes = [0, 0, 0, 255, 255, 255, 255, 255];
        let chain = cpu_chain(vk::Format::R8G8B8A8_SRGB, 2, 1, 2, &bytes).unwrap();
        assert_eq!(chain[0], vec![188, 188, 188, 255]);
        let chain = cpu_chain(vk::Format::R8G8B8A8_UNORM, 2, 1, 2, &bytes).unwrap();
        assert_eq!(chain[0], vec![128, 128, 128, 255]);
    }
}
