//! The window's swapchain and the present step: a rendered image (8-bit sRGB bytes) is copied
//! from a host buffer into the acquired swapchain image, which is then presented. One frame
//! in flight: the fence of the last submission is waited for before its buffer, command
//! buffer and semaphores are used again, so frames never race.

use crate::vk::{Buffer, Gpu};
use anyhow::{bail, Context as _, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::time::Duration;

pub struct Presenter {
    surface_fn: ash::khr::surface::Instance,
    swap_fn: ash::khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    swapchain: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    acquired: vk::Semaphore,
    /// One per swapchain image: a present waits on the semaphore of its own image.
    done: Vec<vk::Semaphore>,
    fence: vk::Fence,
    cmd: vk::CommandBuffer,
    staging: Option<Buffer>,
}

/// What presenting a frame found.
#[derive(Debug, PartialEq)]
pub enum Shown {
    Presented,
    /// The swapchain no longer fits the window: recreate it and render again.
    Stale,
}

impl Presenter {
    /// A swapchain on `surface` (made by `ash_window::create_surface`) of `size` pixels.
    pub fn new(gpu: &Gpu, surface: vk::SurfaceKHR, size: (u32, u32)) -> Result<Presenter> {
        let surface_fn = ash::khr::surface::Instance::new(&gpu.entry, &gpu.instance);
        let supported = unsafe {
            surface_fn.get_physical_device_surface_support(gpu.physical, gpu.queue_family, surface)
        }?;
        if !supported {
            bail!(
                "the Vulkan device ({}) cannot present to this window",
                gpu.name
            );
        }
        let swap_fn = ash::khr::swapchain::Device::new(&gpu.instance, &gpu.device);
        let dev = &gpu.device;
        let acquired = unsafe { dev.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }?;
        let fence = unsafe {
            dev.create_fence(
                &vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED),
                None,
            )
        }?;
        let mut p = Presenter {
            surface_fn,
            swap_fn,
            surface,
            swapchain: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format: vk::Format::UNDEFINED,
            extent: vk::Extent2D::default(),
            acquired,
            done: Vec::new(),
            fence,
            cmd: gpu.allocate_command_buffer()?,
            staging: None,
        };
        p.recreate(gpu, size)?;
        Ok(p)
    }

    /// (Re)make the swapchain for a window of `size` (the surface's own extent wins where it
    /// has one). Waits for the device first: nothing may still use the old images.
    pub fn recreate(&mut self, gpu: &Gpu, size: (u32, u32)) -> Result<()> {
        unsafe { gpu.device.device_wait_idle() }?;
        let caps = unsafe {
            self.surface_fn
                .get_physical_device_surface_capabilities(gpu.physical, self.surface)
        }?;
        if !caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_DST)
        {
            bail!("the window's swapchain images cannot be copied into (no TRANSFER_DST)");
        }
        let formats = unsafe {
            self.surface_fn
                .get_physical_device_surface_formats(gpu.physical, self.surface)
        }?;
        // The copied bytes are sRGB-encoded already: an _SRGB or a _UNORM format shows them alike.
        let pick = [
            vk::Format::B8G8R8A8_SRGB,
            vk::Format::R8G8B8A8_SRGB,
            vk::Format::B8G8R8A8_UNORM,
            vk::Format::R8G8B8A8_UNORM,
        ];
        let format = pick
            .iter()
            .find_map(|f| formats.iter().find(|s| s.format == *f))
            .copied()
            .context("the window offers no 8-bit RGBA or BGRA swapchain format")?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: size
                    .0
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: size
                    .1
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let old = self.swapchain;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(vk::PresentModeKHR::FIFO)
            .clipped(true)
            .old_swapchain(old);
        self.swapchain = unsafe { self.swap_fn.create_swapchain(&info, None) }
            .context("creating the window's swapchain")?;
        if old != vk::SwapchainKHR::null() {
            unsafe { self.swap_fn.destroy_swapchain(old, None) };
        }
        self.images = unsafe { self.swap_fn.get_swapchain_images(self.swapchain) }?;
        for s in self.done.drain(..) {
            unsafe { gpu.device.destroy_semaphore(s, None) };
        }
        for _ in &self.images {
            let s = unsafe {
                gpu.device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }?;
            self.done.push(s);
        }
        self.format = format.format;
        self.extent = extent;
        Ok(())
    }

    fn bgra(&self) -> bool {
        matches!(
            self.format,
            vk::Format::B8G8R8A8_SRGB | vk::Format::B8G8R8A8_UNORM
        )
    }

    /// Show `rgba` (sRGB-encoded RGBA8, `extent`-sized rows) in the window.
    pub fn present(&mut self, gpu: &Gpu, rgba: &[u8], size: (u32, u32)) -> Result<Shown> {
        if size != (self.extent.width, self.extent.height) {
            return Ok(Shown::Stale);
        }
        let dev = &gpu.device;
        let timeout = Duration::from_secs(60).as_nanos() as u64;
        unsafe { dev.wait_for_fences(&[self.fence], true, timeout) }
            .context("waiting for the last frame")?;
        let index = match unsafe {
            self.swap_fn.acquire_next_image(
                self.swapchain,
                timeout,
                self.acquired,
                vk::Fence::null(),
            )
        } {
            Ok((i, _)) => i,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => return Ok(Shown::Stale),
            Err(e) => bail!("acquiring a swapchain image: {e}"),
        };
        self.fill_staging(gpu, rgba)?;
        unsafe { dev.reset_fences(&[self.fence]) }?;
        self.record(gpu, self.images[index as usize])?;
        let waits = [vk::SemaphoreSubmitInfo::default()
            .semaphore(self.acquired)
            .stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)];
        let signals = [vk::SemaphoreSubmitInfo::default()
            .semaphore(self.done[index as usize])
            .stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)];
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmd)];
        let submit = [vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals)];
        unsafe { dev.queue_submit2(gpu.queue, &submit, self.fence) }
            .context("submitting the present copy")?;
        let swapchains = [self.swapchain];
        let indices = [index];
        let wait = [self.done[index as usize]];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&wait)
            .swapchains(&swapchains)
            .image_indices(&indices);
        match unsafe { self.swap_fn.queue_present(gpu.queue, &info) } {
            Ok(false) => Ok(Shown::Presented),
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Shown::Stale),
            Err(e) => bail!("presenting: {e}"),
        }
    }

    fn fill_staging(&mut self, gpu: &Gpu, rgba: &[u8]) -> Result<()> {
        let need = rgba.len() as u64;
        if self.staging.as_ref().is_none_or(|b| b.size < need) {
            if let Some(b) = self.staging.take() {
                gpu.destroy_buffer(b);
            }
            self.staging = Some(gpu.create_buffer(
                need,
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
                "view staging",
            )?);
        }
        let bgra = self.bgra();
        let dst = self.staging.as_mut().expect("a staging buffer").bytes_mut();
        for (d, s) in dst.chunks_exact_mut(4).zip(rgba.chunks_exact(4)) {
            if bgra {
                d.copy_from_slice(&[s[2], s[1], s[0], 255]);
            } else {
                d.copy_from_slice(&[s[0], s[1], s[2], 255]);
            }
        }
        Ok(())
    }

    /// Undefined -> copy destination, the copy, -> present source.
    fn record(&self, gpu: &Gpu, image: vk::Image) -> Result<()> {
        let dev = &gpu.device;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        let to_dst = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image)
            .subresource_range(range)];
        let to_present = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::NONE)
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(vk::ImageLayout::PRESENT_SRC_KHR)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image)
            .subresource_range(range)];
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            });
        let staging = self.staging.as_ref().expect("a staging buffer").handle;
        unsafe {
            dev.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())?;
            dev.begin_command_buffer(
                self.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            dev.cmd_pipeline_barrier2(
                self.cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_dst),
            );
            dev.cmd_copy_buffer_to_image(
                self.cmd,
                staging,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            );
            dev.cmd_pipeline_barrier2(
                self.cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_present),
            );
            dev.end_command_buffer(self.cmd)?;
        }
        Ok(())
    }

    /// Free the swapchain, the surface and the rest (waits for the device first).
    pub fn destroy(mut self, gpu: &Gpu) {
        unsafe {
            let _ = gpu.device.device_wait_idle();
            for s in self.done.drain(..) {
                gpu.device.destroy_semaphore(s, None);
            }
            gpu.device.destroy_semaphore(self.acquired, None);
            gpu.device.destroy_fence(self.fence, None);
            gpu.device
                .free_command_buffers(gpu.command_pool, &[self.cmd]);
            if let Some(b) = self.staging.take() {
                gpu.destroy_buffer(b);
            }
            self.swap_fn.destroy_swapchain(self.swapchain, None);
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}
