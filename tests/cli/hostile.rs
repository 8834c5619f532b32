//! Hostile input (issue 12): each case the issue names, at the library or at the command
//! line. Every one must end in Ok or one clear line (exit 2 at the command line), never a
//! panic, hang, unbounded read or a replaced device node, FIFO or symbolic link.

use crate::common;
use common::*;

use specula::image_io;
use specula::scene::{load_gltf, parse_str_unchecked};
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A fresh scratch directory.
fn scratch(name: &str) -> PathBuf {
    let d = out_dir("hostile").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
}

fn is_fifo(p: &Path) -> bool {
    std::fs::symlink_metadata(p)
        .map(|m| m.file_type().is_fifo())
        .unwrap_or(false)
}

/// Runs `f` on a thread and fails the test if it takes longer than `secs` (a hang).
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("did not finish in time (a hang)")
}

/// Runs the binary with a deadline; (status, stdout, stderr).
fn run(args: &[&str], secs: u64) -> (i32, String, String) {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    within(secs, move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        specula(&a, &[])
    })
}

/// Exit 2 and exactly one line of stderr containing `needle`.
fn assert_exit2(r: &(i32, String, String), needle: &str) {
    let (code, _, err) = r;
    assert_eq!(*code, 2, "stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "wanted {needle:?} in: {err}");
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---------------------------------------------------------------------------
// A small glTF writer: one triangle per mesh, positions (and indices) in one buffer.

struct Gltf {
    positions: Vec<[f32; 3]>,
    /// (component type, bytes) of the index accessor.
    indices: Option<(u32, Vec<u8>)>,
    nodes: serde_json::Value,
    scene_nodes: Vec<usize>,
    /// Overrides the buffer's URI (a data URI by default).
    buffer_uri: Option<String>,
    images: serde_json::Value,
    /// Extra elements the POSITION accessor claims beyond the data.
    extra_count: usize,
}

impl Gltf {
    fn triangle() -> Gltf {
        Gltf {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            indices: None,
            nodes: serde_json::json!([{ "mesh": 0 }]),
            scene_nodes: vec![0],
            buffer_uri: None,
            images: serde_json::json!([]),
            extra_count: 0,
        }
    }

    fn write(&self, dir: &Path) -> PathBuf {
        let mut bin: Vec<u8> = self
            .positions
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let pos_len = bin.len();
        let mut views =
            vec![serde_json::json!({ "buffer": 0, "byteOffset": 0, "byteLength": pos_len })];
        let mut accessors = vec![serde_json::json!({
            "bufferView": 0, "componentType": 5126, "type": "VEC3",
            "count": self.positions.len() + self.extra_count,
            "min": [-1e30, -1e30, -1e30], "max": [1e30, 1e30, 1e30],
        })];
        let mut prim = serde_json::json!({ "attributes": { "POSITION": 0 } });
        if let Some((ty, bytes)) = &self.indices {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            let off = bin.len();
            bin.extend_from_slice(bytes);
            let size = match ty {
                5121 => 1,
                5123 => 2,
                _ => 4,
            };
            views.push(
                serde_json::json!({ "buffer": 0, "byteOffset": off, "byteLength": bytes.len() }),
            );
            accessors.push(serde_json::json!({
                "bufferView": 1, "componentType": ty, "type": "SCALAR", "count": bytes.len() / size,
            }));
            prim["indices"] = serde_json::json!(1);
        }
        let uri = self.buffer_uri.clone().unwrap_or_else(|| {
            format!(
                "data:application/octet-stream;base64,{}",
                base64::encode(&bin)
            )
        });
        let mut doc = serde_json::json!({
            "asset": { "version": "2.0" },
            "scene": 0,
            "scenes": [{ "nodes": self.scene_nodes }],
            "nodes": self.nodes,
            "meshes": [{ "primitives": [prim] }],
            "buffers": [{ "byteLength": bin.len(), "uri": uri }],
            "bufferViews": views,
            "accessors": accessors,
        });
        if self.images.as_array().is_some_and(|a| !a.is_empty()) {
            doc["images"] = self.images.clone();
        }
        let p = dir.join("m.gltf");
        std::fs::write(&p, serde_json::to_vec(&doc).unwrap()).unwrap();
        p
    }
}

/// The loader's error as a string: it must be one line and name the file.
fn gltf_err(p: &Path) -> String {
    let p = p.to_owned();
    let r = within(30, move || load_gltf(&p).map(|m| m.primitives.len()));
    let e = r.expect_err("must be refused").to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(e.contains("m.gltf"), "{e}");
    e
}

#[test]
fn gltf_node_that_is_its_own_child() {
    let d = scratch("self-child");
    let mut g = Gltf::triangle();
    g.nodes = serde_json::json!([{ "mesh": 0, "children": [0] }]);
    assert!(gltf_err(&g.write(&d)).contains("own child"));
}

#[test]
fn gltf_cycle_between_two_nodes() {
    let d = scratch("cycle");
    let mut g = Gltf::triangle();
    g.nodes = serde_json::json!([{ "mesh": 0, "children": [1] }, { "children": [0] }]);
    let e = gltf_err(&g.write(&d));
    assert!(e.contains("cycle") || e.contains("not a root"), "{e}");
    // A cycle apart from the scene's tree is refused too.
    g.nodes = serde_json::json!([{ "mesh": 0 }, { "children": [2] }, { "children": [1] }]);
    assert!(gltf_err(&g.write(&d)).contains("cycle"));
}

#[test]
fn gltf_same_child_twice_forty_deep() {
    let d = scratch("twice");
    let mut g = Gltf::triangle();
    let mut nodes: Vec<serde_json::Value> = (0..40)
        .map(|i| serde_json::json!({ "children": [i + 1, i + 1] }))
        .collect();
    nodes.push(serde_json::json!({ "mesh": 0 }));
    g.nodes = serde_json::Value::Array(nodes);
    assert!(gltf_err(&g.write(&d)).contains("twice"));
    // Two parents for one node.
    g.nodes = serde_json::json!([{ "children": [2] }, { "children": [2] }, { "mesh": 0 }]);
    g.scene_nodes = vec![0, 1];
    assert!(gltf_err(&g.write(&d)).contains("both"));
}

/// A legal 100,000-node chain loads (no recursion), each node translating by 0.001 in x:
/// the triangle ends at x + 100 (an analytic reference; f32 sums drift a little).
#[test]
fn gltf_deep_chain_loads() {
    let d = scratch("chain");
    let mut g = Gltf::triangle();
    let n = 100_000;
    let mut nodes: Vec<serde_json::Value> = (0..n - 1)
        .map(|i| serde_json::json!({ "children": [i + 1], "translation": [0.001, 0.0, 0.0] }))
        .collect();
    nodes.push(serde_json::json!({ "mesh": 0, "translation": [0.001, 0.0, 0.0] }));
    g.nodes = serde_json::Value::Array(nodes);
    let p = g.write(&d);
    let m = within(60, move || load_gltf(&p).unwrap());
    assert_eq!(m.primitives.len(), 1);
    let xs: Vec<f32> = m.primitives[0]
        .mesh
        .positions
        .iter()
        .map(|p| p[0])
        .collect();
    let min = xs.iter().cloned().fold(f32::INFINITY, f32::min);
    assert!((min - 100.0).abs() < 0.05, "x = {min}, want 100");
}

#[test]
fn gltf_non_finite_positions_are_refused() {
    for (name, bad) in [("nan", f32::NAN), ("inf", f32::INFINITY)] {
        let d = scratch(&format!("pos-{name}"));
        let mut g = Gltf::triangle();
        g.positions[1][1] = bad;
        let e = gltf_err(&g.write(&d));
        assert!(e.contains("POSITION") && e.contains("not finite"), "{e}");
    }
}

/// All-zero positions and a node matrix of zeros are legal but draw nothing: the triangles
/// are dropped (counted) before MikkTSpace, and the primitive skipped.
#[test]
fn gltf_collapsed_geometry_is_skipped() {
    let d = scratch("collapsed");
    let mut g = Gltf::triangle();
    g.positions = vec![[0.0; 3]; 3];
    let p = g.write(&d);
    let m = within(30, move || load_gltf(&p).unwrap());
    assert_eq!(
        (
            m.primitives.len(),
            m.skipped_primitives,
            m.degenerate_triangles
        ),
        (0, 1, 1)
    );

    let mut g = Gltf::triangle();
    g.nodes = serde_json::json!([{ "mesh": 0, "matrix": vec![0.0; 16] }]);
    let p = g.write(&d);
    let m = within(30, move || load_gltf(&p).unwrap());
    assert_eq!((m.primitives.len(), m.degenerate_triangles), (0, 1));

    // One good triangle and one collapsed one (indices 0 0 1): the good one stays.
    let mut g = Gltf::triangle();
    g.indices = Some((
        5123,
        [0u16, 1, 2, 0, 0, 1]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
    ));
    let p = g.write(&d);
    let m = within(30, move || load_gltf(&p).unwrap());
    assert_eq!((m.primitives.len(), m.degenerate_triangles), (1, 1));
    assert_eq!(m.primitives[0].mesh.indices.len() % 3, 0);
    assert!(m.primitives[0]
        .mesh
        .tangents
        .iter()
        .all(|t| t.iter().all(|v| v.is_finite())));
}

#[test]
fn gltf_float_index_accessor_is_refused() {
    let d = scratch("float-index");
    let mut g = Gltf::triangle();
    g.indices = Some((
        5126,
        [0f32, 1.0, 2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
    ));
    let e = gltf_err(&g.write(&d));
    assert!(e.contains("indices"), "{e}");
}

#[test]
fn gltf_index_count_must_be_a_multiple_of_three() {
    let d = scratch("index-count");
    let mut g = Gltf::triangle();
    g.indices = Some((
        5125,
        [0u32, 1, 2, 1]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
    ));
    assert!(gltf_err(&g.write(&d)).contains("multiple of 3"));
}

/// An accessor that claims more elements than its view holds names the accessor (it used
/// to say "primitive 0 has no POSITION").
#[test]
fn gltf_out_of_bounds_accessor_names_it() {
    let d = scratch("oob");
    let mut g = Gltf::triangle();
    g.extra_count = 1000;
    let e = gltf_err(&g.write(&d));
    assert!(
        e.contains("POSITION (accessors[0])") && e.contains("past the end"),
        "{e}"
    );
}

#[test]
fn gltf_buffer_uri_to_a_device_or_fifo_is_refused_unread() {
    let d = scratch("buffer-uri");
    let mut g = Gltf::triangle();
    g.buffer_uri = Some("../../../../../../../../../../dev/zero".into());
    let e = gltf_err(&g.write(&d));
    assert!(
        e.contains("buffers[0].uri") && e.contains("character device"),
        "{e}"
    );
    mkfifo(&d.join("buf.bin"));
    g.buffer_uri = Some("buf.bin".into());
    let e = gltf_err(&g.write(&d));
    assert!(e.contains("buffers[0].uri") && e.contains("FIFO"), "{e}");
    // A file shorter than byteLength.
    std::fs::write(d.join("short.bin"), [0u8; 8]).unwrap();
    g.buffer_uri = Some("short.bin".into());
    assert!(gltf_err(&g.write(&d)).contains("fewer than byteLength"));
}

#[test]
fn gltf_image_uri_to_a_device_or_fifo_is_refused() {
    let d = scratch("image-uri");
    let mut g = Gltf::triangle();
    g.images = serde_json::json!([{ "uri": "/dev/urandom" }]);
    let e = gltf_err(&g.write(&d));
    assert!(
        e.contains("images[0]") && e.contains("character device"),
        "{e}"
    );
    mkfifo(&d.join("tex.png"));
    g.images = serde_json::json!([{ "uri": "tex.png" }]);
    let e = gltf_err(&g.write(&d));
    assert!(e.contains("images[0]") && e.contains("FIFO"), "{e}");
}

// ---------------------------------------------------------------------------
// Images

#[test]
fn image_size_rule_boundaries() {
    use image_io::check_image_size as ok;
    assert!(ok(8192, 8192).is_ok());
    assert!(ok(16384, 4096).is_ok());
    assert!(ok(16384, 4097).is_err());
    assert!(ok(16385, 1).is_err());
    assert!(ok(1, 16385).is_err());
    assert!(ok(0, 5).is_err());
    assert!(ok(20000, 20000).is_err());
}

#[test]
fn png_over_the_size_rule_is_refused_from_its_header() {
    let d = scratch("png-size");
    for (w, h) in [(20000, 20000), (16385, 1), (16384, 16384)] {
        let p = d.join(format!("{w}x{h}.png"));
        std::fs::write(&p, png_header(w, h)).unwrap();
        let e = image_io::load(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("image is {w}x{h}")), "{e}");
    }
}

/// An 8x8 EXR whose header claims a 100000x100000 data window.
fn exr_bomb(dir: &Path) -> PathBuf {
    let p = dir.join("bomb.exr");
    image_io::save_exr(&p, &image_io::Rgba32f::filled(8, 8, [0.5, 0.25, 1.0, 1.0])).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    let at = bytes
        .windows(17)
        .position(|w| w == b"dataWindow\0box2i\0")
        .expect("dataWindow attribute");
    let v = at + 17 + 4; // past the size field: xMin yMin xMax yMax
    bytes[v + 8..v + 12].copy_from_slice(&99_999i32.to_le_bytes());
    bytes[v + 12..v + 16].copy_from_slice(&99_999i32.to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    p
}

#[test]
fn exr_with_a_huge_data_window_is_refused_before_allocating() {
    let d = scratch("exr-bomb");
    let p = exr_bomb(&d);
    let q = p.clone();
    let e = within(30, move || image_io::load(&q).map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("100000x100000"), "{e}");
    let r = run(&["diff", path_str(&p), path_str(&p)], 30);
    assert_exit2(&r, "100000x100000");
    let r = run(
        &[
            "envmap",
            path_str(&p),
            path_str(&d.join("o.exr")),
            "--to",
            "cube",
        ],
        30,
    );
    assert_exit2(&r, "100000x100000");
    assert!(!d.join("o.exr").exists());
    // As a scene texture: the error names the scene key.
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        "[[textures]]\nname = \"t\"\npath = \"bomb.exr\"\n\n[[materials]]\nname = \"m\"\ntexture = \"t\"\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\n",
    )
    .unwrap();
    let r = run(&["graph", path_str(&scene)], 30);
    assert_exit2(&r, "textures[0].path");
    assert!(r.2.contains("100000x100000"), "{}", r.2);
}

#[test]
fn image_inputs_that_are_fifos_are_refused_not_waited_on() {
    let d = scratch("image-fifo");
    let f = d.join("in.png");
    mkfifo(&f);
    let q = f.clone();
    let e = within(10, move || image_io::load(&q).map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("FIFO"), "{e}");
    assert_exit2(&run(&["diff", path_str(&f), path_str(&f)], 10), "FIFO");
    assert_exit2(
        &run(
            &[
                "envmap",
                path_str(&f),
                path_str(&d.join("o.exr")),
                "--to",
                "cube",
            ],
            10,
        ),
        "FIFO",
    );
    assert!(is_fifo(&f));
}

// ---------------------------------------------------------------------------
// Scene files

#[test]
fn scene_file_that_is_a_fifo_a_device_or_too_big() {
    let d = scratch("scene-file");
    let f = d.join("s.toml");
    mkfifo(&f);
    assert_exit2(&run(&["graph", path_str(&f)], 10), "FIFO");
    assert_exit2(&run(&["graph", "/dev/zero"], 10), "character device");
    assert_exit2(&run(&["graph", path_str(&d)], 10), "directory");
    let big = d.join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(specula::scene::MAX_SCENE_BYTES + 1)
        .unwrap();
    assert_exit2(&run(&["graph", path_str(&big)], 10), "limit");
    // A symbolic link loop, and a texture path that is a FIFO: said as such.
    let a = d.join("loop.toml");
    std::os::unix::fs::symlink(d.join("loop2.toml"), &a).unwrap();
    std::os::unix::fs::symlink(&a, d.join("loop2.toml")).unwrap();
    assert_exit2(&run(&["graph", path_str(&a)], 10), "symbolic link loop");
    mkfifo(&d.join("t.png"));
    std::fs::write(
        f.with_file_name("tex.toml"),
        "[[textures]]\nname = \"t\"\npath = \"t.png\"\n",
    )
    .unwrap();
    assert_exit2(&run(&["graph", path_str(&d.join("tex.toml"))], 10), "FIFO");
}

#[test]
fn more_than_eight_lights_is_refused_at_validation_with_its_position() {
    assert_eq!(
        specula::scene::MAX_LIGHTS,
        specula::passes::shade::MAX_LIGHTS
    );
    let light = "[[lights]]\nkind = \"point\"\nposition = [0, 1, 0]\n\n";
    let text = light.repeat(9);
    let e = parse_str_unchecked(&text, Path::new("l.toml"))
        .unwrap_err()
        .to_string();
    // The ninth [[lights]] starts on line 33.
    assert!(
        e.starts_with("l.toml:33:1: lights[8]: at most 8 lights"),
        "{e}"
    );
    assert!(parse_str_unchecked(&light.repeat(8), Path::new("l.toml")).is_ok());
    // No device is opened: the command line says it in one line.
    let d = scratch("lights");
    std::fs::write(d.join("l.toml"), &text).unwrap();
    let out = d.join("o.png");
    assert_exit2(
        &run(
            &["render", path_str(&d.join("l.toml")), "-o", path_str(&out)],
            30,
        ),
        "lights[8]",
    );
    assert!(!out.exists());
}

#[test]
fn a_huge_name_is_not_echoed_whole() {
    let name = "x".repeat(1 << 20);
    let text = format!("[[objects]]\nmesh = \"cube\"\nmaterial = \"{name}\"\n");
    let e = parse_str_unchecked(&text, Path::new("n.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.len() < 1000, "{} bytes", e.len());
    assert!(e.starts_with("n.toml:3:"), "{}", &e[..100]);
}

#[test]
fn diff_max_flip_must_be_a_number_in_range() {
    let d = scratch("maxflip");
    let p = d.join("a.png");
    image_io::save_png_srgb(&p, &image_io::Rgba32f::filled(2, 2, [0.5; 4])).unwrap();
    for bad in ["nan", "-1", "inf", "2"] {
        let flag = format!("--max-flip={bad}");
        // A usage error, as clap writes it whole (issue 25): the flag, the value, "--help".
        let (code, _, err) = run(&["diff", path_str(&p), path_str(&p), &flag], 10);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("max-flip") && err.contains("--help"), "{err}");
    }
    let (code, _, err) = run(&["diff", path_str(&p), path_str(&p), "--max-flip", "0"], 10);
    assert_eq!(code, 0, "{err}");
}

// ---------------------------------------------------------------------------
// Writing

const SCENE: &str = "[[objects]]\nmesh = \"cube\"\n";

fn scene_in(d: &Path) -> PathBuf {
    let s = d.join("s.toml");
    std::fs::write(&s, SCENE).unwrap();
    s
}

/// `graph --dot FIFO` writes into the FIFO (a reader gets the Graphviz text), and the FIFO
/// stays a FIFO; with no reader it is an error, not a hang.
#[test]
fn writing_to_a_fifo_writes_through_it() {
    let d = scratch("write-fifo");
    let s = scene_in(&d);
    let f = d.join("g.dot");
    mkfifo(&f);
    assert_exit2(
        &run(&["graph", path_str(&s), "--dot", path_str(&f)], 10),
        "no reader",
    );
    let reader = {
        let f = f.clone();
        std::thread::spawn(move || std::fs::read_to_string(&f).unwrap())
    };
    std::thread::sleep(Duration::from_millis(300));
    let (code, _, err) = run(&["graph", path_str(&s), "--dot", path_str(&f)], 30);
    assert_eq!(code, 0, "{err}");
    let text = reader.join().unwrap();
    assert!(text.starts_with("digraph"), "{text:.80}");
    assert!(is_fifo(&f));
    assert_eq!(entries(&d), ["g.dot", "s.toml"]);
}

/// A symbolic link is followed: its target is replaced, the link stays; a dangling link, a
/// loop and a directory are refused and left as they are.
#[test]
fn writing_through_symlinks_and_refusals() {
    let d = scratch("write-link");
    let s = scene_in(&d);
    let target = d.join("target.json");
    std::fs::write(&target, "old").unwrap();
    let link = d.join("link.json");
    std::os::unix::fs::symlink("target.json", &link).unwrap();
    let (code, _, err) = run(&["graph", path_str(&s), "--json", path_str(&link)], 30);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    assert!(v["passes"].is_array());

    let dangling = d.join("dangling.dot");
    std::os::unix::fs::symlink("nowhere/x.dot", &dangling).unwrap();
    assert_exit2(
        &run(&["graph", path_str(&s), "--dot", path_str(&dangling)], 10),
        "dangling",
    );
    let lp = d.join("loop.dot");
    std::os::unix::fs::symlink("loop.dot", &lp).unwrap();
    assert_exit2(
        &run(&["graph", path_str(&s), "--dot", path_str(&lp)], 10),
        "loop",
    );
    let dir = d.join("dir.dot");
    std::fs::create_dir(&dir).unwrap();
    assert_exit2(
        &run(&["graph", path_str(&s), "--dot", path_str(&dir)], 10),
        "directory",
    );
    assert!(std::fs::symlink_metadata(&dangling)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::symlink_metadata(&lp)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(
        entries(&d),
        [
            "dangling.dot",
            "dir.dot",
            "link.json",
            "loop.dot",
            "s.toml",
            "target.json"
        ]
    );
}

/// A 250-byte output name: the temporary name is shortened to fit in 255 bytes.
#[test]
fn long_output_name_writes() {
    let d = scratch("long-name");
    let s = scene_in(&d);
    let out = d.join(format!("{}.dot", "n".repeat(246)));
    assert_eq!(out.file_name().unwrap().len(), 250);
    let (code, _, err) = run(&["graph", path_str(&s), "--dot", path_str(&out)], 30);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .starts_with("digraph"));
    assert_eq!(entries(&d).len(), 2);
}

/// `render -o link.png`, a link to a regular file: the file is replaced, the link kept.
#[test]
fn render_output_through_a_symlink_keeps_the_link() {
    let d = scratch("render-link");
    let s = scene_in(&d);
    let target = d.join("real.png");
    std::fs::write(&target, "old").unwrap();
    let link = d.join("x.png");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let (code, _, err) = run(
        &[
            "render",
            path_str(&s),
            "--width",
            "16",
            "--height",
            "16",
            "-o",
            path_str(&link),
        ],
        120,
    );
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let img = image_io::load_linear(&target).unwrap();
    assert_eq!((img.width, img.height), (16, 16));
    assert_eq!(entries(&d), ["real.png", "s.toml", "x.png"]);
}

/// SIGTERM while a large EXR is being written removes the temporary file.
#[test]
fn sigterm_during_an_exr_write_leaves_no_temporary() {
    let d = scratch("sigterm");
    let s = scene_in(&d);
    let out = d.join("out.exr");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .args([
            "render",
            path_str(&s),
            "--width",
            "4096",
            "--height",
            "4096",
            "-o",
            path_str(&out),
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let mut saw_temp = false;
    while start.elapsed() < Duration::from_secs(300) {
        if entries(&d).iter().any(|e| e.contains(".tmp-")) {
            saw_temp = true;
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        saw_temp,
        "the render ended before its temporary file was seen"
    );
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc::SIGTERM), "{status:?}");
    assert_eq!(entries(&d), ["s.toml"], "temporary file left behind");
}

// ---------------------------------------------------------------------------
// Device memory: frames that cannot fit, allocation failures, banded readback.

/// `n` mirror spheres in a row, all of material 0 (a curved mirror of face `size`).
fn mirror_scene(n: usize, size: u32) -> String {
    let mut s = format!(
        "[output]\nwidth = 64\nheight = 36\n\n[[materials]]\nname = \"mirror\"\nreflect = \"mirror\"\nreflectivity = 1.0\nmirror_size = {size}\n\n"
    );
    for i in 0..n {
        let x = i as f32 * 0.5 - n as f32 * 0.25;
        s += &format!(
            "[[objects]]\nmesh = \"sphere\"\nmaterial = \"mirror\"\ntranslate = [{x}, 0.5, -4.0]\nscale = 0.2\n\n"
        );
    }
    s
}

/// Runs `render SCENE -o OUT` with `env`; (status, stdout, stderr).
fn render_with(
    scene: &Path,
    out: &Path,
    extra: &[&str],
    env: &[(&str, &str)],
) -> (i32, String, String) {
    let mut args = vec!["render", path_str(scene), "-o", path_str(out)];
    args.extend_from_slice(extra);
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let env: Vec<(String, String)> = env
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    within(300, move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let e: Vec<(&str, &str)> = env.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        specula(&a, &e)
    })
}

/// 100 curved mirrors of 4096 (about 114 GB of cube maps) are refused from the frame's
/// estimate, before anything is allocated: one line naming the mirror's `mirror_size` at its
/// line and column, exit 2, no output, and quickly (nothing was rendered).
#[test]
fn mirrors_that_cannot_fit_the_device_are_refused_before_allocating() {
    let d = scratch("mirrors-fit");
    let s = d.join("m.toml");
    std::fs::write(&s, mirror_scene(100, 4096)).unwrap();
    let out = d.join("o.png");
    let r = render_with(&s, &out, &[], &[]);
    assert_exit2(
        &r,
        "m.toml:9:1: materials[0].mirror_size: the frame needs about",
    );
    assert!(r.2.contains("device's largest heap"), "{}", r.2);
    assert!(!out.exists());
    // The same frame fits with small faces (and renders).
    std::fs::write(&s, mirror_scene(3, 16)).unwrap();
    let (code, _, err) = render_with(&s, &out, &[], &[]);
    assert_eq!(code, 0, "{err}");
}

/// The rule names the part that takes most: 25 mirrors of 1024 (1.8 GB) against a 1 GiB
/// device name the mirrors; a 16384x16384 RGBA32F accumulated output names output.width.
#[test]
fn the_memory_refusal_names_the_largest_part() {
    let d = scratch("memory-parts");
    let s = d.join("m.toml");
    let out = d.join("o.png");
    std::fs::write(&s, mirror_scene(25, 1024)).unwrap();
    let small = [("SPECULA_DEVICE_MEMORY", "1024")];
    let r = render_with(&s, &out, &[], &small);
    assert_exit2(&r, "materials[0].mirror_size");
    assert!(r.2.contains("(mirrors: "), "{}", r.2);
    assert!(
        r.2.contains("3/4 of the device's largest heap (768 of 1024 MiB)"),
        "{}",
        r.2
    );
    let big = "[output]\nwidth = 16384\nheight = 16384\ncolor = \"rgba32f\"\nsamples = 4\n\n[[objects]]\nmesh = \"cube\"\n";
    std::fs::write(&s, big).unwrap();
    let r = render_with(&s, &out, &[], &[("SPECULA_DEVICE_MEMORY", "4096")]);
    assert_exit2(&r, "m.toml:2:1: output.width");
    assert!(r.2.contains("(output: "), "{}", r.2);
    assert!(!out.exists());
}

/// Every allocation of a render made to fail in turn (`SPECULA_FAIL_ALLOCATION`, as a full
/// device would), with validation on: each ends in exit 2 with the error as the last line,
/// writes nothing, and is exactly one line: all that was allocated before was released (no gpu-allocator leak report, no object the
/// validation layer finds alive at teardown). The vk layer's live-object count (every
/// buffer, image, view, sampler, pipeline, layout, pool, query pool and command buffer) is
/// zero when the device closes after each step, the shading passes' builds included. Past
/// the last allocation it renders.
#[test]
fn each_allocation_failure_releases_everything_first() {
    let d = scratch("alloc-fail");
    let s = d.join("s.toml");
    // Meshes, a texture upload, a curved mirror's pre-pass with mips, accumulation, the output.
    let scene = "[output]\nwidth = 48\nheight = 32\nsamples = 2\n\n\
        [[textures]]\nname = \"c\"\nprocedural = { kind = \"checker\", size = 32, cells = 4 }\nmipmaps = true\n\n\
        [[materials]]\nname = \"floor\"\ntexture = \"c\"\n\n\
        [[materials]]\nname = \"mirror\"\nreflect = \"mirror\"\nreflectivity = 1.0\nmirror_size = 16\n\n\
        [[objects]]\nmesh = \"plane\"\nmaterial = \"floor\"\n\n\
        [[objects]]\nmesh = \"sphere\"\nmaterial = \"mirror\"\ntranslate = [0, 0.5, 0]\nscale = 0.5\n";
    std::fs::write(&s, scene).unwrap();
    let out = d.join("o.png");
    let mut clean = Vec::new();
    for n in 1..400 {
        let v = n.to_string();
        let (code, _, err) = render_with(
            &s,
            &out,
            &["--validate", "--quiet"],
            &[("SPECULA_FAIL_ALLOCATION", &v)],
        );
        // The device says what is still alive as it closes (the hook's own line).
        let live = "specula: live Vulkan objects at device close: ";
        let counts: Vec<&str> = err.lines().filter(|l| l.starts_with(live)).collect();
        assert_eq!(counts, [format!("{live}0")], "allocation {n}: {err}");
        let err: String = err
            .lines()
            .filter(|l| !l.starts_with(live))
            .map(|l| format!("{l}\n"))
            .collect();
        if code == 0 {
            assert!(err.trim().is_empty(), "{err}");
            break;
        }
        assert_eq!(code, 2, "allocation {n}: {err}");
        let last = err.trim().lines().last().unwrap_or_default();
        assert!(
            last.starts_with("specula: ")
                && last.contains("s.toml: the scene does not fit in device memory: out of device memory allocating"),
            "allocation {n}: {err}"
        );
        assert!(!out.exists(), "allocation {n}");
        assert_eq!(err.trim().lines().count(), 1, "allocation {n}: {err}");
        clean.push(
            last.split("allocating ")
                .nth(1)
                .unwrap_or_default()
                .to_string(),
        );
    }
    assert!(out.exists(), "never rendered");
    // Meshes, staging, the readback, every image of the frame and the shading passes' own
    // uniform buffers (made after their pipelines and descriptor sets) are among them.
    for what in [
        "buffer object 1 indices",
        "buffer staging texture c",
        "buffer readback",
        "image mirror 1 cube",
        "image accumulation",
        "buffer frame uniforms",
        "buffer material 0 uniforms",
        "buffer sample frame uniforms",
        "buffer environment uniforms",
    ] {
        assert!(
            clean.iter().any(|c| c.starts_with(what)),
            "{what} not among {clean:?}"
        );
    }
    assert!(
        clean.len() >= 30,
        "{} failure points: {clean:?}",
        clean.len()
    );
}

/// Failures after the render (an output that cannot be written) and before the device (more
/// than 8 lights) are one line each too, with nothing left allocated.
#[test]
fn failures_after_the_render_are_one_line() {
    let d = scratch("late-fail");
    let s = scene_in(&d);
    // A directory that cannot be made (its parent is a file): found after the render.
    std::fs::write(d.join("file"), "").unwrap();
    let r = render_with(&s, &d.join("file/o.png"), &["--validate"], &[]);
    assert_exit2(&r, "-o:");
    // A full device (ENOSPC) through a link: the encoder fails mid-write.
    let full = d.join("full.png");
    std::os::unix::fs::symlink("/dev/full", &full).unwrap();
    let r = render_with(&s, &full, &["--validate"], &[]);
    assert_exit2(&r, "full.png");
    assert!(!r.2.contains("leak"), "{}", r.2);
    let l = d.join("l.toml");
    std::fs::write(
        &l,
        "[[lights]]\nkind = \"point\"\nposition = [0, 1, 0]\n\n".repeat(9),
    )
    .unwrap();
    assert_exit2(
        &render_with(&l, &d.join("l.png"), &["--validate"], &[]),
        "lights[8]",
    );
}

/// A readback through a staging buffer of 5 rows (the height not a multiple of it) writes
/// the same pixels, PNG and EXR, as one buffer of the whole image; validation stays quiet.
#[test]
fn banded_readback_writes_the_same_pixels() {
    let d = scratch("bands");
    let s = manifest().join("scenes/simple.toml");
    let size = ["--width", "96", "--height", "54", "--validate"];
    for ext in ["png", "exr"] {
        let whole = d.join(format!("whole.{ext}"));
        let banded = d.join(format!("banded.{ext}"));
        let (code, _, err) = render_with(&s, &whole, &size, &[]);
        assert_eq!(code, 0, "{err}");
        // rgba16f: 96 * 8 = 768 bytes a row; 4000 bytes hold 5 rows.
        let (code, _, err) = render_with(&s, &banded, &size, &[("SPECULA_READBACK_BAND", "4000")]);
        assert_eq!(code, 0, "{err}");
        let a = image_io::load(&whole).unwrap();
        let b = image_io::load(&banded).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "{ext}");
    }
}

// ---------------------------------------------------------------------------
// Issue 29: one trust rule for every file read, and bounds on the numbers that size work.

/// A results.json of one failing case whose actual image is named `img` (written by hand,
/// as another run's output could be: no device needed).
fn forged_result(dir: &Path, img: &str) {
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let r = serde_json::json!({
        "suite": "s", "suite_path": "s.toml", "device": "d", "driver": "dr", "jobs": 1,
        "shard": null, "wall_s": 0.0, "bless_command": null,
        "cases": [{
            "name": "a", "outcome": "fail", "message": "m", "limits": null, "figures": null,
            "hash": null, "expected_hash": null, "gpu_ms": null, "actual": img,
            "golden": null, "heat": null, "golden_path": null
        }]
    });
    std::fs::write(dir.join("results.json"), r.to_string()).unwrap();
}

/// `check --merge` takes a merged result's image names as plain names under its own
/// `images/` only: an absolute path (`/proc/self/environ` would embed the environment in
/// the report), `..`, a device or a subdirectory is refused, exit 2, no report; a symbolic
/// link in `images/` is refused too. A plain name is embedded.
#[test]
fn merge_reads_only_plain_image_names_under_the_results_own_images() {
    let d = scratch("merge-confined");
    std::fs::write(d.join("secret.txt"), "SECRET-29").unwrap();
    for (i, bad) in [
        "/proc/self/environ",
        "../../secret.txt",
        "/dev/zero",
        "sub/x.png",
        "..",
    ]
    .into_iter()
    .enumerate()
    {
        let shard = d.join(format!("shard{i}"));
        forged_result(&shard, bad);
        let out = d.join(format!("out{i}"));
        let r = run(
            &[
                "check",
                "--merge",
                path_str(&shard),
                "--report",
                path_str(&out),
            ],
            30,
        );
        assert_exit2(&r, "is not a plain file name");
        assert!(
            !out.join("index.html").exists(),
            "{bad}: a report was written"
        );
        assert!(!out.join("images/secret.txt").exists(), "{bad}");
    }
    // A symbolic link under images/ is not followed.
    let shard = d.join("linked");
    forged_result(&shard, "a-actual.png");
    std::os::unix::fs::symlink("/proc/self/environ", shard.join("images/a-actual.png")).unwrap();
    let out = d.join("out-linked");
    let r = run(
        &[
            "check",
            "--merge",
            path_str(&shard),
            "--report",
            path_str(&out),
        ],
        30,
    );
    assert_exit2(&r, "symbolic link");
    assert!(!out.join("index.html").exists());
    // A plain name is copied and embedded: the case is an unexpected failure (exit 1).
    let shard = d.join("plain");
    forged_result(&shard, "a-actual.png");
    image_io::save_png_srgb(
        &shard.join("images/a-actual.png"),
        &image_io::Rgba32f::filled(2, 2, [0.5; 4]),
    )
    .unwrap();
    let out = d.join("out-plain");
    let (code, _, err) = run(
        &[
            "check",
            "--merge",
            path_str(&shard),
            "--report",
            path_str(&out),
        ],
        30,
    );
    assert_eq!(code, 1, "{err}");
    assert!(out.join("images/a-actual.png").is_file());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("data:image/png;base64,"));
    assert!(!html.contains("SECRET"));
}

/// A golden is a relative path inside `golden_dir`: `..` or an absolute path is refused when
/// the suite is parsed (before any device is opened), naming `case[i].golden`.
#[test]
fn goldens_outside_golden_dir_are_refused_at_parse() {
    let d = scratch("golden-confined");
    for (text, key) in [
        ("golden = \"../../x.png\"\n", "case[0].golden"),
        ("golden = \"/tmp/specula-29.png\"\n", "case[0].golden"),
        (
            "[case.expect.\"llvm*\"]\ngolden = \"a/../../x.png\"\n",
            "case[0].expect.\"llvm*\".golden",
        ),
    ] {
        let suite = d.join("suite.toml");
        std::fs::write(
            &suite,
            format!("[[case]]\nname = \"a\"\nscene = \"s.toml\"\n{text}"),
        )
        .unwrap();
        let r = run(&["check", path_str(&suite), "--bless"], 30);
        assert_exit2(&r, key);
        assert!(r.2.contains("inside golden_dir"), "{}", r.2);
    }
    assert!(!Path::new("/tmp/specula-29.png").exists());
    assert!(!d.join("../x.png").exists());
}

/// The suite file, a known-failures file and a baseline go through the careful reader: a
/// FIFO or a device is refused unread (no hang), exit 2 with one line.
#[test]
fn suite_known_failures_and_baselines_that_are_fifos_or_devices_are_refused() {
    let d = scratch("suite-fifo");
    let fifo = d.join("suite.toml");
    mkfifo(&fifo);
    assert_exit2(&run(&["check", path_str(&fifo)], 20), "FIFO");
    assert_exit2(&run(&["check", "/dev/zero"], 20), "character device");
    // known_failures, read once the device is named.
    let kf = d.join("known.txt");
    mkfifo(&kf);
    let suite = d.join("kf-suite.toml");
    std::fs::write(
        &suite,
        "[suite]\nknown_failures = { \"*\" = \"known.txt\" }\n[[case]]\nname = \"a\"\nscene = \"s.toml\"\n",
    )
    .unwrap();
    let report = d.join("report");
    let r = run(
        &["check", path_str(&suite), "--report", path_str(&report)],
        60,
    );
    assert_exit2(&r, "FIFO");
    // bench --baseline: a FIFO, and a baseline with more samples than the bootstrap takes.
    let s = scene_in(&d);
    let base = d.join("base.json");
    mkfifo(&base);
    let r = run(&["bench", path_str(&s), "--baseline", path_str(&base)], 60);
    assert_exit2(&r, "FIFO");
    let big = d.join("big.json");
    let samples: Vec<f64> = (0..20_000).map(|i| 1.0 + i as f64 * 1e-6).collect();
    let v = serde_json::json!({
        "schema": "specula-bench/2", "scene_hash": "x",
        "passes": [{"name": "shade", "kind": "graphics", "samples_ms": samples}]
    });
    std::fs::write(&big, v.to_string()).unwrap();
    let r = run(&["bench", path_str(&s), "--baseline", path_str(&big)], 60);
    assert_exit2(&r, "20000 samples");
}

/// `check --junit` / `--csv` never replace an input of the run: the suite, a scene, a
/// known-failures list (refused before anything runs, the file kept as it was).
#[test]
fn check_reports_refuse_to_overwrite_an_input() {
    let d = scratch("check-overwrite");
    let suite = d.join("suite.toml");
    let kf = d.join("known.txt");
    std::fs::write(&kf, "# none\n").unwrap();
    let text = "[suite]\nknown_failures = { \"*\" = \"known.txt\" }\n[[case]]\nname = \"a\"\nscene = \"s.toml\"\n";
    std::fs::write(&suite, text).unwrap();
    let s = scene_in(&d);
    for (flag, target, needle) in [
        ("--junit", &suite, "would overwrite"),
        ("--csv", &s, "would overwrite"),
        ("--junit", &kf, "an input of this run"),
    ] {
        let report = d.join("report");
        let r = run(
            &[
                "check",
                path_str(&suite),
                flag,
                path_str(target),
                "--report",
                path_str(&report),
            ],
            30,
        );
        assert_exit2(&r, needle);
        assert!(r.2.contains(flag), "{}", r.2);
    }
    assert_eq!(std::fs::read_to_string(&suite).unwrap(), text);
    assert_eq!(std::fs::read_to_string(&s).unwrap(), SCENE);
    assert_eq!(std::fs::read_to_string(&kf).unwrap(), "# none\n");
    // --merge: its results.json is an input.
    let shard = d.join("shard");
    forged_result(&shard, "a-actual.png");
    let res = shard.join("results.json");
    let before = std::fs::read_to_string(&res).unwrap();
    let r = run(
        &[
            "check",
            "--merge",
            path_str(&shard),
            "--junit",
            path_str(&res),
            "--report",
            path_str(&d.join("m")),
        ],
        30,
    );
    assert_exit2(&r, "an input of this run");
    assert_eq!(std::fs::read_to_string(&res).unwrap(), before);
}

/// `[suite] timeout` is a positive, finite number of seconds (at most a day): `-1`, `nan`,
/// `inf` and `1e300` panicked in `Duration::from_secs_f64`, `0` timed every case out.
/// `reruns` and `--reruns` are bounded.
#[test]
fn suite_timeout_and_reruns_are_bounded() {
    let d = scratch("suite-bounds");
    let suite = d.join("suite.toml");
    let case = "[[case]]\nname = \"a\"\nscene = \"s.toml\"\n";
    for t in ["-1", "nan", "inf", "1e300", "0", "0.0", "86401"] {
        std::fs::write(&suite, format!("[suite]\ntimeout = {t}\n{case}")).unwrap();
        let r = run(&["check", path_str(&suite)], 30);
        assert_exit2(&r, "suite.timeout: must be a number of seconds");
        assert!(r.2.contains("suite.toml:2:11:"), "{}", r.2);
    }
    for n in ["101", "-1", "4294967296"] {
        std::fs::write(&suite, format!("[suite]\nreruns = {n}\n{case}")).unwrap();
        assert_exit2(
            &run(&["check", path_str(&suite)], 30),
            "suite.reruns: must be 0 to 100",
        );
    }
    std::fs::write(&suite, case).unwrap();
    assert_exit2(
        &run(&["check", path_str(&suite), "--reruns", "1000"], 30),
        "--reruns: must be 0 to 100",
    );
}

/// Limits that cannot fail are refused: `diff --delta nan` (or out of [0, 1)), `bench
/// --threshold nan` (or negative); and environment variables that wrapped around.
#[test]
fn nan_limits_and_wrapping_environment_variables_are_refused() {
    let d = scratch("nan-limits");
    let p = d.join("a.png");
    image_io::save_png_srgb(&p, &image_io::Rgba32f::filled(2, 2, [0.5; 4])).unwrap();
    for bad in ["nan", "-0.5", "1", "inf"] {
        let flag = format!("--delta={bad}");
        let r = run(
            &[
                "diff",
                path_str(&p),
                path_str(&p),
                &flag,
                "--max-pixels",
                "0",
            ],
            10,
        );
        assert_exit2(&r, "--delta: must be in [0, 1)");
    }
    let s = scene_in(&d);
    for bad in ["nan", "-1", "inf"] {
        let flag = format!("--threshold={bad}");
        let r = run(&["bench", path_str(&s), "--frames", "1", &flag], 60);
        assert_exit2(&r, "--threshold: must be a percentage");
    }
    let out = d.join("o.png");
    for bad in ["18446744073709551615", "17592186044416", "0", "lots"] {
        let r = render_with(&s, &out, &[], &[("SPECULA_DEVICE_MEMORY", bad)]);
        assert_exit2(&r, "SPECULA_DEVICE_MEMORY: must be a whole number of MiB");
        assert!(!out.exists());
    }
    let args: Vec<String> = ["bench", path_str(&s), "--filters", "--frames", "1"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for bad in ["4294967295", "0", "x"] {
        let a = args.clone();
        let r = within(60, move || {
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            specula(&a, &[("SPECULA_REFERENCE_FACTOR", bad)])
        });
        assert_exit2(&r, "SPECULA_REFERENCE_FACTOR: must be a whole number");
    }
}

// ---------------------------------------------------------------------------
// Issue 29: budgets. What an input asks for is bounded before it is spent.

/// A scene of `body` in its own directory; `render` it to o.png: (status, stdout, stderr).
fn render_scene(d: &Path, body: &str) -> (i32, String, String) {
    let s = d.join("s.toml");
    std::fs::write(&s, body).unwrap();
    let out = d.join("o.png");
    let _ = std::fs::remove_file(&out);
    let r = render_with(&s, &out, &[], &[]);
    if r.0 != 0 {
        assert!(!out.exists(), "an output was written: {}", r.2);
    }
    r
}

/// `output.samples = 4294967295` asked for a 172 GB allocation (abort); `bench
/// --accum-overhead 4294967295` the same. Both are refused naming the key, exit 2.
#[test]
fn huge_sample_counts_are_refused_before_allocating() {
    let d = scratch("samples-budget");
    let t = Instant::now();
    let r = render_scene(
        &d,
        "[output]\nsamples = 4294967295\n\n[[objects]]\nmesh = \"cube\"\n",
    );
    assert_exit2(
        &r,
        "s.toml:2:1: output.samples: must be at most 65536, got 4294967295",
    );
    let s = scene_in(&d);
    let r = run(
        &["bench", path_str(&s), "--accum-overhead", "4294967295"],
        60,
    );
    assert_exit2(&r, "--accum-overhead: at most 65536 samples");
    assert!(t.elapsed() < Duration::from_secs(30));
    // The limit itself parses.
    specula::scene::parse_str("[output]\nsamples = 65536\n", &d.join("ok.toml")).unwrap();
}

/// 24 spheres each within the per-mesh subdivision limit made 3.6 GB (abort): all objects'
/// subdivided triangles together are bounded, the error naming a `subdivide` key.
#[test]
fn subdivision_is_bounded_over_all_objects() {
    let d = scratch("subdivide-budget");
    let mut body = String::from("[output]\nwidth = 32\nheight = 18\n\n");
    for i in 0..24 {
        body += &format!(
            "[[objects]]\nmesh = \"sphere\"\nsubdivide = 32\ntranslate = [{i}.0, 0.0, -5.0]\n\n"
        );
    }
    let t = Instant::now();
    let r = render_scene(&d, &body);
    assert_exit2(&r, "].subdivide: the subdivided meshes make");
    assert!(
        r.2.contains("more than the 16777216 a scene may have"),
        "{}",
        r.2
    );
    assert!(t.elapsed() < Duration::from_secs(30));
    // One of them alone renders.
    let one = "[output]\nwidth = 32\nheight = 18\n\n[[objects]]\nmesh = \"sphere\"\nsubdivide = 32\ntranslate = [0.0, 0.0, -5.0]\n";
    let (code, _, err) = render_scene(&d, one);
    assert_eq!(code, 0, "{err}");
}

/// A procedural texture obeys the texel rule of image files (8192 x 8192 at most): 16384 made
/// 4 GiB of float texels (abort).
#[test]
fn procedural_textures_obey_the_image_texel_rule() {
    let d = scratch("procedural-budget");
    let tex = |size: u32| {
        format!("[[textures]]\nname = \"t\"\nprocedural = {{ kind = \"checker\", size = {size}, cells = 4 }}\n\n[[materials]]\nname = \"m\"\ntexture = \"t\"\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\n")
    };
    let r = render_scene(&d, &tex(16384));
    assert_exit2(
        &r,
        "s.toml:3:34: textures[0].procedural.size: 16384 makes 268435456 texels",
    );
    let r = render_scene(&d, &tex(8193));
    assert_exit2(&r, "textures[0].procedural.size");
    specula::scene::parse_str(&tex(8192), &d.join("ok.toml")).unwrap();
}

/// 2,000 overlays ended in SIGSEGV; more than 256 are refused naming the first one over,
/// and 256 render.
#[test]
fn overlays_are_bounded_and_those_within_render() {
    let d = scratch("overlay-budget");
    let overlays = |n: usize| {
        let mut s = String::from("[output]\nwidth = 64\nheight = 36\n\n[[textures]]\nname = \"cursor\"\nprocedural = { kind = \"checker\", size = 4, cells = 2 }\nmipmaps = false\n\n[[objects]]\nmesh = \"cube\"\n\n");
        for i in 0..n {
            s += &format!(
                "[[overlays]]\nat = [{}, {}]\nop = \"xor\"\n\n",
                i % 60,
                i % 32
            );
        }
        s
    };
    let t = Instant::now();
    let r = render_scene(&d, &overlays(2000));
    assert_exit2(
        &r,
        "overlays[256]: at most 256 overlays, the scene has 2000",
    );
    assert!(t.elapsed() < Duration::from_secs(30));
    let (code, _, err) = render_scene(&d, &overlays(256));
    assert_eq!(code, 0, "{err}");
}

/// A composite step whose `set` gives its render a composite of its own nested 256 x 256
/// renders past the step cap: refused naming the step's `set`.
#[test]
fn composites_do_not_nest() {
    let d = scratch("composite-nest");
    let body = "[output]\nwidth = 32\nheight = 18\n\n[[objects]]\nmesh = \"cube\"\n\n[[composite]]\nop = \"load\"\nweight = 1.0\nset = ['composite=[{ op = \"load\", weight = 1.0 }]']\n";
    let t = Instant::now();
    let r = render_scene(&d, body);
    assert_exit2(&r, "composite[0].set: ");
    assert!(r.2.contains("composites do not nest"), "{}", r.2);
    assert!(t.elapsed() < Duration::from_secs(30));
}

/// `specula render s.toml -o out` under a 4 GiB address space (`prlimit --as`), the scene
/// being `text`: (status, stdout, stderr).
fn render_limited(s: &Path, out: &Path, text: &str) -> (i32, String, String) {
    std::fs::write(s, text).unwrap();
    let _ = std::fs::remove_file(out);
    let args: Vec<String> = ["--as=4294967296", env!("CARGO_BIN_EXE_specula"), "render"]
        .iter()
        .map(|x| x.to_string())
        .chain([
            path_str(s).to_string(),
            "-o".into(),
            path_str(out).to_string(),
        ])
        .collect();
    within(120, move || {
        let o = std::process::Command::new("prlimit")
            .args(&args)
            .output()
            .unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    })
}

/// Texture entries `[[textures]]` named t0.. with the lines `entry(i)` each, the first one on
/// a cube: a 64x36 scene.
fn texture_scene(n: usize, entry: impl Fn(usize) -> String) -> String {
    let mut s = String::from("[output]\nwidth = 64\nheight = 36\n\n");
    for i in 0..n {
        s += &format!("[[textures]]\nname = \"t{i}\"\n{}\n", entry(i));
    }
    s + "[[materials]]\nname = \"m\"\ntexture = \"t0\"\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\n"
}

/// 16 textures naming one 8192x8192 PNG decoded it 16 times, and the budget counted it 16
/// times (refused under a 4 GiB address space): a source is decoded once however many
/// entries name it, entries the same as one before hold no texels of their own, and the
/// budget counts it so. Entries reading it differently (a channel, no mipmaps, linear) are
/// made from the same decode.
#[test]
fn a_texture_named_by_many_entries_is_decoded_once() {
    let d = scratch("texture-shared");
    let png = d.join("big.png");
    image::RgbaImage::from_pixel(8192, 8192, image::Rgba([200, 100, 50, 255]))
        .save(&png)
        .unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() < 16 << 20);
    let s = d.join("s.toml");
    let out = d.join("o.png");
    let t = Instant::now();
    let r = render_limited(
        &s,
        &out,
        &texture_scene(16, |_| "path = \"big.png\"\n".into()),
    );
    assert_eq!(r.0, 0, "{}", r.2);
    assert!(t.elapsed() < Duration::from_secs(60));
    let same = image::open(&out).unwrap().to_rgba8().into_raw();
    // The same picture as one entry alone (its texels are the first entry's).
    let one = d.join("one.png");
    let r = render_limited(
        &s,
        &one,
        &texture_scene(1, |_| "path = \"big.png\"\n".into()),
    );
    assert_eq!(r.0, 0, "{}", r.2);
    assert_eq!(image::open(&one).unwrap().to_rgba8().into_raw(), same);
    // Ways of reading one file that need their own texels, from one decode: the picture is
    // that of the first entry alone.
    let small = d.join("small.png");
    image::RgbaImage::from_fn(512, 512, |x, y| image::Rgba([x as u8, y as u8, 50, 255]))
        .save(&small)
        .unwrap();
    let ways = [
        "path = \"small.png\"\n",
        "path = \"small.png\"\nchannel = \"r\"\n",
        "path = \"small.png\"\nmipmaps = false\n",
        "path = \"small.png\"\ncolor_space = \"linear\"\n",
    ];
    let r = render_limited(&s, &one, &texture_scene(1, |_| ways[0].into()));
    assert_eq!(r.0, 0, "{}", r.2);
    let alone = image::open(&one).unwrap().to_rgba8().into_raw();
    for first in [0, 3] {
        let r = render_limited(
            &s,
            &out,
            &texture_scene(8, |i| ways[(first + i) % 4].into()),
        );
        assert_eq!(r.0, 0, "{}", r.2);
        let got = image::open(&out).unwrap().to_rgba8().into_raw();
        if first == 0 {
            assert_eq!(got, alone);
        } else {
            // Linear first: the texture reads darker than the sRGB one.
            assert_ne!(got, alone);
        }
    }
}

/// Distinct texture files (64 copies of a 4096x4096 PNG) are counted from their headers
/// against 3/4 of the host's memory (here `prlimit --as`), before any is decoded, naming the
/// entry that takes most. One of them alone renders.
#[test]
fn textures_are_budgeted_from_their_headers_before_decoding() {
    let d = scratch("texture-budget");
    let png = d.join("big0.png");
    image::RgbaImage::new(4096, 4096).save(&png).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() < 1 << 20);
    for i in 1..64 {
        std::fs::copy(&png, d.join(format!("big{i}.png"))).unwrap();
    }
    let scene = |n: usize| texture_scene(n, |i| format!("path = \"big{i}.png\"\n"));
    let s = d.join("s.toml");
    let out = d.join("o.png");
    let limited = |n: usize| {
        std::fs::write(&s, scene(n)).unwrap();
        let _ = std::fs::remove_file(&out);
        let args: Vec<String> = ["--as=4294967296", env!("CARGO_BIN_EXE_specula"), "render"]
            .iter()
            .map(|x| x.to_string())
            .chain([
                path_str(&s).to_string(),
                "-o".into(),
                path_str(&out).to_string(),
            ])
            .collect();
        within(120, move || {
            let o = std::process::Command::new("prlimit")
                .args(&args)
                .output()
                .unwrap();
            (
                o.status.code().unwrap_or(-1),
                String::from_utf8_lossy(&o.stdout).into_owned(),
                String::from_utf8_lossy(&o.stderr).into_owned(),
            )
        })
    };
    let t = Instant::now();
    let r = limited(64);
    assert_exit2(&r, "s.toml:7:1: textures[0].path: the textures need about");
    assert!(
        r.2.contains("3/4 of the host's memory (3072 MiB)"),
        "{}",
        r.2
    );
    assert!(!out.exists());
    assert!(t.elapsed() < Duration::from_secs(30));
    let (code, _, err) = limited(1);
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

/// A write past the file-size limit (`ulimit -f`, SIGXFSZ) leaves no temporary file: the
/// process dies of the signal, as on SIGTERM, after removing it.
#[test]
fn sigxfsz_during_a_write_leaves_no_temporary() {
    let d = scratch("sigxfsz");
    let s = scene_in(&d);
    let out = d.join("out.exr");
    let status = std::process::Command::new("prlimit")
        .args(["--fsize=1024", env!("CARGO_BIN_EXE_specula"), "render"])
        .arg(&s)
        .args(["--width", "1024", "--height", "1024", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc::SIGXFSZ), "{status:?}");
    assert_eq!(entries(&d), ["s.toml"], "temporary file left behind");
}

/// A huge finite texture transform is legal and renders finite pixels: `mapping_offset =
/// [3e38, -3e38]` rendered 1,130 NaN values, a huge invertible `mapping_matrix` 570. Each
/// wrap mode, and the offset modulo the period renders the texture as no offset does.
#[test]
fn huge_finite_texture_transforms_render_finite_pixels() {
    let d = scratch("huge-transform");
    let s = d.join("s.toml");
    let out = d.join("o.exr");
    // The texture alone, through the footprint filter, and as a bump map's height too.
    let scene = |mapping: &str, wrap: &str| {
        format!("[output]\nwidth = 96\nheight = 36\n\n[[textures]]\nname = \"t\"\nprocedural = {{ kind = \"checker\", size = 64, cells = 8 }}\n\n[[textures]]\nname = \"h\"\nprocedural = {{ kind = \"dimples\", size = 64, cells = 4 }}\n\n[[materials]]\nname = \"m\"\ntexture = \"t\"\n{mapping}\nfilter = {{ wrap = \"{wrap}\" }}\n\n[[materials]]\nname = \"f\"\ntexture = \"t\"\n{mapping}\nfilter = {{ wrap = \"{wrap}\", footprint = 4 }}\n\n[[materials]]\nname = \"b\"\ntexture = \"t\"\nbump = {{ height = \"h\" }}\n{mapping}\nfilter = {{ wrap = \"{wrap}\" }}\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\nrotate = [30.0, 40.0, 0.0]\ntranslate = [-1.5, 0.0, 0.0]\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"f\"\nrotate = [30.0, 40.0, 0.0]\n\n[[objects]]\nmesh = \"cube\"\nmaterial = \"b\"\nrotate = [30.0, 40.0, 0.0]\ntranslate = [1.5, 0.0, 0.0]\n")
    };
    let render = |text: String| -> Vec<f32> {
        std::fs::write(&s, &text).unwrap();
        let _ = std::fs::remove_file(&out);
        let r = render_with(&s, &out, &[], &[]);
        assert_eq!(r.0, 0, "{}\n{text}", r.2);
        match image_io::load(&out).unwrap() {
            image_io::LoadedImage::Hdr(img) => img.pixels.into_iter().flatten().collect(),
            image_io::LoadedImage::Ldr(_) => panic!("an EXR read as 8 bits"),
        }
    };
    for wrap in ["repeat", "mirror", "clamp"] {
        for mapping in [
            "mapping_offset = [3e38, -3e38]",
            "mapping_matrix = [[3e38, 1e38, 3e38], [-2e38, 3e38, -3e38]]",
            "mapping_matrix = [[1e30, 0, 0], [0, 1e30, 0]]",
            "mapping_scale = [1e38, -1e38]",
        ] {
            let px = render(scene(mapping, wrap));
            let bad = px.iter().filter(|v| !v.is_finite()).count();
            assert_eq!(bad, 0, "{bad} values not finite: {mapping}, wrap {wrap}");
        }
    }
    // 2^25 and 2^26 are whole periods of repeat and mirror: the same picture as no offset.
    let none = render(scene("", "repeat"));
    assert_eq!(
        render(scene("mapping_offset = [33554432, -67108864]", "repeat")),
        none
    );
    let none = render(scene("", "mirror"));
    assert_eq!(
        render(scene("mapping_offset = [33554432, -67108864]", "mirror")),
        none
    );
}

/// An environment map's error names its `environment.*` key at its place in the scene, as
/// other scene errors do (it lacked the file:line:col).
#[test]
fn environment_errors_name_the_key_at_its_place() {
    let d = scratch("env-errors");
    std::fs::write(d.join("junk.png"), b"not a png at all").unwrap();
    image_io::save_png_srgb(
        &d.join("wide.png"),
        &image_io::Rgba32f::filled(4, 2, [0.5; 4]),
    )
    .unwrap();
    image_io::save_png_srgb(
        &d.join("sq.png"),
        &image_io::Rgba32f::filled(2, 2, [0.5; 4]),
    )
    .unwrap();
    let body =
        "[output]\nwidth = 32\nheight = 18\n\n[[objects]]\nmesh = \"cube\"\n\n[environment]\n";
    let r = render_scene(&d, &format!("{body}equirect = \"junk.png\"\n"));
    assert_exit2(&r, "s.toml:9:1: environment.equirect: ");
    assert!(r.2.contains("junk.png"), "{}", r.2);
    let cube =
        "cube = [\"sq.png\", \"sq.png\", \"wide.png\", \"sq.png\", \"sq.png\", \"sq.png\"]\n";
    let r = render_scene(&d, &format!("{body}{cube}"));
    assert_exit2(&r, "s.toml:9:");
    assert!(r.2.contains(": environment.cube[2]: "), "{}", r.2);
    assert!(
        r.2.contains("wide.png: cube faces must be square"),
        "{}",
        r.2
    );
}

/// `-o $'d\xff/x.png'` wrote into a new directory `d\u{fffd}`: output paths are kept as bytes
/// end to end (the directory made, the temporary name and the rename), `{stem}` too.
#[test]
fn a_non_utf8_output_path_is_written_where_it_names() {
    use std::os::unix::ffi::{OsStrExt, OsStringExt};
    let d = scratch("non-utf8-output");
    let s = scene_in(&d);
    let mut o = d.as_os_str().as_bytes().to_vec();
    o.extend_from_slice(b"/d\xff/x\xfe{stem}.png");
    let out = std::ffi::OsString::from_vec(o);
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .arg("render")
        .arg(&s)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let dir = d.join(std::ffi::OsStr::from_bytes(b"d\xff"));
    let names: Vec<Vec<u8>> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().as_bytes().to_vec())
        .collect();
    assert_eq!(names, [b"x\xfes.png".to_vec()]);
    assert!(!d.join("d\u{fffd}").exists());
}
