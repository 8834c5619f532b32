//! KTX 1.1 (Khronos' original container for GL textures), read by hand: a 64-byte header,
//! key/value data, then per level a u32 imageSize and the faces, rows padded to 4 bytes.

use super::formats::Layout;
use super::{check_shape, face_bytes, layout_of, Container};
use ash::vk;

const HEADER: usize = 64;

/// glInternalFormat -> the Vulkan format of the same texels.
fn vk_format(internal: u32) -> Option<vk::Format> {
    use vk::Format as F;
    Some(match internal {
        0x8229 => F::R8_UNORM,                  // GL_R8
        0x822B => F::R8G8_UNORM,                // GL_RG8
        0x8058 => F::R8G8B8A8_UNORM,            // GL_RGBA8
        0x8C43 => F::R8G8B8A8_SRGB,             // GL_SRGB8_ALPHA8
        0x822A => F::R16_UNORM,                 // GL_R16
        0x822C => F::R16G16_UNORM,              // GL_RG16
        0x805B => F::R16G16B16A16_UNORM,        // GL_RGBA16
        0x822D => F::R16_SFLOAT,                // GL_R16F
        0x822F => F::R16G16_SFLOAT,             // GL_RG16F
        0x881A => F::R16G16B16A16_SFLOAT,       // GL_RGBA16F
        0x822E => F::R32_SFLOAT,                // GL_R32F
        0x8230 => F::R32G32_SFLOAT,             // GL_RG32F
        0x8814 => F::R32G32B32A32_SFLOAT,       // GL_RGBA32F
        0x83F0 => F::BC1_RGB_UNORM_BLOCK,       // GL_COMPRESSED_RGB_S3TC_DXT1_EXT
        0x83F1 => F::BC1_RGBA_UNORM_BLOCK,      // GL_COMPRESSED_RGBA_S3TC_DXT1_EXT
        0x83F2 => F::BC2_UNORM_BLOCK,           // DXT3
        0x83F3 => F::BC3_UNORM_BLOCK,           // DXT5
        0x8C4C => F::BC1_RGB_SRGB_BLOCK,        // GL_COMPRESSED_SRGB_S3TC_DXT1_EXT
        0x8C4D => F::BC1_RGBA_SRGB_BLOCK,       // ..._ALPHA_S3TC_DXT1
        0x8C4E => F::BC2_SRGB_BLOCK,            // ..._ALPHA_S3TC_DXT3
        0x8C4F => F::BC3_SRGB_BLOCK,            // ..._ALPHA_S3TC_DXT5
        0x8DBB => F::BC4_UNORM_BLOCK,           // GL_COMPRESSED_RED_RGTC1
        0x8DBC => F::BC4_SNORM_BLOCK,           // GL_COMPRESSED_SIGNED_RED_RGTC1
        0x8DBD => F::BC5_UNORM_BLOCK,           // GL_COMPRESSED_RG_RGTC2
        0x8DBE => F::BC5_SNORM_BLOCK,           // GL_COMPRESSED_SIGNED_RG_RGTC2
        0x8E8C => F::BC7_UNORM_BLOCK,           // GL_COMPRESSED_RGBA_BPTC_UNORM
        0x8E8D => F::BC7_SRGB_BLOCK,            // GL_COMPRESSED_SRGB_ALPHA_BPTC_UNORM
        0x8E8E => F::BC6H_SFLOAT_BLOCK,         // GL_COMPRESSED_RGB_BPTC_SIGNED_FLOAT
        0x8E8F => F::BC6H_UFLOAT_BLOCK,         // GL_COMPRESSED_RGB_BPTC_UNSIGNED_FLOAT
        0x9270 => F::EAC_R11_UNORM_BLOCK,       // GL_COMPRESSED_R11_EAC
        0x9271 => F::EAC_R11_SNORM_BLOCK,       // GL_COMPRESSED_SIGNED_R11_EAC
        0x9272 => F::EAC_R11G11_UNORM_BLOCK,    // GL_COMPRESSED_RG11_EAC
        0x9273 => F::EAC_R11G11_SNORM_BLOCK,    // GL_COMPRESSED_SIGNED_RG11_EAC
        0x9274 => F::ETC2_R8G8B8_UNORM_BLOCK,   // GL_COMPRESSED_RGB8_ETC2
        0x9275 => F::ETC2_R8G8B8_SRGB_BLOCK,    // GL_COMPRESSED_SRGB8_ETC2
        0x9276 => F::ETC2_R8G8B8A1_UNORM_BLOCK, // ..._PUNCHTHROUGH_ALPHA1_ETC2
        0x9277 => F::ETC2_R8G8B8A1_SRGB_BLOCK,
        0x9278 => F::ETC2_R8G8B8A8_UNORM_BLOCK, // GL_COMPRESSED_RGBA8_ETC2_EAC
        0x9279 => F::ETC2_R8G8B8A8_SRGB_BLOCK,  // GL_COMPRESSED_SRGB8_ALPHA8_ETC2_EAC
        // GL_COMPRESSED_RGBA_ASTC_4x4_KHR.. and the SRGB8_ALPHA8 ones, in Vulkan's order.
        0x93B0..=0x93BD => {
            F::from_raw(F::ASTC_4X4_UNORM_BLOCK.as_raw() + 2 * (internal - 0x93B0) as i32)
        }
        0x93D0..=0x93DD => {
            F::from_raw(F::ASTC_4X4_SRGB_BLOCK.as_raw() + 2 * (internal - 0x93D0) as i32)
        }
        _ => return None,
    })
}

