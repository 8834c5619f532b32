//! The Vulkan device and the small helpers every pass needs.

pub mod context;
pub mod debug;
pub mod memory;
pub mod owned;
pub mod pipeline;

pub use context::{Gpu, GpuOptions, NoDevice};
pub use debug::Message;
pub use memory::{Buffer, GpuImage, OutOfDeviceMemory};
pub use owned::{live, Owned, WaitIdle};
