//! One budget per run (`specula::budget`'s ledger): what the loader plans from the scene and
//! what the frame declares, held against the host's memory and the device's heap together
//! (on a CPU device such as lavapipe, the device's bytes against the host's memory too),
//! refused in one line naming the file and the key that takes most, before the allocation.

use crate::common;
use common::*;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let d = out_dir("budget").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Exit 2 and exactly one line of stderr containing `needle`. Under the debug-only
/// `SPECULA_FAIL_ALLOCATION` hook the binary also reports its live Vulkan objects at device
/// close (`tests/cli/hostile.rs` walks that count): that line must say 0 and is not the user's.
fn assert_exit2(r: &(i32, String, String), needle: &str) {
    let (code, _, err) = r;
    assert_eq!(*code, 2, "stderr: {err}");
    let live = "specula: live Vulkan objects at device close: ";
    let (counts, lines): (Vec<&str>, Vec<&str>) =
        err.trim().lines().partition(|l| l.starts_with(live));
    assert!(
        counts.iter().all(|l| l[live.len()..].starts_with('0')),
        "{err}"
    );
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(err.contains(needle), "wanted {needle:?} in: {err}");
}

/// `specula render SCENE -o OUT` under `prlimit --as=BYTES` (the host's memory as the budget
/// sees it), with `env`, validation on.
fn render_limited(
    as_bytes: u64,
    scene: &Path,
    out: &Path,
    env: &[(&str, &str)],
) -> (i32, String, String) {
    let mut cmd = std::process::Command::new("prlimit");
    cmd.arg(format!("--as={as_bytes}"))
        .arg(env!("CARGO_BIN_EXE_specula"))
        .args(["render", path_str(scene), "-o", path_str(out)])
        .env("SPECULA_VALIDATE", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("run prlimit");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const GIB4: u64 = 4 << 30;

fn composite_scene(size: u32, renders: usize) -> String {
    let mut s =
        format!("[output]\nwidth = {size}\nheight = {size}\n\n[[objects]]\nmesh = \"cube\"\n");
    for _ in 0..renders {
        s += &format!(
            "\n[[composite]]\nop = \"accum\"\nweight = {}\n",
            1.0 / renders as f64
        );
    }
    s
}

/// The composite frame (8 renders of 2048x2048 held as RGBA32F images, 640 MiB with its
/// accumulation and colour images) is held to the device budget before any step renders:
/// with a 300 MiB heap it is one line naming the file and the first render's step; two
/// small renders fit and render.
#[test]
fn the_composite_frame_is_held_to_the_device_budget() {
    let d = scratch("composite");
    let s = d.join("c.toml");
    let out = d.join("c.png");
    std::fs::write(&s, composite_scene(2048, 8)).unwrap();
    let small = [("SPECULA_DEVICE_MEMORY", "300")];
    let t = Instant::now();
    let r = specula(&["render", path_str(&s), "-o", path_str(&out)], &small);
    assert_exit2(
        &r,
        "c.toml:8:1: composite[0]: the frame needs about 640 MiB of device memory (composite: 512 MiB), more than 3/4 of the device's largest heap (225 of 300 MiB)",
    );
    assert!(t.elapsed() < Duration::from_secs(30));
    assert!(!out.exists());
    std::fs::write(&s, composite_scene(64, 2)).unwrap();
    let (code, _, err) = specula(&["render", path_str(&s), "-o", path_str(&out)], &small);
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

/// On a CPU device (lavapipe) device memory is host memory: a 16384x16384 RGBA32F frame
/// (5 GiB) fits a 64 GiB heap but not, with the host's own bytes, 3/4 of a 4 GiB host; the
/// same frame against a 4 GiB heap is the device's refusal.
#[test]
fn a_cpu_device_counts_its_memory_against_the_host() {
    let d = scratch("shared");
    let s = d.join("s.toml");
    let out = d.join("o.png");
    let big = "[output]\nwidth = 16384\nheight = 16384\ncolor = \"rgba32f\"\n\n[[objects]]\nmesh = \"cube\"\n";
    std::fs::write(&s, big).unwrap();
    let t = Instant::now();
    let r = render_limited(GIB4, &s, &out, &[("SPECULA_DEVICE_MEMORY", "65536")]);
    assert_exit2(&r, "s.toml:2:1: output.width: the run needs about");
    assert!(
        r.2.contains("the device's with the host's")
            && r.2.contains("3/4 of the host's memory (3072 MiB)"),
        "{}",
        r.2
    );
    assert!(t.elapsed() < Duration::from_secs(30));
    assert!(!out.exists());
    let r = render_limited(GIB4, &s, &out, &[("SPECULA_DEVICE_MEMORY", "4096")]);
    assert_exit2(&r, "s.toml:2:1: output.width: the frame needs about");
    assert!(r.2.contains("(3072 of 4096 MiB)"), "{}", r.2);
}

/// A .glb whose `n` images are bufferViews of its BIN chunk, each `png`.
fn glb_with_images(png: &[u8], n: usize) -> Vec<u8> {
    let len = png.len();
    let pad = (4 - len % 4) % 4;
    let stride = len + pad;
    let views: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "{{\"buffer\":0,\"byteOffset\":{},\"byteLength\":{len}}}",
                i * stride
            )
        })
        .collect();
    let images: Vec<String> = (0..n)
        .map(|i| format!("{{\"bufferView\":{i},\"mimeType\":\"image/png\"}}"))
        .collect();
    let mut json = format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"buffers\":[{{\"byteLength\":{}}}],\"bufferViews\":[{}],\"images\":[{}]}}",
        stride * n,
        views.join(","),
        images.join(",")
    );
    while json.len() % 4 != 0 {
        json.push(' ');
    }
    let mut bin = Vec::new();
    for _ in 0..n {
        bin.extend_from_slice(png);
        bin.extend(std::iter::repeat_n(0u8, pad));
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// A .gltf whose `n` images are data: URIs of `png`.
fn gltf_with_data_uris(png: &[u8], n: usize) -> String {
    let b64 = base64::encode(png);
    let images: Vec<String> = (0..n)
        .map(|_| format!("{{\"uri\":\"data:image/png;base64,{b64}\"}}"))
        .collect();
    format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"images\":[{}]}}",
        images.join(",")
    )
}

