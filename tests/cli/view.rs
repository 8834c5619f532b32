//! `specula view` as a person uses it, in a real window on Xvfb (Debian's `xvfb`; each test
//! says it is skipped without it): a screenshot against `specula render`, edits while the
//! window is open (a good save changes the picture, a malformed one leaves the window running
//! with one error line), the window resized, dragged and typed into through `xdotool` (Debian's
//! `xdotool`, which needs no window manager; skipped without it), and no display at all.

use crate::common;
use common::*;
use specula::image_io::Rgba32f;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// An Xvfb server of our own (it picks a free display number), killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Option<Xvfb> {
        if !Path::new("/usr/bin/Xvfb").exists() {
            eprintln!("skipped: /usr/bin/Xvfb not found (scripts/setup.sh installs xvfb)");
            return None;
        }
        let mut child = Command::new("/usr/bin/Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1024x768x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let n: u32 = line.trim().parse().expect("Xvfb prints its display number");
        Some(Xvfb {
            child,
            display: format!(":{n}"),
        })
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn view(x: &Xvfb, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_specula"));
    cmd.arg("view")
        .args(args)
        .current_dir(manifest())
        .env("DISPLAY", &x.display)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

fn no_validation_messages(err: &str) {
    assert!(
        !err.lines().any(|l| l.starts_with("validation ")),
        "validation messages: {err}"
    );
}

#[test]
fn screenshot_matches_render() {
    let Some(x) = Xvfb::start() else { return };
    let dir = out_dir("view-shot");
    let (shot, rendered) = (dir.join("view.png"), dir.join("render.png"));
    let _ = std::fs::remove_file(&shot);
    let scene = "scenes/envmap-room.toml";
    let out = view(&x, &[scene, "--validate", "--screenshot", path_str(&shot)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    no_validation_messages(&err);
    let (code, _, err) = specula(
        &["render", scene, "--validate", "-o", path_str(&rendered)],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let a = specula::image_io::load_linear(&shot).unwrap();
    let b = specula::image_io::load_linear(&rendered).unwrap();
    assert_eq!(
        (a.width, a.height),
        (480, 320),
        "the scene's size is the first size"
    );
    let stats = specula::metrics::compare(&b, &a).unwrap();
    assert!(stats.mean_flip < 0.02, "mean FLIP {}", stats.mean_flip);
}

/// A glTF file is a scene (issue 25): the view opens it as `render` renders it.
#[test]
fn a_gltf_file_views_as_render_renders_it() {
    let Some(data) = data_dir() else { return };
    let Some(x) = Xvfb::start() else { return };
    let dir = out_dir("view-gltf");
    let (shot, rendered) = (dir.join("view.png"), dir.join("render.png"));
    let _ = std::fs::remove_file(&shot);
    let model = data.join("gltf-samples-via-assimp/BoxTextured-glTF-Binary/BoxTextured.glb");
    let model = path_str(&model);
    let out = view(&x, &[model, "--validate", "--screenshot", path_str(&shot)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    no_validation_messages(&err);
    let (code, _, err) = specula(
        &[
            "render",
            model,
            "--validate",
            "--quiet",
            "-o",
            path_str(&rendered),
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let a = specula::image_io::load_linear(&shot).unwrap();
    let b = specula::image_io::load_linear(&rendered).unwrap();
    assert_eq!((a.width, a.height), (b.width, b.height));
    let stats = specula::metrics::compare(&b, &a).unwrap();
    assert!(stats.mean_flip < 0.02, "mean FLIP {}", stats.mean_flip);
}

/// The built-in showcase, shrunk: its glass pane makes the samples sum by add passes (a
/// sample image of their own), which take no sample range, so each refinement step renders
/// all its samples again. The view used to ask for a range anyway and stopped on an internal
/// error; now it matches `render`.
#[test]
fn translucent_accumulated_scene_views_like_render() {
    let Some(x) = Xvfb::start() else { return };
    let dir = out_dir("view-translucent");
    let (shot, rendered) = (dir.join("view.png"), dir.join("render.png"));
    let _ = std::fs::remove_file(&shot);
    let scene = dir.join("showcase.toml");
    let text = std::fs::read_to_string(manifest().join("scenes/showcase.toml"))
        .unwrap()
        .replace("width = 1280\nheight = 720", "width = 320\nheight = 180");
    assert!(text.contains("opacity = 0.45") && text.contains("samples = 4"));
    std::fs::write(&scene, text).unwrap();
    let out = view(
        &x,
        &[
            path_str(&scene),
            "--validate",
            "--screenshot",
            path_str(&shot),
        ],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    no_validation_messages(&err);
    let (code, _, err) = specula(
        &["render", path_str(&scene), "-o", path_str(&rendered)],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let a = specula::image_io::load_linear(&shot).unwrap();
    let b = specula::image_io::load_linear(&rendered).unwrap();
    assert_eq!((a.width, a.height), (320, 180));
    assert!(
        a.pixels == b.pixels,
        "the view's picture differs from render's"
    );
}

fn scene_text(color: &str) -> String {
    format!(
        "[output]\nwidth = 160\nheight = 90\nbackground = [0.0, 0.0, 0.0]\n\n\
         [camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n\n\
         [[materials]]\nname = \"m\"\nshading = \"unlit\"\ncolor = {color}\n\n\
         [[objects]]\nmesh = \"quad\"\nmaterial = \"m\"\n"
    )
}

/// Save like an editor that writes a new file and renames it over the old one.
fn save(path: &Path, text: &str) {
    let tmp = path.with_extension("toml.new");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

/// The screenshot once it is newer than `since` and `size` pixels when given (waits up to 60 s).
fn shot_after(
    shot: &Path,
    since: Option<std::time::SystemTime>,
    size: Option<(u32, u32)>,
    child: &mut Child,
) -> Rgba32f {
    let t0 = Instant::now();
    loop {
        assert!(child.try_wait().unwrap().is_none(), "the view exited");
        let m = std::fs::metadata(shot).and_then(|m| m.modified()).ok();
        if m.is_some() && (since.is_none() || m > since) {
            if let Ok(img) = specula::image_io::load_linear(shot) {
                if size.is_none_or(|s| s == (img.width, img.height)) {
                    return img;
                }
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no new screenshot");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The centre pixel of the screenshot once it is newer than `since`.
fn centre_after(shot: &Path, since: Option<std::time::SystemTime>, child: &mut Child) -> [f32; 4] {
    let img = shot_after(shot, since, None, child);
    img.pixels[(img.height / 2 * img.width + img.width / 2) as usize]
}

fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

#[test]
fn edits_while_open_change_the_picture_and_a_bad_save_keeps_it_running() {
    let Some(x) = Xvfb::start() else { return };
    let dir = out_dir("view-edit");
    let (scene, shot): (PathBuf, PathBuf) = (dir.join("live.toml"), dir.join("live.png"));
    let _ = std::fs::remove_file(&shot);
    save(&scene, &scene_text("[1.0, 0.0, 0.0]"));
    let mut child = view(
        &x,
        &[
            path_str(&scene),
            "--validate",
            "--screenshot",
            path_str(&shot),
            "--keep-open",
        ],
    )
    .spawn()
    .unwrap();
    let red = centre_after(&shot, None, &mut child);
    assert!(red[0] > 0.9 && red[2] < 0.1, "{red:?}");

    let before = modified(&shot);
    save(&scene, &scene_text("[0.0, 0.0, 1.0]"));
    let blue = centre_after(&shot, before, &mut child);
    assert!(blue[2] > 0.9 && blue[0] < 0.1, "{blue:?}");

    // A syntax error: the window stays, the picture stays, one line names the file.
    let before = modified(&shot);
    save(
        &scene,
        &scene_text("[0.0, 1.0, 0.0]").replace("color =", "color = = "),
    );
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "a bad save closed the window"
    );
    assert_eq!(modified(&shot), before, "a bad save replaced the picture");

    save(&scene, &scene_text("[0.0, 1.0, 0.0]"));
    let green = centre_after(&shot, before, &mut child);
    assert!(green[1] > 0.9 && green[0] < 0.1, "{green:?}");

    let err = stop(child);
    eprintln!("{err}");
    let bad: Vec<&str> = err.lines().filter(|l| l.contains("live.toml:")).collect();
    assert_eq!(bad.len(), 1, "one error line for the bad save: {err}");
    assert!(
        bad[0].contains(":13:9: materials[0].color:"),
        "file, line and key: {}",
        bad[0]
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn no_display_is_one_line_and_exit_2() {
    let shot = out_dir("view-nodisplay").join("x.png");
    let _ = std::fs::remove_file(&shot);
    for display in [None, Some(":4093")] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_specula"));
        cmd.args([
            "view",
            "scenes/simple.toml",
            "--screenshot",
            path_str(&shot),
        ])
        .current_dir(manifest())
        .env_remove("WAYLAND_DISPLAY");
        match display {
            None => cmd.env_remove("DISPLAY"),
            Some(d) => cmd.env("DISPLAY", d),
        };
        let out = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{display:?}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{display:?}: one line: {err}"
        );
        assert!(err.contains("display"), "{display:?}: {err}");
        assert!(!shot.exists());
    }
}

const XDOTOOL: &str = "/usr/bin/xdotool";

fn have_xdotool() -> bool {
    let ok = Path::new(XDOTOOL).exists();
    if !ok {
        eprintln!("skipped: {XDOTOOL} not found (scripts/setup.sh installs xdotool)");
    }
    ok
}

/// Run `xdotool args` on the server's display; its standard output.
fn xdo(x: &Xvfb, args: &[&str]) -> String {
    let out = Command::new(XDOTOOL)
        .args(args)
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    assert!(out.status.success(), "xdotool {args:?}: {out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The view's window, once it is mapped (waits up to 60 s); it is given the keyboard focus
/// (there is no window manager to give it).
fn window(x: &Xvfb) -> String {
    let t0 = Instant::now();
    loop {
        let out = Command::new(XDOTOOL)
            .args(["search", "--onlyvisible", "--name", "^specula view"])
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        if let Some(id) = String::from_utf8_lossy(&out.stdout).lines().next() {
            let id = id.trim().to_string();
            xdo(x, &["windowfocus", "--sync", &id]);
            return id;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no view window");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The simple scene at 192x108 with 4 antialiasing samples (refinement has steps).
fn small_scene(dir: &Path) -> (PathBuf, String) {
    let text = std::fs::read_to_string(manifest().join("scenes/simple.toml"))
        .unwrap()
        .replace(
            "width = 1280\nheight = 720\n",
            "width = 192\nheight = 108\nsamples = 4\n",
        );
    assert!(
        text.contains("samples = 4"),
        "the simple scene's size changed"
    );
    let path = dir.join("small.toml");
    std::fs::write(&path, &text).unwrap();
    (path, text)
}

/// `specula render scene` at `size` into `out` (EXR); the image.
fn render(scene: &Path, size: (u32, u32), out: &Path) -> Rgba32f {
    let (w, h) = (size.0.to_string(), size.1.to_string());
    let args = [
        "render",
        path_str(scene),
        "--validate",
        "--width",
        &w,
        "--height",
        &h,
        "-o",
        path_str(out),
    ];
    let (code, _, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    specula::image_io::load_linear(out).unwrap()
}

fn flip(a: &Rgba32f, b: &Rgba32f) -> f64 {
    specula::metrics::compare(a, b).unwrap().mean_flip
}

/// Stop the view; its standard error, checked for validation messages and panics.
fn stop(mut child: Child) -> String {
    child.kill().unwrap();
    let _ = child.wait();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    no_validation_messages(&err);
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn a_resized_window_renders_at_its_new_size() {
    let dir = out_dir("view-resize");
    let (scene, _) = small_scene(&dir);
    resized_view_is_render_at_that_size(&dir, &scene);
}

/// A `[[composite]]` scene's renders are scenes of their own: resized, the view used to show
/// a blank frame (the renders kept the file's size). Now each takes the window's size, as
/// `render --width --height` does.
#[test]
fn a_resized_composite_renders_at_its_new_size() {
    let dir = out_dir("view-resize-composite");
    let text = std::fs::read_to_string(manifest().join("scenes/composite.toml"))
        .unwrap()
        .replace("width = 640\nheight = 360\n", "width = 192\nheight = 108\n");
    assert!(
        text.contains("width = 192"),
        "the composite scene's size changed"
    );
    assert!(
        !text.contains(".png") && !text.contains(".exr"),
        "no files to resolve"
    );
    let scene = dir.join("composite.toml");
    std::fs::write(&scene, &text).unwrap();
    resized_view_is_render_at_that_size(&dir, &scene);
}

/// The view of `scene` (192x108) resized to 250x140 shows the floats `render` writes at
/// 250x140.
fn resized_view_is_render_at_that_size(dir: &Path, scene: &Path) {
    let Some(x) = Xvfb::start() else { return };
    if !have_xdotool() {
        return;
    }
    let shot = dir.join("shot.exr");
    let _ = std::fs::remove_file(&shot);
    let args = [
        path_str(scene),
        "--validate",
        "--screenshot",
        path_str(&shot),
        "--keep-open",
    ];
    let mut child = view(&x, &args).spawn().unwrap();
    let first = shot_after(&shot, None, None, &mut child);
    assert_eq!((first.width, first.height), (192, 108));
    let win = window(&x);
    let before = modified(&shot);
    xdo(&x, &["windowsize", &win, "250", "140"]);
    let resized = shot_after(&shot, before, Some((250, 140)), &mut child);
    let reference = render(scene, (250, 140), &dir.join("render-250x140.exr"));
    assert!(
        reference.pixels.iter().any(|p| *p != reference.pixels[0]),
        "render gives a picture of one colour"
    );
    // The same samples added in the same order: the same floats as `render`.
    assert!(
        resized.pixels == reference.pixels,
        "the resized view differs from render at 250x140 (mean FLIP {})",
        flip(&resized, &reference)
    );
    stop(child);
}

#[test]
fn drag_orbits_reset_restores_c_prints_the_camera_and_s_saves() {
    let Some(x) = Xvfb::start() else { return };
    if !have_xdotool() {
        return;
    }
    let dir = out_dir("view-input");
    let (scene, text) = small_scene(&dir);
    let (shot, saved) = (dir.join("shot.exr"), dir.join("saved.png"));
    for f in [&shot, &saved, &saved.with_extension("exr")] {
        let _ = std::fs::remove_file(f);
    }
    let args = [
        path_str(&scene),
        "--validate",
        "--screenshot",
        path_str(&shot),
        "--keep-open",
        "-o",
        path_str(&saved),
    ];
    let mut child = view(&x, &args).spawn().unwrap();
    // Standard output line by line, for the printed camera.
    let (tx, lines) = mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    let first = shot_after(&shot, None, None, &mut child);
    let reference = render(&scene, (192, 108), &dir.join("render.exr"));
    assert!(
        flip(&first, &reference) < 1e-6,
        "the first picture is render's"
    );
    let win = window(&x);

    // Drag with the left button: the camera orbits, the picture changes.
    let before = modified(&shot);
    xdo(
        &x,
        &[
            "mousemove",
            "--window",
            &win,
            "60",
            "50",
            "mousedown",
            "1",
            "mousemove",
            "--window",
            &win,
            "120",
            "40",
            "mouseup",
            "1",
        ],
    );
    let orbited = shot_after(&shot, before, None, &mut child);
    assert!(
        flip(&orbited, &first) > 0.05,
        "the drag left the picture as it was (mean FLIP {})",
        flip(&orbited, &first)
    );

    // c prints the camera as TOML, every key of it (shutter last); pasted into the scene it
    // renders the same view.
    xdo(&x, &["key", "c"]);
    let mut printed = Vec::new();
    while !printed
        .last()
        .is_some_and(|l: &String| l.starts_with("shutter"))
    {
        let l = lines
            .recv_timeout(Duration::from_secs(30))
            .expect("c prints the camera");
        if l.starts_with("[camera]") || !printed.is_empty() {
            printed.push(l);
        }
    }
    let printed = printed.join("\n") + "\n";
    for k in [
        "up",
        "fov_y",
        "near",
        "far",
        "aperture",
        "focus_distance",
        "shutter",
    ] {
        assert!(printed.contains(&format!("\n{k} = ")), "{k} in {printed}");
    }
    let start = text.find("[camera]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let pasted_text = format!("{}{}{}", &text[..start], printed, &text[end..]);
    let camera = specula::scene::parse_str(&printed, Path::new("camera.toml"))
        .expect("the printed camera parses")
        .camera;
    let original = specula::scene::parse_str(&text, &scene).unwrap().camera;
    assert_ne!(
        camera.position, original.position,
        "the drag moved the camera"
    );
    let pasted = dir.join("pasted.toml");
    std::fs::write(&pasted, pasted_text).unwrap();
    let from_paste = render(&pasted, (192, 108), &dir.join("pasted.exr"));
    // The printed numbers read back as the same floats; the view and render may still
    // differ in how the picture is made, so near, not bit-equal.
    let f = flip(&from_paste, &orbited);
    assert!(
        f < 0.01,
        "the pasted camera renders another view (mean FLIP {f})"
    );

    // Unmapped and mapped again, the window asks for its picture again: a frame that resolves
    // the kept samples without adding any (the save below is from that frame).
    xdo(&x, &["windowunmap", "--sync", &win]);
    xdo(&x, &["windowmap", "--sync", &win]);
    xdo(&x, &["windowfocus", "--sync", &win]);

    // s writes the picture on screen as PNG and EXR, through render's writer (a temporary
    // file renamed over the target: none is left behind).
    xdo(&x, &["key", "s"]);
    let exr = saved.with_extension("exr");
    let t0 = Instant::now();
    while !(saved.exists() && exr.exists()) {
        assert!(t0.elapsed() < Duration::from_secs(30), "s wrote nothing");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(200));
    let saved_exr = specula::image_io::load_linear(&exr).unwrap();
    assert!(
        saved_exr.pixels == orbited.pixels,
        "the EXR is the picture on screen"
    );
    let saved_png = specula::image_io::load_linear(&saved).unwrap();
    assert!(flip(&saved_png, &orbited) < 0.01);
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");

    // r restores the scene's camera: render's picture again.
    let before = modified(&shot);
    xdo(&x, &["key", "r"]);
    let reset = shot_after(&shot, before, None, &mut child);
    let f = flip(&reset, &reference);
    assert!(
        f < 0.005,
        "the reset view is not the scene's (mean FLIP {f})"
    );
    let err = stop(child);
    assert!(err.contains("wrote"), "{err}");
}

/// The frame of samples 2..4 of 4: only their passes, blending onto the accumulation image as
/// the view keeps it (external, imported as the last step left it), and a clean plan; samples
/// 0..2 start the sum (the first discards) from an image that holds nothing yet.
#[test]
fn a_sample_range_adds_onto_the_kept_accumulation() {
    use specula::features::{DeviceCaps, Features, RenderOptions};
    use specula::graph::{Access, Lifetime};
    let text = std::fs::read_to_string(manifest().join("scenes/simple.toml"))
        .unwrap()
        .replace("height = 720\n", "height = 720\nsamples = 4\n");
    let scene = specula::scene::parse_str(&text, &manifest().join("scenes/simple.toml")).unwrap();
    let assets = specula::assets::load(&scene).unwrap();
    let blend = Some(Access::ColorAttachmentBlend);
    for (range, initial) in [(0..2, None), (2..4, blend)] {
        let options = RenderOptions {
            sample_range: Some(range.clone()),
            ..Default::default()
        };
        let f = Features::decide(&scene, &assets, DeviceCaps::capable(), options);
        let layout = specula::frame::describe_for(&scene, &assets, &f);
        let accum = layout
            .desc
            .image(layout.accum.expect("an accumulation image"));
        assert!(accum.external, "{range:?}");
        assert_eq!(
            accum.lifetime,
            Lifetime::Imported {
                initial,
                final_access: blend
            },
            "{range:?}"
        );
        let samples: Vec<&str> = layout
            .desc
            .passes
            .iter()
            .map(|p| p.name.as_str())
            .filter(|n| n.starts_with("accumulate "))
            .collect();
        let expected: Vec<String> = range.clone().map(|k| format!("accumulate {k}")).collect();
        assert_eq!(samples, expected);
        let first = layout
            .desc
            .passes
            .iter()
            .find(|p| p.name == expected[0])
            .unwrap();
        let discards = first
            .uses
            .iter()
            .any(|u| u.image == layout.accum.unwrap() && u.discard);
        assert_eq!(discards, range.start == 0, "{range:?}");
        let plan = specula::graph::compile(&layout.desc).unwrap();
        specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    }
}

/// A small antialiased scene of `samples` under a background that is not black (folded into
/// the sum, which starts at all samples x background), with `extra` objects.
fn refinement_scene(samples: u32, extra: &str) -> specula::scene::Scene {
    scene_from_str(&format!(
        r#"
[output]
width = 96
height = 64
color = "rgba32f"
background = [0.2, 0.3, 0.8]
samples = {samples}
antialias = true
[camera]
position = [0.0, 0.5, 4.0]
look_at = [0.0, 0.0, 0.0]
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.5]
[[objects]]
mesh = "sphere"
{extra}
"#
    ))
}

/// The kept accumulation image of a refinement frame, and the usage its first and steady
/// frames need of it.
fn accum_usage(
    r: &specula::render::Renderer,
) -> (specula::graph::ImageId, ash::vk::ImageUsageFlags) {
    let id = r.layout.accum.expect("an accumulation image");
    let mut usage = r.plan().images[id.0 as usize].usage;
    if let Some((_, plan)) = r.steady() {
        usage |= plan.images[id.0 as usize].usage;
    }
    (id, usage)
}

/// An accumulation image for `r` to add onto, as the view keeps one.
fn kept_image(gpu: &specula::vk::Gpu, r: &specula::render::Renderer) -> specula::vk::GpuImage {
    let (id, usage) = accum_usage(r);
    let d = r.desc().image(id);
    let info = ash::vk::ImageCreateInfo::default()
        .image_type(ash::vk::ImageType::TYPE_2D)
        .format(d.format)
        .extent(ash::vk::Extent3D {
            width: d.width,
            height: d.height,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(1)
        .samples(ash::vk::SampleCountFlags::TYPE_1)
        .tiling(ash::vk::ImageTiling::OPTIMAL)
        .usage(usage)
        .initial_layout(ash::vk::ImageLayout::UNDEFINED);
    gpu.create_image(&info, "kept accumulation").unwrap()
}

/// Run refinement frame `r` onto `image`, as the view does, and read its picture.
fn run_onto(r: &specula::render::Renderer, image: &specula::vk::GpuImage) -> Rgba32f {
    run_moved_onto(r, image, None)
}

/// [`run_onto`], the run given `window` (a refinement frame's samples this run).
fn run_moved_onto(
    r: &specula::render::Renderer,
    image: &specula::vk::GpuImage,
    window: Option<specula::features::SampleWindow>,
) -> Rgba32f {
    let (id, usage) = accum_usage(r);
    r.run_bound(&specula::graph::execute::Bindings {
        images: &[(id, image.handle, usage)],
        wait: None,
        signal: None,
        window,
    })
    .unwrap();
    r.read_output().unwrap()
}

/// A refinement step's picture on the GPU: samples 0..2 onto a fresh kept accumulation image,
/// then 2..4 onto the same image. With the folded background, the first step must equal the
/// mean of single-sample frames 0 and 1 (an independent plan: each a plain depth-tested render
/// of that sample's camera), and the second `render`'s four-sample picture bit for bit.
#[test]
fn an_intermediate_refinement_step_shows_the_mean_of_its_samples() {
    use specula::features::RenderOptions;
    use specula::render::Renderer;
    let scene = refinement_scene(4, "");
    let assets = specula::assets::load(&scene).unwrap();
    let gpu = gpu();
    let single = |k: usize| {
        let options = RenderOptions {
            only_sample: Some(k),
            ..Default::default()
        };
        let r = Renderer::with_options(&gpu, &scene, &assets, options).unwrap();
        r.run().unwrap();
        r.read_output().unwrap()
    };
    let (s0, s1) = (single(0), single(1));
    let full = {
        let r = Renderer::with_options(&gpu, &scene, &assets, RenderOptions::default()).unwrap();
        r.run().unwrap();
        r.read_output().unwrap()
    };
    let mut kept = None;
    let mut steps = Vec::new();
    for range in [0..2, 2..4] {
        let options = RenderOptions {
            sample_range: Some(range),
            ..Default::default()
        };
        let r = Renderer::with_options(&gpu, &scene, &assets, options).unwrap();
        let image = kept.get_or_insert_with(|| kept_image(&gpu, &r));
        steps.push(run_onto(&r, image));
    }
    drop(kept.take().unwrap());
    let worst = steps[0]
        .pixels
        .iter()
        .zip(s0.pixels.iter().zip(&s1.pixels))
        .flat_map(|(a, (x, y))| (0..4).map(move |c| (a[c] - 0.5 * (x[c] + y[c])).abs()))
        .fold(0.0f32, f32::max);
    // Folding the other two samples' background in and out again rounds at about 1 ulp of
    // 4 x background; a background counted with the wrong weight is off by 0.1 or more.
    assert!(
        worst < 1e-5,
        "step 0..2 against the mean of samples 0 and 1: {worst}"
    );
    assert!(
        steps[1].pixels == full.pixels,
        "step 2..4 differs from render's four samples"
    );
    assert_clean(&gpu);
}

/// The view's refinement frame: one frame with a slot per sample of the largest step, its
/// window (a run's argument, `Bindings::window`) moved for each step after the first, must show
/// what a frame built afresh for each step shows (the path it replaces), bit for bit, at every
/// step of 1, 2, 4, 8 of 8 samples under a folded background; the last is `render`'s picture.
/// Run again with a window that draws nothing, it shows the kept samples unchanged.
#[test]
fn one_refinement_frame_moved_by_its_window_shows_every_step() {
    use specula::features::{RenderOptions, SampleWindow};
    use specula::render::Renderer;
    let scene = refinement_scene(
        8,
        "[[objects]]\nmesh = \"torus\"\ntranslate = [0.8, 0.0, -1.0]",
    );
    let assets = specula::assets::load(&scene).unwrap();
    let gpu = gpu();
    let full = {
        let r = Renderer::with_options(&gpu, &scene, &assets, RenderOptions::default()).unwrap();
        r.run().unwrap();
        r.read_output().unwrap()
    };
    let build = |range: std::ops::Range<u32>, windowed: bool| {
        let options = RenderOptions {
            sample_range: Some(range),
            windowed,
            ..Default::default()
        };
        Renderer::with_options(&gpu, &scene, &assets, options).unwrap()
    };
    // Both paths start with the same first frame (samples 0..1 clear the sum), one frame run
    // onto each path's image. (Bound to a new image, an external image's old view goes: the
    // resolve's descriptor set, written once, read the destroyed view and crashed lavapipe.)
    let first = build(0..1, false);
    let (afresh_image, moved_image) = (kept_image(&gpu, &first), kept_image(&gpu, &first));
    assert!(run_onto(&first, &afresh_image).pixels == run_onto(&first, &moved_image).pixels);
    // The largest step of 1, 2, 4, 8 after the first is 4 samples: slots 1..5.
    let moved = build(1..5, true);
    let mut done = 1;
    for n in [2, 4, 8] {
        let afresh = run_onto(&build(done..n, false), &afresh_image);
        let window = SampleWindow {
            shift: done - 1,
            end: n,
        };
        let windowed = run_moved_onto(&moved, &moved_image, Some(window));
        assert!(
            windowed.pixels == afresh.pixels,
            "step {done}..{n}: the moved frame differs from one built for the step"
        );
        done = n;
    }
    assert!(
        moved.read_output().unwrap().pixels == full.pixels,
        "8 samples against render"
    );
    // A window past every slot adds nothing: the same picture again.
    let past = SampleWindow {
        shift: done - 1,
        end: done,
    };
    assert!(
        run_moved_onto(&moved, &moved_image, Some(past)).pixels == full.pixels,
        "shown again"
    );
    drop((afresh_image, moved_image));
    assert_clean(&gpu);
}

/// `view` keeps its last picture on a hostile save: a 10,000-segment key, a huge sample count
/// and a procedural texture past the texel rule each end in one line, the window staying and
/// the picture not replaced; the next good save shows.
#[test]
fn a_hostile_save_keeps_the_last_picture() {
    let Some(x) = Xvfb::start() else { return };
    let dir = out_dir("view-hostile");
    let (scene, shot): (PathBuf, PathBuf) = (dir.join("live.toml"), dir.join("live.png"));
    let _ = std::fs::remove_file(&shot);
    save(&scene, &scene_text("[1.0, 0.0, 0.0]"));
    let mut child = view(
        &x,
        &[
            path_str(&scene),
            "--screenshot",
            path_str(&shot),
            "--keep-open",
        ],
    )
    .spawn()
    .unwrap();
    let red = centre_after(&shot, None, &mut child);
    assert!(red[0] > 0.9 && red[2] < 0.1, "{red:?}");
    let deep = format!(
        "{}\n[{}]\nx = 1\n",
        scene_text("[0.0, 1.0, 0.0]"),
        vec!["a"; 10_000].join(".")
    );
    let samples =
        scene_text("[0.0, 1.0, 0.0]").replace("[output]\n", "[output]\nsamples = 4294967295\n");
    let procedural = format!(
        "{}\n[[textures]]\nname = \"t\"\nprocedural = {{ kind = \"checker\", size = 16384, cells = 4 }}\n",
        scene_text("[0.0, 1.0, 0.0]")
    );
    let before = modified(&shot);
    for bad in [&deep, &samples, &procedural] {
        save(&scene, bad);
        std::thread::sleep(Duration::from_secs(2));
        assert!(
            child.try_wait().unwrap().is_none(),
            "a hostile save closed the window"
        );
        assert_eq!(
            modified(&shot),
            before,
            "a hostile save replaced the picture"
        );
    }
    save(&scene, &scene_text("[0.0, 0.0, 1.0]"));
    let blue = centre_after(&shot, before, &mut child);
    assert!(blue[2] > 0.9 && blue[0] < 0.1, "{blue:?}");
    let err = stop(child);
    eprintln!("{err}");
    let bad: Vec<&str> = err.lines().filter(|l| l.contains("live.toml:")).collect();
    assert_eq!(bad.len(), 3, "one error line for each hostile save: {err}");
    assert!(
        bad[0].contains(": a.a.a.") && !bad[0].contains("objects["),
        "{}",
        bad[0]
    );
    assert!(bad[1].contains("output.samples"), "{}", bad[1]);
    assert!(bad[2].contains("textures[0].procedural.size"), "{}", bad[2]);
    assert!(!err.contains("panicked"), "{err}");
}
