//! A glTF file's bytes: its buffers (embedded, data URIs, or files read only up to
//! `byteLength`) and its images (decoded under the image size rule), every path through
//! `image_io`'s one input check.

use std::path::{Path, PathBuf};

/// `data:[...];base64,<data>` -> its bytes; `None` when `uri` is not a data URI.
/// A decoded image as RGBA8, row 0 at the top.
#[derive(Clone, PartialEq)]
pub struct GltfImage {
    /// Its index in the file.
    pub index: usize,
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

impl std::fmt::Debug for GltfImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GltfImage")
            .field("index", &self.index)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("bytes", &self.rgba8.len())
            .finish()
    }
}

/// A glTF file that could not be loaded; displays as one line.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("{}: {}", path.display(), one_line(&source.to_string()))]
    Import {
        path: PathBuf,
        #[source]
        source: gltf::Error,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

impl GltfError {
    /// The message without the file name.
    pub fn message(&self) -> String {
        match self {
            GltfError::Import { source, .. } => one_line(&source.to_string()),
            GltfError::Invalid { message, .. } => message.clone(),
        }
    }
}

fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

pub(super) fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((_, data)) = rest.split_once(";base64,") else {
        return Some(Err(
            "a data URI without ;base64, is not supported".to_owned()
        ));
    };
    Some(base64::decode(data).map_err(|e| format!("bad base64 in its data URI: {e}")))
}

/// A relative URI, its percent-escapes decoded, as a path under `base`.
pub(super) fn uri_path(base: &Path, uri: &str) -> Result<PathBuf, String> {
    use std::os::unix::ffi::OsStrExt;
    if uri.contains("://") || uri.starts_with("file:") {
        return Err(format!(
            "URI scheme not supported (a relative path or a data URI): {}",
            short(uri)
        ));
    }
    let raw = uri.as_bytes();
    let mut out = Vec::with_capacity(raw.len());
    let mut i = 0;
    while i < raw.len() {
        if raw[i] == b'%' && i + 2 < raw.len() {
            let hex = std::str::from_utf8(&raw[i + 1..i + 3]).ok();
            if let Some(b) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(raw[i]);
        i += 1;
    }
    Ok(base.join(std::ffi::OsStr::from_bytes(&out)))
}

/// At most 200 characters of a string from the file, for a message.
pub(super) fn short(s: &str) -> String {
    match s.char_indices().nth(200) {
        Some((cut, _)) => format!("{}...", &s[..cut]),
        None => s.to_owned(),
    }
}

/// The first `len` bytes of a file, which must hold at least that many.
pub(super) fn read_prefix(path: &Path, len: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let (file, size) = crate::image_io::open_input(path).map_err(|e| e.to_string())?;
    if size < len {
        return Err(format!(
            "the file has {size} bytes, fewer than byteLength {len}"
        ));
    }
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| format!("not enough memory for byteLength {len}"))?;
    file.take(len)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if (bytes.len() as u64) < len {
        return Err(format!("the file ended after {} bytes", bytes.len()));
    }
    Ok(bytes)
}

/// Every buffer, each exactly its `byteLength` long.
pub(super) fn load_buffers(
    doc: &gltf::Document,
    base: &Path,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::new();
    for b in doc.buffers() {
        let i = b.index();
        let len = b.length() as u64;
        let mut data = match b.source() {
            gltf::buffer::Source::Bin => blob
                .take()
                .ok_or_else(|| format!("buffers[{i}]: refers to a GLB BIN chunk the file lacks"))?,
            gltf::buffer::Source::Uri(uri) => match data_uri(uri) {
                Some(d) => d.map_err(|e| format!("buffers[{i}].uri: {e}"))?,
                None => {
                    let p = uri_path(base, uri).map_err(|e| format!("buffers[{i}].uri: {e}"))?;
                    read_prefix(&p, len)
                        .map_err(|e| format!("buffers[{i}].uri: {}: {e}", p.display()))?
                }
            },
        };
        if (data.len() as u64) < len {
            return Err(format!(
                "buffers[{i}]: holds {} bytes, fewer than its byteLength {len}",
                data.len()
            ));
        }
        data.truncate(len as usize);
        out.push(data);
    }
    Ok(out)
}

/// A buffer view's bytes, checked against its buffer.
pub(super) fn view_bytes<'b>(
    view: &gltf::buffer::View<'_>,
    buffers: &'b [Vec<u8>],
) -> Result<&'b [u8], String> {
    let data = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("bufferViews[{}]: no such buffer", view.index()))?;
    let start = view.offset() as u64;
    let end = start + view.length() as u64;
    if end > data.len() as u64 {
        return Err(format!(
            "bufferViews[{}]: bytes {start}..{end} are outside buffers[{}] ({} bytes)",
            view.index(),
            view.buffer().index(),
            data.len()
        ));
    }
    Ok(&data[start as usize..end as usize])
}

