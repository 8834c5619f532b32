//! The manual stays true (no GPU needed):
//! - every ```toml block in README.md and docs/ is a whole scene that loads through the
//!   library's own loader, unless the line before it says `<!-- fragment -->` (a part of a
//!   scene, not checked) or `<!-- error -->` (a scene that must be refused);
//! - docs/scene-format.md documents every key the parser accepts and no key it refuses (the
//!   accepted keys come from the parser's own types, `scene::accepted_keys`);
//! - every relative link and picture in README.md and docs/ names a file inside the
//!   repository (and a heading there, for `#anchor`s), and none reaches outside it;
//! - no internal issue numbers or commit hashes outside docs/benchmarks.md's dated lines.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use specula::scene;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every Markdown file under docs/, as paths relative to the root.
fn pages() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let mut out = vec![root().join("README.md")];
    walk(&root().join("docs"), &mut out);
    out.sort();
    out.into_iter()
        .map(|p| p.strip_prefix(root()).unwrap().to_path_buf())
        .collect()
}

fn read(page: &Path) -> String {
    std::fs::read_to_string(root().join(page)).unwrap()
}

/// A fenced code block: its language, first line number (1-based) and text, and the marker
/// (`fragment`, `error`) in an HTML comment on the last non-blank line before it.
struct Block {
    lang: String,
    line: usize,
    text: String,
    marker: Option<String>,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, String, Option<String>)> = None;
    let mut last_line = "";
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        match &mut open {
            None if trimmed.starts_with("```") => {
                let marker = last_line
                    .trim()
                    .strip_prefix("<!--")
                    .and_then(|m| m.strip_suffix("-->"))
                    .map(|m| m.trim().to_string());
                open = Some((
                    trimmed[3..].trim().to_string(),
                    i + 2,
                    String::new(),
                    marker,
                ));
            }
            None => {
                if !line.trim().is_empty() {
                    last_line = line;
                }
            }
            Some(_) if trimmed.starts_with("```") => {
                let (lang, line, text, marker) = open.take().unwrap();
                out.push(Block {
                    lang,
                    line,
                    text,
                    marker,
                });
                last_line = "";
            }
            Some((_, _, body, _)) => {
                body.push_str(line);
                body.push('\n');
            }
        }
    }
    assert!(open.is_none(), "a code block is not closed");
    out
}

/// The text outside fenced blocks and inline code spans (where links are links).
fn prose(text: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            out.push('\n');
            continue;
        }
        if !fenced {
            // Drop `code spans` (single backquotes are enough for this manual).
            let mut inside = false;
            for c in line.chars() {
                if c == '`' {
                    inside = !inside;
                } else if !inside {
                    out.push(c);
                }
            }
        }
        out.push('\n');
    }
    out
}

#[test]
fn toml_blocks_are_whole_scenes_unless_marked() {
    let mut scenes = 0;
    for page in pages() {
        // The suite format's blocks are suites, not scenes (tests/check.rs runs suites).
        if page == Path::new("docs/SUITE-FORMAT.md") {
            continue;
        }
        for b in blocks(&read(&page)) {
            if b.lang != "toml" {
                continue;
            }
            let at = format!("{}:{}", page.display(), b.line);
            // Relative paths in a block resolve as they would in a file in scenes/.
            let path = root().join("scenes").join("docs-block.toml");
            match b.marker.as_deref() {
                Some("fragment") => {}
                Some("error") => {
                    let r = scene::parse_str(&b.text, &path);
                    assert!(
                        r.is_err(),
                        "{at}: marked <!-- error --> but the scene loads"
                    );
                }
                None => {
                    if let Err(e) = scene::parse_str(&b.text, &path) {
                        panic!(
                            "{at}: a toml block that is not a whole scene (mark it \
                             <!-- fragment --> or <!-- error --> if it is meant so): {e}"
                        );
                    }
                    scenes += 1;
                }
                Some(other) => panic!("{at}: unknown marker <!-- {other} --> before a block"),
            }
        }
    }
    assert!(
        scenes >= 2,
        "the README's first scene and the reference's example at least"
    );
}

