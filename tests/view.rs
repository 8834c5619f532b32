//! `specula view` as a person uses it, in a real window on Xvfb (Debian's `xvfb`; each test
//! says it is skipped without it): a screenshot against `specula render`, edits while the
//! window is open (a good save changes the picture, a malformed one leaves the window running
//! with one error line), and no display at all.

mod common;
use common::*;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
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

/// The centre pixel of the screenshot once it is newer than `since` (waits up to 60 s).
fn centre_after(shot: &Path, since: Option<std::time::SystemTime>, child: &mut Child) -> [f32; 4] {
    let t0 = Instant::now();
    loop {
        assert!(child.try_wait().unwrap().is_none(), "the view exited");
        let m = std::fs::metadata(shot).and_then(|m| m.modified()).ok();
        if m.is_some() && (since.is_none() || m > since) {
            std::thread::sleep(Duration::from_millis(100)); // the rename has landed
            if let Ok(img) = specula::image_io::load_linear(shot) {
                return img.pixels[(img.height / 2 * img.width + img.width / 2) as usize];
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no new screenshot");
        std::thread::sleep(Duration::from_millis(50));
    }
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

    child.kill().unwrap();
    let _ = child.wait();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    eprintln!("{err}");
    no_validation_messages(&err);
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
