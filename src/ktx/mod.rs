//! KTX 1.1 and KTX2 texture containers: 2D textures and cube maps with their stored mip
//! levels, in the Vulkan format they are uploaded in (no decoding: block-compressed levels
//! stay compressed).
//!
//! KTX 1.1's header is small and read by hand ([`ktx1`]); KTX2 through the `ktx2` crate
//! ([`ktx2`]), with Zstandard and ZLIB supercompression decoded (BasisLZ and UASTC
//! transcoding are not supported). Every size, offset and count is checked against the file
//! and against the others before a byte of texel data is copied (README, "Hostile input"):
//! each error is one line naming the file.

pub mod formats;
mod ktx1;
mod ktx2;

use crate::image_io::{self, ImageError};
use ash::vk;
use std::path::Path;

/// The most bytes a container file may have (an 8192 x 8192 RGBA32F level is 1 GiB).
pub const MAX_KTX_BYTES: u64 = 3 << 29;

/// A texture read from a container.
#[derive(Clone, Debug, PartialEq)]
pub struct Container {
    pub width: u32,
    pub height: u32,
    /// As stored (KTX2's VkFormat; KTX 1.1's glInternalFormat mapped to it).
    pub format: vk::Format,
    /// 1, or 6 for a cube map (Vulkan's face order +X, -X, +Y, -Y, +Z, -Z).
    pub faces: u32,
    /// The stored levels, level 0 first: each every face, tightly packed, face after face.
    pub levels: Vec<Vec<u8>>,
    /// NaN and Inf components replaced in float levels.
    pub sanitized: usize,
}

/// Which container a file's first bytes announce.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Ktx1,
    Ktx2,
}

/// The containers' first bytes: the careful reader's (`image_io` sniffs them too).
pub use crate::image_io::{KTX1_MAGIC, KTX2_MAGIC};

/// The container kind of a file starting with `head`, if it is one.
pub fn kind(head: &[u8]) -> Option<Kind> {
    if head.starts_with(&KTX1_MAGIC) {
        Some(Kind::Ktx1)
    } else if head.starts_with(&KTX2_MAGIC) {
        Some(Kind::Ktx2)
    } else {
        None
    }
}

/// Whether the file at `path` is a KTX or KTX2 container (false when it cannot be read).
pub fn is_container(path: &Path) -> bool {
    use std::io::Read;
    let Ok((file, _)) = image_io::open_input(path) else {
        return false;
    };
    let mut head = Vec::new();
    file.take(12).read_to_end(&mut head).is_ok() && kind(&head).is_some()
}

/// Reads a KTX 1.1 or KTX2 file.
pub fn load(path: &Path) -> Result<Container, ImageError> {
    let bytes =
        image_io::read_input(path, MAX_KTX_BYTES, "KTX file").map_err(|err| ImageError::Io {
            path: path.to_owned(),
            action: "read",
            err,
        })?;
    parse(&bytes).map_err(|message| ImageError::Invalid {
        path: path.to_owned(),
        message,
    })
}

/// Parses a whole KTX 1.1 or KTX2 file held in memory; the error is one line.
/// A panic in the `ktx2` crate on a header it did not expect is caught (as the EXR reader's
/// are) and is this file's error, not the process's end.
pub fn parse(bytes: &[u8]) -> Result<Container, String> {
    let mut c = match kind(bytes) {
        Some(Kind::Ktx1) => ktx1::parse(bytes)?,
        Some(Kind::Ktx2) => crate::panic_guard::catch(|| ktx2::parse(bytes))
            .map_err(|p| format!("KTX2: the reader failed on this file ({p})"))??,
        None => return Err("not a KTX 1.1 or KTX2 file (bad identifier)".into()),
    };
    for level in &mut c.levels {
        c.sanitized += formats::sanitize(c.format, level);
    }
    Ok(c)
}

/// The header's shape, checked the same way for both containers: a 2D image (or cube)
/// within the image limits, at most a full mip chain. Returns the level count.
fn check_shape(width: u32, height: u32, faces: u32, levels: u32) -> Result<u32, String> {
    image_io::check_image_size(width.into(), height.into())?;
    if faces != 1 && faces != 6 {
        return Err(format!("{faces} faces: a texture has 1, a cube map 6"));
    }
    if faces == 6 && width != height {
        return Err(format!("cube map faces are {width}x{height}, not square"));
    }
    let full = crate::graph::mip_count(width, height);
    let levels = levels.max(1);
    if levels > full {
        return Err(format!(
            "{levels} mip levels: a {width}x{height} image has at most {full}"
        ));
    }
    Ok(levels)
}

/// The bytes of one face of `level` (tightly packed, whole blocks).
fn face_bytes(layout: &formats::Layout, width: u32, height: u32, level: u32) -> u64 {
    let (w, h) = crate::graph::mip_extent(width, height, level);
    layout.image_bytes(w, h)
}

/// The layout of `format`, or the error naming it.
fn layout_of(format: vk::Format) -> Result<formats::Layout, String> {
    formats::layout(format).ok_or_else(|| {
        format!("texel format {format:?} is not supported (uncompressed R8, RG8, RGBA8, R16, RG16, RGBA16, 16- and 32-bit floats; BC1-7, ETC2/EAC, ASTC)")
    })
}

#[cfg(test)]
mod tests;
