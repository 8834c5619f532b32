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
