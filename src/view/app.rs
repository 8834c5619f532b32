//! The window's event loop: input, reloads, and one refinement step at a time between events.
//!
//! Each step is a frame of the scene's own graph (the nodes `render` uses) with the present
//! node added: the swapchain image is an external image of that graph, and so is the
//! accumulation image, which the view keeps between steps so a step only adds its new samples
//! (`RenderOptions::sample_range`).

use super::swapchain::Swapchain;
use super::watch::{scene_files, Watch};
use super::{next_level, Orbit, ViewArgs, MAX_REFINE};
use crate::assets::{self, Assets};
use crate::cli::one_line;
use crate::features::{DeviceCaps, Features, RenderOptions, SampleWindow};
use crate::graph::execute::{Bindings, FrameStats};
use crate::graph::ImageId;
use crate::passes::present::{swapchain_image, Present};
use crate::provenance::Provenance;
use crate::render::Renderer;
use crate::scene::{self, Scene};
use crate::vk::{Gpu, GpuImage};
use crate::InputError;
use anyhow::{Context as _, Result};
use ash::vk;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::{Key, NamedKey};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

/// A watched file changed.
#[derive(Debug)]
pub struct Changed;

/// Saves come in bursts (an editor's write, then its rename): wait this long after the last.
const SETTLE: Duration = Duration::from_millis(30);

/// A frame the view runs: the scene's graph plus the present node.
struct Frame<'g> {
    renderer: Renderer<'g>,
    /// The scene as rendered (the provenance of a save).
    scene: Scene,
    swapchain_image: ImageId,
    /// The swapchain it was declared for: another needs another frame.
    declared: (vk::Format, vk::Extent2D),
    /// The samples its picture holds.
    samples: u32,
    /// Running it again shows the same picture (it adds nothing onto kept samples).
    repeatable: bool,
    /// A refinement frame's window for its next run: every step after the first moves its
    /// sample slots and runs it again, its uploads, mips and pipelines made once.
    window: Option<SampleWindow>,
}

/// The accumulation image kept between refinement steps.
struct Accum {
    image: GpuImage,
    size: (u32, u32),
    usage: vk::ImageUsageFlags,
}

/// The open window, its swapchain and the watcher of the scene's files.
struct Opened {
    window: Arc<Window>,
    swapchain: Swapchain,
    watch: Watch,
}

struct App<'g> {
    gpu: &'g Gpu,
    args: ViewArgs,
    proxy: EventLoopProxy<Changed>,
    scene: Scene,
    /// The scene file's text as last loaded (a `[[composite]]` file's renders are parsed
    /// from it with the view's overrides).
    text: Option<String>,
    assets: Assets,
    orbit: Orbit,
    win: Option<Opened>,
    /// The window's size, which the scene renders at.
    size: (u32, u32),
    frame: Option<Frame<'g>>,
    accum: Option<Accum>,
    /// Samples in the picture for the current view; 0 when it must start again.
    done: u32,
    /// When a watched file last changed, not yet reloaded.
    changed: Option<Instant>,
    /// The first change since the last shown frame (for the save-to-frame latency).
    changed_first: Option<Instant>,
    /// A bad edit's error line, shown in the title until the next good save.
    bad: Option<String>,
    cursor: (f64, f64),
    dragging: Option<MouseButton>,
    fatal: Option<anyhow::Error>,
    /// Where each step's picture is also sent (`--tev`).
    tev: Option<crate::tev::Tev>,
}

/// The scene as the view renders it: `--keep-refining` on a scene where nothing varies
/// between samples turns its antialiasing on, so there is something to refine.
fn for_view(mut scene: Scene, keep_refining: bool) -> Scene {
    let mut two = scene.clone();
    two.output.samples = 2;
    if keep_refining && !crate::accum::Jitter::of(&two).any() {
        scene.output.antialias = true;
    }
    scene
}

