//! Environment maps: loading (an OpenEXR cube strip is resampled into Vulkan's cube faces on
//! the CPU, exactly at OpenEXR's pixel positions), the CPU forms of the lookups that
//! shaders/common/envmap.glsl does on the GPU, the frame's environment images and passes,
//! and the `specula envmap` conversion.

use crate::assets::TextureData;
use crate::graph::{mip_count, FrameDesc, ImageDesc, ImageId, PassDesc};
use crate::image_io::{self, Rgba32f};
use crate::passes::envconvert::{ConvertTarget, EnvConvertPass};
use crate::passes::envset::{self, EnvImages};
use crate::passes::mipgen::MipPass;
use crate::scene::{self, EnvironmentSource, Lookup, Scene};
use crate::InputError;
use anyhow::Result;
use ash::vk;
use glam::DVec3;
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

/// Vulkan's cube-face table: the direction through (s, t) in [0, 1] of face f (+X -X +Y -Y +Z -Z).
pub fn vulkan_face_dir(f: usize, s: f64, t: f64) -> DVec3 {
    let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
    match f {
        0 => DVec3::new(1.0, -b, -a),
        1 => DVec3::new(-1.0, -b, a),
        2 => DVec3::new(a, 1.0, b),
        3 => DVec3::new(a, -1.0, -b),
        4 => DVec3::new(a, -b, 1.0),
        _ => DVec3::new(-a, -b, -1.0),
    }
}

/// Vulkan's major-axis selection: (face, s, t).
pub fn vulkan_face_st(r: DVec3) -> (usize, f64, f64) {
    let a = r.abs();
    let (f, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if r.x >= 0.0 {
            (0, -r.z, -r.y, a.x)
        } else {
            (1, r.z, -r.y, a.x)
        }
    } else if a.y >= a.z {
        if r.y >= 0.0 {
            (2, r.x, r.z, a.y)
        } else {
            (3, r.x, -r.z, a.y)
        }
    } else if r.z >= 0.0 {
        (4, r.x, -r.y, a.z)
    } else {
        (5, -r.x, -r.y, a.z)
    };
    (f, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0))
}

/// OpenEXR's `CubeMap::faceAndPixelPosition` then `pixelPosition`: the continuous pixel
/// position (x, y) in the vertical strip of faces of size `n` for direction `r`.
pub fn openexr_cube_pixel(r: DVec3, n: u32) -> (f64, f64) {
    let m = (n.max(1) - 1) as f64;
    let a = r.abs();
    let (face, px, py) = if a.x >= a.y && a.x >= a.z {
        if a.x == 0.0 {
            return (0.0, m);
        }
        (if r.x > 0.0 { 0 } else { 1 }, r.y / a.x, r.z / a.x)
    } else if a.y >= a.z {
        (if r.y > 0.0 { 2 } else { 3 }, r.x / a.y, r.z / a.y)
    } else {
        (if r.z > 0.0 { 4 } else { 5 }, r.x / a.z, r.y / a.z)
    };
    let (pifx, pify) = ((px + 1.0) / 2.0 * m, (py + 1.0) / 2.0 * m);
    let y0 = (face * n) as f64;
    let (x, y) = match face {
        0 => (pify, m - pifx),
        1 => (m - pify, m - pifx),
        2 => (pifx, m - pify),
        3 => (pifx, pify),
        4 => (m - pifx, m - pify),
        _ => (pifx, m - pify),
    };
    (x, y0 + y)
}

/// OpenEXR's lat-long (s, t) in [0, 1] of a direction (s over pixel centres for EXR).
pub fn latlong_st(r: DVec3) -> (f64, f64) {
    let r = r.normalize();
    let s = if r.x == 0.0 && r.z == 0.0 {
        0.5
    } else {
        0.5 - r.x.atan2(r.z) / (2.0 * std::f64::consts::PI)
    };
    (s, r.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI)
}

/// The sphere map's (s, t) (see envmap.glsl); straight back gives (1, 1/2), on the rim.
pub fn sphere_st(r: DVec3) -> (f64, f64) {
    let e = DVec3::new(r.x, r.y, -r.z).normalize();
    let m = (e.x * e.x + e.y * e.y + (e.z - 1.0) * (e.z - 1.0)).sqrt();
    if m < 1e-7 {
        return (1.0, 0.5);
    }
    (e.x / (2.0 * m) + 0.5, 0.5 - e.y / (2.0 * m))
}

