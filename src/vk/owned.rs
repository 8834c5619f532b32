//! Vulkan objects owned: every handle the renderer keeps is an [`Owned`] (or a [`Buffer`] /
//! [`GpuImage`], which own their memory too), released by `Drop` through the device it holds
//! a share of. The device itself ([`Core`]) goes with its last holder, after every object
//! made from it, so no object can outlive its device and no error path has to release by
//! hand.
//!
//! A live-object count per handle type is kept here (incremented where an object is made,
//! decremented where it is dropped): [`live`] says what is alive now, and a device closed
//! with objects still alive says so under the allocation-failure test hook
//! (`SPECULA_FAIL_ALLOCATION`, debug builds), which tests/cli/hostile.rs's walk reads.
//!
//! [`Buffer`]: super::Buffer
//! [`GpuImage`]: super::GpuImage

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Mutex;

/// The device, its instance and what is made with them once: destroyed when the last
/// object made from it (and the [`super::Gpu`]) has gone.
pub struct Core {
    pub(crate) instance: ash::Instance,
    pub(crate) device: ash::Device,
    pub(crate) allocator: ManuallyDrop<Mutex<Allocator>>,
    pub(crate) command_pool: vk::CommandPool,
    pub(crate) debug_instance:
        Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// The messenger's log: its callback writes here until the messenger is destroyed, so it
    /// lives as long as the device (the validation layer reports at device destruction).
    pub(crate) _messages: super::debug::MessageLog,
    /// The loader, unloaded last (the entry holds the library): every call above goes
    /// through it.
    pub(crate) _entry: ash::Entry,
}

impl Drop for Core {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(self.command_pool, None);
            // The allocator frees its memory blocks through the device: drop it first.
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some((di, m)) = &self.debug_instance {
                di.destroy_debug_utils_messenger(*m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The kinds of object counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Buffer,
    Image,
    ImageView,
    Sampler,
    ShaderModule,
    Pipeline,
    PipelineLayout,
    DescriptorSetLayout,
    DescriptorPool,
    QueryPool,
    CommandBuffer,
    Fence,
}

impl Kind {
    pub const ALL: [Kind; 12] = [
        Kind::Buffer,
        Kind::Image,
        Kind::ImageView,
        Kind::Sampler,
        Kind::ShaderModule,
        Kind::Pipeline,
        Kind::PipelineLayout,
        Kind::DescriptorSetLayout,
        Kind::DescriptorPool,
        Kind::QueryPool,
        Kind::CommandBuffer,
        Kind::Fence,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Buffer => "buffer",
            Kind::Image => "image",
            Kind::ImageView => "image view",
            Kind::Sampler => "sampler",
            Kind::ShaderModule => "shader module",
            Kind::Pipeline => "pipeline",
            Kind::PipelineLayout => "pipeline layout",
            Kind::DescriptorSetLayout => "descriptor set layout",
            Kind::DescriptorPool => "descriptor pool",
            Kind::QueryPool => "query pool",
            Kind::CommandBuffer => "command buffer",
            Kind::Fence => "fence",
        }
    }
}

static LIVE: [AtomicI64; 12] = [const { AtomicI64::new(0) }; 12];

pub(crate) fn made(kind: Kind) {
    LIVE[kind as usize].fetch_add(1, Ordering::Relaxed);
}

pub(crate) fn released(kind: Kind) {
    LIVE[kind as usize].fetch_sub(1, Ordering::Relaxed);
}

/// The objects alive now in this process, per kind (the kinds with none left out).
pub fn live() -> Vec<(Kind, i64)> {
    Kind::ALL
        .iter()
        .map(|&k| (k, LIVE[k as usize].load(Ordering::Relaxed)))
        .filter(|&(_, n)| n != 0)
        .collect()
}

/// "0", or the total and each kind alive: "3 (pipeline 2, descriptor pool 1)".
pub fn live_summary() -> String {
    let live = live();
    let total: i64 = live.iter().map(|l| l.1).sum();
    if live.is_empty() {
        return "0".into();
    }
    let kinds: Vec<String> = live
        .iter()
        .map(|(k, n)| format!("{} {n}", k.name()))
        .collect();
    format!("{total} ({})", kinds.join(", "))
}

/// A handle that [`Owned`] can release.
pub trait Release: Copy {
    const KIND: Kind;
    /// # Safety
    /// The handle was made from `core`'s device, and nothing uses it any more.
    unsafe fn release(self, core: &Core);
}

macro_rules! release_with {
    ($ty:ty, $kind:ident, $f:ident) => {
        impl Release for $ty {
            const KIND: Kind = Kind::$kind;
            unsafe fn release(self, core: &Core) {
                core.device.$f(self, None)
            }
        }
    };
}

release_with!(vk::ImageView, ImageView, destroy_image_view);
release_with!(vk::Sampler, Sampler, destroy_sampler);
release_with!(vk::ShaderModule, ShaderModule, destroy_shader_module);
release_with!(vk::Pipeline, Pipeline, destroy_pipeline);
release_with!(vk::PipelineLayout, PipelineLayout, destroy_pipeline_layout);
release_with!(
    vk::DescriptorSetLayout,
    DescriptorSetLayout,
    destroy_descriptor_set_layout
);
release_with!(vk::DescriptorPool, DescriptorPool, destroy_descriptor_pool);
release_with!(vk::QueryPool, QueryPool, destroy_query_pool);
release_with!(vk::Fence, Fence, destroy_fence);

impl Release for vk::CommandBuffer {
    const KIND: Kind = Kind::CommandBuffer;
    unsafe fn release(self, core: &Core) {
        core.device.free_command_buffers(core.command_pool, &[self])
    }
}

/// A Vulkan handle released when dropped, holding a share of its device. The holder makes
/// sure the GPU is done with it first (the executor and [`crate::node::Prepared`] wait for
/// the device before their passes go).
pub struct Owned<H: Release> {
    handle: H,
    core: std::sync::Arc<Core>,
}

impl<H: Release> Owned<H> {
    pub(crate) fn new(core: &std::sync::Arc<Core>, handle: H) -> Self {
        made(H::KIND);
        Owned {
            handle,
            core: core.clone(),
        }
    }

    pub fn raw(&self) -> H {
        self.handle
    }
}

impl<H: Release> std::ops::Deref for Owned<H> {
    type Target = H;
    fn deref(&self) -> &H {
        &self.handle
    }
}

impl<H: Release + std::fmt::Debug> std::fmt::Debug for Owned<H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.handle.fmt(f)
    }
}

impl<H: Release> Drop for Owned<H> {
    fn drop(&mut self) {
        unsafe { self.handle.release(&self.core) };
        released(H::KIND);
    }
}

/// Waits for the device when dropped, holding a share of it: the first field of a holder of
/// GPU objects ([`crate::node::Prepared`], the executor), so the GPU has finished with them
/// before they go.
pub struct WaitIdle(std::sync::Arc<Core>);

impl WaitIdle {
    pub(crate) fn new(core: &std::sync::Arc<Core>) -> Self {
        WaitIdle(core.clone())
    }
}

impl Drop for WaitIdle {
    fn drop(&mut self) {
        unsafe {
            let _ = self.0.device.device_wait_idle();
        }
    }
}