/// The first scene of the README is scenes/first.toml, as it says.
#[test]
fn the_first_scene_in_the_readme_is_scenes_first_toml() {
    let readme = read(Path::new("README.md"));
    let file = read(Path::new("scenes/first.toml"));
    let block = blocks(&readme)
        .into_iter()
        .find(|b| b.lang == "toml" && b.marker.is_none())
        .expect("a whole scene in the README");
    assert_eq!(
        block.text, file,
        "README.md's first scene differs from scenes/first.toml"
    );
    assert!(readme.contains("docs/gallery/first.png"));
}

/// The keys docs/scene-format.md documents: each section whose heading holds a table's name
/// in TOML (`` `[output]` ``, `` `[[materials]]` ``, `` `[materials.filter]` ``) and the keys
/// in the first column of its tables (`` `width` ``). Returns (tables, keys) as dotted paths.
fn documented_keys(text: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    let heading = regex::Regex::new(r"^#+ .*`\[\[?([a-z_.]+)\]?\]`").unwrap();
    let row = regex::Regex::new(r"^\|\s*`([a-z_]+)`").unwrap();
    let mut tables = BTreeSet::new();
    let mut keys = BTreeSet::new();
    let mut section: Option<String> = None;
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced {
            continue;
        }
        if line.starts_with('#') {
            section = heading.captures(line).map(|c| c[1].to_string());
            if let Some(s) = &section {
                tables.insert(s.clone());
            }
        } else if let (Some(s), Some(c)) = (&section, row.captures(line)) {
            keys.insert(format!("{s}.{}", &c[1]));
        }
    }
    (tables, keys)
}

#[test]
fn scene_format_page_documents_exactly_the_accepted_keys() {
    let accepted = scene::accepted_keys();
    assert!(accepted.len() > 50, "the probe found only {accepted:?}");
    let dotted = |p: &str| p.replace("[]", "");
    let tables: BTreeSet<String> = accepted
        .iter()
        .filter(|k| k.is_table)
        .map(|k| dotted(&k.path))
        .collect();
    let all: BTreeSet<String> = accepted.iter().map(|k| dotted(&k.path)).collect();
    let leaves: BTreeSet<String> = accepted
        .iter()
        .filter(|k| !k.is_table)
        .map(|k| dotted(&k.path))
        .collect();

    let (doc_tables, doc_keys) = documented_keys(&read(Path::new("docs/scene-format.md")));
    let mut problems = Vec::new();
    for t in &tables {
        if !doc_tables.contains(t) {
            problems.push(format!(
                "table `{t}` has no section (a heading with `[{t}]`)"
            ));
        }
    }
    for k in &leaves {
        if !doc_keys.contains(k) {
            problems.push(format!("key `{k}` is accepted but has no row"));
        }
    }
    for t in &doc_tables {
        if !tables.contains(t) {
            problems.push(format!(
                "section `[{t}]` documents a table the parser refuses"
            ));
        }
    }
    for k in &doc_keys {
        if !all.contains(k) {
            problems.push(format!("row `{k}` documents a key the parser refuses"));
        }
    }
    assert!(
        problems.is_empty(),
        "docs/scene-format.md and the parser disagree:\n{}",
        problems.join("\n")
    );
}

/// The probe finds what the parser's errors name: a few keys of each kind.
#[test]
fn accepted_keys_include_known_keys_of_each_kind() {
    let keys = scene::accepted_keys();
    let has = |p: &str, table: bool| keys.iter().any(|k| k.path == p && k.is_table == table);
    assert!(has("output", true));
    assert!(has("output.width", false));
    assert!(has("materials", true));
    assert!(has("materials[].filter", true));
    assert!(has("materials[].filter.footprint", false));
    assert!(has("materials[].blend.src", false));
    assert!(has("environment.sky.sun_size", false));
    assert!(has("objects[].motion.rotate", false));
    assert!(has("composite[].set", false));
    assert!(!keys.iter().any(|k| k.path.contains("zz_")));
}

