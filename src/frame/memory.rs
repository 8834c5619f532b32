//! What a frame needs of device memory, estimated from its declaration before anything is
//! allocated, and the scene key that brings in most of it, so a scene that cannot fit the
//! device is refused naming that key (README, "Hostile input").

use super::FrameLayout;
use crate::assets::Assets;
use crate::gpu_scene::{DrawList, MeshSource};
use crate::graph::ImageId;
use crate::scene::Scene;

/// The largest readback staging buffer: the output is read back through it a band of rows
/// at a time (`passes::output`).
pub const READBACK_BAND_BYTES: u64 = 64 << 20;

pub use crate::budget::{budget, host_memory, HEAP_SHARE};
use crate::budget::{Ledger, Pools};

/// The parts of a frame's memory, each with the scene key that brings it in.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MemoryEstimate {
    /// Bytes of every image (all levels and layers), the readback buffer and the meshes.
    pub total: u64,
    /// (part, key, bytes): the frame's own images ("output"), mirror pre-passes
    /// ("mirrors"), textures, the environment, meshes; per key.
    pub parts: Vec<(&'static str, String, u64)>,
}

impl MemoryEstimate {
    /// The part with the most bytes, and in it the key with the most: (part, key, part's bytes).
    pub fn largest(&self) -> (&'static str, &str, u64) {
        let mut parts: Vec<(&'static str, u64)> = Vec::new();
        for (p, _, b) in &self.parts {
            match parts.iter_mut().find(|(q, _)| q == p) {
                Some((_, t)) => *t += b,
                None => parts.push((p, *b)),
            }
        }
        let (part, bytes) = parts
            .into_iter()
            .max_by_key(|&(_, b)| b)
            .unwrap_or(("output", 0));
        let key = self
            .parts
            .iter()
            .filter(|(p, _, _)| *p == part)
            .max_by_key(|(_, _, b)| *b)
            .map_or("output.width", |(_, k, _)| k.as_str());
        (part, key, bytes)
    }

    fn add(&mut self, part: &'static str, key: String, bytes: u64) {
        self.total += bytes;
        match self
            .parts
            .iter_mut()
            .find(|(p, k, _)| *p == part && *k == key)
        {
            Some((_, _, b)) => *b += bytes,
            None => self.parts.push((part, key, bytes)),
        }
    }
}

/// The memory `layout`'s frame and `draws`' meshes need, by part and key.
pub fn estimate(
    scene: &Scene,
    assets: &Assets,
    layout: &FrameLayout,
    draws: &DrawList,
) -> MemoryEstimate {
    let mut e = MemoryEstimate::default();
    let mut owner: Vec<Option<(&'static str, String)>> = vec![None; layout.desc.images.len()];
    let mut own = |id: ImageId, part: &'static str, key: String| {
        owner[id.0 as usize] = Some((part, key));
    };
    for (t, id) in layout.textures.iter().enumerate() {
        if let Some(id) = *id {
            own(id, "textures", texture_key(scene, assets, t));
        }
    }
    if let Some(env) = &layout.env {
        for id in env.images.ids() {
            own(id, "environment", "environment".into());
        }
    }
    for m in &layout.mirrors {
        let key = mirror_key(scene, m.object);
        for id in [m.color, m.depth] {
            own(id, "mirrors", key.clone());
        }
    }
    for (i, d) in layout.desc.images.iter().enumerate() {
        let (part, key) = owner[i].take().unwrap_or(("output", "output.width".into()));
        e.add(part, key, d.bytes());
    }
    let out = layout.desc.image(layout.bits.unwrap_or(layout.color));
    let whole = out.bytes();
    e.add(
        "output",
        "output.width".into(),
        whole.min(READBACK_BAND_BYTES),
    );
    for item in &draws.items {
        let mesh = match item.source {
            MeshSource::Builtin => &assets.meshes[item.object],
            MeshSource::Gltf(k) => &assets.gltf[k].mesh,
        };
        let bytes = std::mem::size_of_val(mesh.vertices.as_slice())
            + std::mem::size_of_val(mesh.indices.as_slice());
        let key = match item.source {
            MeshSource::Builtin => "mesh",
            MeshSource::Gltf(_) => "gltf",
        };
        e.add(
            "meshes",
            format!("objects[{}].{key}", item.object),
            bytes as u64,
        );
    }
    e
}

/// The key of a mirror's size: its material's `mirror_size` when set, else its `reflect`.
fn mirror_key(scene: &Scene, object: usize) -> String {
    match scene.objects[object].material {
        Some(m) if scene.materials[m].mirror_size > 0 => format!("materials[{m}].mirror_size"),
        Some(m) => format!("materials[{m}].reflect"),
        None => format!("objects[{object}]"),
    }
}

/// A scene texture's path key, or the object whose glTF file holds image `t`.
fn texture_key(scene: &Scene, assets: &Assets, t: usize) -> String {
    if t < scene.textures.len() {
        return format!("textures[{t}].path");
    }
    let o = assets
        .gltf
        .iter()
        .find(|g| g.texture == Some(t) || g.normal == Some(t))
        .map_or(0, |g| g.object);
    format!("objects[{o}].gltf")
}

impl MemoryEstimate {
    /// The estimate as device entries of a ledger.
    pub fn ledger(&self) -> Ledger {
        let mut l = Ledger::default();
        for (part, key, bytes) in &self.parts {
            l.device(part, key.clone(), *bytes);
        }
        l
    }
}

/// The memories a run on `gpu` is held against: the host's, and the device's largest heap
/// (`SPECULA_DEVICE_MEMORY`, in MiB, stands in for it), shared with the host on a CPU device.
pub fn pools(gpu: &crate::vk::Gpu) -> Result<Pools, crate::InputError> {
    Ok(Pools {
        host: host_memory(),
        heap: heap_override()?.unwrap_or_else(|| gpu.largest_device_heap()),
        cpu_device: gpu.props.device_type == ash::vk::PhysicalDeviceType::CPU,
    })
}

/// The run's ledger (`host`'s entries, what the loader planned) with the frame's `device`
/// estimate, against [`pools`] of `gpu`, before anything is allocated: over a budget, the
/// scene is refused in one line naming the key that takes most.
pub fn check(
    gpu: &crate::vk::Gpu,
    scene: &Scene,
    host: &Ledger,
    device: &Ledger,
) -> Result<(), crate::InputError> {
    let mut run = host.clone();
    run.extend(device);
    run.check(&pools(gpu)?)
        .map_err(|over| crate::InputError(scene.error_at(&over.key, over.to_string()).to_string()))
}

/// `SPECULA_DEVICE_MEMORY` (MiB): the size that stands in for the device's largest heap,
/// None when unset. A value that is not a whole number of MiB from 1, or whose bytes do not
/// fit in 64 bits (it wrapped around before), is refused.
pub fn heap_override() -> Result<Option<u64>, crate::InputError> {
    let Some(v) = &crate::config::Config::get().device_memory else {
        return Ok(None);
    };
    v.to_str()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .filter(|&mib| mib > 0)
        .and_then(|mib| mib.checked_mul(1 << 20))
        .map(Some)
        .ok_or_else(|| {
            crate::InputError(format!(
                "SPECULA_DEVICE_MEMORY: must be a whole number of MiB from 1 to {}, got {:?}",
                u64::MAX >> 20,
                v.to_string_lossy()
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_names_the_biggest_part_then_its_biggest_key() {
        let mut e = MemoryEstimate::default();
        e.add("output", "output.width".into(), 100);
        e.add("mirrors", "materials[0].reflect".into(), 60);
        e.add("mirrors", "materials[1].mirror_size".into(), 70);
        e.add("mirrors", "materials[0].reflect".into(), 20);
        assert_eq!(e.total, 250);
        assert_eq!(e.largest(), ("mirrors", "materials[0].reflect", 150));
        assert_eq!(budget(400), 300);
    }
}
