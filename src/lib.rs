//! specula: a renderer on raw Vulkan for the techniques of "Buffers and Mapping Techniques".
//!
//! Data flows one way: scene file -> [`scene::Scene`] -> `assets` -> `features::Features`
//! (decided once) and `gpu_scene` (built once) -> `frame::describe` (the nodes this scene
//! needs) -> [`graph::compile()`] (order, barriers, lifetimes) -> [`node::Prepared`] (the kept
//! passes built, recorded, submitted) -> images read back -> files.
//!
//! # The library surface
//!
//! What another program may rely on is public and documented: [`scene`] (load and parse a
//! scene file, with `--set` overrides, errors as one line naming the file and key),
//! [`render`] ([`render::Renderer`]: a scene prepared on a device, run, read back), [`graph`]
//! (the frame graph: declare, compile, check hazards, execute, dump), [`node`] (a pass as a
//! node, and [`node::Prepared`], the one way to run a graph), [`vk`] (opening a device:
//! [`vk::Gpu`], [`vk::GpuOptions`]), [`image_io`] (the careful reader and the image writers),
//! [`InputError`] and [`SHOWCASE`].
//!
//! The other modules are the program's own. Those the `specula` binary and the integration
//! tests reach into are `#[doc(hidden)] pub` (no promise: they change with the program); the
//! rest are `pub(crate)`.

// The stable surface.
pub mod graph;
pub mod image_io;
pub mod node;
pub mod render;
pub mod scene;
pub mod vk;

// The program's own, public only for the binary (src/main.rs) and the integration tests
// (tests/, examples/): no promise to other users.
#[doc(hidden)]
pub mod accum;
#[doc(hidden)]
pub mod assets;
#[doc(hidden)]
pub mod bench;
#[doc(hidden)]
pub mod check;
#[doc(hidden)]
pub mod cli;
// The environment read once: its test-hook switch is read by its own tests only.
#[doc(hidden)]
pub mod config;
#[doc(hidden)]
pub mod envmap;
#[doc(hidden)]
pub mod exr_levels;
#[doc(hidden)]
pub mod features;
#[doc(hidden)]
pub mod footprint;
#[doc(hidden)]
pub mod frame;
#[doc(hidden)]
pub mod ktx;
#[doc(hidden)]
pub mod metrics;
#[doc(hidden)]
pub mod panic_guard;
#[doc(hidden)]
pub mod passes;
// Sample patterns: `samples` is for the accumulation tests.
#[doc(hidden)]
pub mod provenance;
#[doc(hidden)]
pub mod sampling;
// The tev display-server client (`render --tev`, `view --tev`).
#[doc(hidden)]
pub mod tev;
#[doc(hidden)]
pub mod texels;
#[doc(hidden)]
pub mod view;

// Internal: nothing outside the crate names them.
pub(crate) mod budget;
pub(crate) mod camera;
pub(crate) mod gpu_scene;
pub(crate) mod mirror;
pub(crate) mod naga_spirv;
pub(crate) mod range;
pub(crate) mod shader_compile;
pub(crate) mod shading;
pub(crate) mod visibility;

/// The SPIR-V of every shader in `shaders/`, compiled by build.rs.
#[doc(hidden)]
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

/// Bad input that is the user's to fix (exit status 2): one line naming the file and key.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// The built-in showcase scene (also `scenes/showcase.toml`): every technique of the lecture
/// in one picture. The tests and benches use `scenes/simple.toml`, the showcase before it.
pub const SHOWCASE: &str = include_str!("../scenes/showcase.toml");