/// Bilinear sample of `img` at continuous pixel position (x, y) (pixel centres at integers),
/// clamped to the rectangle [x0, x1] x [y0, y1] of pixel indices.
fn bilinear(img: &Rgba32f, x: f64, y: f64, rect: (u32, u32, u32, u32)) -> [f32; 4] {
    let (x0, y0, x1, y1) = rect;
    let x = x.clamp(x0 as f64, x1 as f64);
    let y = y.clamp(y0 as f64, y1 as f64);
    let (ix, iy) = (x.floor() as u32, y.floor() as u32);
    let (fx, fy) = (x - ix as f64, y - iy as f64);
    let (jx, jy) = ((ix + 1).min(x1), (iy + 1).min(y1));
    let p = |x: u32, y: u32| img.pixels[(y * img.width + x) as usize];
    let mut out = [0.0; 4];
    for (c, o) in out.iter_mut().enumerate() {
        let v = (1.0 - fx) * (1.0 - fy) * p(ix, iy)[c] as f64
            + fx * (1.0 - fy) * p(jx, iy)[c] as f64
            + (1.0 - fx) * fy * p(ix, jy)[c] as f64
            + fx * fy * p(jx, jy)[c] as f64;
        *o = v as f32;
    }
    out
}

/// Resample an OpenEXR cube strip (n x 6n) into six Vulkan faces of n x n, each texel read
/// at the pixel position OpenEXR gives its direction (bilinear within that face).
pub fn openexr_cube_to_vulkan(strip: &Rgba32f) -> Vec<Rgba32f> {
    let n = strip.width;
    (0..6)
        .map(|f| {
            let mut pixels = Vec::with_capacity((n * n) as usize);
            for j in 0..n {
                for i in 0..n {
                    let s = (i as f64 + 0.5) / n as f64;
                    let t = (j as f64 + 0.5) / n as f64;
                    let r = vulkan_face_dir(f, s, t);
                    let (x, y) = openexr_cube_pixel(r, n);
                    let face = (y / n as f64).floor().clamp(0.0, 5.0) as u32;
                    pixels.push(bilinear(
                        strip,
                        x,
                        y,
                        (0, face * n, n - 1, face * n + n - 1),
                    ));
                }
            }
            Rgba32f {
                width: n,
                height: n,
                pixels,
            }
        })
        .collect()
}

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

/// Load an OpenEXR cube strip as six Vulkan faces.
pub fn load_openexr_cube(path: &Path, key: &str) -> Result<TextureData> {
    let img = image_io::load_linear(path).map_err(|e| InputError(format!("{key}: {e}")))?;
    if img.height != 6 * img.width || img.width == 0 {
        return Err(input(
            path,
            key,
            format!(
                "a cube map is six square faces stacked vertically, {}x{} is not",
                img.width, img.height
            ),
        ));
    }
    Ok(stack_faces(&openexr_cube_to_vulkan(&img)))
}

/// Load the scene's environment.
pub fn load(scene: &Scene) -> Result<Option<EnvAsset>> {
    let Some(env) = &scene.environment else {
        return Ok(None);
    };
    let file = |p: &Path, key: &str| -> Result<Rgba32f> {
        image_io::load_linear(p).map_err(|e| InputError(format!("{key}: {e}")).into())
    };
    let asset = match &env.source {
        EnvironmentSource::Color(c) => EnvAsset {
            layout: envset::LAYOUT_COLOR,
            data: None,
            centres: false,
            color: *c,
        },
        EnvironmentSource::CubeExr(p) => EnvAsset {
            layout: envset::LAYOUT_CUBE,
            data: Some(load_openexr_cube(p, "environment.cube")?),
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
                layout: envset::LAYOUT_CUBE,
                data: Some(stack_faces(&faces)),
                centres: false,
                color: [0.0; 3],
            }
        }
        EnvironmentSource::Equirect(p) => EnvAsset {
            layout: envset::LAYOUT_LATLONG,
            data: Some(TextureData::from_rgba32f(&file(p, "environment.equirect")?)),
            centres: is_exr(p),
            color: [0.0; 3],
        },
        EnvironmentSource::Sphere(p) => EnvAsset {
            layout: envset::LAYOUT_SPHERE,
            data: Some(TextureData::from_rgba32f(&file(p, "environment.sphere")?)),
            centres: false,
            color: [0.0; 3],
        },
    };
    Ok(Some(asset))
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

