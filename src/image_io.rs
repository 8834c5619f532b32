//! Image files in and out: PNG, JPEG, Radiance HDR and OpenEXR.
//!
//! LDR files (PNG, JPEG) load as the 8-bit values they store; HDR files (EXR, .hdr)
//! load as linear floats. NaN and Inf texels are kept as they are on load; call
//! [`sanitize`] where they must not reach the GPU. Every save is atomic: the data
//! goes to a temporary file in the target's directory, which is then renamed over
//! the target, so a reader never sees a half-written image and a failed save
//! leaves no file behind (and any previous file untouched).
//!
//! Hostile paths (README, "Hostile input"): every input is opened through [`open_input`]
//! (without blocking, then checked to be a regular file, so a FIFO, device or directory is
//! refused in one line); an image's size is checked from its header against
//! [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`] before anything is decoded. Only a regular
//! file (or a new path) is replaced by the rename: a FIFO or character device (`/dev/null`,
//! `/dev/stdout`) is written directly, a symbolic link is followed to its target (and a
//! dangling link or a loop refused), and a directory, block device or socket refused. A
//! temporary file is removed on SIGINT, SIGTERM, SIGHUP and SIGQUIT once
//! [`remove_temporaries_on_signals`] is installed.

use std::ffi::CString;
use std::fs::{self, File};
use std::io::{BufReader, BufWriter, Read, Seek, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, AtomicU64, Ordering};
use std::sync::LazyLock;

use crate::provenance::record::Provenance;

/// A linear-light RGBA float image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgba32f {
    pub width: u32,
    pub height: u32,
    /// Row-major, `width * height` entries.
    pub pixels: Vec<[f32; 4]>,
}

/// An 8-bit RGBA image holding stored bits (e.g. the sRGB-encoded values of a PNG), row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgba8 {
    pub width: u32,
    pub height: u32,
    /// Row-major, `width * height` entries.
    pub pixels: Vec<[u8; 4]>,
}

/// How the colour channels of 8-bit values are encoded (alpha is always linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorSpace {
    Srgb,
    Linear,
}

/// The projection an EXR environment map declares in its `envmap` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvKind {
    /// Latitude-longitude (equirectangular) map.
    LatLong,
    /// Six square faces stacked vertically: +X, -X, +Y, -Y, +Z, -Z.
    Cube,
}

/// What [`load`] found in a file.
#[derive(Clone, Debug, PartialEq)]
pub enum LoadedImage {
    /// PNG or JPEG: the stored 8-bit values, not decoded. 16-bit PNGs are rounded to
    /// 8 bits; grey, grey-alpha, RGB and palette images are expanded to RGBA (alpha 255).
    Ldr(Rgba8),
    /// OpenEXR or Radiance .hdr: linear values (alpha 1 where the file has none).
    Hdr(Rgba32f),
}

/// An error reading or writing an image file. Its message is one line that names the
/// file and says what is wrong (the cause is part of the message, not a separate source).
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{}: cannot {action}: {err}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        err: std::io::Error,
    },
    #[error("{}: cannot decode {format}: {message}", path.display())]
    Decode {
        path: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error("{}: cannot encode {format}: {message}", path.display())]
    Encode {
        path: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Unsupported { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

impl Rgba32f {
    /// An image with every pixel set to `pixel`.
    pub fn filled(width: u32, height: u32, pixel: [f32; 4]) -> Self {
        Self {
            width,
            height,
            pixels: vec![pixel; width as usize * height as usize],
        }
    }

    /// sRGB-encoded 8-bit values, as [`save_png_srgb`] writes them.
    pub fn to_srgb8(&self) -> Rgba8 {
        let pixels = self
            .pixels
            .iter()
            .map(|&[r, g, b, a]| {
                [
                    linear_to_srgb8(r),
                    linear_to_srgb8(g),
                    linear_to_srgb8(b),
                    unorm8(a),
                ]
            })
            .collect();
        Rgba8 {
            width: self.width,
            height: self.height,
            pixels,
        }
    }
}

impl Rgba8 {
    /// Linear floats, decoding the colour channels as `space` says (alpha is linear).
    pub fn to_linear(&self, space: ColorSpace) -> Rgba32f {
        let colour = |v: u8| match space {
            ColorSpace::Srgb => srgb8_to_linear(v),
            ColorSpace::Linear => f32::from(v) / 255.0,
        };
        let pixels = self
            .pixels
            .iter()
            .map(|&[r, g, b, a]| [colour(r), colour(g), colour(b), f32::from(a) / 255.0])
            .collect();
        Rgba32f {
            width: self.width,
            height: self.height,
            pixels,
        }
    }
}

impl LoadedImage {
    pub fn width(&self) -> u32 {
        match self {
            Self::Ldr(img) => img.width,
            Self::Hdr(img) => img.width,
        }
    }

    pub fn height(&self) -> u32 {
        match self {
            Self::Ldr(img) => img.height,
            Self::Hdr(img) => img.height,
        }
    }

    /// Linear floats; `ldr_space` says how an LDR file's colour channels are encoded.
    pub fn into_linear(self, ldr_space: ColorSpace) -> Rgba32f {
        match self {
            Self::Ldr(img) => img.to_linear(ldr_space),
            Self::Hdr(img) => img,
        }
    }
}

// ---------------------------------------------------------------------------
// sRGB transfer function

/// Linear -> sRGB-encoded, the exact piecewise sRGB curve (no clamping).
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        x * 12.92
    } else {
        // 1.055 p - 0.055 written so that 1 maps to exactly 1.
        1.0 + 1.055 * (x.powf(1.0 / 2.4) - 1.0)
    }
}

/// sRGB-encoded -> linear, the exact piecewise sRGB curve (no clamping).
pub fn srgb_decode(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

// Decoded once in f64 so every entry is the correctly rounded f32.
static SRGB8_TO_LINEAR: LazyLock<[f32; 256]> = LazyLock::new(|| {
    std::array::from_fn(|i| {
        let x = i as f64 / 255.0;
        let linear = if x <= 0.040_45 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        };
        linear as f32
    })
});

/// The linear value of an sRGB-encoded 8-bit value.
pub fn srgb8_to_linear(v: u8) -> f32 {
    SRGB8_TO_LINEAR[v as usize]
}

/// Linear -> sRGB-encoded 8-bit: clamped to [0, 1], rounded to nearest; NaN gives 0.
pub fn linear_to_srgb8(x: f32) -> u8 {
    unorm8(srgb_encode(clamp01(x)))
}

/// [0, 1] -> 0..=255, rounded to nearest; NaN gives 0.
fn unorm8(x: f32) -> u8 {
    (clamp01(x) * 255.0).round() as u8
}

/// Clamp to [0, 1] with NaN -> 0 (`f32::clamp` would keep the NaN).
pub(crate) fn clamp01(x: f32) -> f32 {
    if x > 0.0 {
        x.min(1.0)
    } else {
        0.0
    }
}