/// glTF images held in the file (bufferViews of a .glb, data: URIs) are counted from their
/// headers in the run's host budget like texture files, before any is decoded: five 8192x8192
/// images (3840 MiB decoded) against 3/4 of a 4 GiB host are one line naming the object's
/// `gltf` key and the image; one of them is left to the decoder (which refuses the header-only
/// PNG for what it is).
#[test]
fn gltf_embedded_images_are_budgeted_from_their_headers() {
    let d = scratch("gltf-images");
    let png = png_header(8192, 8192);
    let s = d.join("s.toml");
    let out = d.join("o.png");
    for (name, file) in [
        ("five.glb", glb_with_images(&png, 5)),
        ("five.gltf", gltf_with_data_uris(&png, 5).into_bytes()),
    ] {
        std::fs::write(d.join(name), file).unwrap();
        std::fs::write(&s, format!("[[objects]]\ngltf = \"{name}\"\n")).unwrap();
        let t = Instant::now();
        let r = render_limited(GIB4, &s, &out, &[]);
        assert_exit2(&r, "s.toml:2:1: objects[0].gltf: ");
        assert!(
            r.2.contains("images[0]: the file's images need about 3840 MiB of host memory decoded (this one 768 MiB)")
                && r.2.contains("of 3/4 of the host's memory"),
            "{name}: {}",
            r.2
        );
        assert!(t.elapsed() < Duration::from_secs(30));
        assert!(!out.exists());
    }
    for (name, file) in [
        ("one.glb", glb_with_images(&png, 1)),
        ("one.gltf", gltf_with_data_uris(&png, 1).into_bytes()),
    ] {
        std::fs::write(d.join(name), file).unwrap();
        std::fs::write(&s, format!("[[objects]]\ngltf = \"{name}\"\n")).unwrap();
        let r = render_limited(GIB4, &s, &out, &[]);
        assert_eq!(r.0, 2, "{name}: {}", r.2);
        assert!(!r.2.contains("host memory"), "{name}: {}", r.2);
        assert!(r.2.contains("images[0]"), "{name}: {}", r.2);
    }
}

