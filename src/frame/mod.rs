//! Scene -> frame: which images and passes this scene needs, as nodes.
//!
//! Pure (no Vulkan handles): `specula graph` and the graph tests use it without a GPU.
//! Only what the scene uses is declared: a texture no material samples is not uploaded,
//! and a texture no material mipmaps gets no mip chain. Each part of the frame has its file:
//! textures, the environment, mirrors, and the shading (one sample or accumulated).

mod base;
pub mod composite;
pub mod env;
pub mod memory;
mod mirrors;
mod shading;
mod textures;

pub use crate::shading::{color_format, depth_format};
pub use env::EnvLayout;
pub use mirrors::MirrorLayout;

use crate::assets::Assets;
use crate::features::{DeviceCaps, Features, RenderOptions};
use crate::graph::{FrameDesc, ImageDesc, ImageId};
use crate::node::NodeGraph;
use crate::passes::encode::{Encode, BITS_FORMAT};
use crate::passes::output::Output;
use crate::passes::overlay::Overlay;
use crate::scene::Scene;

/// The frame of a scene: its graph (images and passes) and the images the rest of the
/// renderer reads.
pub struct FrameLayout {
    pub desc: FrameDesc,
    /// `nodes[i]` declared `desc.passes[i]` and builds it.
    pub nodes: Vec<Box<dyn crate::node::DeclaredNode>>,
    pub color: ImageId,
    pub depth: ImageId,
    /// The 1x1 white texture, when some material has no texture.
    pub white: Option<ImageId>,
    /// The image of each scene texture; None where no material samples it.
    pub textures: Vec<Option<ImageId>>,
    /// The RGBA32F accumulation image, when the scene renders more than one sample.
    pub accum: Option<ImageId>,
    /// The environment's images, when something reads them.
    pub env: Option<EnvLayout>,
    /// Mirrors and their pre-pass images.
    pub mirrors: Vec<MirrorLayout>,
    /// The 8-bit output's stored bits (RGBA8_UNORM), which overlays write and the output
    /// copies; only when the scene has overlays or logic-op materials.
    pub bits: Option<ImageId>,
    /// The weighted blended OIT targets, with `transparency = "weighted"` and something
    /// translucent to draw.
    pub oit: Option<crate::passes::oit::OitImages>,
}

/// The frame for `scene` on a device that can do everything specula asks, with the options
/// the environment sets (`specula graph`, plan tests).
pub fn describe(scene: &Scene, assets: &Assets) -> FrameLayout {
    let f = Features::decide(
        scene,
        assets,
        DeviceCaps::capable(),
        RenderOptions::from_env(),
    );
    describe_for(scene, assets, &f)
}

/// The frame for `scene` with its loaded `assets`, as `features` decided.
pub fn describe_for(scene: &Scene, assets: &Assets, features: &Features) -> FrameLayout {
    let (width, height) = (scene.output.width, scene.output.height);
    let mut g = NodeGraph::new();
    let (textures, white) = textures::declare(&mut g, scene, assets, features);
    let add = |g: &mut NodeGraph, name: &str, format| {
        g.desc
            .add_image(ImageDesc::transient(name, format, width, height))
    };
    let color = add(&mut g, "color", color_format(scene.output.color));
    let depth = add(&mut g, "depth", depth_format(scene.output.depth));
    let env = env::declare(&mut g, scene, assets.environment.as_ref());
    let base = base::Base {
        scene,
        features,
        textures: &textures,
        white,
        color,
        depth,
        env: env.as_ref(),
    };
    let mirrors = mirrors::declare(&mut g, &base);
    let main = shading::declare(&mut g, &base, &mirrors);
    // `[filter]`: the shaded image convolved; the result is the frame's colour from here on.
    let color = match &scene.filter {
        Some(f) => crate::passes::filter::declare(&mut g, f, color),
        None => color,
    };
    let mut bits = None;
    if features.bits {
        let b = g
            .desc
            .add_image(ImageDesc::transient("bits", BITS_FORMAT, width, height));
        g.add(Encode { color, bits: b });
        if features.logic_ops {
            shading::declare_logic_ops(&mut g, &base, &mirrors, b);
        }
        for (index, o) in scene.overlays.iter().enumerate() {
            let image = textures[o.image].expect("overlay textures are declared");
            g.add(Overlay {
                index,
                image,
                bits: b,
                at: o.at,
                op: ash::vk::LogicOp::from_raw(o.op as i32),
            });
        }
        bits = Some(b);
    }
    // The output is read back a band of rows at a time through a buffer of at most this.
    let band = features.options.readback_band_bytes;
    g.add(Output {
        image: bits.unwrap_or(color),
        band_bytes: Some(band.unwrap_or(memory::READBACK_BAND_BYTES)),
    });
    FrameLayout {
        desc: g.desc,
        nodes: g.nodes,
        color,
        depth,
        white,
        textures,
        accum: main.accum,
        env,
        mirrors,
        bits,
        oit: main.oit,
    }
}
