//! KTX2, through the `ktx2` crate (which checks the header, the section bounds, the DFD and
//! the level index): levels tightly packed, level 0 first in the index; Zstandard (ruzstd)
//! and ZLIB (flate2) supercompression decoded, each level to exactly its expected size.

use super::{check_shape, face_bytes, layout_of, Container};
use ash::vk;
use std::io::Read;

pub(super) fn parse(b: &[u8]) -> Result<Container, String> {
    check_dfd(b)?;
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
    // What the levels inflate to, every face of every level, before any is inflated.
    let total: u64 = (0..levels)
        .map(|l| face_bytes(&layout, h.pixel_width, h.pixel_height, l) * u64::from(h.face_count))
        .sum();
    if total > super::MAX_KTX_BYTES {
        return Err(format!(
            "{}x{} {format:?}, {} face(s), {levels} level(s): {total} bytes of texels, over the {}-byte limit",
            h.pixel_width,
            h.pixel_height,
            h.face_count,
            super::MAX_KTX_BYTES
        ));
    }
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

/// The DFD's basic blocks, checked where the `ktx2` crate would panic: a texel block
/// dimension byte of 255 (the crate adds 1 to it in a `u8`). Other structure is left to
/// the crate, which reports it as an error.
fn check_dfd(b: &[u8]) -> Result<(), String> {
    let word = |at: usize| -> Option<u32> {
        Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
    };
    let (Some(offset), Some(length)) = (word(48), word(52)) else {
        return Ok(());
    };
    let (start, end) = (offset as usize, offset as usize + length as usize);
    if end > b.len() || length < 4 {
        return Ok(());
    }
    let mut at = start + 4;
    while at + 8 <= end {
        let first = word(at).unwrap_or(0);
        let size = usize::from(u16::from_le_bytes([b[at + 6], b[at + 7]]));
        let (vendor, kind) = (first & 0x1_ffff, first >> 17);
        if vendor == 0 && kind == 0 && at + 16 <= end {
            if let Some(d) = b[at + 12..at + 16].iter().position(|&d| d == 255) {
                return Err(format!(
                    "KTX2 data format descriptor: texelBlockDimension{d} is 255 (at most 254: the dimension minus one)"
                ));
            }
        }
        if size < 8 {
            break;
        }
        at += size;
    }
    Ok(())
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
