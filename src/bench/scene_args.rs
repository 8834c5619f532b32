//! How bench's flags change the scenes it measures: `--set`, `--seed`, `--width/--height`,
//! the same for the scene and for `--versus`.

use super::BenchArgs;
use crate::cli::{load_scene_with, SceneOverrides};
use crate::scene::Scene;
use anyhow::Result;
use std::path::Path;

impl BenchArgs {
    /// The command line's overrides of every scene this run loads.
    pub fn overrides(&self) -> SceneOverrides {
        SceneOverrides {
            sets: self.sets.clone(),
            seed: self.seed,
            size: self.size,
            samples: None,
        }
    }

    /// The scene at `path` (the showcase without one) with the overrides.
    pub fn load_scene(&self, path: Option<&Path>) -> Result<Scene> {
        load_scene_with(path, &self.overrides())
    }
}
