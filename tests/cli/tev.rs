//! `render --tev HOST:PORT` (and `view --tev`): the picture sent to a display server of tev's
//! protocol as it refines. The server here is a listener written for the test: it decodes
//! each packet as tev's own reader does (a u32 length, its own four bytes included, a type
//! byte, little-endian fields, NUL-terminated strings), keeps the image each update writes
//! (every channel at its offset and stride), and hands back what it saw.

use crate::common;
use common::*;
use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::thread::JoinHandle;

/// What the listener saw: the images created (name, width, height, channels), and after
/// each update that completed a picture (one per refinement step), a copy of it.
#[derive(Default)]
struct Seen {
    created: Vec<(String, i32, i32, Vec<String>)>,
    pictures: Vec<Vec<[f32; 4]>>,
    other_packets: Vec<u8>,
}

/// A reader of one packet's fields.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        assert!(self.0.len() >= n, "a packet shorter than its fields");
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn str(&mut self) -> String {
        let end = self.0.iter().position(|&b| b == 0).expect("a NUL");
        let s = String::from_utf8(self.0[..end].to_vec()).unwrap();
        self.0 = &self.0[end + 1..];
        s
    }
}

/// Read one packet: None at the end of the stream.
fn packet(s: &mut TcpStream) -> Option<Vec<u8>> {
    let mut len = [0u8; 4];
    s.read_exact(&mut len).ok()?;
    let n = u32::from_le_bytes(len) as usize;
    assert!(n > 4, "a packet of {n} bytes");
    let mut body = vec![0u8; n - 4];
    s.read_exact(&mut body).ok()?;
    Some(body)
}

/// A listener on a free port of this machine; after `keep` packets (all with None) it drops
/// the connection, as a server that goes away does.
fn listen(keep: Option<usize>) -> (String, JoinHandle<Seen>) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    let h = std::thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        let mut seen = Seen::default();
        let mut image: Vec<[f32; 4]> = Vec::new();
        let (mut w, mut h) = (0i32, 0i32);
        let mut rows_done = 0i32;
        let mut n = 0;
        while let Some(body) = packet(&mut s) {
            n += 1;
            let mut f = Fields(&body);
            match f.u8() {
                4 => {
                    let _focus = f.u8();
                    let name = f.str();
                    (w, h) = (f.i32(), f.i32());
                    let c = f.i32();
                    let names = (0..c).map(|_| f.str()).collect();
                    image = vec![[f32::NAN; 4]; (w * h) as usize];
                    seen.created.push((name, w, h, names));
                }
                6 => {
                    let _focus = f.u8();
                    let _name = f.str();
                    let c = f.i32() as usize;
                    let names: Vec<String> = (0..c).map(|_| f.str()).collect();
                    let (x, y, tw, th) = (f.i32(), f.i32(), f.i32(), f.i32());
                    let offsets: Vec<i64> = (0..c).map(|_| f.i64()).collect();
                    let strides: Vec<i64> = (0..c).map(|_| f.i64()).collect();
                    let data: Vec<f32> =
                        f.0.chunks_exact(4)
                            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                            .collect();
                    for (ci, name) in names.iter().enumerate() {
                        let k = ["R", "G", "B", "A"].iter().position(|n| n == name).unwrap();
                        for py in 0..th {
                            for px in 0..tw {
                                let i = (py * tw + px) as i64;
                                let v = data[(offsets[ci] + i * strides[ci]) as usize];
                                image[((y + py) * w + x + px) as usize][k] = v;
                            }
                        }
                    }
                    rows_done += th;
                    if rows_done >= h {
                        seen.pictures.push(image.clone());
                        rows_done = 0;
                    }
                }
                t => seen.other_packets.push(t),
            }
            if keep == Some(n) {
                return seen;
            }
        }
        seen
    });
    (addr, h)
}

fn bits(p: &[[f32; 4]]) -> Vec<u32> {
    p.iter().flatten().map(|v| v.to_bits()).collect()
}

fn exr(path: &Path) -> Vec<[f32; 4]> {
    specula::image_io::load_linear(path).unwrap().pixels
}

const SCENE: [&str; 4] = [
    "scenes/simple.toml",
    "--set",
    "output.antialias=true",
    "--validate",
];

