//! An independent CPU hazard check. It replays a plan against the declared accesses with
//! a small model of Vulkan's execution and memory dependencies (per mip level and layer:
//! layout, last write with where it is available and visible, reads since) and reports
//! every RAW, WAR, WAW and layout problem. It shares nothing with the compiler but the
//! access table, so a bug in one shows up against the other.
//!
//! The model, following the synchronization chapter and the sync validation layer:
//! - a barrier applies to an earlier access if its source stages include the access's
//!   stages, or intersect the destination stages of a barrier that applied to it (a chain);
//! - a write becomes available once an applying barrier's source access includes it,
//!   and then visible to that barrier's destination (stage, access) pairs;
//! - a layout transition is a write: it must follow every earlier access, and is
//!   visible to its own barrier's destination;
//! - a read needs the last write visible to its stage and access (RAW); a write needs
//!   every read since the last write chained before its stage (WAR) or, with no reads
//!   in between, the last write visible to it (WAW).
//!
//! Barriers of one batch do not chain with each other, so a batch may touch a
//! subresource only once.

use std::collections::BTreeMap;

use ash::vk;

use crate::graph::access::{Access, WRITE_ACCESS};
use crate::graph::compile::{ImageBarrier, Plan};
use crate::graph::declare::{FrameDesc, ImageId, ImageUse, Lifetime, Subresource};

type Stages = vk::PipelineStageFlags2;
type Accesses = vk::AccessFlags2;

#[derive(Clone)]
struct Write {
    by: String,
    stage: Stages,
    access: Accesses,
    chain: Stages,
    available: bool,
    visible: Vec<(Stages, Accesses)>,
}

#[derive(Clone)]
struct Read {
    by: String,
    stage: Stages,
    chain: Stages,
}

#[derive(Clone)]
struct Sub {
    layout: vk::ImageLayout,
    defined: bool,
    write: Option<Write>,
    reads: Vec<Read>,
}

/// Stages a mask stands for, with the umbrella stages expanded.
fn stages(s: Stages) -> u64 {
    if s.contains(Stages::ALL_COMMANDS) {
        return !0;
    }
    let mut x = s.as_raw();
    if s.contains(Stages::ALL_TRANSFER) {
        x |= (Stages::COPY | Stages::BLIT | Stages::CLEAR | Stages::RESOLVE).as_raw();
    }
    if s.contains(Stages::ALL_GRAPHICS) {
        x |= (Stages::VERTEX_SHADER
            | Stages::FRAGMENT_SHADER
            | Stages::EARLY_FRAGMENT_TESTS
            | Stages::LATE_FRAGMENT_TESTS
            | Stages::COLOR_ATTACHMENT_OUTPUT)
            .as_raw();
    }
    x
}

/// Accesses a mask stands for, with the umbrella accesses expanded.
fn accesses(a: Accesses) -> u64 {
    let mut x = a.as_raw();
    if a.contains(Accesses::MEMORY_READ) {
        x |= !WRITE_ACCESS.as_raw();
    }
    if a.contains(Accesses::MEMORY_WRITE) {
        x |= WRITE_ACCESS.as_raw();
    }
    if a.contains(Accesses::SHADER_READ) {
        x |= (Accesses::SHADER_SAMPLED_READ | Accesses::SHADER_STORAGE_READ).as_raw();
    }
    if a.contains(Accesses::SHADER_WRITE) {
        x |= Accesses::SHADER_STORAGE_WRITE.as_raw();
    }
    x
}

fn has_stages(big: Stages, small: Stages) -> bool {
    stages(big) & small.as_raw() == small.as_raw()
}

fn has_access(big: Accesses, small: Accesses) -> bool {
    accesses(big) & small.as_raw() == small.as_raw()
}

/// The barrier's first scope includes an access in `stage`, directly or by a chain.
fn in_scope(src: Stages, stage: Stages, chain: Stages) -> bool {
    (!stage.is_empty() && has_stages(src, stage)) || stages(src) & stages(chain) != 0
}

