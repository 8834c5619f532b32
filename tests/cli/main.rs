//! Integration tests: cli (one binary, one module per feature, so the library links once).
mod budget;
mod check;
mod cli;
mod cli_conventions;
mod cli_options;
#[path = "../common/mod.rs"]
mod common;
mod docs;
mod gallery;
mod hostile;
mod layering;
mod scenes;
mod view;