/// The header's fields after the endianness word, in the file's byte order.
struct Header {
    gl_type: u32,
    gl_type_size: u32,
    internal: u32,
    width: u32,
    height: u32,
    depth: u32,
    array: u32,
    faces: u32,
    levels: u32,
    kvd: u32,
    swap: bool,
}

fn header(b: &[u8]) -> Result<Header, String> {
    if b.len() < HEADER {
        return Err(format!(
            "truncated: the KTX header is {HEADER} bytes, the file {}",
            b.len()
        ));
    }
    let raw = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let swap = match raw(12) {
        0x0403_0201 => false,
        0x0102_0304 => true,
        v => {
            return Err(format!(
                "endianness is {v:#010x}, neither 0x04030201 nor 0x01020304"
            ))
        }
    };
    let f = |i: usize| if swap { raw(i).swap_bytes() } else { raw(i) };
    Ok(Header {
        gl_type: f(16),
        gl_type_size: f(20),
        internal: f(28),
        width: f(36),
        height: f(40),
        depth: f(44),
        array: f(48),
        faces: f(52),
        levels: f(56),
        kvd: f(60),
        swap,
    })
}

/// Whether the key/value data says rows run bottom to top (`KTXorientation` with `T=u`).
fn rows_up(kvd: &[u8], swap: bool) -> Result<bool, String> {
    let mut pos = 0usize;
    let mut up = false;
    while pos + 4 <= kvd.len() {
        let raw = u32::from_le_bytes([kvd[pos], kvd[pos + 1], kvd[pos + 2], kvd[pos + 3]]);
        let size = if swap { raw.swap_bytes() } else { raw } as usize;
        let entry = kvd
            .get(pos + 4..)
            .and_then(|rest| rest.get(..size))
            .ok_or_else(|| {
                format!("key/value data: the entry at byte {pos} runs past the data's end")
            })?;
        if let Some(value) = entry.strip_prefix(b"KTXorientation\0") {
            up = value.windows(3).any(|w| w == b"T=u");
        }
        pos += 4 + size.div_ceil(4) * 4;
    }
    Ok(up)
}

/// One stored face: `rows` rows of `row` bytes, each padded to `pitch`, unpadded.
fn unpad(data: &[u8], row: usize, pitch: usize, rows: usize, up: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(row * rows);
    for r in 0..rows {
        let r = if up { rows - 1 - r } else { r };
        out.extend_from_slice(&data[r * pitch..r * pitch + row]);
    }
    out
}