/// What a pass of the environment does (see [`declare`]).
#[derive(Clone, Debug, PartialEq)]
pub enum EnvRole {
    /// Upload the environment's own map (`dummy: false`) or a 1x1 black dummy.
    Upload { image: ImageId, dummy: bool },
    Convert {
        target: ImageId,
        kind: ConvertTarget,
        source: EnvImages,
    },
    /// Mip `level` of `image` by a blit.
    Mip(ImageId, u32),
}

/// The environment's images in a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvLayout {
    /// What the shading and background passes bind.
    pub images: EnvImages,
    /// The environment's own layout (envset::LAYOUT_*).
    pub own: u32,
    pub uniforms: envset::EnvUniforms,
    /// Whether some material reflects it (the shading pass binds it).
    pub shade: bool,
    pub show: bool,
}

/// Declare the environment's images and their upload, conversion and mip passes: only the
/// layouts the background and the materials' lookups read. None without an environment or
/// with nothing reading it.
pub fn declare(
    desc: &mut FrameDesc,
    scene: &Scene,
    asset: Option<&EnvAsset>,
    passes: &mut Vec<(PassDesc, EnvRole)>,
) -> Option<EnvLayout> {
    let env = scene.environment.as_ref()?;
    let asset = asset?;
    let lookups: Vec<u32> = scene
        .materials
        .iter()
        .map(|m| material_reflection(scene, m)[1] as u32)
        .filter(|&c| c != 0)
        .collect();
    let shade = !lookups.is_empty();
    if !shade && !env.show {
        return None;
    }
    let mut needed = [false; 4];
    for &c in &lookups {
        if c < 4 {
            needed[c as usize] = true;
        }
    }
    if env.show {
        needed[asset.layout as usize] = true;
    }
    needed[0] = false;
    let mut add_upload = |desc: &mut FrameDesc, d: ImageDesc, dummy: bool| {
        let id = desc.add_image(d);
        let up = crate::passes::upload::UploadPass::declare(desc, id);
        passes.push((up, EnvRole::Upload { image: id, dummy }));
        id
    };
    let dummy2d = add_upload(
        desc,
        ImageDesc::transient("environment dummy 2d", TextureData::WHITE_FORMAT, 1, 1),
        true,
    );
    let dummycube = add_upload(
        desc,
        ImageDesc::transient("environment dummy cube", TextureData::WHITE_FORMAT, 1, 1).cube(),
        true,
    );
    let mut images = EnvImages {
        cube: dummycube,
        latlong: dummy2d,
        sphere: dummy2d,
    };
    let fmt = vk::Format::R16G16B16A16_SFLOAT;
    let mut own_dims = (1, 1);
    if let Some(data) = &asset.data {
        own_dims = (data.width, data.height);
        let name = match asset.layout {
            envset::LAYOUT_CUBE => "environment cube",
            envset::LAYOUT_LATLONG => "environment lat-long",
            _ => "environment sphere",
        };
        let mut d = ImageDesc::transient(name, data.format, data.width, data.height)
            .with_mips(mip_count(data.width, data.height));
        if asset.layout == envset::LAYOUT_CUBE {
            d = d.cube();
        }
        let id = add_upload(desc, d, false);
        mip_passes(desc, id, passes);
        match asset.layout {
            envset::LAYOUT_CUBE => images.cube = id,
            envset::LAYOUT_LATLONG => images.latlong = id,
            _ => images.sphere = id,
        }
    }
    let source = images;
    let (w, h) = own_dims;
    for code in [
        envset::LAYOUT_CUBE,
        envset::LAYOUT_LATLONG,
        envset::LAYOUT_SPHERE,
    ] {
        if !needed[code as usize] || code == asset.layout || asset.data.is_none() {
            continue;
        }
        let (name, tw, th) = match (code, asset.layout) {
            (envset::LAYOUT_CUBE, envset::LAYOUT_LATLONG) => ("environment cube", h / 2, h / 2),
            (envset::LAYOUT_CUBE, _) => ("environment cube", w / 2, w / 2),
            (envset::LAYOUT_LATLONG, envset::LAYOUT_CUBE) => ("environment lat-long", 4 * w, 2 * w),
            (envset::LAYOUT_LATLONG, _) => ("environment lat-long", 2 * w, w),
            (_, envset::LAYOUT_CUBE) => ("environment sphere", 2 * w, 2 * w),
            _ => ("environment sphere", h, h),
        };
        let (tw, th) = (tw.max(1), th.max(1));
        let mut d = ImageDesc::transient(name, fmt, tw, th).with_mips(mip_count(tw, th));
        if code == envset::LAYOUT_CUBE {
            d = d.cube();
        }
        let id = desc.add_image(d);
        let kinds: Vec<ConvertTarget> = match code {
            envset::LAYOUT_CUBE => (0..6).map(ConvertTarget::CubeFace).collect(),
            envset::LAYOUT_LATLONG => vec![ConvertTarget::Latlong { centres: false }],
            _ => vec![ConvertTarget::Sphere],
        };
        for kind in kinds {
            let p = EnvConvertPass::declare(desc, id, kind, &source);
            passes.push((
                p,
                EnvRole::Convert {
                    target: id,
                    kind,
                    source,
                },
            ));
        }
        mip_passes(desc, id, passes);
        match code {
            envset::LAYOUT_CUBE => images.cube = id,
            envset::LAYOUT_LATLONG => images.latlong = id,
            _ => images.sphere = id,
        }
    }
    let centres = images.latlong == source.latlong && asset.centres;
    Some(EnvLayout {
        images,
        own: asset.layout,
        uniforms: envset::EnvUniforms {
            color: [
                asset.color[0],
                asset.color[1],
                asset.color[2],
                asset.layout as f32,
            ],
            params: [f32::from(u8::from(centres)), 0.0, 0.0, 0.0],
            ..Default::default()
        },
        shade,
        show: env.show,
    })
}

