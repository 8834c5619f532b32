//! Scene -> frame description: which images and passes this scene needs.
//!
//! Pure (no Vulkan handles): `specula graph` and the graph tests use it without a GPU.
//! Only what the scene uses is declared: a texture no material samples is not uploaded,
//! and a texture no material mipmaps gets no mip chain.

use crate::assets::{Assets, TextureData};
use crate::graph::{mip_count, FrameDesc, ImageDesc, ImageId, PassDesc};
use crate::passes::encode::EncodePass;
use crate::passes::mipfallback::MipFallbackPass;
use crate::passes::overlay::OverlayPass;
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
    /// Without RGBA32F blending: `target = previous + sample image` (`AddPass`).
    AccumAdd {
        previous: Option<ImageId>,
        target: ImageId,
    },
    /// The accumulation image `sum` divided by the sample count, into the colour image.
    Resolve {
        sum: ImageId,
    },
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
    /// An environment map's upload, conversion or mip pass.
    Env(crate::envmap::EnvRole),
    /// The environment drawn as the background, before the shading pass.
    Background,
    /// The environment drawn into face `face` of mirror `mirror`'s pre-pass image (a flat
    /// mirror's has face 0 only), before the face's objects (`[environment] show`: the mirror
    /// reflects the sky the camera sees).
    MirrorSky {
        mirror: usize,
        face: u32,
    },
    /// Face `face` of curved mirror `mirror`'s pre-pass (`FrameLayout::mirrors`).
    MirrorFace {
        mirror: usize,
        face: u32,
    },
    /// Flat mirror `mirror`'s pre-pass: the scene from the camera mirrored in its plane.
    FlatMirror {
        mirror: usize,
    },
    /// The translucent draws into the weighted blended OIT targets (`FrameLayout::oit`).
    Oit,
    /// Those targets composited over the colour image.
    OitComposite,
}

/// A mirror's pre-pass images.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorLayout {
    /// The scene object that is the mirror.
    pub object: usize,
    /// What the pre-pass draws: a cube map (curved mirror) or a 2D image (flat mirror).
    pub color: ImageId,
    pub depth: ImageId,
    /// 1x1 images for the set's unused slots.
    pub dummy2d: ImageId,
    pub dummycube: ImageId,
    /// A flat mirror's mirrored camera; None for a curved mirror.
    pub flat: Option<crate::envmap::FlatMirrorView>,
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
    /// The environment's images, when something reads them.
    pub env: Option<crate::envmap::EnvLayout>,
    /// Mirrors and their pre-pass images.
    pub mirrors: Vec<MirrorLayout>,
    /// The 8-bit output's stored bits (RGBA8_UNORM), which overlays write and the output
    /// copies; only when the scene has overlays or logic-op materials.
    pub bits: Option<ImageId>,
    /// The weighted blended OIT targets, with `transparency = "weighted"` and something
    /// translucent to draw.
    pub oit: Option<crate::passes::oit::OitImages>,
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

/// Declare the frame for `scene` with its loaded `assets` at `width` x `height`, on a device
/// that blits every format linearly (unless `assets.force_mip_fallback`) and blends into
/// RGBA32F (unless `assets.force_accum_pingpong`).
pub fn describe(scene: &Scene, assets: &Assets) -> FrameLayout {
    describe_with(
        scene,
        assets,
        &|_| !assets.force_mip_fallback,
        assets.force_accum_pingpong,
    )
}

