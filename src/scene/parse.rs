//! TOML -> serde types (every table `deny_unknown_fields`, every default the
//! contract's) -> `Scene` (names resolved, paths resolved and checked).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::scene::error::{ErrorKind, SceneError};
use crate::scene::overrides::apply_override_key;
use crate::scene::raw::*;
use crate::scene::spans::{join_key, DocIndex, Lines, SpanMap};
use crate::scene::types::*;
use crate::scene::validate;

// ---------------------------------------------------------------------------
// Entry point.

/// Parse, convert and validate; `check_files`: whether the files the scene
/// names must exist (tests of the format itself turn it off).
pub(crate) fn parse_scene(text: &str, path: &Path, check_files: bool) -> Result<Scene, SceneError> {
    let lines = Lines::new(text);
    let (doc, errors) = toml::de::DeTable::parse_recoverable(text);
    let index = DocIndex::build(doc.get_ref());
    if let Some(e) = errors.first() {
        let span = e.span().unwrap_or(0..0);
        let offset = span.start;
        let key = index.entry_near(&span, &lines).unwrap_or_default();
        return Err(SceneError::at(
            path,
            Some(lines.pos(offset)),
            &key,
            ErrorKind::Syntax,
            format!("TOML syntax error: {}", e.message()),
        ));
    }
    let spans = index.span_map(&lines);
    let raw: RawScene = toml::from_str(text).map_err(|e| serde_error(&e, path, &index, &lines))?;
    let ctx = Ctx {
        path,
        base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        spans: &spans,
        check_files,
    };
    let mut scene = convert(raw, &ctx)?;
    validate::validate(&scene)?;
    if !scene.composite.is_empty() {
        step_renders(text, &mut scene, &ctx)?;
    }
    // A safety net behind the range checks: no `nan`/`inf` literal anywhere.
    if let Some((key, offset, literal)) = index.non_finite.first() {
        return Err(SceneError::at(
            path,
            Some(lines.pos(*offset)),
            key,
            ErrorKind::Range,
            format!("must be finite, got {literal}"),
        ));
    }
    Ok(scene)
}

/// `[[composite]]`: each accum or load step's render, the file's table without its
/// `[[composite]]` entries and with the step's `set` overrides (the `--set` syntax) applied,
/// built as the file itself is (deserialised, converted, validated: a scene value, not TOML
/// written out again), so a bad override is bad input before anything renders. Errors
/// name `composite[i].set` and say which override or key failed.
fn step_renders(text: &str, scene: &mut Scene, ctx: &Ctx<'_>) -> Result<(), SceneError> {
    let path = ctx.path;
    let mut base = toml::from_str::<toml::Table>(text).map_err(|e| {
        SceneError::at(
            path,
            None,
            "composite",
            ErrorKind::Syntax,
            e.message().to_string(),
        )
    })?;
    base.remove("composite");
    let output = (scene.output.width, scene.output.height);
    for (i, step) in scene.composite.iter_mut().enumerate() {
        if !matches!(step.op, CompositeOp::Accum | CompositeOp::Load) {
            continue;
        }
        let key = format!("composite[{i}].set");
        let err =
            |m: String| SceneError::at(path, ctx.spans.locate(&key), &key, ErrorKind::Range, m);
        let mut table = base.clone();
        let mut set = Vec::new();
        for spec in &step.sets {
            set.push(apply_override_key(&mut table, spec).map_err(err)?);
        }
        // A render with a composite of its own would nest MAX_COMPOSITE_STEPS renders a
        // level, past the step cap: composites do not nest.
        if table.contains_key("composite") {
            return Err(err(
                "a step's render cannot have a composite of its own (composites do not nest)"
                    .into(),
            ));
        }
        let sub = step_render(table, &set, ctx).map_err(|e| {
            err(format!(
                "the render with these overrides: {}: {}",
                e.key, e.message
            ))
        })?;
        if (sub.output.width, sub.output.height) != output {
            return Err(err(
                "a render must keep the output size (the buffer is one size)".into(),
            ));
        }
        step.scene = Some(Box::new(sub));
    }
    Ok(())
}

