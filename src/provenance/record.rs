//! The provenance record itself, plain data: what `image_io` writes into a file's header or
//! text chunks, without what fills it (the scene, the device; `super`).

use std::collections::BTreeMap;

/// The text keys beside the matrices and `software`, in the order they are written.
pub const KEYS: [&str; 8] = [
    "renderTimeSeconds",
    "samples",
    "seed",
    "device",
    "driver",
    "sceneFile",
    "sceneHash",
    "overrides",
];

#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    /// "specula 0.1.0".
    pub software: String,
    pub world_to_camera: [f32; 16],
    pub world_to_ndc: [f32; 16],
    /// `KEYS` -> value (all present).
    pub text: BTreeMap<String, String>,
}