/// [`describe`], with `blits(format)` saying whether mips of a format can be built by linear
/// blits (where not, they come from `passes::mipfallback`), and `pingpong` when the device
/// cannot blend into the RGBA32F accumulation image (then samples are summed by add passes).
pub fn describe_with(
    scene: &Scene,
    assets: &Assets,
    blits: &dyn Fn(vk::Format) -> bool,
    pingpong: bool,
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
            scene.materials.iter().any(|m| material_samples(m, t))
                || scene.overlays.iter().any(|o| o.image == t)
                || gltf_draws
                    .iter()
                    .any(|g| g.texture == Some(t) || g.normal == Some(t))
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
                gltf_draws.iter().any(|g| {
                    (g.texture == Some(t) || g.normal == Some(t))
                        && g.filter.mip != scene::MipFilter::None
                }),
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
    // The white texture fills every unused slot: base texture, bump height, normal map.
    // (Empty bump and normal-map slots bind the material's base texture: see ShadePass.)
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
    let mut env_passes = Vec::new();
    let env = crate::envmap::declare(
        &mut desc,
        scene,
        assets.environment.as_ref(),
        &mut env_passes,
    );
    for (p, r) in env_passes {
        push(&mut desc, p, Role::Env(r));
    }
    // Mirrors: the scene without the object, into a cube map from a curved mirror's centre,
    // or into a 2D image from the camera mirrored in a flat mirror's plane.
    let base_sampled: Vec<ImageId> = white
        .iter()
        .copied()
        .chain(textures.iter().flatten().copied())
        .chain(
            env.iter()
                .filter(|e| e.shade)
                .flat_map(|e| e.images.uses(&desc))
                .map(|u| u.image),
        )
        .collect();
    let mut mirrors = Vec::new();
    for i in 0..scene.objects.len() {
        let flat = crate::envmap::flat_mirror_view(scene, i);
        let (width, height) = match (flat, crate::envmap::mirror_face_size(scene, i)) {
            (Some(f), _) => (f.width, f.height),
            (None, Some(n)) => {
                let n = assets.mirror_face_size.unwrap_or(n);
                (n, n)
            }
            (None, None) => continue,
        };
        let cube = flat.is_none();
        let name = if cube { "cube" } else { "image" };
        let mut d = ImageDesc::transient(
            format!("mirror {i} {name}"),
            vk::Format::R16G16B16A16_SFLOAT,
            width,
            height,
        );
        if cube {
            d = d.cube().with_full_mips();
        }
        let color = desc.add_image(d);
        let mdepth = desc.add_image(ImageDesc::transient(
            format!("mirror {i} depth"),
            depth_format(scene.output.depth),
            width,
            height,
        ));
        let mut dummies = Vec::new();
        for (name, cube) in [("2d", false), ("cube", true)] {
            let mut d = ImageDesc::transient(
                format!("mirror {i} dummy {name}"),
                TextureData::WHITE_FORMAT,
                1,
                1,
            );
            if cube {
                d = d.cube();
            }
            let id = desc.add_image(d);
            let up = UploadPass::declare(&desc, id);
            push(
                &mut desc,
                up,
                Role::Env(crate::envmap::EnvRole::Upload {
                    image: id,
                    dummy: true,
                }),
            );
            dummies.push(id);
        }
        let m = mirrors.len();
        let sky = env.as_ref().filter(|e| e.show);
        for face in 0..if cube { 6 } else { 1 } {
            if let Some(e) = sky {
                let mut bp =
                    crate::passes::background::BackgroundPass::declare(&desc, color, &e.images);
                bp.name = if cube {
                    format!("mirror {i} sky {face}")
                } else {
                    format!("mirror {i} sky")
                };
                bp.kind = crate::graph::PassKind::Mirror;
                bp.uses[0].range = crate::graph::Subresource::mip_layer(0, face);
                push(&mut desc, bp, Role::MirrorSky { mirror: m, face });
            }
            let targets = shade::Targets {
                color,
                depth: mdepth,
                clear: [0.0; 4],
                load: sky.is_some(),
                layer: face,
            };
            let mut p = shade::ShadePass::declare(&desc, targets, &base_sampled);
            p.kind = crate::graph::PassKind::Mirror;
            p.uses[0].range = crate::graph::Subresource::mip_layer(0, face);
            let role = if cube {
                p.name = format!("mirror {i} face {face}");
                Role::MirrorFace { mirror: m, face }
            } else {
                p.name = format!("mirror {i}");
                Role::FlatMirror { mirror: m }
            };
            push(&mut desc, p, role);
        }
        // A flat mirror's image has one level: it is read about one texel per pixel.
        for (p, mp) in MipPass::declare_chain(&desc, color) {
            push(
                &mut desc,
                p,
                Role::Mip {
                    image: color,
                    level: mp.level,
                },
            );
        }
        mirrors.push(MirrorLayout {
            object: i,
            color,
            depth: mdepth,
            dummy2d: dummies[0],
            dummycube: dummies[1],
            flat,
        });
    }
    // With accumulation each sample adds its own view of the background (jittered, through
    // the lens), so the background pass is for single-sample frames only.
    let samples = crate::accum::sample_count(scene) as usize;
    let show = env.as_ref().is_some_and(|e| e.show) && samples <= 1;
    if let Some(e) = env.as_ref().filter(|_| show) {
        let bp = crate::passes::background::BackgroundPass::declare(&desc, color, &e.images);
        push(&mut desc, bp, Role::Background);
    }
    let mut sampled: Vec<ImageId> = white
        .iter()
        .copied()
        .chain(textures.iter().flatten().copied())
        .collect();
    if let Some(e) = env.as_ref().filter(|e| e.shade || (e.show && samples > 1)) {
        for u in e.images.uses(&desc) {
            sampled.push(u.image);
        }
    }
    for m in &mirrors {
        sampled.extend([m.color, m.dummy2d, m.dummycube]);
    }
    let targets = shade::Targets {
        color,
        depth,
        clear: [0.0; 4],
        load: show,
        layer: 0,
    };
    // Per-frame passes (uploads, mips, pre-passes) come before this point; with accumulation
    // only the per-sample passes repeat.
    let accum = if samples > 1 {
        use crate::passes::accumulate::{AddPass, SamplePass, ACCUM_FORMAT};
        let mut image =
            |name: &str| desc.add_image(ImageDesc::transient(name, ACCUM_FORMAT, width, height));
        // Blending: samples add straight into one image. Without: each sample has the
        // `sample` image to itself, and add passes sum into two images in turn.
        let accum = image(if pingpong { "sample" } else { "accumulation" });
        let sums = pingpong.then(|| [image("accumulation"), image("accumulation 2")]);
        let mut sum = accum;
        for sample in 0..samples {
            let dp = crate::passes::depth::DepthPass::declare(depth, sample);
            push(&mut desc, dp, Role::SampleDepth { sample });
            let ap = SamplePass::declare(&desc, accum, depth, &sampled, sample, pingpong);
            push(&mut desc, ap, Role::Sample { sample });
            if let Some(sums) = sums {
                let previous = (sample > 0).then_some(sum);
                let target = sums[sample % 2];
                let p = AddPass::declare(&desc, accum, previous, target, sample);
                push(&mut desc, p, Role::AccumAdd { previous, target });
                sum = target;
            }
        }
        let rp = crate::passes::resolve::ResolvePass::declare(&desc, sum, color);
        push(&mut desc, rp, Role::Resolve { sum });
        Some(accum)
    } else {
        let sp = shade::ShadePass::declare(&desc, targets, &sampled);
        push(&mut desc, sp, Role::Shade);
        None
    };
    // Weighted blended OIT: the translucent draws leave the shade pass for these two.
    let oit = if accum.is_none() && weighted_oit(scene, &gltf_draws) {
        use crate::passes::oit;
        let images = oit::OitImages::declare(&mut desc, width, height);
        let ap = oit::declare_accumulate(&desc, images, depth, &sampled);
        push(&mut desc, ap, Role::Oit);
        let cp = oit::CompositePass::declare(&desc, images, color);
        push(&mut desc, cp, Role::OitComposite);
        Some(images)
    } else {
        None
    };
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
        accum,
        env,
        mirrors,
        bits,
        oit,
    }
}

/// Whether the scene asks for weighted blended OIT and has a translucent draw for it: an
/// object with a translucent (not logic-op) material, or a glTF primitive whose own material
/// is BLEND.
fn weighted_oit(scene: &Scene, gltf_draws: &[&crate::assets::GltfDraw]) -> bool {
    scene.output.transparency == scene::Transparency::Weighted
        && (scene.objects.iter().any(|o| {
            o.material.is_some_and(|m| {
                let m = &scene.materials[m];
                m.is_translucent() && m.logic_op.is_none()
            })
        }) || gltf_draws
            .iter()
            .any(|g| g.material.alpha_mode == scene::AlphaMode::Blend))
}
