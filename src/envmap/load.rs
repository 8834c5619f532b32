//! Loading an environment: files of each layout into texels ready to upload (an OpenEXR cube
//! strip is resampled into Vulkan's cube faces on the CPU, at OpenEXR's pixel positions; a
//! KTX or KTX2 cube map's six faces are Vulkan's already).

use super::lookup::openexr_cube_to_vulkan;
use super::{is_exr, EnvAsset, EnvLayout};
use crate::image_io::{self, Rgba32f};
use crate::scene::{CubeLayout, EnvironmentSource, Scene};
use crate::texels::TextureData;
use crate::InputError;
use anyhow::Result;
use std::path::Path;

fn stack_faces(faces: &[Rgba32f]) -> TextureData {
    let mut data = TextureData::from_rgba32f(&faces[0]);
    for f in &faces[1..] {
        data.bytes.extend(TextureData::from_rgba32f(f).bytes);
    }
    data
}

fn input(path: &Path, key: &str, what: impl std::fmt::Display) -> anyhow::Error {
    InputError(format!("{}: {key}: {what}", path.display())).into()
}

/// Level 0 of a KTX or KTX2 file, each face as linear RGBA (uncompressed formats: an
/// environment is uploaded as RGBA16F); `faces` says how many it must have.
fn ktx_faces(path: &Path, key: &str, faces: u32) -> Result<Vec<Rgba32f>> {
    let c = crate::ktx::load(path).map_err(|e| InputError(format!("{key}: {e}")))?;
    if c.faces != faces {
        let want = if faces == 6 {
            "a cube map (6 faces)"
        } else {
            "a 2D image (a cube map goes in environment.cube)"
        };
        return Err(input(
            path,
            key,
            format!("has {} face(s), {key} needs {want}", c.faces),
        ));
    }
    let px = crate::ktx::formats::decode(c.format, &c.levels[0]).ok_or_else(|| {
        input(
            path,
            key,
            format!(
                "{:?} is block-compressed; an environment is converted to RGBA16F, so it must be uncompressed",
                c.format
            ),
        )
    })?;
    let n = (c.width * c.height) as usize;
    Ok(px
        .chunks_exact(n)
        .map(|f| Rgba32f {
            width: c.width,
            height: c.height,
            pixels: f.to_vec(),
        })
        .collect())
}

/// The line a single-file cube that is not OpenEXR (nor KTX) gets without a layout.
const NEEDS_LAYOUT: &str = "a single-file cube that is not OpenEXR has no standard layout: set \
environment.cube_layout = \"opengl\" (faces +X -X +Y -Y +Z -Z in OpenGL's orientation: a 1:6 \
or 6:1 strip, a 4:3 or 3:4 cross) or \"openexr\" (OpenEXR's vertical strip)";

/// Load an OpenEXR cube strip as six Vulkan faces (or a KTX cube map's six faces). A file
/// that is neither OpenEXR nor KTX is refused: its layout must be given (`cube_layout`).
pub fn load_openexr_cube(path: &Path, key: &str) -> Result<TextureData> {
    if crate::ktx::is_container(path) {
        return Ok(stack_faces(&ktx_faces(path, key, 6)?));
    }
    if !is_exr(path) {
        return Err(input(path, key, NEEDS_LAYOUT));
    }
    load_cube_file(path, key, CubeLayout::OpenExr)
}

/// Load a single-file cube laid out as `layout` says, as six Vulkan faces.
pub fn load_cube_file(path: &Path, key: &str, layout: CubeLayout) -> Result<TextureData> {
    let img = image_io::load_linear(path).map_err(|e| InputError(format!("{key}: {e}")))?;
    let faces = cube_faces(&img, layout).map_err(|e| input(path, key, e))?;
    Ok(stack_faces(&faces))
}

/// Where face k (+X -X +Y -Y +Z -Z) of an OpenGL-oriented cross lies, in face units.
const HORIZONTAL_CROSS: [(u32, u32); 6] = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
const VERTICAL_CROSS: [(u32, u32); 6] = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (1, 3)];

