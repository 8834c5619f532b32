//! A coverage-free mutational fuzzer, in-process and on the stable toolchain, for the inputs
//! a user hands specula: scene files (parser and validator), glTF files (loader, with its
//! buffers and images), PNG, JPEG, OpenEXR (level 0 and stored mip levels) and Radiance HDR
//! images, KTX 1.1 / KTX2 containers (with what a texture makes of them), `specula check`
//! suite files (with each case's `set` on a scene), `--set` values, the `results.json`
//! of a check run that `check --merge` reads, and `bench --baseline` files (each series
//! compared with itself).
//!
//! Each target mutates the files of its corpus (`tests/fuzz/<target>/`: seeds, and every
//! crash found, kept as a regression case) for `SPECULA_FUZZ_SECS` seconds (default 7, so
//! the eleven targets take about a minute; set more for a longer run) and checks each input
//! ends in Ok or in an error of one line (at most 2000 characters) — never a panic, a hang
//! (over `PER_INPUT` on a worker thread) or an allocation over `CAP` (refused by this test's
//! global allocator, which aborts the run: the input is left in `target/fuzz-work/`).
//! A failing input is saved into the corpus as `crash-<hash>` and the test fails.
//! `SPECULA_FUZZ_SEED` repeats a run. Every corpus file is also run once, unmutated.

use crate::common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The largest single allocation allowed: just above what the loaders' own limits allow
/// (1 GiB of EXR samples or of RGBA float pixels, the `image` crate's limit 1 GiB + 64 MiB).
const CAP: usize = (1 << 30) + (256 << 20);
/// The longest one input may take (unoptimised test build, on a shared machine).
const PER_INPUT: Duration = Duration::from_secs(10);

struct Capped;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

fn refuse() {
    let msg = b"fuzz: an allocation over the cap was refused; the input is in target/fuzz-work/\n";
    // SAFETY: write(2) of a static buffer; no allocation here.
    unsafe { libc::write(2, msg.as_ptr().cast(), msg.len()) };
}