/// Eight samples refine in four steps (1, 2, 4, 8), each a whole picture on the server; the
/// last is the same render's `-o x.exr` bit for bit, with `--tev` and without. Both ways a
/// step is made: samples added onto the kept ones (an opaque scene), and each step rendered
/// afresh (translucent draws, whose samples are summed by add passes).
#[test]
fn render_sends_each_step_and_ends_with_the_rendered_image() {
    for (scene, samples, steps) in [
        ("scenes/simple.toml", "8", 4),
        ("scenes/transparency.toml", "4", 3),
    ] {
        let dir = out_dir("tev_render");
        let (with, plain) = (dir.join("with.exr"), dir.join("plain.exr"));
        let (addr, server) = listen(None);
        let mut args = vec!["render", scene];
        args.extend_from_slice(&SCENE[1..]);
        args.extend_from_slice(&["--width", "96", "--height", "54", "--samples", samples]);
        let mut tev = args.clone();
        tev.extend_from_slice(&["--tev", &addr, "-o", path_str(&with)]);
        let (code, _, err) = specula(&tev, &[]);
        assert_eq!(code, 0, "{scene}: {err}");
        let seen = server.join().unwrap();
        assert_eq!(
            seen.created,
            [(
                "with.exr".to_string(),
                96,
                54,
                ["R", "G", "B", "A"].map(String::from).to_vec()
            )]
        );
        assert!(seen.other_packets.is_empty(), "{:?}", seen.other_packets);
        assert_eq!(seen.pictures.len(), steps, "{scene}: one picture per step");
        args.extend_from_slice(&["-o", path_str(&plain)]);
        let (code, _, err) = specula(&args, &[]);
        assert_eq!(code, 0, "{err}");
        let last = seen.pictures.last().unwrap();
        assert!(
            bits(last) == bits(&exr(&plain)),
            "{scene}: the last step against render -o"
        );
        assert!(
            bits(last) == bits(&exr(&with)),
            "{scene}: the last step against its own -o"
        );
        // The picture refines: the one-sample step is another image.
        assert!(bits(&seen.pictures[0]) != bits(last), "{scene}");
    }
}

/// Nothing listening: one line naming --tev, exit 2, nothing rendered or written. A server
/// that goes away after the first packet: said once, and the render is finished and written
/// as without it.
#[test]
fn a_missing_or_vanishing_server_is_said_once() {
    let dir = out_dir("tev_gone");
    let out = dir.join("x.exr");
    let _ = std::fs::remove_file(&out);
    let free = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .to_string();
    let (code, _, err) = specula(&["render", "--tev", &free, "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(&format!("--tev {free}")), "{err}");
    assert!(!out.exists());
    let (code, _, err) = specula(&["render", "--tev", "nohost", "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--tev nohost"), "{err}");

    let (addr, server) = listen(Some(1));
    let mut args = vec!["render"];
    args.extend_from_slice(&SCENE);
    args.extend_from_slice(&[
        "--width",
        "320",
        "--height",
        "180",
        "--samples",
        "32",
        "--tev",
        &addr,
        "-o",
        path_str(&out),
    ]);
    let (code, _, err) = specula(&args, &[]);
    let seen = server.join().unwrap();
    assert_eq!(seen.created.len(), 1);
    assert_eq!(code, 0, "{err}");
    let gone: Vec<&str> = err.lines().filter(|l| l.contains("--tev")).collect();
    assert_eq!(gone.len(), 1, "{err}");
    assert!(gone[0].contains("went away"), "{err}");
    let plain = dir.join("plain.exr");
    let mut args = vec!["render"];
    args.extend_from_slice(&SCENE);
    args.extend_from_slice(&[
        "--width",
        "320",
        "--height",
        "180",
        "--samples",
        "32",
        "-o",
        path_str(&plain),
    ]);
    let (code, _, err) = specula(&args, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(bits(&exr(&out)) == bits(&exr(&plain)));
}

/// `view --tev`: each refinement step's picture is sent as the window shows it (1, 2, 4, 8
/// of 8 samples), the last the view's own `--screenshot` EXR bit for bit. Skipped without
/// Xvfb (Debian's `xvfb`).
#[test]
fn view_sends_each_refinement_step() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    if !Path::new("/usr/bin/Xvfb").exists() {
        eprintln!("skipped: /usr/bin/Xvfb not found (scripts/setup.sh installs xvfb)");
        return;
    }
    let mut xvfb = Command::new("/usr/bin/Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "640x480x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start Xvfb");
    let mut line = String::new();
    BufReader::new(xvfb.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let display = format!(":{}", line.trim());
    let dir = out_dir("tev_view");
    let scene = dir.join("eight.toml");
    std::fs::write(
        &scene,
        "[output]\nwidth = 96\nheight = 54\nsamples = 8\nantialias = true\n\
         [camera]\nposition = [0.0, 1.0, 4.0]\nlook_at = [0.0, 0.5, 0.0]\n\
         [[lights]]\nkind = \"point\"\nposition = [0.0, 4.0, 2.0]\n\
         [[materials]]\nname = \"red\"\ncolor = [0.9, 0.2, 0.1]\n\
         [[objects]]\nmesh = \"sphere\"\nmaterial = \"red\"\n",
    )
    .unwrap();
    let shot = dir.join("shot.exr");
    let _ = std::fs::remove_file(&shot);
    let (addr, server) = listen(None);
    let out = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(["view", path_str(&scene), "--validate", "--tev", &addr])
        .args(["--screenshot", path_str(&shot)])
        .env("DISPLAY", &display)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let _ = xvfb.kill();
    let _ = xvfb.wait();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let seen = server.join().unwrap();
    assert_eq!(seen.created.len(), 1, "one image");
    assert_eq!(seen.created[0].0, "eight.toml");
    assert_eq!(seen.pictures.len(), 4, "steps 1, 2, 4, 8");
    let last = seen.pictures.last().unwrap();
    assert!(
        bits(last) == bits(&exr(&shot)),
        "the last step against the screenshot"
    );
    assert!(bits(&seen.pictures[0]) != bits(last));
}
