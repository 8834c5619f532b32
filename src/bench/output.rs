//! Where a bench run's results go. Text for people goes to standard output unless `--quiet`,
//! or unless `--json -` puts the JSON there (then standard output is only that document, for
//! scripts). Every JSON a bench run writes, the frame bench's and each study's, starts with the
//! same header: schema, study, revision, arguments, scene, scene hash, device, driver and the
//! machine (`super::machine`).

use super::{revision, scene_hash, BenchArgs, SCHEMA};
use crate::image_io;
use crate::vk::Gpu;
use anyhow::Result;
use std::path::Path;

/// `println!` unless the run is quiet (see [`BenchArgs::talk`]).
macro_rules! say {
    ($a:expr, $($t:tt)*) => {
        if $a.talk() {
            println!($($t)*);
        }
    };
}
pub(crate) use say;

impl BenchArgs {
    /// `--json -`: the JSON document is written to standard output.
    pub fn json_to_stdout(&self) -> bool {
        self.json.as_deref() == Some(Path::new("-"))
    }

    /// Whether text for people goes to standard output.
    pub fn talk(&self) -> bool {
        !self.quiet && !self.json_to_stdout()
    }

    /// The file `--json` names (not `-`): plots are written beside it.
    pub fn json_file(&self) -> Option<&Path> {
        self.json.as_deref().filter(|_| !self.json_to_stdout())
    }

    /// The fields every bench JSON starts with; `study` is "frame" for the per-pass bench.
    pub fn json_header(&self, gpu: &Gpu, study: &str, scene: &Path) -> serde_json::Value {
        serde_json::json!({
            "schema": SCHEMA,
            "study": study,
            "revision": revision(),
            "arguments": std::env::args().skip(1).collect::<Vec<_>>(),
            "scene": scene.display().to_string(),
            "scene_hash": scene_hash(self.scene.as_deref()),
            "device": gpu.name,
            "driver": gpu.driver,
            "machine": super::machine::describe(),
        })
    }

    /// `header` with `body`'s fields added after it.
    pub fn json_value(header: serde_json::Value, body: serde_json::Value) -> serde_json::Value {
        let mut v = header;
        if let (Some(h), serde_json::Value::Object(b)) = (v.as_object_mut(), body) {
            h.extend(b);
        }
        v
    }

    /// [`BenchArgs::json_value`] as text.
    pub fn json_text(header: serde_json::Value, body: serde_json::Value) -> Result<String> {
        Ok(serde_json::to_string_pretty(&Self::json_value(
            header, body,
        ))?)
    }

    /// Write a study's results where `--json` asks (nothing without it): its header, then `body`.
    pub fn write_json(
        &self,
        gpu: &Gpu,
        study: &str,
        scene: &Path,
        body: serde_json::Value,
    ) -> Result<()> {
        if self.json.is_none() {
            return Ok(());
        }
        let text = Self::json_text(self.json_header(gpu, study, scene), body)?;
        self.emit_json(&text)
    }

    /// `text` to the `--json` file (atomically) or to standard output.
    pub fn emit_json(&self, text: &str) -> Result<()> {
        if self.json_to_stdout() {
            crate::cli::out(text)?;
        } else if let Some(path) = &self.json {
            image_io::write_bytes_atomic(path, text.as_bytes())?;
        }
        Ok(())
    }
}