fn mip_passes(desc: &FrameDesc, id: ImageId, passes: &mut Vec<(PassDesc, EnvRole)>) {
    for (p, m) in MipPass::declare_chain(desc, id) {
        passes.push((p, EnvRole::Mip(m.image, m.level)));
    }
}

/// The pass object for an environment role.
pub fn build_pass(
    gpu: &crate::vk::Gpu,
    desc: &FrameDesc,
    role: &EnvRole,
    assets: &crate::assets::Assets,
) -> Result<Box<dyn crate::graph::execute::Pass>> {
    let asset = assets.environment.as_ref();
    build_pass_for(gpu, desc, role, asset)
}

fn build_pass_for(
    gpu: &crate::vk::Gpu,
    desc: &FrameDesc,
    role: &EnvRole,
    asset: Option<&EnvAsset>,
) -> Result<Box<dyn crate::graph::execute::Pass>> {
    use crate::passes::upload::UploadPass;
    Ok(match role {
        EnvRole::Upload { image, dummy } => {
            let d = desc.image(*image);
            let bytes = if *dummy {
                vec![0u8; 4 * d.layers as usize]
            } else {
                asset
                    .and_then(|a| a.data.as_ref())
                    .expect("environment data")
                    .bytes
                    .clone()
            };
            Box::new(UploadPass::new(
                gpu,
                *image,
                d.layers,
                &bytes,
                &format!("staging {}", d.name),
            )?)
        }
        EnvRole::Mip(image, level) => {
            if !crate::passes::mipgen::can_blit_linear(
                gpu.format_features(desc.image(*image).format),
            ) {
                anyhow::bail!("the device cannot build mips of the environment by linear blits");
            }
            Box::new(MipPass {
                image: *image,
                level: *level,
            })
        }
        EnvRole::Convert {
            target,
            kind,
            source,
        } => {
            let layout = asset.map_or(envset::LAYOUT_COLOR, |a| a.layout);
            let centres = asset.is_some_and(|a| a.centres);
            let uniforms = envset::EnvUniforms {
                color: [0.0, 0.0, 0.0, layout as f32],
                params: [f32::from(u8::from(centres)), 0.0, 0.0, 0.0],
                ..Default::default()
            };
            let set = envset::EnvSet::new(gpu, *source, uniforms)?;
            Box::new(EnvConvertPass::new(
                gpu,
                *target,
                desc.image(*target).format,
                *kind,
                layout,
                set,
            )?)
        }
    })
}

/// The layouts `specula envmap --to` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToLayout {
    Cube,
    Latlong,
    Sphere,
}

