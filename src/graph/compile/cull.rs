//! Culling the Frostbite way: reference counting from the outputs, plus declare-time
//! conditions. One backward walk over the passes reaches the fixed point, because data
//! only flows forward in declaration order.

use crate::graph::compile::SubIndex;
use crate::graph::declare::FrameDesc;

/// Per pass: `None` when it is scheduled, `Some(reason)` when it is culled.
pub(super) fn cull(desc: &FrameDesc, subs: &SubIndex) -> Vec<Option<String>> {
    // live[s]: a later scheduled pass reads the current contents of subresource s.
    let mut live = vec![false; subs.total()];
    let mut verdicts = vec![None; desc.passes.len()];

    for (i, pass) in desc.passes.iter().enumerate().rev() {
        if let Some(reason) = &pass.disabled {
            verdicts[i] = Some(reason.clone());
            continue;
        }
        let writes: Vec<_> = pass.uses.iter().filter(|u| u.access.info().write).collect();
        let writes_output = writes
            .iter()
            .any(|u| desc.image(u.image).final_access().is_some());
        let feeds_reader = writes
            .iter()
            .any(|u| subs.range(u.image, u.range).any(|(_, _, s)| live[s]));
        if !(pass.root || writes_output || feeds_reader) {
            verdicts[i] = Some(if writes.is_empty() {
                "writes nothing and is not a root".to_string()
            } else {
                "nothing reads what it writes".to_string()
            });
            continue;
        }
        // Liveness before this pass: what it discards is dead, what it reads is live.
        // A write that keeps old contents (no discard) leaves liveness as it was.
        for u in pass.uses.iter().filter(|u| u.discard) {
            for (_, _, s) in subs.range(u.image, u.range) {
                live[s] = false;
            }
        }
        for u in pass
            .uses
            .iter()
            .filter(|u| !u.discard && u.access.use_info(u.discard).reads())
        {
            for (_, _, s) in subs.range(u.image, u.range) {
                live[s] = true;
            }
        }
    }
    verdicts
}

#[cfg(test)]
mod tests {
    use ash::vk;

    use crate::graph::access::Access;
    use crate::graph::compile::compile;
    use crate::graph::declare::{FrameDesc, ImageDesc, PassDesc, PassId, PassKind, Subresource};
    use crate::graph::hazard::check_hazards;

    fn image(f: &mut FrameDesc, name: &str) -> crate::graph::declare::ImageId {
        f.add_image(ImageDesc::transient(name, vk::Format::R8G8B8A8_UNORM, 4, 4))
    }

    const ONE: Subresource = Subresource {
        base_mip: 0,
        mip_count: 1,
        base_layer: 0,
        layer_count: 1,
    };

    fn culled(f: &FrameDesc) -> Vec<(u32, String)> {
        let plan = compile(f).unwrap();
        check_hazards(f, &plan).unwrap();
        plan.culled
            .iter()
            .map(|c| (c.pass.0, c.reason.clone()))
            .collect()
    }