/// One step's render from its table (`set`: the keys its overrides set, which a type error
/// in it is about: the file's own keys were read once already).
fn step_render(table: toml::Table, set: &[String], ctx: &Ctx<'_>) -> Result<Scene, SceneError> {
    let at = |key: &str, kind, message| SceneError::at(ctx.path, None, key, kind, message);
    if let Some(key) = non_finite(&toml::Value::Table(table.clone()), String::new()) {
        return Err(at(&key, ErrorKind::Range, "must be finite".into()));
    }
    let raw = RawScene::deserialize(table).map_err(|e| {
        let (kind, message, field) = humanize(e.message());
        // The path toml names ("in `output.width`"), without array indices; the override
        // that set a key under it, with them.
        let shown = e.to_string();
        let within = shown
            .lines()
            .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`'))
            .unwrap_or_default()
            .to_string();
        let unindexed = |k: &str| {
            let mut out = String::new();
            let mut depth = 0;
            for c in k.chars() {
                match c {
                    '[' => depth += 1,
                    ']' => depth -= 1,
                    c if depth == 0 => out.push(c),
                    _ => {}
                }
            }
            out
        };
        let key = set
            .iter()
            .rev()
            .find(|k| unindexed(k).starts_with(&within))
            .cloned()
            .unwrap_or(within);
        let key = match field {
            Some(f) => join_key(&key, &f),
            None => key,
        };
        at(&key, kind, message)
    })?;
    let sub = convert(raw, ctx)?;
    validate::validate(&sub)?;
    Ok(sub)
}

/// The first float in `v` that is not finite (`nan`, `inf` from an override), by key.
fn non_finite(v: &toml::Value, key: String) -> Option<String> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => Some(key),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| non_finite(v, join_key(&key, k))),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, v)| non_finite(v, format!("{key}[{i}]"))),
        _ => None,
    }
}

/// A serde error -> one line at the key its span points to, in our words.
fn serde_error(
    e: &toml::de::Error,
    path: &Path,
    index: &DocIndex,
    lines: &Lines<'_>,
) -> SceneError {
    let entry = e.span().and_then(|s| index.entry_for_span(&s));
    let (mut key, pos) = match entry {
        Some(en) => (en.path.clone(), Some(lines.pos(en.offset()))),
        None => (String::new(), e.span().map(|s| lines.pos(s.start))),
    };
    let (kind, message, field) = humanize(e.message());
    if let Some(field) = field {
        key = join_key(&key, &field);
    }
    SceneError::at(path, pos, &key, kind, message)
}

/// serde's phrasing -> ours; a `missing field` also names the field.
fn humanize(msg: &str) -> (ErrorKind, String, Option<String>) {
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let names: Vec<&str> = rest.split('`').skip(2).step_by(2).collect();
        let message = if names.is_empty() {
            "unknown key (this table has no keys)".to_string()
        } else {
            format!("unknown key (expected one of {})", names.join(", "))
        };
        return (ErrorKind::UnknownKey, message, None);
    }
    if let Some(rest) = msg.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or_default().to_string();
        return (
            ErrorKind::MissingKey,
            "missing (required)".into(),
            Some(field),
        );
    }
    if let Some(rest) = msg.strip_prefix("invalid type: ") {
        if let Some((got, expected)) = rest.split_once(", expected ") {
            return (
                ErrorKind::WrongType,
                format!(
                    "wrong type: expected {}, got {}",
                    expected_words(expected),
                    got_words(got)
                ),
                None,
            );
        }
    }
    if let Some(rest) = msg.strip_prefix("invalid value: ") {
        if let Some((got, expected)) = rest.split_once(", expected ") {
            return (
                ErrorKind::Range,
                format!(
                    "out of range: expected {}, got {}",
                    expected_words(expected),
                    got_words(got)
                ),
                None,
            );
        }
    }
    if let Some(rest) = msg.strip_prefix("invalid length ") {
        if let Some((got, expected)) = rest.split_once(", expected ") {
            return (
                ErrorKind::WrongType,
                format!(
                    "wrong length: expected {}, got {got} elements",
                    expected_words(expected)
                ),
                None,
            );
        }
    }
    (ErrorKind::WrongType, msg.to_string(), None)
}

