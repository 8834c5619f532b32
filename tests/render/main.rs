//! Integration tests: render (one binary, one module per feature, so the library links once).
#[path = "../common/mod.rs"]
mod common;
mod accum;
mod accum_scenes;
mod accum_translucent;
mod accum_uses;
mod bump_ramp;
mod compositing;
mod convergence_scenes;
mod envmap;
mod flat_mirror;
mod footprint;
mod gltf_materials;
mod gltf_samplers;
mod hdr_range;
mod lod;
mod mirror;
mod painter_order;
mod sampling;
mod second_mapping;
mod showcase;
mod sky;
mod subdivision;
mod surface;
mod texture_transform;
mod transparency;
