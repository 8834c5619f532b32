//! `specula render`: scenes to PNG or EXR files, with their provenance (`crate::provenance`).

use super::{load_scene_with, open_gpu, validation_status, SceneOverrides};
use crate::provenance::Provenance;
use crate::render::Renderer;
use crate::scene::Scene;
use crate::vk::Gpu;
use crate::{image_io, InputError};
use anyhow::{Context as _, Result};
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `specula render`'s own flags (the device flags are the command line's shared ones).
#[derive(clap::Args, Clone, Debug)]
pub struct RenderCli {
    /// Scene files (the built-in showcase when none is given).
    pub scenes: Vec<PathBuf>,
    /// Output file: .png (8-bit sRGB) or .exr (linear float). `{stem}` is the scene file's
    /// name without its extension (needed with several scenes). Default: {stem}.png in the
    /// working directory (showcase.png for the built-in showcase).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Override output.samples (the accumulation's sample count): the same as --set output.samples=N.
    #[arg(long)]
    pub samples: Option<u32>,
    /// Override output.width (with --height): the same as --set output.width=W.
    #[arg(long, requires = "height")]
    pub width: Option<u32>,
    /// Override output.height (with --width): the same as --set output.height=H.
    #[arg(long, requires = "width")]
    pub height: Option<u32>,
    #[command(flatten)]
    pub scene: SceneFlags,
    /// No progress bar, no "wrote FILE" lines and no warnings; errors only.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print one JSON summary line per image on standard output.
    #[arg(long)]
    pub json: bool,
    /// Send the image to a display server of tev's protocol at HOST:PORT (tev, HDRView) as it
    /// refines: 1, 2, 4, ... samples, each step's picture.
    #[arg(long, value_name = "HOST:PORT")]
    pub tev: Option<String>,
}

/// `--set` and `--seed`, shared by the commands that load scenes.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct SceneFlags {
    /// Set a scene key before validation (e.g. camera.fov_y=40, 'materials[2].filter.min=nearest'); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Override output.seed (the sample patterns' seed): the same as --set output.seed=N.
    #[arg(long)]
    pub seed: Option<u64>,
}

impl SceneFlags {
    pub fn overrides(&self, size: Option<(u32, u32)>) -> SceneOverrides {
        SceneOverrides {
            sets: self.sets.clone(),
            seed: self.seed,
            size,
            samples: None,
        }
    }
}

/// Every scene is loaded and checked before the first is rendered, so a bad one among
/// several writes nothing.
pub fn render(a: &RenderCli, validate: bool, device: &Option<String>) -> Result<u8> {
    if a.quiet {
        log::set_max_level(log::LevelFilter::Error);
    }
    let paths: Vec<Option<&Path>> = if a.scenes.is_empty() {
        vec![None]
    } else {
        a.scenes.iter().map(|p| Some(p.as_path())).collect()
    };
    let outputs = output_paths(a.output.as_deref(), &paths)?;
    let overrides = SceneOverrides {
        samples: a.samples,
        ..a.scene.overrides(a.width.zip(a.height))
    };
    let mut jobs = Vec::new();
    for (path, out) in paths.iter().zip(&outputs) {
        let scene = load_scene_with(*path, &overrides)?;
        check_output(&scene, out)?;
        jobs.push((scene, *path, out));
    }
    // The display server before the device: one that is not there is refused before
    // anything renders.
    let mut tev = match &a.tev {
        Some(addr) => Some(crate::tev::Tev::connect(addr)?),
        None => None,
    };
    let gpu = open_gpu(validate, device)?;
    let n = jobs.len();
    for (i, (scene, path, out)) in jobs.iter().enumerate() {
        // A batch on a terminal: each scene's bar says which it is.
        let batch = (n > 1).then(|| format!("scene {} of {n}, ", i + 1));
        let t0 = Instant::now();
        let prov = render_one(
            &gpu,
            scene,
            *path,
            &overrides.all_sets(),
            out,
            a.quiet,
            batch,
            tev.as_mut(),
        )?;
        if !a.quiet {
            eprintln!("{}", wrote_line(scene, out, t0.elapsed().as_secs_f64()));
        }
        if a.json {
            super::out(&serde_json::to_string(&prov.summary(out))?)?;
        }
    }
    Ok(validation_status(&gpu))
}