fn expected_words(e: &str) -> String {
    match e {
        "u8" | "u16" | "u32" | "u64" | "usize" => "an integer >= 0".into(),
        "i8" | "i16" | "i32" | "i64" | "isize" => "an integer".into(),
        "f32" | "f64" => "a number".into(),
        "a sequence" => "an array".into(),
        "a boolean" => "true or false".into(),
        _ if e.starts_with("struct ") => "a table".into(),
        _ => {
            if let Some(n) = e.strip_prefix("an array of length ") {
                format!("an array of {n} elements")
            } else {
                e.to_string()
            }
        }
    }
}

fn got_words(g: &str) -> String {
    let g = g.replace('`', "");
    match g.as_str() {
        "map" => "a table".into(),
        "sequence" => "an array".into(),
        _ => g.replace("floating point", "float"),
    }
}

// ---------------------------------------------------------------------------
// Conversion: names -> indices, paths -> files.

struct Ctx<'a> {
    path: &'a Path,
    base: PathBuf,
    spans: &'a SpanMap,
    check_files: bool,
}

const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "exr", "hdr", "ktx", "ktx2"];
const GLTF_EXTENSIONS: &[&str] = &["gltf", "glb"];

impl Ctx<'_> {
    fn err(&self, key: &str, kind: ErrorKind, message: impl Into<String>) -> SceneError {
        SceneError::at(self.path, self.spans.locate(key), key, kind, message)
    }

    /// A file the scene names: resolved against the scene's directory, with a
    /// known extension, and (when checking) existing.
    fn file(&self, key: &str, written: &str, extensions: &[&str]) -> Result<PathBuf, SceneError> {
        if written.is_empty() {
            return Err(self.err(key, ErrorKind::Range, "empty file name"));
        }
        let ext = Path::new(written)
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        if !extensions.contains(&ext.as_str()) {
            let list: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
            return Err(self.err(
                key,
                ErrorKind::Unsupported,
                format!(
                    "unsupported file type {:?} (expected {})",
                    if ext.is_empty() {
                        written.to_string()
                    } else {
                        format!(".{ext}")
                    },
                    list.join(", ")
                ),
            ));
        }
        let resolved = self.base.join(written);
        let problem = self
            .check_files
            .then(|| crate::image_io::input_problem(&resolved));
        if let Some(Some(problem)) = problem {
            let mut msg = format!("{problem}: {written}");
            if resolved != Path::new(written) {
                msg.push_str(&format!(" (looked for {})", resolved.display()));
            }
            return Err(self.err(key, ErrorKind::FileNotFound, msg));
        }
        Ok(resolved)
    }

    fn required<T>(&self, v: Option<T>, key: &str, what: &str) -> Result<T, SceneError> {
        v.ok_or_else(|| self.err(key, ErrorKind::MissingKey, format!("missing ({what})")))
    }
}

fn lookup_name(
    ctx: &Ctx<'_>,
    key: &str,
    name: &str,
    names: &[&str],
    what: &str,
) -> Result<usize, SceneError> {
    names.iter().position(|n| *n == name).ok_or_else(|| {
        let known = if names.is_empty() {
            format!("there are no {what}s")
        } else {
            format!("{what}s: {}", quoted_list(names))
        };
        ctx.err(
            key,
            ErrorKind::Reference,
            format!("no {what} named {name:?} ({known})"),
        )
    })
}

fn unique_names(ctx: &Ctx<'_>, table: &str, names: &[&str]) -> Result<(), SceneError> {
    for (j, name) in names.iter().enumerate() {
        if let Some(i) = names[..j].iter().position(|n| n == name) {
            return Err(ctx.err(
                &format!("{table}[{j}].name"),
                ErrorKind::Reference,
                format!("duplicate name {name:?} (also {table}[{i}].name)"),
            ));
        }
    }
    Ok(())
}

