//! Environment maps: loading (`load`), the CPU forms of the GPU lookups (`lookup`), and the
//! `specula envmap` conversion (`convert`). The frame's environment images and passes are
//! declared in `frame::env`; mirrors are in `crate::mirror`.

pub mod convert;
pub mod load;
pub mod lookup;
pub mod sky;

pub use convert::{convert, ToLayout};
pub use load::{cube_faces, load, load_cube_file, load_file, load_openexr_cube};
pub use lookup::*;

use crate::passes::envset;
use crate::scene::{self, Lookup, Scene};
use crate::texels::TextureData;
use std::path::Path;

/// An environment ready to upload.
#[derive(Clone, Debug)]
pub struct EnvAsset {
    /// envset::LAYOUT_* of the map (LAYOUT_COLOR for a constant colour).
    pub layout: u32,
    /// Mip 0 (six layers for a cube); None for a constant colour.
    pub data: Option<TextureData>,
    /// Lat-long directions on pixel centres (EXR files).
    pub centres: bool,
    pub color: [f32; 3],
}

pub fn layout_code(l: Lookup) -> u32 {
    match l {
        Lookup::Cube => envset::LAYOUT_CUBE,
        Lookup::Latlong => envset::LAYOUT_LATLONG,
        Lookup::Sphere => envset::LAYOUT_SPHERE,
    }
}

fn is_exr(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// The material's reflection as the shader reads it: [reflectivity, lookup code, 0, 0]
/// (lookup 0 none, 1 cube, 2 lat-long, 3 sphere, 4 constant colour).
/// `reflect = "mirror"` reads the environment too until the mirror pre-pass exists.
pub fn material_reflection(scene: &Scene, m: &scene::Material) -> [f32; 4] {
    let Some(env) = &scene.environment else {
        return [0.0; 4];
    };
    if m.reflect == scene::Reflect::None || m.reflectivity <= 0.0 {
        return [0.0; 4];
    }
    let code = m.lookup_for(env).map_or(4, layout_code);
    [m.reflectivity, code as f32, 0.0, 0.0]
}