/// Every `[text](target)`, `![alt](target)` and `<img src="target">` outside code.
fn links(text: &str) -> Vec<String> {
    let md = regex::Regex::new(r"\]\(([^)\s]+)(?:\s+[^)]*)?\)").unwrap();
    let img = regex::Regex::new(r#"<img[^>]*\ssrc="([^"]+)""#).unwrap();
    let text = prose(text);
    md.captures_iter(&text)
        .chain(img.captures_iter(&text))
        .map(|c| c[1].to_string())
        .collect()
}

/// The anchors of a page's headings as a forge makes them: lower case, punctuation other than
/// `-` and `_` dropped, spaces turned into `-`.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#').trim().to_lowercase();
        let slug: String = title
            .chars()
            .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        out.insert(slug);
    }
    out
}

#[test]
fn relative_links_resolve_inside_the_repository() {
    let repo = root().canonicalize().unwrap();
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in pages() {
        for target in links(&read(&page)) {
            if target.starts_with("http://")
                || target.starts_with("https://")
                || target.starts_with("mailto:")
            {
                continue;
            }
            let (file, anchor) = match target.split_once('#') {
                Some((f, a)) => (f, Some(a)),
                None => (target.as_str(), None),
            };
            let at = format!("{}: ({target})", page.display());
            if let Some(anchor) = anchor.filter(|_| file.is_empty() || file.ends_with(".md")) {
                let linked = if file.is_empty() {
                    root().join(&page)
                } else {
                    root().join(&page).parent().unwrap().join(file)
                };
                if let Ok(text) = std::fs::read_to_string(&linked) {
                    if !anchors(&text).contains(anchor) {
                        problems.push(format!("{at}: no heading makes #{anchor}"));
                    }
                }
                if file.is_empty() {
                    continue;
                }
            }
            if file.starts_with('/') {
                problems.push(format!("{at}: an absolute path"));
                continue;
            }
            let dir = root().join(&page).parent().unwrap().to_path_buf();
            match dir.join(file).canonicalize() {
                Ok(p) if p.starts_with(&repo) => checked += 1,
                Ok(_) => problems.push(format!("{at}: points outside the repository")),
                Err(_) => problems.push(format!("{at}: no such file")),
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(checked > 20, "only {checked} links found");
}

/// No internal issue numbers or work-diary remarks, and commit hashes only on
/// docs/benchmarks.md's dated provenance lines (those that say `revision`).
#[test]
fn no_issue_numbers_or_commit_hashes() {
    let issue = regex::Regex::new(r"(?i)\bissues?\s*#?\d+").unwrap();
    // Abbreviated (7 to 12 digits) or full commit hashes; a 16-digit content hash is not one.
    let hash = regex::Regex::new(r"\b(?:[0-9a-f]{7,12}|[0-9a-f]{40})\b").unwrap();
    // Remarks on who worked when, beside whom.
    let diary = regex::Regex::new(
        r"(?i)\b(?:this session|next session|other engineers|other agents|shared the machine)\b",
    )
    .unwrap();
    let mut problems = Vec::new();
    for page in pages() {
        let benchmarks = page == Path::new("docs/benchmarks.md");
        for (i, line) in read(&page).lines().enumerate() {
            let at = format!("{}:{}", page.display(), i + 1);
            for m in issue.find_iter(line).chain(diary.find_iter(line)) {
                problems.push(format!("{at}: {}", m.as_str()));
            }
            for m in hash.find_iter(line) {
                let s = m.as_str();
                let looks_like_hash = s.chars().any(|c| c.is_ascii_digit())
                    && s.chars().any(|c| c.is_ascii_lowercase());
                if looks_like_hash && !(benchmarks && line.to_lowercase().contains("revision")) {
                    problems.push(format!("{at}: {s}"));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
