//! Upload: copies texels from a host-visible staging buffer into mip 0 of an image.

use crate::assets::TextureData;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::vk::{Buffer, Gpu};
use anyhow::Result;
use ash::vk;

pub struct UploadPass {
    pub staging: Buffer,
    pub image: ImageId,
    pub layers: u32,
}

impl UploadPass {
    /// `bytes` holds every layer of mip 0, tightly packed, layer after layer.
    pub fn new(gpu: &Gpu, image: ImageId, layers: u32, bytes: &[u8], name: &str) -> Result<Self> {
        let staging = gpu.upload_buffer(bytes, vk::BufferUsageFlags::TRANSFER_SRC, name)?;
        Ok(UploadPass {
            staging,
            image,
            layers,
        })
    }

    pub fn declare(frame: &FrameDesc, image: ImageId) -> PassDesc {
        let d = frame.image(image);
        PassDesc {
            name: format!("upload {}", d.name),
            kind: PassKind::Upload,
            uses: vec![ImageUse {
                image,
                range: Subresource {
                    base_mip: 0,
                    mip_count: 1,
                    base_layer: 0,
                    layer_count: d.layers,
                },
                access: Access::CopyDst,
                discard: true, // the copy overwrites all of mip 0
            }],
            root: false,
            disabled: None,
            pure: true, // its output depends on its inputs alone
        }
    }
}

/// Where an upload's texels come from.
#[derive(Clone, Debug)]
pub enum Texels {
    /// `Assets::textures[t]` of the prepared scene.
    Texture(usize),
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
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        UploadPass::declare(frame, self.image)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        let zeros;
        let white;
        let bytes: &[u8] = match &self.texels {
            Texels::Texture(t) => &ctx.scene().assets.textures[*t].bytes,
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
            ctx.gpu, self.image, d.layers, bytes, &name,
        )?))
    }
}

impl Pass for UploadPass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        gpu.destroy_buffer(self.staging);
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.desc.image(self.image);
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: d.aspect(),
                mip_level: 0,
                base_array_layer: 0,
                layer_count: self.layers,
            })
            .image_extent(vk::Extent3D {
                width: d.width,
                height: d.height,
                depth: 1,
            });
        unsafe {
            ctx.gpu.device.cmd_copy_buffer_to_image(
                ctx.cmd,
                self.staging.handle,
                ctx.image(self.image),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        Ok(())
    }
}
