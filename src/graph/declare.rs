//! What a frame declares: images, passes and how each pass uses each image.
//! Plain data, no Vulkan handles; [`crate::graph::compile`] turns it into a plan.

use ash::vk;

use crate::graph::access::Access;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ImageId(pub u32);

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PassId(pub u32);

/// Mip levels and array layers; the aspect follows from the image's format
/// (depth formats: DEPTH, else COLOR).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Subresource {
    pub base_mip: u32,
    pub mip_count: u32,
    pub base_layer: u32,
    pub layer_count: u32,
}

impl Subresource {
    /// One mip level of layer 0.
    pub fn mip(level: u32) -> Self {
        Self::mip_layer(level, 0)
    }

    /// One mip level of one layer (a cube face).
    pub fn mip_layer(level: u32, layer: u32) -> Self {
        Subresource {
            base_mip: level,
            mip_count: 1,
            base_layer: layer,
            layer_count: 1,
        }
    }

    /// Every mip level and layer of the image.
    pub fn all(desc: &ImageDesc) -> Self {
        Subresource {
            base_mip: 0,
            mip_count: desc.mip_levels,
            base_layer: 0,
            layer_count: desc.layers,
        }
    }

    pub fn to_vk(&self, aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: aspect,
            base_mip_level: self.base_mip,
            level_count: self.mip_count,
            base_array_layer: self.base_layer,
            layer_count: self.layer_count,
        }
    }

    /// One past the last mip level.
    pub fn mip_end(&self) -> u32 {
        self.base_mip.saturating_add(self.mip_count)
    }

    /// One past the last layer.
    pub fn layer_end(&self) -> u32 {
        self.base_layer.saturating_add(self.layer_count)
    }

    pub fn contains(&self, mip: u32, layer: u32) -> bool {
        (self.base_mip..self.mip_end()).contains(&mip)
            && (self.base_layer..self.layer_end()).contains(&layer)
    }

    pub fn overlaps(&self, other: &Subresource) -> bool {
        self.base_mip < other.mip_end()
            && other.base_mip < self.mip_end()
            && self.base_layer < other.layer_end()
            && other.base_layer < self.layer_end()
    }
}

/// Who owns an image's memory and what its contents are across frames.
#[derive(Clone, Debug, PartialEq)]
pub enum Lifetime {
    /// Made by the graph; contents undefined at first use.
    Transient,
    /// Persistent. `initial: None` means contents undefined (UNDEFINED layout) at the start;
    /// `final_access` is the state it must be left in after the frame.
    Imported {
        initial: Option<Access>,
        final_access: Option<Access>,
    },
}

#[derive(Clone, Debug)]
pub struct ImageDesc {
    pub name: String,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub mip_levels: u32,
    pub layers: u32,
    pub cube: bool,
    pub lifetime: Lifetime,
    /// An imported image the caller supplies at each run (a swapchain image, or one kept
    /// across frames of different graphs): the executor allocates none and takes its handle
    /// from the run's bindings.
    pub external: bool,
}

impl ImageDesc {
    /// A single-level, single-layer transient image.
    pub fn transient(name: impl Into<String>, format: vk::Format, width: u32, height: u32) -> Self {
        ImageDesc {
            name: name.into(),
            format,
            width,
            height,
            mip_levels: 1,
            layers: 1,
            cube: false,
            lifetime: Lifetime::Transient,
            external: false,
        }
    }

    /// A single-level, single-layer persistent image.
    pub fn imported(
        name: impl Into<String>,
        format: vk::Format,
        width: u32,
        height: u32,
        initial: Option<Access>,
        final_access: Option<Access>,
    ) -> Self {
        ImageDesc {
            lifetime: Lifetime::Imported {
                initial,
                final_access,
            },
            ..Self::transient(name, format, width, height)
        }
    }

    /// Mark an imported image [`ImageDesc::external`].
    pub fn external(mut self) -> Self {
        self.external = true;
        self
    }

    pub fn with_mips(mut self, mip_levels: u32) -> Self {
        self.mip_levels = mip_levels;
        self
    }