/// Every (stage bit, access bit) is inside one visible pair.
fn visible(pairs: &[(Stages, Accesses)], stage: Stages, access: Accesses) -> bool {
    let bits = |x: u64| (0..64).map(|i| 1u64 << i).filter(move |b| x & b != 0);
    bits(stage.as_raw()).all(|s| {
        bits(access.as_raw()).all(|a| {
            pairs
                .iter()
                .any(|(ps, pa)| stages(*ps) & s != 0 && accesses(*pa) & a != 0)
        })
    })
}

fn sa(stage: Stages, access: Accesses) -> String {
    format!("{stage:?}/{access:?}")
}

struct Checker<'a> {
    desc: &'a FrameDesc,
    subs: BTreeMap<(ImageId, u32, u32), Sub>,
    problems: Vec<String>,
}

impl<'a> Checker<'a> {
    fn new(desc: &'a FrameDesc) -> Self {
        let mut subs = BTreeMap::new();
        for (i, img) in desc.images.iter().enumerate() {
            let start = match &img.lifetime {
                Lifetime::Imported {
                    initial: Some(a), ..
                } => after(*a),
                _ => Sub {
                    layout: vk::ImageLayout::UNDEFINED,
                    defined: false,
                    write: None,
                    reads: Vec::new(),
                },
            };
            for mip in 0..img.mip_levels {
                for layer in 0..img.layers {
                    subs.insert((ImageId(i as u32), mip, layer), start.clone());
                }
            }
        }
        Checker {
            desc,
            subs,
            problems: Vec::new(),
        }
    }

    fn report(&mut self, at: &str, key: (ImageId, u32, u32), what: String) {
        let name = &self.desc.image(key.0).name;
        self.problems.push(format!(
            "{at} image '{name}' mip {} layer {}: {what}",
            key.1, key.2
        ));
    }

    /// Applies one batch; `discards(key)` says whether the following pass discards it.
    fn batch(
        &mut self,
        at: &str,
        batch: &[ImageBarrier],
        discards: &dyn Fn((ImageId, u32, u32)) -> bool,
    ) {
        let mut seen = BTreeMap::new();
        for (n, b) in batch.iter().enumerate() {
            let Some(img) = self.desc.images.get(b.image.0 as usize) else {
                self.problems.push(format!(
                    "{at}: barrier {n} names image #{}, which does not exist",
                    b.image.0
                ));
                continue;
            };
            let r = b.range;
            if r.mip_count == 0
                || r.layer_count == 0
                || r.mip_end() > img.mip_levels
                || r.layer_end() > img.layers
            {
                self.problems.push(format!(
                    "{at}: barrier {n} has range {r:?} outside image '{}'",
                    img.name
                ));
                continue;
            }
            for mip in r.base_mip..r.mip_end() {
                for layer in r.base_layer..r.layer_end() {
                    let key = (b.image, mip, layer);
                    if seen.insert(key, n).is_some() {
                        self.report(
                            at,
                            key,
                            "two barriers in one batch (they do not chain)".into(),
                        );
                        continue;
                    }
                    self.barrier(at, key, b, discards(key));
                }
            }
        }
    }

