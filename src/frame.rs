//! Scene -> frame description: which images and passes this scene needs.
//!
//! Pure (no Vulkan handles): `specula graph` and the graph tests use it without a GPU.
//! Only what the scene uses is declared: a texture no material samples is not uploaded,
//! and a texture no material mipmaps gets no mip chain.

use crate::assets::{Assets, TextureData};
use crate::graph::{mip_count, FrameDesc, ImageDesc, ImageId, PassDesc};
use crate::passes::mipfallback::MipFallbackPass;
use crate::passes::{mipgen::MipPass, output::OutputPass, shade, upload::UploadPass};
use crate::scene::{self, Scene};
use ash::vk;

/// What each declared pass does; `roles[i]` goes with `desc.passes[i]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    /// Upload `Assets::textures[texture]` (or the white texture when None) into `image`.
    Upload {
        image: ImageId,
        texture: Option<usize>,
    },
    Mip {
        image: ImageId,
        level: u32,
    },
    /// Copy CPU box-filtered level `level` of `image` (no linear blits for its format).
    MipFallback {
        image: ImageId,
        level: u32,
    },
    Shade,
    /// The depth pre-pass of accumulation sample `sample`.
    SampleDepth {
        sample: usize,
    },
    /// Accumulation sample `sample`, shaded and added into the accumulation image.
    Sample {
        sample: usize,
    },
    /// The accumulation image divided by the sample count, into the colour image.
    Resolve,
    Output,
}

#[derive(Clone, Debug)]
pub struct FrameLayout {
    pub desc: FrameDesc,
    pub roles: Vec<Role>,
    pub color: ImageId,
    pub depth: ImageId,
    /// The 1x1 white texture, when some material has no texture.
    pub white: Option<ImageId>,
    /// The image of each scene texture; None where no material samples it.
    pub textures: Vec<Option<ImageId>>,
    /// The RGBA32F accumulation image, when the scene renders more than one sample.
    pub accum: Option<ImageId>,
}

pub fn color_format(c: scene::ColorFormat) -> vk::Format {
    match c {
        // 8 bits a channel, stored sRGB-encoded: the frame buffer holds the PNG's values.
        scene::ColorFormat::Rgba8 => vk::Format::R8G8B8A8_SRGB,
        scene::ColorFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
        scene::ColorFormat::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
    }
}

pub fn depth_format(d: scene::DepthFormat) -> vk::Format {
    match d {
        scene::DepthFormat::D16 => vk::Format::D16_UNORM,
        scene::DepthFormat::D24 => vk::Format::X8_D24_UNORM_PACK32,
        scene::DepthFormat::D32f => vk::Format::D32_SFLOAT,
    }
}

/// Whether any material sampling texture `t` uses mipmaps.
fn texture_needs_mips(scene: &Scene, t: usize) -> bool {
    scene
        .materials
        .iter()
        .any(|m| m.texture == Some(t) && m.filter.mip != scene::MipFilter::None)
}

/// Declare the frame for `scene` with its loaded `assets` at `width` x `height`, on a device
/// that blits every format linearly (unless `assets.force_mip_fallback`).
pub fn describe(scene: &Scene, assets: &Assets) -> FrameLayout {
    describe_with(scene, assets, &|_| !assets.force_mip_fallback)
}