/// What `render` says on standard error for each file it wrote:
/// `wrote simple.png (1280x720, 16 samples, 0.42 s)`.
pub fn wrote_line(scene: &Scene, out: &Path, seconds: f64) -> String {
    let n = crate::accum::sample_count(scene);
    format!(
        "wrote {} ({}x{}, {n} sample{}, {seconds:.2} s)",
        out.display(),
        scene.output.width,
        scene.output.height,
        if n == 1 { "" } else { "s" }
    )
}

/// The output path of each scene: `-o` with `{stem}` replaced, `{stem}.png` without one
/// (one scene or several alike). Several scenes need `{stem}`, and two scenes may not write
/// one file.
fn output_paths(output: Option<&Path>, scenes: &[Option<&Path>]) -> Result<Vec<PathBuf>> {
    use std::ffi::OsString;
    use std::os::unix::ffi::{OsStrExt, OsStringExt};
    // Bytes as given, never through a lossy string: `-o $'d\xff/x.png'` wrote into a new
    // directory `d\u{fffd}`.
    let pattern: &[u8] = match output {
        Some(o) => o.as_os_str().as_bytes(),
        None => b"{stem}.png",
    };
    let shown = String::from_utf8_lossy(pattern);
    let has_stem = pattern.windows(6).any(|w| w == b"{stem}");
    if scenes.len() > 1 && !has_stem {
        return Err(InputError(format!(
            "-o {shown}: {} scenes would write one file: put {{stem}} in it (e.g. out/{{stem}}.png)",
            scenes.len()
        ))
        .into());
    }
    let mut outs: Vec<PathBuf> = Vec::new();
    for s in scenes {
        let stem: &[u8] = s
            .and_then(|p| p.file_stem())
            .map_or(b"showcase".as_slice(), |x| x.as_bytes());
        let mut bytes = Vec::with_capacity(pattern.len());
        let mut rest = pattern;
        while !rest.is_empty() {
            if rest.starts_with(b"{stem}") {
                bytes.extend_from_slice(stem);
                rest = &rest[6..];
            } else {
                bytes.push(rest[0]);
                rest = &rest[1..];
            }
        }
        let out = PathBuf::from(OsString::from_vec(bytes));
        if let Some(i) = outs.iter().position(|o| *o == out) {
            return Err(InputError(format!(
                "-o {shown}: scenes {} and {} both write {}",
                i + 1,
                outs.len() + 1,
                out.display()
            ))
            .into());
        }
        outs.push(out);
    }
    Ok(outs)
}

/// The extension, a directory that cannot be made, and what an EXR cannot hold (exit 2
/// before the device opens).
fn check_output(scene: &Scene, out: &Path) -> Result<()> {
    // `-o afile/x.png` where `afile` is a file: said as that, not as "File exists".
    if let Some(dir) = out.parent() {
        if let Some(file) = dir
            .ancestors()
            .filter(|d| !d.as_os_str().is_empty())
            .find(|d| d.exists() && !d.is_dir())
        {
            return Err(InputError(format!(
                "{}: -o: {} is a file, not a directory",
                out.display(),
                file.display()
            ))
            .into());
        }
    }
    let ext = out.extension().and_then(|e| e.to_str());
    match ext {
        Some("png") | Some("exr") => {}
        _ => {
            return Err(InputError(format!(
                "{}: -o: the output must end in .png or .exr",
                out.display()
            ))
            .into())
        }
    }
    if (!scene.overlays.is_empty() || crate::features::has_logic_ops(scene)) && ext == Some("exr") {
        let key = if scene.overlays.is_empty() {
            let m = scene.materials.iter().position(|m| m.logic_op.is_some());
            format!("materials[{}].logic_op", m.unwrap_or(0))
        } else {
            "overlays".to_string()
        };
        return Err(InputError(format!(
            "{}: {key}: writing modes work on the 8-bit output's stored bits: -o {} must be a .png",
            scene.path.display(),
            out.display()
        ))
        .into());
    }
    Ok(())
}

