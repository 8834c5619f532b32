//! The scene file (`shared/SCENE-FORMAT.md`, format v1): TOML -> a validated,
//! plain-data [`Scene`] with names resolved to indices and paths resolved
//! against the scene file's directory; built-in meshes; glTF loading.
//!
//! Every problem is a [`SceneError`] that displays as one line,
//! `<file>:<line>:<col>: <key path>: <message>`, at the key (or, for a key
//! left out, at its table).
//!
//! [`load`] and [`parse_str`] also check that every file the scene names
//! exists; [`parse_str_unchecked`] skips that (tools, tests of the format).
//! Later problems (an image that does not decode, device limits) become the
//! same kind of one-line error through [`Scene::error_at`] and [`check_limits`].
//!
//! Decisions the contract leaves open:
//! - An object without `material` draws a built-in mesh with
//!   `Material::default()` (white Phong, every key's default) and a glTF file
//!   with its own materials; a `material` on a glTF object overrides them all.
//! - `overlays[].image` defaults to "cursor", as the contract shows; with no
//!   texture of that name the error says so.
//! - Texture and material names must be unique. A directional light may not
//!   have a `position`, nor a point light a `direction`.
//! - `reflect = "environment"` needs an `[environment]`.
//! - Blend presets: alpha = (src_alpha, one_minus_src_alpha, add), additive =
//!   (src_alpha, one, add), multiply = (dst_color, zero, add); a `blend` table
//!   leaves out fields as the alpha preset's.
//! - Image files must end in .png, .jpg, .jpeg, .exr or .hdr; glTF in .gltf or .glb.
//! - `procedural` kinds: "checker" (size 256, cells 8, colors `[[1,1,1],[0,0,0]]`)
//!   and "dimples" (size 512, cells 48: a height map for an orange's skin).

pub mod composite;
mod error;
mod gltf;
mod gltf_files;
pub mod gltf_scene;
pub mod image_filter;
mod keys;
mod mesh;
mod overrides;
mod parse;
mod procedural;
mod raw;
mod spans;
pub mod subdivide;
mod transform;
mod types;
mod validate;

#[cfg(test)]
mod tests;

use std::path::Path;

pub use self::error::{ErrorKind, Pos, SceneError};
pub use self::gltf::{
    load_gltf, load_gltf_with, reads_tangents, AlphaMode, GltfError, GltfImage, GltfMaterial,
    GltfModel, GltfPrimitive, GltfSampler, GltfTextureRef, UvTransform,
};
pub use self::image_filter::{ImageFilter, MAX_FILTER_SIZE};
pub use self::keys::{accepted_keys, AcceptedKey};
pub use self::mesh::{builtin, generate_tangents, grid, lon, Mesh};
pub use self::overrides::{apply_override, Override};
pub use self::procedural::{generate as generate_procedural, ProceduralImage};
pub use self::spans::SpanMap;
pub use self::subdivide::{subdivide, MAX_SUBDIVIDE};
pub use self::transform::rotation_xyz;
pub use self::types::*;
pub use self::validate::{
    check_limits, check_texture_size, DeviceLimits, MAX_ANISOTROPY, MAX_IMAGE_SIDE, MAX_LIGHTS,
    MAX_OVERLAYS, MAX_SAMPLES,
};

/// The largest scene file read (16 MiB); a larger one is refused before it is read.
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// Read, parse and validate the scene file at `path`; every file it names
/// must exist. The scene file must be a regular file of at most [`MAX_SCENE_BYTES`].
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with_overrides(path, &[])
}

/// As [`load`], with `key=value` overrides (`--set`) applied before validation
/// ([`parse_with_overrides`]).
pub fn load_with_overrides(path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    let o: Vec<Override> = sets.iter().map(|s| Override::set(s)).collect();
    load_with(path, &o)
}

