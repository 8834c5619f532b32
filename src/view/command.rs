//! `specula view SCENE`: the command line of the live view window, beside the view it opens
//! (the view uses the commands' shared helpers in `cli`, so its command line lives here).

use super::ViewArgs;
use anyhow::Result;
use std::path::PathBuf;

/// Open SCENE in a window that refines progressively and reloads on every save.
#[derive(clap::Args, Debug)]
pub struct ViewCmd {
    /// The scene file to open (it is watched: every save reloads it).
    scene: PathBuf,
    /// Save the image (.png or .exr) once refinement reaches output.samples, then exit.
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// With --screenshot: save it again after every finished refinement and stay open.
    #[arg(long, requires = "screenshot")]
    keep_open: bool,
    /// Where the `s` key saves (the .png and the .exr of this name).
    #[arg(short, long, default_value = "specula-view.png")]
    output: PathBuf,
    /// Refine past output.samples (doubling, up to 4096 samples).
    #[arg(long)]
    keep_refining: bool,
    /// Also send each refinement step's picture to a display server of tev's protocol at
    /// HOST:PORT (tev, HDRView).
    #[arg(long, value_name = "HOST:PORT")]
    tev: Option<String>,
    /// Run with the Khronos validation layer and synchronization validation; any message makes the exit status 3.
    #[arg(long)]
    validate: bool,
    /// Use the Vulkan device whose name contains NAME (also SPECULA_DEVICE).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
}

impl ViewCmd {
    pub fn run(self) -> Result<u8> {
        super::view(ViewArgs {
            scene: self.scene,
            screenshot: self.screenshot,
            keep_open: self.keep_open,
            output: self.output,
            keep_refining: self.keep_refining,
            tev: self.tev,
            validate: self.validate,
            device: self.device,
        })
    }
}
