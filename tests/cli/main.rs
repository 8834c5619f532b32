//! Integration tests: cli (one binary, one module per feature, so the library links once).
mod bench_history;
mod budget;
mod check;
mod check_driver;
mod check_golden;
mod check_outputs;
mod check_shards;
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
mod tev;
mod view;