/// Replaces NaN with 0, +Inf with 65504 (the largest f16) and -Inf with 0, in all four
/// channels. Returns how many pixels had at least one value changed.
pub fn sanitize(img: &mut Rgba32f) -> usize {
    let mut changed = 0;
    for pixel in &mut img.pixels {
        let mut any = false;
        for v in pixel.iter_mut() {
            if !v.is_finite() {
                *v = if *v == f32::INFINITY { 65504.0 } else { 0.0 };
                any = true;
            }
        }
        changed += usize::from(any);
    }
    changed
}

// ---------------------------------------------------------------------------
// Opening inputs

/// The largest side of an image file that loads (a texture, an environment, a `diff` or
/// `envmap` input, a glTF image): the scene format's output and texture limit.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// The most pixels an image file may have (8192 x 8192), whatever its format and channels.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;
/// The most bytes of samples an EXR file's layers and channels may hold together.
pub const MAX_EXR_SAMPLE_BYTES: u64 = 1 << 30;

/// What is at `path` when it is not a regular file, in words (`None` for a regular file).
/// Follows symbolic links; a loop or a dangling link is described as such.
pub fn input_problem(path: &Path) -> Option<String> {
    match fs::metadata(path) {
        Ok(m) => kind_problem(&m.file_type()),
        Err(e) => Some(describe_open_error(path, &e)),
    }
}

fn kind_problem(t: &fs::FileType) -> Option<String> {
    let what = if t.is_file() {
        return None;
    } else if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    };
    Some(format!("is {what}, not a regular file"))
}

fn describe_open_error(path: &Path, e: &std::io::Error) -> String {
    match e.raw_os_error() {
        Some(libc::ELOOP) => "is a symbolic link loop".to_owned(),
        Some(libc::ENOENT) if fs::symlink_metadata(path).is_ok() => {
            "is a dangling symbolic link (its target does not exist)".to_owned()
        }
        Some(libc::ENOENT) => "file not found".to_owned(),
        _ => e.to_string(),
    }
}

/// Opens an input file for reading, refusing anything but a regular file before a byte is
/// read: the open does not block (a FIFO with no writer), and the open file is checked, so
/// nothing can be swapped in between. Returns the file and its size. The error's message
/// says what is there ("is a FIFO (named pipe), not a regular file", "file not found", ...).
pub fn open_input(path: &Path) -> std::io::Result<(File, u64)> {
    let fail = |message: String| std::io::Error::other(message);
    let file = fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| fail(describe_open_error(path, &e)))?;
    let meta = file.metadata()?;
    if let Some(problem) = kind_problem(&meta.file_type()) {
        return Err(fail(problem));
    }
    Ok((file, meta.len()))
}

/// Reads a whole input file of at most `limit` bytes (a larger one is refused unread).
/// `what` names it in the error ("scene file", ...).
pub fn read_input(path: &Path, limit: u64, what: &str) -> std::io::Result<Vec<u8>> {
    let (file, len) = open_input(path)?;
    if len > limit {
        return Err(std::io::Error::other(format!(
            "{len} bytes is over the {limit}-byte limit for a {what}"
        )));
    }
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| std::io::Error::other(format!("not enough memory for {len} bytes")))?;
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "grew past the {limit}-byte limit for a {what} while read"
        )));
    }
    Ok(bytes)
}