    #[test]
    fn disabled_pass_is_culled_with_its_reason_and_its_image_is_not_allocated() {
        let mut f = FrameDesc::new();
        let env = image(&mut f, "env");
        let out = image(&mut f, "out");
        f.add_pass(
            PassDesc::new("mirror", PassKind::Mirror)
                .discard_write(env, ONE, Access::ColorAttachmentWrite)
                .disabled_because("no mirror in the scene"),
        );
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .discard_write(out, ONE, Access::ColorAttachmentWrite)
                .root(),
        );
        assert_eq!(culled(&f), [(0, "no mirror in the scene".to_string())]);
        let plan = compile(&f).unwrap();
        assert_eq!(plan.order, [PassId(1)]);
        assert!(!plan.images[env.0 as usize].allocated);
        assert_eq!(
            plan.images[env.0 as usize].usage,
            vk::ImageUsageFlags::empty()
        );
        assert!(plan.images[out.0 as usize].allocated);
    }

    #[test]
    fn chains_feeding_a_root_survive_and_dead_branches_go() {
        let mut f = FrameDesc::new();
        let (x, y, z, w) = (
            image(&mut f, "x"),
            image(&mut f, "y"),
            image(&mut f, "z"),
            image(&mut f, "w"),
        );
        f.add_pass(PassDesc::new("a", PassKind::Shade).discard_write(
            x,
            ONE,
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("b", PassKind::Resolve)
                .read(x, ONE, Access::ComputeSampled)
                .discard_write(y, ONE, Access::ComputeStorageWrite),
        );
        // d feeds e, but nothing reads e's output: both go, transitively.
        f.add_pass(
            PassDesc::new("d", PassKind::Overlay)
                .read(x, ONE, Access::FragmentSampled)
                .discard_write(z, ONE, Access::ColorAttachmentWrite),
        );
        f.add_pass(
            PassDesc::new("e", PassKind::Encode)
                .read(z, ONE, Access::BlitSrc)
                .discard_write(w, ONE, Access::BlitDst),
        );
        f.add_pass(
            PassDesc::new("c", PassKind::Output)
                .read(y, ONE, Access::CopySrc)
                .root(),
        );
        f.add_pass(PassDesc::new("peek", PassKind::Output).read(y, ONE, Access::CopySrc));
        let nothing = "nothing reads what it writes".to_string();
        assert_eq!(
            culled(&f),
            [
                (2, nothing.clone()),
                (3, nothing),
                (5, "writes nothing and is not a root".to_string())
            ]
        );
        let plan = compile(&f).unwrap();
        assert_eq!(plan.order, [PassId(0), PassId(1), PassId(4)]);
        assert!(!plan.images[z.0 as usize].allocated && !plan.images[w.0 as usize].allocated);
        assert_eq!(
            (
                plan.images[x.0 as usize].first_use,
                plan.images[x.0 as usize].last_use
            ),
            (Some(0), Some(1))
        );
    }

    #[test]
    fn a_discarding_write_ends_the_earlier_writer_a_partial_one_does_not() {
        let mut f = FrameDesc::new();
        let x = image(&mut f, "x");
        f.add_pass(PassDesc::new("first", PassKind::Shade).discard_write(
            x,
            ONE,
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(PassDesc::new("second", PassKind::Shade).discard_write(
            x,
            ONE,
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(PassDesc::new("overlay", PassKind::Overlay).write(
            x,
            ONE,
            Access::ColorAttachmentBlend,
        ));
        f.add_pass(
            PassDesc::new("read", PassKind::Output)
                .read(x, ONE, Access::CopySrc)
                .root(),
        );
        // "overlay" blends onto "second"'s output, which makes "second" live; "first" is overwritten.
        assert_eq!(
            culled(&f),
            [(0, "nothing reads what it writes".to_string())]
        );
    }

    #[test]
    fn writes_to_a_persistent_output_survive() {
        let mut f = FrameDesc::new();
        let accum = f.add_image(ImageDesc::imported(
            "accum",
            vk::Format::R32G32B32A32_SFLOAT,
            4,
            4,
            Some(Access::ColorAttachmentBlend),
            Some(Access::ColorAttachmentBlend),
        ));
        let scratch = f.add_image(ImageDesc::imported(
            "scratch",
            vk::Format::R8_UNORM,
            4,
            4,
            None,
            None,
        ));
        f.add_pass(PassDesc::new("accumulate", PassKind::Accumulate).write(
            accum,
            ONE,
            Access::ColorAttachmentBlend,
        ));
        f.add_pass(PassDesc::new("scribble", PassKind::Overlay).discard_write(
            scratch,
            ONE,
            Access::ColorAttachmentWrite,
        ));
        assert_eq!(
            culled(&f),
            [(1, "nothing reads what it writes".to_string())]
        );
    }
}