/// The six Vulkan faces of a single-file cube laid out as `layout`: OpenEXR's strip resampled
/// at OpenEXR's pixel positions; OpenGL-oriented faces cut out as they are (OpenGL's face
/// table is Vulkan's), from a 1:6 strip (faces top to bottom), a 6:1 strip (left to right), a
/// 4:3 cross (+Y above -X +Z +X -Z, -Y below +Z) or a 3:4 cross (+Y above -X +Z +X, then -Y
/// and -Z below +Z, -Z turned 180 degrees as a vertical cross unfolds it).
pub fn cube_faces(img: &Rgba32f, layout: CubeLayout) -> Result<Vec<Rgba32f>, String> {
    let (w, h) = (img.width, img.height);
    if layout == CubeLayout::OpenExr {
        if h != 6 * w || w == 0 {
            return Err(format!(
                "cube_layout = \"openexr\" is six square faces stacked vertically, {w}x{h} is not"
            ));
        }
        return Ok(openexr_cube_to_vulkan(img));
    }
    let (n, at): (u32, Vec<(u32, u32)>) = if w > 0 && h == 6 * w {
        (w, (0..6).map(|k| (0, k)).collect())
    } else if h > 0 && w == 6 * h {
        (h, (0..6).map(|k| (k, 0)).collect())
    } else if w % 4 == 0 && w > 0 && 4 * h == 3 * w {
        (w / 4, HORIZONTAL_CROSS.to_vec())
    } else if w % 3 == 0 && w > 0 && 3 * h == 4 * w {
        (w / 3, VERTICAL_CROSS.to_vec())
    } else {
        return Err(format!(
            "cube_layout = \"opengl\" reads a 1:6 or 6:1 strip or a 4:3 or 3:4 cross of square faces, {w}x{h} is none"
        ));
    };
    let vertical_cross = n * 3 == w && h == 4 * n;
    Ok(at
        .iter()
        .enumerate()
        .map(|(k, &(fx, fy))| {
            // A vertical cross's -Z is upside down and mirrored (turned 180 degrees).
            let turned = vertical_cross && k == 5;
            let mut pixels = Vec::with_capacity((n * n) as usize);
            for j in 0..n {
                for i in 0..n {
                    let (x, y) = if turned {
                        (n - 1 - i, n - 1 - j)
                    } else {
                        (i, j)
                    };
                    pixels.push(img.pixels[((fy * n + y) * w + fx * n + x) as usize]);
                }
            }
            Rgba32f {
                width: n,
                height: n,
                pixels,
            }
        })
        .collect())
}

/// Load the scene's environment; an error names the `environment.*` key at its place in the
/// scene file, as other scene errors do (it lacked the file:line:col).
pub fn load(scene: &Scene) -> Result<Option<EnvAsset>> {
    load_env(scene).map_err(|e| match e.downcast_ref::<InputError>() {
        Some(InputError(m)) => match keyed(m) {
            Some((key, rest)) => scene.error_at(&key, rest).into(),
            None => e,
        },
        None => e,
    })
}

/// The `environment.*` key an environment error names and the message without it: from
/// "{key}: {what}" or "{path}: {key}: {what}" ("{path}: {what}" then).
fn keyed(m: &str) -> Option<(String, String)> {
    let at = if m.starts_with("environment.") {
        0
    } else {
        m.find(": environment.")? + 2
    };
    let end = at + m[at..].find(": ")?;
    let key = m[at..end].to_string();
    let rest = format!("{}{}", &m[..at], &m[end + 2..]);
    Some((key, rest))
}