/// As [`read_input`], for a text file: the bytes must be UTF-8 (the error names the first
/// byte that is not).
pub fn read_input_text(path: &Path, limit: u64, what: &str) -> std::io::Result<String> {
    let bytes = read_input(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::other(format!(
            "not UTF-8 (at byte {})",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Whether `a` and `b` name the same existing file (the same device and inode).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Whether `name` is a plain file name: not empty, no slash or backslash, not `.` or `..`, no NUL.
/// A name that comes from another run's output (a merged result's image) must be one.
pub fn is_plain_file_name(name: &str) -> bool {
    !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\', '\0'])
}

/// The first bytes of a KTX 1 container (`ktx` reads it).
pub const KTX1_MAGIC: [u8; 12] = [
    0xAB, b'K', b'T', b'X', b' ', b'1', b'1', 0xBB, b'\r', b'\n', 0x1A, b'\n',
];
/// The first bytes of a KTX 2 container.
pub const KTX2_MAGIC: [u8; 12] = [
    0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, b'\r', b'\n', 0x1A, b'\n',
];

/// The texels an image file holds (every face of a container) and the bytes one takes once
/// decoded (4 for PNG and JPEG, 16 for the float formats and containers, an upper bound),
/// from its header alone: what a budget counts before anything is decoded. None when the
/// header cannot be read or breaks [`check_image_size`] (decoding then says why).
pub fn header_texels(path: &Path) -> Option<(u64, u64)> {
    use image::ImageFormat;
    let (mut file, _) = open_input(path).ok()?;
    let mut head = Vec::with_capacity(80);
    (&mut file).take(80).read_to_end(&mut head).ok()?;
    let word = |at: usize| -> Option<u64> {
        Some(u64::from(u32::from_le_bytes(
            head.get(at..at + 4)?.try_into().ok()?,
        )))
    };
    let sized = |w: u64, h: u64, faces: u64, texel: u64| {
        check_image_size(w, h)
            .ok()
            .map(|_| (w * h * faces.min(6), texel))
    };
    if head.starts_with(&KTX2_MAGIC) {
        return sized(word(20)?, word(24)?.max(1), word(36)?.max(1), 16);
    }
    if head.starts_with(&KTX1_MAGIC) {
        return sized(word(36)?, word(40)?.max(1), word(52)?.max(1), 16);
    }
    file.rewind().ok()?;
    let format = image::guess_format(&head)
        .ok()
        .or_else(|| ImageFormat::from_path(path).ok())?;
    match format {
        ImageFormat::OpenExr => {
            let meta =
                exr::meta::MetaData::read_from_buffered(BufReader::new(&file), false).ok()?;
            let size = meta.headers.first()?.layer_size;
            sized(size.0 as u64, size.1 as u64, 1, 16)
        }
        ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::Hdr => {
            let (w, h) = image::ImageReader::with_format(BufReader::new(file), format)
                .into_dimensions()
                .ok()?;
            let texel = if format == ImageFormat::Hdr { 16 } else { 4 };
            sized(u64::from(w), u64::from(h), 1, texel)
        }
        _ => None,
    }
}

/// Whether a `width` x `height` image may be decoded (see [`MAX_IMAGE_SIDE`], [`MAX_IMAGE_PIXELS`]);
/// the error message says which rule it breaks.
pub fn check_image_size(width: u64, height: u64) -> Result<(), String> {
    let side = u64::from(MAX_IMAGE_SIDE);
    if width == 0 || height == 0 {
        return Err(format!("image is {width}x{height}: it has no pixels"));
    }
    if width > side || height > side || width * height > MAX_IMAGE_PIXELS {
        return Err(format!(
            "image is {width}x{height}: each side must be at most {side} and the image at most \
             {MAX_IMAGE_PIXELS} pixels (8192x8192)"
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Loading

/// Loads a PNG, JPEG, Radiance .hdr or OpenEXR file, recognised by its content
/// (the extension is only a fallback). The file must be a regular file ([`open_input`]) and
/// its size within [`check_image_size`], checked from the header before decoding.
pub fn load(path: &Path) -> Result<LoadedImage, ImageError> {
    use image::ImageFormat;

    let (mut file, _) = open_input(path).map_err(io_error(path, "read"))?;
    let mut head = Vec::with_capacity(32);
    (&mut file)
        .take(32)
        .read_to_end(&mut head)
        .and_then(|_| file.rewind())
        .map_err(io_error(path, "read"))?;
    let format = image::guess_format(&head)
        .ok()
        .or_else(|| ImageFormat::from_path(path).ok());
    match format {
        Some(ImageFormat::OpenExr) => load_exr(path, file).map(LoadedImage::Hdr),
        Some(ImageFormat::Hdr) => {
            let img = decode_with_image(path, BufReader::new(file), "Radiance HDR")?.into_rgba32f();
            let (width, height) = img.dimensions();
            let pixels = img.pixels().map(|p| p.0).collect();
            Ok(LoadedImage::Hdr(Rgba32f {
                width,
                height,
                pixels,
            }))
        }
        Some(ImageFormat::Png) => load_ldr(path, file, "PNG"),
        Some(ImageFormat::Jpeg) => load_ldr(path, file, "JPEG"),
        other => Err(ImageError::Unsupported {
            path: path.to_owned(),
            message: match other {
                Some(f) => format!("unsupported image format {f:?} (PNG, JPEG, EXR or .hdr)"),
                None => "not a recognised image file (PNG, JPEG, EXR or .hdr)".to_owned(),
            },
        }),
    }
}

/// Any supported file as linear floats, LDR files decoded as sRGB (what `specula diff` compares).
pub fn load_linear(path: &Path) -> Result<Rgba32f, ImageError> {
    Ok(load(path)?.into_linear(ColorSpace::Srgb))
}

/// A decoder's message on one line (some end theirs with a newline).
pub(crate) fn flat(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn io_error(path: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> ImageError {
    let path = path.to_owned();
    move |err| ImageError::Io { path, action, err }
}

/// Decodes a PNG, JPEG or .hdr stream with the `image` crate, its size checked against
/// [`check_image_size`] from the header first (the crate's own allocation limit is set just
/// above what that allows, so the one rule decides). `path` names it in errors (for a glTF's
/// embedded image, the glTF file).
pub fn decode_with_image<R: std::io::BufRead + Seek>(
    path: &Path,
    reader: R,
    format: &'static str,
) -> Result<image::DynamicImage, ImageError> {
    let decode_error = |e: image::ImageError| ImageError::Decode {
        path: path.to_owned(),
        format,
        message: flat(&e.to_string()),
    };
    let mut reader = image::ImageReader::new(reader)
        .with_guessed_format()
        .map_err(io_error(path, "read"))?;
    // The size rule first (so it, not the crate's limit, words the error), then the crate's
    // allocation limit, set just above what the rule allows.
    reader.no_limits();
    let mut decoder = reader.into_decoder().map_err(decode_error)?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    check_image_size(w.into(), h.into()).map_err(|message| ImageError::Invalid {
        path: path.to_owned(),
        message,
    })?;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_IMAGE_PIXELS * 16 + (64 << 20));
    image::ImageDecoder::set_limits(&mut decoder, limits).map_err(decode_error)?;
    image::DynamicImage::from_decoder(decoder).map_err(decode_error)
}

/// PNG or JPEG as stored 8-bit RGBA (16-bit rounded, fewer channels expanded).
fn load_ldr(path: &Path, file: File, format: &'static str) -> Result<LoadedImage, ImageError> {
    let img = decode_with_image(path, BufReader::new(file), format)?.into_rgba8();
    let (width, height) = img.dimensions();
    let pixels = img.pixels().map(|p| p.0).collect();
    Ok(LoadedImage::Ldr(Rgba8 {
        width,
        height,
        pixels,
    }))
}

/// Every part's data window against [`check_image_size`], and all their samples together
/// against [`MAX_EXR_SAMPLE_BYTES`], from the headers alone.
pub(crate) fn check_exr_headers(path: &Path, meta: &exr::meta::MetaData) -> Result<(), ImageError> {
    let invalid = |message: String| ImageError::Invalid {
        path: path.to_owned(),
        message,
    };
    let mut bytes: u64 = 0;
    for (i, h) in meta.headers.iter().enumerate() {
        let (w, hgt) = (h.layer_size.0 as u64, h.layer_size.1 as u64);
        check_image_size(w, hgt).map_err(|m| invalid(format!("EXR part {i}: {m}")))?;
        // Counted as 4 bytes a sample (f32 and u32; f16 is smaller, and the copy to RGBA
        // f32 that follows is not counted).
        let channels = h.channels.list.len() as u64;
        bytes = bytes.saturating_add(w * hgt * channels * 4);
    }
    if bytes > MAX_EXR_SAMPLE_BYTES {
        return Err(invalid(format!(
            "EXR channels hold {bytes} bytes of samples, over the {MAX_EXR_SAMPLE_BYTES}-byte limit"
        )));
    }
    Ok(())
}

/// The first layer with colour (R, G, B) or luminance (Y) channels, at its largest
/// resolution level (level 0 of a mip or rip map). The image is the layer's data window.
/// Missing R/G/B channels are 0 and a missing A is 1 (as OpenEXR's RgbaInputFile does);
/// a luminance-only layer gives grey.
fn load_exr(path: &Path, mut file: File) -> Result<Rgba32f, ImageError> {
    use exr::prelude::{read, ReadChannels, ReadLayers};

    let decode_error = |e: exr::error::Error| ImageError::Decode {
        path: path.to_owned(),
        format: "EXR",
        message: flat(&e.to_string()),
    };
    let meta = exr::meta::MetaData::read_from_buffered(BufReader::new(&file), false)
        .map_err(decode_error)?;
    check_exr_headers(path, &meta)?;
    file.rewind().map_err(io_error(path, "read"))?;
    // The exr crate asserts on some inconsistent files instead of returning an error.
    let image = crate::panic_guard::catch(|| {
        read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(BufReader::new(file))
    })
    .map_err(|why| ImageError::Decode {
        path: path.to_owned(),
        format: "EXR",
        message: flat(&format!("inconsistent file ({why})")),
    })?
    .map_err(decode_error)?;

    for layer in &image.layer_data {
        let channels = &layer.channel_data.list;
        // Channels may carry a layer prefix ("diffuse.R"); try unprefixed names first.
        let mut prefixes = vec![String::new()];
        for c in channels {
            let name = c.name.to_string();
            let prefix = name.rfind('.').map_or("", |i| &name[..=i]).to_owned();
            if !prefixes.contains(&prefix) {
                prefixes.push(prefix);
            }
        }
        for prefix in &prefixes {
            let find = |n: &str| {
                let full = format!("{prefix}{n}");
                channels.iter().find(|c| c.name.eq(&full))
            };
            let [r, g, b, a, y] = ["R", "G", "B", "A", "Y"].map(find);
            if r.is_none() && g.is_none() && b.is_none() && y.is_none() {
                continue;
            }
            if r.is_none() && (find("RY").is_some() || find("BY").is_some()) {
                return Err(ImageError::Unsupported {
                    path: path.to_owned(),
                    message: "luminance/chroma EXR (RY, BY channels) is not supported".to_owned(),
                });
            }
            let (width, height) = (layer.size.0, layer.size.1);
            let mut pixels = vec![[0.0, 0.0, 0.0, 1.0]; width * height];
            let mut put = |channel: Option<&exr::image::AnyChannel<exr::image::FlatSamples>>,
                           slots: &[usize]|
             -> Result<(), ImageError> {
                let Some(channel) = channel else {
                    return Ok(());
                };
                if channel.sample_data.len() != pixels.len() {
                    return Err(ImageError::Unsupported {
                        path: path.to_owned(),
                        message: format!("subsampled channel {} is not supported", channel.name),
                    });
                }
                for (pixel, v) in pixels.iter_mut().zip(channel.sample_data.values_as_f32()) {
                    for &slot in slots {
                        pixel[slot] = v;
                    }
                }
                Ok(())
            };
            if r.is_some() || g.is_some() || b.is_some() {
                put(r, &[0])?;
                put(g, &[1])?;
                put(b, &[2])?;
            } else {
                put(y, &[0, 1, 2])?;
            }
            put(a, &[3])?;
            return Ok(Rgba32f {
                width: width as u32,
                height: height as u32,
                pixels,
            });
        }
    }
    Err(ImageError::Invalid {
        path: path.to_owned(),
        message: "EXR has no layer with R, G, B or Y channels".to_owned(),
    })
}

/// The projection declared by an EXR file's `envmap` attribute (first part), or None
/// when the attribute is absent or the file cannot be read as EXR.
pub fn exr_env_kind(path: &Path) -> Option<EnvKind> {
    let (file, _) = open_input(path).ok()?;
    let meta = exr::meta::MetaData::read_from_buffered(BufReader::new(file), false).ok()?;
    let kind = meta.headers.first()?.own_attributes.environment_map?;
    Some(match kind {
        exr::meta::attribute::EnvironmentMap::LatitudeLongitude => EnvKind::LatLong,
        exr::meta::attribute::EnvironmentMap::Cube => EnvKind::Cube,
    })
}

// ---------------------------------------------------------------------------
// Saving

/// Writes linear `img` as an 8-bit sRGB PNG: colour through the exact sRGB curve,
/// alpha as linear * 255; both clamped to [0, 1] and rounded, NaN -> 0.
pub fn save_png_srgb(path: &Path, img: &Rgba32f) -> Result<(), ImageError> {
    save_png_srgb_with(path, img, None)
}

fn save_png_srgb_with(
    path: &Path,
    img: &Rgba32f,
    prov: Option<&Provenance>,
) -> Result<(), ImageError> {
    check_size(path, img.width, img.height, img.pixels.len())?;
    save_png8_with(path, &img.to_srgb8(), prov)
}

/// Writes the stored 8-bit values as they are, as an RGBA PNG.
pub fn save_png8(path: &Path, img: &Rgba8) -> Result<(), ImageError> {
    save_png8_with(path, img, None)
}

/// As [`save_png8`], with the provenance as text chunks before the image data.
pub fn save_png8_with(
    path: &Path,
    img: &Rgba8,
    prov: Option<&Provenance>,
) -> Result<(), ImageError> {
    check_size(path, img.width, img.height, img.pixels.len())?;
    let w = img.width as usize;
    save_png_rows(path, img.width, img.height, prov, |y, row| {
        let y = y as usize;
        row.extend_from_slice(img.pixels[y * w..(y + 1) * w].as_flattened());
        Ok(())
    })
}

/// Writes an 8-bit RGBA PNG whose rows `row(y, buf)` appends (4 bytes a pixel) to an empty
/// `buf`, one at a time, top to bottom: a large image needs no second copy of itself, only
/// a row. An error of `row` ends the write (nothing is left at `path`).
pub fn save_png_rows(
    path: &Path,
    width: u32,
    height: u32,
    prov: Option<&Provenance>,
    mut row: impl FnMut(u32, &mut Vec<u8>) -> Result<(), String>,
) -> Result<(), ImageError> {
    check_size(path, width, height, width as usize * height as usize)?;
    write_atomic(path, "PNG", |w| {
        let mut enc = png::Encoder::new(w, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let text = |e: png::EncodingError| e.to_string();
        if let Some(p) = prov {
            for (k, v) in p.png_chunks() {
                // tEXt is Latin-1; anything else (a device name in UTF-8) goes in iTXt.
                if v.chars().all(|c| (c as u32) < 256 && c != '\0') {
                    enc.add_text_chunk(k, v).map_err(text)?;
                } else {
                    enc.add_itxt_chunk(k, v).map_err(text)?;
                }
            }
        }
        let mut writer = enc.write_header().map_err(text)?;
        let mut stream = writer.stream_writer().map_err(text)?;
        let mut buf = Vec::with_capacity(width as usize * 4);
        for y in 0..height {
            buf.clear();
            row(y, &mut buf)?;
            if buf.len() != width as usize * 4 {
                return Err(format!(
                    "row {y} has {} bytes, not {}",
                    buf.len(),
                    width * 4
                ));
            }
            stream.write_all(&buf).map_err(|e| e.to_string())?;
        }
        stream.finish().map_err(text)?;
        writer.finish().map_err(text)
    })
}

/// Writes linear f32 RGBA as OpenEXR (ZIP, scan lines); values, NaN and Inf included, are kept bit for bit.
pub fn save_exr(path: &Path, img: &Rgba32f) -> Result<(), ImageError> {
    save_exr_with(path, img, None)
}

/// As [`save_exr`], with the provenance as header attributes.
pub fn save_exr_with(
    path: &Path,
    img: &Rgba32f,
    prov: Option<&Provenance>,
) -> Result<(), ImageError> {
    check_size(path, img.width, img.height, img.pixels.len())?;
    let w = img.width as usize;
    save_exr_rows(path, img.width, img.height, prov, |y, row| {
        let y = y as usize;
        row.extend_from_slice(&img.pixels[y * w..(y + 1) * w]);
        Ok(())
    })
}

/// Writes linear f32 RGBA as OpenEXR (ZIP, scan lines) whose rows `row(y, buf)` appends to
/// an empty `buf`, one at a time, top to bottom, as the blocks are made (compressed in
/// parallel, a few blocks at a time): a large image needs no float copy of itself. The bytes
/// are those the exr crate writes from a whole image. An error of `row` ends the write.
pub fn save_exr_rows(
    path: &Path,
    width: u32,
    height: u32,
    prov: Option<&Provenance>,
    mut row: impl FnMut(u32, &mut Vec<[f32; 4]>) -> Result<(), String>,
) -> Result<(), ImageError> {
    use exr::block::writer::ChunksWriter as _;
    use exr::prelude::{Encoding, Image, SpecificChannels, Vec2, WritableImage};

    check_size(path, width, height, width as usize * height as usize)?;
    // The headers the crate makes for such an image (its pixels are never asked for).
    let channels = SpecificChannels::rgba(|_: Vec2<usize>| (0.0f32, 0.0f32, 0.0f32, 0.0f32));
    let size = (width as usize, height as usize);
    let mut image = Image::from_encoded_channels(size, Encoding::SMALL_LOSSLESS, channels);
    if let Some(p) = prov {
        p.set_exr_attributes(&mut image.layer_data.attributes);
    }
    let headers = image.write().infer_meta_data();
    // Where each of R, G, B, A goes among the header's (sorted) channels.
    let order: Vec<usize> = headers[0]
        .channels
        .list
        .iter()
        .map(|c| match c.name.to_string().as_str() {
            "R" => 0,
            "G" => 1,
            "B" => 2,
            _ => 3,
        })
        .collect();
    write_atomic(path, "EXR", |w| {
        let mut failed = None;
        let mut line = Vec::with_capacity(width as usize);
        let written = exr::block::write(w, headers, true, |meta, chunks| {
            // Each block: its lines one after another, each line its channels one after
            // another, samples in native byte order (as the crate lays out what it encodes).
            let blocks = meta.collect_ordered_block_data(|block| {
                let (x, y0) = (block.pixel_position.0, block.pixel_position.1);
                let (bw, bh) = (block.pixel_size.0, block.pixel_size.1);
                let mut bytes = Vec::with_capacity(bw * bh * 16);
                for y in y0..y0 + bh {
                    line.clear();
                    if failed.is_none() {
                        if let Err(e) = row(y as u32, &mut line) {
                            failed = Some(e);
                        } else if line.len() != width as usize {
                            failed =
                                Some(format!("row {y} has {} pixels, not {width}", line.len()));
                        }
                    }
                    if failed.is_some() {
                        // A block of the wrong size ends the write; the error is ours.
                        return Vec::new();
                    }
                    for &c in &order {
                        for p in &line[x..x + bw] {
                            bytes.extend_from_slice(&p[c].to_ne_bytes());
                        }
                    }
                }
                bytes
            });
            // As the crate's own writer does (the progress is not reported).
            chunks
                .on_progress(|_| {})
                .compress_all_blocks_parallel(&meta, blocks)
        });
        match (failed, written) {
            (Some(e), _) => Err(e),
            (None, r) => r.map_err(|e| e.to_string()),
        }
    })
}

/// Saves by extension: `.png` (sRGB 8-bit) or `.exr` (linear float), case-insensitive.
pub fn save(path: &Path, img: &Rgba32f) -> Result<(), ImageError> {
    save_with(path, img, None)
}

/// As [`save`], with the provenance in the file (`crate::provenance`).
pub fn save_with(path: &Path, img: &Rgba32f, prov: Option<&Provenance>) -> Result<(), ImageError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => save_png_srgb_with(path, img, prov),
        Some("exr") => save_exr_with(path, img, prov),
        _ => Err(ImageError::Unsupported {
            path: path.to_owned(),
            message: "cannot save: unsupported extension (supported: .png, .exr)".to_owned(),
        }),
    }
}

fn check_size(path: &Path, width: u32, height: u32, len: usize) -> Result<(), ImageError> {
    if width == 0 || height == 0 || len != width as usize * height as usize {
        return Err(ImageError::Invalid {
            path: path.to_owned(),
            message: format!("cannot save a {width}x{height} image with {len} pixels"),
        });
    }
    Ok(())
}

/// Where a save of `path` writes first: `<dir>/.<name>.tmp-<pid>-<n>`, the name shortened
/// (at a byte, not a character: the name is only for the moment) so the whole stays within
/// 255 bytes. The same directory makes the rename atomic; the counter keeps two saves in one
/// process apart.
fn temp_path(path: &Path) -> Result<PathBuf, ImageError> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| ImageError::Invalid {
        path: path.to_owned(),
        message: "cannot save: not a file name".to_owned(),
    })?;
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let suffix = format!(".tmp-{}-{n}", std::process::id());
    let keep = 255usize.saturating_sub(1 + suffix.len());
    let bytes = name.as_bytes();
    let mut temp = b".".to_vec();
    temp.extend_from_slice(&bytes[..bytes.len().min(keep)]);
    temp.extend_from_slice(suffix.as_bytes());
    Ok(path.with_file_name(std::ffi::OsStr::from_bytes(&temp)))
}

/// Writes `bytes` (a report, JSON, Graphviz) to `path` atomically, like the images.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    write_atomic(path, "file", |w| {
        w.write_all(bytes).map_err(|e| e.to_string())
    })
}

/// How a save reaches `path` (module docs).
#[derive(Debug, PartialEq)]
enum Destination {
    /// A regular file or a new path (symbolic links resolved): temporary file, then rename.
    Replace(PathBuf),
    /// A FIFO or character device: opened and written as it is.
    Direct,
}

fn destination(path: &Path) -> Result<Destination, ImageError> {
    let refuse = |what: String| ImageError::Io {
        path: path.to_owned(),
        action: "write",
        err: std::io::Error::other(what),
    };
    let link = match fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Destination::Replace(path.to_owned()))
        }
        Err(e) => return Err(refuse(e.to_string())),
    };
    let is_link = link.file_type().is_symlink();
    let target = if is_link {
        fs::metadata(path).map_err(|e| refuse(describe_open_error(path, &e)))?
    } else {
        link
    };
    let t = target.file_type();
    if t.is_file() {
        if is_link {
            // Replace the link's target, not the link.
            let real = fs::canonicalize(path).map_err(|e| refuse(e.to_string()))?;
            Ok(Destination::Replace(real))
        } else {
            Ok(Destination::Replace(path.to_owned()))
        }
    } else if t.is_fifo() || t.is_char_device() {
        Ok(Destination::Direct)
    } else {
        Err(refuse(format!(
            "{}; refusing to write there",
            kind_problem(&t).unwrap_or_default()
        )))
    }
}