    /// The full chain down to 1x1.
    pub fn with_full_mips(self) -> Self {
        let n = mip_count(self.width, self.height);
        self.with_mips(n)
    }

    pub fn with_layers(mut self, layers: u32) -> Self {
        self.layers = layers;
        self
    }

    /// A cube map: six layers, +X, -X, +Y, -Y, +Z, -Z.
    pub fn cube(mut self) -> Self {
        self.cube = true;
        self.layers = 6;
        self
    }

    pub fn aspect(&self) -> vk::ImageAspectFlags {
        if is_depth_format(self.format) {
            vk::ImageAspectFlags::DEPTH
        } else {
            vk::ImageAspectFlags::COLOR
        }
    }

    /// Bytes of texel data over all levels and layers (0 for a format `compile` rejects).
    pub fn bytes(&self) -> u64 {
        let texel = u64::from(format_texel_bytes(self.format).unwrap_or(0));
        let (bw, bh, _) = format_block(self.format).unwrap_or((1, 1, 0));
        let texels: u64 = (0..self.mip_levels)
            .map(|level| {
                let (w, h) = mip_extent(self.width, self.height, level);
                u64::from(w.div_ceil(bw)) * u64::from(h.div_ceil(bh))
            })
            .sum();
        texels * texel * u64::from(self.layers)
    }

    pub fn final_access(&self) -> Option<Access> {
        match self.lifetime {
            Lifetime::Imported { final_access, .. } => final_access,
            Lifetime::Transient => None,
        }
    }
}

/// Bytes per texel (per block of a block-compressed format) of the formats the renderer
/// uses; `None` for the rest.
pub fn format_texel_bytes(f: vk::Format) -> Option<u32> {
    use vk::Format as F;
    if let Some((_, _, bytes)) = format_block(f) {
        return Some(bytes);
    }
    Some(match f {
        F::R8G8B8A8_UNORM | F::R8G8B8A8_SRGB | F::B8G8R8A8_UNORM | F::B8G8R8A8_SRGB => 4,
        F::R16G16B16A16_SFLOAT | F::R16G16B16A16_UNORM | F::R32G32_SFLOAT => 8,
        F::R32G32B32A32_SFLOAT => 16,
        F::R16_SFLOAT | F::R16_UNORM | F::R8G8_UNORM => 2,
        F::R32_SFLOAT | F::R16G16_UNORM | F::R16G16_SFLOAT => 4,
        F::R8_UNORM => 1,
        F::D16_UNORM => 2,
        F::X8_D24_UNORM_PACK32 | F::D24_UNORM_S8_UINT | F::D32_SFLOAT => 4,
        _ => return None,
    })
}

/// ASTC block sizes in Vulkan's (and GL's) order; each has a UNORM and an SRGB format.
pub const ASTC_BLOCKS: [(u32, u32); 14] = [
    (4, 4),
    (5, 4),
    (5, 5),
    (6, 5),
    (6, 6),
    (8, 5),
    (8, 6),
    (8, 8),
    (10, 5),
    (10, 6),
    (10, 8),
    (10, 10),
    (12, 10),
    (12, 12),
];

