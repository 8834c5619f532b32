//! The commands behind `specula render | graph | envmap`, one file each (the bench studies
//! in `crate::bench`, `check` and `diff` in `crate::check`); here what they share.

mod devices;
mod envmap;
mod graph;
pub(crate) mod render;
mod view;

pub use devices::{devices, list_devices, DeviceInfo};
pub use envmap::envmap;
pub use graph::graph;
pub use render::{render, RenderCli, SceneFlags};
pub use view::ViewCmd;

use crate::scene::{self, Scene};
use crate::vk::{Gpu, GpuOptions};
use crate::{image_io, InputError};
use anyhow::{Context as _, Result};
use std::path::{Path, PathBuf};

/// Exit status for an error: 2 for input the user can fix (a scene too big for the device
/// included), 1 for anything else.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    let user = e.chain().any(|c| {
        c.is::<InputError>()
            || c.is::<scene::SceneError>()
            || c.is::<crate::vk::NoDevice>()
            || c.is::<crate::vk::OutOfDeviceMemory>()
            || c.is::<image_io::ImageError>()
    });
    if user {
        2
    } else {
        1
    }
}

/// An error and its causes on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    format!("{e:#}").replace('\n', " ")
}

/// The scene at `path`, or the built-in showcase (`scenes/showcase.toml`, embedded).
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    load_scene_with(path, &SceneOverrides::default())
}

/// What the command line changes in a scene before it is validated.
#[derive(Clone, Debug, Default)]
pub struct SceneOverrides {
    /// `--set key=value`, in order (a later one wins).
    pub sets: Vec<String>,
    /// `--seed N`: `output.seed`, after the `--set`s.
    pub seed: Option<u64>,
    /// `--width W --height H`.
    pub size: Option<(u32, u32)>,
}

impl SceneOverrides {
    /// The `key=value` list, `--seed` last.
    pub fn all_sets(&self) -> Vec<String> {
        let mut v = self.sets.clone();
        v.extend(self.seed.map(|s| format!("output.seed={s}")));
        v
    }
}

/// The scene at `path` (or the built-in showcase) with the command line's overrides: the
/// `--set`s and `--seed` on its TOML before validation, so errors name their key.
pub fn load_scene_with(path: Option<&Path>, o: &SceneOverrides) -> Result<Scene> {
    let sets = o.all_sets();
    let mut s = match path {
        Some(p) => scene::load_with_overrides(p, &sets)?,
        None => scene::parse_with_overrides(
            crate::SHOWCASE,
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.toml"),
            &sets,
        )?,
    };
    apply_size(&mut s, o.size)?;
    Ok(s)
}

/// `--width`/`--height` over the scene's size.
pub fn apply_size(scene: &mut Scene, size: Option<(u32, u32)>) -> Result<()> {
    if let Some((w, h)) = size {
        if w == 0 || h == 0 {
            return Err(
                InputError(format!("--width/--height: must be at least 1, got {w}x{h}")).into(),
            );
        }
        scene.output.width = w;
        scene.output.height = h;
    }
    Ok(())
}

/// The device the options name (validation on with `validate`).
pub fn open_gpu(validate: bool, device: &Option<String>) -> Result<Gpu> {
    let mut opts = GpuOptions::from_env();
    opts.validate |= validate;
    if device.is_some() {
        opts.device = device.clone();
    }
    Gpu::new(&opts)
}

/// Exit status 3 when validation reported anything, after saying how much.
pub fn validation_status(gpu: &Gpu) -> u8 {
    let n = gpu.messages().len();
    if n > 0 {
        eprintln!("specula: the validation layer reported {n} message(s)");
        3
    } else {
        0
    }
}

/// `text` into `dest`, or on standard output.
/// A text output (`--json`, `--dot`, `--csv`, `--trace`) must not name a scene file: with an
/// optional value, `graph --json scene.toml` reads the scene as the output's name, and the
/// JSON would replace the scene. One line, exit 2, nothing written.
pub fn refuse_scene_as_output(flag: &str, path: Option<&Path>) -> Result<()> {
    match path {
        Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) => {
            Err(InputError(format!(
                "{flag} {}: would overwrite a scene file; give the scene first (SCENE {flag} [FILE])",
                p.display()
            ))
            .into())
        }
        _ => Ok(()),
    }
}

pub fn write_or_print(dest: &Option<PathBuf>, text: &str) -> Result<()> {
    match dest {
        Some(p) => image_io::write_bytes_atomic(p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display())),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}