fn convert(raw: RawScene, ctx: &Ctx<'_>) -> Result<Scene, SceneError> {
    let o = raw.output;
    let output = Output {
        width: o.width,
        height: o.height,
        color: o.color,
        depth: o.depth,
        samples: o.samples,
        pattern: o.pattern,
        antialias: o.antialias,
        seed: o.seed,
        background: o.background,
        transparency: o.transparency,
        sample_clamp: o.sample_clamp,
    };
    let c = raw.camera;
    let camera = Camera {
        position: c.position,
        look_at: c.look_at,
        up: c.up,
        fov_y: c.fov_y,
        near: c.near,
        far: c.far,
        aperture: c.aperture,
        focus_distance: c.focus_distance,
        shutter: c.shutter,
    };
    let ambient = Ambient {
        color: raw.ambient.color,
    };

    let lights = lights(raw.lights, ctx)?;

    let environment = environment(raw.environment, ctx)?;

    let fog = raw.fog.map(|f| Fog {
        mode: f.mode,
        color: f.color,
        density: f.density,
        start: f.start,
        end: f.end,
        distance: f.distance,
    });

    let textures = textures(raw.textures, ctx)?;
    let texture_names: Vec<&str> = textures.iter().map(|t| t.name.as_str()).collect();
    unique_names(ctx, "textures", &texture_names)?;
    let texture = |key: &str, name: &str| lookup_name(ctx, key, name, &texture_names, "texture");

    let materials = materials(raw.materials, ctx, &texture)?;
    let material_names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    unique_names(ctx, "materials", &material_names)?;

    let objects = objects(raw.objects, ctx, &material_names)?;

    let mut overlays = Vec::with_capacity(raw.overlays.len());
    for (i, ov) in raw.overlays.into_iter().enumerate() {
        let key = format!("overlays[{i}].image");
        let image = match &ov.image {
            Some(n) => texture(&key, n)?,
            None => texture_names
                .iter()
                .position(|n| *n == DEFAULT_OVERLAY_IMAGE)
                .ok_or_else(|| {
                    ctx.err(
                        &key,
                        ErrorKind::Reference,
                        format!(
                            "no texture named {DEFAULT_OVERLAY_IMAGE:?} (the default; name one with image = \"...\")"
                        ),
                    )
                })?,
        };
        overlays.push(Overlay {
            image,
            at: ov.at,
            op: ov.op,
        });
    }

    Ok(Scene {
        path: ctx.path.to_path_buf(),
        output,
        camera,
        ambient,
        lights,
        environment,
        fog,
        textures,
        materials,
        objects,
        overlays,
        filter: image_filter(raw.filter, ctx)?,
        composite: raw
            .composite
            .into_iter()
            .map(|c| CompositeStep {
                op: c.op,
                weight: c.weight,
                value: c.value,
                sets: c.set,
                scene: None,
            })
            .collect(),
        spans: ctx.spans.clone(),
    })
}

/// `[filter]`: exactly one of `kernel` and `weights` (with `size`); sizes and values are
/// checked in validate.
fn image_filter(
    raw: Option<RawImageFilter>,
    ctx: &Ctx<'_>,
) -> Result<Option<ImageFilter>, SceneError> {
    let Some(f) = raw else { return Ok(None) };
    match (f.kernel, f.weights) {
        (Some(_), Some(_)) => Err(ctx.err(
            "filter.weights",
            ErrorKind::Conflict,
            "give either kernel or weights, not both",
        )),
        (None, None) => Err(ctx.err("filter", ErrorKind::MissingKey, "needs kernel or weights")),
        (Some(k), None) => match f.size {
            Some(_) => Err(ctx.err(
                "filter.size",
                ErrorKind::Conflict,
                "a named kernel has its own size (size goes with weights)",
            )),
            None => Ok(Some(ImageFilter::named(k))),
        },
        (None, Some(weights)) => match f.size {
            Some(size) => Ok(Some(ImageFilter { size, weights })),
            None => Err(ctx.err(
                "filter.size",
                ErrorKind::MissingKey,
                "weights need their size",
            )),
        },
    }
}

