//! Output: copies the final image into a host-visible buffer for the CPU to read.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    format_texel_bytes, Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::image_io::Rgba32f;
use crate::node::{BuildCtx, Node};
use crate::vk::{Buffer, Gpu};
use anyhow::{Context as _, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Copies mip 0 of `image` into a host-visible buffer of its own, read after the frame
/// ([`Pass::readback`]).
pub struct Output {
    pub image: ImageId,
}

pub struct OutputPass {
    image: ImageId,
    buffer: Buffer,
}

/// A host-visible buffer that holds mip 0 of `image`.
pub fn readback_buffer(gpu: &Gpu, frame: &FrameDesc, image: ImageId) -> Result<Buffer> {
    let d = frame.image(image);
    let texel = format_texel_bytes(d.format).context("output format")? as u64;
    gpu.create_buffer(
        d.width as u64 * d.height as u64 * texel,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
        "readback",
    )
}

impl Node for Output {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let image = self.image;
        PassDesc {
            name: format!("output {}", frame.image(image).name),
            kind: PassKind::Output,
            uses: vec![ImageUse {
                image,
                range: Subresource::mip(0),
                access: Access::CopySrc,
                discard: false,
            }],
            root: true, // its effect (the host's copy) is outside the graph
            disabled: None,
            pure: false,
        }
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(OutputPass {
            image: self.image,
            buffer: readback_buffer(ctx.gpu, ctx.desc, self.image)?,
        }))
    }
}

impl Pass for OutputPass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        gpu.destroy_buffer(self.buffer);
    }

    fn readback(&self) -> Option<&[u8]> {
        Some(self.buffer.bytes())
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let d = ctx.desc.image(self.image);
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: d.aspect(),
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: d.width,
                height: d.height,
                depth: 1,
            });
        let dev = &ctx.gpu.device;
        unsafe {
            dev.cmd_copy_image_to_buffer(
                ctx.cmd,
                ctx.image(self.image),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                self.buffer.handle,
                &[region],
            );
            // Make the copy visible to the host once the fence has signalled.
            let to_host = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                .dst_access_mask(vk::AccessFlags2::HOST_READ)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(self.buffer.handle)
                .size(vk::WHOLE_SIZE)];
            dev.cmd_pipeline_barrier2(
                ctx.cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
            );
        }
        Ok(())
    }
}

/// Read back texels of `format` as linear RGBA float.
pub fn decode_texels(format: vk::Format, width: u32, height: u32, bytes: &[u8]) -> Rgba32f {
    let n = (width * height) as usize;
    let pixels = match format {
        vk::Format::R8G8B8A8_SRGB => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| {
                [
                    crate::image_io::srgb8_to_linear(p[0]),
                    crate::image_io::srgb8_to_linear(p[1]),
                    crate::image_io::srgb8_to_linear(p[2]),
                    p[3] as f32 / 255.0,
                ]
            })
            .collect(),
        vk::Format::R8G8B8A8_UNORM => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| [0, 1, 2, 3].map(|i| p[i] as f32 / 255.0))
            .collect(),
        vk::Format::R16G16B16A16_SFLOAT => bytes[..n * 8]
            .chunks_exact(8)
            .map(|p| {
                [0, 1, 2, 3].map(|i| half::f16::from_le_bytes([p[2 * i], p[2 * i + 1]]).to_f32())
            })
            .collect(),
        vk::Format::R32G32B32A32_SFLOAT => bytes[..n * 16]
            .chunks_exact(16)
            .map(|p| {
                [0, 1, 2, 3].map(|i| {
                    f32::from_le_bytes([p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]])
                })
            })
            .collect(),
        // One channel (a bump height map): (h, h, h, 1).
        vk::Format::R32_SFLOAT => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| {
                let h = f32::from_le_bytes([p[0], p[1], p[2], p[3]]);
                [h, h, h, 1.0]
            })
            .collect(),
        other => panic!("no decoder for {other:?}"),
    };
    Rgba32f {
        width,
        height,
        pixels,
    }
}