pub fn run(
    args: ViewArgs,
    scene: Scene,
    display: &str,
    tev: Option<crate::tev::Tev>,
) -> Result<u8> {
    let scene = for_view(scene, args.keep_refining);
    let event_loop = EventLoop::<Changed>::with_user_event()
        .build()
        .map_err(|e| {
            InputError(format!(
                "view: cannot open display {display}: {}",
                super::without_source_location(&e.to_string())
            ))
        })?;
    let assets = assets::load(&scene)?;
    let mut opts = crate::vk::GpuOptions::from_env();
    opts.validate |= args.validate;
    if args.device.is_some() {
        opts.device = args.device.clone();
    }
    let handle = event_loop
        .display_handle()
        .context("the display's handle")?
        .as_raw();
    let gpu = Gpu::with_display(&opts, handle)?;
    let mut app = App {
        gpu: &gpu,
        proxy: event_loop.create_proxy(),
        orbit: Orbit::of(&scene.camera),
        size: (scene.output.width, scene.output.height),
        text: scene::read_text(&args.scene).ok(),
        args,
        scene,
        assets,
        win: None,
        frame: None,
        accum: None,
        done: 0,
        changed: None,
        changed_first: None,
        bad: None,
        cursor: (0.0, 0.0),
        dragging: None,
        fatal: None,
        tev,
    };
    let ran = event_loop
        .run_app(&mut app)
        .context("running the window's event loop");
    let fatal = app.fatal.take();
    app.close();
    ran?;
    match fatal {
        Some(e) => Err(e),
        None => Ok(crate::cli::validation_status(&gpu)),
    }
}

impl<'g> App<'g> {
    fn open(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let (w, h) = self.size;
        let attrs = Window::default_attributes()
            .with_title(format!("specula view: {}", self.args.scene.display()))
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(el.create_window(attrs).context("opening the window")?);
        let display = window
            .display_handle()
            .context("the display's handle")?
            .as_raw();
        let handle = window
            .window_handle()
            .context("the window's handle")?
            .as_raw();
        let gpu = self.gpu;
        let surface =
            unsafe { ash_window::create_surface(&gpu.entry, &gpu.instance, display, handle, None) }
                .context("creating the window's Vulkan surface")?;
        let size = window.inner_size();
        self.size = (size.width.max(1), size.height.max(1));
        let swapchain = Swapchain::new(gpu, surface, self.size, self.encoded(&self.scene))?;
        self.size = (swapchain.extent.width, swapchain.extent.height);
        let proxy = self.proxy.clone();
        let mut watch = Watch::new(move || {
            let _ = proxy.send_event(Changed);
        })?;
        watch.set(scene_files(&self.scene))?;
        self.win = Some(Opened {
            window,
            swapchain,
            watch,
        });
        Ok(())
    }

    /// Free the frame, the kept images and the swapchain (the device idle first).
    fn close(&mut self) {
        unsafe {
            let _ = self.gpu.device.device_wait_idle();
        }
        self.frame = None;
        drop(self.accum.take());
        if let Some(w) = self.win.take() {
            w.swapchain.destroy(self.gpu);
        }
    }

    /// What the frame of `s` needs, as far as the view's own choices depend on it (without
    /// the painter's-order proof, which none of them reads).
    fn features(&self, s: &Scene) -> Features {
        let caps = DeviceCaps::of(self.gpu, &self.assets);
        let options = RenderOptions {
            force_depth_pre_pass: true,
            ..RenderOptions::from_env()
        };
        Features::decide(s, &self.assets, caps, options)
    }

    /// Whether the scene's output is the stored 8-bit bits (shown through a UNORM swapchain).
    fn encoded(&self, s: &Scene) -> bool {
        self.features(s).bits
    }

    /// The samples refinement goes to for the current scene: `output.samples` where something
    /// varies between samples; with `--keep-refining`, [`MAX_REFINE`].
    fn target(&self) -> u32 {
        if self.args.keep_refining {
            MAX_REFINE.max(self.scene.output.samples)
        } else {
            crate::accum::sample_count(&self.scene)
        }
    }

    /// Steps add their samples onto the kept accumulation image; where the frame sums its
    /// samples by add passes instead (no RGBA32F blending, or translucent draws, which need a
    /// sample image of their own) each step renders all its samples again.
    fn incremental(&self) -> bool {
        let mut s = self.scene.clone();
        s.output.samples = self.target();
        self.target() > 1 && !self.features(&s).pingpong
    }

