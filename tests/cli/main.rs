//! Integration tests: cli (one binary, one module per feature, so the library links once).
#[path = "../common/mod.rs"]
mod common;
mod check;
mod cli;
mod cli_conventions;
mod cli_options;
mod docs;
mod gallery;
mod hostile;
mod scenes;
mod view;
