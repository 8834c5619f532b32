//! `specula render`: a scene to a PNG or EXR file.

use super::{apply_size, load_scene, open_gpu, validation_status};
use crate::render::Renderer;
use crate::{image_io, InputError};
use anyhow::{Context as _, Result};
use std::io::IsTerminal as _;
use std::path::PathBuf;

pub struct RenderArgs {
    pub scene: Option<PathBuf>,
    pub output: PathBuf,
    pub samples: Option<u32>,
    pub size: Option<(u32, u32)>,
    pub validate: bool,
    pub device: Option<String>,
}

pub fn render(a: &RenderArgs) -> Result<u8> {
    let mut scene = load_scene(a.scene.as_deref())?;
    apply_size(&mut scene, a.size)?;
    if let Some(n) = a.samples {
        if n == 0 {
            return Err(InputError("--samples: must be at least 1".into()).into());
        }
        scene.output.samples = n;
    }
    match a.output.extension().and_then(|e| e.to_str()) {
        Some("png") | Some("exr") => {}
        _ => {
            return Err(InputError(format!(
                "{}: -o: the output must end in .png or .exr",
                a.output.display()
            ))
            .into())
        }
    }
    if (!scene.overlays.is_empty() || crate::features::has_logic_ops(&scene))
        && a.output.extension().and_then(|e| e.to_str()) == Some("exr")
    {
        let key = if scene.overlays.is_empty() {
            let m = scene.materials.iter().position(|m| m.logic_op.is_some());
            format!("materials[{}].logic_op", m.unwrap_or(0))
        } else {
            "overlays".to_string()
        };
        return Err(InputError(format!(
            "{}: {key}: writing modes work on the 8-bit output's stored bits: -o {} must be a .png",
            scene.path.display(),
            a.output.display()
        ))
        .into());
    }
    let gpu = open_gpu(a.validate, &a.device)?;
    let (image, bits) = {
        let r = Renderer::new(&gpu, &scene)?;
        let samples = crate::accum::sample_count(&scene);
        if samples > 1 && std::io::stderr().is_terminal() {
            // A bar over the plan's passes, submitted a few samples at a time.
            let bar = indicatif::ProgressBar::new(r.plan().order.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {percent}% of {msg}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            bar.set_message(format!("{samples} samples"));
            r.run_with_progress(8, &mut |done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
        } else {
            r.run()?;
        }
        (r.read_output()?, r.read_output_bits())
    };
    match bits {
        // The PNG holds exactly the bits the overlays wrote.
        Some(bits) => image_io::save_png8(&a.output, &bits),
        None => image_io::save(&a.output, &image),
    }
    .with_context(|| format!("writing {}", a.output.display()))?;
    Ok(validation_status(&gpu))
}
