//! Run-time compilation of the specialized shaders (build.rs embeds their expanded GLSL): one
//! SPIR-V module per set of defines, translated by naga the first time a pipeline asks for it
//! and kept for the life of the process.

use crate::naga_spirv::Error;
use anyhow::{anyhow, Result};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, OnceLock};

/// A shader's defines, in name order (the cache key and naga's input alike).
pub type Defines = BTreeMap<&'static str, u32>;

type Key = (&'static str, Vec<(&'static str, u32)>);

fn cache() -> &'static Mutex<BTreeMap<Key, Arc<[u8]>>> {
    static CACHE: OnceLock<Mutex<BTreeMap<Key, Arc<[u8]>>>> = OnceLock::new();
    CACHE.get_or_init(Default::default)
}

/// How many distinct modules this process has compiled.
pub fn modules_compiled() -> usize {
    cache().lock().map_or(0, |c| c.len())
}

/// The SPIR-V of `source` (named `name`, for errors and the cache) with `defines`.
pub fn compile(
    name: &'static str,
    source: &str,
    stage: naga::ShaderStage,
    defines: &Defines,
) -> Result<Arc<[u8]>> {
    let key: Key = (name, defines.iter().map(|(k, v)| (*k, *v)).collect());
    if let Some(spv) = cache().lock().ok().and_then(|c| c.get(&key).cloned()) {
        return Ok(spv);
    }
    let spv: Arc<[u8]> = translate(name, source, stage, defines)?.into();
    if let Ok(mut c) = cache().lock() {
        c.insert(key, spv.clone());
    }
    Ok(spv)
}

/// naga's translation (`naga_spirv`, as build.rs runs it), its errors naming the variant.
fn translate(
    name: &str,
    source: &str,
    stage: naga::ShaderStage,
    defines: &Defines,
) -> Result<Vec<u8>> {
    let what = || {
        let d: Vec<String> = defines.iter().map(|(k, v)| format!("{k}={v}")).collect();
        format!("{name} [{}]", d.join(" "))
    };
    let defines = defines.iter().map(|(k, v)| (k.to_string(), v.to_string()));
    let words = crate::naga_spirv::translate(source, stage, defines).map_err(|e| match e {
        Error::Parse(e) => anyhow!("{}: {}", what(), e.emit_to_string(source)),
        Error::Validate(e) => anyhow!("{}: {}", what(), e.emit_to_string(source)),
        Error::Write(e) => anyhow!("{}: SPIR-V output: {e}", what()),
    })?;
    Ok(words.iter().flat_map(|w| w.to_le_bytes()).collect())
}
