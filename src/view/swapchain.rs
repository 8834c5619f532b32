//! The window's swapchain: acquire an image, hand it to the frame graph (an external image
//! its present node blits into, with the acquire semaphore to wait on and a present semaphore
//! to signal), present it. The graph's executor waits for each frame's submission, so one
//! frame is in flight: the acquire semaphore is free again when the next acquire reuses it,
//! and each image's present semaphore when that image is acquired again.

use crate::graph::execute::Bindings;
use crate::graph::ImageId;
use crate::vk::Gpu;
use anyhow::{bail, Context as _, Result};
use ash::vk;
use std::time::Duration;

pub struct Swapchain {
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
}

/// What the images are made for: the present node's blit.
pub const USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::TRANSFER_DST;

/// An acquired image, to run a frame into and then present.
pub struct Acquired {
    index: u32,
    image: [(ImageId, vk::Image, vk::ImageUsageFlags); 1],
}

impl Swapchain {
    /// A swapchain on `surface` (made by `ash_window::create_surface`) of `size` pixels;
    /// `encoded`: the frame's output is sRGB-encoded bits already (a UNORM format shows them),
    /// else linear or sRGB colour (an sRGB format encodes it).
    pub fn new(
        gpu: &Gpu,
        surface: vk::SurfaceKHR,
        size: (u32, u32),
        encoded: bool,
    ) -> Result<Swapchain> {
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
        let acquired = unsafe {
            gpu.device
                .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
        }?;
        let mut s = Swapchain {
            surface_fn,
            swap_fn,
            surface,
            swapchain: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format: vk::Format::UNDEFINED,
            extent: vk::Extent2D::default(),
            acquired,
            done: Vec::new(),
        };
        s.recreate(gpu, size, encoded)?;
        Ok(s)
    }

    /// The format family the images have now: UNORM (true) or sRGB.
    pub fn encoded(&self) -> bool {
        matches!(
            self.format,
            vk::Format::B8G8R8A8_UNORM | vk::Format::R8G8B8A8_UNORM
        )
    }

    /// (Re)make the swapchain for a window of `size` (the surface's own extent wins where it
    /// has one). Waits for the device first: nothing may still use the old images.
    pub fn recreate(&mut self, gpu: &Gpu, size: (u32, u32), encoded: bool) -> Result<()> {
        unsafe { gpu.device.device_wait_idle() }?;
        let caps = unsafe {
            self.surface_fn
                .get_physical_device_surface_capabilities(gpu.physical, self.surface)
        }?;
        if !caps.supported_usage_flags.contains(USAGE) {
            bail!("the window's swapchain images cannot be blitted into (no TRANSFER_DST)");
        }
        let formats = unsafe {
            self.surface_fn
                .get_physical_device_surface_formats(gpu.physical, self.surface)
        }?;
        let pick = if encoded {
            [vk::Format::B8G8R8A8_UNORM, vk::Format::R8G8B8A8_UNORM]
        } else {
            [vk::Format::B8G8R8A8_SRGB, vk::Format::R8G8B8A8_SRGB]
        };
        let blits = |f: vk::Format| {
            gpu.format_features(f)
                .contains(vk::FormatFeatureFlags::BLIT_DST)
        };
        let format = pick
            .iter()
            .find_map(|f| formats.iter().find(|s| s.format == *f && blits(*f)))
            .copied()
            .with_context(|| {
                format!(
                    "the window offers no {} 8-bit RGBA or BGRA swapchain format to blit into",
                    if encoded { "UNORM" } else { "sRGB" }
                )
            })?;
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
            .image_usage(USAGE)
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

    /// The next image, as the graph's external image `id`; None when the swapchain no longer
    /// fits the window (recreate it).
    pub fn acquire(&mut self, id: ImageId) -> Result<Option<Acquired>> {
        let timeout = Duration::from_secs(60).as_nanos() as u64;
        let acquired = unsafe {
            self.swap_fn.acquire_next_image(
                self.swapchain,
                timeout,
                self.acquired,
                vk::Fence::null(),
            )
        };
        // Suboptimal still signals the semaphore: the frame runs, its present says stale.
        let index = match acquired {
            Ok((i, _)) => i,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => return Ok(None),
            Err(e) => bail!("acquiring a swapchain image: {e}"),
        };
        Ok(Some(Acquired {
            index,
            image: [(id, self.images[index as usize], USAGE)],
        }))
    }

    /// What the frame into `a` binds: the image, the acquire semaphore to wait on, the
    /// image's present semaphore to signal.
    pub fn bindings<'a>(&self, a: &'a Acquired) -> Bindings<'a> {
        Bindings {
            images: &a.image,
            wait: Some(self.acquired),
            signal: Some(self.done[a.index as usize]),
            window: None,
        }
    }

    /// Present `a` once its frame ran; false when the swapchain is stale (recreate it).
    pub fn present(&self, gpu: &Gpu, a: Acquired) -> Result<bool> {
        let swapchains = [self.swapchain];
        let indices = [a.index];
        let wait = [self.done[a.index as usize]];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&wait)
            .swapchains(&swapchains)
            .image_indices(&indices);
        match unsafe { self.swap_fn.queue_present(gpu.queue, &info) } {
            Ok(false) => Ok(true),
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(false),
            Err(e) => bail!("presenting: {e}"),
        }
    }

    /// Free the swapchain, the surface and the semaphores (waits for the device first).
    pub fn destroy(mut self, gpu: &Gpu) {
        unsafe {
            let _ = gpu.device.device_wait_idle();
            for s in self.done.drain(..) {
                gpu.device.destroy_semaphore(s, None);
            }
            gpu.device.destroy_semaphore(self.acquired, None);
            self.swap_fn.destroy_swapchain(self.swapchain, None);
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}
