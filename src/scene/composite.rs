//! `[[composite]]`: the image made of several renders of the scene, combined by the
//! accumulation buffer's operations in the order written, then RETURN (the lecture's
//! compositing). Each `accum` or `load` step renders the scene with its own `set` overrides
//! (the `--set` syntax, `crate::scene::overrides`) applied to the file without its
//! `[[composite]]` entries; `mult` and `add` act on the buffer alone. Each render's scene is
//! parsed and validated with the file, so a bad override is bad input before anything renders.

use std::path::Path;

use crate::scene::error::{ErrorKind, SceneError};
use crate::scene::spans::SpanMap;
use crate::scene::types::{CompositeOp, Scene};

/// The most `[[composite]]` steps (each render costs a frame of its own).
pub const MAX_COMPOSITE_STEPS: usize = 256;
/// The most bytes the renders may hold together (each is kept as RGBA32F until combined).
pub const MAX_COMPOSITE_BYTES: u64 = 1 << 31;

/// One `[[composite]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct CompositeStep {
    pub op: CompositeOp,
    /// The scale of accum, load, mult and return; 1.
    pub weight: f32,
    /// The constant `add` adds; [0, 0, 0, 0].
    pub value: [f32; 4],
    /// `key=value` overrides of this step's render.
    pub sets: Vec<String>,
    /// The render of an accum or load step: the scene with `sets` applied.
    pub scene: Option<Box<Scene>>,
}

/// Parse each accum or load step's scene from `text` (the file as written, or with its
/// `--set`s applied) without its `[[composite]]` entries, with the step's overrides. Errors
/// name `composite[i].set` and say which override or key failed.
pub(super) fn parse_renders(
    text: &str,
    path: &Path,
    steps: &mut [CompositeStep],
    output: (u32, u32),
    check_files: bool,
    spans: &SpanMap,
) -> Result<(), SceneError> {
    let mut base = toml::from_str::<toml::Table>(text).map_err(|e| {
        SceneError::at(
            path,
            None,
            "composite",
            ErrorKind::Syntax,
            e.message().to_string(),
        )
    })?;
    base.remove("composite");
    for (i, step) in steps.iter_mut().enumerate() {
        if !matches!(step.op, CompositeOp::Accum | CompositeOp::Load) {
            continue;
        }
        let key = format!("composite[{i}].set");
        let err = |m: String| SceneError::at(path, spans.locate(&key), &key, ErrorKind::Range, m);
        let mut table = base.clone();
        for spec in &step.sets {
            crate::scene::overrides::apply_override(&mut table, spec).map_err(err)?;
        }
        // A render with a composite of its own would nest MAX_COMPOSITE_STEPS renders a
        // level, past the step cap (issue 29): composites do not nest.
        if table.contains_key("composite") {
            return Err(err(
                "a step's render cannot have a composite of its own (composites do not nest)"
                    .into(),
            ));
        }
        let sub_text = toml::to_string(&table).map_err(|e| err(e.to_string()))?;
        let sub = super::parse::parse_scene(&sub_text, path, check_files).map_err(|e| {
            err(format!(
                "the render with these overrides: {}: {}",
                e.key, e.message
            ))
        })?;
        if (sub.output.width, sub.output.height) != (output.0, output.1) {
            return Err(err(
                "a render must keep the output size (the buffer is one size)".into(),
            ));
        }
        step.scene = Some(Box::new(sub));
    }
    Ok(())
}
