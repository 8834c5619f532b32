//! The one budget: how much of a memory a run may plan to use, and the one [`Ledger`] of what
//! a run plans to hold on the host and on the device, held against both together
//! ([`Ledger::check`]). Below the loader and the frame, so the loader needs no frame.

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

/// What a run plans to hold, entry by entry, on the host and on the device: one ledger per
/// run. The loader writes the host's part from the scene before anything large is made (the
/// textures' and the environment's decoded texels from their headers, a source once however
/// many entries name it; procedural textures; KTX containers over all faces and levels;
/// subdivided meshes; the overlays' passes; a composite's held renders), and the frame adds
/// the device's part from its declaration before anything is allocated (`frame::memory`,
/// `frame::composite`). [`Ledger::check`] holds it against [`Pools`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ledger {
    pub entries: Vec<Entry>,
}

/// One line of a [`Ledger`]: a part of the run ("textures", "meshes", "output", ...), the
/// scene key that brings it in, and its bytes on the host and on the device.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub part: &'static str,
    pub key: String,
    pub host: u64,
    pub device: u64,
}

/// The memories a run's [`Ledger`] is held against (their whole sizes: the budget of each is
/// [`budget`] of it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pools {
    /// [`host_memory`].
    pub host: u64,
    /// The device's largest device-local heap (or `SPECULA_DEVICE_MEMORY`); `u64::MAX`
    /// before a device is chosen.
    pub heap: u64,
    /// A CPU device (lavapipe), whose device memory is host memory: the device's bytes are
    /// counted against the host's budget too, with the host's own.
    pub cpu_device: bool,
}

impl Pools {
    /// The host alone (the loader, before a device is chosen).
    pub fn host_only() -> Self {
        Pools {
            host: host_memory(),
            heap: u64::MAX,
            cpu_device: false,
        }
    }
}

/// Which budget a ledger broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pool {
    /// The device's heap, by the device's bytes alone.
    Device,
    /// The host's memory, by the host's bytes alone.
    Host,
    /// The host's memory, by the host's and a CPU device's bytes together.
    Shared,
}

/// A ledger over a budget: the pool, the bytes it needs of it and the budget (and whole size)
/// of the pool, the part that takes most of those bytes, the key in that part that takes
/// most and that key's bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Over {
    pub pool: Pool,
    pub need: u64,
    pub budget: u64,
    pub size: u64,
    pub part: &'static str,
    pub part_bytes: u64,
    pub key: String,
    pub key_bytes: u64,
}

impl std::fmt::Display for Over {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mib = |b: u64| b.div_ceil(1 << 20);
        let (a, b) = HEAP_SHARE;
        match self.pool {
            Pool::Device => write!(
                f,
                "the frame needs about {} MiB of device memory ({}: {} MiB), more than {a}/{b} of the device's largest heap ({} of {} MiB)",
                mib(self.need),
                self.part,
                mib(self.part_bytes),
                mib(self.budget),
                mib(self.size)
            ),
            Pool::Host => write!(
                f,
                "the {} need about {} MiB of host memory (this one {} MiB; the run {} MiB in all), more than {a}/{b} of the host's memory ({} MiB)",
                self.part,
                mib(self.part_bytes),
                mib(self.key_bytes),
                mib(self.need),
                mib(self.budget)
            ),
            Pool::Shared => write!(
                f,
                "the run needs about {} MiB of host memory, the device's with the host's (a CPU device's memory is host memory; {}: {} MiB, this one {} MiB), more than {a}/{b} of the host's memory ({} MiB)",
                mib(self.need),
                self.part,
                mib(self.part_bytes),
                mib(self.key_bytes),
                mib(self.budget)
            ),
        }
    }
}

impl Ledger {
    /// Adds `bytes` of host memory for `key` in `part`.
    pub fn host(&mut self, part: &'static str, key: impl Into<String>, bytes: u64) {
        self.add(part, key.into(), bytes, 0);
    }

    /// Adds `bytes` of device memory for `key` in `part`.
    pub fn device(&mut self, part: &'static str, key: impl Into<String>, bytes: u64) {
        self.add(part, key.into(), 0, bytes);
    }

    fn add(&mut self, part: &'static str, key: String, host: u64, device: u64) {
        match self
            .entries
            .iter_mut()
            .find(|e| e.part == part && e.key == key)
        {
            Some(e) => {
                e.host = e.host.saturating_add(host);
                e.device = e.device.saturating_add(device);
            }
            None => self.entries.push(Entry {
                part,
                key,
                host,
                device,
            }),
        }
    }

    /// Every entry of `other` added to this ledger.
    pub fn extend(&mut self, other: &Ledger) {
        for e in &other.entries {
            self.add(e.part, e.key.clone(), e.host, e.device);
        }
    }

    pub fn host_total(&self) -> u64 {
        self.entries.iter().fold(0, |t, e| t.saturating_add(e.host))
    }

    pub fn device_total(&self) -> u64 {
        self.entries
            .iter()
            .fold(0, |t, e| t.saturating_add(e.device))
    }