/// Render `scene` into `out` (its directory made when missing); its provenance. With a
/// display server, the picture refines on it step by step ([`refine`]).
#[allow(clippy::too_many_arguments)]
fn render_one(
    gpu: &Gpu,
    scene: &Scene,
    path: Option<&Path>,
    sets: &[String],
    out: &Path,
    quiet: bool,
    batch: Option<String>,
    tev: Option<&mut crate::tev::Tev>,
) -> Result<Provenance> {
    let t0 = Instant::now();
    let samples = crate::accum::sample_count(scene);
    let (r, kept) = match tev {
        Some(tev) => {
            let name = out
                .file_name()
                .map_or("specula".into(), |n| n.to_string_lossy().into_owned());
            refine(gpu, scene, &mut |img| tev.show(&name, img))?
        }
        None => {
            let r = Renderer::new(gpu, scene)?;
            if (samples > 1 || batch.is_some()) && !quiet && std::io::stderr().is_terminal() {
                // A bar over the plan's passes, submitted a few samples at a time.
                let bar = indicatif::ProgressBar::new(r.plan().order.len() as u64);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{elapsed_precise} [{bar:40}] {percent}% of {msg}",
                    )
                    .expect("a valid template")
                    .progress_chars("=> "),
                );
                bar.set_message(format!(
                    "{}{samples} sample{}",
                    batch.unwrap_or_default(),
                    if samples == 1 { "" } else { "s" }
                ));
                r.run_with_progress(8, &mut |done, _| bar.set_position(done as u64))?;
                bar.finish_and_clear();
            } else {
                r.run()?;
            }
            (r, None)
        }
    };
    let prov = Provenance::of(gpu, scene, path, sets, t0.elapsed().as_secs_f64());
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| InputError(format!("{}: -o: {e}", dir.display())))?;
    }
    let saved = save_output(&r, out, &prov);
    // The renderer draws into the kept image: it goes first.
    drop(r);
    drop(kept);
    saved?;
    Ok(prov)
}