    fn barrier(&mut self, at: &str, key: (ImageId, u32, u32), b: &ImageBarrier, discard_ok: bool) {
        let mut sub = self.subs[&key].clone();
        let mut problems = Vec::new();
        if b.old_layout != b.new_layout {
            if b.new_layout == vk::ImageLayout::UNDEFINED {
                problems.push("transition to UNDEFINED".to_string());
            }
            if b.old_layout == vk::ImageLayout::UNDEFINED {
                if sub.defined && !discard_ok {
                    problems.push(format!(
                        "old layout UNDEFINED drops contents in {:?} that are not discarded",
                        sub.layout
                    ));
                }
            } else if b.old_layout != sub.layout {
                problems.push(format!(
                    "transition from {:?}, but it is in {:?}",
                    b.old_layout, sub.layout
                ));
            }
            for r in &sub.reads {
                if !in_scope(b.src_stage, r.stage, r.chain) {
                    problems.push(format!(
                        "WAR: layout transition (src {:?}) not ordered after the read by {} ({:?})",
                        b.src_stage, r.by, r.stage
                    ));
                }
            }
            if let Some(w) = &sub.write {
                if !in_scope(b.src_stage, w.stage, w.chain) {
                    problems.push(format!(
                        "WAW: layout transition (src {:?}) not ordered after the write by {}",
                        b.src_stage, w.by
                    ));
                } else if !w.available && !has_access(b.src_access, w.access) {
                    problems.push(format!(
                        "layout transition before the write by {} ({}) is made available",
                        w.by,
                        sa(w.stage, w.access)
                    ));
                }
            }
            if b.old_layout == vk::ImageLayout::UNDEFINED {
                sub.defined = false;
            }
            sub.layout = b.new_layout;
            sub.reads.clear();
            sub.write = Some(Write {
                by: format!("the layout transition {at}"),
                stage: Stages::NONE,
                access: Accesses::NONE,
                chain: b.dst_stage,
                available: true,
                visible: vec![(b.dst_stage, b.dst_access)],
            });
        } else {
            if b.old_layout != sub.layout {
                problems.push(format!(
                    "barrier in layout {:?}, but it is in {:?}",
                    b.old_layout, sub.layout
                ));
            }
            if let Some(w) = &mut sub.write {
                if in_scope(b.src_stage, w.stage, w.chain) {
                    w.chain |= b.dst_stage;
                    if w.available || has_access(b.src_access, w.access) {
                        w.available = true;
                        w.visible.push((b.dst_stage, b.dst_access));
                    }
                }
            }
            for r in &mut sub.reads {
                if in_scope(b.src_stage, r.stage, r.chain) {
                    r.chain |= b.dst_stage;
                }
            }
        }
        for p in problems {
            self.report(at, key, p);
        }
        self.subs.insert(key, sub);
    }

    /// Checks one pass's uses against the state before it, then records them.
    fn pass(&mut self, name: &str, uses: &[ImageUse]) {
        let at = format!("pass '{name}'");
        let mut per_sub: BTreeMap<(ImageId, u32, u32), Vec<&ImageUse>> = BTreeMap::new();
        for u in uses {
            let r = u.range;
            for mip in r.base_mip..r.mip_end() {
                for layer in r.base_layer..r.layer_end() {
                    per_sub.entry((u.image, mip, layer)).or_default().push(u);
                }
            }
        }
        for (key, uses) in per_sub {
            let Some(sub) = self.subs.get(&key).cloned() else {
                self.problems.push(format!(
                    "{at}: uses image #{} mip {} layer {}, which does not exist",
                    key.0 .0, key.1, key.2
                ));
                continue;
            };
            let mut problems = Vec::new();
            for u in &uses {
                check_use(&sub, u.access, u.discard, &mut problems);
            }
            if uses
                .iter()
                .any(|u| u.access.info().layout != uses[0].access.info().layout)
            {
                problems.push("used in two layouts by one pass".to_string());
            }
            for p in problems {
                self.report(&at, key, p);
            }
            let sub = self.subs.get_mut(&key).expect("checked above");
            let (mut stage, mut access, mut write) = (Stages::NONE, Accesses::NONE, false);
            for u in &uses {
                let info = u.access.use_info(u.discard);
                stage |= info.stage;
                access |= info.access;
                write |= info.write;
            }
            if write {
                sub.defined = true;
                sub.reads.clear();
                sub.write = Some(Write {
                    by: at.clone(),
                    stage,
                    access: access & WRITE_ACCESS,
                    chain: Stages::NONE,
                    available: false,
                    visible: Vec::new(),
                });
            } else {
                sub.reads.push(Read {
                    by: at.clone(),
                    stage,
                    chain: Stages::NONE,
                });
            }
        }
    }