/// (width, height, bytes) of a block of the block-compressed formats a KTX file may bring
/// (BC1-7, ETC2/EAC, ASTC); `None` for uncompressed and other formats.
pub fn format_block(f: vk::Format) -> Option<(u32, u32, u32)> {
    use vk::Format as F;
    let astc = i64::from(f.as_raw()) - i64::from(F::ASTC_4X4_UNORM_BLOCK.as_raw());
    if (0..28).contains(&astc) {
        let (w, h) = ASTC_BLOCKS[astc as usize / 2];
        return Some((w, h, 16));
    }
    Some(match f {
        F::BC1_RGB_UNORM_BLOCK
        | F::BC1_RGB_SRGB_BLOCK
        | F::BC1_RGBA_UNORM_BLOCK
        | F::BC1_RGBA_SRGB_BLOCK
        | F::BC4_UNORM_BLOCK
        | F::BC4_SNORM_BLOCK
        | F::ETC2_R8G8B8_UNORM_BLOCK
        | F::ETC2_R8G8B8_SRGB_BLOCK
        | F::ETC2_R8G8B8A1_UNORM_BLOCK
        | F::ETC2_R8G8B8A1_SRGB_BLOCK
        | F::EAC_R11_UNORM_BLOCK
        | F::EAC_R11_SNORM_BLOCK => (4, 4, 8),
        F::BC2_UNORM_BLOCK
        | F::BC2_SRGB_BLOCK
        | F::BC3_UNORM_BLOCK
        | F::BC3_SRGB_BLOCK
        | F::BC5_UNORM_BLOCK
        | F::BC5_SNORM_BLOCK
        | F::BC6H_UFLOAT_BLOCK
        | F::BC6H_SFLOAT_BLOCK
        | F::BC7_UNORM_BLOCK
        | F::BC7_SRGB_BLOCK
        | F::ETC2_R8G8B8A8_UNORM_BLOCK
        | F::ETC2_R8G8B8A8_SRGB_BLOCK
        | F::EAC_R11G11_UNORM_BLOCK
        | F::EAC_R11G11_SNORM_BLOCK => (4, 4, 16),
        _ => return None,
    })
}

pub fn is_depth_format(f: vk::Format) -> bool {
    use vk::Format as F;
    matches!(
        f,
        F::D16_UNORM
            | F::X8_D24_UNORM_PACK32
            | F::D24_UNORM_S8_UINT
            | F::D32_SFLOAT
            | F::D16_UNORM_S8_UINT
            | F::D32_SFLOAT_S8_UINT
    )
}

/// Levels of the full chain down to 1x1: floor(log2(max(w, h))) + 1 (0 for an empty image).
pub fn mip_count(w: u32, h: u32) -> u32 {
    let m = w.max(h);
    if m == 0 {
        0
    } else {
        32 - m.leading_zeros()
    }
}

/// Size of a level: max(w >> level, 1) x max(h >> level, 1), so 5x3 -> 2x1 -> 1x1.
pub fn mip_extent(w: u32, h: u32, level: u32) -> (u32, u32) {
    let shift = |x: u32| x.checked_shr(level).unwrap_or(0).max(1);
    (shift(w), shift(h))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    /// Copies texels from the host into an image.
    Upload,
    Mirror,
    Mipgen,
    Shade,
    Accumulate,
    Resolve,
    Encode,
    Overlay,
    /// Weighted blended OIT: the accumulation and the composite.
    Oit,
    Output,
    /// Into a swapchain image, for the window.
    Present,
}

impl PassKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PassKind::Upload => "upload",
            PassKind::Mirror => "mirror",
            PassKind::Mipgen => "mipgen",
            PassKind::Shade => "shade",
            PassKind::Accumulate => "accumulate",
            PassKind::Resolve => "resolve",
            PassKind::Encode => "encode",
            PassKind::Overlay => "overlay",
            PassKind::Oit => "oit",
            PassKind::Output => "output",
            PassKind::Present => "present",
        }
    }
}

#[derive(Clone, Debug)]
pub struct ImageUse {
    pub image: ImageId,
    pub range: Subresource,
    pub access: Access,
    /// The pass clears or fully overwrites this range: old contents may be dropped
    /// (old layout UNDEFINED). Never inferred. Without it, a colour attachment is loaded.
    pub discard: bool,
}

impl ImageUse {
    /// Every subresource of `image`, read by fragment shaders.
    pub fn sampled(frame: &FrameDesc, image: ImageId) -> Self {
        ImageUse {
            image,
            range: Subresource::all(frame.image(image)),
            access: Access::FragmentSampled,
            discard: false,
        }
    }
}