/// Opens a FIFO or device for writing without blocking (a FIFO nobody reads is an error,
/// not a hang), then makes the writes blocking again.
fn open_direct(path: &Path) -> std::io::Result<File> {
    use std::os::fd::AsRawFd;
    let file = fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ENXIO) => std::io::Error::other("FIFO has no reader"),
            _ => e,
        })?;
    let fd = file.as_raw_fd();
    // SAFETY: fcntl on a descriptor this function owns.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags >= 0 {
            libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
        }
    }
    Ok(file)
}

/// Runs `encode` into a temporary file beside `path` (beside its target, for a symbolic
/// link), then renames it over that; a FIFO or character device is written directly.
/// On any error the temporary file is removed and `path` is left as it was.
/// (No fsync: the point is that readers never see a partial file, not crash durability.)
fn write_atomic(
    path: &Path,
    format: &'static str,
    encode: impl FnOnce(&mut BufWriter<File>) -> Result<(), String>,
) -> Result<(), ImageError> {
    let encode_error = |message| ImageError::Encode {
        path: path.to_owned(),
        format,
        message,
    };
    let real = match destination(path)? {
        Destination::Direct => {
            let file = open_direct(path).map_err(io_error(path, "write"))?;
            let mut w = BufWriter::new(file);
            encode(&mut w).map_err(encode_error)?;
            return w.flush().map_err(io_error(path, "write"));
        }
        Destination::Replace(real) => real,
    };
    let temp = temp_path(&real)?;
    let guard = TempGuard::register(&temp);
    let file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp)
        .map_err(io_error(path, "write (create temporary file)"))?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        encode(&mut w).map_err(encode_error)?;
        w.flush().map_err(io_error(path, "write"))?;
        drop(w);
        fs::rename(&temp, &real).map_err(io_error(path, "write (rename temporary file)"))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temp);
    }
    drop(guard);
    result
}

