//! Output: copies the final image into a host-visible buffer for the CPU to read.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    format_texel_bytes, Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource,
};
use crate::vk::{Buffer, Gpu};
use anyhow::{Context as _, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Records the copy into `buffer`, which the renderer owns and reads after the frame.
pub struct OutputPass {
    pub image: ImageId,
    pub buffer: vk::Buffer,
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

impl OutputPass {
    pub fn declare(frame: &FrameDesc, image: ImageId) -> PassDesc {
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
        }
    }
}

impl Pass for OutputPass {
    fn destroy(self: Box<Self>, _gpu: &Gpu) {}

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
                self.buffer,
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
                .buffer(self.buffer)
                .size(vk::WHOLE_SIZE)];
            dev.cmd_pipeline_barrier2(
                ctx.cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
            );
        }
        Ok(())
    }
}
