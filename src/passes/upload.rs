//! Upload: copies texels from a host-visible staging buffer into mip 0 of an image, or into
//! every level of it where a file stored its own mip levels (`mipmaps = "file"`).

use crate::assets::TextureData;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder, PassKind};
use crate::graph::{Subresource, Write};
use crate::node::{BuildCtx, Node};
use crate::vk::{Buffer, Gpu};
use anyhow::Result;
use ash::vk;

pub struct UploadPass {
    pub staging: Buffer,
    pub image: ImageRef<Write>,
    pub layers: u32,
    /// Where each level starts in the staging buffer (level 0 first).
    pub offsets: Vec<u64>,
}

impl UploadPass {
    /// `bytes` holds every layer of mip 0, tightly packed, layer after layer.
    pub fn new(
        gpu: &Gpu,
        image: ImageRef<Write>,
        layers: u32,
        bytes: &[u8],
        name: &str,
    ) -> Result<Self> {
        Self::with_levels(gpu, image, layers, &[bytes], 4, name)
    }

    /// `levels[i]` holds every layer of mip i, tightly packed. Each starts at a multiple of
    /// `align` bytes in the staging buffer (Vulkan: of the texel block size and of 4).
    pub fn with_levels(
        gpu: &Gpu,
        image: ImageRef<Write>,
        layers: u32,
        levels: &[&[u8]],
        align: u64,
        name: &str,
    ) -> Result<Self> {
        let mut packed = Vec::with_capacity(levels.iter().map(|l| l.len() + 16).sum());
        let mut offsets = Vec::with_capacity(levels.len());
        for l in levels {
            packed.resize(
                (packed.len() as u64).div_ceil(align) as usize * align as usize,
                0,
            );
            offsets.push(packed.len() as u64);
            packed.extend_from_slice(l);
        }
        let staging = gpu.upload_buffer(&packed, vk::BufferUsageFlags::TRANSFER_SRC, name)?;
        Ok(UploadPass {
            staging,
            image,
            layers,
            offsets,
        })
    }

    /// Writes mip 0, or every level when `all_levels`.
    pub fn declare_levels(
        p: &mut PassBuilder,
        image: ImageId,
        all_levels: bool,
    ) -> ImageRef<Write> {
        let d = p.image(image);
        let range = Subresource {
            base_mip: 0,
            mip_count: if all_levels { d.mip_levels } else { 1 },
            base_layer: 0,
            layer_count: d.layers,
        };
        p.pure(); // its output depends on its inputs alone
                  // The copy overwrites all of what it writes.
        p.discard_write(image, range, Access::CopyDst)
    }
}

/// Where an upload's texels come from.
#[derive(Clone, Debug)]
pub enum Texels {
    /// `Assets::textures[t]` of the prepared scene.
    Texture(usize),
    /// `Assets::textures[t]` with its stored mip levels, one per level of the image.
    Levels(usize),
    /// The 1x1 white texture.
    White,
    /// The prepared scene's environment map.
    Environment,
    /// Zeros, every layer (a 1x1 placeholder).
    Zero,
    /// Bytes of its own (graphs without a scene).
    Owned(Vec<u8>),
}

/// Upload `texels` into mip 0 (every layer) of `image`.
pub struct Upload {
    pub image: ImageId,
    pub texels: Texels,
}

impl Node for Upload {
    type Io = ImageRef<Write>;

    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Write>> {
        let name = format!("upload {}", frame.image(self.image).name);
        let mut p = PassBuilder::new(frame, name, PassKind::Upload);
        let levels = matches!(self.texels, Texels::Levels(_));
        let image = UploadPass::declare_levels(&mut p, self.image, levels);
        p.finish(image)
    }

    fn build(&self, io: &ImageRef<Write>, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        if let Texels::Levels(t) = self.texels {
            let data = ctx.scene().assets.texture(t);
            let levels = data
                .levels()
                .take(d.mip_levels as usize)
                .collect::<Vec<_>>();
            anyhow::ensure!(
                levels.len() == d.mip_levels as usize,
                "{}: {} stored levels for {} image levels",
                d.name,
                levels.len(),
                d.mip_levels
            );
            let align = data.block_bytes().max(4);
            let name = format!("staging {}", d.name);
            return Ok(Box::new(UploadPass::with_levels(
                ctx.gpu, *io, d.layers, &levels, align, &name,
            )?));
        }
        let zeros;
        let white;
        let bytes: &[u8] = match &self.texels {
            Texels::Texture(t) | Texels::Levels(t) => &ctx.scene().assets.texture(*t).bytes,
            Texels::White => {
                white = TextureData::white();
                &white.bytes
            }
            Texels::Environment => {
                let env = ctx.scene().assets.environment.as_ref();
                &env.and_then(|e| e.data.as_ref())
                    .expect("environment texels")
                    .bytes
            }
            Texels::Zero => {
                zeros = vec![0u8; 4 * d.layers as usize];
                &zeros
            }
            Texels::Owned(b) => b,
        };
        let name = format!("staging {}", d.name);
        Ok(Box::new(UploadPass::new(
            ctx.gpu, *io, d.layers, bytes, &name,
        )?))
    }
}

impl Pass for UploadPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.info(&self.image);
        let regions: Vec<_> = (0u32..)
            .zip(&self.offsets)
            .map(|(level, &offset)| {
                let (width, height) = crate::graph::mip_extent(d.width, d.height, level);
                vk::BufferImageCopy::default()
                    .buffer_offset(offset)
                    .image_subresource(vk::ImageSubresourceLayers {
                        aspect_mask: d.aspect(),
                        mip_level: level,
                        base_array_layer: 0,
                        layer_count: self.layers,
                    })
                    .image_extent(vk::Extent3D {
                        width,
                        height,
                        depth: 1,
                    })
            })
            .collect();
        unsafe {
            ctx.gpu.device.cmd_copy_buffer_to_image(
                ctx.cmd,
                self.staging.handle,
                ctx.image(&self.image)?,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &regions,
            )
        };
        Ok(())
    }
}