// ---------------------------------------------------------------------------
// Temporary files and signals

/// Temporary files being written, for the signal handler: each slot holds a leaked C string
/// (never freed, so a handler that read the pointer can always use it) or null.
static TEMPS: [AtomicPtr<libc::c_char>; 16] = [const { AtomicPtr::new(std::ptr::null_mut()) }; 16];

/// A registered temporary file; unregistered on drop (the file itself is the writer's).
struct TempGuard(Option<usize>);

impl TempGuard {
    fn register(path: &Path) -> TempGuard {
        let Ok(c) = CString::new(path.as_os_str().as_bytes()) else {
            return TempGuard(None);
        };
        let ptr = c.into_raw();
        for (i, slot) in TEMPS.iter().enumerate() {
            if slot
                .compare_exchange(
                    std::ptr::null_mut(),
                    ptr,
                    Ordering::SeqCst,
                    Ordering::SeqCst,
                )
                .is_ok()
            {
                return TempGuard(Some(i));
            }
        }
        // More than 16 saves at once: this one is not cleaned up on a signal.
        // SAFETY: `ptr` came from `into_raw` above and was not shared.
        drop(unsafe { CString::from_raw(ptr) });
        TempGuard(None)
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Some(i) = self.0 {
            // Leaked on purpose (see TEMPS).
            TEMPS[i].store(std::ptr::null_mut(), Ordering::SeqCst);
        }
    }
}