    /// The scene through the orbit camera at the window's size, `samples` of its pattern.
    /// A `[[composite]]` file's renders are scenes parsed from its text, each with its own
    /// size and camera: there the view's changes are overrides of the text (as `--set` and
    /// `--width` are), so every render takes them.
    fn view_scene(&self, samples: u32) -> Scene {
        let mut s = self.scene.clone();
        self.orbit.apply(&mut s.camera);
        (s.output.width, s.output.height) = self.size;
        s.output.samples = samples;
        if s.composite.is_empty() {
            return s;
        }
        let Some(text) = &self.text else { return s };
        let mut sets = super::camera_sets(&s.camera);
        sets.push(format!("output.width={}", s.output.width));
        sets.push(format!("output.height={}", s.output.height));
        sets.push(format!("output.samples={samples}"));
        sets.push(format!("output.antialias={}", s.output.antialias));
        let o: Vec<scene::Override> = sets
            .iter()
            .map(|spec| scene::Override {
                spec: spec.clone(),
                origin: "the view's window".into(),
            })
            .collect();
        match scene::parse_with(text, &self.args.scene, &o) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("specula view: {e}");
                s
            }
        }
    }

    /// Reload the scene and its files; a bad edit keeps everything as it was.
    fn reload(&mut self) {
        self.text = scene::read_text(&self.args.scene).ok();
        let loaded = scene::load(&self.args.scene)
            .map_err(anyhow::Error::from)
            .and_then(|s| assets::load(&s).map(|a| (s, a)));
        match loaded {
            Ok((s, a)) => {
                let s = for_view(s, self.args.keep_refining);
                if s.camera != self.scene.camera {
                    self.orbit = Orbit::of(&s.camera);
                }
                self.scene = s;
                self.assets = a;
                self.bad = None;
                self.done = 0;
                if let Some(w) = &mut self.win {
                    if let Err(e) = w.watch.set(scene_files(&self.scene)) {
                        eprintln!("specula view: {}", one_line(&e));
                    }
                }
            }
            Err(e) => self.bad_edit(&e),
        }
    }

    fn bad_edit(&mut self, e: &anyhow::Error) {
        let line = one_line(e);
        eprintln!("specula view: {line}");
        self.bad = Some(line);
        self.changed_first = None;
        self.set_title(None);
    }

    fn set_title(&self, stats: Option<&FrameStats>) {
        let Some(w) = &self.win else { return };
        let name = self.args.scene.display();
        let samples = self.frame.as_ref().map_or(0, |f| f.samples);
        let mut t = format!("specula view: {name}: {samples}/{} samples", self.target());
        if let Some(s) = stats {
            t += &format!(", GPU {:.1} ms: {}", s.gpu_total_ms, by_kind(s));
        }
        if let Some(bad) = &self.bad {
            t = format!("{t} | {bad}");
        }
        w.window.set_title(&t);
    }

    /// The frame for a refinement step after the first, adding samples `done..n` of `s`: the
    /// last one's where it was made for this scene and swapchain, else a new one with a
    /// slot for each sample of the largest step, its window set for this step.
    fn refinement(&mut self, s: &Scene, done: u32, n: u32) -> Result<Frame<'g>> {
        let w = self.win.as_ref().expect("a window");
        let now = (w.swapchain.format, w.swapchain.extent);
        let reuse = self
            .frame
            .as_ref()
            .is_some_and(|f| f.window.is_some() && f.declared == now && f.scene == *s);
        // (A frame that fails to build leaves the last one on screen, as a bad edit does.)
        let f = match reuse {
            true => self.frame.take().expect("checked above"),
            false => {
                let slots = super::largest_step(s.output.samples).max(n - done);
                self.build(s, Some(1..1 + slots), Some(SampleWindow::default()))?
            }
        };
        // Slot j (1..) draws sample j + done - 1: samples done..n, the slots past n skipped.
        let window = SampleWindow {
            shift: done - 1,
            end: n,
        };
        Ok(Frame {
            samples: n,
            window: Some(window),
            ..f
        })
    }

    /// The view's frame of `s`: the scene's graph, `range` of its samples added onto the
    /// kept accumulation image (moved each run by its window, where `window` gives the
    /// first), and the present node into the swapchain's image.
    fn build(
        &mut self,
        s: &Scene,
        range: Option<Range<u32>>,
        window: Option<SampleWindow>,
    ) -> Result<Frame<'g>> {
        let encoded = self.encoded(s);
        let size = self.size;
        let w = self.win.as_mut().expect("a window");
        if w.swapchain.encoded() != encoded {
            w.swapchain.recreate(self.gpu, size, encoded)?;
        }
        let declared = (w.swapchain.format, w.swapchain.extent);
        let mut options = RenderOptions::from_env();
        let repeatable = range.as_ref().is_none_or(|r| r.start == 0);
        let samples = range.as_ref().map_or(s.output.samples, |r| r.end);
        options.sample_range = range;
        options.windowed = window.is_some();
        let mut target = None;
        let renderer = Renderer::with_frame(self.gpu, s, &self.assets, options, |g, layout| {
            let e = declared.1;
            let image = g
                .desc
                .add_image(swapchain_image(declared.0, e.width, e.height));
            g.add(Present {
                source: layout.bits.unwrap_or(layout.color),
                target: image,
            });
            target = Some(image);
        })?;
        Ok(Frame {
            renderer,
            scene: s.clone(),
            swapchain_image: target.expect("the present node was added"),
            declared,
            samples: samples.min(crate::accum::sample_count(s).max(1)),
            repeatable,
            window,
        })
    }

    /// The kept accumulation image for `f`: made (or made again, for a new size or usage)
    /// only where `f` starts the sum, since a new image holds no samples.
    fn accum_for(
        &mut self,
        f: &Frame,
    ) -> Result<Option<(ImageId, vk::Image, vk::ImageUsageFlags)>> {
        let Some(k) = f.renderer.kept_accum() else {
            return Ok(None);
        };
        let fits = |a: &Accum| a.size == k.size && a.usage.contains(k.usage);
        if !self.accum.as_ref().is_some_and(fits) {
            anyhow::ensure!(f.repeatable, "the kept accumulation image was lost");
            if let Some(a) = self.accum.take() {
                unsafe { self.gpu.device.device_wait_idle() }?;
                drop(a);
            }
            let image = k.create(self.gpu, "view accumulation")?;
            self.accum = Some(Accum {
                image,
                size: k.size,
                usage: k.usage,
            });
        }
        let a = self.accum.as_ref().expect("made above");
        Ok(Some((k.id, a.image.handle, a.usage)))
    }

    /// Run the current frame into an acquired swapchain image and present it. None when the
    /// swapchain was stale (it is made again, and so must the frame be).
    fn show(&mut self) -> Result<Option<FrameStats>> {
        let Some(f) = self.frame.take() else {
            return Ok(None);
        };
        let accum = self.accum_for(&f)?;
        let w = self.win.as_mut().expect("a window");
        let Some(acquired) = w.swapchain.acquire(f.swapchain_image)? else {
            self.recreate()?;
            return Ok(None);
        };
        let b = w.swapchain.bindings(&acquired);
        let images: Vec<_> = b.images.iter().copied().chain(accum).collect();
        let stats = f.renderer.run_bound(&Bindings {
            images: &images,
            window: f.window,
            ..b
        })?;
        let fresh = w.swapchain.present(self.gpu, acquired)?;
        self.frame = Some(f);
        if !fresh {
            self.recreate()?;
        }
        Ok(Some(stats))
    }

    /// A swapchain for the window as it is now; the frame declared for the old one goes.
    fn recreate(&mut self) -> Result<()> {
        let w = self.win.as_mut().expect("a window");
        let size = w.window.inner_size();
        let size = (size.width.max(1), size.height.max(1));
        let encoded = w.swapchain.encoded();
        w.swapchain.recreate(self.gpu, size, encoded)?;
        let e = w.swapchain.extent;
        if (e.width, e.height) != self.size {
            self.size = (e.width, e.height);
            self.done = 0;
        }
        Ok(())
    }

    /// One refinement step: the next sample count's frame, shown.
    fn step(&mut self) -> Result<()> {
        let target = self.target();
        let Some(n) = next_level(self.done, target) else {
            return Ok(());
        };
        let t0 = Instant::now();
        let incremental = self.incremental();
        let s = self.view_scene(if incremental { target } else { n });
        let built = match (incremental, self.done) {
            (false, _) => self.build(&s, None, None),
            (true, 0) => self.build(&s, Some(0..n), None),
            (true, done) => self.refinement(&s, done, n),
        };
        let frame = match built {
            Ok(f) => f,
            Err(e) => {
                // The edit parsed but the device refuses it: as bad as a syntax error.
                self.done = target;
                self.bad_edit(&e);
                return Ok(());
            }
        };
        self.frame = Some(frame);
        let Some(stats) = self.show()? else {
            // A stale swapchain: the next step builds this one again.
            self.frame = None;
            return Ok(());
        };
        self.done = n;
        // RUST_LOG=specula=info: what each refinement step cost, for measuring the view.
        log::info!(
            "{n} samples at {}x{}: {:.1} ms to the screen (GPU {:.1} ms)",
            s.output.width,
            s.output.height,
            t0.elapsed().as_secs_f64() * 1e3,
            stats.gpu_total_ms
        );
        if let Some(t0) = self.changed_first.take() {
            eprintln!(
                "specula view: reloaded, first frame {:.0} ms after the save",
                t0.elapsed().as_secs_f64() * 1e3
            );
        }
        self.set_title(Some(&stats));
        self.send_to_tev()?;
        if n >= target {
            if let Some(p) = self.args.screenshot.clone() {
                self.write(&p)?;
            }
        }
        Ok(())
    }

    /// Show the picture again (the window asked): the last frame where it can run again, else
    /// a frame that resolves the kept samples without adding any.
    fn redraw(&mut self) -> Result<()> {
        let Some(f) = &self.frame else {
            return Ok(());
        };
        let w = self.win.as_ref().expect("a window");
        if self.done == 0 || f.declared != (w.swapchain.format, w.swapchain.extent) {
            // The view starts again (a resize, a drag): the next step shows a new picture.
            self.done = 0;
            return Ok(());
        }
        if let (false, true) = (f.repeatable, f.window.is_some()) {
            // No slot draws: the kept samples resolved again.
            let window = SampleWindow {
                shift: self.done - 1,
                end: self.done,
            };
            self.frame.as_mut().expect("checked above").window = Some(window);
        } else if !f.repeatable {
            let (s, kept) = (f.scene.clone(), f.samples);
            self.frame = Some(self.build(&s, Some(kept..kept), None)?);
        }
        match self.show()? {
            Some(stats) => log::info!("shown again: {:.1} ms GPU", stats.gpu_total_ms),
            None => self.frame = None,
        }
        Ok(())
    }

    /// The picture on screen to the display server, where there is one (`--tev`): its
    /// output read back as `render` writes an EXR of it.
    fn send_to_tev(&mut self) -> Result<()> {
        let (Some(tev), Some(f)) = (self.tev.as_mut(), &self.frame) else {
            return Ok(());
        };
        if !tev.connected() {
            return Ok(());
        }
        let name = self
            .args
            .scene
            .file_name()
            .map_or("specula view".into(), |n| n.to_string_lossy().into_owned());
        tev.show(&name, &f.renderer.read_output()?);
        Ok(())
    }

    /// Write the picture on screen to `path` (PNG or EXR) as `render` writes its output.
    fn write(&self, path: &Path) -> Result<()> {
        let Some(f) = &self.frame else {
            return Ok(());
        };
        let prov = Provenance::of(self.gpu, &f.scene, Some(&self.args.scene), &[], 0.0);
        crate::cli::render::save_output(&f.renderer, path, &prov)
    }

    fn restart(&mut self) {
        self.done = 0;
    }

    fn key(&mut self, el: &ActiveEventLoop, key: &Key) {
        match key.as_ref() {
            Key::Named(NamedKey::Escape) | Key::Character("q") => el.exit(),
            Key::Character("r") => {
                self.orbit = Orbit::of(&self.scene.camera);
                self.restart();
            }
            Key::Character("c") => {
                let mut c = self.scene.camera.clone();
                self.orbit.apply(&mut c);
                println!("{}", super::camera_toml(&c));
            }
            Key::Character("s") => {
                if let Err(e) = self.save() {
                    eprintln!("specula view: {}", one_line(&e));
                }
            }
            _ => {}
        }
    }

    /// The save key: the PNG and the EXR of `--output`'s name.
    fn save(&self) -> Result<()> {
        if self.frame.is_none() {
            return Ok(());
        }
        let (png, exr) = (
            self.args.output.with_extension("png"),
            self.args.output.with_extension("exr"),
        );
        self.write(&png)?;
        self.write(&exr)?;
        eprintln!(
            "specula view: wrote {} and {}",
            png.display(),
            exr.display()
        );
        Ok(())
    }

    fn mouse_moved(&mut self, x: f64, y: f64) {
        let (dx, dy) = ((x - self.cursor.0) as f32, (y - self.cursor.1) as f32);
        self.cursor = (x, y);
        let Some(b) = self.dragging else { return };
        let (w, h) = self.size;
        match b {
            MouseButton::Left => self.orbit.rotate(dx, dy, w as f32),
            _ => self.orbit.pan(dx, dy, h as f32, self.scene.camera.fov_y),
        }
        self.restart();
    }

    /// After a resize: a swapchain of the window's new size before the next render.
    fn resize_if_needed(&mut self) -> Result<()> {
        let Some(w) = &mut self.win else {
            return Ok(());
        };
        let e = w.swapchain.extent;
        if (e.width, e.height) != self.size {
            let encoded = w.swapchain.encoded();
            w.swapchain.recreate(self.gpu, self.size, encoded)?;
            let e = w.swapchain.extent;
            self.size = (e.width, e.height);
            self.done = 0;
        }
        Ok(())
    }
}

