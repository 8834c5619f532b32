//! The Vulkan device: instance, physical device choice, logical device, queue, allocator.
//!
//! Headless (no surface): everything renders into images the frame graph owns and is read
//! back. Vulkan 1.3 with synchronization2 and dynamic rendering is required.

use super::debug::{self, Message, MessageLog};
use super::owned::{Core, Owned, Release, WaitIdle};
use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_char, CStr};
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

/// How to open the device.
#[derive(Clone, Debug, Default)]
pub struct GpuOptions {
    /// Enable the Khronos validation layer with synchronization validation.
    pub validate: bool,
    /// Pick the device whose name contains this (case-insensitive).
    pub device: Option<String>,
}

impl GpuOptions {
    /// Options from the environment: `SPECULA_VALIDATE=1`, `SPECULA_DEVICE=name`.
    pub fn from_env() -> Self {
        let config = crate::config::Config::get();
        GpuOptions {
            validate: config.validate,
            device: config.device.clone(),
        }
    }
}

/// No Vulkan driver could be loaded or none offers a usable device (exit status 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoDevice(pub String);

pub const INSTALL_HINT: &str =
    "install the lavapipe CPU driver: sudo apt-get install mesa-vulkan-drivers libvulkan1 (or run scripts/setup.sh)";

pub struct Gpu {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub props: vk::PhysicalDeviceProperties,
    pub features: vk::PhysicalDeviceFeatures,
    pub name: String,
    pub driver: String,
    pub debug_utils: Option<ash::ext::debug_utils::Device>,
    pub messages: MessageLog,
    pub validating: bool,
    pub command_pool: vk::CommandPool,
    /// The device and what is made with it once, shared with every object made from it
    /// ([`super::owned`]): destroyed after the last of them.
    pub(crate) core: Arc<Core>,
}

fn has_layer(entry: &ash::Entry, name: &CStr) -> bool {
    unsafe { entry.enumerate_instance_layer_properties() }
        .unwrap_or_default()
        .iter()
        .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == name))
}

fn has_instance_ext(entry: &ash::Entry, name: &CStr) -> bool {
    unsafe { entry.enumerate_instance_extension_properties(None) }
        .unwrap_or_default()
        .iter()
        .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
}

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

impl Gpu {
    pub fn new(opts: &GpuOptions) -> Result<Gpu> {
        Self::open(opts, None)
    }

    /// A device that can also present to windows on `display` (`specula view`): the surface
    /// instance extensions and VK_KHR_swapchain on top of what [`Gpu::new`] enables.
    pub fn with_display(
        opts: &GpuOptions,
        display: raw_window_handle::RawDisplayHandle,
    ) -> Result<Gpu> {
        Self::open(opts, Some(display))
    }

