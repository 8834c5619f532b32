//! The layers of docs/architecture.md ("Layers") hold in the code (no GPU, no file outside
//! the repository): every `crate::`, `super::` and `self::` path in `src/` names a module in
//! the importing file's own layer or one below it, the modules of one layer do not import
//! each other in a circle, and the files of one directory module (src/scene/*, src/bench/*,
//! ...) do not either.
//!
//! The source is read as text: comments, strings and character literals are blanked first,
//! then each path is followed (groups such as `crate::{a, b::{c, d}}` included). A path into
//! a module is charged to the unit that holds it ([`LAYERS`]: a top-level module, or a
//! sub-module named on its own such as `provenance::record`), a path through a directory
//! module's `mod.rs` to the file its `pub use` takes the item from.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, top first. A unit may import its own layer's units (without a circle) and
/// any layer below; `crate` is the library root (`InputError`, `SHOWCASE`), `shaders` the
/// SPIR-V build.rs generates. Keep in step with docs/architecture.md.
const LAYERS: &[(&str, &[&str])] = &[
    ("commands", &["main", "cli", "view", "bench", "check"]),
    ("render", &["render"]),
    ("frame", &["frame"]),
    ("passes", &["passes"]),
    ("nodes", &["node", "gpu_scene", "features", "visibility"]),
    (
        "assets",
        &[
            "assets",
            "envmap",
            "provenance",
            "mirror",
            "shading",
            "accum",
            "sampling",
            "camera",
            "texels",
        ],
    ),
    ("scene", &["scene"]),
    (
        "readers",
        &[
            "metrics",
            "exr_levels",
            "image_io",
            "ktx",
            "provenance::record",
            "budget",
            "tev",
        ],
    ),
    ("graph", &["graph"]),
    ("vk", &["vk"]),
    (
        "leaves",
        &[
            "config",
            "panic_guard",
            "range",
            "footprint",
            "shader_compile",
            "naga_spirv",
            "shaders",
            "crate",
        ],
    ),
];

/// Directory modules whose files are checked for circles among themselves (a file may use
/// its `mod.rs`, and `mod.rs` may use its files: that is the module's own front).
const FILE_LEVEL: &[&str] = &[
    "passes",
    "scene",
    "bench",
    "envmap",
    "cli",
    "check",
    "view",
    "provenance",
];

/// Known violations, each the start of a line [`violations`] writes: none. An entry needs
/// its reason beside it, and one that no longer occurs fails too (take it off).
const KNOWN: &[&str] = &[];

fn root() -> PathBuf {
    match option_env!("CARGO_MANIFEST_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from("."),
    }
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    out
}