    /// After the final barriers: the image is as if `a` had been its last access.
    fn final_state(&mut self, key: (ImageId, u32, u32), a: Access) {
        let info = a.info();
        let sub = &self.subs[&key];
        let mut problems = Vec::new();
        if sub.layout != info.layout {
            problems.push(format!(
                "ends in {:?}, but its final state {a:?} needs {:?}",
                sub.layout, info.layout
            ));
        }
        let before_a =
            |r: &Read| has_stages(info.stage, r.stage) || has_stages(r.chain, info.stage);
        for r in sub.reads.iter().filter(|r| !before_a(r)) {
            problems.push(format!(
                "the read by {} ({:?}) is not ordered before the final {a:?}",
                r.by, r.stage
            ));
        }
        if let Some(w) = &sub.write {
            let needed = if info.write {
                info.access & WRITE_ACCESS
            } else {
                info.access
            };
            // A write that is itself within `a` is what the next frame assumes anyway.
            let as_a =
                info.write && has_stages(info.stage, w.stage) && has_access(info.access, w.access);
            let check = !info.write || sub.reads.is_empty();
            if check && !as_a && !visible(&w.visible, info.stage, needed) {
                problems.push(format!(
                    "the write by {} is not visible to the final {a:?}",
                    w.by
                ));
            }
        }
        for p in problems {
            self.report("end of frame:", key, p);
        }
    }
}

/// "Starts in a's state": as if `a` were the previous frame's last access.
fn after(a: Access) -> Sub {
    let info = a.info();
    if a == Access::Present {
        // Acquired: undefined, read by the engine outside the pipeline; the acquire
        // semaphore's wait at Present's stage is the chain that orders later work after it.
        return Sub {
            layout: vk::ImageLayout::UNDEFINED,
            defined: false,
            write: None,
            reads: vec![Read {
                by: "the presentation engine".into(),
                stage: Stages::NONE,
                chain: info.stage,
            }],
        };
    }
    let by = "the previous frame".to_string();
    if info.write {
        let write = Write {
            by,
            stage: info.stage,
            access: info.access & WRITE_ACCESS,
            chain: Stages::NONE,
            available: false,
            visible: Vec::new(),
        };
        Sub {
            layout: info.layout,
            defined: true,
            write: Some(write),
            reads: Vec::new(),
        }
    } else {
        let write = Write {
            by: by.clone(),
            stage: Stages::NONE,
            access: Accesses::NONE,
            chain: info.stage,
            available: true,
            visible: vec![(info.stage, info.access)],
        };
        Sub {
            layout: info.layout,
            defined: true,
            write: Some(write),
            reads: vec![Read {
                by,
                stage: info.stage,
                chain: Stages::NONE,
            }],
        }
    }
}

/// RAW, WAR, WAW and layout checks of one use against the state before the pass.
fn check_use(sub: &Sub, access: Access, discard: bool, problems: &mut Vec<String>) {
    let info = access.use_info(discard);
    if sub.layout != info.layout {
        problems.push(format!(
            "used as {access:?} in {:?}, but it is in {:?}",
            info.layout, sub.layout
        ));
    }
    let reads_old = info.reads() && !discard;
    if reads_old && !sub.defined {
        problems.push(format!(
            "read as {access:?} while its contents are undefined"
        ));
    }
    if reads_old {
        if let Some(w) = &sub.write {
            let read_bits = info.access & !WRITE_ACCESS;
            if !visible(&w.visible, info.stage, read_bits) {
                problems.push(format!(
                    "RAW: the write by {} is not visible to {}",
                    w.by,
                    sa(info.stage, read_bits)
                ));
            }
        }
    }
    if info.write {
        if !sub.reads.is_empty() {
            for r in sub
                .reads
                .iter()
                .filter(|r| !has_stages(r.chain, info.stage))
            {
                problems.push(format!(
                    "WAR: {access:?} is not ordered after the read by {} ({:?})",
                    r.by, r.stage
                ));
            }
        } else if let Some(w) = &sub.write {
            let write_bits = info.access & WRITE_ACCESS;
            if !visible(&w.visible, info.stage, write_bits) {
                problems.push(format!(
                    "WAW: {access:?} is not ordered after the write by {}",
                    w.by
                ));
            }
        }
    }
}