fn lights(raw: Vec<RawLight>, ctx: &Ctx<'_>) -> Result<Vec<Light>, SceneError> {
    let mut lights = Vec::with_capacity(raw.len());
    for (i, l) in raw.into_iter().enumerate() {
        let key = format!("lights[{i}]");
        let kind = match l.kind {
            LightKindName::Directional => {
                if l.position.is_some() {
                    return Err(ctx.err(
                        &format!("{key}.position"),
                        ErrorKind::Conflict,
                        "only a point light has a position (this one is directional; add kind = \"point\")",
                    ));
                }
                LightKind::Directional {
                    direction: l.direction.unwrap_or(DEFAULT_LIGHT_DIRECTION),
                }
            }
            LightKindName::Point => {
                if l.direction.is_some() {
                    return Err(ctx.err(
                        &format!("{key}.direction"),
                        ErrorKind::Conflict,
                        "only a directional light has a direction (this one is a point light)",
                    ));
                }
                LightKind::Point {
                    position: ctx.required(
                        l.position,
                        &format!("{key}.position"),
                        "a point light needs a position",
                    )?,
                }
            }
        };
        lights.push(Light {
            kind,
            color: l.color,
            intensity: l.intensity,
        });
    }
    Ok(lights)
}

fn environment(
    raw: Option<RawEnvironment>,
    ctx: &Ctx<'_>,
) -> Result<Option<Environment>, SceneError> {
    let environment = match raw {
        None => None,
        Some(e) => {
            let given: Vec<&str> = [
                ("cube", e.cube.is_some()),
                ("equirect", e.equirect.is_some()),
                ("sphere", e.sphere.is_some()),
                ("color", e.color.is_some()),
                ("sky", e.sky.is_some()),
            ]
            .iter()
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect();
            if given.len() > 1 {
                return Err(ctx.err(
                    &format!("environment.{}", given[1]),
                    ErrorKind::Conflict,
                    format!(
                        "give only one of cube, equirect, sphere, color, sky ({} is also given)",
                        given[0]
                    ),
                ));
            }
            if e.cube_layout.is_some() && !matches!(e.cube, Some(CubeValue::One(_))) {
                return Err(ctx.err(
                    "environment.cube_layout",
                    ErrorKind::Conflict,
                    "says how a single-file cube (cube = \"file\") is laid out; there is none",
                ));
            }
            let source = if let Some(cube) = e.cube {
                match cube {
                    CubeValue::One(p) => {
                        let p = ctx.file("environment.cube", &p, IMAGE_EXTENSIONS)?;
                        EnvironmentSource::CubeFile(p, e.cube_layout)
                    }
                    CubeValue::Six(faces) => {
                        let mut out: [PathBuf; 6] = Default::default();
                        for (k, (slot, p)) in out.iter_mut().zip(faces.iter()).enumerate() {
                            *slot =
                                ctx.file(&format!("environment.cube[{k}]"), p, IMAGE_EXTENSIONS)?;
                        }
                        EnvironmentSource::Cube6(out)
                    }
                }
            } else if let Some(p) = e.equirect {
                EnvironmentSource::Equirect(ctx.file(
                    "environment.equirect",
                    &p,
                    IMAGE_EXTENSIONS,
                )?)
            } else if let Some(p) = e.sphere {
                EnvironmentSource::Sphere(ctx.file("environment.sphere", &p, IMAGE_EXTENSIONS)?)
            } else if let Some(c) = e.color {
                EnvironmentSource::Color(c)
            } else if let Some(k) = e.sky {
                EnvironmentSource::Sky(Sky {
                    zenith: k.zenith,
                    horizon: k.horizon,
                    ground: k.ground,
                    sun_direction: k.sun_direction,
                    sun_size: k.sun_size,
                    sun_intensity: k.sun_intensity,
                    sun_color: k.sun_color,
                    resolution: k.resolution,
                })
            } else {
                return Err(ctx.err(
                    "environment",
                    ErrorKind::MissingKey,
                    "needs one of cube, equirect, sphere, color, sky",
                ));
            };
            Some(Environment {
                source,
                show: e.show,
            })
        }
    };
    Ok(environment)
}

