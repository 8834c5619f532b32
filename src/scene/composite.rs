//! `[[composite]]`: the image made of several renders of the scene, combined by the
//! accumulation buffer's operations in the order written, then RETURN (the lecture's
//! compositing). Each `accum` or `load` step renders the scene with its own `set` overrides
//! (the `--set` syntax, `crate::scene::overrides`) applied to the file without its
//! `[[composite]]` entries; `mult` and `add` act on the buffer alone. Each render's scene is
//! built and validated by the parser with the file (`parse::step_renders`), so a bad override
//! is bad input before anything renders. Here the step's limits.

pub use crate::scene::types::CompositeStep;

/// The most `[[composite]]` steps (each render costs a frame of its own).
pub const MAX_COMPOSITE_STEPS: usize = 256;
/// The most bytes the renders may hold together (each is kept as RGBA32F until combined).
pub const MAX_COMPOSITE_BYTES: u64 = 1 << 31;