// SAFETY: forwards to the system allocator; refuses (null) only what it never passes on.
unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if l.size() > CAP {
            refuse();
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if l.size() > CAP {
            refuse();
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > CAP {
            refuse();
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(new, Ordering::Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static GLOBAL: Capped = Capped;

// ---------------------------------------------------------------------------
// Randomness and mutations

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
}

const INTERESTING_U32: [u32; 14] = [
    0,
    1,
    2,
    3,
    7,
    8,
    16,
    255,
    0x7fff,
    0xffff,
    16385,
    100_000,
    0x7fff_ffff,
    0xffff_ffff,
];

/// Byte-level mutations of any file.
fn mutate_bytes(rng: &mut Rng, data: &mut Vec<u8>, donor: &[u8]) {
    if data.is_empty() {
        data.push(rng.next() as u8);
        return;
    }
    let len = data.len();
    match rng.below(9) {
        0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        1 => {
            let i = rng.below(len);
            data[i] = [0u8, 0xff, 0x7f, 0x80, 1, b'0', b'9', b'-'][rng.below(8)];
        }
        2 if len >= 4 => {
            let i = rng.below(len - 3);
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())];
            let b = if rng.chance(2) {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            };
            data[i..i + 4].copy_from_slice(&b);
        }
        3 => {
            let a = rng.below(len);
            let b = (a + 1 + rng.below(64)).min(len);
            data.drain(a..b);
        }
        4 => {
            let a = rng.below(len);
            let b = (a + 1 + rng.below(64)).min(len);
            let copy = data[a..b].to_vec();
            let at = rng.below(len);
            data.splice(at..at, copy);
        }
        5 => {
            let at = rng.below(len);
            let n = 1 + rng.below(16);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            data.splice(at..at, bytes);
        }
        6 => data.truncate(rng.below(len)),
        7 if !donor.is_empty() => {
            // Splice in a piece of another corpus file.
            let a = rng.below(donor.len());
            let b = (a + 1 + rng.below(256)).min(donor.len());
            let at = rng.below(len);
            let end = (at + (b - a)).min(len);
            data.splice(at..end, donor[a..b].iter().copied());
        }
        _ => {
            let i = rng.below(len);
            data[i] = rng.next() as u8;
        }
    }
}

const INTERESTING_TEXT: [&str; 16] = [
    "0",
    "-1",
    "1e39",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "16385",
    "100000",
    "9",
    "-0.0",
    "\"\"",
    "\"../../../../dev/zero\"",
    "\"/dev/urandom\"",
    "[]",
    "{}",
];

/// Text mutations: lines duplicated, dropped or swapped, a number replaced by an edge value.
fn mutate_text(rng: &mut Rng, data: &mut Vec<u8>) {
    let text = String::from_utf8_lossy(data).into_owned();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    if lines.is_empty() {
        return;
    }
    let n = lines.len();
    match rng.below(4) {
        0 => {
            let i = rng.below(n);
            let l = lines[i].clone();
            lines.insert(rng.below(n + 1), l);
        }
        1 => {
            lines.remove(rng.below(n));
        }
        2 => {
            let (a, b) = (rng.below(n), rng.below(n));
            lines.swap(a, b);
        }
        _ => {
            // Replace the k-th number-looking token on a line.
            let i = rng.below(n);
            let line = &lines[i];
            let starts: Vec<usize> = line
                .char_indices()
                .filter(|&(k, c)| {
                    (c.is_ascii_digit() || c == '-')
                        && (k == 0 || !line.as_bytes()[k - 1].is_ascii_alphanumeric())
                })
                .map(|(k, _)| k)
                .collect();
            if let Some(&s) = starts.get(rng.below(starts.len().max(1))) {
                let end = line[s..]
                    .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
                    .map_or(line.len(), |e| s + e);
                let v = INTERESTING_TEXT[rng.below(INTERESTING_TEXT.len())];
                lines[i] = format!("{}{v}{}", &line[..s], &line[end..]);
            }
        }
    }
    *data = lines.join("\n").into_bytes();
}

/// JSON-structure mutations of a glTF: a random value replaced, an array entry duplicated
/// or dropped, a key dropped, graph-shaped trouble added.
fn mutate_json(rng: &mut Rng, data: &mut Vec<u8>) -> bool {
    let Ok(mut v) = serde_json::from_slice::<serde_json::Value>(data) else {
        return false;
    };
    fn count(v: &serde_json::Value) -> usize {
        1 + match v {
            serde_json::Value::Array(a) => a.iter().map(count).sum(),
            serde_json::Value::Object(o) => o.values().map(count).sum(),
            _ => 0,
        }
    }
    fn nth<'a>(v: &'a mut serde_json::Value, k: &mut usize) -> Option<&'a mut serde_json::Value> {
        if *k == 0 {
            return Some(v);
        }
        *k -= 1;
        match v {
            serde_json::Value::Array(a) => a.iter_mut().find_map(|c| nth(c, k)),
            serde_json::Value::Object(o) => o.values_mut().find_map(|c| nth(c, k)),
            _ => None,
        }
    }
    let total = count(&v);
    let mut k = rng.below(total);
    let choice = rng.below(8);
    let pick = rng.next();
    let Some(target) = nth(&mut v, &mut k) else {
        return false;
    };
    use serde_json::json;
    match (choice, target) {
        (0..=2, t @ serde_json::Value::Number(_)) => {
            *t = [
                json!(0),
                json!(1),
                json!(-1),
                json!(2),
                json!(3),
                json!(4294967295u64),
                json!(1e39),
                json!(100000),
                json!(5126),
                json!(5121),
                json!(34962),
                json!(0.5),
            ][(pick % 12) as usize]
                .clone();
        }
        (3, serde_json::Value::Array(a)) if !a.is_empty() => {
            let i = (pick as usize) % a.len();
            let e = a[i].clone();
            a.push(e);
        }
        (4, serde_json::Value::Array(a)) if !a.is_empty() => {
            a.remove((pick as usize) % a.len());
        }
        (5, serde_json::Value::Object(o)) if !o.is_empty() => {
            let key = o.keys().nth((pick as usize) % o.len()).cloned().unwrap();
            o.remove(&key);
        }
        (6, serde_json::Value::Object(o)) => {
            let (key, val) = [
                ("children", json!([0])),
                ("children", json!([1, 1])),
                ("matrix", json!(vec![0.0; 16])),
                ("scale", json!([0, 0, 0])),
                ("mesh", json!(0)),
                ("uri", json!("buf.bin")),
                ("uri", json!("tex.png")),
                ("uri", json!("/dev/zero")),
                ("indices", json!(0)),
                ("byteStride", json!(4)),
                ("sparse", json!({"count": 1, "indices": {"bufferView": 0, "componentType": 5123}, "values": {"bufferView": 0}})),
                ("mode", json!(5)),
            ][(pick % 12) as usize]
                .clone();
            o.insert(key.to_owned(), val);
        }
        (_, t @ serde_json::Value::String(_)) => {
            *t = json!(
                [
                    "buf.bin",
                    "tex.png",
                    "../../../../dev/zero",
                    "",
                    "data:;base64,AAAA",
                    "%2e%2e/x"
                ][(pick % 6) as usize]
            );
        }
        _ => return false,
    }
    *data = serde_json::to_vec(&v).unwrap();
    true
}

