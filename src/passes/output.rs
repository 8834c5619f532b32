//! Output: copies the final image into a host-visible buffer for the CPU to read, whole in
//! the frame or, for a large image, a band of rows at a time after it.

use crate::graph::execute::{Executor, Pass, RecordCtx};
use crate::graph::{format_texel_bytes, Access, Declared, FrameDesc, ImageId, ImageRef};
use crate::graph::{PassBuilder, PassKind, Read, Subresource};
use crate::image_io::Rgba32f;
use crate::node::{BuildCtx, Node};
use crate::vk::{Buffer, Gpu};
use anyhow::{Context as _, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::cell::Cell;

/// Copies mip 0 of `image` into a host-visible buffer of its own, read after the frame
/// ([`Pass::readback`]); with `band_bytes`, a buffer of at most that many bytes (whole rows)
/// that the image is read through a band of rows at a time after the frame
/// ([`Pass::read_rows`]), so a large output needs no buffer of its whole size.
pub struct Output {
    pub image: ImageId,
    /// None: one buffer of the whole image, filled by the frame.
    pub band_bytes: Option<u64>,
}

pub struct OutputPass {
    image: ImageRef<Read>,
    buffer: Buffer,
    /// Rows the buffer holds: the image's height when the frame copies it whole.
    band_rows: u32,
    height: u32,
    row_bytes: u64,
    /// The first row of the band the buffer holds now, when it holds one.
    band: Cell<Option<u32>>,
}

impl Node for Output {
    type Io = ImageRef<Read>;

    fn declare(&self, frame: &FrameDesc) -> Declared<ImageRef<Read>> {
        let name = format!("output {}", frame.image(self.image).name);
        let mut p = PassBuilder::new(frame, name, PassKind::Output);
        let image = p.read(self.image, Subresource::mip(0), Access::CopySrc);
        p.root(); // its effect (the host's copy) is outside the graph
        p.finish(image)
    }

    fn build(&self, io: &ImageRef<Read>, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let d = ctx.desc.image(self.image);
        let texel = format_texel_bytes(d.format).context("output format")? as u64;
        let row_bytes = d.width as u64 * texel;
        let band_rows = match self.band_bytes {
            Some(b) => (b / row_bytes).clamp(1, d.height as u64) as u32,
            None => d.height,
        };
        let buffer = ctx.gpu.create_buffer(
            band_rows as u64 * row_bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            "readback",
        )?;
        Ok(Box::new(OutputPass {
            image: *io,
            buffer,
            band_rows,
            height: d.height,
            row_bytes,
            band: Cell::new(None),
        }))
    }
}

impl OutputPass {
    /// Whether the frame copies the whole image (the buffer holds it all).
    fn whole(&self) -> bool {
        self.band_rows == self.height
    }

    /// Record the copy of rows [y, y + rows) into the start of the buffer, made visible to
    /// the host once the submission's fence has signalled.
    fn record_copy(
        &self,
        gpu: &Gpu,
        cmd: vk::CommandBuffer,
        desc: &FrameDesc,
        image: vk::Image,
        y: u32,
        rows: u32,
    ) {
        let d = desc.image(self.image.image());
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: d.aspect(),
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_offset(vk::Offset3D {
                x: 0,
                y: y as i32,
                z: 0,
            })
            .image_extent(vk::Extent3D {
                width: d.width,
                height: rows,
                depth: 1,
            });
        let dev = &gpu.device;
        let buffer_barrier =
            |src: (vk::PipelineStageFlags2, vk::AccessFlags2),
             dst: (vk::PipelineStageFlags2, vk::AccessFlags2)| {
                [vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(src.0)
                    .src_access_mask(src.1)
                    .dst_stage_mask(dst.0)
                    .dst_access_mask(dst.1)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .buffer(self.buffer.handle)
                    .size(vk::WHOLE_SIZE)]
            };
        let copy = (
            vk::PipelineStageFlags2::COPY,
            vk::AccessFlags2::TRANSFER_WRITE,
        );
        let host = (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ);
        unsafe {
            if !self.whole() {
                // The band before went through the same buffer.
                let after_copy = buffer_barrier(copy, copy);
                dev.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().buffer_memory_barriers(&after_copy),
                );
            }
            dev.cmd_copy_image_to_buffer(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                self.buffer.handle,
                &[region],
            );
            let to_host = buffer_barrier(copy, host);
            dev.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
            );
        }
    }
}

impl Pass for OutputPass {
    fn readback(&self) -> Option<&[u8]> {
        self.whole().then(|| self.buffer.bytes())
    }

    fn read_rows(
        &self,
        gpu: &Gpu,
        exec: &Executor,
        desc: &FrameDesc,
        y: u32,
    ) -> Option<Result<(u32, &[u8])>> {
        let first = y / self.band_rows * self.band_rows;
        let rows = self.band_rows.min(self.height - first);
        if self.band.get() != Some(first) {
            let image = exec.image_of(&self.image);
            let copied = gpu.one_shot(|cmd| {
                self.record_copy(gpu, cmd, desc, image, first, rows);
                Ok(())
            });
            if let Err(e) = copied {
                return Some(Err(e.context("reading the output back")));
            }
            self.band.set(Some(first));
        }
        let bytes = &self.buffer.bytes()[..(rows as u64 * self.row_bytes) as usize];
        Some(Ok((first, bytes)))
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        if self.whole() {
            self.record_copy(
                ctx.gpu,
                ctx.cmd,
                ctx.desc,
                ctx.image(&self.image)?,
                0,
                self.height,
            );
            self.band.set(Some(0));
        } else {
            // Read after the frame, a band at a time (`read_rows`).
            self.band.set(None);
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
