//! Buffers and images with memory from gpu-allocator, and the command submission helpers.

use super::owned::{made, released, Core, Kind, Owned};
use super::Gpu;
use anyhow::{anyhow, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::{AllocationError, MemoryLocation};
#[cfg(debug_assertions)]
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// The device had no memory for an image or buffer (exit status 2: the scene does not fit
/// this device). Whatever was allocated before is released by the callers' error paths.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct OutOfDeviceMemory(pub String);

/// `SPECULA_FAIL_ALLOCATION=N` (a test hook, debug builds only: `config::TestHooks`): the
/// process's Nth image or buffer allocation, and every one after it, fails as out of device
/// memory. Tests use it to reach each error path that a full device would; unset, nothing is
/// made to fail.
#[cfg(debug_assertions)]
fn injected_failure() -> bool {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    match crate::config::Config::get().hooks.fail_allocation {
        Some(n) => COUNT.fetch_add(1, Ordering::Relaxed) + 1 >= n,
        None => false,
    }
}

/// A release build injects no failure.
#[cfg(not(debug_assertions))]
fn injected_failure() -> bool {
    false
}

/// A Vulkan error of creating `what`, out-of-memory ones as [`OutOfDeviceMemory`].
fn create_error(what: &str, e: vk::Result) -> anyhow::Error {
    match e {
        vk::Result::ERROR_OUT_OF_DEVICE_MEMORY | vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
            OutOfDeviceMemory(format!("out of device memory creating {what} ({e})")).into()
        }
        e => anyhow!("creating {what}: {e}"),
    }
}

/// A buffer and its memory, released when dropped (through the device it holds a share of).
pub struct Buffer {
    pub handle: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
    core: Arc<Core>,
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if let Some(a) = self.allocation.take() {
            let _ = self.core.allocator.lock().unwrap().free(a);
        }
        unsafe { self.core.device.destroy_buffer(self.handle, None) };
        released(Kind::Buffer);
    }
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

/// An image and its memory, released when dropped.
pub struct GpuImage {
    pub handle: vk::Image,
    pub bytes: u64,
    allocation: Option<Allocation>,
    core: Arc<Core>,
}

impl Drop for GpuImage {
    fn drop(&mut self) {
        if let Some(a) = self.allocation.take() {
            let _ = self.core.allocator.lock().unwrap().free(a);
        }
        unsafe { self.core.device.destroy_image(self.handle, None) };
        released(Kind::Image);
    }
}

impl Gpu {
    /// Memory for `requirements` at `location`, bound by `bind`; on any failure nothing is
    /// left allocated (the caller destroys its handle).
    fn allocate_bound(
        &self,
        what: &str,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        bind: impl FnOnce(&Allocation) -> ash::prelude::VkResult<()>,
    ) -> Result<Allocation> {
        if injected_failure() {
            return Err(OutOfDeviceMemory(format!(
                "out of device memory allocating {what} (SPECULA_FAIL_ALLOCATION)"
            ))
            .into());
        }
        let allocation = self
            .core
            .allocator
            .lock()
            .unwrap()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| match e {
                AllocationError::OutOfMemory => {
                    OutOfDeviceMemory(format!("out of device memory allocating {what}")).into()
                }
                e => anyhow!("allocating {what}: {e}"),
            })?;
        if let Err(e) = bind(&allocation) {
            let _ = self.core.allocator.lock().unwrap().free(allocation);
            return Err(create_error(what, e));
        }
        Ok(allocation)
    }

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
        let what = format!("buffer {name} ({size} bytes)");
        let handle = unsafe { self.device.create_buffer(&info, None) }
            .map_err(|e| create_error(&what, e))?;
        let requirements = unsafe { self.device.get_buffer_memory_requirements(handle) };
        let allocation = self
            .allocate_bound(&what, name, requirements, location, true, |a| unsafe {
                self.device
                    .bind_buffer_memory(handle, a.memory(), a.offset())
            })
            .inspect_err(|_| unsafe { self.device.destroy_buffer(handle, None) })?;
        self.name_object(handle, name);
        made(Kind::Buffer);
        Ok(Buffer {
            handle,
            size,
            allocation: Some(allocation),
            core: self.core.clone(),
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

    pub fn create_image(&self, info: &vk::ImageCreateInfo, name: &str) -> Result<GpuImage> {
        let handle = unsafe { self.device.create_image(info, None) }
            .map_err(|e| create_error(&format!("image {name}"), e))?;
        let requirements = unsafe { self.device.get_image_memory_requirements(handle) };
        let what = format!("image {name} ({} bytes)", requirements.size);
        let location = MemoryLocation::GpuOnly;
        let allocation = self
            .allocate_bound(&what, name, requirements, location, false, |a| unsafe {
                self.device
                    .bind_image_memory(handle, a.memory(), a.offset())
            })
            .inspect_err(|_| unsafe { self.device.destroy_image(handle, None) })?;
        self.name_object(handle, name);
        made(Kind::Image);
        Ok(GpuImage {
            handle,
            bytes: requirements.size,
            allocation: Some(allocation),
            core: self.core.clone(),
        })
    }

    pub fn allocate_command_buffer(&self) -> Result<Owned<vk::CommandBuffer>> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        Ok(self.own(unsafe { self.device.allocate_command_buffers(&info) }?[0]))
    }

    /// Submit one command buffer and wait for it, at most `timeout` (a hung GPU is an error, not a hang).
    pub fn submit_and_wait(
        &self,
        cmd: vk::CommandBuffer,
        timeout: std::time::Duration,
    ) -> Result<()> {
        self.submit_and_wait_with(cmd, &[], &[], timeout)
    }

    /// [`Gpu::submit_and_wait`], the submission waiting on `waits` and signalling `signals`
    /// (a swapchain's acquire and present semaphores).
    pub fn submit_and_wait_with(
        &self,
        cmd: vk::CommandBuffer,
        waits: &[vk::SemaphoreSubmitInfo],
        signals: &[vk::SemaphoreSubmitInfo],
        timeout: std::time::Duration,
    ) -> Result<()> {
        let owned = self.own(unsafe {
            self.device
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }?);
        let fence = *owned;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default()
            .wait_semaphore_infos(waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(signals)];
        let result = unsafe {
            self.device
                .queue_submit2(self.queue, &submit, fence)
                .and_then(|_| {
                    self.device
                        .wait_for_fences(&[fence], true, timeout.as_nanos() as u64)
                })
        };
        drop(owned);
        match result {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => Err(anyhow!("the GPU did not finish within {timeout:?}")),
            Err(e) => Err(anyhow!("queue submit failed: {e}")),
        }
    }

    /// Record with `f` into a fresh command buffer, submit and wait.
    pub fn one_shot(&self, f: impl FnOnce(vk::CommandBuffer) -> Result<()>) -> Result<()> {
        let owned = self.allocate_command_buffer()?;
        let cmd = *owned;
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
        drop(owned);
        r
    }
}
