//! Compiles every `.vert`, `.frag` and `.comp` in `shaders/` to SPIR-V with naga.
//!
//! naga's GLSL front end has no `#include`, so this script expands `#include "file"` itself
//! (relative to the including file) and keeps a map from each expanded line back to its
//! file and line, so a shader error names the file the author wrote, not the expansion.
//! The modules land in `$OUT_DIR` and `shaders.rs` embeds them in the binary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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

/// The names after `// variants:` on one of the file's first lines: the file is compiled once
/// per subset of them, each subset `#define`d (a material's features become dead code the
/// driver never sees instead of branches a software rasteriser may execute masked).
fn variants_of(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .take(8)
        .find_map(|l| l.trim().strip_prefix("// variants:"))
        .map(|v| v.split_whitespace().map(str::to_string).collect())
        .unwrap_or_default()
}

fn compile(path: &Path, stage: naga::ShaderStage, defines: &[&str]) -> Result<Vec<u32>, String> {
    let mut source = String::new();
    let mut map = Vec::new();
    expand(path, &mut source, &mut map, 0)?;
    if !defines.is_empty() {
        // After the #version line, which GLSL wants first.
        let at = source
            .lines()
            .position(|l| l.trim_start().starts_with("#version"));
        let at = at.map_or(0, |i| i + 1);
        let mut lines: Vec<String> = source.lines().map(str::to_string).collect();
        for (k, d) in defines.iter().enumerate() {
            lines.insert(at + k, format!("#define {d} 1"));
            map.insert(
                at + k,
                Origin {
                    file: path.to_path_buf(),
                    line: 1,
                },
            );
        }
        source = lines.join("\n") + "\n";
    }

    let module = naga::front::glsl::Frontend::default()
        .parse(&naga::front::glsl::Options::from(stage), &source)
        .map_err(|errors| {
            let mut msg = String::new();
            for e in &errors.errors {
                let at = e
                    .location(&source)
                    .map(|l| locate(&map, l.line_number as usize))
                    .unwrap_or_else(|| path.display().to_string());
                let _ = writeln!(msg, "{at}: error: {}", e.kind);
            }
            msg
        })?;

    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| {
        let at = e
            .location(&source)
            .map(|l| locate(&map, l.line_number as usize))
            .unwrap_or_else(|| path.display().to_string());
        format!("{at}: validation error: {}", e.emit_to_string(&source))
    })?;

    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        // Empty flags: the default ADJUST_COORDINATE_SPACE flips y for another API's clip space.
        flags: naga::back::spv::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: stage,
        entry_point: "main".into(),
    };
    naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline))
        .map_err(|e| format!("{}: SPIR-V output error: {e}", path.display()))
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
        let names = variants_of(path);
        let mut variant_idents = Vec::new();
        for mask in 0..1u32 << names.len() {
            let defines: Vec<&str> = (0..names.len())
                .filter(|k| mask & (1 << k) != 0)
                .map(|k| names[k].as_str())
                .collect();
            let (name, id) = if mask == 0 {
                (file.clone(), ident.clone())
            } else {
                (
                    format!("{file}+{}", defines.join("+")),
                    format!("{ident}_{mask}"),
                )
            };
            match compile(path, stage, &defines) {
                Ok(words) => {
                    let spv = out_dir.join(format!("{name}.spv"));
                    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                    std::fs::write(&spv, bytes).expect("write SPIR-V");
                    let _ = writeln!(
                        table,
                        "pub static {id}: &[u8] = include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{name}.spv\"));"
                    );
                    let _ = writeln!(all, "    (\"{name}\", {id}),");
                    variant_idents.push(id);
                }
                Err(e) => failed.push(format!("{e} (variant {name})")),
            }
        }
        if !names.is_empty() && variant_idents.len() == 1 << names.len() {
            let _ = writeln!(
                table,
                "/// {file} by variant mask (bit k: `{}`).\npub static {ident}_VARIANTS: &[&[u8]] = &[{}];",
                names.join("`, `"),
                variant_idents.join(", ")
            );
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