/// GPU time per pass kind, summed over the frame's passes, largest first.
fn by_kind(s: &FrameStats) -> String {
    let mut kinds: Vec<(&str, f64)> = Vec::new();
    for p in &s.passes {
        match kinds.iter_mut().find(|k| k.0 == p.kind) {
            Some(k) => k.1 += p.gpu_ms,
            None => kinds.push((p.kind, p.gpu_ms)),
        }
    }
    kinds.sort_by(|a, b| b.1.total_cmp(&a.1));
    kinds
        .iter()
        .take(5)
        .map(|(k, ms)| format!("{k} {ms:.1}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl ApplicationHandler<Changed> for App<'_> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.win.is_none() {
            if let Err(e) = self.open(el) {
                self.fatal = Some(e);
                el.exit();
            }
        }
    }

    fn user_event(&mut self, _el: &ActiveEventLoop, _ev: Changed) {
        let now = Instant::now();
        self.changed = Some(now);
        self.changed_first.get_or_insert(now);
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, ev: WindowEvent) {
        match ev {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                let size = (size.width.max(1), size.height.max(1));
                if self.win.is_some() && size != self.size {
                    self.size = size;
                    self.done = 0;
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw() {
                    self.fatal = Some(e);
                    el.exit();
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                self.key(el, &event.logical_key)
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.dragging = (state == ElementState::Pressed).then_some(button);
            }
            WindowEvent::CursorMoved { position, .. } => self.mouse_moved(position.x, position.y),
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.orbit.zoom(steps);
                self.restart();
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if self.win.is_none() {
            return;
        }
        if let Some(t) = self.changed {
            if t.elapsed() < SETTLE {
                el.set_control_flow(ControlFlow::WaitUntil(t + SETTLE));
                return;
            }
            self.changed = None;
            self.reload();
        }
        if let Err(e) = self.resize_if_needed().and_then(|_| self.step()) {
            self.fatal = Some(e);
            el.exit();
            return;
        }
        let finished = next_level(self.done, self.target()).is_none();
        if finished && self.args.screenshot.is_some() && !self.args.keep_open && self.bad.is_none()
        {
            el.exit();
            return;
        }
        el.set_control_flow(if finished {
            ControlFlow::Wait
        } else {
            ControlFlow::Poll
        });
    }
}