/// The bytes image `img` takes while it is decoded and held as RGBA8, from its header
/// alone (an upper bound: the decoder's own texels, 16 bytes for float formats and 8 for
/// others, which covers 16-bit PNGs, then the RGBA8 copy); 0 when the header cannot be read.
pub(super) fn image_bytes(img: &gltf::Image<'_>, base: &Path, buffers: &[Vec<u8>]) -> u64 {
    let from_bytes = |bytes: &[u8]| -> u64 {
        let Ok(reader) = image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format()
        else {
            return 0;
        };
        let texel = match reader.format() {
            Some(image::ImageFormat::OpenExr | image::ImageFormat::Hdr) => 16,
            _ => 8,
        };
        reader
            .into_dimensions()
            .map_or(0, |(w, h)| u64::from(w) * u64::from(h) * (texel + 4))
    };
    match img.source() {
        gltf::image::Source::View { view, .. } => view_bytes(&view, buffers).map_or(0, from_bytes),
        gltf::image::Source::Uri { uri, .. } => match data_uri(uri) {
            Some(Ok(d)) => from_bytes(&d),
            Some(Err(_)) => 0,
            None => uri_path(base, uri)
                .ok()
                .and_then(|p| crate::image_io::header_texels(&p))
                .map_or(0, |(n, b)| n.saturating_mul(b.max(8) + 4)),
        },
    }
}

pub(super) fn load_image(
    img: &gltf::Image<'_>,
    base: &Path,
    buffers: &[Vec<u8>],
    path: &Path,
) -> Result<GltfImage, GltfError> {
    let i = img.index();
    let invalid = |message: String| GltfError::Invalid {
        path: path.to_path_buf(),
        message: format!("images[{i}]: {message}"),
    };
    let decode = |bytes: &[u8], label: &Path| {
        crate::image_io::decode_with_image(label, std::io::Cursor::new(bytes), "image")
            .map_err(|e| invalid(e.to_string()))
    };
    let decoded = match img.source() {
        gltf::image::Source::View { view, .. } => {
            let bytes = view_bytes(&view, buffers).map_err(invalid)?;
            decode(bytes, Path::new(&format!("bufferViews[{}]", view.index())))?
        }
        gltf::image::Source::Uri { uri, .. } => match data_uri(uri) {
            Some(d) => decode(&d.map_err(invalid)?, Path::new("data URI"))?,
            None => {
                let p = uri_path(base, uri).map_err(|e| invalid(format!("uri: {e}")))?;
                let (file, _) = crate::image_io::open_input(&p)
                    .map_err(|e| invalid(format!("uri: {}: {e}", p.display())))?;
                crate::image_io::decode_with_image(&p, std::io::BufReader::new(file), "image")
                    .map_err(|e| invalid(format!("uri: {e}")))?
            }
        },
    };
    Ok(to_rgba8(i, decoded))
}

/// A decoded image as RGBA8: 8-bit channels as stored, 16-bit ones' high bytes, floats
/// clamped to [0, 1] and rounded; grey (and grey + alpha) as PNG means them.
pub(super) fn to_rgba8(index: usize, d: image::DynamicImage) -> GltfImage {
    use image::DynamicImage as I;
    let (width, height) = (d.width(), d.height());
    let px = width as usize * height as usize;
    let high = |v: &[u16]| -> Vec<u8> { v.iter().map(|&x| (x >> 8) as u8).collect() };
    let unit = |v: &[f32]| -> Vec<u8> {
        v.iter()
            .map(|&x| (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
            .collect()
    };
    let (channels, bytes): (usize, Vec<u8>) = match d {
        I::ImageLuma8(b) => (1, b.into_raw()),
        I::ImageLumaA8(b) => (2, b.into_raw()),
        I::ImageRgb8(b) => (3, b.into_raw()),
        I::ImageRgba8(b) => (4, b.into_raw()),
        I::ImageLuma16(b) => (1, high(&b)),
        I::ImageLumaA16(b) => (2, high(&b)),
        I::ImageRgb16(b) => (3, high(&b)),
        I::ImageRgba16(b) => (4, high(&b)),
        I::ImageRgb32F(b) => (3, unit(&b)),
        I::ImageRgba32F(b) => (4, unit(&b)),
        other => (4, other.into_rgba8().into_raw()),
    };
    let mut rgba8 = Vec::with_capacity(px * 4);
    for p in bytes.chunks_exact(channels).take(px) {
        let texel = match channels {
            1 => [p[0], p[0], p[0], 255],
            2 => [p[0], p[0], p[0], p[1]],
            3 => [p[0], p[1], p[2], 255],
            _ => [p[0], p[1], p[2], p[3]],
        };
        rgba8.extend_from_slice(&texel);
    }
    rgba8.resize(px * 4, 0);
    GltfImage {
        index,
        width,
        height,
        rgba8,
    }
}
