//! Barrier placement: replay the scheduled passes over per-subresource state and emit,
//! before each pass, one batch of synchronization2 image barriers, merged into
//! rectangular ranges.
//!
//! The rules (vk-sync's, applied per mip level and layer):
//! - RAW: src = the write's stage and access, dst = the reader's.
//! - WAW: src = the earlier write, dst = the new write.
//! - WAR: execution only, src = every stage that read since the last write. The write
//!   itself is ordered through the chain of the barriers those reads waited on.
//! - A layout change is a transition barrier; one after reads waits for the readers.
//! - A read in a stage the last write is not yet visible to gets a visibility barrier.
//! - `discard`, a transient's first use and undefined imports transition from UNDEFINED.

use ash::vk;

use crate::graph::access::{Access, AccessInfo, WRITE_ACCESS};
use crate::graph::compile::{GraphError, ImageBarrier, SubIndex};
use crate::graph::declare::{FrameDesc, ImageId, Lifetime, PassId, Subresource};

type Stages = vk::PipelineStageFlags2;
type Accesses = vk::AccessFlags2;

/// What one pass (or the end of the frame) does to one subresource: every use of it
/// in the pass combined.
#[derive(Clone, Copy)]
struct Target {
    stage: Stages,
    access: Accesses,
    layout: vk::ImageLayout,
    write: bool,
    /// Reads the old contents (so they must exist and be visible).
    reads_old: bool,
    discard: bool,
    /// The first use's access, for error messages.
    first: Access,
}

impl Target {
    fn new(access: Access, discard: bool) -> Self {
        Self::with(access, access.use_info(discard), discard)
    }

    /// The end-of-frame state: the access itself, no attachment load.
    fn state(access: Access) -> Self {
        Self::with(access, access.info(), false)
    }

    fn with(first: Access, info: AccessInfo, discard: bool) -> Self {
        Target {
            stage: info.stage,
            access: info.access,
            layout: info.layout,
            write: info.write,
            reads_old: info.reads() && !discard,
            discard,
            first,
        }
    }

    /// A second use of the same subresource in the same pass (same layout).
    fn merge(&mut self, other: Target) {
        self.stage |= other.stage;
        self.access |= other.access;
        self.write |= other.write;
        self.reads_old |= other.reads_old;
        // Old contents may only be dropped if no use of them keeps them.
        self.discard &= other.discard;
    }
}

/// The synchronization state of one subresource.
#[derive(Clone)]
struct SubState {
    layout: vk::ImageLayout,
    /// The contents are defined (written, or imported with an initial state).
    defined: bool,
    /// The last write, until a barrier makes it available.
    unflushed: Option<(Stages, Accesses)>,
    /// A write or layout transition happened that later reads must be made visible to.
    written: bool,
    /// Destination stages of the barriers since the last write or transition: a later
    /// barrier whose source includes one of them chains behind it.
    chain: Stages,
    /// (stage, access) pairs the last write or transition is visible to.
    visible: Vec<(Stages, Accesses)>,
    /// Stages that read since the last write or transition.
    readers: Stages,
}

impl SubState {
    fn undefined() -> Self {
        SubState {
            layout: vk::ImageLayout::UNDEFINED,
            defined: false,
            unflushed: None,
            written: false,
            chain: Stages::NONE,
            visible: Vec::new(),
            readers: Stages::NONE,
        }
    }

    /// "Starts in a's state": as if `a` were the last access of the previous frame.
    fn after(a: Access) -> Self {
        let info = a.info();
        if a == Access::Present {
            // Acquired: the presentation engine read it last, and the acquire semaphore's wait
            // (at Present's stage) chains that read to the first barrier. Its contents are
            // undefined, and on a new swapchain so is its layout.
            return SubState {
                written: true,
                chain: info.stage,
                readers: info.stage,
                ..Self::undefined()
            };
        }
        let mut st = SubState {
            layout: info.layout,
            defined: true,
            written: true,
            ..Self::undefined()
        };
        if info.write {
            st.unflushed = Some((info.stage, info.access));
        } else {
            // Visible to `a` only; a read in another stage still needs a barrier.
            st.chain = info.stage;
            st.visible.push((info.stage, info.access));
            st.readers = info.stage;
        }
        st
    }

    fn visible_to(&self, stage: Stages, access: Accesses) -> bool {
        covers(&self.visible, stage, access)
    }
}

/// Every (stage bit, access bit) of `stage` x `access` lies inside one of the pairs.
fn covers(pairs: &[(Stages, Accesses)], stage: Stages, access: Accesses) -> bool {
    bits(stage.as_raw()).all(|s| {
        bits(access.as_raw()).all(|a| {
            pairs
                .iter()
                .any(|(ps, pa)| ps.as_raw() & s != 0 && pa.as_raw() & a != 0)
        })
    })
}

fn bits(x: u64) -> impl Iterator<Item = u64> {
    (0..64).map(|i| 1u64 << i).filter(move |b| x & b != 0)
}

