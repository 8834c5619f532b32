//! Environment maps: their layouts ([`EnvLayout`]), loading (`load`), the CPU forms of the
//! GPU lookups (`lookup`), the procedural sky (`sky`). The frame's environment images and
//! passes are declared in `frame::env`, `specula envmap`'s conversion in `cli::envmap`;
//! mirrors are in `crate::mirror`.

pub mod load;
pub mod lookup;
pub mod sky;

pub use load::{cube_faces, load, load_cube_file, load_file, load_openexr_cube};
pub use lookup::*;

use crate::scene::{self, Lookup, Scene};
use crate::texels::TextureData;
use std::path::Path;

/// How an environment's texels are laid out. Its code (`code`) is what the shaders read
/// (`ENV_LAYOUT`, the environment uniforms' `color.w`, a material's lookup).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnvLayout {
    /// A constant colour, no texels.
    Color = 0,
    /// Six faces, one layer each.
    Cube = 1,
    Latlong = 2,
    Sphere = 3,
}

impl EnvLayout {
    /// Every layout with texels.
    pub const MAPS: [EnvLayout; 3] = [EnvLayout::Cube, EnvLayout::Latlong, EnvLayout::Sphere];

    /// The shaders' code of this layout.
    pub const fn code(self) -> u32 {
        self as u32
    }
}

impl From<Lookup> for EnvLayout {
    fn from(l: Lookup) -> Self {
        match l {
            Lookup::Cube => EnvLayout::Cube,
            Lookup::Latlong => EnvLayout::Latlong,
            Lookup::Sphere => EnvLayout::Sphere,
        }
    }
}

/// An environment ready to upload.
#[derive(Clone, Debug)]
pub struct EnvAsset {
    /// The map's layout ([`EnvLayout::Color`] for a constant colour).
    pub layout: EnvLayout,
    /// Mip 0 (six layers for a cube); None for a constant colour.
    pub data: Option<TextureData>,
    /// Lat-long directions on pixel centres (EXR files).
    pub centres: bool,
    pub color: [f32; 3],
}

/// The shaders' code of lookup `l` ([`EnvLayout::code`]).
pub fn layout_code(l: Lookup) -> u32 {
    EnvLayout::from(l).code()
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