/// A pass's declaration as the graph compiles it. Made by [`PassBuilder`] (whose reads and
/// writes return the handles the pass records with) or, in the graph's own tests and plain
/// descriptions, by the chained [`PassDesc::new`]; the private field keeps struct literals
/// inside the graph module.
// `#[non_exhaustive]` would stop struct literals in other crates only: the field below keeps
// them out of the rest of this one too.
#[allow(clippy::manual_non_exhaustive)]
#[derive(Clone, Debug)]
pub struct PassDesc {
    pub name: String,
    pub kind: PassKind,
    pub uses: Vec<ImageUse>,
    /// Has an effect outside the graph (readback to the host): never culled.
    pub root: bool,
    /// Declare-time condition: `Some(reason)` = culled with that reason.
    pub disabled: Option<String>,
    /// What it writes is a function of what it reads alone (an upload of the scene's
    /// assets, a mip chain, an environment conversion): where those do not change, it runs
    /// in the first frame only ([`crate::graph::steady_state`]).
    pub pure: bool,
    /// No struct literal outside `graph`: passes declare through [`PassBuilder`].
    pub(in crate::graph) _sealed: (),
}

impl PassDesc {
    pub fn new(name: impl Into<String>, kind: PassKind) -> Self {
        PassDesc {
            name: name.into(),
            kind,
            uses: Vec::new(),
            root: false,
            disabled: None,
            pure: false,
            _sealed: (),
        }
    }

    /// Reads `range` with a read-only access.
    pub fn read(self, image: ImageId, range: Subresource, access: Access) -> Self {
        debug_assert!(
            !access.info().write,
            "read() with the write access {access:?}"
        );
        self.with_use(image, range, access, false)
    }

    /// Writes `range`, keeping what the pass does not overwrite (blending, partial writes).
    /// A colour attachment kept this way is loaded (LOAD_OP_LOAD): it reads the old contents,
    /// so something must have written them.
    pub fn write(self, image: ImageId, range: Subresource, access: Access) -> Self {
        debug_assert!(
            access.info().write,
            "write() with the read access {access:?}"
        );
        self.with_use(image, range, access, false)
    }

    /// Clears or fully overwrites `range`: its old contents are dropped.
    pub fn discard_write(self, image: ImageId, range: Subresource, access: Access) -> Self {
        debug_assert!(
            access.info().write,
            "discard_write() with the read access {access:?}"
        );
        self.with_use(image, range, access, true)
    }

    pub fn root(mut self) -> Self {
        self.root = true;
        self
    }

    /// Mark the pass [`PassDesc::pure`].
    pub fn pure(mut self) -> Self {
        self.pure = true;
        self
    }

    pub fn disabled_because(mut self, reason: impl Into<String>) -> Self {
        self.disabled = Some(reason.into());
        self
    }

    fn with_use(
        mut self,
        image: ImageId,
        range: Subresource,
        access: Access,
        discard: bool,
    ) -> Self {
        self.uses.push(ImageUse {
            image,
            range,
            access,
            discard,
        });
        self
    }
}

/// What a [`Read`] handle lets a pass do: read the image (sample it, copy or blit from it,
/// test against it as a read-only depth attachment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Read {}

/// What a [`Write`] handle lets a pass do: write the image (as an attachment, a copy's or a
/// blit's destination), keeping or dropping its old contents as it was declared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Write {}

/// A handle of one declared use: the image, the subresources and the access the pass
/// declared, typed by whether it reads ([`Read`]) or writes ([`Write`]). Only
/// [`PassBuilder`] makes them; recording names images only through them
/// ([`crate::graph::execute::RecordCtx`]), and debug builds check each against the
/// recording pass's declaration.
pub struct ImageRef<A> {
    image: ImageId,
    range: Subresource,
    access: Access,
    discard: bool,
    kind: std::marker::PhantomData<fn() -> A>,
}

impl<A> Clone for ImageRef<A> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<A> Copy for ImageRef<A> {}

impl<A> std::fmt::Debug for ImageRef<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImageRef")
            .field("image", &self.image)
            .field("range", &self.range)
            .field("access", &self.access)
            .field("discard", &self.discard)
            .finish()
    }
}

impl<A> PartialEq for ImageRef<A> {
    fn eq(&self, o: &Self) -> bool {
        (self.image, self.range, self.access, self.discard)
            == (o.image, o.range, o.access, o.discard)
    }
}