/// Read an environment map file, its layout from its EXR `envmap` attribute, else from its
/// shape: 1:6 an OpenEXR cube strip, 2:1 a lat-long map, square a sphere map.
pub fn load_file(path: &Path) -> Result<EnvAsset> {
    let img = image_io::load_linear(path)?;
    let kind = image_io::exr_env_kind(path);
    let layout = match kind {
        Some(image_io::EnvKind::Cube) => envset::LAYOUT_CUBE,
        Some(image_io::EnvKind::LatLong) => envset::LAYOUT_LATLONG,
        None if img.height == 6 * img.width => envset::LAYOUT_CUBE,
        None if img.width == 2 * img.height => envset::LAYOUT_LATLONG,
        None if img.width == img.height => envset::LAYOUT_SPHERE,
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
    let data = if layout == envset::LAYOUT_CUBE {
        load_openexr_cube(path, "cube")?
    } else {
        TextureData::from_rgba32f(&img)
    };
    Ok(EnvAsset {
        layout,
        data: Some(data),
        centres: layout == envset::LAYOUT_LATLONG && is_exr(path),
        color: [0.0; 3],
    })
}

/// Convert `asset` into `to` on the GPU: a cube comes back as an OpenEXR strip (n x 6n), a
/// lat-long map with OpenEXR's pixel positions when `exr_latlong`. `size` is the face size
/// (cube), the height (lat-long) or the side (sphere); by default it keeps the resolution.
pub fn convert(
    gpu: &crate::vk::Gpu,
    asset: &EnvAsset,
    to: ToLayout,
    size: Option<u32>,
    exr_latlong: bool,
) -> Result<Rgba32f> {
    use crate::graph::execute::{Executor, Pass};
    use crate::passes::output::{readback_buffer, OutputPass};
    let data = asset.data.as_ref().expect("a map");
    let (w, h) = (data.width, data.height);
    let default = match (asset.layout, to) {
        (envset::LAYOUT_CUBE, ToLayout::Cube) => w,
        (envset::LAYOUT_CUBE, ToLayout::Latlong) => 2 * w,
        (envset::LAYOUT_CUBE, ToLayout::Sphere) => 2 * w,
        (envset::LAYOUT_LATLONG, ToLayout::Cube) => h / 2,
        (envset::LAYOUT_LATLONG, _) => h,
        (_, ToLayout::Cube) => w / 2,
        (_, ToLayout::Latlong) => w / 2,
        _ => w,
    };
    let n = size.unwrap_or(default).max(1);
    if n > 8192 {
        return Err(InputError(format!("--size: at most 8192, got {n}")).into());
    }
    let (tw, th, kind) = match to {
        ToLayout::Cube => (n, 6 * n, ConvertTarget::OpenexrCube),
        ToLayout::Latlong => (
            2 * n,
            n,
            ConvertTarget::Latlong {
                centres: exr_latlong,
            },
        ),
        ToLayout::Sphere => (n, n, ConvertTarget::Sphere),
    };
    let mut desc = FrameDesc::new();
    let mut passes = Vec::new();
    let env = declare_source(&mut desc, asset, &mut passes);
    let target = desc.add_image(ImageDesc::transient(
        "envmap target",
        vk::Format::R32G32B32A32_SFLOAT,
        tw,
        th,
    ));
    let p = EnvConvertPass::declare(&desc, target, kind, &env);
    passes.push((
        p,
        EnvRole::Convert {
            target,
            kind,
            source: env,
        },
    ));
    let mut objects: Vec<Box<dyn Pass>> = Vec::new();
    for (p, r) in &passes {
        desc.add_pass(p.clone());
        objects.push(build_pass_for(gpu, &desc, r, Some(asset))?);
    }
    desc.add_pass(OutputPass::declare(&desc, target));
    let buffer = readback_buffer(gpu, &desc, target)?;
    objects.push(Box::new(OutputPass {
        image: target,
        buffer: buffer.handle,
    }));
    let plan = crate::graph::compile(&desc)?;
    if cfg!(debug_assertions) {
        if let Err(problems) = crate::graph::check_hazards(&desc, &plan) {
            anyhow::bail!("the envmap plan has hazards:\n{}", problems.join("\n"));
        }
    }
    let exec = Executor::new(gpu, &desc, &plan)?;
    let run = exec.run(gpu, &desc, &plan, &objects);
    let out = run.map(|_| {
        crate::render::decode_texels(vk::Format::R32G32B32A32_SFLOAT, tw, th, buffer.bytes())
    });
    unsafe {
        let _ = gpu.device.device_wait_idle();
    }
    for o in objects {
        o.destroy(gpu);
    }
    gpu.destroy_buffer(buffer);
    exec.destroy(gpu);
    out
}

/// The source map's image (uploaded, mipmapped) and 1x1 dummies in the other slots.
fn declare_source(
    desc: &mut FrameDesc,
    asset: &EnvAsset,
    passes: &mut Vec<(PassDesc, EnvRole)>,
) -> EnvImages {
    let data = asset.data.as_ref().expect("a map");
    let mut add_upload = |desc: &mut FrameDesc, d: ImageDesc, dummy: bool| {
        let id = desc.add_image(d);
        let up = crate::passes::upload::UploadPass::declare(desc, id);
        passes.push((up, EnvRole::Upload { image: id, dummy }));
        id
    };
    let dummy2d = add_upload(
        desc,
        ImageDesc::transient("dummy 2d", TextureData::WHITE_FORMAT, 1, 1),
        true,
    );
    let dummycube = add_upload(
        desc,
        ImageDesc::transient("dummy cube", TextureData::WHITE_FORMAT, 1, 1).cube(),
        true,
    );
    let mut d = ImageDesc::transient("envmap source", data.format, data.width, data.height)
        .with_mips(mip_count(data.width, data.height));
    if asset.layout == envset::LAYOUT_CUBE {
        d = d.cube();
    }
    let id = add_upload(desc, d, false);
    mip_passes(desc, id, passes);
    let mut images = EnvImages {
        cube: dummycube,
        latlong: dummy2d,
        sphere: dummy2d,
    };
    match asset.layout {
        envset::LAYOUT_CUBE => images.cube = id,
        envset::LAYOUT_LATLONG => images.latlong = id,
        _ => images.sphere = id,
    }
    images
}

/// The cube face size of object `i`'s mirror pre-pass, when it is a curved mirror: the
/// material's `mirror_size`, else twice its radius on screen in pixels, rounded up to a power
/// of two, within [16, 512].
pub fn mirror_face_size(scene: &Scene, i: usize) -> Option<u32> {
    let o = &scene.objects[i];
    let m = &scene.materials[o.material?];
    if m.reflect != scene::Reflect::Mirror || m.reflectivity <= 0.0 {
        return None;
    }
    if matches!(
        o.shape,
        scene::Shape::Builtin(scene::MeshKind::Plane | scene::MeshKind::Quad)
    ) {
        return None;
    }
    if m.mirror_size > 0 {
        return Some(m.mirror_size);
    }
    let model = o.model_matrix(0.0);
    let centre = model.transform_point3(glam::Vec3::ZERO);
    let radius = (0..3)
        .map(|k| model.col(k).truncate().length())
        .fold(0.0f32, f32::max);
    let dist = (centre - glam::Vec3::from(scene.camera.position))
        .length()
        .max(radius * 1.01);
    let half = (scene.camera.fov_y.to_radians() / 2.0).tan();
    let px = (radius / dist) / half * scene.output.height as f32 / 2.0;
    Some(
        ((2.0 * px).ceil().max(1.0) as u32)
            .next_power_of_two()
            .clamp(16, 512),
    )
}

/// The limits of a flat mirror's pre-pass image, per side (and never above the output's).
pub const FLAT_MIRROR_SIZE: (u32, u32) = (16, 2048);

/// A flat mirror's pre-pass: the camera mirrored in the object's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatMirrorView {
    /// The camera's view composed with the reflection in the plane (it flips the winding).
    pub view: glam::Mat4,
    /// The camera's projection, its near plane moved onto the mirror (oblique, so nothing
    /// behind the mirror is drawn) and cropped to the mirror's rectangle on screen.
    pub proj: glam::Mat4,
    /// `proj` without the oblique near plane: the same pixel rays, for the sky pass, which
    /// reconstructs them from depths 1 and 0 (the oblique far plane can lie behind the eye).
    pub ray_proj: glam::Mat4,
    /// The mirrored eye (lighting and fog see the reflected ray's whole length from it).
    pub eye: glam::Vec3,
    pub width: u32,
    pub height: u32,
}