/// `src`'s text with comments, string literals and character literals replaced by spaces
/// (newlines kept), so only code is left.
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let blank = |out: &mut Vec<u8>, s: &[u8]| {
        out.extend(s.iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }))
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (1, 2);
            while j < rest.len() && depth > 0 {
                if rest[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if rest[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank(&mut out, &rest[..j]);
            i += j;
        } else if (i == 0 || !ident(b[i - 1]))
            && (rest.starts_with(b"r\"") || rest.starts_with(b"r#") || rest.starts_with(b"br"))
            && {
                let s = if rest[0] == b'b' { 1 } else { 0 };
                let hashes = rest[s + 1..].iter().take_while(|&&c| c == b'#').count();
                rest.get(s + 1 + hashes) == Some(&b'"')
            }
        {
            // A raw string: r"..", r#".."#, br"..".
            let s = if rest[0] == b'b' { 1 } else { 0 };
            let hashes = rest[s + 1..].iter().take_while(|&&c| c == b'#').count();
            let open = s + 2 + hashes;
            let mut close = b"\"".to_vec();
            close.extend(std::iter::repeat_n(b'#', hashes));
            let end = rest[open..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(rest.len(), |p| open + p + close.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest[0] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest[0] == b'\'' {
            // A character literal ('a', '\n', '\u{..}', '"'), not a lifetime ('a).
            let end = if rest.get(1) == Some(&b'\\') {
                rest[2..].iter().position(|&c| c == b'\'').map(|p| p + 3)
            } else {
                let n = std::str::from_utf8(&rest[1..rest.len().min(5)])
                    .ok()
                    .or_else(|| std::str::from_utf8(&rest[1..rest.len().min(2)]).ok())
                    .and_then(|s| s.chars().next())
                    .map_or(1, char::len_utf8);
                (rest.get(1 + n) == Some(&b'\'')).then_some(n + 2)
            };
            match end {
                Some(end) => {
                    blank(&mut out, &rest[..end]);
                    i += end;
                }
                None => {
                    out.push(b'\'');
                    i += 1;
                }
            }
        } else {
            out.push(rest[0]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

/// The module path a file under src/ is (`src/scene/parse.rs` -> `scene::parse`,
/// `src/scene/mod.rs` -> `scene`, `src/lib.rs` -> the root, `src/main.rs` -> `main`).
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .skip(1)
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    match last.as_str() {
        "lib.rs" if parts.is_empty() => {}
        "mod.rs" => {}
        f => parts.push(f.trim_end_matches(".rs").to_string()),
    }
    parts
}

/// One path a file names: its absolute segments (`["scene", "parse", "parse_scene"]`) and
/// the line it is on.
struct Use {
    path: Vec<String>,
    line: usize,
}

/// The paths `code` (one file, blanked by [`code_only`]) names through `crate::`, `super::`,
/// `self::` or a child module it declares, resolved against the file's module `module`
/// (and the inline `mod x { .. }` blocks around each path). `specula::` counts as `crate::`
/// in the binary's main.rs.
fn uses_in(code: &str, module: &[String], is_main: bool) -> Vec<Use> {
    let b = code.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let read_ident = |i: usize| -> (String, usize) {
        let mut j = i;
        while j < b.len() && ident(b[j]) {
            j += 1;
        }
        (code[i..j].to_string(), j)
    };
    let skip_ws = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        i
    };
    // Child modules this file declares (`mod x;`), nameable here as `x::`.
    let mut children = BTreeSet::new();
    // Inline modules: the brace depth each opened at, and its name.
    let mut inline: Vec<(usize, String)> = Vec::new();
    let mut depth = 0usize;
    let mut out = Vec::new();
    let mut line = 1;
    let mut prev_word = String::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            line += 1;
            i += 1;
            continue;
        }
        if c == b'{' {
            depth += 1;
            i += 1;
            continue;
        }
        if c == b'}' {
            if inline.last().is_some_and(|(d, _)| *d == depth) {
                inline.pop();
            }
            depth = depth.saturating_sub(1);
            i += 1;
            continue;
        }
        if !ident(c) || (i > 0 && ident(b[i - 1])) {
            i += 1;
            continue;
        }
        let (word, j) = read_ident(i);
        let preceded_by_path = i >= 2 && &b[i - 2..i] == b"::";
        if prev_word == "mod" {
            let k = skip_ws(j);
            if b.get(k) == Some(&b';') {
                children.insert(word.clone());
            } else if b.get(k) == Some(&b'{') {
                inline.push((depth + 1, word.clone()));
            }
        }
        let here: Vec<String> = module
            .iter()
            .cloned()
            .chain(inline.iter().map(|(_, n)| n.clone()))
            .collect();
        let base: Option<Vec<String>> = if preceded_by_path {
            None
        } else if word == "crate" || (is_main && word == "specula") {
            Some(Vec::new())
        } else if word == "self" {
            Some(here.clone())
        } else if word == "super" {
            Some(here[..here.len().saturating_sub(1)].to_vec())
        } else if inline.is_empty() && children.contains(&word) {
            Some([here.clone(), vec![word.clone()]].concat())
        } else {
            None
        };
        if let Some(base) = base {
            let k = skip_ws(j);
            if code[k..].starts_with("::") {
                let mut paths = Vec::new();
                let end = path_tree(code, k + 2, base, &mut paths);
                for path in paths {
                    out.push(Use { path, line });
                }
                line += code[i..end].matches('\n').count();
                prev_word.clear();
                i = end;
                continue;
            }
        }
        prev_word = word;
        i = j;
    }
    out
}

/// Read a path's tail at `i` (just after a `::`) onto `prefix`, groups expanded, into `out`;
/// `super` inside the tail steps up from `prefix`. Returns where the path ends.
fn path_tree(
    code: &str,
    mut i: usize,
    mut prefix: Vec<String>,
    out: &mut Vec<Vec<String>>,
) -> usize {
    let b = code.as_bytes();
    let ws = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        i
    };
    loop {
        i = ws(i);
        if b.get(i) == Some(&b'{') {
            i += 1;
            loop {
                i = ws(i);
                match b.get(i) {
                    Some(b'}') => return i + 1,
                    Some(b',') => i += 1,
                    None => return i,
                    _ => {
                        let before = i;
                        i = path_tree(code, i, prefix.clone(), out);
                        if i == before {
                            i += 1;
                        }
                    }
                }
            }
        }
        if b.get(i) == Some(&b'*') {
            prefix.push("*".to_string());
            out.push(prefix);
            return i + 1;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
            i += 1;
        }
        let seg = &code[start..i];
        match seg {
            "" => {
                out.push(prefix);
                return i;
            }
            "super" => {
                prefix.pop();
            }
            "self" => {}
            _ => prefix.push(seg.to_string()),
        }
        let k = ws(i);
        if code[k..].starts_with("::") {
            i = k + 2;
        } else {
            out.push(prefix);
            return i;
        }
    }
}

/// The source tree read once: each file's module and the paths it names.
struct Tree {
    /// Relative path (src/...) -> (module path, uses).
    files: BTreeMap<PathBuf, (Vec<String>, Vec<Use>)>,
    /// Module path -> file.
    module_files: BTreeMap<Vec<String>, PathBuf>,
    /// Directory module path -> (item name -> module path its `pub use` takes it from).
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
    /// Directory module path -> modules it re-exports with a glob (`pub use self::x::*`).
    globs: BTreeMap<Vec<String>, Vec<Vec<String>>>,
    /// Module path -> the names it defines (`pub fn x`, `struct X`, ...).
    defines: BTreeMap<Vec<String>, BTreeSet<String>>,
}

fn read_tree(root: &Path) -> Tree {
    let mut t = Tree {
        files: BTreeMap::new(),
        module_files: BTreeMap::new(),
        reexports: BTreeMap::new(),
        globs: BTreeMap::new(),
        defines: BTreeMap::new(),
    };
    for f in rust_files(&root.join("src")) {
        let rel = f.strip_prefix(root).unwrap().to_path_buf();
        let module = module_of(&rel);
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        let is_main = rel == Path::new("src/main.rs");
        let uses = uses_in(&code, &module, is_main);
        // What this file defines, and what a `pub use` takes from a sibling.
        let mut defs = BTreeSet::new();
        let words: Vec<&str> = code
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter(|w| !w.is_empty())
            .collect();
        for w in words.windows(2) {
            if matches!(
                w[0],
                "fn" | "struct" | "enum" | "const" | "static" | "type" | "trait" | "mod" | "union"
            ) {
                defs.insert(w[1].to_string());
            }
        }
        t.defines.insert(module.clone(), defs);
        for stmt in code.split(';') {
            let s = stmt.trim_start();
            let Some(pos) = s.find("pub use ").or_else(|| s.find("pub(crate) use ")) else {
                continue;
            };
            let u = s[pos..].find("use ").unwrap() + pos + 4;
            for p in uses_in(&s[u..], &module, false) {
                let p = p.path;
                let Some(last) = p.last() else { continue };
                let from = p[..p.len() - 1].to_vec();
                if last == "*" {
                    t.globs.entry(module.clone()).or_default().push(from);
                } else {
                    t.reexports
                        .entry(module.clone())
                        .or_default()
                        .insert(last.clone(), from);
                }
            }
        }
        t.module_files.insert(module.clone(), rel.clone());
        t.files.insert(rel, (module, uses));
    }
    t
}

impl Tree {
    /// The module (one with its own file) a path lands in: the longest prefix that is a
    /// file, followed through its `mod.rs`'s re-exports to the file that defines the item.
    fn file_module(&self, path: &[String]) -> Vec<String> {
        let mut n = path.len();
        while n > 0 && !self.module_files.contains_key(&path[..n]) {
            n -= 1;
        }
        let m = path[..n].to_vec();
        let Some(item) = path.get(n) else { return m };
        if let Some(from) = self.reexports.get(&m).and_then(|r| r.get(item)) {
            if from != &m && from.starts_with(&m) {
                return self.file_module(&[from.clone(), vec![item.clone()]].concat());
            }
        }
        for g in self.globs.get(&m).into_iter().flatten() {
            if g != &m && self.defines.get(g).is_some_and(|d| d.contains(item)) {
                return self.file_module(&[g.clone(), vec![item.clone()]].concat());
            }
        }
        m
    }
}

/// The unit of [`LAYERS`] a module path belongs to (the longest listed prefix), and its
/// layer's index.
fn unit_of(path: &[String]) -> Option<(String, usize)> {
    let mut best: Option<(String, usize, usize)> = None;
    for (li, (_, units)) in LAYERS.iter().enumerate() {
        for u in *units {
            let segs: Vec<&str> = if *u == "crate" {
                Vec::new()
            } else {
                u.split("::").collect()
            };
            let matches = segs.len() <= path.len() && segs.iter().zip(path).all(|(a, b)| a == b);
            // The root unit is lib.rs and its own items (types and constants: `InputError`,
            // `SHOWCASE`); a lower-case name there is a module, which needs its own layer.
            let root_item = segs.is_empty()
                && (path.is_empty()
                    || (path.len() == 1 && !path[0].starts_with(|c: char| c.is_lowercase())));
            let better = best.as_ref().is_none_or(|b| segs.len() >= b.2);
            if ((matches && !segs.is_empty()) || root_item) && better {
                best = Some((u.to_string(), li, segs.len()));
            }
        }
    }
    best.map(|(u, l, _)| (u, l))
}

/// The strongly connected components of more than one node (each a circle), sorted.
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Kosaraju: reach sets are small here, so compare reachability both ways.
    let nodes: BTreeSet<&String> = edges.keys().chain(edges.values().flatten()).collect();
    let reach = |from: &String| -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(n) = stack.pop() {
            for m in edges.get(&n).into_iter().flatten() {
                if seen.insert(m.clone()) {
                    stack.push(m.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&String, BTreeSet<String>> =
        nodes.iter().map(|n| (*n, reach(n))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for n in &nodes {
        if done.contains(*n) || !reaches[n].contains(*n) {
            continue;
        }
        let comp: Vec<String> = nodes
            .iter()
            .filter(|m| reaches[n].contains(**m) && reaches[*m].contains(*n))
            .map(|m| (*m).clone())
            .collect();
        done.extend(comp.iter().cloned());
        out.push(comp);
    }
    out
}

/// Every import against the order, every circle between a layer's units and every circle
/// between the files of a [`FILE_LEVEL`] directory, one line each.
fn violations(root: &Path) -> Vec<String> {
    let t = read_tree(root);
    let mut out = BTreeSet::new();
    // Unit graph: from -> to -> files.
    let mut units: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    // File graph per directory module: from file -> to file -> lines.
    let mut files: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    // Imports against the order: "from -> to (file" -> (first line, paths, layers).
    let mut upward: BTreeMap<String, (usize, BTreeSet<String>, &str, &str)> = BTreeMap::new();
    for (rel, (module, uses)) in &t.files {
        let name = rel.display().to_string();
        let Some((from, from_layer)) = unit_of(module) else {
            out.insert(format!(
                "{name}: module `{}` is in no layer (add it to LAYERS here and to docs/architecture.md)",
                module.join("::")
            ));
            continue;
        };
        for u in uses {
            let target = t.file_module(&u.path);
            let Some((to, to_layer)) = unit_of(&target) else {
                out.insert(format!(
                    "{name}:{}: `{}` is in no layer",
                    u.line,
                    u.path.join("::")
                ));
                continue;
            };
            if to != from {
                units
                    .entry(from.clone())
                    .or_default()
                    .entry(to.clone())
                    .or_default()
                    .insert(format!("{name}:{}", u.line));
                if to_layer < from_layer {
                    let at = upward
                        .entry(format!("{from} -> {to} ({name}"))
                        .or_insert_with(|| {
                            (
                                u.line,
                                BTreeSet::new(),
                                LAYERS[to_layer].0,
                                LAYERS[from_layer].0,
                            )
                        });
                    at.0 = at.0.min(u.line);
                    at.1.insert(u.path.join("::"));
                }
            }
            // Files of one directory module.
            if let (Some(d), Some(e)) = (module.first(), target.first()) {
                if d == e
                    && FILE_LEVEL.contains(&d.as_str())
                    && module.len() > 1
                    && target.len() > 1
                {
                    let a = module[..2].join("::");
                    let b = target[..2].join("::");
                    if a != b {
                        files
                            .entry(a)
                            .or_default()
                            .entry(b)
                            .or_default()
                            .insert(format!("{name}:{}", u.line));
                    }
                }
            }
        }
    }
    for (key, (line, paths, to, from)) in upward {
        let paths: Vec<String> = paths.iter().map(|p| format!("`{p}`")).collect();
        out.insert(format!(
            "{key}:{line}: {}; {to} is above {from})",
            paths.join(", ")
        ));
    }
    // A circle through two layers has an upward import in it (reported above): circles are
    // looked for among one layer's units.
    let layer = |u: &String| unit_of(&u.split("::").map(String::from).collect::<Vec<_>>());
    let unit_edges: BTreeMap<String, BTreeSet<String>> = units
        .iter()
        .map(|(a, bs)| {
            let same = bs
                .keys()
                .filter(|b| layer(a).map(|l| l.1) == layer(b).map(|l| l.1));
            (a.clone(), same.cloned().collect())
        })
        .collect();
    for c in circles(&unit_edges) {
        out.insert(format!("circle between modules: {}", describe(&c, &units)));
    }
    let file_edges: BTreeMap<String, BTreeSet<String>> = files
        .iter()
        .map(|(a, bs)| (a.clone(), bs.keys().cloned().collect()))
        .collect();
    for c in circles(&file_edges) {
        out.insert(format!("circle between files: {}", describe(&c, &files)));
    }
    out.into_iter().collect()
}

/// A circle's members and the edges between them, each with its first place.
fn describe(c: &[String], edges: &BTreeMap<String, BTreeMap<String, BTreeSet<String>>>) -> String {
    let mut parts = Vec::new();
    for a in c {
        for (b, at) in edges.get(a).into_iter().flatten() {
            if c.contains(b) {
                parts.push(format!("{a} -> {b} ({})", at.iter().next().unwrap()));
            }
        }
    }
    format!("[{}]: {}", c.join(", "), parts.join("; "))
}

#[test]
fn imports_point_down_the_layers_without_circles() {
    let found = violations(&root());
    let new: Vec<&String> = found
        .iter()
        .filter(|v| !KNOWN.iter().any(|k| v.starts_with(k)))
        .collect();
    let gone: Vec<&&str> = KNOWN
        .iter()
        .filter(|k| !found.iter().any(|v| v.starts_with(**k)))
        .collect();
    assert!(
        new.is_empty() && gone.is_empty(),
        "layering (docs/architecture.md, \"Layers\"):\n{}{}",
        new.iter().map(|v| format!("  {v}\n")).collect::<String>(),
        gone.iter()
            .map(|k| format!("  fixed, take it off KNOWN: {k}\n"))
            .collect::<String>()
    );
}

/// Every module under src/ has a layer, and LAYERS names no module that does not exist.
#[test]
fn every_module_has_a_layer() {
    let t = read_tree(&root());
    for (_, units) in LAYERS {
        for u in *units {
            if matches!(*u, "crate" | "shaders" | "main") {
                continue;
            }
            let path: Vec<String> = u.split("::").map(String::from).collect();
            assert!(
                t.module_files.contains_key(&path),
                "LAYERS names `{u}`, which is no module in src/"
            );
        }
    }
}

/// The checker itself: an upward import and a circle, in a tree made for the purpose, are
/// found; the same tree without them is clean.
#[test]
fn the_checker_finds_an_upward_import_and_a_circle() {
    let dir = std::env::temp_dir().join(format!("specula-layering-{}", std::process::id()));
    let write = |p: &str, s: &str| {
        let f = dir.join(p);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(f, s).unwrap();
    };
    let _ = std::fs::remove_dir_all(&dir);
    write("src/lib.rs", "pub mod scene; pub mod vk; pub mod render;\n");
    write("src/vk/mod.rs", "pub struct Gpu;\n");
    write(
        "src/render.rs",
        "use crate::{scene::{self, Scene}, vk::Gpu};\n// crate::render is fine in a comment\n",
    );
    write(
        "src/scene/mod.rs",
        "mod parse;\nmod types;\npub use self::types::*;\npub fn load() { parse::go() }\n",
    );
    write("src/scene/types.rs", "pub struct Scene;\n");
    write(
        "src/scene/parse.rs",
        "use super::Scene;\nconst S: &str = \"crate::render::X\";\npub fn go() {}\n",
    );
    assert_eq!(violations(&dir), Vec::<String>::new());
    // An upward import, through a group.
    write(
        "src/scene/parse.rs",
        "use super::Scene;\npub fn go() { crate::{render::draw}; }\n",
    );
    let v = violations(&dir);
    assert!(
        v.iter()
            .any(|l| l.starts_with("scene -> render (src/scene/parse.rs:2")),
        "{v:?}"
    );
    // A circle between two files of scene/: types -> parse -> types.
    write("src/scene/parse.rs", "use super::Scene;\npub fn go() {}\n");
    write("src/scene/types.rs", "pub struct Scene(super::parse::X);\n");
    let v = violations(&dir);
    assert!(
        v.iter()
            .any(|l| l.starts_with("circle between files: [scene::parse, scene::types]")),
        "{v:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