impl<A> ImageRef<A> {
    fn new(u: &ImageUse) -> Self {
        ImageRef {
            image: u.image,
            range: u.range,
            access: u.access,
            discard: u.discard,
            kind: std::marker::PhantomData,
        }
    }

    pub fn image(&self) -> ImageId {
        self.image
    }

    pub fn range(&self) -> Subresource {
        self.range
    }

    pub fn access(&self) -> Access {
        self.access
    }

    /// The use drops the old contents (a write declared with [`PassBuilder::discard_write`]):
    /// a colour attachment need not be loaded.
    pub fn discards(&self) -> bool {
        self.discard
    }

    /// The declared use this handle stands for.
    pub fn to_use(&self) -> ImageUse {
        ImageUse {
            image: self.image,
            range: self.range,
            access: self.access,
            discard: self.discard,
        }
    }

    /// The same handle, untyped (a target that one pass reads and another writes).
    pub fn any(self) -> ImageRef<AnyAccess> {
        self.retype()
    }

    fn retype<B>(self) -> ImageRef<B> {
        ImageRef {
            image: self.image,
            range: self.range,
            access: self.access,
            discard: self.discard,
            kind: std::marker::PhantomData,
        }
    }
}

/// The read handles of a pass, found by image (a shading pass's textures, which its
/// materials name by image).
#[derive(Clone, Debug, Default)]
pub struct ReadSet(Vec<ImageRef<Read>>);

impl ReadSet {
    pub fn new(refs: Vec<ImageRef<Read>>) -> Self {
        ReadSet(refs)
    }

    /// The handle of `image`; an error where the pass declared no read of it.
    pub fn get(&self, image: ImageId) -> anyhow::Result<&ImageRef<Read>> {
        self.0
            .iter()
            .find(|r| r.image == image)
            .ok_or_else(|| anyhow::anyhow!("image {} is not among the pass's reads", image.0))
    }

    pub fn refs(&self) -> &[ImageRef<Read>] {
        &self.0
    }
}

/// A handle whose read or write the type does not say ([`ImageRef::any`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnyAccess {}

/// Declares one pass: each read or write returns the handle the pass records with.
///
/// ```
/// use specula::graph::{Access, FrameDesc, ImageDesc, PassBuilder, PassKind, Subresource};
/// let mut frame = FrameDesc::new();
/// let format = ash::vk::Format::R8G8B8A8_UNORM;
/// let a = frame.add_image(ImageDesc::transient("a", format, 4, 4));
/// let b = frame.add_image(ImageDesc::transient("b", format, 4, 4));
/// let mut p = PassBuilder::new(&frame, "copy", PassKind::Resolve);
/// let src = p.sampled(a);
/// let dst = p.discard_write(b, Subresource::mip(0), Access::ColorAttachmentWrite);
/// let declared = p.finish((src, dst));
/// assert_eq!(declared.pass().uses.len(), 2);
/// assert_eq!(declared.io.1.image(), b);
/// ```
pub struct PassBuilder<'a> {
    frame: &'a FrameDesc,
    desc: PassDesc,
}

/// A declared pass and the handles its declaration returned (what the pass records with).
pub struct Declared<Io> {
    pass: PassDesc,
    pub io: Io,
}

impl<Io> Declared<Io> {
    pub fn pass(&self) -> &PassDesc {
        &self.pass
    }

    pub fn into_parts(self) -> (PassDesc, Io) {
        (self.pass, self.io)
    }
}

impl<'a> PassBuilder<'a> {
    pub fn new(frame: &'a FrameDesc, name: impl Into<String>, kind: PassKind) -> Self {
        PassBuilder {
            frame,
            desc: PassDesc::new(name, kind),
        }
    }

