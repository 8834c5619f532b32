//! Frames after the first: what a pure pass (an upload of the scene's assets, a mip chain,
//! an environment conversion) made from inputs that do not change is still there, so the
//! steady-state frame skips it. A pure function of the declaration and its plan, like
//! `compile`: it returns the two declarations the executor runs, the first frame's and every
//! later one's, over the same images.

use crate::graph::declare::{FrameDesc, ImageId, Lifetime};
use crate::graph::{Access, Plan};

/// Why a steady frame culls a pass (`specula graph` and `bench` show it).
pub const RAN_ONCE: &str = "once per scene: its output is kept from the first frame";

/// The first frame's and the steady frames' declarations, or None where no scheduled pass
/// can be skipped. An image that static passes alone write and a later pass reads becomes
/// persistent: the first frame leaves it in the state its first reader wants (`final`), and
/// steady frames start from that state (`initial`) without its passes.
pub fn steady_state(desc: &FrameDesc, plan: &Plan) -> Option<(FrameDesc, FrameDesc)> {
    let n = desc.images.len();
    let writes = |p: usize| {
        desc.passes[p]
            .uses
            .iter()
            .filter(|u| u.access.info().write)
            .map(|u| u.image)
    };
    let reads = |p: usize| {
        desc.passes[p]
            .uses
            .iter()
            .filter(|u| u.access.use_info(u.discard).reads())
            .map(|u| u.image)
    };
    // An image is dynamic when a scheduled pass that is not static writes it; a pass is
    // static when it is pure, reads only static images and writes no dynamic one. Each round
    // can only turn more passes dynamic, so this ends within a round per pass.
    let order: Vec<usize> = plan.order.iter().map(|p| p.0 as usize).collect();
    let mut is_static: Vec<bool> = order.iter().map(|&p| desc.passes[p].pure).collect();
    loop {
        let mut dynamic = vec![false; n];
        let mut written = vec![false; n];
        for (k, &p) in order.iter().enumerate() {
            for img in writes(p) {
                written[img.0 as usize] = true;
                dynamic[img.0 as usize] |= !is_static[k];
            }
        }
        // Imported images come from outside the graph: never static.
        for (i, d) in desc.images.iter().enumerate() {
            dynamic[i] |= !matches!(d.lifetime, Lifetime::Transient);
        }
        let mut changed = false;
        for (k, &p) in order.iter().enumerate() {
            let keep = is_static[k]
                && reads(p).all(|i| written[i.0 as usize] && !dynamic[i.0 as usize])
                && writes(p).all(|i| !dynamic[i.0 as usize]);
            changed |= keep != is_static[k];
            is_static[k] = keep;
        }
        if !changed {
            // Each static image with a dynamic reader, and the access it first reads it by.
            let mut persistent: Vec<Option<Access>> = vec![None; n];
            for (k, &p) in order.iter().enumerate() {
                if is_static[k] {
                    continue;
                }
                for u in &desc.passes[p].uses {
                    let i = u.image.0 as usize;
                    if written[i] && !dynamic[i] && persistent[i].is_none() {
                        persistent[i] = Some(u.access);
                    }
                }
            }
            if !is_static.iter().any(|&s| s) {
                return None;
            }
            return Some(split(desc, &order, &is_static, &persistent));
        }
    }
}

fn split(
    desc: &FrameDesc,
    order: &[usize],
    is_static: &[bool],
    persistent: &[Option<Access>],
) -> (FrameDesc, FrameDesc) {
    let mut first = desc.clone();
    let mut steady = desc.clone();
    for (i, access) in persistent.iter().enumerate() {
        if let Some(a) = *access {
            first.images[i].lifetime = Lifetime::Imported {
                initial: None,
                final_access: Some(a),
            };
            steady.images[i].lifetime = Lifetime::Imported {
                initial: Some(a),
                final_access: Some(a),
            };
        }
    }
    for (k, &p) in order.iter().enumerate() {
        if is_static[k] {
            steady.passes[p].disabled = Some(RAN_ONCE.to_string());
        }
    }
    (first, steady)
}