    /// By `bytes` of each entry: the part with the most, its bytes, and in it the key with the
    /// most and its bytes (the first of equals, in the order the entries were added).
    pub fn largest(&self, bytes: impl Fn(&Entry) -> u64) -> (&'static str, u64, &str, u64) {
        let mut parts: Vec<(&'static str, u64)> = Vec::new();
        for e in &self.entries {
            match parts.iter_mut().find(|(p, _)| *p == e.part) {
                Some((_, t)) => *t = t.saturating_add(bytes(e)),
                None => parts.push((e.part, bytes(e))),
            }
        }
        let first_max = |best: Option<(usize, u64)>, (i, b): (usize, u64)| match best {
            Some((_, m)) if m >= b => best,
            _ => Some((i, b)),
        };
        let Some((p, part_bytes)) = parts
            .iter()
            .map(|&(_, b)| b)
            .enumerate()
            .fold(None, first_max)
        else {
            return ("output", 0, "output.width", 0);
        };
        let part = parts[p].0;
        let in_part: Vec<&Entry> = self.entries.iter().filter(|e| e.part == part).collect();
        let (k, key_bytes) = in_part
            .iter()
            .map(|e| bytes(e))
            .enumerate()
            .fold(None, first_max)
            .unwrap_or((0, 0));
        (part, part_bytes, in_part[k].key.as_str(), key_bytes)
    }

    /// The ledger against `pools`: the device's bytes within [`budget`] of the heap, the
    /// host's within [`budget`] of the host's memory and, on a CPU device, the two together
    /// within that too (the device's memory is the host's). The first broken is said.
    pub fn check(&self, pools: &Pools) -> Result<(), Over> {
        let over = |pool, need: u64, size: u64, bytes: &dyn Fn(&Entry) -> u64| {
            let b = budget(size);
            if need <= b {
                return Ok(());
            }
            let (part, part_bytes, key, key_bytes) = self.largest(bytes);
            Err(Over {
                pool,
                need,
                budget: b,
                size,
                part,
                part_bytes,
                key: key.to_owned(),
                key_bytes,
            })
        };
        let (host, device) = (self.host_total(), self.device_total());
        over(Pool::Device, device, pools.heap, &|e| e.device)?;
        over(Pool::Host, host, pools.host, &|e| e.host)?;
        if pools.cpu_device {
            over(
                Pool::Shared,
                host.saturating_add(device),
                pools.host,
                &|e| e.host.saturating_add(e.device),
            )?;
        }
        Ok(())
    }

    /// The host's bytes still free within [`budget`] of `pools.host` (on a CPU device, the
    /// device's bytes taken from it too).
    pub fn host_left(&self, pools: &Pools) -> u64 {
        let used = if pools.cpu_device {
            self.host_total().saturating_add(self.device_total())
        } else {
            self.host_total()
        };
        budget(pools.host).saturating_sub(used)
    }
}

/// Host bytes held for each overlay beyond its declaration: its pass (pipeline, descriptor
/// set, vertex data) and its share of the frame's bookkeeping. 2,000 overlays took about
/// 0.47 MB of host memory each; counted as 1 MiB.
pub const OVERLAY_HOST_BYTES: u64 = 1 << 20;

/// Host bytes one subdivided triangle may take while it is made: the subdivided mesh's
/// attributes (position, normal, uv, tangent: 48 bytes a vertex; a subdivided triangle's
/// grid shares its vertices, about half a vertex a triangle, counted as one for the vectors'
/// growth) and indices (12 bytes), then the same again as interleaved upload data.
pub const SUBDIVIDED_TRIANGLE_BYTES: u64 = 2 * (48 + 12);

#[cfg(test)]
mod tests {
    use super::*;

    fn pools(host: u64, heap: u64, cpu_device: bool) -> Pools {
        Pools {
            host,
            heap,
            cpu_device,
        }
    }

    #[test]
    fn each_pool_is_held_to_three_quarters_and_a_cpu_device_shares_the_host() {
        let mut l = Ledger::default();
        l.host("textures", "textures[0].path", 300);
        l.device("output", "output.width", 300);
        // Apart, each fits its 3/4 of 400.
        assert_eq!(l.check(&pools(400, 400, false)), Ok(()));
        // On a CPU device the two together (600) are over 3/4 of the host's 400.
        let e = l.check(&pools(400, 400, true)).unwrap_err();
        assert_eq!((e.pool, e.need, e.budget), (Pool::Shared, 600, 300));
        assert_eq!(e.part, "textures");
        // Within 3/4 of 800 both ways.
        assert_eq!(l.check(&pools(800, 400, true)), Ok(()));
        // The device is checked first, by the device's bytes alone.
        let e = l.check(&pools(400, 200, true)).unwrap_err();
        assert_eq!(
            (e.pool, e.need, e.budget, e.size),
            (Pool::Device, 300, 150, 200)
        );
        assert_eq!((e.part, e.key.as_str()), ("output", "output.width"));
        let e = l.check(&pools(200, 400, false)).unwrap_err();
        assert_eq!(e.pool, Pool::Host);
        assert!(
            e.to_string()
                .contains("the textures need about 1 MiB of host memory"),
            "{e}"
        );
    }

    #[test]
    fn largest_takes_the_biggest_part_then_its_first_biggest_key() {
        let mut l = Ledger::default();
        l.device("output", "output.width", 100);
        l.device("mirrors", "materials[0].reflect", 60);
        l.device("mirrors", "materials[1].mirror_size", 80);
        l.device("mirrors", "materials[0].reflect", 20);
        l.host("textures", "textures[0].path", 7);
        l.host("textures", "textures[1].path", 7);
        assert_eq!(l.device_total(), 260);
        assert_eq!(
            l.largest(|e| e.device),
            ("mirrors", 160, "materials[0].reflect", 80)
        );
        // Equal keys: the first added.
        assert_eq!(
            l.largest(|e| e.host),
            ("textures", 14, "textures[0].path", 7)
        );
        assert_eq!(l.host_left(&pools(40, 0, false)), 30 - 14);
        assert_eq!(l.host_left(&pools(400, 0, true)), 300 - 274);
    }
}