pub(super) fn parse(b: &[u8]) -> Result<Container, String> {
    let h = header(b)?;
    if h.height == 0 || h.depth != 0 {
        return Err(format!(
            "pixelHeight {} pixelDepth {}: only 2D textures and cube maps are supported",
            h.height, h.depth
        ));
    }
    if h.array != 0 {
        return Err(format!(
            "numberOfArrayElements {}: array textures are not supported",
            h.array
        ));
    }
    let format = vk_format(h.internal).ok_or_else(|| {
        format!(
            "glInternalFormat {:#06x} is not a supported format",
            h.internal
        )
    })?;
    let layout = layout_of(format)?;
    let compressed = layout.compressed();
    if compressed != (h.gl_type == 0) || h.gl_type_size != layout.component {
        return Err(format!(
            "glType {:#06x} glTypeSize {} do not match glInternalFormat {:#06x} ({format:?})",
            h.gl_type, h.gl_type_size, h.internal
        ));
    }
    let levels = check_shape(h.width, h.height, h.faces, h.levels)?;
    let kvd_end = HEADER
        .checked_add(h.kvd as usize)
        .filter(|&e| e <= b.len())
        .ok_or_else(|| {
            format!(
                "truncated: {} bytes of key/value data, the file has {} after the header",
                h.kvd,
                b.len() - HEADER
            )
        })?;
    let up = rows_up(&b[HEADER..kvd_end], h.swap)? && !compressed;
    let mut pos = kvd_end;
    let mut out = Vec::with_capacity(levels as usize);
    for level in 0..levels {
        let data = read_level(b, &mut pos, &h, &layout, level, up)?;
        out.push(data);
    }
    if h.swap && layout.component > 1 {
        for level in &mut out {
            swap_components(level, layout.component as usize);
        }
    }
    Ok(Container {
        width: h.width,
        height: h.height,
        format,
        faces: h.faces,
        levels: out,
        sanitized: 0,
    })
}

/// Level `level` at `*pos` (its imageSize first), unpadded; `*pos` moves past it.
fn read_level(
    b: &[u8],
    pos: &mut usize,
    h: &Header,
    layout: &Layout,
    level: u32,
    up: bool,
) -> Result<Vec<u8>, String> {
    let size_at = *pos;
    let word = b.get(size_at..size_at + 4).ok_or_else(|| {
        format!(
            "truncated: level {level}'s imageSize at byte {size_at} is past the end ({} bytes)",
            b.len()
        )
    })?;
    let raw = u32::from_le_bytes([word[0], word[1], word[2], word[3]]);
    let image_size = if h.swap { raw.swap_bytes() } else { raw } as u64;
    let (w, hh) = crate::graph::mip_extent(h.width, h.height, level);
    // GL_UNPACK_ALIGNMENT 4: uncompressed rows are padded to 4 bytes.
    let (row, pitch, rows) = if layout.compressed() {
        let row = w.div_ceil(layout.block_w) as u64 * layout.bytes as u64;
        (row, row, hh.div_ceil(layout.block_h) as u64)
    } else {
        let row = w as u64 * layout.bytes as u64;
        (row, row.div_ceil(4) * 4, hh as u64)
    };
    let face = pitch * rows;
    debug_assert_eq!(row * rows, face_bytes(layout, h.width, h.height, level));
    // A cube map's imageSize is one face's; otherwise the whole level's.
    let expected = if h.faces == 6 {
        face
    } else {
        face * h.faces as u64
    };
    if image_size != expected {
        return Err(format!(
            "level {level}: imageSize {image_size}, a {w}x{hh} {:?} level{} is {expected} bytes",
            layout_name(h),
            if h.faces == 6 { " face" } else { "" }
        ));
    }
    *pos += 4;
    let mut data = Vec::with_capacity((row * rows) as usize * h.faces as usize);
    for f in 0..h.faces {
        let start = *pos;
        let stored = b
            .get(start..)
            .and_then(|rest| rest.get(..face as usize))
            .ok_or_else(|| {
                format!(
                    "truncated: level {level} face {f} needs {face} bytes at byte {start}, the file has {}",
                    b.len()
                )
            })?;
        data.extend(unpad(
            stored,
            row as usize,
            pitch as usize,
            rows as usize,
            up,
        ));
        // cubePadding and mipPadding: to 4 bytes.
        *pos = (start + face as usize).div_ceil(4) * 4;
    }
    Ok(data)
}

fn layout_name(h: &Header) -> vk::Format {
    vk_format(h.internal).unwrap_or(vk::Format::UNDEFINED)
}

/// Byte-swaps every `size`-byte component (a file written big-endian).
fn swap_components(data: &mut [u8], size: usize) {
    for c in data.chunks_exact_mut(size) {
        c.reverse();
    }
}

#[cfg(test)]
pub(super) fn gl_internal_format(format: vk::Format) -> Option<u32> {
    (0u32..0x10000).find(|&i| vk_format(i) == Some(format))
}

/// What `formats` knows, for the tests: every mapped format has a layout.
#[cfg(test)]
pub(super) fn every_mapped_format_has_a_layout() -> bool {
    (0u32..0x10000)
        .filter_map(vk_format)
        .all(|f| super::formats::layout(f).is_some())
}
