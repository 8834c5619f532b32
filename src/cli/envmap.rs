//! `specula envmap`: an environment map converted into another layout on the GPU, through
//! the same lookups the shading passes use (`passes::envconvert`), read back as float.

use super::{open_gpu, validation_status};
use crate::envmap::{EnvAsset, EnvLayout};
use crate::frame::env::declare_source;
use crate::graph::ImageDesc;
use crate::image_io::Rgba32f;
use crate::node::{NodeGraph, Prepared};
use crate::passes::envconvert::{ConvertTarget, EnvConvert};
use crate::passes::output::{decode_texels, Output};
use crate::passes::upload::Texels;
use crate::{image_io, InputError};
use anyhow::Result;
use ash::vk;
use std::path::Path;

/// The layouts `specula envmap --to` writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ToLayout {
    Cube,
    Latlong,
    Sphere,
}

/// `specula envmap IN OUT --to cube|latlong|sphere [--size N]`: convert an environment map
/// between layouts on the GPU (EXR output in OpenEXR's layouts, with its envmap attribute
/// implied by the shape: a cube is six faces stacked vertically).
pub fn envmap(
    input: &Path,
    output: &Path,
    to: ToLayout,
    size: Option<u32>,
    validate: bool,
    device: &Option<String>,
) -> Result<u8> {
    if size == Some(0) {
        return Err(InputError("--size: must be at least 1".into()).into());
    }
    let asset = crate::envmap::load_file(input)?;
    let exr = output
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let gpu = open_gpu(validate, device)?;
    let img = convert_envmap(&gpu, &asset, to, size, exr)?;
    image_io::save(output, &img)?;
    Ok(validation_status(&gpu))
}

/// Convert `asset` into `to` on the GPU: a cube comes back as an OpenEXR strip (n x 6n), a
/// lat-long map with OpenEXR's pixel positions when `exr_latlong`. `size` is the face size
/// (cube), the height (lat-long) or the side (sphere); by default it keeps the resolution.
pub fn convert_envmap(
    gpu: &crate::vk::Gpu,
    asset: &EnvAsset,
    to: ToLayout,
    size: Option<u32>,
    exr_latlong: bool,
) -> Result<Rgba32f> {
    let data = asset.data.as_ref().expect("a map");
    let (w, h) = (data.width, data.height);
    let default = match (asset.layout, to) {
        (EnvLayout::Cube, ToLayout::Cube) => w,
        (EnvLayout::Cube, ToLayout::Latlong) => 2 * w,
        (EnvLayout::Cube, ToLayout::Sphere) => 2 * w,
        (EnvLayout::Latlong, ToLayout::Cube) => h / 2,
        (EnvLayout::Latlong, _) => h,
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
        layout: asset.layout.code(),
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
