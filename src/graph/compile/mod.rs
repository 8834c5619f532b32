//! `compile(&FrameDesc) -> Plan`: a pure function from the declaration to plain data
//! (pass order, culled passes, barrier batches, image lifetimes). No Vulkan handles.
//!
//! Stages: validate -> cull -> order -> barriers -> lifetimes. Each is linear in
//! passes + uses x subresources; nothing iterates a hash map, so plans are deterministic.

mod barrier;
mod cull;
mod lifetime;
mod validate;

use std::ops::Range;

use ash::vk;

use crate::graph::access::Access;
use crate::graph::declare::{FrameDesc, ImageId, PassId, Subresource};

/// One image memory barrier of a `vkCmdPipelineBarrier2` batch.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageBarrier {
    pub image: ImageId,
    pub range: Subresource,
    pub src_stage: vk::PipelineStageFlags2,
    pub src_access: vk::AccessFlags2,
    pub dst_stage: vk::PipelineStageFlags2,
    pub dst_access: vk::AccessFlags2,
    pub old_layout: vk::ImageLayout,
    pub new_layout: vk::ImageLayout,
}

#[derive(Clone, Debug)]
pub struct Culled {
    pub pass: PassId,
    pub reason: String,
}

#[derive(Clone, Debug)]
pub struct ImagePlan {
    pub image: ImageId,
    /// False when no scheduled pass uses it and no final barrier touches it.
    pub allocated: bool,
    pub usage: vk::ImageUsageFlags,
    /// Indices into [`Plan::order`].
    pub first_use: Option<usize>,
    pub last_use: Option<usize>,
}

#[derive(Clone, Debug)]
pub struct Plan {
    /// Scheduled passes in execution order.
    pub order: Vec<PassId>,
    pub culled: Vec<Culled>,
    /// `barriers[i]`: one `vkCmdPipelineBarrier2` batch recorded before `order[i]`.
    pub barriers: Vec<Vec<ImageBarrier>>,
    /// After the last pass: imported images into their `final_access` state.
    pub final_barriers: Vec<ImageBarrier>,
    /// Indexed like [`FrameDesc::images`].
    pub images: Vec<ImagePlan>,
}

impl Plan {
    /// Number of image barriers, final ones included.
    pub fn barrier_count(&self) -> usize {
        self.barriers.iter().map(Vec::len).sum::<usize>() + self.final_barriers.len()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("pass '{pass}' uses image #{image}, but the frame declares {count} images")]
    UnknownImage {
        pass: String,
        image: u32,
        count: usize,
    },
    #[error("pass '{pass}' uses an empty range of '{image}'")]
    EmptyRange { pass: String, image: String },
    #[error("pass '{pass}' uses '{image}' mips {mips:?} layers {layers:?}, outside its {mip_levels} mips x {layer_count} layers")]
    OutOfRange {
        pass: String,
        image: String,
        mips: Range<u32>,
        layers: Range<u32>,
        mip_levels: u32,
        layer_count: u32,
    },
    #[error("pass '{pass}' reads '{image}' mip {mip} layer {layer} before anything writes it")]
    ReadBeforeWrite {
        pass: String,
        image: String,
        mip: u32,
        layer: u32,
    },
    #[error("pass '{pass}' uses '{image}' mip {mip} layer {layer} as {first:?} and as {second:?}, which need different layouts")]
    ConflictingLayouts {
        pass: String,
        image: String,
        mip: u32,
        layer: u32,
        first: Access,
        second: Access,
    },
    #[error("pass '{pass}' discards '{image}' but only reads it ({access:?})")]
    DiscardedRead {
        pass: String,
        image: String,
        access: Access,
    },
    #[error(
        "pass '{pass}' uses '{image}' ({format:?}) as {access:?}, which needs a {needs} format"
    )]
    WrongAspect {
        pass: String,
        image: String,
        format: vk::Format,
        access: Access,
        needs: &'static str,
    },
    #[error("image '{image}' starts or ends as {access:?}, which needs a {needs} format")]
    StateWrongAspect {
        image: String,
        access: Access,
        needs: &'static str,
    },
    #[error("image '{image}' has the unsupported format {format:?}")]
    UnknownFormat { image: String, format: vk::Format },
    #[error("image '{image}' is empty ({width}x{height}, {mip_levels} mips, {layers} layers)")]
    ZeroSize {
        image: String,
        width: u32,
        height: u32,
        mip_levels: u32,
        layers: u32,
    },
    #[error("image '{image}' has {mip_levels} mips, but {width}x{height} has only {max}")]
    TooManyMips {
        image: String,
        width: u32,
        height: u32,
        mip_levels: u32,
        max: u32,
    },
    #[error("cube image '{image}' has {layers} layers, not a multiple of 6")]
    CubeLayers { image: String, layers: u32 },
    #[error("cube image '{image}' is {width}x{height}, not square")]
    CubeNotSquare {
        image: String,
        width: u32,
        height: u32,
    },
    #[error(
        "image '{image}' is external but transient: only an imported image can come from outside"
    )]
    ExternalTransient { image: String },
}

