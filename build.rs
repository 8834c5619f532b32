//! Compiles every `.vert`, `.frag` and `.comp` in `shaders/` to SPIR-V with naga.
//!
//! naga's GLSL front end has no `#include`, so this script expands `#include "file"` itself
//! (relative to the including file) and keeps a map from each expanded line back to its
//! file and line, so a shader error names the file the author wrote, not the expansion.
//! The modules land in `$OUT_DIR` and `shaders.rs` embeds them in the binary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

// The translation itself, shared with the run-time compiler of specialized shaders.
#[path = "src/naga_spirv.rs"]
mod naga_spirv;
use naga_spirv::Error;

/// One line of the expanded source: which file and line it came from.
struct Origin {
    file: PathBuf,
    line: usize,
}

fn expand(
    path: &Path,
    out: &mut String,
    map: &mut Vec<Origin>,
    depth: usize,
) -> Result<(), String> {
    if depth > 16 {
        return Err(format!("{}: #include nested too deeply", path.display()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("cargo:rerun-if-changed={}", path.display());
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("#include") {
            let name = rest.trim().trim_matches('"');
            if name.is_empty() || !rest.trim().starts_with('"') {
                return Err(format!(
                    "{}:{}: expected #include \"file\"",
                    path.display(),
                    i + 1
                ));
            }
            let inc = path.parent().unwrap_or(Path::new(".")).join(name);
            expand(&inc, out, map, depth + 1)
                .map_err(|e| format!("{e}\n  included from {}:{}", path.display(), i + 1))?;
        } else if depth > 0 && trimmed.starts_with("#version") {
            // An included shader (shade_env.frag includes shade.frag) keeps the includer's #version.
            out.push('\n');
            map.push(Origin {
                file: path.to_path_buf(),
                line: i + 1,
            });
        } else {
            out.push_str(line);
            out.push('\n');
            map.push(Origin {
                file: path.to_path_buf(),
                line: i + 1,
            });
        }
    }
    Ok(())
}

fn stage_of(path: &Path) -> Option<naga::ShaderStage> {
    match path.extension()?.to_str()? {
        "vert" => Some(naga::ShaderStage::Vertex),
        "frag" => Some(naga::ShaderStage::Fragment),
        "comp" => Some(naga::ShaderStage::Compute),
        _ => None,
    }
}

/// Where an error at expanded line `line` (1-based) really is.
fn locate(map: &[Origin], line: usize) -> String {
    match map.get(line.saturating_sub(1)) {
        Some(o) => format!("{}:{}", o.file.display(), o.line),
        None => format!("<expanded>:{line}"),
    }
}

/// A shader with `// specialized:` on one of its first lines is compiled at run time with the
/// defines of each variant a scene uses (src/shader_compile.rs); here its expanded source is
/// embedded, and it is compiled once per `// check: NAME=VALUE ...` line so a mistake in any
/// branch fails the build with the file and line.
fn specialization_of(path: &Path) -> Option<Vec<Vec<(String, String)>>> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let head: Vec<&str> = text.lines().take(16).collect();
    if !head.iter().any(|l| l.trim().starts_with("// specialized:")) {
        return None;
    }
    Some(
        head.iter()
            .filter_map(|l| l.trim().strip_prefix("// check:"))
            .map(|c| {
                c.split_whitespace()
                    .map(|kv| {
                        let (k, v) = kv.split_once('=').unwrap_or((kv, "1"));
                        (k.to_string(), v.to_string())
                    })
                    .collect()
            })
            .collect(),
    )
}

fn compile(
    path: &Path,
    stage: naga::ShaderStage,
    defines: &[(String, String)],
) -> Result<Vec<u32>, String> {
    let mut source = String::new();
    let mut map = Vec::new();
    expand(path, &mut source, &mut map, 0)?;
    naga_spirv::translate(&source, stage, defines.iter().cloned()).map_err(|e| {
        let at = |line: Option<naga::SourceLocation>| {
            line.map(|l| locate(&map, l.line_number as usize))
                .unwrap_or_else(|| path.display().to_string())
        };
        match e {
            Error::Parse(errors) => {
                let mut msg = String::new();
                for e in &errors.errors {
                    let _ = writeln!(msg, "{}: error: {}", at(e.location(&source)), e.kind);
                }
                msg
            }
            Error::Validate(e) => format!(
                "{}: validation error: {}",
                at(e.location(&source)),
                e.emit_to_string(&source)
            ),
            Error::Write(e) => format!("{}: SPIR-V output error: {e}", path.display()),
        }
    })
}

fn main() {
    let dir = Path::new("shaders");
    println!("cargo:rerun-if-changed=shaders");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));

    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("shaders/ directory")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| stage_of(p).is_some())
        .collect();
    entries.sort(); // deterministic output

    let mut table =
        String::from("// Generated by build.rs: the SPIR-V of every shader in shaders/.\n");
    let mut all =
        String::from("/// Every module, by file name.\npub static ALL: &[(&str, &[u8])] = &[\n");
    let mut failed = Vec::new();
    for path in &entries {
        let stage = stage_of(path).unwrap();
        let file = path.file_name().unwrap().to_str().unwrap().to_string();
        let ident = file.replace(['.', '-'], "_").to_uppercase();
        match specialization_of(path) {
            None => match compile(path, stage, &[]) {
                Ok(words) => {
                    let spv = out_dir.join(format!("{file}.spv"));
                    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                    std::fs::write(&spv, bytes).expect("write SPIR-V");
                    let _ = writeln!(
                        table,
                        "pub static {ident}: &[u8] = include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{file}.spv\"));"
                    );
                    let _ = writeln!(all, "    (\"{file}\", {ident}),");
                }
                Err(e) => failed.push(e),
            },
            Some(checks) => {
                for (k, defines) in checks.iter().enumerate() {
                    if let Err(e) = compile(path, stage, defines) {
                        failed.push(format!("{e} (check {} of {file})", k + 1));
                    }
                }
                let mut source = String::new();
                expand(path, &mut source, &mut Vec::new(), 0).expect("expanded above");
                std::fs::write(out_dir.join(format!("{file}.glsl")), source)
                    .expect("write expanded source");
                let _ = writeln!(
                    table,
                    "/// {file}, its includes expanded: compiled at run time per variant.\npub static {ident}_SOURCE: &str = include_str!(concat!(env!(\"OUT_DIR\"), \"/{file}.glsl\"));"
                );
            }
        }
    }
    if !failed.is_empty() {
        for e in &failed {
            eprintln!("{e}");
        }
        // Fail the build with the first error on cargo's own output, so it names file:line.
        panic!("shader compilation failed:\n{}", failed.join("\n"));
    }
    all.push_str("];\n");
    table.push_str(&all);
    std::fs::write(out_dir.join("shaders.rs"), table).expect("write shaders.rs");
}