    /// The frame the pass is declared in (its images' sizes and formats).
    pub fn frame(&self) -> &'a FrameDesc {
        self.frame
    }

    pub fn image(&self, id: ImageId) -> &'a ImageDesc {
        self.frame.image(id)
    }

    fn push(&mut self, u: ImageUse) -> &ImageUse {
        self.desc.uses.push(u);
        self.desc.uses.last().expect("just pushed")
    }

    /// Reads `range` with a read-only access.
    pub fn read(&mut self, image: ImageId, range: Subresource, access: Access) -> ImageRef<Read> {
        debug_assert!(
            !access.info().write,
            "read() with the write access {access:?}"
        );
        let discard = false;
        ImageRef::new(self.push(ImageUse {
            image,
            range,
            access,
            discard,
        }))
    }

    /// Samples every subresource of `image` in fragment shaders.
    pub fn sampled(&mut self, image: ImageId) -> ImageRef<Read> {
        ImageRef::new(self.push(ImageUse::sampled(self.frame, image)))
    }

    /// Writes `range`, keeping what the pass does not overwrite (blending, partial writes):
    /// a colour attachment kept this way is loaded.
    pub fn write(&mut self, image: ImageId, range: Subresource, access: Access) -> ImageRef<Write> {
        self.write_use(image, range, access, false)
    }

    /// Clears or fully overwrites `range`: its old contents are dropped.
    pub fn discard_write(
        &mut self,
        image: ImageId,
        range: Subresource,
        access: Access,
    ) -> ImageRef<Write> {
        self.write_use(image, range, access, true)
    }

    /// [`PassBuilder::write`] or, with `discard`, [`PassBuilder::discard_write`].
    pub fn write_use(
        &mut self,
        image: ImageId,
        range: Subresource,
        access: Access,
        discard: bool,
    ) -> ImageRef<Write> {
        debug_assert!(
            access.info().write,
            "write() with the read access {access:?}"
        );
        ImageRef::new(self.push(ImageUse {
            image,
            range,
            access,
            discard,
        }))
    }

    /// Has an effect outside the graph: never culled ([`PassDesc::root`]).
    pub fn root(&mut self) {
        self.desc.root = true;
    }

    /// Its output is a function of its inputs alone ([`PassDesc::pure`]).
    pub fn pure(&mut self) {
        self.desc.pure = true;
    }

    pub fn disabled_because(&mut self, reason: impl Into<String>) {
        self.desc.disabled = Some(reason.into());
    }

    pub fn rename(&mut self, name: impl Into<String>) {
        self.desc.name = name.into();
    }

    /// The declaration, with the handles the pass keeps.
    pub fn finish<Io>(self, io: Io) -> Declared<Io> {
        Declared {
            pass: self.desc,
            io,
        }
    }
}

/// Whether `range` of the image behind `h` is what the pass `pass` declared: `h` is one of
/// its uses and `range` lies within it. The executor asks it of every image and view a pass
/// records with, in debug builds.
pub fn check_declared<A>(
    pass: &PassDesc,
    h: &ImageRef<A>,
    range: &Subresource,
) -> Result<(), String> {
    let declared = pass.uses.iter().any(|u| {
        u.image == h.image && u.range == h.range && u.access == h.access && u.discard == h.discard
    });
    if !declared {
        return Err(format!(
            "pass {} records image {} ({:?}) that it did not declare",
            pass.name, h.image.0, h.access
        ));
    }
    let r = &h.range;
    let inside = range.base_mip >= r.base_mip
        && range.mip_end() <= r.mip_end()
        && range.base_layer >= r.base_layer
        && range.layer_end() <= r.layer_end();
    if !inside {
        return Err(format!(
            "pass {} records mips {}..{} layers {}..{} of image {}, outside its declared {:?}",
            pass.name,
            range.base_mip,
            range.mip_end(),
            range.base_layer,
            range.layer_end(),
            h.image.0,
            h.range
        ));
    }
    Ok(())
}

#[derive(Clone, Debug, Default)]
pub struct FrameDesc {
    pub images: Vec<ImageDesc>,
    pub passes: Vec<PassDesc>,
}

impl FrameDesc {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn add_image(&mut self, d: ImageDesc) -> ImageId {
        self.images.push(d);
        ImageId(self.images.len() as u32 - 1)
    }

    pub fn add_pass(&mut self, p: PassDesc) -> PassId {
        self.passes.push(p);
        PassId(self.passes.len() as u32 - 1)
    }