/// The pre-pass view of object `i` when it is a flat mirror (`plane` or `quad` with
/// `reflect = "mirror"`): its image covers the mirror's bounding rectangle on screen at the
/// output's resolution, each side within [`FLAT_MIRROR_SIZE`] and the output's.
pub fn flat_mirror_view(scene: &Scene, i: usize) -> Option<FlatMirrorView> {
    use glam::{Mat4, Vec3, Vec4};
    let o = &scene.objects[i];
    let m = &scene.materials[o.material?];
    if m.reflect != scene::Reflect::Mirror || m.reflectivity <= 0.0 {
        return None;
    }
    let (normal, corners) = match o.shape {
        scene::Shape::Builtin(scene::MeshKind::Plane) => (
            Vec3::Y,
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| Vec3::new(x, 0.0, z)),
        ),
        scene::Shape::Builtin(scene::MeshKind::Quad) => (
            Vec3::Z,
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| Vec3::new(x, y, 0.0)),
        ),
        _ => return None,
    };
    let model = o.model_matrix(0.0);
    let p0 = model.transform_point3(Vec3::ZERO);
    let eye = Vec3::from(scene.camera.position);
    let mut n = (o.normal_matrix(0.0) * normal).normalize();
    if n.dot(eye - p0) < 0.0 {
        n = -n; // seen from its back: the reflection is of the side the camera is on
    }
    // p -> p - 2 (n . (p - p0)) n
    let reflect = Mat4::from_cols(
        (Vec3::X - 2.0 * n.x * n).extend(0.0),
        (Vec3::Y - 2.0 * n.y * n).extend(0.0),
        (Vec3::Z - 2.0 * n.z * n).extend(0.0),
        (2.0 * n.dot(p0) * n).extend(1.0),
    );
    let (cam_view, cam_proj) = crate::render::camera_matrices(scene);
    let view = cam_view * reflect;
    let mut proj = oblique_near(cam_proj, view, n.extend(-n.dot(p0)), scene);
    // The mirror's rectangle in normalised device coordinates (points on the plane project
    // alike from both cameras); the whole view where a corner is behind the camera.
    let vp = cam_proj * cam_view;
    let mut lo = glam::Vec2::splat(1.0);
    let mut hi = glam::Vec2::splat(-1.0);
    let mut whole = false;
    for c in corners {
        let clip = vp * model.transform_point3(c).extend(1.0);
        if clip.w <= 1e-6 {
            whole = true;
            break;
        }
        let ndc = clip.truncate().truncate() / clip.w;
        lo = lo.min(ndc);
        hi = hi.max(ndc);
    }
    lo = lo.max(glam::Vec2::splat(-1.0));
    hi = hi.min(glam::Vec2::splat(1.0));
    // Off screen: nothing reads the image, so it gets the smallest size.
    let off_screen = !whole && (hi.x <= lo.x || hi.y <= lo.y);
    if whole || off_screen {
        (lo, hi) = (glam::Vec2::splat(-1.0), glam::Vec2::splat(1.0));
    }
    let (c, s) = ((lo + hi) / 2.0, 2.0 / (hi - lo));
    let crop = Mat4::from_cols(
        Vec4::new(s.x, 0.0, 0.0, 0.0),
        Vec4::new(0.0, s.y, 0.0, 0.0),
        Vec4::Z,
        Vec4::new(-s.x * c.x, -s.y * c.y, 0.0, 1.0),
    );
    proj = crop * proj;
    let ray_proj = crop * cam_proj;
    let side = |extent: f32, out: u32| {
        let (min, max) = FLAT_MIRROR_SIZE;
        let max = max.min(out);
        let px = if off_screen {
            0.0
        } else {
            extent / 2.0 * out as f32
        };
        (px.ceil() as u32).clamp(min.min(max), max)
    };
    let (mut width, mut height) = (
        side(hi.x - lo.x, scene.output.width),
        side(hi.y - lo.y, scene.output.height),
    );
    if m.mirror_size > 0 {
        // The scene's size for the longer side, the rectangle's aspect kept.
        let k = m.mirror_size as f32 / width.max(height) as f32;
        width = ((width as f32 * k).round() as u32).max(1);
        height = ((height as f32 * k).round() as u32).max(1);
    }
    Some(FlatMirrorView {
        view,
        proj,
        ray_proj,
        eye: reflect.transform_point3(eye),
        width,
        height,
    })
}