/// [`describe`], with `blits(format)` saying whether mips of a format can be built by linear
/// blits; where not, they come from `passes::mipfallback`.
pub fn describe_with(
    scene: &Scene,
    assets: &Assets,
    blits: &dyn Fn(vk::Format) -> bool,
) -> FrameLayout {
    let (width, height) = (scene.output.width, scene.output.height);
    let mut desc = FrameDesc::new();
    let mut roles = Vec::new();
    let mut push = |desc: &mut FrameDesc, p: PassDesc, r: Role| {
        desc.add_pass(p);
        roles.push(r);
    };

    // glTF primitives drawn with the file's own material (the object names none).
    let gltf_draws: Vec<_> = assets
        .gltf
        .iter()
        .filter(|g| scene.objects[g.object].material.is_none())
        .collect();
    let used_by_material: Vec<bool> = (0..assets.textures.len())
        .map(|t| {
            scene.materials.iter().any(|m| m.texture == Some(t))
                || gltf_draws.iter().any(|g| g.texture == Some(t))
        })
        .collect();
    let mut textures = vec![None; assets.textures.len()];
    for (t, data) in assets.textures.iter().enumerate() {
        if !used_by_material[t] {
            continue;
        }
        let (name, mipmaps) = match scene.textures.get(t) {
            Some(st) => (
                format!("texture {}", st.name),
                st.mipmaps && texture_needs_mips(scene, t),
            ),
            None => (
                format!("gltf image {}", t - scene.textures.len()),
                gltf_draws
                    .iter()
                    .any(|g| g.texture == Some(t) && g.filter.mip != scene::MipFilter::None),
            ),
        };
        let mips = if mipmaps {
            mip_count(data.width, data.height)
        } else {
            1
        };
        let id = desc.add_image(
            ImageDesc::transient(name, data.format, data.width, data.height).with_mips(mips),
        );
        textures[t] = Some(id);
        let up = UploadPass::declare(&desc, id);
        push(
            &mut desc,
            up,
            Role::Upload {
                image: id,
                texture: Some(t),
            },
        );
        if !blits(data.format) {
            for (p, level) in MipFallbackPass::declare_chain(&desc, id) {
                push(&mut desc, p, Role::MipFallback { image: id, level });
            }
            continue;
        }
        for (p, m) in MipPass::declare_chain(&desc, id) {
            push(
                &mut desc,
                p,
                Role::Mip {
                    image: id,
                    level: m.level,
                },
            );
        }
    }
    let white = if scene.materials.iter().any(|m| m.texture.is_none())
        || scene.materials.is_empty()
        || gltf_draws.iter().any(|g| g.texture.is_none())
        || scene
            .objects
            .iter()
            .any(|o| o.material.is_none() && matches!(o.shape, scene::Shape::Builtin(_)))
    {
        let id = desc.add_image(ImageDesc::transient(
            "white",
            TextureData::WHITE_FORMAT,
            1,
            1,
        ));
        let up = UploadPass::declare(&desc, id);
        push(
            &mut desc,
            up,
            Role::Upload {
                image: id,
                texture: None,
            },
        );
        Some(id)
    } else {
        None
    };

    let color = desc.add_image(ImageDesc::transient(
        "color",
        color_format(scene.output.color),
        width,
        height,
    ));
    let depth = desc.add_image(ImageDesc::transient(
        "depth",
        depth_format(scene.output.depth),
        width,
        height,
    ));
    let sampled: Vec<ImageId> = white
        .iter()
        .copied()
        .chain(textures.iter().flatten().copied())
        .collect();
    let targets = shade::Targets {
        color,
        depth,
        clear: [0.0; 4],
    };
    // Per-frame passes (uploads, mips, pre-passes) come before this point; with accumulation
    // only the per-sample passes repeat.
    let samples = crate::accum::sample_count(scene) as usize;
    let accum = if samples > 1 {
        let accum = desc.add_image(ImageDesc::transient(
            "accumulation",
            crate::passes::accumulate::ACCUM_FORMAT,
            width,
            height,
        ));
        for sample in 0..samples {
            let dp = crate::passes::depth::DepthPass::declare(depth, sample);
            push(&mut desc, dp, Role::SampleDepth { sample });
            let ap = crate::passes::accumulate::SamplePass::declare(
                &desc, accum, depth, &sampled, sample,
            );
            push(&mut desc, ap, Role::Sample { sample });
        }
        let rp = crate::passes::resolve::ResolvePass::declare(&desc, accum, color);
        push(&mut desc, rp, Role::Resolve);
        Some(accum)
    } else {
        let sp = shade::ShadePass::declare(&desc, targets, &sampled);
        push(&mut desc, sp, Role::Shade);
        None
    };
    let op = OutputPass::declare(&desc, color);
    push(&mut desc, op, Role::Output);

    FrameLayout {
        desc,
        roles,
        color,
        depth,
        white,
        textures,
        accum,
    }
}