/// PNG: recompute each chunk's CRC so a mutation reaches the decoder behind the check.
fn fix_png_crcs(data: &mut [u8]) {
    let mut at = 8;
    while at + 12 <= data.len() {
        let len = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
        let Some(end) = (at + 8).checked_add(len) else {
            return;
        };
        if end + 4 > data.len() {
            return;
        }
        let crc = common::crc32(&data[at + 4..end]);
        data[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
}

// ---------------------------------------------------------------------------
// Targets

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Scene,
    Gltf,
    Png,
    Jpeg,
    Exr,
    Hdr,
    Ktx,
    /// `specula check` suite files, each case's `set` applied to a scene as well.
    Suite,
    /// `--set KEY=VALUE` lines, applied to `scenes/simple.toml`.
    Set,
    /// A `specula check` run's `results.json`, merged (`check --merge`) into a report.
    Merge,
    /// `bench --baseline FILE`: a bench JSON, each of its series compared with itself.
    Baseline,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Scene => "scene",
            Kind::Gltf => "gltf",
            Kind::Png => "png",
            Kind::Jpeg => "jpeg",
            Kind::Exr => "exr",
            Kind::Hdr => "hdr",
            Kind::Ktx => "ktx",
            Kind::Suite => "suite",
            Kind::Set => "set",
            Kind::Merge => "merge",
            Kind::Baseline => "baseline",
        }
    }
    fn ext(self) -> &'static str {
        match self {
            Kind::Scene => "toml",
            Kind::Gltf => "gltf",
            Kind::Png => "png",
            Kind::Jpeg => "jpg",
            Kind::Exr => "exr",
            Kind::Hdr => "hdr",
            Kind::Ktx => "ktx",
            Kind::Suite => "toml",
            Kind::Set => "txt",
            Kind::Merge => "json",
            Kind::Baseline => "json",
        }
    }
}

fn corpus_dir(kind: Kind) -> PathBuf {
    common::manifest().join("tests/fuzz").join(kind.name())
}