    fn open(
        opts: &GpuOptions,
        display: Option<raw_window_handle::RawDisplayHandle>,
    ) -> Result<Gpu> {
        let entry = unsafe { ash::Entry::load() }
            .map_err(|e| NoDevice(format!("no Vulkan loader ({e}); {INSTALL_HINT}")))?;

        let messages: MessageLog = Arc::new(Mutex::new(Vec::new()));
        let debug_ext = has_instance_ext(&entry, ash::ext::debug_utils::NAME);
        if opts.validate && !has_layer(&entry, VALIDATION_LAYER) {
            bail!(NoDevice(
                "validation requested but VK_LAYER_KHRONOS_validation is not installed: \
                 sudo apt-get install vulkan-validationlayers (or run scripts/setup.sh)"
                    .into()
            ));
        }
        let surface_exts: &[*const c_char] = match display {
            Some(d) => ash_window::enumerate_required_extensions(d).map_err(|e| {
                NoDevice(format!("no Vulkan surface support for this display ({e})"))
            })?,
            None => &[],
        };
        let (instance, debug_instance) =
            create_instance(&entry, opts.validate, debug_ext, surface_exts, &messages)?;

        let (physical, queue_family) = match pick_device(&instance, opts.device.as_deref()) {
            Ok(p) => p,
            Err(e) => {
                unsafe {
                    if let Some((di, m)) = &debug_instance {
                        di.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                return Err(e);
            }
        };
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let supported = unsafe { instance.get_physical_device_features(physical) };
        let name = props
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let driver = driver_string(&instance, physical);

        // Optional core features we use when present; the scene checks them before relying on them.
        let features = vk::PhysicalDeviceFeatures {
            sampler_anisotropy: supported.sampler_anisotropy,
            logic_op: supported.logic_op,
            independent_blend: supported.independent_blend,
            ..Default::default()
        };
        // DEPTH_ATTACHMENT_OPTIMAL / DEPTH_READ_ONLY_OPTIMAL on depth-only aspects (core in 1.2).
        let mut f12 =
            vk::PhysicalDeviceVulkan12Features::default().separate_depth_stencil_layouts(true);
        // maintenance4 (required in 1.3) relaxes interface matching: one fullscreen vertex
        // shader can feed fragment shaders that do not read its v_uv.
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default()
            .synchronization2(true)
            .dynamic_rendering(true)
            .maintenance4(true);
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let device_exts = [ash::khr::swapchain::NAME.as_ptr()];
        let device_exts: &[*const c_char] = if display.is_some() { &device_exts } else { &[] };
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(device_exts)
            .enabled_features(&features)
            .push_next(&mut f12)
            .push_next(&mut f13);
        let device = unsafe { instance.create_device(physical, &device_info, None) }
            .context("creating the Vulkan device")?;
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let debug_utils = debug_ext.then(|| ash::ext::debug_utils::Device::new(&instance, &device));

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| anyhow!("creating the GPU memory allocator: {e}"))?;
        let command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }?;

        let core = Arc::new(Core {
            instance: instance.clone(),
            device: device.clone(),
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool,
            debug_instance,
            _messages: messages.clone(),
            _entry: entry.clone(),
        });
        Ok(Gpu {
            entry,
            instance,
            physical,
            device,
            queue,
            queue_family,
            props,
            features,
            name,
            driver,
            debug_utils,
            messages,
            validating: opts.validate,
            command_pool,
            core,
        })
    }

    /// The validation messages reported so far (warnings and errors).
    pub fn messages(&self) -> Vec<Message> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.props.limits
    }

    /// The size of the device's largest device-local memory heap, in bytes. On a CPU device,
    /// whose device memory is host memory, the larger of that and the host's physical memory:
    /// lavapipe (Mesa 22.3) reports a fixed 2 GiB heap yet allocates from all of it.
    pub fn largest_device_heap(&self) -> u64 {
        let m = unsafe {
            self.instance
                .get_physical_device_memory_properties(self.physical)
        };
        let heap = m
            .memory_heaps_as_slice()
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0);
        if self.props.device_type != vk::PhysicalDeviceType::CPU {
            return heap;
        }
        heap.max(physical_memory().unwrap_or(0))
    }

    /// Timestamp period in nanoseconds per tick.
    pub fn timestamp_period(&self) -> f64 {
        self.props.limits.timestamp_period as f64
    }

    pub fn format_features(&self, format: vk::Format) -> vk::FormatFeatureFlags {
        unsafe {
            self.instance
                .get_physical_device_format_properties(self.physical, format)
        }
        .optimal_tiling_features
    }

    /// Give a Vulkan object a name the validation layer and debuggers show.
    pub fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(du) = &self.debug_utils {
            let Ok(cname) = std::ffi::CString::new(name) else {
                return;
            };
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(handle)
                .object_name(&cname);
            unsafe {
                let _ = du.set_debug_utils_object_name(&info);
            }
        }
    }

    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(du) = &self.debug_utils {
            let Ok(cname) = std::ffi::CString::new(name) else {
                return;
            };
            let label = vk::DebugUtilsLabelEXT::default().label_name(&cname);
            unsafe { du.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(du) = &self.debug_utils {
            unsafe { du.cmd_end_debug_utils_label(cmd) };
        }
    }
}