/// A per-subresource barrier before it is merged into a range.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Key {
    src_stage: Stages,
    src_access: Accesses,
    dst_stage: Stages,
    dst_access: Accesses,
    old_layout: vk::ImageLayout,
    new_layout: vk::ImageLayout,
}

/// The barrier a subresource in state `st` needs before `t`, if any.
fn barrier_for(st: &SubState, t: &Target) -> Option<Key> {
    let transition = t.discard || st.layout != t.layout;
    let (mut src_stage, mut src_access) = (Stages::NONE, Accesses::NONE);
    if transition || t.write {
        // Must follow every earlier access: flush an unflushed write (RAW/WAW) ...
        if let Some((s, a)) = st.unflushed {
            src_stage |= s;
            src_access |= a;
        } else if st.written && st.readers.is_empty() {
            src_stage |= st.chain;
        }
        // ... and wait for every read since (WAR, execution only).
        src_stage |= st.readers;
    } else if t.reads_old && st.written && !st.visible_to(t.stage, t.access) {
        match st.unflushed {
            Some((s, a)) => {
                src_stage |= s;
                src_access |= a;
            }
            // Already available: make it visible to this stage too, chained behind the
            // barrier that flushed it.
            None => src_stage |= st.chain,
        }
    } else {
        return None;
    }
    if !transition && src_stage.is_empty() {
        return None;
    }
    // A pure write after reads, in the same layout, is an execution dependency only.
    let exec_only = src_access.is_empty() && !transition && !t.reads_old;
    Some(Key {
        src_stage,
        src_access,
        dst_stage: t.stage,
        dst_access: if exec_only { Accesses::NONE } else { t.access },
        old_layout: if t.discard {
            vk::ImageLayout::UNDEFINED
        } else {
            st.layout
        },
        new_layout: t.layout,
    })
}

/// The state after barrier `b` (if any) and then the access `t`.
fn apply(st: &mut SubState, b: Option<&Key>, t: Option<&Target>) {
    if let Some(b) = b {
        if b.old_layout != b.new_layout {
            // The transition is itself a write, made visible to the barrier's destination.
            st.layout = b.new_layout;
            st.unflushed = None;
            st.written = true;
            st.chain = b.dst_stage;
            st.visible = vec![(b.dst_stage, b.dst_access)];
            st.readers = Stages::NONE;
            if b.old_layout == vk::ImageLayout::UNDEFINED {
                st.defined = false;
            }
        } else {
            if let Some((s, a)) = st.unflushed {
                if b.src_stage.contains(s) && b.src_access.contains(a) {
                    st.unflushed = None;
                }
            }
            st.chain |= b.dst_stage;
            if st.unflushed.is_none() && !b.dst_access.is_empty() {
                st.visible.push((b.dst_stage, b.dst_access));
            }
        }
    }
    let Some(t) = t else { return };
    if t.write {
        *st = SubState {
            layout: st.layout,
            defined: true,
            unflushed: Some((t.stage, t.access)),
            written: true,
            chain: Stages::NONE,
            visible: Vec::new(),
            readers: Stages::NONE,
        };
    } else {
        st.readers |= t.stage;
    }
}

/// The barrier that leaves a subresource as if `a` had been its last access.
fn final_barrier(st: &SubState, a: Access) -> Option<Key> {
    let t = Target::state(a);
    if st.layout == t.layout {
        if t.write {
            // The next frame waits on `a`'s stage and flushes `a`'s write access. That
            // covers an unflushed write inside `a` (its write part), or reads inside `a`'s
            // stage (the write they read is available already).
            let already = if st.readers.is_empty() {
                st.unflushed.is_some_and(|(s, acc)| {
                    t.stage.contains(s) && t.access.contains(acc & WRITE_ACCESS)
                })
            } else {
                t.stage.contains(st.readers)
            };
            if already {
                return None;
            }
        } else {
            // The next frame assumes: visible to `a`, and every reader inside `a`'s stage.
            let visible = !st.written || st.visible_to(t.stage, t.access);
            if visible && t.stage.contains(st.readers) {
                return None;
            }
            let (mut src_stage, mut src_access) = (st.readers, Accesses::NONE);
            if !visible {
                match st.unflushed {
                    Some((s, acc)) => {
                        src_stage |= s;
                        src_access |= acc;
                    }
                    None => src_stage |= st.chain,
                }
            }
            return Some(Key {
                src_stage,
                src_access,
                dst_stage: t.stage,
                dst_access: t.access,
                old_layout: st.layout,
                new_layout: st.layout,
            });
        }
    }
    barrier_for(st, &t)
}

/// Merges per-subresource barriers, pushed in (image, mip, layer) order, into rectangles:
/// contiguous layers within a mip, then contiguous mips with the same layer run.
#[derive(Default)]
struct Merger {
    /// Layer runs: (image, mip, first layer, layer count, barrier).
    runs: Vec<(ImageId, u32, u32, u32, Key)>,
}

impl Merger {
    fn push(&mut self, image: ImageId, mip: u32, layer: u32, k: Key) {
        if let Some(r) = self.runs.last_mut() {
            if r.0 == image && r.1 == mip && r.2 + r.3 == layer && r.4 == k {
                r.3 += 1;
                return;
            }
        }
        self.runs.push((image, mip, layer, 1, k));
    }

