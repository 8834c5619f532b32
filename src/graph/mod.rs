//! The frame graph: declare -> compile (cull, order, barriers, lifetimes) -> execute;
//! plus an independent hazard check and Graphviz / JSON dumps of the plan.
//!
//! Everything here is plain data and needs no GPU; only the executor touches Vulkan.

pub mod access;
pub mod compile;
pub mod declare;
pub mod dump;
pub mod execute;
pub mod hazard;
pub mod steady;
pub mod synthetic;

#[cfg(test)]
mod fixtures;

pub use access::{Access, AccessInfo};
pub use compile::{compile, Culled, GraphError, ImageBarrier, ImagePlan, Plan};
pub use declare::{
    check_declared, format_block, format_texel_bytes, is_depth_format, mip_count, mip_extent,
    AnyAccess, Declared, FrameDesc, ImageDesc, ImageId, ImageRef, ImageUse, Lifetime, PassBuilder,
    PassDesc, PassId, PassKind, Read, ReadSet, Subresource, Write, ASTC_BLOCKS,
};
pub use dump::{format_name, to_dot, to_json};
pub use hazard::check_hazards;
pub use steady::steady_state;
pub use synthetic::synthetic;