fn textures(raw: Vec<RawTexture>, ctx: &Ctx<'_>) -> Result<Vec<Texture>, SceneError> {
    let mut textures = Vec::with_capacity(raw.len());
    for (i, t) in raw.into_iter().enumerate() {
        let key = format!("textures[{i}]");
        let name = ctx.required(t.name, &format!("{key}.name"), "every texture needs a name")?;
        if name.is_empty() {
            return Err(ctx.err(
                &format!("{key}.name"),
                ErrorKind::Range,
                "must not be empty",
            ));
        }
        let source = match (t.path, t.procedural) {
            (Some(_), Some(_)) => {
                return Err(ctx.err(
                    &format!("{key}.procedural"),
                    ErrorKind::Conflict,
                    "give either path or procedural, not both",
                ))
            }
            (None, None) => {
                return Err(ctx.err(&key, ErrorKind::MissingKey, "needs path or procedural"))
            }
            (Some(p), None) => {
                TextureSource::Path(ctx.file(&format!("{key}.path"), &p, IMAGE_EXTENSIONS)?)
            }
            (None, Some(p)) => match p.kind {
                ProceduralKind::Checker => TextureSource::Checker {
                    size: p.size.unwrap_or(256),
                    cells: p.cells.unwrap_or(8),
                    colors: p.colors.unwrap_or([[1.0; 3], [0.0; 3]]),
                },
                ProceduralKind::Dimples => {
                    if p.colors.is_some() {
                        return Err(ctx.err(
                            &format!("{key}.procedural.colors"),
                            ErrorKind::Conflict,
                            "only kind = \"checker\" has colors",
                        ));
                    }
                    TextureSource::Dimples {
                        size: p.size.unwrap_or(512),
                        cells: p.cells.unwrap_or(48),
                    }
                }
            },
        };
        let mipmaps = t.mipmaps.0;
        if mipmaps == Mipmaps::File && !matches!(source, TextureSource::Path(_)) {
            return Err(ctx.err(
                &format!("{key}.mipmaps"),
                ErrorKind::Conflict,
                "a procedural texture stores no mip levels: use true to generate them",
            ));
        }
        textures.push(Texture {
            name,
            source,
            color_space: t.color_space,
            mipmaps,
            channel: t.channel,
        });
    }
    Ok(textures)
}