fn load_env(scene: &Scene) -> Result<Option<EnvAsset>> {
    let Some(env) = &scene.environment else {
        return Ok(None);
    };
    let file = |p: &Path, key: &str| -> Result<Rgba32f> {
        if crate::ktx::is_container(p) {
            return Ok(ktx_faces(p, key, 1)?.remove(0));
        }
        image_io::load_linear(p).map_err(|e| InputError(format!("{key}: {e}")).into())
    };
    let asset = match &env.source {
        EnvironmentSource::Color(c) => EnvAsset {
            layout: EnvLayout::Color,
            data: None,
            centres: false,
            color: *c,
        },
        EnvironmentSource::CubeFile(p, layout) => EnvAsset {
            layout: EnvLayout::Cube,
            data: Some(match layout {
                Some(layout) => load_cube_file(p, "environment.cube", *layout)?,
                None => load_openexr_cube(p, "environment.cube")?,
            }),
            centres: false,
            color: [0.0; 3],
        },
        EnvironmentSource::Cube6(paths) => {
            let mut faces = Vec::new();
            for (k, p) in paths.iter().enumerate() {
                let key = format!("environment.cube[{k}]");
                let img = file(p, &key)?;
                if img.width != img.height
                    || faces
                        .first()
                        .is_some_and(|f: &Rgba32f| f.width != img.width)
                {
                    return Err(input(
                        p,
                        &key,
                        format!(
                            "cube faces must be square and of one size, this one is {}x{}",
                            img.width, img.height
                        ),
                    ));
                }
                faces.push(img);
            }
            EnvAsset {
                layout: EnvLayout::Cube,
                data: Some(stack_faces(&faces)),
                centres: false,
                color: [0.0; 3],
            }
        }
        EnvironmentSource::Equirect(p) => EnvAsset {
            layout: EnvLayout::Latlong,
            data: Some(TextureData::from_rgba32f(&file(p, "environment.equirect")?)),
            centres: is_exr(p),
            color: [0.0; 3],
        },
        EnvironmentSource::Sky(sky) => EnvAsset {
            layout: EnvLayout::Latlong,
            data: Some(TextureData::from_rgba32f(&super::sky::image(sky))),
            centres: false,
            color: [0.0; 3],
        },
        EnvironmentSource::Sphere(p) => EnvAsset {
            layout: EnvLayout::Sphere,
            data: Some(TextureData::from_rgba32f(&file(p, "environment.sphere")?)),
            centres: false,
            color: [0.0; 3],
        },
    };
    Ok(Some(asset))
}

/// Read an environment map file, its layout from its EXR `envmap` attribute, else from its
/// shape: 1:6 an OpenEXR cube strip, 2:1 a lat-long map, square a sphere map.
pub fn load_file(path: &Path) -> Result<EnvAsset> {
    let img = image_io::load_linear(path)?;
    let kind = image_io::exr_env_kind(path);
    let layout = match kind {
        Some(image_io::EnvKind::Cube) => EnvLayout::Cube,
        Some(image_io::EnvKind::LatLong) => EnvLayout::Latlong,
        None if img.height == 6 * img.width => EnvLayout::Cube,
        None if img.width == 2 * img.height => EnvLayout::Latlong,
        None if img.width == img.height => EnvLayout::Sphere,
        None => {
            return Err(InputError(format!(
                "{}: not an environment map: {}x{} is neither 1:6 (cube), 2:1 (lat-long) nor square (sphere)",
                path.display(),
                img.width,
                img.height
            ))
            .into())
        }
    };
    let data = if layout == EnvLayout::Cube {
        if !is_exr(path) {
            // No key to say the layout with here: a scene's environment.cube_layout can.
            return Err(InputError(format!(
                "{}: a 1:6 cube strip that is not OpenEXR has no standard layout (OpenEXR's or \
                 OpenGL's faces?): render it from a scene with environment.cube_layout, or as six files",
                path.display()
            ))
            .into());
        }
        load_openexr_cube(path, "cube")?
    } else {
        TextureData::from_rgba32f(&img)
    };
    Ok(EnvAsset {
        layout,
        data: Some(data),
        centres: layout == EnvLayout::Latlong && is_exr(path),
        color: [0.0; 3],
    })
}
