//! `specula envmap`: an environment map converted between layouts on the GPU.

use super::{open_gpu, validation_status};
use crate::{image_io, InputError};
use anyhow::Result;
use std::path::Path;

/// `specula envmap IN OUT --to cube|latlong|sphere [--size N]`: convert an environment map
/// between layouts on the GPU (EXR output in OpenEXR's layouts, with its envmap attribute
/// implied by the shape: a cube is six faces stacked vertically).
pub fn envmap(
    input: &Path,
    output: &Path,
    to: crate::envmap::ToLayout,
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
    let img = crate::envmap::convert(&gpu, &asset, to, size, exr)?;
    image_io::save(output, &img)?;
    Ok(validation_status(&gpu))
}