/// Replays `plan` and returns every problem as a one-line message naming the pass,
/// image, mip and layer.
pub fn check_hazards(desc: &FrameDesc, plan: &Plan) -> Result<(), Vec<String>> {
    let mut c = Checker::new(desc);
    if plan.barriers.len() != plan.order.len() {
        return Err(vec![format!(
            "the plan has {} barrier batches for {} passes",
            plan.barriers.len(),
            plan.order.len()
        )]);
    }
    for (&pid, batch) in plan.order.iter().zip(&plan.barriers) {
        let Some(pass) = desc.passes.get(pid.0 as usize) else {
            c.problems.push(format!(
                "the plan schedules pass #{}, which does not exist",
                pid.0
            ));
            continue;
        };
        if pass.disabled.is_some() {
            c.problems
                .push(format!("pass '{}' is disabled but scheduled", pass.name));
        }
        let discards = |(image, mip, layer): (ImageId, u32, u32)| {
            pass.uses
                .iter()
                .any(|u| u.discard && u.image == image && u.range.contains(mip, layer))
        };
        c.batch(&format!("before pass '{}'", pass.name), batch, &discards);
        c.pass(&pass.name, &pass.uses);
    }
    c.batch("end of frame:", &plan.final_barriers, &|_| false);
    for (i, img) in desc.images.iter().enumerate() {
        if let Some(a) = img.final_access() {
            let image = ImageId(i as u32);
            let all = Subresource::all(img);
            for mip in 0..all.mip_count {
                for layer in 0..all.layer_count {
                    c.final_state((image, mip, layer), a);
                }
            }
        }
    }
    if c.problems.is_empty() {
        Ok(())
    } else {
        Err(c.problems)
    }
}