/// As [`load_with_overrides`], each override with its origin ([`parse_with`]).
pub fn load_with(path: &Path, sets: &[Override]) -> Result<Scene, SceneError> {
    let io = |message: String| SceneError::at(path, None, "", ErrorKind::Io, message);
    if gltf_scene::is_gltf(path) {
        // A glTF file is a scene of its own (`gltf_scene`).
        let bytes = crate::image_io::read_input(path, gltf::MAX_GLTF_BYTES, "glTF file")
            .map_err(|e| io(format!("cannot read the glTF file: {e}")))?;
        let text = gltf_scene::scene_text(path, &bytes)?;
        // The text's lines are not the file's: an error names the key alone.
        return parse_with(&text, path, sets).map_err(|mut e| {
            e.pos = None;
            e
        });
    }
    parse_with(&read_text(path)?, path, sets)
}

/// A scene file's text, read as every input is (a regular file of at most
/// [`MAX_SCENE_BYTES`], UTF-8): for [`load_with`], and for the view, which parses a
/// `[[composite]]` file's text again with its window's overrides.
pub fn read_text(path: &Path) -> Result<String, SceneError> {
    crate::image_io::read_input_text(path, MAX_SCENE_BYTES, "scene file").map_err(|e| {
        SceneError::at(
            path,
            None,
            "",
            ErrorKind::Io,
            format!("cannot read the scene file: {e}"),
        )
    })
}

/// Parse and validate `text` with `sets` (`key=value`) applied to its TOML table first. An
/// override that does not apply is an error at its key; an error in the result is placed at
/// its key in `text`, or, for a key an override set, said to come from that override.
pub fn parse_with_overrides(text: &str, path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    let o: Vec<Override> = sets.iter().map(|s| Override::set(s)).collect();
    parse_with(text, path, &o)
}

/// As [`parse_with_overrides`], each override with its origin (`--set ...`, `--width ...`),
/// which errors about what it set name.
pub fn parse_with(text: &str, path: &Path, sets: &[Override]) -> Result<Scene, SceneError> {
    if sets.is_empty() {
        return parse_str(text, path);
    }
    // Broken TOML: the parser says where, before any override.
    let Ok(mut table) = toml::from_str::<toml::Table>(text) else {
        return parse_str(text, path);
    };
    let mut keys = Vec::new();
    for o in sets {
        let spec = &o.spec;
        if !spec.contains('=') {
            let m = format!("--set {spec:?}: expected key=value");
            return Err(SceneError::at(path, None, "", ErrorKind::Syntax, m));
        }
        let flag = o.origin.split(' ').next().unwrap_or("--set");
        let key = overrides::apply_override_key(&mut table, spec).map_err(|m| {
            let (key, message) = overrides::split_message(&m);
            SceneError::at(
                path,
                None,
                key,
                ErrorKind::Syntax,
                format!("{flag}: {message}"),
            )
        })?;
        keys.push((key, o.origin.clone()));
    }
    let merged = toml::to_string(&table)
        .map_err(|e| SceneError::at(path, None, "", ErrorKind::Syntax, format!("--set: {e}")))?;
    parse_str(&merged, path).map_err(|mut e| {
        let set = keys
            .iter()
            .rev()
            .find(|(k, _)| overrides::covers(k, &e.key));
        match set {
            Some((_, origin)) => {
                e.pos = None;
                e.message = format!("{} (from {origin})", e.message);
            }
            // The merged text's lines are not the file's: place the key in the file.
            None => e.pos = spans::span_map_of(text).locate(&e.key),
        }
        e
    })
}

/// Parse and validate scene text; `path` names the file in errors and is the
/// base of the relative paths in it (which must exist).
pub fn parse_str(text: &str, path: &Path) -> Result<Scene, SceneError> {
    parse::parse_scene(text, path, true)
}

/// As [`parse_str`], without checking that the named files exist (for tools
/// and tests that look at the scene only).
pub fn parse_str_unchecked(text: &str, path: &Path) -> Result<Scene, SceneError> {
    parse::parse_scene(text, path, false)
}
