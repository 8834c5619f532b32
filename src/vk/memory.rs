//! Buffers and images with memory from gpu-allocator, and the command submission helpers.

use super::Gpu;
use anyhow::{anyhow, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

pub struct Buffer {
    pub handle: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    /// The mapped bytes of a host-visible buffer.
    pub fn bytes(&self) -> &[u8] {
        let a = self.allocation.as_ref().expect("live buffer");
        &a.mapped_slice().expect("host-visible buffer")[..self.size as usize]
    }
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        let size = self.size as usize;
        let a = self.allocation.as_mut().expect("live buffer");
        &mut a.mapped_slice_mut().expect("host-visible buffer")[..size]
    }
}

pub struct GpuImage {
    pub handle: vk::Image,
    pub bytes: u64,
    allocation: Option<Allocation>,
}

impl Gpu {
    pub fn create_buffer(
        &self,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
        name: &str,
    ) -> Result<Buffer> {
        let size = size.max(4);
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let handle = unsafe { self.device.create_buffer(&info, None) }?;
        let requirements = unsafe { self.device.get_buffer_memory_requirements(handle) };
        let allocation = self
            .allocator
            .lock()
            .unwrap()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| anyhow!("allocating buffer {name} ({size} bytes): {e}"))?;
        unsafe {
            self.device
                .bind_buffer_memory(handle, allocation.memory(), allocation.offset())
        }?;
        self.name_object(handle, name);
        Ok(Buffer {
            handle,
            size,
            allocation: Some(allocation),
        })
    }

    /// A host-visible buffer filled with `data`.
    pub fn upload_buffer(
        &self,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<Buffer> {
        let mut b = self.create_buffer(data.len() as u64, usage, MemoryLocation::CpuToGpu, name)?;
        b.bytes_mut()[..data.len()].copy_from_slice(data);
        Ok(b)
    }

    pub fn destroy_buffer(&self, mut b: Buffer) {
        if let Some(a) = b.allocation.take() {
            let _ = self.allocator.lock().unwrap().free(a);
        }
        unsafe { self.device.destroy_buffer(b.handle, None) };
    }

    pub fn create_image(&self, info: &vk::ImageCreateInfo, name: &str) -> Result<GpuImage> {
        let handle = unsafe { self.device.create_image(info, None) }
            .with_context(|| format!("creating image {name}"))?;
        let requirements = unsafe { self.device.get_image_memory_requirements(handle) };
        let allocation = self
            .allocator
            .lock()
            .unwrap()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| anyhow!("allocating image {name} ({} bytes): {e}", requirements.size))?;
        unsafe {
            self.device
                .bind_image_memory(handle, allocation.memory(), allocation.offset())
        }?;
        self.name_object(handle, name);
        Ok(GpuImage {
            handle,
            bytes: requirements.size,
            allocation: Some(allocation),
        })
    }

    pub fn destroy_image(&self, mut i: GpuImage) {
        if let Some(a) = i.allocation.take() {
            let _ = self.allocator.lock().unwrap().free(a);
        }
        unsafe { self.device.destroy_image(i.handle, None) };
    }

    pub fn allocate_command_buffer(&self) -> Result<vk::CommandBuffer> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        Ok(unsafe { self.device.allocate_command_buffers(&info) }?[0])
    }

    /// Submit one command buffer and wait for it, at most `timeout` (a hung GPU is an error, not a hang).
    pub fn submit_and_wait(
        &self,
        cmd: vk::CommandBuffer,
        timeout: std::time::Duration,
    ) -> Result<()> {
        let fence = unsafe {
            self.device
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }?;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
        let result = unsafe {
            self.device
                .queue_submit2(self.queue, &submit, fence)
                .and_then(|_| {
                    self.device
                        .wait_for_fences(&[fence], true, timeout.as_nanos() as u64)
                })
        };
        unsafe { self.device.destroy_fence(fence, None) };
        match result {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => Err(anyhow!("the GPU did not finish within {timeout:?}")),
            Err(e) => Err(anyhow!("queue submit failed: {e}")),
        }
    }

    /// Record with `f` into a fresh command buffer, submit and wait.
    pub fn one_shot(&self, f: impl FnOnce(vk::CommandBuffer) -> Result<()>) -> Result<()> {
        let cmd = self.allocate_command_buffer()?;
        let r = (|| {
            unsafe {
                self.device.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
            }?;
            f(cmd)?;
            unsafe { self.device.end_command_buffer(cmd) }?;
            self.submit_and_wait(cmd, std::time::Duration::from_secs(120))
        })();
        unsafe { self.device.free_command_buffers(self.command_pool, &[cmd]) };
        r
    }
}