/// The images a steady frame keeps from the first (for reports and tests).
pub fn persistent_images(steady: &FrameDesc) -> Vec<ImageId> {
    steady
        .images
        .iter()
        .enumerate()
        .filter(|(_, d)| {
            matches!(
                d.lifetime,
                Lifetime::Imported {
                    initial: Some(_),
                    ..
                }
            )
        })
        .map(|(i, _)| ImageId(i as u32))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::declare::{ImageDesc, PassDesc, PassKind, Subresource};
    use crate::graph::{check_hazards, compile};
    use ash::vk;

    fn img(f: &mut FrameDesc, name: &str, mips: u32) -> ImageId {
        f.add_image(ImageDesc::transient(name, vk::Format::R8G8B8A8_UNORM, 8, 8).with_mips(mips))
    }

    /// A texture uploaded and mip-mapped, a target shaded from it and read back; and a
    /// mirror image drawn each frame, then mip-mapped (pure passes over a dynamic image).
    fn frame() -> (FrameDesc, ImageId, ImageId, ImageId) {
        let mut f = FrameDesc::new();
        let tex = img(&mut f, "tex", 2);
        let mirror = img(&mut f, "mirror", 2);
        let target = img(&mut f, "target", 1);
        f.add_pass(
            PassDesc::new("upload", PassKind::Upload)
                .discard_write(tex, Subresource::mip(0), Access::CopyDst)
                .pure(),
        );
        f.add_pass(
            PassDesc::new("mip tex", PassKind::Mipgen)
                .read(tex, Subresource::mip(0), Access::BlitSrc)
                .discard_write(tex, Subresource::mip(1), Access::BlitDst)
                .pure(),
        );
        f.add_pass(PassDesc::new("mirror", PassKind::Mirror).discard_write(
            mirror,
            Subresource::mip(0),
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("mip mirror", PassKind::Mipgen)
                .read(mirror, Subresource::mip(0), Access::BlitSrc)
                .discard_write(mirror, Subresource::mip(1), Access::BlitDst)
                .pure(),
        );
        let all = |f: &FrameDesc, i| Subresource::all(f.image(i));
        let (ta, ma) = (all(&f, tex), all(&f, mirror));
        f.add_pass(
            PassDesc::new("shade", PassKind::Shade)
                .read(tex, ta, Access::FragmentSampled)
                .read(mirror, ma, Access::FragmentSampled)
                .discard_write(target, Subresource::mip(0), Access::ColorAttachmentWrite),
        );
        f.add_pass(
            PassDesc::new("output", PassKind::Output)
                .read(target, Subresource::mip(0), Access::CopySrc)
                .root(),
        );
        (f, tex, mirror, target)
    }

    #[test]
    fn the_texture_is_made_once_and_the_mirror_every_frame() {
        let (f, tex, mirror, target) = frame();
        let plan = compile(&f).unwrap();
        let (first, steady) = steady_state(&f, &plan).expect("something to skip");
        let first_plan = compile(&first).unwrap();
        let steady_plan = compile(&steady).unwrap();
        check_hazards(&first, &first_plan).unwrap();
        check_hazards(&steady, &steady_plan).unwrap();
        assert_eq!(first_plan.order.len(), 6);
        let names: Vec<&str> = steady_plan
            .order
            .iter()
            .map(|p| steady.pass(*p).name.as_str())
            .collect();
        assert_eq!(names, ["mirror", "mip mirror", "shade", "output"]);
        assert!(steady_plan.culled.iter().all(|c| c.reason == RAN_ONCE));
        assert_eq!(persistent_images(&steady), vec![tex]);
        // The first frame leaves the texture as the shading reads it; no barrier touches it
        // in a steady frame (it starts in that state and nothing writes it).
        assert_eq!(
            first.image(tex).final_access(),
            Some(Access::FragmentSampled)
        );
        let touched = steady_plan
            .barriers
            .iter()
            .flatten()
            .chain(&steady_plan.final_barriers)
            .any(|b| b.image == tex);
        assert!(!touched);
        for i in [mirror, target] {
            assert_eq!(first.image(i).lifetime, Lifetime::Transient);
        }
    }

    #[test]
    fn a_frame_with_only_dynamic_passes_has_no_steady_state() {
        let mut f = FrameDesc::new();
        let target = img(&mut f, "target", 1);
        f.add_pass(PassDesc::new("shade", PassKind::Shade).discard_write(
            target,
            Subresource::mip(0),
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("output", PassKind::Output)
                .read(target, Subresource::mip(0), Access::CopySrc)
                .root(),
        );
        let plan = compile(&f).unwrap();
        assert!(steady_state(&f, &plan).is_none());
    }

    #[test]
    fn a_pure_pass_that_rewrites_a_dynamic_image_stays_dynamic_with_its_inputs() {
        // The upload feeds a pure pass that also writes an image a shading pass draws into:
        // neither may be skipped, since the shading overwrites what they wrote.
        let mut f = FrameDesc::new();
        let tex = img(&mut f, "tex", 1);
        let target = img(&mut f, "target", 1);
        f.add_pass(PassDesc::new("shade", PassKind::Shade).discard_write(
            target,
            Subresource::mip(0),
            Access::ColorAttachmentWrite,
        ));
        f.add_pass(
            PassDesc::new("upload", PassKind::Upload)
                .discard_write(tex, Subresource::mip(0), Access::CopyDst)
                .pure(),
        );
        f.add_pass(
            PassDesc::new("copy", PassKind::Mipgen)
                .read(tex, Subresource::mip(0), Access::BlitSrc)
                .write(target, Subresource::mip(0), Access::BlitDst)
                .pure(),
        );
        f.add_pass(
            PassDesc::new("output", PassKind::Output)
                .read(target, Subresource::mip(0), Access::CopySrc)
                .root(),
        );
        let plan = compile(&f).unwrap();
        let (_, steady) = steady_state(&f, &plan).expect("the upload is static");
        let plan = compile(&steady).unwrap();
        let names: Vec<&str> = plan
            .order
            .iter()
            .map(|p| steady.pass(*p).name.as_str())
            .collect();
        assert_eq!(names, ["shade", "copy", "output"]);
        check_hazards(&steady, &plan).unwrap();
    }
}