#[cfg(test)]
mod tests {
    use ash::vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};

    use super::*;
    use crate::graph::compile::compile;
    use crate::graph::declare::{ImageDesc, PassDesc, PassKind};
    use crate::graph::fixtures::{mip_chain_5x3, present_frame};

    /// Compiles `f`, checks the plan is clean, then applies `mutate` and returns the problems.
    fn broken(f: &FrameDesc, mutate: impl FnOnce(&mut Plan)) -> Vec<String> {
        let mut plan = compile(f).unwrap();
        check_hazards(f, &plan).expect("the compiled plan is clean");
        mutate(&mut plan);
        check_hazards(f, &plan).expect_err("the mutation must be caught")
    }

    fn any(problems: &[String], parts: &[&str]) -> bool {
        problems
            .iter()
            .any(|p| parts.iter().all(|part| p.contains(part)))
    }

    #[test]
    fn catches_broken_mip_chain_plans() {
        let (f, _) = mip_chain_5x3();

        // The RAW barrier for level 2 before shading is gone.
        let p = broken(&f, |plan| {
            plan.barriers[3].remove(1);
        });
        assert!(
            any(
                &p,
                &[
                    "pass 'shade'",
                    "image 'tex' mip 2 layer 0",
                    "SHADER_READ_ONLY_OPTIMAL",
                    "TRANSFER_DST_OPTIMAL"
                ]
            ),
            "{p:?}"
        );

        // The upload's barrier waits on the wrong stage.
        let p = broken(&f, |plan| plan.barriers[1][0].src_stage = S::COMPUTE_SHADER);
        assert!(
            any(
                &p,
                &[
                    "before pass 'mip 1'",
                    "mip 0 layer 0",
                    "not ordered after the write by pass 'upload'"
                ]
            ),
            "{p:?}"
        );

        // ... or does not make the copy available.
        let p = broken(&f, |plan| plan.barriers[1][0].src_access = A::NONE);
        assert!(
            any(&p, &["before pass 'mip 1'", "mip 0", "made available"]),
            "{p:?}"
        );

        // The shading batch transitions to the wrong layout.
        let p = broken(&f, |plan| plan.barriers[3][0].new_layout = L::GENERAL);
        assert!(
            any(
                &p,
                &["pass 'shade'", "mip 1 layer 0", "but it is in GENERAL"]
            ),
            "{p:?}"
        );

        // Dropping level 1's blitted contents before it is read.
        let p = broken(&f, |plan| plan.barriers[2][0].old_layout = L::UNDEFINED);
        assert!(
            any(
                &p,
                &["before pass 'mip 2'", "mip 1", "UNDEFINED drops contents"]
            ),
            "{p:?}"
        );
        assert!(
            any(&p, &["pass 'mip 2'", "mip 1", "contents are undefined"]),
            "{p:?}"
        );

        // A transition from a layout the image is not in.
        let p = broken(&f, |plan| {
            plan.barriers[2][0].old_layout = L::COLOR_ATTACHMENT_OPTIMAL
        });
        assert!(
            any(&p, &["mip 1", "transition from COLOR_ATTACHMENT_OPTIMAL"]),
            "{p:?}"
        );

        // Visible to compute instead of fragment shading.
        let p = broken(&f, |plan| plan.barriers[3][1].dst_stage = S::COMPUTE_SHADER);
        assert!(
            any(
                &p,
                &[
                    "pass 'shade'",
                    "mip 2",
                    "RAW",
                    "not visible to FRAGMENT_SHADER"
                ]
            ),
            "{p:?}"
        );

        // The read-to-read transition of levels 0-1 no longer waits for the blits.
        let p = broken(&f, |plan| plan.barriers[3][0].src_stage = S::COPY);
        assert!(
            any(
                &p,
                &[
                    "before pass 'shade'",
                    "mip 0",
                    "WAR",
                    "read by pass 'mip 1'"
                ]
            ),
            "{p:?}"
        );
        assert!(
            any(
                &p,
                &[
                    "before pass 'shade'",
                    "mip 1",
                    "WAR",
                    "read by pass 'mip 2'"
                ]
            ),
            "{p:?}"
        );

        // Two barriers for one subresource in one batch do not chain.
        let p = broken(&f, |plan| {
            let b = plan.barriers[3][0].clone();
            plan.barriers[3].push(b);
        });
        assert!(any(&p, &["mip 0", "two barriers in one batch"]), "{p:?}");

        // Batches out of step with the passes.
        let p = broken(&f, |plan| {
            plan.barriers.pop();
        });
        assert!(any(&p, &["3 barrier batches for 4 passes"]), "{p:?}");
    }

    #[test]
    fn catches_missing_write_after_read_and_final_barriers() {
        let mut f = FrameDesc::new();
        let buf = f.add_image(ImageDesc::transient(
            "buf",
            vk::Format::R16G16B16A16_SFLOAT,
            4,
            4,
        ));
        let out = f.add_image(ImageDesc::imported(
            "out",
            vk::Format::R8G8B8A8_UNORM,
            4,
            4,
            Some(Access::FragmentSampled),
            Some(Access::FragmentSampled),
        ));
        let one = Subresource::mip(0);
        f.add_pass(PassDesc::new("fill", PassKind::Resolve).discard_write(
            buf,
            one,
            Access::ComputeStorageWrite,
        ));
        f.add_pass(
            PassDesc::new("read", PassKind::Resolve)
                .read(buf, one, Access::ComputeStorageRead)
                .root(),
        );
        f.add_pass(
            PassDesc::new("again", PassKind::Resolve)
                .write(buf, one, Access::ComputeStorageWrite)
                .root(),
        );
        f.add_pass(
            PassDesc::new("present", PassKind::Output)
                .read(buf, one, Access::ComputeStorageRead)
                .write(out, one, Access::ComputeStorageWrite),
        );

        let p = broken(&f, |plan| plan.barriers[2].clear());
        assert!(
            any(
                &p,
                &[
                    "pass 'again'",
                    "image 'buf' mip 0 layer 0",
                    "WAR",
                    "read by pass 'read'"
                ]
            ),
            "{p:?}"
        );

        // The WAR into `out` (last read by the previous frame) must wait for fragment shading.
        let p = broken(&f, |plan| {
            let b = plan.barriers[3]
                .iter_mut()
                .find(|b| b.image == out)
                .unwrap();
            b.src_stage = S::COMPUTE_SHADER;
        });
        assert!(any(&p, &["image 'out'", "the previous frame"]), "{p:?}");

        let p = broken(&f, |plan| plan.final_barriers.clear());
        assert!(
            any(&p, &["end of frame", "image 'out'", "ends in GENERAL"]),
            "{p:?}"
        );

        // The final transition does not make the storage write visible to fragment shaders.
        let p = broken(&f, |plan| plan.final_barriers[0].src_access = A::NONE);
        assert!(
            any(&p, &["end of frame", "image 'out'", "made available"]),
            "{p:?}"
        );
    }

    #[test]
    fn the_swapchain_image_waits_for_the_engine_and_ends_presented() {
        let (f, _, swapchain) = present_frame();
        fn first(plan: &mut Plan, swapchain: ImageId) -> &mut ImageBarrier {
            plan.barriers[1]
                .iter_mut()
                .find(|b| b.image == swapchain)
                .unwrap()
        }
        // Not chained to the acquire semaphore's wait: the transition may overtake the
        // presentation engine's read of the last frame.
        let p = broken(&f, |plan| first(plan, swapchain).src_stage = S::NONE);
        assert!(
            any(&p, &["image 'swapchain'", "WAR", "the presentation engine"]),
            "{p:?}"
        );
        // An acquired image may be in UNDEFINED: a transition from PRESENT_SRC is wrong.
        let p = broken(&f, |plan| {
            first(plan, swapchain).old_layout = L::PRESENT_SRC_KHR;
        });
        assert!(
            any(
                &p,
                &["image 'swapchain'", "transition from PRESENT_SRC_KHR"]
            ),
            "{p:?}"
        );
        let p = broken(&f, |plan| plan.final_barriers.clear());
        assert!(
            any(
                &p,
                &["end of frame", "ends in TRANSFER_DST_OPTIMAL", "Present"]
            ),
            "{p:?}"
        );
        // The blit's write not made available before the present semaphore.
        let p = broken(&f, |plan| plan.final_barriers[0].src_access = A::NONE);
        assert!(
            any(&p, &["end of frame", "image 'swapchain'", "made available"]),
            "{p:?}"
        );
    }

    #[test]
    fn chains_of_barriers_count() {
        // upload -> fragment read -> compute read: the compute barrier's source is the
        // fragment stage the first barrier waited into, not the copy.
        let mut f = FrameDesc::new();
        let img = f.add_image(ImageDesc::transient(
            "img",
            vk::Format::R8G8B8A8_UNORM,
            4,
            4,
        ));
        let one = Subresource::mip(0);
        f.add_pass(PassDesc::new("upload", PassKind::Mipgen).discard_write(
            img,
            one,
            Access::CopyDst,
        ));
        f.add_pass(
            PassDesc::new("frag", PassKind::Shade)
                .read(img, one, Access::FragmentSampled)
                .root(),
        );
        f.add_pass(
            PassDesc::new("comp", PassKind::Resolve)
                .read(img, one, Access::ComputeSampled)
                .root(),
        );
        let plan = compile(&f).unwrap();
        assert_eq!(plan.barriers[2][0].src_stage, S::FRAGMENT_SHADER);
        check_hazards(&f, &plan).unwrap();
        // Break the chain.
        let p = broken(&f, |plan| plan.barriers[2][0].src_stage = S::VERTEX_SHADER);
        assert!(
            any(&p, &["pass 'comp'", "RAW", "not visible to COMPUTE_SHADER"]),
            "{p:?}"
        );
        // An umbrella stage covers it too.
        let mut plan = compile(&f).unwrap();
        plan.barriers[2][0].src_stage = S::ALL_COMMANDS;
        check_hazards(&f, &plan).unwrap();
    }

    /// One line per image and pass, for failure messages.
    fn outline(f: &FrameDesc, plan: &Plan) -> String {
        let mut s = String::new();
        for img in &f.images {
            s += &format!(
                "image {} {}x{} {:?}\n",
                img.name, img.mip_levels, img.layers, img.lifetime
            );
        }
        for (i, p) in plan.order.iter().enumerate() {
            let pass = f.pass(*p);
            s += &format!("pass {} root={}\n", pass.name, pass.root);
            for u in &pass.uses {
                s += &format!(
                    "  use {} {:?} {:?} discard={}\n",
                    u.image.0, u.range, u.access, u.discard
                );
            }
            for b in &plan.barriers[i] {
                s += &format!("  barrier {b:?}\n");
            }
        }
        for b in &plan.final_barriers {
            s += &format!("final {b:?}\n");
        }
        s
    }

    /// Random frames: every plan that compiles passes the check, and removing any one of
    /// its barriers is caught (so no barrier is redundant and none goes unchecked).
    #[test]
    fn random_frames_agree_with_the_compiler() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rand = move |n: u32| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % u64::from(n)) as u32
        };
        let colour = [
            Access::BlitSrc,
            Access::BlitDst,
            Access::CopySrc,
            Access::CopyDst,
            Access::ClearDst,
            Access::ColorAttachmentWrite,
            Access::ColorAttachmentBlend,
            Access::FragmentSampled,
            Access::ComputeSampled,
            Access::ComputeStorageRead,
            Access::ComputeStorageWrite,
            Access::ComputeStorageReadWrite,
        ];
        let depth = [
            Access::DepthAttachmentWrite,
            Access::DepthAttachmentRead,
            Access::FragmentSampled,
            Access::CopySrc,
        ];
        let (mut compiled, mut removals) = (0, 0);
        for _ in 0..400 {
            let mut f = FrameDesc::new();
            for i in 0..3 {
                let img = ImageDesc::transient(format!("c{i}"), vk::Format::R8G8B8A8_UNORM, 8, 8)
                    .with_mips(1 + rand(3));
                f.add_image(if rand(3) == 0 { img.cube() } else { img });
            }
            f.add_image(ImageDesc::transient("z", vk::Format::D32_SFLOAT, 8, 8));
            let pick = |r: &mut dyn FnMut(u32) -> u32| {
                if r(3) == 0 {
                    None
                } else {
                    Some(colour[r(12) as usize])
                }
            };
            let (initial, final_access) = (pick(&mut rand), pick(&mut rand));
            f.add_image(
                ImageDesc::imported("p", vk::Format::R8G8B8A8_UNORM, 8, 8, initial, final_access)
                    .with_mips(2),
            );
            // Mostly start with every image cleared, so most frames compile.
            if rand(4) != 0 {
                let mut clear = PassDesc::new("clear", PassKind::Mipgen).root();
                for (i, img) in f.images.iter().enumerate() {
                    clear.uses.push(ImageUse {
                        image: ImageId(i as u32),
                        range: Subresource::all(img),
                        access: Access::ClearDst,
                        discard: true,
                    });
                }
                f.add_pass(clear);
            }
            for p in 0..(4 + rand(8)) {
                let mut pass = PassDesc::new(format!("p{p}"), PassKind::Shade);
                pass.root = rand(3) == 0;
                for _ in 0..(1 + rand(2)) {
                    let image = rand(5);
                    let img = &f.images[image as usize];
                    let base_mip = rand(img.mip_levels);
                    let base_layer = rand(img.layers);
                    let range = Subresource {
                        base_mip,
                        mip_count: 1 + rand(img.mip_levels - base_mip),
                        base_layer,
                        layer_count: 1 + rand(img.layers - base_layer),
                    };
                    let access = if image == 3 {
                        depth[rand(4) as usize]
                    } else {
                        colour[rand(12) as usize]
                    };
                    let discard = access.info().write && rand(2) == 0;
                    pass.uses.push(ImageUse {
                        image: ImageId(image),
                        range,
                        access,
                        discard,
                    });
                }
                f.add_pass(pass);
            }
            let Ok(plan) = compile(&f) else { continue };
            compiled += 1;
            if let Err(p) = check_hazards(&f, &plan) {
                panic!("{p:#?}\n{}", outline(&f, &plan));
            }
            let batches = plan.barriers.len();
            for i in 0..=batches {
                let n = if i < batches {
                    plan.barriers[i].len()
                } else {
                    plan.final_barriers.len()
                };
                for j in 0..n {
                    let mut broken = plan.clone();
                    let removed = if i < batches {
                        broken.barriers[i].remove(j)
                    } else {
                        broken.final_barriers.remove(j)
                    };
                    removals += 1;
                    // The compiler does not track which earlier reads are already chained
                    // into a final read's stage, so an end-of-frame execution dependency may
                    // be redundant. Nothing else may be.
                    let exec_only =
                        removed.src_access.is_empty() && removed.old_layout == removed.new_layout;
                    let tolerated = i == batches && exec_only;
                    assert!(
                        tolerated || check_hazards(&f, &broken).is_err(),
                        "removing {removed:?} went unnoticed\n{}",
                        outline(&f, &plan)
                    );
                }
            }
        }
        assert!(
            compiled > 200 && removals > 2000,
            "{compiled} plans, {removals} removals"
        );
    }
}