/// The Vulkan 1.3 instance, with the validation layer and synchronization validation when
/// `validate`, and a messenger that logs into `messages` where debug utils exist.
#[allow(clippy::type_complexity)]
fn create_instance(
    entry: &ash::Entry,
    validate: bool,
    debug_ext: bool,
    surface_exts: &[*const c_char],
    messages: &MessageLog,
) -> Result<(
    ash::Instance,
    Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
)> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"specula")
        .api_version(vk::API_VERSION_1_3);
    let mut layers: Vec<*const c_char> = Vec::new();
    let mut exts: Vec<*const c_char> = Vec::new();
    if validate {
        layers.push(VALIDATION_LAYER.as_ptr());
    }
    if debug_ext {
        exts.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    exts.extend_from_slice(surface_exts);
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    // The messenger's user data: a pointer to the log, kept alive by `messages`.
    let user = Arc::as_ptr(messages) as *mut std::ffi::c_void;
    let messenger_info = || {
        vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(debug::callback))
            .user_data(user)
    };
    // One copy chained into instance creation (catches its messages), one for the messenger.
    let mut instance_messenger = messenger_info();
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&exts);
    if validate {
        info = info.push_next(&mut features);
    }
    // The messenger only where validating: without the layer it would print the driver's
    // own notes (lavapipe logs each error it returns, VK_ERROR_OUT_OF_DEVICE_MEMORY).
    let messenger = debug_ext && validate;
    if messenger {
        // Also catches messages from instance creation itself.
        info = info.push_next(&mut instance_messenger);
    }
    let instance = unsafe { entry.create_instance(&info, None) }.map_err(|e| {
        NoDevice(format!(
            "cannot create a Vulkan 1.3 instance ({e}); {INSTALL_HINT}"
        ))
    })?;
    let debug_instance = if messenger {
        let di = ash::ext::debug_utils::Instance::new(entry, &instance);
        let m = unsafe { di.create_debug_utils_messenger(&messenger_info(), None) }?;
        Some((di, m))
    } else {
        None
    };

    Ok((instance, debug_instance))
}

/// The driver's name and version, as the device reports them.
fn driver_string(instance: &ash::Instance, physical: vk::PhysicalDevice) -> String {
    let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver_props);
    unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    format!(
        "{} {}",
        driver_props
            .driver_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        driver_props
            .driver_info_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    )
    .trim()
    .to_string()
}

/// The device named by `want` (a case-insensitive substring), else a discrete GPU, else any.
fn pick_device(instance: &ash::Instance, want: Option<&str>) -> Result<(vk::PhysicalDevice, u32)> {
    let devices = unsafe { instance.enumerate_physical_devices() }.unwrap_or_default();
    let mut candidates = Vec::new();
    for pd in devices {
        let props = unsafe { instance.get_physical_device_properties(pd) };
        if props.api_version < vk::API_VERSION_1_3 {
            continue;
        }
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let Some(qf) = families.iter().position(|f| {
            f.queue_flags
                .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
                && f.timestamp_valid_bits > 0
        }) else {
            continue;
        };
        let name = props
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        candidates.push((pd, qf as u32, name, props.device_type));
    }
    if candidates.is_empty() {
        bail!(NoDevice(format!(
            "no Vulkan 1.3 device found; {INSTALL_HINT}"
        )));
    }
    if let Some(want) = want {
        let w = want.to_lowercase();
        return candidates
            .iter()
            .find(|c| c.2.to_lowercase().contains(&w))
            .map(|c| (c.0, c.1))
            .ok_or_else(|| {
                let names: Vec<_> = candidates.iter().map(|c| c.2.clone()).collect();
                NoDevice(format!(
                    "no Vulkan device matches '{want}' (have: {})",
                    names.join(", ")
                ))
                .into()
            });
    }
    let best = candidates
        .iter()
        .find(|c| c.3 == vk::PhysicalDeviceType::DISCRETE_GPU)
        .unwrap_or(&candidates[0]);
    Ok((best.0, best.1))
}

impl Gpu {
    /// Own `handle` (made from this device): released when the returned value drops.
    pub fn own<H: Release>(&self, handle: H) -> Owned<H> {
        Owned::new(&self.core, handle)
    }

    /// A guard that waits for the device when dropped ([`WaitIdle`]).
    pub fn wait_idle_on_drop(&self) -> WaitIdle {
        WaitIdle::new(&self.core)
    }
}

impl Drop for Gpu {
    /// The device itself goes with the last object made from it ([`Core`]). Under the
    /// allocation-failure test hook (debug builds), say how many objects are still alive
    /// now: every error path must have released what it made.
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
        }
        if cfg!(debug_assertions) && crate::config::Config::get().hooks.fail_allocation.is_some() {
            eprintln!(
                "specula: live Vulkan objects at device close: {}",
                super::owned::live_summary()
            );
        }
    }
}

/// The host's physical memory in bytes, None where the system does not say.
pub fn physical_memory() -> Option<u64> {
    // SAFETY: sysconf only reads system configuration.
    let (pages, page) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    (pages > 0 && page > 0).then(|| pages as u64 * page as u64)
}
