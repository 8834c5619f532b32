//! The environment in the frame: its own map uploaded and mipmapped, and converted on the
//! GPU into each other layout that a material's lookup or the background reads.

use crate::envmap::{material_reflection, EnvAsset};
use crate::graph::{mip_count, ImageDesc};
use crate::node::NodeGraph;
use crate::passes::envconvert::{ConvertTarget, EnvConvert};
use crate::passes::envset::{self, EnvBinding, EnvImages};
use crate::passes::mipgen::MipPass;
use crate::passes::upload::{Texels, Upload};
use crate::scene::Scene;
use ash::vk;

/// The environment's images in a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvLayout {
    /// What the shading and background passes bind.
    pub images: EnvImages,
    /// The environment's own layout (envset::LAYOUT_*).
    pub own: u32,
    pub uniforms: envset::EnvUniforms,
    /// Whether some material reflects it (the shading pass binds it).
    pub shade: bool,
    pub show: bool,
}

impl EnvLayout {
    pub fn binding(&self) -> EnvBinding {
        EnvBinding {
            images: self.images,
            uniforms: self.uniforms,
        }
    }
}

/// Declare the environment's images and their upload, conversion and mip passes: only the
/// layouts the background and the materials' lookups read. None without an environment or
/// with nothing reading it.
pub fn declare(g: &mut NodeGraph, scene: &Scene, asset: Option<&EnvAsset>) -> Option<EnvLayout> {
    let env = scene.environment.as_ref()?;
    let asset = asset?;
    let lookups: Vec<u32> = scene
        .materials
        .iter()
        .map(|m| material_reflection(scene, m)[1] as u32)
        .filter(|&c| c != 0)
        .collect();
    let shade = !lookups.is_empty();
    if !shade && !env.show {
        return None;
    }
    let mut needed = [false; 4];
    for &c in &lookups {
        if c < 4 {
            needed[c as usize] = true;
        }
    }
    if env.show {
        needed[asset.layout.code() as usize] = true;
    }
    let (source, mut images) = match &asset.data {
        Some(_) => {
            let name = match asset.layout.code() {
                envset::LAYOUT_CUBE => "environment cube",
                envset::LAYOUT_LATLONG => "environment lat-long",
                _ => "environment sphere",
            };
            let images = declare_source(g, asset, Texels::Environment, name);
            (images, images)
        }
        // A constant colour: no image at all.
        None => (EnvImages::default(), EnvImages::default()),
    };
    if let Some(data) = &asset.data {
        for code in [
            envset::LAYOUT_CUBE,
            envset::LAYOUT_LATLONG,
            envset::LAYOUT_SPHERE,
        ] {
            if needed[code as usize] && code != asset.layout.code() {
                convert_into(
                    g,
                    asset,
                    (data.width, data.height),
                    code,
                    source,
                    &mut images,
                );
            }
        }
    }
    let centres = images.latlong == source.latlong && asset.centres;
    let (sun, sun_radiance) = match &env.source {
        crate::scene::EnvironmentSource::Sky(sky) => crate::envmap::sky::sun_uniforms(sky),
        _ => None,
    }
    .unwrap_or_default();
    Some(EnvLayout {
        images,
        own: asset.layout.code(),
        uniforms: envset::EnvUniforms {
            color: [
                asset.color[0],
                asset.color[1],
                asset.color[2],
                asset.layout.code() as f32,
            ],
            params: [f32::from(u8::from(centres)), 0.0, 0.0, 0.0],
            sun,
            sun_radiance,
            ..Default::default()
        },
        shade,
        show: env.show,
    })
}

/// Declare the environment converted into layout `code` from `source` (the own map of
/// `(w, h)` texels), with its mips, and put it in `images`.
fn convert_into(
    g: &mut NodeGraph,
    asset: &EnvAsset,
    (w, h): (u32, u32),
    code: u32,
    source: EnvImages,
    images: &mut EnvImages,
) {
    let (name, tw, th) = match (code, asset.layout.code()) {
        (envset::LAYOUT_CUBE, envset::LAYOUT_LATLONG) => ("environment cube", h / 2, h / 2),
        (envset::LAYOUT_CUBE, _) => ("environment cube", w / 2, w / 2),
        (envset::LAYOUT_LATLONG, envset::LAYOUT_CUBE) => ("environment lat-long", 4 * w, 2 * w),
        (envset::LAYOUT_LATLONG, _) => ("environment lat-long", 2 * w, w),
        (_, envset::LAYOUT_CUBE) => ("environment sphere", 2 * w, 2 * w),
        _ => ("environment sphere", h, h),
    };
    let (tw, th) = (tw.max(1), th.max(1));
    let format = vk::Format::R16G16B16A16_SFLOAT;
    let mut d = ImageDesc::transient(name, format, tw, th).with_mips(mip_count(tw, th));
    if code == envset::LAYOUT_CUBE {
        d = d.cube();
    }
    let target = g.desc.add_image(d);
    let kinds: Vec<ConvertTarget> = match code {
        envset::LAYOUT_CUBE => (0..6).map(ConvertTarget::CubeFace).collect(),
        envset::LAYOUT_LATLONG => vec![ConvertTarget::Latlong { centres: false }],
        _ => vec![ConvertTarget::Sphere],
    };
    for kind in kinds {
        g.add(EnvConvert {
            target,
            kind,
            source,
            layout: asset.layout.code(),
            centres: asset.centres,
        });
    }
    for m in MipPass::chain(&g.desc, target) {
        g.add(m);
    }
    *images.slot(code) = Some(target);
}

/// Declare an environment's own map (uploaded from `texels`, mipmapped) in the slot of its
/// layout, the set's only image (also `specula envmap`'s source, `cli::envmap`).
pub fn declare_source(
    g: &mut NodeGraph,
    asset: &EnvAsset,
    texels: Texels,
    name: &str,
) -> EnvImages {
    let data = asset.data.as_ref().expect("a map");
    let mut images = EnvImages::default();
    let mut d = ImageDesc::transient(name, data.format, data.width, data.height)
        .with_mips(mip_count(data.width, data.height));
    if asset.layout == crate::envmap::EnvLayout::Cube {
        d = d.cube();
    }
    let id = g.desc.add_image(d);
    g.add(Upload { image: id, texels });
    for m in MipPass::chain(&g.desc, id) {
        g.add(m);
    }
    *images.slot(asset.layout.code()) = Some(id);
    images
}
