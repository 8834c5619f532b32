//! specula: a renderer on raw Vulkan for the techniques of "Buffers and Mapping Techniques".
//!
//! Data flows one way: scene file -> [`scene::Scene`] -> [`assets`] -> [`features::Features`]
//! (decided once) and [`gpu_scene`] (built once) -> [`frame::describe`] (the nodes this scene
//! needs) -> [`graph::compile()`] (order, barriers, lifetimes) -> [`node::Prepared`] (the kept
//! passes built, recorded, submitted) -> images read back -> files.

pub mod accum;
pub mod assets;
pub mod bench;
pub mod camera;
pub mod check;
pub mod cli;
pub mod config;
pub mod envmap;
pub mod exr_levels;
pub mod features;
pub mod footprint;
pub mod frame;
pub mod gpu_scene;
pub mod graph;
pub mod image_io;
pub mod ktx;
pub mod metrics;
pub mod mirror;
pub mod naga_spirv;
pub mod node;
pub mod panic_guard;
pub mod passes;
pub mod provenance;
pub mod range;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shader_compile;
pub mod shading;
pub mod tev;
pub mod texels;
pub mod view;
pub mod visibility;
pub mod vk;

/// The SPIR-V of every shader in `shaders/`, compiled by build.rs.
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