/// `proj` (reversed Z) with its near plane on the world plane `plane` (visible where
/// plane . p >= 0) seen through `view`, Lengyel's oblique frustum: depth 1 on the plane, more
/// behind it (clipped), and the far plane through the far corner on the visible side.
fn oblique_near(
    proj: glam::Mat4,
    view: glam::Mat4,
    plane: glam::Vec4,
    scene: &Scene,
) -> glam::Mat4 {
    use glam::Vec4;
    let c = view.inverse().transpose() * plane;
    let ty = (scene.camera.fov_y.to_radians() / 2.0).tan();
    let tx = ty * scene.output.width as f32 / scene.output.height as f32;
    let far = scene.camera.far;
    let q = Vec4::new(c.x.signum() * far * tx, c.y.signum() * far * ty, -far, 1.0);
    let t = proj.transpose();
    let cq = c.dot(q);
    if cq <= 0.0 {
        return proj; // nothing of the far plane is in front of the mirror: keep the frustum
    }
    // clip z = w - a (c . p): 0 <= z <= w keeps c . p >= 0, up to the far plane through q.
    let a = t.w_axis.dot(q) / cq;
    let mut t = t;
    t.z_axis = t.w_axis - a * c;
    t.transpose()
}

/// The centre of object `i` in world space.
pub fn object_centre(scene: &Scene, i: usize) -> glam::Vec3 {
    scene.objects[i]
        .model_matrix(0.0)
        .transform_point3(glam::Vec3::ZERO)
}

