//! The suite file (docs/SUITE-FORMAT.md): cases, overrides, expectations keyed by device.

use crate::metrics::{parse_percentile, Crop, Limits, PixelLimit};
use crate::InputError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SuiteToml {
    #[serde(default)]
    suite: MetaToml,
    #[serde(default)]
    defaults: LimitsFlat,
    #[serde(default, rename = "case")]
    cases: Vec<Spanned<CaseToml>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct MetaToml {
    name: Option<String>,
    golden_dir: Option<String>,
    default_device: Option<Spanned<String>>,
    reruns: Option<Spanned<i64>>,
    timeout: Option<Spanned<f64>>,
    data_dir: Option<String>,
    #[serde(default)]
    known_failures: BTreeMap<String, Spanned<String>>,
    require: Option<Spanned<RequireToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RequireToml {
    driver: Option<Spanned<String>>,
    version: Option<Spanned<String>>,
}

/// `golden = "a.png"` or `golden = ["a.png", "b.png"]` (several accepted references).
#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum GoldenToml {
    One(String),
    Many(Vec<String>),
}

/// One ignored rectangle: `{ x = 0, y = 0, w = 16, h = 16 }`, in pixels.
#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct RectToml {
    x: i64,
    y: i64,
    w: i64,
    h: i64,
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum PixelsToml {
    Count(i64),
    Text(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExpectToml {
    golden: Option<Spanned<GoldenToml>>,
    ignore: Option<Spanned<Vec<RectToml>>>,
    hash: Option<Spanned<String>>,
    skip: Option<String>,
    max_mean_flip: Option<Spanned<f64>>,
    percentile: Option<Spanned<String>>,
    max_pixels: Option<Spanned<PixelsToml>>,
    delta: Option<Spanned<f64>>,
}

/// The limit keys.
#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
struct LimitsFlat {
    max_mean_flip: Option<Spanned<f64>>,
    percentile: Option<Spanned<String>>,
    max_pixels: Option<Spanned<PixelsToml>>,
    delta: Option<Spanned<f64>>,
    ignore: Option<Spanned<Vec<RectToml>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseToml {
    name: Spanned<String>,
    scene: Spanned<String>,
    #[serde(default)]
    set: Vec<Spanned<String>>,
    #[serde(default)]
    data: Vec<String>,
    golden: Option<Spanned<GoldenToml>>,
    ignore: Option<Spanned<Vec<RectToml>>>,
    hash: Option<Spanned<String>>,
    max_mean_flip: Option<Spanned<f64>>,
    percentile: Option<Spanned<String>>,
    max_pixels: Option<Spanned<PixelsToml>>,
    delta: Option<Spanned<f64>>,
    #[serde(default)]
    expect: BTreeMap<String, Spanned<ExpectToml>>,
}

/// What a case expects on a device.
#[derive(Clone, Debug, PartialEq)]
pub enum Expect {
    /// Compare with these golden images (passing when any is within the limits; the first
    /// is the one `--bless` replaces), the pixels in `ignore` counting for nothing.
    Golden {
        paths: Vec<PathBuf>,
        limits: Limits,
        ignore: Vec<Crop>,
    },
    /// The 8-bit output hashes to exactly this (`fnv1a64:` and 16 hex digits).
    Hash(String),
    /// Explicitly skipped on this device, with the reason.
    Skip(String),
}

/// One expectation entry: the pattern it is keyed by (`default` for the default entry).
#[derive(Clone, Debug)]
pub struct Entry {
    pub pattern: String,
    pub expect: Expect,
}

#[derive(Clone, Debug)]
pub struct Case {
    pub name: String,
    pub scene: PathBuf,
    pub set: Vec<String>,
    /// Files under the data directory the case needs (skipped, saying so, without them).
    pub data: Vec<String>,
    /// Device entries in lookup order (most literal characters first), then the default.
    pub entries: Vec<Entry>,
}

#[derive(Clone, Debug)]
pub struct Suite {
    pub path: PathBuf,
    pub name: String,
    pub golden_dir: PathBuf,
    pub default_device: Option<String>,
    pub reruns: u32,
    pub timeout_s: f64,
    pub data_dir: PathBuf,
    /// Device pattern -> known-failures file.
    pub known_failures: Vec<(String, PathBuf)>,
    /// `[suite] require`: the driver (and version) the suite's goldens were made on.
    pub require: Option<Require>,
    pub cases: Vec<Case>,
}

/// `[suite] require = { driver = "llvmpipe", version = ">= 22.3" }`: the driver the suite
/// must run on, and the range of its version.
#[derive(Clone, Debug, PartialEq)]
pub struct Require {
    /// A pattern (as the device entries': `*`, `?`, case-insensitive) on the driver's name
    /// (its first word, `llvmpipe`), the whole driver string or the device name.
    pub driver: Option<String>,
    /// Every comparison must hold (`">= 22.3, < 23"`).
    pub version: Vec<(VersionOp, Vec<u64>)>,
    /// The text as written, for messages.
    pub version_text: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VersionOp {
    Ge,
    Gt,
    Le,
    Lt,
    Eq,
}

impl VersionOp {
    fn holds(self, o: std::cmp::Ordering) -> bool {
        use std::cmp::Ordering::*;
        match self {
            VersionOp::Ge => o != Less,
            VersionOp::Gt => o == Greater,
            VersionOp::Le => o != Greater,
            VersionOp::Lt => o == Less,
            VersionOp::Eq => o == Equal,
        }
    }
}

/// Versions compared component by component, a missing component as 0 (22.3 = 22.3.0).
fn compare_versions(a: &[u64], b: &[u64]) -> std::cmp::Ordering {
    let n = a.len().max(b.len());
    (0..n)
        .map(|i| {
            a.get(i)
                .copied()
                .unwrap_or(0)
                .cmp(&b.get(i).copied().unwrap_or(0))
        })
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// `22.3.6` -> [22, 3, 6]; None unless dot-separated numbers (at most 4, each < 2^32).
fn parse_version_number(s: &str) -> Option<Vec<u64>> {
    let v: Vec<u64> = s
        .split('.')
        .map(|p| {
            (!p.is_empty() && p.len() <= 9 && p.chars().all(|c| c.is_ascii_digit()))
                .then(|| p.parse().ok())
                .flatten()
        })
        .collect::<Option<_>>()?;
    (!v.is_empty() && v.len() <= 4).then_some(v)
}

/// A version requirement: comparisons separated by commas, each `>=`, `>`, `<=`, `<`, `=`
/// (or `==`; none is `=`) and a version of dot-separated numbers.
pub fn parse_version_req(s: &str) -> Result<Vec<(VersionOp, Vec<u64>)>, String> {
    let mut out = Vec::new();
    for part in s.split(',') {
        let p = part.trim();
        let (op, rest) = [
            (">=", VersionOp::Ge),
            ("<=", VersionOp::Le),
            ("==", VersionOp::Eq),
            (">", VersionOp::Gt),
            ("<", VersionOp::Lt),
            ("=", VersionOp::Eq),
        ]
        .iter()
        .find_map(|(t, op)| p.strip_prefix(t).map(|r| (*op, r)))
        .unwrap_or((VersionOp::Eq, p));
        let v = parse_version_number(rest.trim()).ok_or_else(|| {
            format!(
                "{s:?}: expected comparisons such as \">= 22.3\" or \">= 22.3, < 23\" (numbers separated by dots)"
            )
        })?;
        out.push((op, v));
    }
    Ok(out)
}

/// The driver's version from its string (`llvmpipe Mesa 22.3.6 (LLVM 15.0.6)`): the number
/// after `Mesa` where there is one (lavapipe's `driverVersion` is 0.0.1, the Mesa version
/// is in the driver info), else the first dotted number in the string (`535.104.05`).
pub fn driver_version(driver: &str) -> Option<Vec<u64>> {
    let words: Vec<&str> = driver
        .split(|c: char| c.is_whitespace() || "(),;".contains(c))
        .filter(|w| !w.is_empty())
        .collect();
    let number = |w: &str| {
        let w = w.trim_start_matches(['v', 'V']);
        // "22.3.6-1ubuntu1", "23.0.0-devel": the leading numbers.
        let end = w
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(w.len());
        parse_version_number(w[..end].trim_end_matches('.'))
    };
    if let Some(i) = words.iter().position(|w| w.eq_ignore_ascii_case("mesa")) {
        if let Some(v) = words.get(i + 1).and_then(|w| number(w)) {
            return Some(v);
        }
    }
    words
        .iter()
        .find_map(|w| number(w).filter(|v| v.len() >= 2))
}

pub fn version_text(v: &[u64]) -> String {
    v.iter().map(u64::to_string).collect::<Vec<_>>().join(".")
}

impl Require {
    /// None when `device` with `driver` meets the requirement, else why not.
    pub fn unmet(&self, device: &str, driver: &str) -> Option<String> {
        if let Some(want) = &self.driver {
            let name = driver.split_whitespace().next().unwrap_or("");
            if !(glob(want, name) || device_matches(want, device, driver)) {
                return Some(format!("the driver is {driver:?}, not {want:?}"));
            }
        }
        if let Some(text) = &self.version_text {
            let Some(have) = driver_version(driver) else {
                return Some(format!(
                    "the driver {driver:?} says no version to compare with {text:?}"
                ));
            };
            if !self
                .version
                .iter()
                .all(|(op, v)| op.holds(compare_versions(&have, v)))
            {
                return Some(format!(
                    "the driver {driver:?} is version {}, not {text:?}",
                    version_text(&have)
                ));
            }
        }
        None
    }
}

/// The largest suite file read (16 MiB); a larger one is refused before it is read.
pub const MAX_SUITE_BYTES: u64 = 16 << 20;
/// The largest known-failures file read (1 MiB: a case name a line).
pub const MAX_KNOWN_FAILURES_BYTES: u64 = 1 << 20;
/// The longest case name, in characters: it names files (`<name>-actual.png`, the default
/// golden `<name>.png`), and a file name has at most 255 bytes.
pub const MAX_CASE_NAME: usize = 200;
/// The most accepted references of one expectation, and ignored rectangles.
pub const MAX_GOLDENS: usize = 16;
pub const MAX_IGNORE: usize = 256;
/// The most reruns of a failing case (`[suite] reruns`, `--reruns`).
pub const MAX_RERUNS: u32 = 100;
/// The longest a case may run, in seconds (`[suite] timeout`): one day.
pub const MAX_TIMEOUT_S: f64 = 86_400.0;

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(&self, offset: usize, key: &str, msg: impl std::fmt::Display) -> InputError {
        let (l, c) = line_col(self.text, offset);
        InputError(format!("{}:{l}:{c}: {key}: {msg}", self.path.display()))
    }

    fn limits(&self, l: &LimitsFlat, base: &Limits, key: &str) -> Result<Limits, InputError> {
        let mut out = *base;
        if let Some(m) = &l.max_mean_flip {
            if m.get_ref().is_nan() || *m.get_ref() < 0.0 {
                return Err(self.err(
                    m.span().start,
                    &format!("{key}max_mean_flip"),
                    "must be >= 0",
                ));
            }
            out.max_mean_flip = Some(*m.get_ref());
        }
        if let Some(p) = &l.percentile {
            out.percentile = Some(
                parse_percentile(p.get_ref())
                    .map_err(|e| self.err(p.span().start, &format!("{key}percentile"), e))?,
            );
        }
        if let Some(p) = &l.max_pixels {
            let k = format!("{key}max_pixels");
            out.max_pixels = Some(match p.get_ref() {
                PixelsToml::Count(n) if *n >= 0 => PixelLimit::Count(*n as u64),
                PixelsToml::Count(n) => {
                    return Err(self.err(p.span().start, &k, format!("must be >= 0, got {n}")))
                }
                PixelsToml::Text(s) => s.parse().map_err(|e| self.err(p.span().start, &k, e))?,
            });
        }
        if let Some(d) = &l.delta {
            if !(0.0..1.0).contains(d.get_ref()) {
                return Err(self.err(d.span().start, &format!("{key}delta"), "must be in [0, 1)"));
            }
            out.delta = Some(*d.get_ref());
        }
        Ok(out)
    }
}

impl Ctx<'_> {
    /// An `ignore` list: rectangles of non-negative integers, w and h at least 1.
    fn ignore(
        &self,
        l: &Option<Spanned<Vec<RectToml>>>,
        base: &[Crop],
        key: &str,
    ) -> Result<Vec<Crop>, InputError> {
        let Some(l) = l else {
            return Ok(base.to_vec());
        };
        if l.get_ref().len() > MAX_IGNORE {
            return Err(self.err(
                l.span().start,
                &format!("{key}ignore"),
                format!("at most {MAX_IGNORE} rectangles, got {}", l.get_ref().len()),
            ));
        }
        l.get_ref()
            .iter()
            .enumerate()
            .map(|(j, r)| {
                let u = |v: i64, min: i64| u32::try_from(v).ok().filter(|&v| i64::from(v) >= min);
                match (u(r.x, 0), u(r.y, 0), u(r.w, 1), u(r.h, 1)) {
                    (Some(x), Some(y), Some(width), Some(height)) => Ok(Crop {
                        x,
                        y,
                        width,
                        height,
                    }),
                    _ => Err(self.err(
                        l.span().start,
                        &format!("{key}ignore[{j}]"),
                        format!(
                            "x = {}, y = {}, w = {}, h = {}: x and y from 0, w and h from 1 (pixels)",
                            r.x, r.y, r.w, r.h
                        ),
                    )),
                }
            })
            .collect()
    }
}

fn check_hash(ctx: &Ctx, h: &Spanned<String>, key: &str) -> Result<String, InputError> {
    let s = h.get_ref().to_ascii_lowercase();
    let ok = s
        .strip_prefix("fnv1a64:")
        .is_some_and(|x| x.len() == 16 && x.chars().all(|c| c.is_ascii_hexdigit()));
    if !ok {
        return Err(ctx.err(
            h.span().start,
            key,
            format!("expected fnv1a64: and 16 hex digits, got {:?}", h.get_ref()),
        ));
    }
    Ok(s)
}

/// How many characters of a pattern are not wildcards: more is more specific.
fn literal_len(p: &str) -> usize {
    p.chars().filter(|c| *c != '*' && *c != '?').count()
}

/// Read and check the suite file. Every problem is one line naming the file, line and key.
pub fn load(path: &Path) -> Result<Suite, InputError> {
    let text =
        crate::image_io::read_input_text(path, MAX_SUITE_BYTES, "suite file").map_err(|e| {
            InputError(format!(
                "{}: cannot read the suite file: {e}",
                path.display()
            ))
        })?;
    parse(&text, path)
}

/// A case's expectations: its per-device entries, then its own keys as the default entry.
fn case_entries(
    ctx: &Ctx,
    c: &CaseToml,
    key: &str,
    name: &str,
    golden_dir: &Path,
    base: &Limits,
    base_ignore: &[Crop],
) -> Result<Vec<Entry>, InputError> {
    let golden_of = |g: &Option<Spanned<GoldenToml>>,
                     k: &str|
     -> Result<Vec<PathBuf>, InputError> {
        let Some(g) = g else {
            return Ok(vec![golden_dir.join(format!("{name}.png"))]);
        };
        let (list, many) = match g.get_ref() {
            GoldenToml::One(p) => (vec![p.clone()], false),
            GoldenToml::Many(v) => (v.clone(), true),
        };
        if list.is_empty() || list.len() > MAX_GOLDENS {
            return Err(ctx.err(
                g.span().start,
                k,
                format!("give 1 to {MAX_GOLDENS} goldens, got {}", list.len()),
            ));
        }
        let mut out: Vec<PathBuf> = Vec::new();
        for (j, p) in list.iter().enumerate() {
            let rel = Path::new(p);
            let kj = if many {
                format!("{k}[{j}]")
            } else {
                k.to_string()
            };
            if !confined(rel) {
                return Err(ctx.err(
                    g.span().start,
                    &kj,
                    format!(
                        "{p:?}: a golden is a relative path inside golden_dir (no '..', not absolute)"
                    ),
                ));
            }
            let path = golden_dir.join(rel);
            if out.contains(&path) {
                return Err(ctx.err(g.span().start, &kj, format!("{p:?} is listed twice")));
            }
            out.push(path);
        }
        Ok(out)
    };
    let no_ignore_with_hash = |i: &Option<Spanned<Vec<RectToml>>>, k: &str| match i {
        Some(i) => Err(ctx.err(
            i.span().start,
            &format!("{k}ignore"),
            "a hash is of every pixel: ignore applies to golden comparisons",
        )),
        None => Ok(()),
    };
    let mut entries = Vec::new();
    for (pattern, e) in &c.expect {
        let k = format!("{key}expect.{pattern:?}.");
        let ex = e.get_ref();
        let expect = if let Some(reason) = &ex.skip {
            Expect::Skip(reason.clone())
        } else if let Some(h) = &ex.hash {
            no_ignore_with_hash(&ex.ignore, &k)?;
            Expect::Hash(check_hash(ctx, h, &format!("{k}hash"))?)
        } else {
            Expect::Golden {
                paths: golden_of(&ex.golden, &format!("{k}golden"))?,
                limits: ctx.limits(
                    &LimitsFlat {
                        max_mean_flip: ex.max_mean_flip.clone(),
                        percentile: ex.percentile.clone(),
                        max_pixels: ex.max_pixels.clone(),
                        delta: ex.delta.clone(),
                        ignore: None,
                    },
                    base,
                    &k,
                )?,
                ignore: ctx.ignore(&ex.ignore, base_ignore, &k)?,
            }
        };
        entries.push(Entry {
            pattern: pattern.clone(),
            expect,
        });
    }
    // The case's own keys are its default entry.
    let own = LimitsFlat {
        max_mean_flip: c.max_mean_flip.clone(),
        percentile: c.percentile.clone(),
        max_pixels: c.max_pixels.clone(),
        delta: c.delta.clone(),
        ignore: None,
    };
    let has_own = c.golden.is_some()
        || c.ignore.is_some()
        || c.hash.is_some()
        || own.max_mean_flip.is_some()
        || own.percentile.is_some()
        || own.max_pixels.is_some()
        || own.delta.is_some();
    if has_own && entries.iter().any(|e| e.pattern == "default") {
        return Err(ctx.err(
            c.name.span().start,
            &format!("{key}expect.default"),
            "the case's own golden/hash/limit keys are its default entry: give one or the other",
        ));
    }
    if has_own || c.expect.is_empty() {
        let expect = if let Some(h) = &c.hash {
            no_ignore_with_hash(&c.ignore, key)?;
            Expect::Hash(check_hash(ctx, h, &format!("{key}hash"))?)
        } else {
            Expect::Golden {
                paths: golden_of(&c.golden, &format!("{key}golden"))?,
                limits: ctx.limits(&own, base, key)?,
                ignore: ctx.ignore(&c.ignore, base_ignore, key)?,
            }
        };
        entries.push(Entry {
            pattern: "default".into(),
            expect,
        });
    }
    Ok(entries)
}

/// Whether `rel` stays inside the directory it is joined to: relative, made of plain names
/// (and `.`), with at least one name.
pub fn confined(rel: &Path) -> bool {
    use std::path::Component;
    rel.components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
        && rel.components().any(|c| matches!(c, Component::Normal(_)))
}

pub fn parse(text: &str, path: &Path) -> Result<Suite, InputError> {
    let ctx = Ctx { path, text };
    let raw: SuiteToml = toml::from_str(text).map_err(|e| {
        let at = e.span().map_or(0, |s| s.start);
        let (l, c) = line_col(text, at);
        InputError(format!(
            "{}:{l}:{c}: {}",
            path.display(),
            e.message().replace('\n', " ")
        ))
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let golden_dir = dir.join(raw.suite.golden_dir.as_deref().unwrap_or("golden"));
    let data_dir = crate::config::Config::get()
        .data
        .clone()
        .unwrap_or_else(|| dir.join(raw.suite.data_dir.as_deref().unwrap_or("data")));
    let base = ctx.limits(&raw.defaults, &Limits::default(), "defaults.")?;
    let base_ignore = ctx.ignore(&raw.defaults.ignore, &[], "defaults.")?;
    let base = if base == Limits::default() {
        Limits {
            max_mean_flip: Some(0.02),
            ..base
        }
    } else {
        base
    };
    let reruns = match &raw.suite.reruns {
        None => 1,
        Some(r) => match u32::try_from(*r.get_ref()) {
            Ok(n) if n <= MAX_RERUNS => n,
            _ => {
                return Err(ctx.err(
                    r.span().start,
                    "suite.reruns",
                    format!("must be 0 to {MAX_RERUNS}, got {}", r.get_ref()),
                ))
            }
        },
    };
    let timeout_s = match &raw.suite.timeout {
        None => 600.0,
        Some(t) => {
            let v = *t.get_ref();
            if !(v.is_finite() && v > 0.0 && v <= MAX_TIMEOUT_S) {
                return Err(ctx.err(
                    t.span().start,
                    "suite.timeout",
                    format!(
                        "must be a number of seconds over 0 and at most {MAX_TIMEOUT_S}, got {v:?}"
                    ),
                ));
            }
            v
        }
    };
    let require = match &raw.suite.require {
        None => None,
        Some(r) => {
            let req = r.get_ref();
            if req.driver.is_none() && req.version.is_none() {
                return Err(ctx.err(
                    r.span().start,
                    "suite.require",
                    "give a driver, a version or both",
                ));
            }
            if let Some(d) = req
                .driver
                .as_ref()
                .filter(|d| d.get_ref().trim().is_empty())
            {
                return Err(ctx.err(d.span().start, "suite.require.driver", "must not be empty"));
            }
            let version = match &req.version {
                None => Vec::new(),
                Some(v) => parse_version_req(v.get_ref())
                    .map_err(|e| ctx.err(v.span().start, "suite.require.version", e))?,
            };
            Some(Require {
                driver: req.driver.as_ref().map(|d| d.get_ref().trim().to_string()),
                version,
                version_text: req.version.as_ref().map(|v| v.get_ref().clone()),
            })
        }
    };
    let mut cases: Vec<Case> = Vec::new();
    // Names seen so far, to their case: one lookup a case (a scan made 200,000 cases quadratic).
    let mut names: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, c) in raw.cases.iter().enumerate() {
        let key = format!("case[{i}].");
        let c = c.get_ref();
        let name = c.name.get_ref().clone();
        if name.chars().count() > MAX_CASE_NAME {
            return Err(ctx.err(
                c.name.span().start,
                &format!("{key}name"),
                format!(
                    "{} characters; at most {MAX_CASE_NAME} (a case's name names its files)",
                    name.chars().count()
                ),
            ));
        }
        if name.is_empty()
            || !name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
        {
            return Err(ctx.err(
                c.name.span().start,
                &format!("{key}name"),
                format!("{name:?}: use letters, digits, '-', '_' and '.'"),
            ));
        }
        if names.insert(name.clone(), i).is_some() {
            return Err(ctx.err(
                c.name.span().start,
                &format!("{key}name"),
                format!("{name:?} is the name of another case"),
            ));
        }
        for s in &c.set {
            if !s.get_ref().contains('=') {
                return Err(ctx.err(
                    s.span().start,
                    &format!("{key}set"),
                    format!("expected key=value, got {:?}", s.get_ref()),
                ));
            }
        }
        let mut entries = case_entries(&ctx, c, &key, &name, &golden_dir, &base, &base_ignore)?;
        // Lookup order: device entries, most specific first (ties by name), then default.
        entries.sort_by(|a, b| {
            (a.pattern == "default")
                .cmp(&(b.pattern == "default"))
                .then(literal_len(&b.pattern).cmp(&literal_len(&a.pattern)))
                .then(a.pattern.cmp(&b.pattern))
        });
        cases.push(Case {
            name,
            scene: dir.join(c.scene.get_ref()),
            set: c.set.iter().map(|s| s.get_ref().clone()).collect(),
            data: c.data.clone(),
            entries,
        });
    }
    Ok(Suite {
        path: path.to_path_buf(),
        name: raw.suite.name.unwrap_or_else(|| {
            path.file_stem()
                .map_or("suite".into(), |s| s.to_string_lossy().into_owned())
        }),
        golden_dir,
        default_device: raw.suite.default_device.map(|d| d.into_inner()),
        reruns,
        timeout_s,
        data_dir,
        known_failures: raw
            .suite
            .known_failures
            .into_iter()
            .map(|(p, f)| (p, dir.join(f.get_ref())))
            .collect(),
        require,
        cases,
    })
}

/// A device pattern (`*` any run, `?` one character; case-insensitive) against the device
/// name or the driver name.
pub fn device_matches(pattern: &str, device: &str, driver: &str) -> bool {
    glob(pattern, device) || glob(pattern, driver)
}

pub fn glob(pattern: &str, s: &str) -> bool {
    let p: Vec<char> = pattern.to_lowercase().chars().collect();
    let s: Vec<char> = s.to_lowercase().chars().collect();
    // Iterative wildcard match with backtracking to the last '*'.
    let (mut i, mut j, mut star, mut mark) = (0, 0, None, 0);
    while j < s.len() {
        if i < p.len() && (p[i] == '?' || p[i] == s[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some(i);
            mark = j;
            i += 1;
        } else if let Some(st) = star {
            i = st + 1;
            mark += 1;
            j = mark;
        } else {
            return false;
        }
    }
    p[i..].iter().all(|c| *c == '*')
}

/// A file-name form of a device name: lower case, runs of other characters as '-'.
pub fn device_slug(device: &str) -> String {
    let mut s = String::new();
    for c in device.to_lowercase().chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c);
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    s.trim_matches('-').to_string()
}

/// What a case expects on this device, and which entry said so; `None` when no entry applies.
///
/// Order: the first device entry whose pattern matches; then, when the suite has a
/// `default_device` that this device does not match, a golden of this device's own under
/// `golden_dir/<device-slug>/` (what `--bless` writes there), if it exists; then the default.
pub fn resolve(suite: &Suite, case: &Case, device: &str, driver: &str) -> Option<(String, Expect)> {
    for e in &case.entries {
        if e.pattern != "default" && device_matches(&e.pattern, device, driver) {
            return Some((e.pattern.clone(), e.expect.clone()));
        }
    }
    let default = case.entries.iter().find(|e| e.pattern == "default")?;
    if let Expect::Golden { limits, ignore, .. } = &default.expect {
        if let Some(own) = device_golden(suite, &default.expect, device, driver) {
            if own.exists() {
                return Some((
                    format!("{} (own golden)", device_slug(device)),
                    Expect::Golden {
                        paths: vec![own],
                        limits: *limits,
                        ignore: ignore.clone(),
                    },
                ));
            }
        }
    }
    Some(("default".into(), default.expect.clone()))
}

/// Where this device's own copy of a default golden (its first) lives, when the device is
/// not the suite's default device (None when it is, or when the suite names none).
pub fn device_golden(
    suite: &Suite,
    expect: &Expect,
    device: &str,
    driver: &str,
) -> Option<PathBuf> {
    let d = suite.default_device.as_ref()?;
    if device_matches(d, device, driver) {
        return None;
    }
    let Expect::Golden { paths, .. } = expect else {
        return None;
    };
    let rel = paths.first()?.strip_prefix(&suite.golden_dir).ok()?;
    Some(suite.golden_dir.join(device_slug(device)).join(rel))
}

/// The known failures for this device: case names, one a line (`#` comments).
pub fn known_failures(
    suite: &Suite,
    device: &str,
    driver: &str,
) -> Result<Vec<String>, InputError> {
    let mut out = Vec::new();
    for (pattern, file) in &suite.known_failures {
        if !device_matches(pattern, device, driver) {
            continue;
        }
        let text =
            crate::image_io::read_input_text(file, MAX_KNOWN_FAILURES_BYTES, "known-failures file")
                .map_err(|e| {
                    InputError(format!(
                        "{}: suite.known_failures.{pattern:?}: cannot read {}: {e}",
                        suite.path.display(),
                        file.display()
                    ))
                })?;
        for (n, line) in text.lines().enumerate() {
            let name = line.split('#').next().unwrap_or("").trim();
            if name.is_empty() {
                continue;
            }
            if !suite.cases.iter().any(|c| c.name == name) {
                return Err(InputError(format!(
                    "{}:{}: {name:?} is not a case of {}",
                    file.display(),
                    n + 1,
                    suite.path.display()
                )));
            }
            out.push(name.to_string());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_ok(s: &str) -> Suite {
        parse(s, Path::new("/s/suite.toml")).unwrap_or_else(|e| panic!("{e}"))
    }
    fn parse_err(s: &str) -> String {
        parse(s, Path::new("/s/suite.toml")).unwrap_err().0
    }

    #[test]
    fn globs() {
        assert!(glob("llvmpipe*", "llvmpipe (LLVM 15.0.6, 256 bits)"));
        assert!(glob("*LLVM*", "llvmpipe (LLVM 15.0.6, 256 bits)"));
        assert!(!glob("radv*", "llvmpipe"));
        assert!(glob("a?c", "ABC"));
        assert!(!glob("a?c", "ac"));
        assert!(glob("*", ""));
        assert!(glob("*a*b", "xxaxxb"));
        assert!(!glob("*a*b", "xxaxxbc"));
        assert!(device_matches("llvmpipe*", "NVIDIA", "llvmpipe"));
        assert_eq!(
            device_slug("llvmpipe (LLVM 15.0.6, 256 bits)"),
            "llvmpipe-llvm-15-0-6-256-bits"
        );
    }

    #[test]
    fn lookup_order_device_then_default_then_nothing() {
        let s = parse_ok(
            r#"
[defaults]
max_mean_flip = 0.01
[[case]]
name = "a"
scene = "a.toml"
set = ["output.width=64"]
percentile = "99:0.1"
[case.expect."llvmpipe*"]
golden = "lp/a.png"
max_pixels = "0.5%"
[case.expect."*pipe*"]
hash = "fnv1a64:0123456789ABCDEF"
[[case]]
name = "b"
scene = "b.toml"
[case.expect."radv*"]
max_pixels = 30
"#,
        );
        let a = &s.cases[0];
        assert_eq!(a.scene, Path::new("/s/a.toml"));
        let (k, e) = resolve(&s, a, "llvmpipe (LLVM 15)", "llvmpipe").unwrap();
        assert_eq!(k, "llvmpipe*");
        assert_eq!(
            e,
            Expect::Golden {
                paths: vec!["/s/golden/lp/a.png".into()],
                limits: Limits {
                    max_mean_flip: Some(0.01),
                    percentile: None,
                    max_pixels: Some(PixelLimit::Fraction(0.005)),
                    delta: None
                },
                ignore: vec![],
            }
        );
        let (k, e) = resolve(&s, a, "softpipe", "x").unwrap();
        assert_eq!(
            (k.as_str(), e),
            ("*pipe*", Expect::Hash("fnv1a64:0123456789abcdef".into()))
        );
        let (k, e) = resolve(&s, a, "NVIDIA RTX", "nvidia").unwrap();
        assert_eq!(k, "default");
        assert_eq!(
            e,
            Expect::Golden {
                paths: vec!["/s/golden/a.png".into()],
                limits: Limits {
                    max_mean_flip: Some(0.01),
                    percentile: Some((99.0, 0.1)),
                    ..Limits::default()
                },
                ignore: vec![],
            }
        );
        // b has an entry for radv only: no expectation elsewhere.
        assert!(resolve(&s, &s.cases[1], "llvmpipe", "llvmpipe").is_none());
        assert!(resolve(&s, &s.cases[1], "AMD RADV", "radv").is_some());
    }

    #[test]
    fn a_bare_case_expects_its_named_golden_at_mean_flip_0_02() {
        let s = parse_ok("[[case]]\nname = \"x\"\nscene = \"x.toml\"\n");
        let (k, e) = resolve(&s, &s.cases[0], "d", "d").unwrap();
        assert_eq!(k, "default");
        assert_eq!(
            e,
            Expect::Golden {
                paths: vec!["/s/golden/x.png".into()],
                limits: Limits {
                    max_mean_flip: Some(0.02),
                    ..Limits::default()
                },
                ignore: vec![],
            }
        );
        assert_eq!(s.reruns, 1);
    }

    #[test]
    fn errors_name_file_line_and_key() {
        let e = parse_err("[[case]]\nname = \"x\"\nscen = \"x.toml\"\n");
        assert!(e.starts_with("/s/suite.toml:3:1: "), "{e}");
        assert!(e.contains("scen"), "{e}");
        let e = parse_err("[[case]]\nname = \"x\"\nscene = \"x.toml\"\npercentile = \"99\"\n");
        assert!(
            e.starts_with("/s/suite.toml:4:14: case[0].percentile: expected P:T"),
            "{e}"
        );
        let e = parse_err(
            "[[case]]\nname = \"x\"\nscene = \"x\"\n[[case]]\nname = \"x\"\nscene = \"y\"\n",
        );
        assert!(e.starts_with("/s/suite.toml:5:8: case[1].name:"), "{e}");
        let e = parse_err("[[case]]\nname = \"x\"\nscene = \"x\"\nset = [\"output.width\"]\n");
        assert!(e.contains(":4:8: case[0].set: expected key=value"), "{e}");
        let e = parse_err(
            "[[case]]\nname = \"x\"\nscene = \"x\"\n[case.expect.\"lp*\"]\nhash = \"abc\"\n",
        );
        assert!(
            e.contains(":5:8: case[0].expect.\"lp*\".hash: expected fnv1a64:"),
            "{e}"
        );
        let e = parse_err("[[case]]\nname = \"x\"\nscene = \"x\"\nmax_pixels = -4\n");
        assert!(e.contains(":4:14: case[0].max_pixels: must be >= 0"), "{e}");
        let e = parse_err("[suite]\nreruns = \"two\"\n");
        assert!(e.starts_with("/s/suite.toml:2:10: "), "{e}");
        let e = parse_err("[[case]]\nname = \"x\"\n");
        assert!(e.contains("scene"), "{e}");
    }
    #[test]
    fn driver_versions_and_requirements() {
        let lp = "llvmpipe Mesa 22.3.6 (LLVM 15.0.6)";
        assert_eq!(driver_version(lp), Some(vec![22, 3, 6]));
        assert_eq!(driver_version("NVIDIA 535.104.05"), Some(vec![535, 104, 5]));
        assert_eq!(
            driver_version("radv Mesa 23.1.0-devel (git-1234)"),
            Some(vec![23, 1, 0])
        );
        assert_eq!(driver_version("llvmpipe"), None);
        let req = |d: Option<&str>, v: Option<&str>| Require {
            driver: d.map(String::from),
            version: v.map_or(Vec::new(), |v| parse_version_req(v).unwrap()),
            version_text: v.map(String::from),
        };
        let dev = "llvmpipe (LLVM 15.0.6, 256 bits)";
        assert_eq!(req(Some("llvmpipe"), Some(">= 22.3")).unmet(dev, lp), None);
        assert_eq!(req(Some("LLVMPIPE"), Some("= 22.3.6")).unmet(dev, lp), None);
        assert_eq!(req(None, Some(">= 22.3, < 23")).unmet(dev, lp), None);
        assert_eq!(req(None, Some("22.3.6")).unmet(dev, lp), None);
        assert_eq!(req(Some("*pipe"), None).unmet(dev, lp), None);
        let e = req(Some("radv"), None).unmet(dev, lp).unwrap();
        assert!(e.contains("not \"radv\""), "{e}");
        let e = req(None, Some("> 22.3.6")).unmet(dev, lp).unwrap();
        assert!(e.contains("version 22.3.6"), "{e}");
        assert!(req(None, Some("< 22.3")).unmet(dev, lp).is_some());
        assert!(req(None, Some(">= 23")).unmet(dev, lp).is_some());
        assert!(req(None, Some("= 22.3")).unmet(dev, lp).is_some());
        assert!(req(None, Some(">= 1")).unmet(dev, "llvmpipe").is_some());
        for bad in ["", ">=", "~> 22", "22.x", ">= 22,", "1.2.3.4.5"] {
            assert!(parse_version_req(bad).is_err(), "{bad}");
        }
        let s = parse_ok("[suite]\nrequire = { driver = \"llvmpipe\", version = \">= 22.3\" }\n");
        assert_eq!(
            s.require.unwrap().version,
            vec![(VersionOp::Ge, vec![22, 3])]
        );
        let e = parse_err("[suite]\nrequire = { version = \"new\" }\n");
        assert!(
            e.starts_with("/s/suite.toml:2:23: suite.require.version:"),
            "{e}"
        );
        let e = parse_err("[suite]\nrequire = { drive = \"x\" }\n");
        assert!(e.contains("drive"), "{e}");
        let e = parse_err("[suite]\nrequire = {}\n");
        assert!(e.contains("suite.require:"), "{e}");
    }

    #[test]
    fn several_goldens_ignore_regions_and_long_names() {
        let s = parse_ok(
            r#"
[defaults]
ignore = [{ x = 0, y = 0, w = 4, h = 2 }]
[[case]]
name = "a"
scene = "a.toml"
golden = ["a.png", "alt/a-radv.png"]
[[case]]
name = "b"
scene = "b.toml"
ignore = [{ x = 1, y = 2, w = 3, h = 4 }, { x = 0, y = 0, w = 1, h = 1 }]
[case.expect."lp*"]
golden = "lp/b.png"
"#,
        );
        let Expect::Golden { paths, ignore, .. } = &s.cases[0].entries[0].expect else {
            panic!()
        };
        assert_eq!(
            paths,
            &[
                PathBuf::from("/s/golden/a.png"),
                "/s/golden/alt/a-radv.png".into()
            ]
        );
        let border = Crop {
            x: 0,
            y: 0,
            width: 4,
            height: 2,
        };
        assert_eq!(ignore, &[border]);
        // A device entry starts from [defaults]; the case's own ignore is its default entry's.
        let Expect::Golden { ignore, .. } = &s.cases[1].entries[0].expect else {
            panic!()
        };
        assert_eq!(ignore, &[border]);
        let Expect::Golden { ignore, .. } = &s.cases[1].entries[1].expect else {
            panic!()
        };
        assert_eq!(
            ignore,
            &[
                Crop {
                    x: 1,
                    y: 2,
                    width: 3,
                    height: 4
                },
                Crop {
                    x: 0,
                    y: 0,
                    width: 1,
                    height: 1
                }
            ]
        );
        let case = |extra: &str| format!("[[case]]\nname = \"x\"\nscene = \"x\"\n{extra}\n");
        for (extra, want) in [
            ("golden = []", "case[0].golden: give 1 to 16 goldens"),
            (
                "golden = [\"a.png\", \"../b.png\"]",
                "case[0].golden[1]: \"../b.png\"",
            ),
            (
                "golden = [\"a.png\", \"a.png\"]",
                "case[0].golden[1]: \"a.png\" is listed twice",
            ),
            ("golden = \"/abs.png\"", "case[0].golden: \"/abs.png\""),
            (
                "ignore = [{ x = -1, y = 0, w = 1, h = 1 }]",
                "case[0].ignore[0]: x = -1",
            ),
            (
                "ignore = [{ x = 0, y = 0, w = 1, h = 1 }, { x = 0, y = 0, w = 0, h = 1 }]",
                "case[0].ignore[1]:",
            ),
            ("ignore = [{ x = 0, y = 0, w = 1 }]", "missing field `h`"),
            (
                "hash = \"fnv1a64:0123456789abcdef\"\nignore = [{ x = 0, y = 0, w = 1, h = 1 }]",
                "case[0].ignore: a hash",
            ),
        ] {
            let e = parse_err(&case(extra));
            assert!(e.contains(want), "{extra}: {e}");
        }
        let long = "n".repeat(MAX_CASE_NAME + 1);
        let e = parse_err(&format!("[[case]]\nname = \"{long}\"\nscene = \"x\"\n"));
        assert!(
            e.starts_with("/s/suite.toml:2:8: case[0].name: 201 characters"),
            "{e}"
        );
        let e = parse_err("[[case]]\nname = \"a\\u0007b\"\nscene = \"x\"\n");
        assert!(e.contains("case[0].name"), "{e}");
        parse_ok(&format!(
            "[[case]]\nname = \"{}\"\nscene = \"x\"\n",
            "n".repeat(MAX_CASE_NAME)
        ));
    }

    /// The manual's example suite is a suite, every key of it accepted.
    #[test]
    fn the_documented_suite_parses() {
        let page = include_str!("../../docs/SUITE-FORMAT.md");
        let start = page.find("```toml\n").expect("a toml block") + 8;
        let block = &page[start..start + page[start..].find("```").unwrap()];
        let s = parse_ok(block);
        assert!(s.require.is_some());
        let c = &s.cases[0];
        let lp = c.entries.iter().find(|e| e.pattern == "llvmpipe*").unwrap();
        assert!(matches!(&lp.expect, Expect::Golden { paths, .. } if paths.len() == 2));
        let d = c.entries.iter().find(|e| e.pattern == "default").unwrap();
        assert!(matches!(&d.expect, Expect::Golden { ignore, .. } if ignore.len() == 1));
    }

    #[test]
    fn another_device_prefers_its_own_copy_of_a_default_golden() {
        let dir = std::env::temp_dir().join(format!("specula-suite-own-{}", std::process::id()));
        let suite_path = dir.join("suite.toml");
        let text =
            "[suite]\ndefault_device = \"llvmpipe*\"\n[[case]]\nname = \"x\"\nscene = \"x.toml\"\n";
        let s = parse(text, &suite_path).unwrap();
        let c = &s.cases[0];
        let own = dir.join("golden/amd-radv-navi/x.png");
        // The default device, or no own copy yet: the default golden.
        assert_eq!(
            resolve(&s, c, "llvmpipe (LLVM 15)", "llvmpipe").unwrap().0,
            "default"
        );
        assert_eq!(
            resolve(&s, c, "AMD RADV NAVI", "radv").unwrap().0,
            "default"
        );
        assert_eq!(
            device_golden(&s, &c.entries[0].expect, "AMD RADV NAVI", "radv"),
            Some(own.clone())
        );
        assert_eq!(
            device_golden(&s, &c.entries[0].expect, "llvmpipe", "llvmpipe"),
            None
        );
        std::fs::create_dir_all(own.parent().unwrap()).unwrap();
        std::fs::write(&own, b"png").unwrap();
        let (k, e) = resolve(&s, c, "AMD RADV NAVI", "radv").unwrap();
        assert_eq!(k, "amd-radv-navi (own golden)");
        assert!(matches!(e, Expect::Golden { paths, .. } if paths == [own.clone()]));
        assert_eq!(
            resolve(&s, c, "llvmpipe (LLVM 15)", "llvmpipe").unwrap().0,
            "default"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
