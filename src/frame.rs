//! Scene -> frame description: which images and passes this scene needs.
//!
//! Pure (no Vulkan handles): `specula graph` and the graph tests use it without a GPU.
//! Only what the scene uses is declared: a texture no material samples is not uploaded,
//! and a texture no material mipmaps gets no mip chain.

use crate::assets::{Assets, TextureData};
use crate::graph::{mip_count, FrameDesc, ImageDesc, ImageId, PassDesc};
use crate::passes::encode::EncodePass;
use crate::passes::overlay::OverlayPass;
use crate::passes::{mipgen::MipPass, output::OutputPass, shade, upload::UploadPass};
use crate::scene::{self, Scene};
use ash::vk;

/// What each declared pass does; `roles[i]` goes with `desc.passes[i]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    /// Upload scene texture `texture` (or the white texture when None) into `image`.
    Upload {
        image: ImageId,
        texture: Option<usize>,
    },
    Mip {
        image: ImageId,
        level: u32,
    },
    Shade,
    /// The logic-op materials' objects, drawn onto the stored bits after `Encode`.
    LogicOps,
    /// Shading target -> the 8-bit output's stored bits (`FrameLayout::bits`).
    Encode,
    /// `scene.overlays[index]`, its texture in `image`.
    Overlay {
        index: usize,
        image: ImageId,
    },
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
    /// The 8-bit output's stored bits (RGBA8_UNORM), which overlays write and the output
    /// copies; only when the scene has overlays.
    pub bits: Option<ImageId>,
}

/// Whether the scene works on the 8-bit output's stored bits (overlays, logic-op materials):
/// then the frame has an encode pass and the PNG is written from those bits.
pub fn needs_bits(scene: &Scene) -> bool {
    !scene.overlays.is_empty() || has_logic_ops(scene)
}

/// Whether some object is drawn with a logic-op material.
pub fn has_logic_ops(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| {
        o.material
            .is_some_and(|m| scene.materials[m].logic_op.is_some())
    })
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
        .any(|m| material_samples(m, t) && m.filter.mip != scene::MipFilter::None)
}

/// Whether material `m` samples texture `t`: as its base texture, bump height or normal map.
fn material_samples(m: &scene::Material, t: usize) -> bool {
    m.texture == Some(t)
        || m.bump.as_ref().is_some_and(|b| b.height == t)
        || m.normal_map == Some(t)
}

/// Declare the frame for `scene` with its loaded `assets` at `width` x `height`.
pub fn describe(scene: &Scene, assets: &Assets) -> FrameLayout {
    let (width, height) = (scene.output.width, scene.output.height);
    let mut desc = FrameDesc::new();
    let mut roles = Vec::new();
    let mut push = |desc: &mut FrameDesc, p: PassDesc, r: Role| {
        desc.add_pass(p);
        roles.push(r);
    };

    let used_by_material: Vec<bool> = (0..scene.textures.len())
        .map(|t| {
            scene.materials.iter().any(|m| material_samples(m, t))
                || scene.overlays.iter().any(|o| o.image == t)
        })
        .collect();
    let mut textures = vec![None; scene.textures.len()];
    for (t, data) in assets.textures.iter().enumerate() {
        if !used_by_material[t] {
            continue;
        }
        let mips = if scene.textures[t].mipmaps && texture_needs_mips(scene, t) {
            mip_count(data.width, data.height)
        } else {
            1
        };
        let id = desc.add_image(
            ImageDesc::transient(
                format!("texture {}", scene.textures[t].name),
                data.format,
                data.width,
                data.height,
            )
            .with_mips(mips),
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
    let white = if scene.materials.iter().any(|m| m.texture.is_none()) || scene.materials.is_empty()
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
    let sp = shade::ShadePass::declare(&desc, targets, &sampled);
    push(&mut desc, sp, Role::Shade);
    let mut bits = None;
    if needs_bits(scene) {
        let b = desc.add_image(ImageDesc::transient(
            "bits",
            crate::passes::encode::BITS_FORMAT,
            width,
            height,
        ));
        let ep = EncodePass::declare(&desc, color, b);
        push(&mut desc, ep, Role::Encode);
        if has_logic_ops(scene) {
            let lp = shade::ShadePass::declare_logic(&desc, b, depth, &sampled);
            push(&mut desc, lp, Role::LogicOps);
        }
        for (index, o) in scene.overlays.iter().enumerate() {
            let image = textures[o.image].expect("overlay textures are declared");
            let p = OverlayPass::declare(&desc, index, image, b);
            push(&mut desc, p, Role::Overlay { index, image });
        }
        bits = Some(b);
    }
    let op = OutputPass::declare(&desc, bits.unwrap_or(color));
    push(&mut desc, op, Role::Output);

    FrameLayout {
        desc,
        roles,
        color,
        depth,
        white,
        textures,
        bits,
    }
}