/// Flat index of every (image, mip, layer): `offset[image] + mip * layers + layer`,
/// so per-subresource state lives in plain vectors ordered by (image, mip, layer).
pub(crate) struct SubIndex {
    offsets: Vec<usize>,
    layers: Vec<u32>,
    total: usize,
}

impl SubIndex {
    pub(crate) fn new(desc: &FrameDesc) -> Self {
        let mut offsets = Vec::with_capacity(desc.images.len());
        let mut total = 0;
        for img in &desc.images {
            offsets.push(total);
            total += img.mip_levels as usize * img.layers as usize;
        }
        SubIndex {
            offsets,
            layers: desc.images.iter().map(|i| i.layers).collect(),
            total,
        }
    }

    pub(crate) fn total(&self) -> usize {
        self.total
    }

    pub(crate) fn index(&self, image: ImageId, mip: u32, layer: u32) -> usize {
        let i = image.0 as usize;
        self.offsets[i] + mip as usize * self.layers[i] as usize + layer as usize
    }

    /// Every flat index of `range`, mip-major.
    pub(crate) fn range(
        &self,
        image: ImageId,
        range: Subresource,
    ) -> impl Iterator<Item = (u32, u32, usize)> + '_ {
        (range.base_mip..range.mip_end()).flat_map(move |mip| {
            (range.base_layer..range.layer_end())
                .map(move |layer| (mip, layer, self.index(image, mip, layer)))
        })
    }
}

pub fn compile(desc: &FrameDesc) -> Result<Plan, GraphError> {
    validate::validate(desc)?;
    let subs = SubIndex::new(desc);
    let verdicts = cull::cull(desc, &subs);

    // Order: declaration order of the passes that survive culling. Passes are declared
    // in a valid order, so this needs no topological sort and stays deterministic.
    let mut order = Vec::new();
    let mut culled = Vec::new();
    for (i, verdict) in verdicts.into_iter().enumerate() {
        let pass = PassId(i as u32);
        match verdict {
            None => order.push(pass),
            Some(reason) => culled.push(Culled { pass, reason }),
        }
    }

    let (barriers, final_barriers) = barrier::place(desc, &subs, &order)?;
    let images = lifetime::image_plans(desc, &order, &final_barriers);
    Ok(Plan {
        order,
        culled,
        barriers,
        final_barriers,
        images,
    })
}

