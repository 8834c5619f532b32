//! KTX2, through the `ktx2` crate (which checks the header, the section bounds, the DFD and
//! the level index): levels tightly packed, level 0 first in the index; Zstandard (ruzstd)
//! and ZLIB (flate2) supercompression decoded, each level to exactly its expected size.

use super::{check_shape, face_bytes, layout_of, Container};
use ash::vk;
use std::io::Read;

pub(super) fn parse(b: &[u8]) -> Result<Container, String> {
    let reader = ::ktx2::Reader::new(b).map_err(|e| format!("KTX2: {e}"))?;
    let h = reader.header();
    let Some(format) = h.format else {
        return Err(
            "KTX2 format VK_FORMAT_UNDEFINED (Basis Universal): transcoding is not supported"
                .into(),
        );
    };
    let format = vk::Format::from_raw(format.value() as i32);
    let layout = layout_of(format)?;
    if h.pixel_height == 0 || h.pixel_depth != 0 {
        return Err(format!(
            "pixelHeight {} pixelDepth {}: only 2D textures and cube maps are supported",
            h.pixel_height, h.pixel_depth
        ));
    }
    if h.layer_count != 0 {
        return Err(format!(
            "layerCount {}: array textures are not supported",
            h.layer_count
        ));
    }
    if h.type_size != layout.component {
        return Err(format!(
            "typeSize {} does not match {format:?} ({})",
            h.type_size, layout.component
        ));
    }
    let levels = check_shape(h.pixel_width, h.pixel_height, h.face_count, h.level_count)?;
    let scheme = h.supercompression_scheme;
    let mut out = Vec::with_capacity(levels as usize);
    for (level, stored) in reader.levels().enumerate() {
        let level = level as u32;
        let (w, hh) = crate::graph::mip_extent(h.pixel_width, h.pixel_height, level);
        let expected =
            face_bytes(&layout, h.pixel_width, h.pixel_height, level) * h.face_count as u64;
        let data = match scheme {
            None => stored.data.to_vec(),
            Some(s) if s == ::ktx2::SupercompressionScheme::Zstandard => {
                let d = ruzstd::decoding::StreamingDecoder::new(stored.data)
                    .map_err(|e| format!("level {level}: Zstandard: {e}"))?;
                inflate(d, expected, level, "Zstandard")?
            }
            Some(s) if s == ::ktx2::SupercompressionScheme::ZLIB => inflate(
                flate2::read::ZlibDecoder::new(stored.data),
                expected,
                level,
                "ZLIB",
            )?,
            Some(s) => {
                return Err(format!(
                    "KTX2 supercompression {s:?} is not supported (Zstandard and ZLIB are)"
                ))
            }
        };
        if data.len() as u64 != expected || stored.uncompressed_byte_length != expected {
            return Err(format!(
                "level {level}: {} bytes (uncompressedByteLength {}), a {w}x{hh} {format:?} level is {expected} bytes",
                data.len(),
                stored.uncompressed_byte_length
            ));
        }
        out.push(data);
    }
    Ok(Container {
        width: h.pixel_width,
        height: h.pixel_height,
        format,
        faces: h.face_count,
        levels: out,
        sanitized: 0,
    })
}

/// A supercompressed level, read to at most one byte past `expected` (so a stream that
/// inflates to far more than it claims is refused, not held).
fn inflate(r: impl Read, expected: u64, level: u32, what: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    r.take(expected + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("level {level}: {what}: {e}"))?;
    Ok(out)
}