    fn finish(self) -> Vec<ImageBarrier> {
        let mut out: Vec<ImageBarrier> = Vec::new();
        // Barriers (indices into `out`) that end at the previous / current mip of one image.
        let (mut previous, mut current) = (Vec::new(), Vec::new());
        let mut at = None;
        for (image, mip, layer, count, k) in self.runs {
            if at != Some((image, mip)) {
                let next_mip = matches!(at, Some((i, m)) if i == image && m + 1 == mip);
                previous = if next_mip {
                    std::mem::take(&mut current)
                } else {
                    Vec::new()
                };
                current.clear();
                at = Some((image, mip));
            }
            // Runs of one mip start at distinct layers, so at most one matches.
            let above = previous.iter().position(|&j: &usize| {
                let b: &ImageBarrier = &out[j];
                b.range.base_layer == layer && b.range.layer_count == count && same(b, &k)
            });
            match above {
                Some(p) => {
                    let j = previous.swap_remove(p);
                    out[j].range.mip_count += 1;
                    current.push(j);
                }
                None => {
                    out.push(ImageBarrier {
                        image,
                        range: Subresource {
                            base_mip: mip,
                            mip_count: 1,
                            base_layer: layer,
                            layer_count: count,
                        },
                        src_stage: k.src_stage,
                        src_access: k.src_access,
                        dst_stage: k.dst_stage,
                        dst_access: k.dst_access,
                        old_layout: k.old_layout,
                        new_layout: k.new_layout,
                    });
                    current.push(out.len() - 1);
                }
            }
        }
        out
    }
}

fn same(b: &ImageBarrier, k: &Key) -> bool {
    b.src_stage == k.src_stage
        && b.src_access == k.src_access
        && b.dst_stage == k.dst_stage
        && b.dst_access == k.dst_access
        && b.old_layout == k.old_layout
        && b.new_layout == k.new_layout
}

pub(super) type Batches = (Vec<Vec<ImageBarrier>>, Vec<ImageBarrier>);

pub(super) fn place(
    desc: &FrameDesc,
    subs: &SubIndex,
    order: &[PassId],
) -> Result<Batches, GraphError> {
    let mut state: Vec<SubState> = Vec::with_capacity(subs.total());
    for img in &desc.images {
        let start = match &img.lifetime {
            Lifetime::Imported {
                initial: Some(a), ..
            } => SubState::after(*a),
            _ => SubState::undefined(),
        };
        state.resize(state.len() + (img.mip_levels * img.layers) as usize, start);
    }

    // Which pass last touched a subresource, and where its combined target sits.
    let mut stamp = vec![0u32; subs.total()];
    let mut slot = vec![0usize; subs.total()];
    let mut entries: Vec<(usize, ImageId, u32, u32, Target)> = Vec::new();
    let mut batches = Vec::with_capacity(order.len());

    for (i, &pid) in order.iter().enumerate() {
        let pass = desc.pass(pid);
        let mark = i as u32 + 1;
        entries.clear();
        for u in &pass.uses {
            let t = Target::new(u.access, u.discard);
            for (mip, layer, s) in subs.range(u.image, u.range) {
                if stamp[s] == mark {
                    let e = &mut entries[slot[s]].4;
                    if e.layout != t.layout {
                        return Err(GraphError::ConflictingLayouts {
                            pass: pass.name.clone(),
                            image: desc.image(u.image).name.clone(),
                            mip,
                            layer,
                            first: e.first,
                            second: u.access,
                        });
                    }
                    e.merge(t);
                } else {
                    stamp[s] = mark;
                    slot[s] = entries.len();
                    entries.push((s, u.image, mip, layer, t));
                }
            }
        }
        // Flat indices sort by (image, mip, layer): the order the merger needs.
        entries.sort_unstable_by_key(|e| e.0);
        let mut merger = Merger::default();
        for (s, image, mip, layer, t) in &entries {
            let st = &mut state[*s];
            if t.reads_old && !st.defined {
                return Err(GraphError::ReadBeforeWrite {
                    pass: pass.name.clone(),
                    image: desc.image(*image).name.clone(),
                    mip: *mip,
                    layer: *layer,
                });
            }
            let key = barrier_for(st, t);
            apply(st, key.as_ref(), Some(t));
            if let Some(k) = key {
                merger.push(*image, *mip, *layer, k);
            }
        }
        batches.push(merger.finish());
    }

    let mut merger = Merger::default();
    for (i, img) in desc.images.iter().enumerate() {
        let Some(a) = img.final_access() else {
            continue;
        };
        let image = ImageId(i as u32);
        for (mip, layer, s) in subs.range(image, Subresource::all(img)) {
            let key = final_barrier(&state[s], a);
            apply(&mut state[s], key.as_ref(), None);
            if let Some(k) = key {
                merger.push(image, mip, layer, k);
            }
        }
    }
    Ok((batches, merger.finish()))
}