fn work_dir(kind: Kind) -> PathBuf {
    let d = common::manifest().join("target/fuzz-work").join(format!(
        "{}-{}",
        kind.name(),
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    // What a mutated glTF may name: a buffer and an image beside it.
    std::fs::write(d.join("buf.bin"), [0u8; 256]).unwrap();
    let png = corpus_dir(Kind::Png).join("rgba-4x4.png");
    if let Ok(b) = std::fs::read(png) {
        std::fs::write(d.join("tex.png"), b).unwrap();
    }
    d
}

/// One input through the target's loader: Ok(()), or its error message.
fn exec(kind: Kind, input: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(input, bytes).unwrap();
    match kind {
        Kind::Scene => {
            let text = String::from_utf8_lossy(bytes);
            specula::scene::parse_str_unchecked(&text, input)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        Kind::Gltf => specula::scene::load_gltf(input)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        Kind::Ktx => {
            // The container, then what a texture (one channel of it) makes of its levels.
            let c = specula::ktx::load(input).map_err(|e| e.to_string())?;
            let t = specula::texels::TextureData::from_container(c, true);
            match t.channel(0) {
                Ok(h) => assert_eq!(h.stored_levels(), t.stored_levels()),
                Err(e) => assert!(t.compressed(), "{e}"),
            }
            Ok(())
        }
        Kind::Suite => {
            let text = String::from_utf8_lossy(bytes);
            let suite = specula::check::suite::parse(&text, input).map_err(|e| e.to_string())?;
            for case in &suite.cases {
                with_sets(&case.set)?;
            }
            Ok(())
        }
        Kind::Set => {
            let text = String::from_utf8_lossy(bytes);
            with_sets(&text.lines().map(str::to_owned).collect::<Vec<_>>())
        }
        Kind::Merge => {
            // A shard's report directory (its results.json, an image its cases may name)
            // merged into another: whatever the names say, nothing is read from outside
            // the shard's images/ and nothing is written outside the merged report.
            let work = input.parent().unwrap();
            let shard = work.join("shard");
            std::fs::create_dir_all(shard.join("images")).unwrap();
            std::fs::write(shard.join("results.json"), bytes).unwrap();
            let png = corpus_dir(Kind::Png).join("rgba-4x4.png");
            if !shard.join("images/a-actual.png").exists() {
                std::fs::copy(png, shard.join("images/a-actual.png")).unwrap();
            }
            let out = work.join("merged");
            let r = specula::check::report::merge(&[shard], &out, None, None)
                .map(|_| ())
                .map_err(|e| format!("{e:#}"));
            if let Ok(entries) = std::fs::read_dir(out.join("images")) {
                for e in entries {
                    let n = e.unwrap().file_name();
                    let n = n.to_string_lossy();
                    assert!(
                        specula::image_io::is_plain_file_name(&n),
                        "merge wrote {n:?}"
                    );
                }
            }
            r
        }
        Kind::Baseline => {
            // As `bench --baseline` reads it: UTF-8 text (the careful reader's rule), parsed;
            // then what a run does with it: where it ran against itself (no difference), and
            // each series against itself, which must be within noise at a change of 0.
            let text = std::str::from_utf8(bytes).map_err(|e| e.to_string())?;
            let base = specula::bench::parse_baseline(text)?;
            // (A baseline without a machine cannot be confirmed as this one's.)
            let d = specula::bench::machine::differences(&base.provenance, &base.provenance);
            let recorded = base.provenance["machine"].is_object();
            assert_eq!(d.len(), usize::from(!recorded), "{d:?}");
            for s in base.series.iter().filter(|s| s.samples.len() <= 500) {
                let Some(c) = specula::bench::compare::compare(&s.samples, &s.samples, 5.0) else {
                    continue;
                };
                assert!(
                    c.pct == 0.0 && c.verdict == specula::bench::compare::Verdict::WithinNoise,
                    "{} against itself: {c:?}",
                    s.name
                );
            }
            Ok(())
        }
        Kind::Exr => {
            specula::image_io::load(input).map_err(|e| e.to_string())?;
            specula::exr_levels::load(input)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        _ => specula::image_io::load(input)
            .map(|_| ())
            .map_err(|e| e.to_string()),
    }
}

/// `sets` (as `--set` takes them) on `scenes/simple.toml`, validated as `render` would.
fn with_sets(sets: &[String]) -> Result<(), String> {
    static BASE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let path = common::manifest().join("scenes/simple.toml");
    let text = BASE.get_or_init(|| std::fs::read_to_string(&path).unwrap());
    specula::scene::parse_with_overrides(text, &path, sets)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn save_crash(kind: Kind, bytes: &[u8], why: &str) -> PathBuf {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    let p = corpus_dir(kind).join(format!("crash-{:016x}.{}", h.finish(), kind.ext()));
    std::fs::write(&p, bytes).unwrap();
    eprintln!("fuzz {}: {why}; saved {}", kind.name(), p.display());
    p
}

enum Outcome {
    Ok,
    Err(String),
    Panic(String),
}

/// A worker thread that runs inputs for `kind`, so a hang shows as a timeout.
struct Worker {
    tx: mpsc::Sender<Vec<u8>>,
    rx: mpsc::Receiver<Outcome>,
}

impl Worker {
    fn new(kind: Kind, dir: PathBuf) -> Worker {
        let (tx, wrx) = mpsc::channel::<Vec<u8>>();
        let (wtx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let input = dir.join(format!("input.{}", kind.ext()));
            for bytes in wrx {
                let r = std::panic::catch_unwind(|| exec(kind, &input, &bytes));
                let out = match r {
                    Ok(Ok(())) => Outcome::Ok,
                    Ok(Err(e)) => Outcome::Err(e),
                    Err(p) => Outcome::Panic(
                        p.downcast_ref::<String>()
                            .cloned()
                            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_default(),
                    ),
                };
                if wtx.send(out).is_err() {
                    return;
                }
            }
        });
        Worker { tx, rx }
    }

    /// Ok(true) for Ok, Ok(false) for a one-line error, Err(why) for a failure.
    fn run(&self, bytes: &[u8]) -> Result<bool, String> {
        self.tx.send(bytes.to_vec()).unwrap();
        match self.rx.recv_timeout(PER_INPUT) {
            Ok(Outcome::Ok) => Ok(true),
            Ok(Outcome::Err(e)) => {
                if e.contains('\n') || e.chars().count() > 2000 {
                    Err(format!("error not one short line: {:.300}", e))
                } else {
                    Ok(false)
                }
            }
            Ok(Outcome::Panic(m)) => Err(format!("panic: {m}")),
            Err(_) => Err(format!("no answer in {PER_INPUT:?} (a hang)")),
        }
    }
}

fn corpus(kind: Kind) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = corpus_dir(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no corpus in {}", dir.display());
    files
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect()
}

fn budget() -> Duration {
    let secs = std::env::var("SPECULA_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(7.0);
    Duration::from_secs_f64(secs)
}

fn seed() -> u64 {
    std::env::var("SPECULA_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
                | 1
        })
}

fn fuzz(kind: Kind) {
    let dir = work_dir(kind);
    let worker = Worker::new(kind, dir.clone());
    let corpus = corpus(kind);
    // Every corpus file (seeds and earlier crashes) first, as it is.
    for (p, bytes) in &corpus {
        if let Err(why) = worker.run(bytes) {
            panic!("{}: {why}", p.display());
        }
    }
    let seed = seed();
    let mut rng = Rng(seed);
    let (mut execs, mut oks) = (0u64, 0u64);
    let start = Instant::now();
    let budget = budget();
    while start.elapsed() < budget {
        let (_, base) = &corpus[rng.below(corpus.len())];
        let (_, donor) = &corpus[rng.below(corpus.len())];
        let mut input = base.clone();
        for _ in 0..1 + rng.below(4) {
            let text = matches!(
                kind,
                Kind::Scene | Kind::Gltf | Kind::Suite | Kind::Set | Kind::Merge | Kind::Baseline
            );
            let json = matches!(kind, Kind::Gltf | Kind::Merge | Kind::Baseline);
            if json && rng.chance(2) && mutate_json(&mut rng, &mut input) {
                continue;
            }
            if text && rng.chance(2) {
                mutate_text(&mut rng, &mut input);
            } else {
                mutate_bytes(&mut rng, &mut input, donor);
            }
        }
        if kind == Kind::Png && rng.chance(4) != rng.chance(4) {
            fix_png_crcs(&mut input);
        }
        execs += 1;
        match worker.run(&input) {
            Ok(ok) => oks += u64::from(ok),
            Err(why) => {
                let p = save_crash(kind, &input, &why);
                panic!("fuzz {} (seed {seed}): {why}: {}", kind.name(), p.display());
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "fuzz {}: {execs} inputs in {secs:.1} s = {:.0}/s ({oks} loaded, {} refused in one line), \
         seed {seed}, {} corpus files, largest allocation {} MiB",
        kind.name(),
        execs as f64 / secs,
        execs - oks,
        corpus.len(),
        LARGEST.load(Ordering::Relaxed) >> 20
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fuzz_scene() {
    fuzz(Kind::Scene);
}

#[test]
fn fuzz_gltf() {
    fuzz(Kind::Gltf);
}

#[test]
fn fuzz_png() {
    fuzz(Kind::Png);
}

#[test]
fn fuzz_jpeg() {
    fuzz(Kind::Jpeg);
}

#[test]
fn fuzz_exr() {
    fuzz(Kind::Exr);
}

#[test]
fn fuzz_hdr() {
    fuzz(Kind::Hdr);
}

#[test]
fn fuzz_ktx() {
    fuzz(Kind::Ktx);
}

#[test]
fn fuzz_suite() {
    fuzz(Kind::Suite);
}

#[test]
fn fuzz_set() {
    fuzz(Kind::Set);
}

#[test]
fn fuzz_merge() {
    fuzz(Kind::Merge);
}

#[test]
fn fuzz_baseline() {
    fuzz(Kind::Baseline);
}

/// Writes the seed corpus (run once with `--ignored`; the files are committed).
#[test]
#[ignore]
fn write_seed_corpus() {
    use specula::image_io::{self, Rgba32f, Rgba8};
    let ramp = |w: u32, h: u32| Rgba32f {
        width: w,
        height: h,
        pixels: (0..w * h)
            .map(|i| {
                let t = i as f32 / (w * h) as f32;
                [t, 1.0 - t, t * 4.0, 1.0]
            })
            .collect(),
    };
    for k in [
        Kind::Png,
        Kind::Jpeg,
        Kind::Exr,
        Kind::Hdr,
        Kind::Gltf,
        Kind::Scene,
    ] {
        std::fs::create_dir_all(corpus_dir(k)).unwrap();
    }
    let png = corpus_dir(Kind::Png);
    image_io::save_png8(
        &png.join("rgba-4x4.png"),
        &Rgba8 {
            width: 4,
            height: 4,
            pixels: (0..16u8).map(|i| [i * 16, 255 - i, i, 200]).collect(),
        },
    )
    .unwrap();
    let grey: Vec<u8> = (0..64u16).flat_map(|v| (v * 1000).to_be_bytes()).collect();
    image::save_buffer(
        png.join("grey16-8x8.png"),
        &grey,
        8,
        8,
        image::ColorType::L16,
    )
    .unwrap();
    image::save_buffer(
        corpus_dir(Kind::Jpeg).join("rgb-8x8.jpg"),
        &[90u8, 160, 30].repeat(64),
        8,
        8,
        image::ColorType::Rgb8,
    )
    .unwrap();
    image_io::save_exr(&corpus_dir(Kind::Exr).join("ramp-5x3.exr"), &ramp(5, 3)).unwrap();
    {
        use exr::prelude::*;
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
            "Y",
            FlatSamples::F16((0..24).map(|i| f16::from_f32(i as f32)).collect()),
        )]));
        let encoding = Encoding {
            compression: Compression::RLE,
            blocks: Blocks::Tiles(Vec2(4, 4)),
            line_order: LineOrder::Increasing,
        };
        Image::from_encoded_channels((6, 4), encoding, channels)
            .write()
            .to_file(corpus_dir(Kind::Exr).join("y-tiled-6x4.exr"))
            .unwrap();
    }
    let rgb: Vec<image::Rgb<f32>> = (0..12).map(|i| image::Rgb([i as f32, 2.0, 0.5])).collect();
    image::codecs::hdr::HdrEncoder::new(
        std::fs::File::create(corpus_dir(Kind::Hdr).join("4x3.hdr")).unwrap(),
    )
    .encode(&rgb, 4, 3)
    .unwrap();
}