/// An allocation lavapipe itself refuses (its process held to 1.5 GB of address space) is the
/// one line of the scene not fitting, with or without the validation layer: lavapipe's own
/// note of the error it returns (`validation error: [...lvp_device.c:1799]
/// VK_ERROR_OUT_OF_DEVICE_MEMORY`) is not printed, and without `--validate` nothing of the
/// layer's or the driver's is.
#[test]
fn the_drivers_own_out_of_memory_note_is_not_printed() {
    let d = scratch("driver-note");
    let s = manifest().join("scenes/simple.toml");
    let out = d.join("o.png");
    let run = |validate: &str| {
        let mut cmd = std::process::Command::new("prlimit");
        cmd.arg("--as=1500000000")
            .arg(env!("CARGO_BIN_EXE_specula"))
            .args(["render", path_str(&s), "-o", path_str(&out)])
            .args(["--set", "output.width=8192", "--set", "output.height=8192"])
            .env("SPECULA_VALIDATE", validate);
        let o = cmd.output().expect("run prlimit");
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    for validate in ["0", "1"] {
        let (code, err) = run(validate);
        assert!(
            !err.contains("validation"),
            "SPECULA_VALIDATE={validate}: {err}"
        );
        match code {
            0 => assert!(
                err.trim().starts_with("wrote ") && err.trim().lines().count() == 1,
                "{err}"
            ),
            2 => {
                assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
                assert!(err.contains("simple.toml"), "{err}");
            }
            _ => panic!("SPECULA_VALIDATE={validate}: exit {code}: {err}"),
        }
    }
}

/// A table header past the TOML parser's depth (`[a.a. ... .a]`, 10,000 segments: the save
/// `view` keeps its last picture on) is one line naming that header's key, cut, at its
/// line; not the table before it (`objects[0].a`, as it was).
#[test]
fn a_header_past_the_parsers_depth_names_its_own_key() {
    let d = scratch("deep-header");
    let s = d.join("s.toml");
    let out = d.join("o.png");
    let text = format!(
        "[output]\nwidth = 8\nheight = 8\n\n[[objects]]\nmesh = \"cube\"\n\n[{}]\nx = 1\n",
        vec!["a"; 10_000].join(".")
    );
    std::fs::write(&s, text).unwrap();
    let r = specula(&["render", path_str(&s), "-o", path_str(&out)], &[]);
    assert_exit2(&r, "s.toml:8:");
    assert!(
        r.2.contains(": a.a.a.a.") && r.2.contains("... (19999 bytes): TOML syntax error"),
        "{}",
        r.2
    );
    assert!(!r.2.contains("objects[0]"), "{}", r.2);
    assert!(!out.exists());
}

/// The budget keeps what fits: a 16384x16384 render, and one in RGBA32F with 4 samples
/// (about 10 GiB of images) on this host, pass the ledger and reach their first allocation
/// (made to fail by the debug builds' `SPECULA_FAIL_ALLOCATION=1`, so nothing renders).
#[test]
fn a_16384_square_render_passes_the_budget() {
    let s = manifest().join("scenes/simple.toml");
    let d = scratch("big-accepted");
    let out = d.join("o.png");
    for extra in [
        &[][..],
        &[
            "--set",
            "output.color=\"rgba32f\"",
            "--set",
            "output.samples=4",
        ][..],
    ] {
        let mut args = vec!["render", path_str(&s), "-o", path_str(&out)];
        args.extend([
            "--set",
            "output.width=16384",
            "--set",
            "output.height=16384",
        ]);
        args.extend(extra);
        let r = specula(&args, &[("SPECULA_FAIL_ALLOCATION", "1")]);
        assert_exit2(&r, "(SPECULA_FAIL_ALLOCATION)");
        assert!(!r.2.contains("needs about"), "{}", r.2);
    }
}