#[cfg(test)]
mod tests {
    use ash::vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};

    use super::*;
    use crate::graph::declare::{ImageDesc, ImageUse, PassDesc, PassKind};
    use crate::graph::fixtures::{barrier, mip_chain_5x3, mips, present_frame};
    use crate::graph::hazard::check_hazards;
    use crate::graph::synthetic::synthetic;

    fn compile_checked(f: &FrameDesc) -> Plan {
        let plan = compile(f).expect("compiles");
        check_hazards(f, &plan).expect("no hazards");
        plan
    }

    fn rgba16f(name: &str) -> ImageDesc {
        ImageDesc::transient(name, vk::Format::R16G16B16A16_SFLOAT, 4, 4)
    }

    #[test]
    fn blit_mip_chain_5x3() {
        let (f, tex) = mip_chain_5x3();
        let plan = compile_checked(&f);
        assert_eq!(plan.order, [PassId(0), PassId(1), PassId(2), PassId(3)]);
        assert!(plan.culled.is_empty());
        let (dst, src, read) = (
            L::TRANSFER_DST_OPTIMAL,
            L::TRANSFER_SRC_OPTIMAL,
            L::SHADER_READ_ONLY_OPTIMAL,
        );
        assert_eq!(
            plan.barriers[0],
            [barrier(
                tex,
                mips(0, 1),
                S::NONE,
                A::NONE,
                S::COPY,
                A::TRANSFER_WRITE,
                L::UNDEFINED,
                dst
            )]
        );
        assert_eq!(
            plan.barriers[1],
            [
                barrier(
                    tex,
                    mips(0, 1),
                    S::COPY,
                    A::TRANSFER_WRITE,
                    S::BLIT,
                    A::TRANSFER_READ,
                    dst,
                    src
                ),
                barrier(
                    tex,
                    mips(1, 1),
                    S::NONE,
                    A::NONE,
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    L::UNDEFINED,
                    dst
                ),
            ]
        );
        assert_eq!(
            plan.barriers[2],
            [
                barrier(
                    tex,
                    mips(1, 1),
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    S::BLIT,
                    A::TRANSFER_READ,
                    dst,
                    src
                ),
                barrier(
                    tex,
                    mips(2, 1),
                    S::NONE,
                    A::NONE,
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    L::UNDEFINED,
                    dst
                ),
            ]
        );
        // Levels 0 and 1 were last read by blits (the writes are already available): one
        // read-to-read transition for both. Level 2 was last written by a blit.
        assert_eq!(
            plan.barriers[3],
            [
                barrier(
                    tex,
                    mips(0, 2),
                    S::BLIT,
                    A::NONE,
                    S::FRAGMENT_SHADER,
                    A::SHADER_SAMPLED_READ,
                    src,
                    read
                ),
                barrier(
                    tex,
                    mips(2, 1),
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    S::FRAGMENT_SHADER,
                    A::SHADER_SAMPLED_READ,
                    dst,
                    read
                ),
            ]
        );
        assert!(plan.final_barriers.is_empty());
        assert_eq!(plan.barrier_count(), 7);
        let ip = &plan.images[0];
        assert!(ip.allocated);
        assert_eq!(
            ip.usage,
            vk::ImageUsageFlags::TRANSFER_SRC
                | vk::ImageUsageFlags::TRANSFER_DST
                | vk::ImageUsageFlags::SAMPLED
        );
        assert_eq!((ip.first_use, ip.last_use), (Some(0), Some(3)));
    }

    #[test]
    fn cube_faces_merge_into_one_range() {
        let mut f = FrameDesc::new();
        let cube = f.add_image(rgba16f("env").cube());
        for face in 0..6 {
            f.add_pass(
                PassDesc::new(format!("face {face}"), PassKind::Mirror).discard_write(
                    cube,
                    Subresource::mip_layer(0, face),
                    Access::ColorAttachmentWrite,
                ),
            );
        }
        let all = Subresource::all(f.image(cube));
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .read(cube, all, Access::FragmentSampled)
                .root(),
        );
        let plan = compile_checked(&f);
        for face in 0..6 {
            let expected = barrier(
                cube,
                Subresource::mip_layer(0, face),
                S::NONE,
                A::NONE,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
                L::UNDEFINED,
                L::COLOR_ATTACHMENT_OPTIMAL,
            );
            assert_eq!(plan.barriers[face as usize], [expected]);
        }
        let six = Subresource {
            base_mip: 0,
            mip_count: 1,
            base_layer: 0,
            layer_count: 6,
        };
        assert_eq!(
            plan.barriers[6],
            [barrier(
                cube,
                six,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
                L::COLOR_ATTACHMENT_OPTIMAL,
                L::SHADER_READ_ONLY_OPTIMAL
            )]
        );
    }

    #[test]
    fn cube_mip_chain_merges_across_mips_and_layers() {
        let mut f = FrameDesc::new();
        let cube = f.add_image(
            ImageDesc::transient("env", vk::Format::R8G8B8A8_UNORM, 8, 8)
                .cube()
                .with_mips(3),
        );
        let level = |m| Subresource {
            base_mip: m,
            mip_count: 1,
            base_layer: 0,
            layer_count: 6,
        };
        f.add_pass(PassDesc::new("faces", PassKind::Mirror).discard_write(
            cube,
            level(0),
            Access::ColorAttachmentWrite,
        ));
        for m in 1..3 {
            f.add_pass(
                PassDesc::new(format!("mip {m}"), PassKind::Mipgen)
                    .read(cube, level(m - 1), Access::BlitSrc)
                    .discard_write(cube, level(m), Access::BlitDst),
            );
        }
        let all = Subresource::all(f.image(cube));
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .read(cube, all, Access::FragmentSampled)
                .root(),
        );
        let plan = compile_checked(&f);
        let read = L::SHADER_READ_ONLY_OPTIMAL;
        let two = Subresource {
            base_mip: 0,
            mip_count: 2,
            base_layer: 0,
            layer_count: 6,
        };
        assert_eq!(
            plan.barriers[3],
            [
                barrier(
                    cube,
                    two,
                    S::BLIT,
                    A::NONE,
                    S::FRAGMENT_SHADER,
                    A::SHADER_SAMPLED_READ,
                    L::TRANSFER_SRC_OPTIMAL,
                    read
                ),
                barrier(
                    cube,
                    level(2),
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    S::FRAGMENT_SHADER,
                    A::SHADER_SAMPLED_READ,
                    L::TRANSFER_DST_OPTIMAL,
                    read
                ),
            ]
        );
    }

    #[test]
    fn write_after_read_is_execution_only() {
        let mut f = FrameDesc::new();
        let buf = f.add_image(rgba16f("buf"));
        let one = Subresource::mip(0);
        f.add_pass(
            PassDesc::new("fill", PassKind::Resolve)
                .discard_write(buf, one, Access::ComputeStorageWrite)
                .root(),
        );
        f.add_pass(
            PassDesc::new("read", PassKind::Resolve)
                .read(buf, one, Access::ComputeStorageRead)
                .root(),
        );
        f.add_pass(
            PassDesc::new("overwrite", PassKind::Resolve)
                .write(buf, one, Access::ComputeStorageWrite)
                .root(),
        );
        let plan = compile_checked(&f);
        let g = L::GENERAL;
        let c = S::COMPUTE_SHADER;
        assert_eq!(
            plan.barriers[1],
            [barrier(
                buf,
                one,
                c,
                A::SHADER_STORAGE_WRITE,
                c,
                A::SHADER_STORAGE_READ,
                g,
                g
            )]
        );
        // WAR in one layout: no access masks at all.
        assert_eq!(
            plan.barriers[2],
            [barrier(buf, one, c, A::NONE, c, A::NONE, g, g)]
        );
    }

    #[test]
    fn write_after_read_with_a_layout_change_is_a_transition() {
        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("img"));
        let one = Subresource::mip(0);
        f.add_pass(PassDesc::new("draw", PassKind::Shade).discard_write(
            img,
            one,
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("sample", PassKind::Overlay)
                .read(img, one, Access::FragmentSampled)
                .root(),
        );
        f.add_pass(
            PassDesc::new("draw again", PassKind::Overlay)
                .write(img, one, Access::ColorAttachmentWrite)
                .root(),
        );
        let plan = compile_checked(&f);
        assert_eq!(
            plan.barriers[2],
            [barrier(
                img,
                one,
                S::FRAGMENT_SHADER,
                A::NONE,
                S::COLOR_ATTACHMENT_OUTPUT,
                // The write keeps the old contents: the attachment load reads them too.
                A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE,
                L::SHADER_READ_ONLY_OPTIMAL,
                L::COLOR_ATTACHMENT_OPTIMAL
            )]
        );
    }

    #[test]
    fn read_after_read() {
        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("img"));
        let one = Subresource::mip(0);
        f.add_pass(PassDesc::new("upload", PassKind::Mipgen).discard_write(
            img,
            one,
            Access::CopyDst,
        ));
        f.add_pass(
            PassDesc::new("a", PassKind::Shade)
                .read(img, one, Access::FragmentSampled)
                .root(),
        );
        f.add_pass(
            PassDesc::new("b", PassKind::Shade)
                .read(img, one, Access::FragmentSampled)
                .root(),
        );
        f.add_pass(
            PassDesc::new("c", PassKind::Resolve)
                .read(img, one, Access::ComputeSampled)
                .root(),
        );
        f.add_pass(
            PassDesc::new("d", PassKind::Mipgen)
                .read(img, one, Access::BlitSrc)
                .root(),
        );
        let plan = compile_checked(&f);
        let read = L::SHADER_READ_ONLY_OPTIMAL;
        // Same layout, same stage: nothing.
        assert!(plan.barriers[2].is_empty());
        // Same layout, a stage the upload is not yet visible to: a visibility barrier
        // chained behind the first one.
        assert_eq!(
            plan.barriers[3],
            [barrier(
                img,
                one,
                S::FRAGMENT_SHADER,
                A::NONE,
                S::COMPUTE_SHADER,
                A::SHADER_SAMPLED_READ,
                read,
                read
            )]
        );
        // A new layout: a transition after every reader.
        assert_eq!(
            plan.barriers[4],
            [barrier(
                img,
                one,
                S::FRAGMENT_SHADER | S::COMPUTE_SHADER,
                A::NONE,
                S::BLIT,
                A::TRANSFER_READ,
                read,
                L::TRANSFER_SRC_OPTIMAL
            )]
        );
    }

    #[test]
    fn same_subresource_twice_in_one_layout_is_combined() {
        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("img"));
        let one = Subresource::mip(0);
        f.add_pass(PassDesc::new("fill", PassKind::Resolve).discard_write(
            img,
            one,
            Access::ComputeStorageWrite,
        ));
        f.add_pass(
            PassDesc::new("feedback", PassKind::Resolve)
                .read(img, one, Access::ComputeStorageRead)
                .write(img, one, Access::ComputeStorageWrite)
                .root(),
        );
        let plan = compile_checked(&f);
        let rw = A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE;
        let c = S::COMPUTE_SHADER;
        assert_eq!(
            plan.barriers[1],
            [barrier(
                img,
                one,
                c,
                A::SHADER_STORAGE_WRITE,
                c,
                rw,
                L::GENERAL,
                L::GENERAL
            )]
        );
    }

    #[test]
    fn imported_images_start_and_end_in_their_states() {
        let mut f = FrameDesc::new();
        let blend = Access::ColorAttachmentBlend;
        let (rgba32f, rgba8) = (vk::Format::R32G32B32A32_SFLOAT, vk::Format::R8G8B8A8_UNORM);
        let accum = f.add_image(ImageDesc::imported(
            "accum",
            rgba32f,
            4,
            4,
            Some(blend),
            Some(Access::FragmentSampled),
        ));
        let out = f.add_image(ImageDesc::imported(
            "out",
            rgba8,
            4,
            4,
            None,
            Some(Access::CopySrc),
        ));
        let history = f.add_image(ImageDesc::imported(
            "history",
            rgba8,
            4,
            4,
            Some(Access::FragmentSampled),
            Some(Access::FragmentSampled),
        ));
        let idle = f.add_image(ImageDesc::imported(
            "idle",
            rgba8,
            4,
            4,
            Some(Access::FragmentSampled),
            Some(Access::CopySrc),
        ));
        let one = Subresource::mip(0);
        f.add_pass(
            PassDesc::new("accumulate", PassKind::Accumulate)
                .write(accum, one, blend)
                .read(history, one, Access::FragmentSampled),
        );
        f.add_pass(PassDesc::new("clear", PassKind::Output).discard_write(
            out,
            one,
            Access::ClearDst,
        ));
        let plan = compile_checked(&f);
        let (att, read) = (L::COLOR_ATTACHMENT_OPTIMAL, L::SHADER_READ_ONLY_OPTIMAL);
        let crw = A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE;
        let colour = S::COLOR_ATTACHMENT_OUTPUT;
        // The previous frame's blend is a write this frame's blend must wait for; history
        // is already readable by fragment shaders: no barrier.
        assert_eq!(
            plan.barriers[0],
            [barrier(accum, one, colour, crw, colour, crw, att, att)]
        );
        assert_eq!(
            plan.barriers[1],
            [barrier(
                out,
                one,
                S::NONE,
                A::NONE,
                S::CLEAR,
                A::TRANSFER_WRITE,
                L::UNDEFINED,
                L::TRANSFER_DST_OPTIMAL
            )]
        );
        let (src, dst) = (L::TRANSFER_SRC_OPTIMAL, L::TRANSFER_DST_OPTIMAL);
        assert_eq!(
            plan.final_barriers,
            [
                barrier(
                    accum,
                    one,
                    colour,
                    crw,
                    S::FRAGMENT_SHADER,
                    A::SHADER_SAMPLED_READ,
                    att,
                    read
                ),
                barrier(
                    out,
                    one,
                    S::CLEAR,
                    A::TRANSFER_WRITE,
                    S::COPY,
                    A::TRANSFER_READ,
                    dst,
                    src
                ),
                barrier(
                    idle,
                    one,
                    S::FRAGMENT_SHADER,
                    A::NONE,
                    S::COPY,
                    A::TRANSFER_READ,
                    read,
                    src
                ),
            ]
        );
        // `idle` is used by no pass, but its final transition needs it.
        assert!(plan.images[idle.0 as usize].allocated);
        assert_eq!(plan.images[idle.0 as usize].first_use, None);
        assert_eq!(
            plan.images[out.0 as usize].usage,
            vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC
        );
        assert_eq!(
            plan.images[history.0 as usize].usage,
            vk::ImageUsageFlags::SAMPLED
        );
    }

    #[test]
    fn a_swapchain_image_is_acquired_then_presented() {
        let (f, color, swapchain) = present_frame();
        let plan = compile_checked(&f);
        let one = Subresource::mip(0);
        let (src, dst) = (L::TRANSFER_SRC_OPTIMAL, L::TRANSFER_DST_OPTIMAL);
        assert_eq!(
            plan.barriers[1],
            [
                barrier(
                    color,
                    one,
                    S::COLOR_ATTACHMENT_OUTPUT,
                    A::COLOR_ATTACHMENT_WRITE,
                    S::BLIT,
                    A::TRANSFER_READ,
                    L::COLOR_ATTACHMENT_OPTIMAL,
                    src
                ),
                // From UNDEFINED (a new swapchain's images are), after the presentation
                // engine's read: its source is the acquire semaphore's wait stage.
                barrier(
                    swapchain,
                    one,
                    S::ALL_COMMANDS,
                    A::NONE,
                    S::BLIT,
                    A::TRANSFER_WRITE,
                    L::UNDEFINED,
                    dst
                ),
            ]
        );
        // The blit made available, then PRESENT_SRC_KHR before the present semaphore.
        assert_eq!(
            plan.final_barriers,
            [barrier(
                swapchain,
                one,
                S::BLIT,
                A::TRANSFER_WRITE,
                S::ALL_COMMANDS,
                A::NONE,
                dst,
                L::PRESENT_SRC_KHR
            )]
        );
        let ip = &plan.images[swapchain.0 as usize];
        assert!(ip.allocated);
        assert_eq!(ip.usage, vk::ImageUsageFlags::TRANSFER_DST);

        // An acquired image's contents are undefined: blending onto them is refused.
        let mut f = present_frame().0;
        f.passes[1].uses[1] = ImageUse {
            image: swapchain,
            range: one,
            access: Access::ColorAttachmentBlend,
            discard: false,
        };
        assert_eq!(
            compile(&f).unwrap_err().to_string(),
            "pass 'present' reads 'swapchain' mip 0 layer 0 before anything writes it"
        );
        // Even a write that keeps nothing transitions from UNDEFINED, never from PRESENT_SRC.
        let mut f = present_frame().0;
        f.passes[1].uses[1].discard = false;
        let plan = compile_checked(&f);
        assert_eq!(plan.barriers[1][1].old_layout, L::UNDEFINED);
        // Presented untouched: still one transition into PRESENT_SRC_KHR.
        let mut f = present_frame().0;
        f.passes[1].uses.pop();
        let plan = compile_checked(&f);
        assert_eq!(plan.final_barriers.len(), 1);
        assert_eq!(
            (
                plan.final_barriers[0].old_layout,
                plan.final_barriers[0].new_layout
            ),
            (L::UNDEFINED, L::PRESENT_SRC_KHR)
        );
        // Only an imported image can come from outside.
        let mut f = present_frame().0;
        f.images[0] = f.images[0].clone().external();
        assert!(compile(&f)
            .unwrap_err()
            .to_string()
            .starts_with("image 'color' is external but transient"));
    }

    #[test]
    fn errors_name_pass_and_image() {
        let one = Subresource::mip(0);
        let err = |f: &FrameDesc| compile(f).expect_err("must fail").to_string();

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr").with_mips(3));
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .read(img, Subresource::mip(2), Access::FragmentSampled)
                .root(),
        );
        assert_eq!(
            err(&f),
            "pass 'shade' reads 'hdr' mip 2 layer 0 before anything writes it"
        );

        // Only a disabled pass writes it: the reader is still wrong.
        let mut f = FrameDesc::new();
        let env = f.add_image(rgba16f("env"));
        f.add_pass(
            PassDesc::new("mirror", PassKind::Mirror)
                .discard_write(env, one, Access::ColorAttachmentWrite)
                .disabled_because("no mirror in the scene"),
        );
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .read(env, one, Access::FragmentSampled)
                .root(),
        );
        assert!(err(&f).contains("pass 'shade' reads 'env' mip 0"));

        // Blending onto, or loading, contents nobody wrote.
        for access in [Access::ColorAttachmentBlend, Access::ColorAttachmentWrite] {
            let mut f = FrameDesc::new();
            let img = f.add_image(rgba16f("acc"));
            f.add_pass(
                PassDesc::new("blend", PassKind::Accumulate)
                    .write(img, one, access)
                    .root(),
            );
            assert!(err(&f).contains("reads 'acc' mip 0 layer 0 before anything writes it"));
        }

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr").with_mips(3));
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .discard_write(img, Subresource::mip(3), Access::ColorAttachmentWrite)
                .root(),
        );
        assert_eq!(
            err(&f),
            "pass 'shade' uses 'hdr' mips 3..4 layers 0..1, outside its 3 mips x 1 layers"
        );

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr"));
        f.add_pass(PassDesc::new("shade", PassKind::Shade).discard_write(
            img,
            Subresource::mip_layer(0, 1),
            Access::ColorAttachmentWrite,
        ));
        assert!(err(&f).contains("outside its 1 mips x 1 layers"));

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr"));
        let empty = Subresource {
            base_mip: 0,
            mip_count: 0,
            base_layer: 0,
            layer_count: 1,
        };
        f.add_pass(PassDesc::new("shade", PassKind::Shade).discard_write(
            img,
            empty,
            Access::ColorAttachmentWrite,
        ));
        assert_eq!(err(&f), "pass 'shade' uses an empty range of 'hdr'");

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr"));
        f.add_pass(PassDesc::new("fill", PassKind::Shade).discard_write(
            img,
            one,
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("feedback", PassKind::Shade)
                .read(img, one, Access::FragmentSampled)
                .write(img, one, Access::ColorAttachmentBlend)
                .root(),
        );
        assert_eq!(
            err(&f),
            "pass 'feedback' uses 'hdr' mip 0 layer 0 as FragmentSampled and as ColorAttachmentBlend, which need different layouts"
        );

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("hdr"));
        f.add_pass(PassDesc::new("p", PassKind::Shade).root());
        f.passes[0].uses.push(ImageUse {
            image: img,
            range: one,
            access: Access::FragmentSampled,
            discard: true,
        });
        assert!(err(&f).contains("discards 'hdr' but only reads it"));

        let mut f = FrameDesc::new();
        let img = f.add_image(rgba16f("colour"));
        f.add_pass(PassDesc::new("z", PassKind::Shade).discard_write(
            img,
            one,
            Access::DepthAttachmentWrite,
        ));
        assert!(err(&f).contains("needs a depth format"));

        let bad_images = [
            (
                ImageDesc::transient("rgb", vk::Format::R8G8B8_UNORM, 4, 4),
                "image 'rgb' has the unsupported format",
            ),
            (
                ImageDesc::transient("flat", vk::Format::R8_UNORM, 0, 4),
                "image 'flat' is empty",
            ),
            (
                rgba16f("deep").with_mips(4),
                "image 'deep' has 4 mips, but 4x4 has only 3",
            ),
            (
                rgba16f("box").cube().with_layers(8),
                "cube image 'box' has 8 layers, not a multiple of 6",
            ),
            (
                ImageDesc::transient("wide", vk::Format::R8_UNORM, 8, 4).cube(),
                "cube image 'wide' is 8x4, not square",
            ),
        ];
        for (img, message) in bad_images {
            let mut f = FrameDesc::new();
            f.add_image(img);
            assert!(err(&f).starts_with(message), "{}", err(&f));
        }
    }

    #[test]
    fn deterministic() {
        let f = synthetic(60);
        let a = compile(&f).unwrap();
        let b = compile(&f).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        let (fb, _) = mip_chain_5x3();
        assert_eq!(
            format!("{:?}", compile(&fb).unwrap()),
            format!("{:?}", compile(&fb).unwrap())
        );
    }

    #[test]
    fn synthetic_200_passes() {
        let f = synthetic(200);
        assert_eq!(f.passes.len(), 200);
        let plan = compile_checked(&f);
        assert_eq!(plan.order.len(), 200, "culled: {:?}", plan.culled);
        assert!(plan.barrier_count() > 400);
        // Every barrier batch that is not empty names an image the pass uses.
        for (i, batch) in plan.barriers.iter().enumerate() {
            let uses = &f.pass(plan.order[i]).uses;
            assert!(batch.iter().all(|b| uses
                .iter()
                .any(|u| u.image == b.image && u.range.overlaps(&b.range))));
        }
        for n in [1, 2, 7, 13] {
            compile_checked(&synthetic(n));
        }
        // Large graphs stay cheap (linear in passes and uses).
        let big = compile(&synthetic(5000)).unwrap();
        assert_eq!(big.order.len(), 5000);
    }
}
