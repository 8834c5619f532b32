//! One file per pass. Each pass declares what it reads and writes (for the frame graph)
//! and records its commands (through [`crate::graph::execute::Pass`]).

pub mod background;
pub mod envconvert;
pub mod envset;
pub mod mipgen;
pub mod output;
pub mod shade;
pub mod upload;
