//! The scene's textures in the frame: each one something samples, uploaded, with its mip
//! chain where a material mipmaps it (blits, or the CPU box filter where the format cannot
//! be blitted linearly); and the 1x1 white texture where something samples none.

use crate::assets::{Assets, TextureData};
use crate::features::Features;
use crate::graph::{mip_count, ImageDesc, ImageId};
use crate::node::NodeGraph;
use crate::passes::mipfallback::MipFallback;
use crate::passes::mipgen::MipPass;
use crate::passes::upload::{Texels, Upload};
use crate::scene::{self, Scene};

/// Whether material `m` samples texture `t`: as its base texture, bump height or normal map.
fn material_samples(m: &scene::Material, t: usize) -> bool {
    m.texture == Some(t)
        || m.bump.as_ref().is_some_and(|b| b.height == t)
        || m.normal_map == Some(t)
}

/// Declare every sampled texture and the white texture: (the image of each texture, white).
pub fn declare(
    g: &mut NodeGraph,
    scene: &Scene,
    assets: &Assets,
    features: &Features,
) -> (Vec<Option<ImageId>>, Option<ImageId>) {
    // glTF primitives drawn with the file's own material (the object names none).
    let gltf_draws: Vec<_> = assets
        .gltf
        .iter()
        .filter(|g| scene.objects[g.object].material.is_none())
        .collect();
    let gltf_samples = |t: usize| {
        gltf_draws
            .iter()
            .filter(move |g| g.texture == Some(t) || g.normal == Some(t))
    };
    let mut textures = vec![None; assets.textures.len()];
    for (t, data) in assets.textures.iter().enumerate() {
        let used = scene.materials.iter().any(|m| material_samples(m, t))
            || scene.overlays.iter().any(|o| o.image == t)
            || gltf_samples(t).next().is_some();
        if !used {
            continue;
        }
        // Levels past 0 where something filters across them: generated, or as the file stored.
        let (name, mips, stored) = match scene.textures.get(t) {
            Some(st) => {
                let filtered = scene
                    .materials
                    .iter()
                    .any(|m| material_samples(m, t) && m.filter.mip != scene::MipFilter::None);
                let mips = match st.mipmaps {
                    _ if !filtered => 1,
                    scene::Mipmaps::Off => 1,
                    scene::Mipmaps::Generate => mip_count(data.width, data.height),
                    scene::Mipmaps::File => data.stored_levels(),
                };
                let stored = st.mipmaps == scene::Mipmaps::File && mips > 1;
                (format!("texture {}", st.name), mips, stored)
            }
            None => {
                let filtered = gltf_samples(t).any(|g| g.filter.mip != scene::MipFilter::None);
                let mips = if filtered {
                    mip_count(data.width, data.height)
                } else {
                    1
                };
                (
                    format!("gltf image {}", t - scene.textures.len()),
                    mips,
                    false,
                )
            }
        };
        let d = ImageDesc::transient(name, data.format, data.width, data.height).with_mips(mips);
        let image = g.desc.add_image(d);
        textures[t] = Some(image);
        if stored {
            // The file's own levels, uploaded as stored: no mip pass.
            g.add(Upload {
                image,
                texels: Texels::Levels(t),
            });
            continue;
        }
        g.add(Upload {
            image,
            texels: Texels::Texture(t),
        });
        if features.blits_linear(data.format) {
            for m in MipPass::chain(&g.desc, image) {
                g.add(m);
            }
        } else {
            for m in MipFallback::chain(&g.desc, image, t) {
                g.add(m);
            }
        }
    }
    // The white texture fills every unused slot: base texture, bump height, normal map.
    // (Empty bump and normal-map slots bind the material's base texture: see ShadePass.)
    let white = features.white.then(|| {
        let d = ImageDesc::transient("white", TextureData::WHITE_FORMAT, 1, 1);
        let image = g.desc.add_image(d);
        g.add(Upload {
            image,
            texels: Texels::White,
        });
        image
    });
    (textures, white)
}