/// Child processes to end with this one (`check`'s cases), by pid; 0 is a free slot.
static CHILDREN: [std::sync::atomic::AtomicI32; 64] =
    [const { std::sync::atomic::AtomicI32::new(0) }; 64];

/// A registered child process: SIGINT, SIGTERM, SIGHUP or SIGQUIT to this process sends it
/// SIGKILL before this one dies (so no case keeps its device, or hangs without a timeout).
/// Unregistered on drop, once the child has been waited for.
pub struct ChildGuard(Option<usize>);

impl ChildGuard {
    pub fn register(pid: u32) -> ChildGuard {
        let pid = i32::try_from(pid).unwrap_or(0);
        if pid <= 0 {
            return ChildGuard(None);
        }
        for (i, slot) in CHILDREN.iter().enumerate() {
            if slot
                .compare_exchange(0, pid, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok()
            {
                return ChildGuard(Some(i));
            }
        }
        ChildGuard(None)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(i) = self.0 {
            CHILDREN[i].store(0, Ordering::SeqCst);
        }
    }
}

extern "C" fn on_signal(sig: libc::c_int) {
    for slot in &CHILDREN {
        let pid = slot.load(Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill is async-signal-safe.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
    for slot in &TEMPS {
        let p = slot.load(Ordering::SeqCst);
        if !p.is_null() {
            // SAFETY: unlink, signal and raise are async-signal-safe; `p` is a leaked,
            // NUL-terminated string.
            unsafe { libc::unlink(p) };
        }
    }
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
    }
}

/// On SIGINT, SIGTERM, SIGHUP, SIGQUIT and SIGXFSZ (a write past `ulimit -f`), remove the
/// temporary files of the saves under way and kill the registered children ([`ChildGuard`]),
/// then die of the signal as before. Call once, early in `main`.
pub fn remove_temporaries_on_signals() {
    for sig in [
        libc::SIGINT,
        libc::SIGTERM,
        libc::SIGHUP,
        libc::SIGQUIT,
        libc::SIGXFSZ,
    ] {
        // SAFETY: installs a handler that only calls async-signal-safe functions.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::ImageEncoder;

    /// A fresh empty directory for one test, removed by the caller.
    fn scratch_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("specula-image-io-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn srgb_round_trips_all_256_values() {
        for v in 0..=255u8 {
            let linear = srgb8_to_linear(v);
            assert_eq!(linear_to_srgb8(linear), v, "value {v}");
            let encoded = srgb_encode(srgb_decode(f32::from(v) / 255.0));
            assert!((encoded * 255.0 - f32::from(v)).abs() < 1e-3, "value {v}");
            assert!((srgb_decode(f32::from(v) / 255.0) - linear).abs() < 1e-6);
        }
        assert_eq!(srgb8_to_linear(0), 0.0);
        assert_eq!(srgb8_to_linear(255), 1.0);
    }

    #[test]
    fn srgb8_clamps_and_maps_nan_to_zero() {
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(-1.0), 0);
        assert_eq!(linear_to_srgb8(7.0), 255);
        assert_eq!(linear_to_srgb8(f32::INFINITY), 255);
        // Middle grey: 0.5 encoded is 0.7354 -> 187.5..., rounds to 188.
        assert_eq!(linear_to_srgb8(0.5), 188);
    }

    #[test]
    fn sanitize_replaces_nan_and_inf() {
        let mut img = Rgba32f {
            width: 4,
            height: 1,
            pixels: vec![
                [f32::NAN, 0.5, 0.0, 1.0],
                [f32::INFINITY, f32::NEG_INFINITY, 2.0, 1.0],
                [1.0, -3.0, 1e6, 1.0],
                [f32::NAN, f32::NAN, f32::NAN, f32::NAN],
            ],
        };
        assert_eq!(sanitize(&mut img), 3);
        assert_eq!(img.pixels[0], [0.0, 0.5, 0.0, 1.0]);
        assert_eq!(img.pixels[1], [65504.0, 0.0, 2.0, 1.0]);
        assert_eq!(img.pixels[2], [1.0, -3.0, 1e6, 1.0]);
        assert_eq!(img.pixels[3], [0.0; 4]);
        assert_eq!(sanitize(&mut img), 0);
    }

    /// The row writer makes the file the exr crate makes from the whole image: several ZIP
    /// blocks of 16 lines, the last one short, NaN, infinities and -0 kept.
    #[test]
    fn exr_rows_write_the_bytes_of_the_crates_whole_image_writer() {
        use exr::prelude::{Encoding, Image, SpecificChannels, Vec2, WritableImage};
        let (w, h) = (37usize, 41usize);
        let img = Rgba32f {
            width: w as u32,
            height: h as u32,
            pixels: (0..w * h)
                .map(|i| {
                    let t = i as f32;
                    let odd = [f32::NAN, f32::INFINITY, -0.0, 1e-40][i % 4];
                    [t * 0.25, -t, odd, (t * 0.37).sin()]
                })
                .collect(),
        };
        let dir = scratch_dir("exr-rows");
        save_exr(&dir.join("rows.exr"), &img).unwrap();
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let [r, g, b, a] = img.pixels[y * w + x];
            (r, g, b, a)
        });
        Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_file(dir.join("whole.exr"))
            .unwrap();
        let rows = fs::read(dir.join("rows.exr")).unwrap();
        assert!(rows == fs::read(dir.join("whole.exr")).unwrap());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png8_round_trip_is_exact() {
        let dir = scratch_dir("png8");
        let path = dir.join("a.png");
        let img = Rgba8 {
            width: 7,
            height: 3,
            pixels: (0..21u8)
                .map(|i| [i * 12, 255 - i, i.wrapping_mul(37), 255 - i * 5])
                .collect(),
        };
        save_png8(&path, &img).unwrap();
        assert_eq!(load(&path).unwrap(), LoadedImage::Ldr(img));
        assert_eq!(entries(&dir), ["a.png"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_srgb_save_encodes_and_load_linear_decodes() {
        let dir = scratch_dir("pngsrgb");
        let path = dir.join("b.PNG");
        let img = Rgba32f {
            width: 2,
            height: 2,
            pixels: vec![
                [0.5, 0.0, 1.0, 1.0],
                [f32::NAN, 2.0, -1.0, 0.5],
                [srgb8_to_linear(10), srgb8_to_linear(200), 0.2, 0.0],
                [0.001, 0.01, 0.1, 1.0],
            ],
        };
        save(&path, &img).unwrap();
        let LoadedImage::Ldr(stored) = load(&path).unwrap() else {
            panic!("PNG must load as LDR")
        };
        assert_eq!(stored, img.to_srgb8());
        assert_eq!(stored.pixels[0], [188, 0, 255, 255]);
        assert_eq!(stored.pixels[1], [0, 255, 0, 128]);
        assert_eq!(stored.pixels[2][..2], [10, 200]);
        let linear = load_linear(&path).unwrap();
        assert_eq!(linear.pixels[2][0], srgb8_to_linear(10));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = scratch_dir("exr");
        let path = dir.join("c.exr");
        let img = Rgba32f {
            width: 3,
            height: 2,
            pixels: vec![
                [0.0, -0.0, 1.0, 1.0],
                [-2.5, 1e-30, 123_456.79, 0.25],
                [f32::MAX, f32::MIN, f32::MIN_POSITIVE, -1.0],
                [f32::INFINITY, f32::NEG_INFINITY, 0.1, 0.3],
                [1.0 / 3.0, 65504.0, 1e20, 0.0],
                [0.5, 0.5, 0.5, 0.5],
            ],
        };
        save(&path, &img).unwrap();
        let LoadedImage::Hdr(back) = load(&path).unwrap() else {
            panic!("EXR must load as HDR")
        };
        assert_eq!(back, img);
        // NaN kept too (compared by bits since NaN != NaN).
        let mut nan = Rgba32f::filled(1, 1, [f32::NAN, 1.0, 2.0, 3.0]);
        save_exr(&path, &nan).unwrap();
        let back = load_linear(&path).unwrap();
        assert!(back.pixels[0][0].is_nan());
        assert_eq!(sanitize(&mut nan), 1);
        assert_eq!(exr_env_kind(&path), None);
        assert_eq!(entries(&dir), ["c.exr"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error_and_leaves_nothing() {
        let dir = scratch_dir("nodir");
        let path = dir.join("missing").join("out.png");
        let img = Rgba32f::filled(2, 2, [0.5; 4]);
        for result in [save(&path, &img), save(&path.with_extension("exr"), &img)] {
            let err = result.unwrap_err().to_string();
            assert!(err.contains("missing/out."), "{err}");
            assert!(!err.contains('\n'), "{err}");
        }
        assert!(entries(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_keeps_previous_file_and_removes_temp() {
        let dir = scratch_dir("failed");
        let path = dir.join("keep.png");
        fs::write(&path, b"previous").unwrap();
        // Fails half-way through the data.
        let err = write_atomic(&path, "PNG", |w| {
            w.write_all(&[0u8; 100_000]).unwrap();
            Err("disk on fire".to_owned())
        })
        .unwrap_err();
        assert!(err
            .to_string()
            .contains("keep.png: cannot encode PNG: disk on fire"));
        // Fails before writing: wrong pixel count.
        let bad = Rgba32f {
            width: 3,
            height: 3,
            pixels: vec![[0.0; 4]; 2],
        };
        assert!(save(&path, &bad).is_err());
        // Fails at the rename: the target is a non-empty directory.
        let blocked = dir.join("blocked.exr");
        fs::create_dir(&blocked).unwrap();
        fs::write(blocked.join("x"), b"x").unwrap();
        assert!(save(&blocked, &Rgba32f::filled(1, 1, [1.0; 4])).is_err());
        assert_eq!(fs::read(&path).unwrap(), b"previous");
        assert_eq!(entries(&dir), ["blocked.exr", "keep.png"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn save_rejects_unknown_extension() {
        let err = save(Path::new("/tmp/x.tiff"), &Rgba32f::filled(1, 1, [0.0; 4])).unwrap_err();
        assert_eq!(
            err.to_string(),
            "/tmp/x.tiff: cannot save: unsupported extension (supported: .png, .exr)"
        );
    }

    #[test]
    fn load_errors_name_the_file() {
        let dir = scratch_dir("loaderr");
        let missing = dir.join("nope.png");
        let err = load(&missing).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{}: cannot read", missing.display())),
            "{err}"
        );
        let text = dir.join("notes.txt");
        fs::write(&text, b"hello, not an image").unwrap();
        let err = load(&text).unwrap_err().to_string();
        assert!(
            err.contains("notes.txt: not a recognised image file"),
            "{err}"
        );
        let broken = dir.join("broken.png");
        fs::write(&broken, b"\x89PNG\r\n\x1a\n truncated").unwrap();
        let err = load(&broken).unwrap_err().to_string();
        assert!(err.contains("broken.png: cannot decode PNG"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn other_ldr_and_hdr_formats_load() {
        let dir = scratch_dir("formats");
        // 16-bit grey PNG -> RGBA8, rounded.
        let grey16 = dir.join("grey16.png");
        let values: [u16; 2] = [0x8080, 0xffff];
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
        let file = BufWriter::new(File::create(&grey16).unwrap());
        image::codecs::png::PngEncoder::new(file)
            .write_image(&bytes, 2, 1, image::ExtendedColorType::L16)
            .unwrap();
        let LoadedImage::Ldr(img) = load(&grey16).unwrap() else {
            panic!()
        };
        assert_eq!(img.pixels, [[128, 128, 128, 255], [255, 255, 255, 255]]);

        // JPEG, a flat colour: the stored values come back within JPEG's loss.
        let jpeg = dir.join("flat.jpg");
        let file = BufWriter::new(File::create(&jpeg).unwrap());
        image::codecs::jpeg::JpegEncoder::new_with_quality(file, 95)
            .write_image(
                &[200u8, 100, 50].repeat(64),
                8,
                8,
                image::ExtendedColorType::Rgb8,
            )
            .unwrap();
        let LoadedImage::Ldr(img) = load(&jpeg).unwrap() else {
            panic!()
        };
        assert_eq!((img.width, img.height), (8, 8));
        for p in &img.pixels {
            assert!(p[0].abs_diff(200) <= 3 && p[1].abs_diff(100) <= 3 && p[2].abs_diff(50) <= 3);
            assert_eq!(p[3], 255);
        }

        // Radiance .hdr: linear, values above 1 kept (RGBE is lossy: ~1%).
        let hdr = dir.join("sky.hdr");
        let file = BufWriter::new(File::create(&hdr).unwrap());
        // (One shared exponent per pixel, so keep the channels within a factor of 4.)
        let rgb = [image::Rgb([1000.0f32, 500.0, 300.0]); 4];
        image::codecs::hdr::HdrEncoder::new(file)
            .encode(&rgb, 2, 2)
            .unwrap();
        let LoadedImage::Hdr(img) = load(&hdr).unwrap() else {
            panic!()
        };
        assert_eq!((img.width, img.height), (2, 2));
        let p = img.pixels[3];
        for (v, want) in p.iter().zip([1000.0, 500.0, 300.0]) {
            assert!((v / want - 1.0).abs() < 0.01, "{p:?}");
        }
        assert_eq!(p[3], 1.0);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Ripmapped, RLE-compressed, tiled, luminance-only (no A): level 0 comes back as grey, A = 1.
    #[test]
    fn exr_ripmap_luminance_loads_level_zero() {
        use exr::math::RoundingMode;
        use exr::prelude::*;

        let dir = scratch_dir("ripmap");
        let path = dir.join("y.exr");
        let size = Vec2(9, 5);
        let round = RoundingMode::Down;
        let maps = exr::meta::rip_map_levels(round, size)
            .map(|(index, level)| {
                // Level 0 is a ramp; every smaller level is 9, so a wrong level shows.
                let v = |i: usize| if index == Vec2(0, 0) { i as f32 } else { 9.0 };
                FlatSamples::F16((0..level.area()).map(|i| f16::from_f32(v(i))).collect())
            })
            .collect();
        let level_count = Vec2(
            exr::meta::compute_level_count(round, size.0),
            exr::meta::compute_level_count(round, size.1),
        );
        let levels = Levels::Rip {
            rounding_mode: round,
            level_data: RipMaps {
                map_data: maps,
                level_count,
            },
        };
        let encoding = Encoding {
            compression: Compression::RLE,
            blocks: Blocks::Tiles(Vec2(4, 4)),
            line_order: LineOrder::Increasing,
        };
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new("Y", levels)]));
        Image::from_encoded_channels(size, encoding, channels)
            .write()
            .to_file(&path)
            .unwrap();
        let img = load_linear(&path).unwrap();
        assert_eq!((img.width, img.height), (9, 5));
        for (i, p) in img.pixels.iter().enumerate() {
            assert_eq!(*p, [i as f32, i as f32, i as f32, 1.0]);
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Prefixed channel names, f32 and u32 channels, a missing B: R, G and A found, B = 0.
    #[test]
    fn exr_prefixed_channels_load() {
        use exr::prelude::*;

        let dir = scratch_dir("prefixed");
        let path = dir.join("p.exr");
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            AnyChannel::new("id", FlatSamples::U32(vec![7; 6])),
            AnyChannel::new("diffuse.R", FlatSamples::F32(vec![-1.5; 6])),
            AnyChannel::new("diffuse.G", FlatSamples::F32(vec![2.0; 6])),
            AnyChannel::new("diffuse.A", FlatSamples::F16(vec![f16::from_f32(0.5); 6])),
        ]));
        Image::from_channels((3, 2), channels)
            .write()
            .to_file(&path)
            .unwrap();
        let img = load_linear(&path).unwrap();
        assert_eq!(img, Rgba32f::filled(3, 2, [-1.5, 2.0, 0.0, 0.5]));
        fs::remove_dir_all(&dir).unwrap();
    }

    fn data_dir() -> PathBuf {
        std::env::var_os("SPECULA_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
    }

    /// Every EXR in the OpenEXR sample folder loads at level 0 with the size its header gives.
    #[test]
    fn openexr_samples_load() {
        let dir = data_dir().join("openexr-images");
        let Ok(read_dir) = fs::read_dir(&dir) else {
            println!("skipped: {} is absent (set SPECULA_DATA)", dir.display());
            return;
        };
        let mut paths: Vec<PathBuf> = read_dir
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")))
            .collect();
        paths.sort();
        assert!(!paths.is_empty(), "no EXR files in {}", dir.display());
        let expected = [
            ("BrightRings.exr", (800, 800), None),
            ("BrightRingsNanInf.exr", (800, 800), None),
            ("ColorCodedLevels.exr", (512, 512), None),
            ("MirrorPattern.exr", (512, 512), None),
            ("OrientationCube.exr", (512, 3072), Some(EnvKind::Cube)),
            (
                "OrientationLatLong.exr",
                (1024, 512),
                Some(EnvKind::LatLong),
            ),
            ("PeriodicPattern.exr", (517, 517), None),
            ("WavyLinesCube.exr", (256, 1536), Some(EnvKind::Cube)),
            ("WavyLinesLatLong.exr", (1024, 512), Some(EnvKind::LatLong)),
            ("WavyLinesSphere.exr", (480, 480), None),
        ];
        for path in &paths {
            let name = path.file_name().unwrap().to_string_lossy();
            let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
            let header = &meta.headers[0];
            let channels: Vec<String> = header
                .channels
                .list
                .iter()
                .map(|c| format!("{}:{:?}", c.name, c.sample_type))
                .collect();
            let img = match load(path) {
                Ok(LoadedImage::Hdr(img)) => img,
                other => panic!("{name}: {other:?}"),
            };
            let non_finite = img
                .pixels
                .iter()
                .flatten()
                .filter(|v| !v.is_finite())
                .count();
            let max = img
                .pixels
                .iter()
                .flat_map(|p| &p[..3])
                .filter(|v| v.is_finite())
                .fold(0.0f32, |m, &v| m.max(v));
            let env = exr_env_kind(path);
            println!(
                "{name}: {}x{} [{}] {:?} {:?} envmap={env:?} max={max} non-finite={non_finite}",
                img.width,
                img.height,
                channels.join(" "),
                header.compression,
                header.blocks,
            );
            assert_eq!(img.pixels.len(), (img.width * img.height) as usize);
            assert_eq!(
                (img.width as usize, img.height as usize),
                (header.layer_size.0, header.layer_size.1)
            );
            if let Some((_, size, kind)) = expected.iter().find(|e| e.0 == name) {
                assert_eq!((img.width, img.height), *size, "{name}");
                assert_eq!(env, *kind, "{name}");
            }
            match &*name {
                "BrightRingsNanInf.exr" => assert!(non_finite > 0, "NaN/Inf must survive loading"),
                "BrightRings.exr" => {
                    assert_eq!(non_finite, 0);
                    assert!(max > 1000.0, "max {max}");
                }
                _ => assert_eq!(non_finite, 0, "{name}"),
            }
        }
    }
}
