//! `specula view SCENE`: a window that renders the scene through the same `Renderer` and
//! nodes as `specula render`, plus a present node into the swapchain, and refines it
//! progressively (1, 2, 4, ... accumulation samples of the scene's own pattern, each step
//! adding its new samples onto the kept ones, up to `output.samples`), with orbit, pan and
//! zoom, keys to reset the camera, print it as TOML and save the image, and watch mode (the
//! scene and its files reloaded on change; a bad edit keeps the last good image and shows
//! its error line).

mod app;
mod command;
pub mod orbit;
mod swapchain;
pub mod watch;

pub use command::ViewCmd;
pub use orbit::{camera_sets, camera_toml, Orbit};

use crate::InputError;
use anyhow::Result;
use std::path::{Path, PathBuf};

pub struct ViewArgs {
    pub scene: PathBuf,
    /// Save the image here once refinement reaches its target, then exit.
    pub screenshot: Option<PathBuf>,
    /// With `screenshot`: save after every finished refinement and stay open (for tests).
    pub keep_open: bool,
    /// Where the save key writes (`.png` and `.exr` beside each other).
    pub output: PathBuf,
    /// Refine past `output.samples` (up to [`MAX_REFINE`]).
    pub keep_refining: bool,
    /// A display server (`HOST:PORT`) each refinement step's picture is sent to (`crate::tev`).
    pub tev: Option<String>,
    pub validate: bool,
    pub device: Option<String>,
}

/// The most samples `--keep-refining` goes to.
pub const MAX_REFINE: u32 = 4096;

/// An OS error as winit writes it, `os error at /home/u/.cargo/registry/src/.../mod.rs:788:
/// Failed to open connection to X server`, without the place in winit's source (a path in
/// the builder's cargo registry tells the user nothing): `Failed to open connection to X
/// server`.
pub fn without_source_location(text: &str) -> String {
    let Some(at) = text.find("os error at ") else {
        return text.to_string();
    };
    let rest = &text[at + "os error at ".len()..];
    let Some(rs) = rest.find(".rs:") else {
        return text.to_string();
    };
    let after = rest[rs + ".rs:".len()..].trim_start_matches(|c: char| c.is_ascii_digit());
    let message = after.trim_start_matches(':').trim_start();
    format!("{}{message}", &text[..at])
}

/// Open the window and run until it is closed (or the screenshot is saved).
pub fn view(a: ViewArgs) -> Result<u8> {
    let display = &crate::config::Config::get().display;
    if display.is_empty() {
        return Err(InputError(
            "view: no display (DISPLAY is not set): run it in a desktop session, or under Xvfb (xvfb-run specula view SCENE)".into(),
        )
        .into());
    }
    if let Some(p) = &a.screenshot {
        check_extension(p, "--screenshot")?;
    }
    let scene = crate::scene::load(&a.scene)?;
    // The display server before the window: one that is not there is refused first.
    let tev = match &a.tev {
        Some(addr) => Some(crate::tev::Tev::connect(addr)?),
        None => None,
    };
    app::run(a, scene, display, tev)
}

fn check_extension(p: &Path, flag: &str) -> Result<()> {
    match p.extension().and_then(|e| e.to_str()) {
        Some("png") | Some("exr") => Ok(()),
        _ => Err(InputError(format!(
            "{}: {flag}: the file must end in .png or .exr",
            p.display()
        ))
        .into()),
    }
}

/// The refinement schedule is the accumulation's (`render --tev` refines the same way).
pub use crate::accum::{largest_step, next_level};

#[cfg(test)]
mod tests {
    use super::{largest_step, next_level, without_source_location};

    #[test]
    fn the_largest_step_bounds_every_step_after_the_first() {
        assert_eq!(largest_step(1), 0);
        assert_eq!(largest_step(2), 1);
        assert_eq!(largest_step(12), 4); // 1, 2, 4, 8, 12
        assert_eq!(largest_step(64), 32);
        assert_eq!(largest_step(300), 64);
    }

    #[test]
    fn os_errors_lose_the_place_in_winits_source() {
        assert_eq!(
            without_source_location("os error at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/winit-0.30.13/src/platform_impl/linux/mod.rs:788: Failed to open connection to X server"),
            "Failed to open connection to X server"
        );
        assert_eq!(without_source_location("no display"), "no display");
    }

    #[test]
    fn levels_double_up_to_the_target() {
        let mut seen = Vec::new();
        let mut done = 0;
        while let Some(n) = next_level(done, 12) {
            seen.push(n);
            done = n;
        }
        assert_eq!(seen, [1, 2, 4, 8, 12]);
        // Past 64, steps of 64: input is never kept waiting by a long doubling step.
        let (mut done, mut seen) = (0, Vec::new());
        while let Some(n) = next_level(done, 300) {
            seen.push(n);
            done = n;
        }
        assert_eq!(seen, [1, 2, 4, 8, 16, 32, 64, 128, 192, 256, 300]);
        assert_eq!(next_level(0, 1), Some(1));
        assert_eq!(next_level(1, 1), None);
    }
}
