//! `specula envmap`: an environment map converted into another layout on the GPU, through
//! the same lookups the shading passes use (`passes::envconvert`), read back as float.

use super::EnvAsset;
use crate::graph::{mip_count, ImageDesc};
use crate::image_io::Rgba32f;
use crate::node::{NodeGraph, Prepared};
use crate::passes::envconvert::{ConvertTarget, EnvConvert};
use crate::passes::envset::{self, EnvImages};
use crate::passes::mipgen::MipPass;
use crate::passes::output::{decode_texels, Output};
use crate::passes::upload::{Texels, Upload};
use crate::InputError;
use anyhow::Result;
use ash::vk;

/// The layouts `specula envmap --to` writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ToLayout {
    Cube,
    Latlong,
    Sphere,
}

/// Declare an environment's own map (uploaded from `texels`, mipmapped) in the slot of its
/// layout, the set's only image.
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
    if asset.layout == envset::LAYOUT_CUBE {
        d = d.cube();
    }
    let id = g.desc.add_image(d);
    g.add(Upload { image: id, texels });
    for m in MipPass::chain(&g.desc, id) {
        g.add(m);
    }
    *images.slot(asset.layout) = Some(id);
    images
}

/// Convert `asset` into `to` on the GPU: a cube comes back as an OpenEXR strip (n x 6n), a
/// lat-long map with OpenEXR's pixel positions when `exr_latlong`. `size` is the face size
/// (cube), the height (lat-long) or the side (sphere); by default it keeps the resolution.
pub fn convert(
    gpu: &crate::vk::Gpu,
    asset: &EnvAsset,
    to: ToLayout,
    size: Option<u32>,
    exr_latlong: bool,
) -> Result<Rgba32f> {
    let data = asset.data.as_ref().expect("a map");
    let (w, h) = (data.width, data.height);
    let default = match (asset.layout, to) {
        (envset::LAYOUT_CUBE, ToLayout::Cube) => w,
        (envset::LAYOUT_CUBE, ToLayout::Latlong) => 2 * w,
        (envset::LAYOUT_CUBE, ToLayout::Sphere) => 2 * w,
        (envset::LAYOUT_LATLONG, ToLayout::Cube) => h / 2,
        (envset::LAYOUT_LATLONG, _) => h,
        (_, ToLayout::Cube) => w / 2,
        (_, ToLayout::Latlong) => w / 2,
        _ => w,
    };
    let n = size.unwrap_or(default).max(1);
    if n > 8192 {
        return Err(InputError(format!("--size: at most 8192, got {n}")).into());
    }
    let (tw, th, kind) = match to {
        ToLayout::Cube => (n, 6 * n, ConvertTarget::OpenexrCube),
        ToLayout::Latlong => (
            2 * n,
            n,
            ConvertTarget::Latlong {
                centres: exr_latlong,
            },
        ),
        ToLayout::Sphere => (n, n, ConvertTarget::Sphere),
    };
    let mut g = NodeGraph::new();
    let texels = Texels::Owned(data.bytes.clone());
    let source = declare_source(&mut g, asset, texels, "envmap source");
    let format = vk::Format::R32G32B32A32_SFLOAT;
    let target = g
        .desc
        .add_image(ImageDesc::transient("envmap target", format, tw, th));
    g.add(EnvConvert {
        target,
        kind,
        source,
        layout: asset.layout,
        centres: asset.centres,
    });
    g.add(Output {
        image: target,
        band_bytes: None,
    });
    let prepared = Prepared::new(gpu, g, None)?;
    prepared.run(gpu).map(|_| {
        let bytes = prepared.readback().expect("an output pass");
        decode_texels(format, tw, th, bytes)
    })
}
