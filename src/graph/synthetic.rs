//! A synthetic frame of any size, for tests and for timing `compile` from `specula bench`.

use ash::vk;

use crate::graph::access::Access;
use crate::graph::declare::{FrameDesc, ImageDesc, PassDesc, PassKind, Subresource};

const RING: usize = 4;
const LEVELS: u32 = 4;

/// `n` passes (`n >= 1`) that exercise every kind of barrier: rendering with blending into
/// a persistent accumulation image, blit mip chains, compute storage read/write and
/// sampling, and a readback root at the end that reads everything written. Every pass
/// survives culling and the plan passes the hazard check.
pub fn synthetic(n: usize) -> FrameDesc {
    let mut f = FrameDesc::new();
    let accum = f.add_image(ImageDesc::imported(
        "accum",
        vk::Format::R32G32B32A32_SFLOAT,
        16,
        16,
        Some(Access::ColorAttachmentBlend),
        Some(Access::ColorAttachmentBlend),
    ));
    let ring: Vec<_> = (0..RING)
        .map(|k| {
            f.add_image(
                ImageDesc::transient(format!("buf{k}"), vk::Format::R16G16B16A16_SFLOAT, 8, 8)
                    .with_mips(LEVELS),
            )
        })
        .collect();
    let storage = f.add_image(ImageDesc::transient(
        "storage",
        vk::Format::R16G16B16A16_SFLOAT,
        8,
        8,
    ));
    // written[k][m]: level m of ring image k has contents; the readback reads exactly those.
    let mut written = [[false; LEVELS as usize]; RING];
    let mut storage_written = false;
    let all_mips = Subresource {
        base_mip: 0,
        mip_count: LEVELS,
        base_layer: 0,
        layer_count: 1,
    };

    // A group of 6 passes per ring image: shade, 3 blits, a compute filter, a compute combine.
    for i in 0..n.saturating_sub(1) {
        let (group, step) = (i / 6, i % 6);
        let k = group % RING;
        let img = ring[k];
        let p = match step {
            0 => {
                let mut p = PassDesc::new(format!("shade {group}"), PassKind::Shade)
                    .discard_write(img, Subresource::mip(0), Access::ColorAttachmentWrite)
                    .write(accum, Subresource::mip(0), Access::ColorAttachmentBlend);
                if group > 0 {
                    p = p.read(ring[(group - 1) % RING], all_mips, Access::FragmentSampled);
                }
                // The new level 0 makes the old chain stale until the blits rewrite it.
                written[k] = [true, false, false, false];
                p
            }
            1..=3 => {
                let level = step as u32;
                written[k][level as usize] = true;
                PassDesc::new(format!("mip {group}.{level}"), PassKind::Mipgen)
                    .read(img, Subresource::mip(level - 1), Access::BlitSrc)
                    .discard_write(img, Subresource::mip(level), Access::BlitDst)
            }
            4 => {
                storage_written = true;
                PassDesc::new(format!("filter {group}"), PassKind::Resolve)
                    .read(img, all_mips, Access::ComputeSampled)
                    .discard_write(storage, Subresource::mip(0), Access::ComputeStorageWrite)
            }
            _ => PassDesc::new(format!("combine {group}"), PassKind::Resolve)
                .read(storage, Subresource::mip(0), Access::ComputeStorageRead)
                .write(img, Subresource::mip(0), Access::ComputeStorageReadWrite),
        };
        f.add_pass(p);
    }

    let mut readback = PassDesc::new("readback", PassKind::Output)
        .read(accum, Subresource::mip(0), Access::CopySrc)
        .root();
    for (k, levels) in written.iter().enumerate() {
        for (m, _) in levels.iter().enumerate().filter(|(_, w)| **w) {
            readback = readback.read(ring[k], Subresource::mip(m as u32), Access::CopySrc);
        }
    }
    if storage_written {
        readback = readback.read(storage, Subresource::mip(0), Access::CopySrc);
    }
    f.add_pass(readback);
    f
}