/// View and projection of cube face `f` seen from `eye` (Vulkan's face table, drawn with the
/// shading pass's y-flipped viewport; the view is mirrored, so front faces flip).
pub fn cube_face_matrices(
    eye: glam::Vec3,
    f: u32,
    near: f32,
    far: f32,
) -> (glam::Mat4, glam::Mat4) {
    use glam::{Mat4, Vec3, Vec4};
    let (r, u, fwd) = match f {
        0 => (Vec3::new(0.0, 0.0, -1.0), Vec3::Y, Vec3::X),
        1 => (Vec3::Z, Vec3::Y, -Vec3::X),
        2 => (Vec3::X, Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
        3 => (Vec3::X, Vec3::Z, -Vec3::Y),
        4 => (Vec3::X, Vec3::Y, Vec3::Z),
        _ => (-Vec3::X, Vec3::Y, -Vec3::Z),
    };
    let rot = Mat4::from_cols(
        Vec4::new(r.x, u.x, -fwd.x, 0.0),
        Vec4::new(r.y, u.y, -fwd.y, 0.0),
        Vec4::new(r.z, u.z, -fwd.z, 0.0),
        Vec4::W,
    );
    let view = rot * Mat4::from_translation(-eye);
    let proj = Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, far, near);
    (view, proj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_mirror_view_clips_at_the_plane_and_mirrors_the_eye() {
        let scene = crate::scene::parse_str(
            "[camera]\nposition = [0.5, 2.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\nreflect = \"mirror\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"plane\"\nmaterial = \"m\"\nscale = 2.0\n",
            Path::new("inline.toml"),
        )
        .unwrap();
        let v = flat_mirror_view(&scene, 0).expect("a flat mirror");
        assert!((v.eye - glam::Vec3::new(0.5, -2.0, 4.0)).length() < 1e-5);
        assert!(
            v.view.determinant() < 0.0,
            "a mirrored view flips the winding"
        );
        let depth = |p: glam::Vec3| {
            let c = v.proj * v.view * p.extend(1.0);
            c.z / c.w
        };
        // Reversed Z: on the plane depth 1 (the near plane), above it in [0, 1), below it
        // past the near plane (clipped).
        assert!((depth(glam::Vec3::new(0.3, 0.0, -0.5)) - 1.0).abs() < 1e-4);
        for y in [0.1, 1.0, 5.0] {
            let d = depth(glam::Vec3::new(0.0, y, 0.0));
            assert!((0.0..1.0).contains(&d), "y = {y}: {d}");
        }
        assert!(depth(glam::Vec3::new(0.0, -0.2, 0.0)) > 1.0);
        // Points on the mirror project inside the cropped image.
        for p in [
            glam::Vec3::new(-2.0, 0.0, -2.0),
            glam::Vec3::new(2.0, 0.0, 2.0),
        ] {
            let c = v.proj * v.view * p.extend(1.0);
            assert!(
                c.x.abs() <= c.w * 1.0001 && c.y.abs() <= c.w * 1.0001,
                "{c}"
            );
        }
        assert!(v.width >= 16 && v.width <= scene.output.width);
        assert!(v.height >= 16 && v.height <= scene.output.height);
        // In front of the camera but far to its right: off screen, the smallest image.
        let mut away = scene.clone();
        away.objects[0].translate = [30.0, 0.0, -20.0];
        let v = flat_mirror_view(&away, 0).expect("a flat mirror");
        assert_eq!((v.width, v.height), (16, 16));
    }
}
