//! The commands behind `specula render | graph | envmap`, one file each (the bench studies
//! in `crate::bench`, `check` and `diff` in `crate::check`); here what they share.

mod devices;
mod envmap;
mod graph;
pub(crate) mod render;

pub use devices::{devices, list_devices, DeviceInfo};
pub use envmap::{convert_envmap, envmap, ToLayout};
pub use graph::graph;
pub use render::{render, RenderCli, SceneFlags};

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

/// What the command line changes in a scene before it is validated. Every flag here is a
/// `--set` of its key, applied to the scene's TOML by the same code in the same place
/// (`scene::parse_with`), so a flag and the `--set` of its key give the same scene for every
/// kind of scene (a `[[composite]]` file's renders are parsed from the overridden text too),
/// and a bad value is named as the flag the user wrote.
#[derive(Clone, Debug, Default)]
pub struct SceneOverrides {
    /// `--set key=value`, in order (a later one wins).
    pub sets: Vec<String>,
    /// `--seed N`: `output.seed`, after the `--set`s.
    pub seed: Option<u64>,
    /// `--width W --height H`: `output.width`, `output.height`, after the `--set`s.
    pub size: Option<(u32, u32)>,
    /// `--samples N`: `output.samples`, after the `--set`s.
    pub samples: Option<u32>,
}

impl SceneOverrides {
    /// Each override with the flag it came from: the `--set`s in order, then `--width`,
    /// `--height`, `--samples`, `--seed` (the flags win over a `--set` of their key).
    pub fn overrides(&self) -> Vec<scene::Override> {
        let mut v: Vec<scene::Override> =
            self.sets.iter().map(|s| scene::Override::set(s)).collect();
        let mut flag = |key: &str, flag: &str, value: String| {
            v.push(scene::Override {
                spec: format!("{key}={value}"),
                origin: format!("{flag} {value}"),
            })
        };
        if let Some((w, h)) = self.size {
            flag("output.width", "--width", w.to_string());
            flag("output.height", "--height", h.to_string());
        }
        if let Some(n) = self.samples {
            flag("output.samples", "--samples", n.to_string());
        }
        if let Some(s) = self.seed {
            flag("output.seed", "--seed", s.to_string());
        }
        v
    }

    /// The `key=value` list of [`Self::overrides`] (the provenance's `overrides`).
    pub fn all_sets(&self) -> Vec<String> {
        self.overrides().into_iter().map(|o| o.spec).collect()
    }
}

/// The scene at `path` (or the built-in showcase) with the command line's overrides, all of
/// them on its TOML before validation, so errors name their key and flag.
pub fn load_scene_with(path: Option<&Path>, o: &SceneOverrides) -> Result<Scene> {
    let sets = o.overrides();
    Ok(match path {
        Some(p) => scene::load_with(p, &sets)?,
        None => scene::parse_with(
            crate::SHOWCASE,
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.toml"),
            &sets,
        )?,
    })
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
        None => out(text),
    }
}

/// Standard output could not be written: closed by its reader (`| head`), which ends the
/// program quietly, or any other failure (`> /dev/full`), which is one line.
#[derive(Debug)]
pub struct StdoutError(pub std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write to standard output: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

impl StdoutError {
    /// Whether the reader closed it (a pipe's reader gone), which is not a failure.
    pub fn closed(&self) -> bool {
        self.0.kind() == std::io::ErrorKind::BrokenPipe
    }
}

/// `text` and a newline on standard output, flushed; a failure is a [`StdoutError`] (where
/// `println!` would panic).
pub fn out(text: &str) -> Result<()> {
    use std::io::Write as _;
    let mut o = std::io::stdout().lock();
    writeln!(o, "{text}")
        .and_then(|_| o.flush())
        .map_err(|e| StdoutError(e).into())
}
