//! The one budget: how much of a memory a run may plan to use, for the frame's device memory
//! (`frame::memory`, against the device's largest heap) and for the textures decoded on the
//! host (`assets`, against the host's memory). Below both, so the loader needs no frame.

/// The part of the device's largest heap a frame may plan to use: the rest is the margin
/// for what the estimate leaves out (driver alignment and padding, pipelines, descriptor
/// pools, upload staging) and, on a CPU driver, for the process's own memory.
pub const HEAP_SHARE: (u64, u64) = (3, 4);

/// The host's memory a run may plan to use: the physical memory, or the address-space limit
/// (`ulimit -v`, `prlimit --as`) where that is lower.
pub fn host_memory() -> u64 {
    // SAFETY: getrlimit only reads the process's limits.
    let limit = unsafe {
        let mut r = libc::rlimit {
            rlim_cur: libc::RLIM_INFINITY,
            rlim_max: libc::RLIM_INFINITY,
        };
        let ok = libc::getrlimit(libc::RLIMIT_AS, &mut r) == 0;
        if ok && r.rlim_cur != libc::RLIM_INFINITY {
            r.rlim_cur
        } else {
            u64::MAX
        }
    };
    crate::vk::context::physical_memory()
        .unwrap_or(u64::MAX)
        .min(limit)
}

/// The device budget for a frame: [`HEAP_SHARE`] of `heap` bytes.
pub fn budget(heap: u64) -> u64 {
    heap / HEAP_SHARE.1 * HEAP_SHARE.0
}
