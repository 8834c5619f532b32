//! One file per pass. Each pass declares what it reads and writes (for the frame graph)
//! and records its commands (through [`crate::graph::execute::Pass`]).

pub mod encode;
pub mod mipgen;
pub mod output;
pub mod overlay;
pub mod shade;
pub mod upload;
