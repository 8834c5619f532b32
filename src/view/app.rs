//! The window's event loop: input, reloads, and one refinement step at a time between events.

use super::present::{Presenter, Shown};
use super::watch::{scene_files, Watch};
use super::{next_level, save_image, Orbit, ViewArgs, MAX_REFINE};
use crate::assets::{self, Assets};
use crate::cli::one_line;
use crate::graph::execute::FrameStats;
use crate::image_io::{self, Rgba32f, Rgba8};
use crate::render::Renderer;
use crate::scene::{self, Scene};
use crate::vk::Gpu;
use crate::InputError;
use anyhow::{Context as _, Result};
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

struct State {
    window: Arc<Window>,
    presenter: Option<Presenter>,
    watch: Watch,
    /// The last image shown (linear), its 8-bit bits where the scene has them, and its samples.
    image: Option<(Rgba32f, Option<Rgba8>, u32)>,
    size: (u32, u32),
    // Dropped last: everything above was made on it.
    gpu: Gpu,
}

struct App {
    args: ViewArgs,
    proxy: EventLoopProxy<Changed>,
    scene: Scene,
    assets: Option<Assets>,
    orbit: Orbit,
    state: Option<State>,
    /// Samples of the image on screen for the current view; 0 when it must start again.
    done: u32,
    /// When a watched file last changed, not yet reloaded.
    changed: Option<Instant>,
    /// The first change since the last shown frame (for the save-to-frame latency).
    changed_first: Option<Instant>,
    /// A bad edit's error line, shown in the title until the next good save.
    bad: Option<String>,
    cursor: (f64, f64),
    dragging: Option<MouseButton>,
    status: u8,
    fatal: Option<anyhow::Error>,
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

pub fn run(args: ViewArgs, scene: Scene, display: &str) -> Result<u8> {
    let scene = for_view(scene, args.keep_refining);
    let event_loop = EventLoop::<Changed>::with_user_event()
        .build()
        .map_err(|e| InputError(format!("view: cannot open display {display}: {e}")))?;
    let assets = assets::load(&scene)?;
    let mut app = App {
        proxy: event_loop.create_proxy(),
        orbit: Orbit::of(&scene.camera),
        args,
        scene,
        assets: Some(assets),
        state: None,
        done: 0,
        changed: None,
        changed_first: None,
        bad: None,
        cursor: (0.0, 0.0),
        dragging: None,
        status: 0,
        fatal: None,
    };
    event_loop
        .run_app(&mut app)
        .context("running the window's event loop")?;
    if let Some(st) = app.state.take() {
        app.status = app.status.max(close(st));
    }
    match app.fatal {
        Some(e) => Err(e),
        None => Ok(app.status),
    }
}

/// Free the window's Vulkan objects; 3 when validation reported anything.
fn close(mut st: State) -> u8 {
    if let Some(p) = st.presenter.take() {
        p.destroy(&st.gpu);
    }
    crate::cli::validation_status(&st.gpu)
}

impl App {
    fn open(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let (w, h) = (self.scene.output.width, self.scene.output.height);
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
        let mut opts = crate::vk::GpuOptions::from_env();
        opts.validate |= self.args.validate;
        if self.args.device.is_some() {
            opts.device = self.args.device.clone();
        }
        let gpu = Gpu::with_display(&opts, display)?;
        let surface =
            unsafe { ash_window::create_surface(&gpu.entry, &gpu.instance, display, handle, None) }
                .context("creating the window's Vulkan surface")?;
        let size = window.inner_size();
        let size = (size.width.max(1), size.height.max(1));
        let presenter = Presenter::new(&gpu, surface, size)?;
        let proxy = self.proxy.clone();
        let mut watch = Watch::new(move || {
            let _ = proxy.send_event(Changed);
        })?;
        watch.set(scene_files(&self.scene))?;
        self.state = Some(State {
            window,
            presenter: Some(presenter),
            watch,
            image: None,
            size,
            gpu,
        });
        Ok(())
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

    /// Reload the scene and its files; a bad edit keeps everything as it was.
    fn reload(&mut self) {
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
                self.assets = Some(a);
                self.bad = None;
                self.done = 0;
                if let Some(st) = &mut self.state {
                    if let Err(e) = st.watch.set(scene_files(&self.scene)) {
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
        let Some(st) = &self.state else { return };
        let name = self.args.scene.display();
        let samples = st.image.as_ref().map_or(0, |i| i.2);
        let mut t = format!("specula view: {name}: {samples}/{} samples", self.target());
        if let Some(s) = stats {
            t += &format!(", GPU {:.1} ms: {}", s.gpu_total_ms, by_kind(s));
        }
        if let Some(bad) = &self.bad {
            t = format!("{t} | {bad}");
        }
        st.window.set_title(&t);
    }

    /// One refinement step: render the next sample count and show it.
    fn step(&mut self) -> Result<()> {
        let Some(n) = next_level(self.done, self.target()) else {
            return Ok(());
        };
        let st = self.state.as_mut().expect("a window");
        let mut s = self.scene.clone();
        self.orbit.apply(&mut s.camera);
        (s.output.width, s.output.height) = st.size;
        s.output.samples = n;
        let assets = self.assets.as_ref().expect("assets");
        let t0 = Instant::now();
        let rendered = Renderer::with_assets(&st.gpu, &s, assets).and_then(|r| {
            let stats = r.run()?;
            Ok((r.read_output()?, r.read_output_bits(), stats))
        });
        let (img, bits, stats) = match rendered {
            Ok(x) => x,
            Err(e) => {
                // The edit parsed but the device refuses it: as bad as a syntax error.
                self.done = self.target();
                self.bad_edit(&e);
                return Ok(());
            }
        };
        st.image = Some((img, bits, n));
        self.done = n;
        self.show()?;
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
        if n >= self.target() {
            if let Some(p) = self.args.screenshot.clone() {
                let st = self.state.as_ref().expect("a window");
                let (img, bits, _) = st.image.as_ref().expect("an image");
                save_image(&p, img, bits.as_ref())?;
            }
        }
        Ok(())
    }

    /// Present the last image; a stale swapchain is recreated and the view rendered again.
    fn show(&mut self) -> Result<()> {
        let st = self.state.as_mut().expect("a window");
        let Some((img, bits, _)) = &st.image else {
            return Ok(());
        };
        let bytes = match bits {
            Some(b) => b.pixels.concat(),
            None => img
                .pixels
                .iter()
                .flat_map(|p| {
                    [
                        image_io::linear_to_srgb8(p[0]),
                        image_io::linear_to_srgb8(p[1]),
                        image_io::linear_to_srgb8(p[2]),
                        255,
                    ]
                })
                .collect(),
        };
        let presenter = st.presenter.as_mut().expect("a presenter");
        if presenter.present(&st.gpu, &bytes, (img.width, img.height))? == Shown::Stale {
            let size = st.window.inner_size();
            st.size = (size.width.max(1), size.height.max(1));
            presenter.recreate(&st.gpu, st.size)?;
            st.size = (presenter.extent.width, presenter.extent.height);
            self.done = 0;
        }
        Ok(())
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

    /// The save key: PNG and EXR beside each other (PNG only for 8-bit stored bits).
    fn save(&self) -> Result<()> {
        let Some((img, bits, _)) = self.state.as_ref().and_then(|s| s.image.as_ref()) else {
            return Ok(());
        };
        let png = self.args.output.with_extension("png");
        save_image(&png, img, bits.as_ref())?;
        let mut wrote = png.display().to_string();
        if bits.is_none() {
            let exr = self.args.output.with_extension("exr");
            save_image(&exr, img, None)?;
            wrote += &format!(" and {}", exr.display());
        }
        eprintln!("specula view: wrote {wrote}");
        Ok(())
    }

    fn mouse_moved(&mut self, x: f64, y: f64) {
        let (dx, dy) = ((x - self.cursor.0) as f32, (y - self.cursor.1) as f32);
        self.cursor = (x, y);
        let Some(b) = self.dragging else { return };
        let (w, h) = self.state.as_ref().map_or((1, 1), |s| s.size);
        match b {
            MouseButton::Left => self.orbit.rotate(dx, dy, w as f32),
            _ => self.orbit.pan(dx, dy, h as f32, self.scene.camera.fov_y),
        }
        self.restart();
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

impl ApplicationHandler<Changed> for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.state.is_none() {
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
                if let Some(st) = &mut self.state {
                    let size = (size.width.max(1), size.height.max(1));
                    if size != st.size {
                        st.size = size;
                        self.done = 0;
                    }
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.show() {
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
        if self.state.is_none() {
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

impl App {
    /// After a resize: a swapchain of the window's new size before the next render.
    fn resize_if_needed(&mut self) -> Result<()> {
        let Some(st) = &mut self.state else {
            return Ok(());
        };
        let p = st.presenter.as_mut().expect("a presenter");
        if (p.extent.width, p.extent.height) != st.size {
            p.recreate(&st.gpu, st.size)?;
            st.size = (p.extent.width, p.extent.height);
            self.done = 0;
        }
        Ok(())
    }
}
