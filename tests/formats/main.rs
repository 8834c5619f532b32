//! Integration tests: formats (one binary, one module per feature, so the library links once).
#[path = "../common/mod.rs"]
mod common;
mod fuzz;
mod ktx;
mod spirv;
