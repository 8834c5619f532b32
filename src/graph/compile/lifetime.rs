//! Image lifetimes and usage flags: what the executor must create and for how long.

use ash::vk;

use crate::graph::compile::{ImageBarrier, ImagePlan};
use crate::graph::declare::{FrameDesc, ImageId, PassId};

pub(super) fn image_plans(
    desc: &FrameDesc,
    order: &[PassId],
    final_barriers: &[ImageBarrier],
) -> Vec<ImagePlan> {
    let mut plans: Vec<ImagePlan> = (0..desc.images.len())
        .map(|i| ImagePlan {
            image: ImageId(i as u32),
            allocated: false,
            usage: vk::ImageUsageFlags::empty(),
            first_use: None,
            last_use: None,
        })
        .collect();
    for (i, &pass) in order.iter().enumerate() {
        for u in &desc.pass(pass).uses {
            let p = &mut plans[u.image.0 as usize];
            p.allocated = true;
            p.usage |= u.access.info().usage;
            p.first_use.get_or_insert(i);
            p.last_use = Some(i);
        }
    }
    for (p, img) in plans.iter_mut().zip(&desc.images) {
        if let Some(a) = img.final_access() {
            p.usage |= a.info().usage;
        }
    }
    // An imported image that only needs its final transition must still exist.
    for b in final_barriers {
        plans[b.image.0 as usize].allocated = true;
    }
    plans
}