/// Render `scene` as `specula view` refines it, calling `show` with each step's picture:
/// 1, 2, 4, ... samples (then 64 more at a time), each step adding its new samples onto a
/// kept accumulation image, so the whole costs about one render of all the samples. The last
/// step's picture is the render's, bit for bit (the view's tests check that its steps sum as
/// one frame does). Where the frame sums its samples by add passes instead (translucent draws,
/// no RGBA32F blending) each step renders its samples afresh; a `[[composite]]` scene, or one
/// of one sample, is one step. The renderer of the last step, and the kept image to drop
/// after it.
pub(crate) fn refine<'g>(
    gpu: &'g Gpu,
    scene: &Scene,
    show: &mut dyn FnMut(&crate::image_io::Rgba32f),
) -> Result<(Renderer<'g>, Option<crate::vk::GpuImage>)> {
    use crate::accum::{largest_step, next_level};
    use crate::features::{DeviceCaps, Features, RenderOptions, SampleWindow};
    use crate::graph::execute::Bindings;
    let target = crate::accum::sample_count(scene);
    let assets = crate::assets::load(scene)?;
    let mut once = |s: &Scene| -> Result<Renderer<'g>> {
        let r = Renderer::with_assets(gpu, s, &assets)?;
        r.run()?;
        show(&r.read_output()?);
        Ok(r)
    };
    if target <= 1 || !scene.composite.is_empty() {
        return Ok((once(scene)?, None));
    }
    let options = RenderOptions::from_env();
    let caps = DeviceCaps::of(gpu, &assets);
    if Features::decide(scene, &assets, caps, options.clone()).pingpong {
        log::info!("--tev: {target} samples, each step rendered afresh");
        let mut done = 0;
        while let Some(n) = next_level(done, target) {
            let mut s = scene.clone();
            s.output.samples = n;
            let r = once(if n == target { scene } else { &s })?;
            if n == target {
                return Ok((r, None));
            }
            done = n;
        }
        unreachable!("the last level is the target");
    }
    log::info!("--tev: {target} samples, each step added onto the kept ones");
    let first = Renderer::with_options(
        gpu,
        scene,
        &assets,
        RenderOptions {
            sample_range: Some(0..1),
            ..options.clone()
        },
    )?;
    let moved = Renderer::with_options(
        gpu,
        scene,
        &assets,
        RenderOptions {
            sample_range: Some(1..1 + largest_step(target)),
            windowed: true,
            ..options
        },
    )?;
    let mut k = first
        .kept_accum()
        .context("a refinement frame without a kept accumulation image")?;
    if let Some(m) = moved.kept_accum() {
        k.usage |= m.usage;
    }
    let (id, usage) = (k.id, k.usage);
    let kept = k.create(gpu, "render --tev accumulation")?;
    let run = |r: &Renderer, window: Option<SampleWindow>| -> Result<()> {
        r.run_bound(&Bindings {
            images: &[(id, kept.handle, usage)],
            wait: None,
            signal: None,
            window,
        })?;
        Ok(())
    };
    let steps = (|| -> Result<()> {
        run(&first, None)?;
        show(&first.read_output()?);
        let mut done = 1;
        while let Some(n) = next_level(done, target) {
            run(
                &moved,
                Some(SampleWindow {
                    shift: done - 1,
                    end: n,
                }),
            )?;
            show(&moved.read_output()?);
            done = n;
        }
        Ok(())
    })();
    drop(first);
    match steps {
        Ok(()) => Ok((moved, Some(kept))),
        Err(e) => {
            drop(moved);
            drop(kept);
            Err(e)
        }
    }
}

/// Write the rendered output to `out` (PNG or EXR by its extension) through a temporary file
/// renamed over it; `specula view` saves through this too.
pub(crate) fn save_output(r: &Renderer, out: &Path, prov: &Provenance) -> Result<()> {
    let png = out.extension().and_then(|e| e.to_str()) == Some("png");
    if png {
        save_png_banded(r, out, prov)
    } else {
        save_exr_banded(r, out, prov)
    }
    .with_context(|| format!("writing {}", out.display()))
}

/// The PNG from the stored output a row at a time (the overlays' bits as they are, other
/// formats decoded and sRGB-encoded row by row, as `read_output` then `to_srgb8` would), read
/// back a band of rows at a time: a 16384x16384 output needs no float copy of itself (4 GiB),
/// no 8-bit one (1 GiB) and no readback buffer of its size.
fn save_png_banded(
    r: &Renderer,
    out: &Path,
    prov: &Provenance,
) -> Result<(), image_io::ImageError> {
    let (format, w, h) = r.stored_format();
    let bits = r.layout.bits.is_some();
    image_io::save_png_rows(out, w, h, Some(prov), |y, row| {
        let src = r.stored_row(y).map_err(|e| format!("{e:#}"))?;
        if bits {
            row.extend_from_slice(src);
        } else {
            let line = crate::passes::output::decode_texels(format, w, 1, src).to_srgb8();
            row.extend_from_slice(line.pixels.as_flattened());
        }
        Ok(())
    })
}

/// The EXR from the stored output, each row decoded to float on its own as the blocks are
/// made (as `read_output` would decode it whole).
fn save_exr_banded(
    r: &Renderer,
    out: &Path,
    prov: &Provenance,
) -> Result<(), image_io::ImageError> {
    let (format, w, h) = r.stored_format();
    image_io::save_exr_rows(out, w, h, Some(prov), |y, row| {
        let src = r.stored_row(y).map_err(|e| format!("{e:#}"))?;
        row.extend(crate::passes::output::decode_texels(format, w, 1, src).pixels);
        Ok(())
    })
}