fn materials(
    raw: Vec<RawMaterial>,
    ctx: &Ctx<'_>,
    texture: &dyn Fn(&str, &str) -> Result<usize, SceneError>,
) -> Result<Vec<Material>, SceneError> {
    let mut materials = Vec::with_capacity(raw.len());
    for (i, m) in raw.into_iter().enumerate() {
        let key = format!("materials[{i}]");
        let name = ctx.required(
            m.name,
            &format!("{key}.name"),
            "every material needs a name",
        )?;
        if name.is_empty() {
            return Err(ctx.err(
                &format!("{key}.name"),
                ErrorKind::Range,
                "must not be empty",
            ));
        }
        let tex = match &m.texture {
            Some(n) => Some(texture(&format!("{key}.texture"), n)?),
            None => None,
        };
        let bump = match m.bump {
            Some(b) => {
                let hkey = format!("{key}.bump.height");
                let h = ctx.required(b.height, &hkey, "a bump needs a height texture")?;
                Some(Bump {
                    height: texture(&hkey, &h)?,
                    scale: b.scale,
                })
            }
            None => None,
        };
        let normal_map = match &m.normal_map {
            Some(n) => Some(texture(&format!("{key}.normal_map"), n)?),
            None => None,
        };
        if m.mapping_matrix.is_some() {
            let given = [
                ("mapping_offset", m.mapping_offset.is_some()),
                ("mapping_rotation", m.mapping_rotation.is_some()),
                ("mapping_scale", m.mapping_scale.is_some()),
            ];
            if let Some((other, _)) = given.iter().find(|(_, g)| *g) {
                return Err(ctx.err(
                    &format!("{key}.mapping_matrix"),
                    ErrorKind::Conflict,
                    format!(
                        "give either mapping_matrix or mapping_offset, mapping_rotation and \
                         mapping_scale, not both (this material also has {other})"
                    ),
                ));
            }
        }
        if m.mapping_rule.is_some() && m.mapping == Mapping::Uv {
            return Err(ctx.err(
                &format!("{key}.mapping_rule"),
                ErrorKind::Conflict,
                "mapping = \"uv\" has no second mapping: give a two-part mapping",
            ));
        }
        let defaults = Material::default();
        let (blend, blend_explicit) = match m.blend {
            None => (Blend::ALPHA, false),
            Some(BlendValue::Preset(p)) => (Blend::preset(p), true),
            Some(BlendValue::Table(t)) => (
                Blend {
                    src: t.src,
                    dst: t.dst,
                    op: t.op,
                },
                true,
            ),
        };
        materials.push(Material {
            name,
            shading: m.shading,
            color: m.color,
            texture: tex,
            mapping: m.mapping,
            mapping_rule: m.mapping_rule,
            mapping_scale: m.mapping_scale.unwrap_or(defaults.mapping_scale),
            mapping_offset: m.mapping_offset.unwrap_or(defaults.mapping_offset),
            mapping_rotation: m.mapping_rotation.unwrap_or(defaults.mapping_rotation),
            mapping_matrix: m.mapping_matrix,
            interpolation: m.interpolation,
            filter: Filter {
                mag: m.filter.mag,
                min: m.filter.min,
                mip: m.filter.mip,
                anisotropy: m.filter.anisotropy,
                wrap: m.filter.wrap,
                footprint: m.filter.footprint,
            },
            specular: m.specular,
            shininess: m.shininess,
            bump,
            normal_map,
            reflect: m.reflect,
            reflectivity: m.reflectivity,
            mirror_size: m.mirror_size,
            lookup: m.lookup,
            opacity: m.opacity,
            blend,
            blend_explicit,
            logic_op: m.logic_op,
        });
    }
    Ok(materials)
}

fn objects(
    raw: Vec<RawObject>,
    ctx: &Ctx<'_>,
    material_names: &[&str],
) -> Result<Vec<Object>, SceneError> {
    let mut objects = Vec::with_capacity(raw.len());
    for (i, o) in raw.into_iter().enumerate() {
        let key = format!("objects[{i}]");
        let shape = match (o.mesh, o.gltf) {
            (Some(_), Some(_)) => {
                return Err(ctx.err(
                    &format!("{key}.gltf"),
                    ErrorKind::Conflict,
                    "give either mesh or gltf, not both",
                ))
            }
            (None, None) => return Err(ctx.err(&key, ErrorKind::MissingKey, "needs mesh or gltf")),
            (Some(m), None) => Shape::Builtin(m),
            (None, Some(g)) => {
                Shape::Gltf(ctx.file(&format!("{key}.gltf"), &g, GLTF_EXTENSIONS)?)
            }
        };
        let material = match &o.material {
            Some(n) => Some(lookup_name(
                ctx,
                &format!("{key}.material"),
                n,
                material_names,
                "material",
            )?),
            None => None,
        };
        objects.push(Object {
            shape,
            material,
            translate: o.translate,
            rotate: o.rotate,
            scale: o.scale.0,
            motion: o.motion.map(|m| Motion {
                translate: m.translate,
                rotate: m.rotate,
            }),
            subdivide: o.subdivide,
        });
    }
    Ok(objects)
}
