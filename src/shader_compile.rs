//! Run-time compilation of the specialized shaders (build.rs embeds their expanded GLSL): one
//! SPIR-V module per set of defines, translated by naga the first time a pipeline asks for it
//! and kept for the life of the process.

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

/// naga's GLSL front end, validator and SPIR-V back end, as build.rs runs them.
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
    let mut options = naga::front::glsl::Options::from(stage);
    options.defines = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let module = naga::front::glsl::Frontend::default()
        .parse(&options, source)
        .map_err(|e| anyhow!("{}: {}", what(), e.emit_to_string(source)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| anyhow!("{}: {}", what(), e.emit_to_string(source)))?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        // Empty flags: the default ADJUST_COORDINATE_SPACE flips y for another API's clip space.
        flags: naga::back::spv::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: stage,
        entry_point: "main".into(),
    };
    let words = naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline))
        .map_err(|e| anyhow!("{}: SPIR-V output: {e}", what()))?;
    Ok(words.iter().flat_map(|w| w.to_le_bytes()).collect())
}
