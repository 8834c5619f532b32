//! An OpenEXR file's stored mipmap levels (a tiled MIPMAP_LEVELS file, such as
//! `ColorCodedLevels.exr`), for `mipmaps = "file"`: every level of the first layer with
//! unprefixed R, G, B (or Y) channels, as linear RGBA. Rip maps, and mip levels rounded up
//! where Vulkan's sizes round down, are refused in one line.

use crate::image_io::{self, check_exr_headers, flat, ImageError, Rgba32f};
use exr::image::{AnyChannel, FlatSamples, Levels};
use std::io::{BufReader, Seek};
use std::path::Path;

type Channel = AnyChannel<Levels<FlatSamples>>;

/// Every level of the file, level 0 first (one when the file has no mipmaps).
pub fn load(path: &Path) -> Result<Vec<Rgba32f>, ImageError> {
    use exr::prelude::{read, ReadChannels, ReadLayers};
    let invalid = |message: String| ImageError::Invalid {
        path: path.to_owned(),
        message,
    };
    let decode_error = |e: exr::error::Error| ImageError::Decode {
        path: path.to_owned(),
        format: "EXR",
        message: flat(&e.to_string()),
    };
    let (mut file, _) = image_io::open_input(path).map_err(|err| ImageError::Io {
        path: path.to_owned(),
        action: "read",
        err,
    })?;
    let meta = exr::meta::MetaData::read_from_buffered(BufReader::new(&file), false)
        .map_err(decode_error)?;
    check_exr_headers(path, &meta)?;
    file.rewind().map_err(|err| ImageError::Io {
        path: path.to_owned(),
        action: "read",
        err,
    })?;
    // The exr crate asserts on some inconsistent files instead of returning an error.
    let image = crate::panic_guard::catch(|| {
        read()
            .no_deep_data()
            .all_resolution_levels()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(BufReader::new(file))
    })
    .map_err(|why| ImageError::Decode {
        path: path.to_owned(),
        format: "EXR",
        message: format!("inconsistent file ({why})"),
    })?
    .map_err(decode_error)?;
    for layer in &image.layer_data {
        let list = &layer.channel_data.list;
        let find = |n: &str| list.iter().find(|c| c.name.eq(n));
        let [r, g, b, a, y] = ["R", "G", "B", "A", "Y"].map(find);
        if r.is_none() && g.is_none() && b.is_none() && y.is_none() {
            continue;
        }
        let (w, h) = (layer.size.0 as u32, layer.size.1 as u32);
        let colour: Vec<(Option<&Channel>, &[usize])> = if r.is_some() || g.is_some() || b.is_some()
        {
            vec![(r, &[0]), (g, &[1]), (b, &[2]), (a, &[3])]
        } else {
            vec![(y, &[0, 1, 2]), (a, &[3])]
        };
        let count = levels_of(list.first().expect("a channel"), path)?.len();
        let mut out = Vec::with_capacity(count);
        for level in 0..count {
            let (lw, lh) = crate::graph::mip_extent(w, h, level as u32);
            let mut pixels = vec![[0.0, 0.0, 0.0, 1.0]; (lw * lh) as usize];
            for (channel, slots) in &colour {
                let Some(channel) = channel else { continue };
                let samples = levels_of(channel, path)?;
                let s = samples.get(level).ok_or_else(|| {
                    invalid(format!(
                        "EXR channel {} has fewer levels than the others",
                        channel.name
                    ))
                })?;
                if s.len() != pixels.len() {
                    return Err(invalid(format!(
                        "EXR level {level} of channel {} holds {} samples; Vulkan's level {level} is {lw}x{lh} (levels rounded up, or a subsampled channel, are not supported)",
                        channel.name,
                        s.len()
                    )));
                }
                for (p, v) in pixels.iter_mut().zip(s.values_as_f32()) {
                    for &slot in slots.iter() {
                        p[slot] = v;
                    }
                }
            }
            out.push(Rgba32f {
                width: lw,
                height: lh,
                pixels,
            });
        }
        return Ok(out);
    }
    Err(invalid(
        "EXR has no layer with unprefixed R, G, B or Y channels".to_owned(),
    ))
}

/// A channel's levels, level 0 first.
fn levels_of<'a>(c: &'a Channel, path: &Path) -> Result<Vec<&'a FlatSamples>, ImageError> {
    match &c.sample_data {
        Levels::Singular(s) => Ok(vec![s]),
        Levels::Mip { level_data, .. } => Ok(level_data.iter().collect()),
        Levels::Rip { .. } => Err(ImageError::Unsupported {
            path: path.to_owned(),
            message: "EXR rip maps are not supported (mip maps are)".to_owned(),
        }),
    }
}
