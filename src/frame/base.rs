//! What every shading pass of the frame starts from: the scene, the features, the texture,
//! colour and depth images, and the environment.

use super::env::EnvLayout;
use crate::features::Features;
use crate::graph::ImageId;
use crate::passes::shade::Targets;
use crate::scene::Scene;

/// What every shading pass of the frame starts from.
pub struct Base<'a> {
    pub scene: &'a Scene,
    pub features: &'a Features,
    pub textures: &'a [Option<ImageId>],
    pub white: Option<ImageId>,
    pub color: ImageId,
    pub depth: ImageId,
    pub env: Option<&'a EnvLayout>,
}

impl Base<'_> {
    /// The white texture and every texture image, then the images of `env` where bound.
    pub fn sampled(&self, env: Option<&EnvLayout>) -> Vec<ImageId> {
        let mut v: Vec<ImageId> = self.white.iter().copied().collect();
        v.extend(self.textures.iter().flatten().copied());
        if let Some(e) = env {
            v.extend(e.images.ids());
        }
        v
    }

    /// `color` and the frame's depth, cleared to the background unless `load`.
    pub fn targets(&self, color: ImageId, load: bool) -> Targets {
        let bg = self.scene.output.background;
        Targets {
            color,
            depth: self.depth,
            clear: [bg[0], bg[1], bg[2], 1.0],
            load,
            layer: 0,
        }
    }
}
