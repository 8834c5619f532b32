//! One file per pass. Each pass declares what it reads and writes (for the frame graph)
//! and records its commands (through [`crate::graph::execute::Pass`]).

pub mod accumulate;
pub mod depth;
pub mod encode;
pub mod envconvert;
pub mod envset;
pub mod filter;
pub mod fullscreen;
pub mod mipfallback;
pub mod mipgen;
pub mod oit;
pub mod oit_sample;
pub mod output;
pub mod overlay;
pub mod present;
pub mod resolve;
pub mod shade;
pub mod upload;