    pub fn image(&self, id: ImageId) -> &ImageDesc {
        &self.images[id.0 as usize]
    }

    pub fn pass(&self, id: PassId) -> &PassDesc {
        &self.passes[id.0 as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mip_chain_sizes() {
        assert_eq!(mip_count(5, 3), 3);
        assert_eq!(mip_extent(5, 3, 0), (5, 3));
        assert_eq!(mip_extent(5, 3, 1), (2, 1));
        assert_eq!(mip_extent(5, 3, 2), (1, 1));
        assert_eq!(mip_count(1, 1), 1);
        assert_eq!(mip_count(2048, 2048), 12);
        assert_eq!(mip_count(1, 1024), 11);
        assert_eq!(mip_extent(1, 1024, 10), (1, 1));
        assert_eq!(mip_extent(7, 7, 40), (1, 1));
        assert_eq!(mip_count(0, 0), 0);
    }

    #[test]
    fn handles_are_the_declared_uses_and_a_foreign_one_is_refused() {
        let mut frame = FrameDesc::new();
        let f = vk::Format::R8G8B8A8_UNORM;
        let a = frame.add_image(ImageDesc::transient("a", f, 4, 4).with_mips(2));
        let b = frame.add_image(ImageDesc::transient("b", f, 4, 4));
        let mut p = PassBuilder::new(&frame, "honest", PassKind::Resolve);
        let src = p.read(a, Subresource::mip(1), Access::FragmentSampled);
        let dst = p.discard_write(b, Subresource::mip(0), Access::ColorAttachmentWrite);
        let (pass, ()) = p.finish(()).into_parts();
        assert_eq!(pass.uses.len(), 2);
        assert_eq!(pass.uses[1].image, dst.image());
        assert!(pass.uses[1].discard && dst.discards());
        assert_eq!(check_declared(&pass, &src, &src.range()), Ok(()));
        assert_eq!(check_declared(&pass, &dst, &Subresource::mip(0)), Ok(()));
        // Outside the declared range: mip 0 of `a` was not declared.
        assert!(check_declared(&pass, &src, &Subresource::mip(0)).is_err());
        // A handle another pass declared (the same image with another access, or another
        // image) is refused.
        let mut other = PassBuilder::new(&frame, "cheat", PassKind::Resolve);
        let foreign = other.write(a, Subresource::mip(1), Access::ColorAttachmentBlend);
        let err = check_declared(&pass, &foreign, &Subresource::mip(1)).unwrap_err();
        assert!(err.contains("did not declare"), "{err}");
        let all_a = other.sampled(a);
        assert!(check_declared(&pass, &all_a, &all_a.range()).is_err());
    }

    #[test]
    fn bytes_and_aspect() {
        // 5x3 + 2x1 + 1x1 texels, 4 bytes each.
        let img = ImageDesc::transient("t", vk::Format::R8G8B8A8_SRGB, 5, 3).with_full_mips();
        assert_eq!(img.mip_levels, 3);
        assert_eq!(img.bytes(), (15 + 2 + 1) * 4);
        assert_eq!(img.aspect(), vk::ImageAspectFlags::COLOR);
        let cube = ImageDesc::transient("c", vk::Format::R16G16B16A16_SFLOAT, 4, 4).cube();
        assert_eq!(cube.bytes(), 16 * 8 * 6);
        let depth = ImageDesc::transient("d", vk::Format::D32_SFLOAT, 2, 2);
        assert_eq!(depth.aspect(), vk::ImageAspectFlags::DEPTH);
        assert_eq!(format_texel_bytes(vk::Format::R8G8B8_UNORM), None);
        let all = Subresource::all(&img);
        assert_eq!((all.mip_count, all.layer_count), (3, 1));
        let r = Subresource::mip_layer(2, 5).to_vk(vk::ImageAspectFlags::COLOR);
        assert_eq!(
            (
                r.base_mip_level,
                r.level_count,
                r.base_array_layer,
                r.layer_count
            ),
            (2, 1, 5, 1)
        );
    }
}
