//! Range checks on a converted `Scene`, and the device-limit check.
//!
//! Each error names the offending key (an array component where one
//! component is wrong) at its line and column.

use glam::Vec3;

use crate::scene::error::{ErrorKind, SceneError};
use crate::scene::types::*;

/// The largest output and texture side accepted before the device is known.
pub const MAX_IMAGE_SIDE: u32 = crate::image_io::MAX_IMAGE_SIDE;
/// The largest `filter.anisotropy` the format accepts.
pub const MAX_ANISOTROPY: u32 = 16;
/// The most taps `filter.footprint` may ask for.
pub const MAX_FOOTPRINT: u32 = crate::footprint::MAX_TAPS;
/// The most lights a scene may have: the shade pass's uniform array
/// (`passes::shade::MAX_LIGHTS`, which a unit test keeps equal to this). Checked here so a
/// scene with more is refused before any device is created.
pub const MAX_LIGHTS: usize = 8;
/// The most accumulation samples a frame may take (`output.samples`): each is a sample record,
/// a camera and a draw of the frame, so 2^32 - 1 asked for 172 GB of host memory at once.
pub const MAX_SAMPLES: u32 = 65_536;
/// The most `[[overlays]]` a scene may have: each is a pass of the frame graph and about half
/// a MB of host memory (2,000 ended in SIGSEGV).
pub const MAX_OVERLAYS: usize = 256;

/// What the device can hold, from `VkPhysicalDeviceLimits` (pass
/// `max_sampler_anisotropy = 1.0` when the `samplerAnisotropy` feature is off).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeviceLimits {
    pub max_image_dimension_2d: u32,
    pub max_sampler_anisotropy: f32,
    pub max_framebuffer_width: u32,
    pub max_framebuffer_height: u32,
}

/// Numbers as the messages print them: `nan`, `inf`, `-inf`, else Rust's `{}`.
pub(crate) fn num(v: f32) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v}")
    }
}

fn nums(v: &[f32]) -> String {
    format!(
        "[{}]",
        v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ")
    )
}

struct Check<'a> {
    scene: &'a Scene,
}

type R = Result<(), SceneError>;

impl Check<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        let mut e = self.scene.error_at(key, message);
        e.kind = ErrorKind::Range;
        e
    }

    fn finite(&self, key: &str, v: f32) -> R {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(key, format!("must be finite, got {}", num(v))))
        }
    }

    fn finite_all(&self, key: &str, v: &[f32]) -> R {
        for (i, &x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), x)?;
        }
        Ok(())
    }

    fn non_negative(&self, key: &str, v: f32) -> R {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be finite and >= 0, got {}", num(v))))
        }
    }

    fn positive(&self, key: &str, v: f32) -> R {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be finite and > 0, got {}", num(v))))
        }
    }

    fn unit(&self, key: &str, v: f32) -> R {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be in [0, 1], got {}", num(v))))
        }
    }

    fn color(&self, key: &str, c: &[f32; 3]) -> R {
        for (i, &x) in c.iter().enumerate() {
            self.non_negative(&format!("{key}[{i}]"), x)?;
        }
        Ok(())
    }

    fn int_range(&self, key: &str, v: u32, lo: u32, hi: u32) -> R {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be in {lo}..={hi}, got {v}")))
        }
    }

    /// Of two keys in a relation, the one to blame: the second if it was
    /// written, else the first.
    fn blame<'k>(&self, first: &'k str, second: &'k str) -> &'k str {
        if self.scene.spans.contains(second) || !self.scene.spans.contains(first) {
            second
        } else {
            first
        }
    }
}

pub(crate) fn validate(scene: &Scene) -> R {
    let c = Check { scene };
    output(&c, scene)?;
    camera(&c, scene)?;
    lights(&c, scene)?;
    environment_and_fog(&c, scene)?;
    textures(&c, scene)?;
    materials(&c, scene)?;
    objects(&c, scene)?;
    image_filter(&c, scene)?;
    composite(&c, scene)?;
    Ok(())
}

/// `[[composite]]`: finite weights and values, RETURN only last, overrides only where a
/// step renders, and at least one render.
fn composite(c: &Check, scene: &Scene) -> R {
    use crate::scene::composite::MAX_COMPOSITE_STEPS;
    let steps = &scene.composite;
    if steps.is_empty() {
        return Ok(());
    }
    if steps.len() > MAX_COMPOSITE_STEPS {
        return Err(c.err(
            "composite",
            format!("at most {MAX_COMPOSITE_STEPS} steps, got {}", steps.len()),
        ));
    }
    for (i, s) in steps.iter().enumerate() {
        let key = format!("composite[{i}]");
        c.finite(&format!("{key}.weight"), s.weight)?;
        for (k, v) in s.value.iter().enumerate() {
            c.finite(&format!("{key}.value[{k}]"), *v)?;
        }
        if s.op == CompositeOp::Return && i + 1 != steps.len() {
            return Err(c.err(&format!("{key}.op"), "\"return\" must be the last step"));
        }
        let renders = matches!(s.op, CompositeOp::Accum | CompositeOp::Load);
        if !renders && !s.sets.is_empty() {
            return Err(c.err(
                &format!("{key}.set"),
                format!(
                    "{:?} renders nothing to override (only accum and load do)",
                    s.op.as_str()
                ),
            ));
        }
    }
    let renders = steps
        .iter()
        .filter(|s| matches!(s.op, CompositeOp::Accum | CompositeOp::Load))
        .count() as u64;
    if renders == 0 {
        return Err(c.err("composite", "needs an accum or load step (a render)"));
    }
    let bytes = renders * scene.output.width as u64 * scene.output.height as u64 * 16;
    if bytes > crate::scene::composite::MAX_COMPOSITE_BYTES {
        return Err(c.err(
            "composite",
            format!(
                "{renders} renders of {}x{} in RGBA32F are {} MiB, over the {} MiB they may hold",
                scene.output.width,
                scene.output.height,
                bytes >> 20,
                crate::scene::composite::MAX_COMPOSITE_BYTES >> 20
            ),
        ));
    }
    Ok(())
}

/// `[filter]`: an odd size up to MAX_FILTER_SIZE, size^2 finite weights.
fn image_filter(c: &Check, scene: &Scene) -> R {
    use crate::scene::image_filter::MAX_FILTER_SIZE;
    let Some(f) = &scene.filter else {
        return Ok(());
    };
    c.int_range("filter.size", f.size, 1, MAX_FILTER_SIZE)?;
    if f.size % 2 == 0 {
        return Err(c.err(
            "filter.size",
            format!("must be odd (a centre tap), got {}", f.size),
        ));
    }
    let n = (f.size * f.size) as usize;
    if f.weights.len() != n {
        return Err(c.err(
            "filter.weights",
            format!("needs size^2 = {n} weights, got {}", f.weights.len()),
        ));
    }
    for (k, w) in f.weights.iter().enumerate() {
        c.finite(&format!("filter.weights[{k}]"), *w)?;
    }
    Ok(())
}

/// The output table.
fn output(c: &Check, scene: &Scene) -> R {
    let o = &scene.output;
    c.int_range("output.width", o.width, 1, MAX_IMAGE_SIDE)?;
    c.int_range("output.height", o.height, 1, MAX_IMAGE_SIDE)?;
    if o.samples < 1 {
        return Err(c.err("output.samples", "must be >= 1, got 0"));
    }
    if o.samples > MAX_SAMPLES {
        return Err(c.err(
            "output.samples",
            format!("must be at most {MAX_SAMPLES}, got {}", o.samples),
        ));
    }
    if scene.overlays.len() > MAX_OVERLAYS {
        return Err(c.err(
            &format!("overlays[{MAX_OVERLAYS}]"),
            format!(
                "at most {MAX_OVERLAYS} overlays, the scene has {}",
                scene.overlays.len()
            ),
        ));
    }
    c.color("output.background", &o.background)?;
    if let Some(m) = o.sample_clamp {
        if !(m.is_finite() && m > 0.0) {
            return Err(c.err(
                "output.sample_clamp",
                format!("must be a finite number > 0, got {}", num(m)),
            ));
        }
    }
    Ok(())
}

/// The camera: finite, a real frustum and a view that is not degenerate.
fn camera(c: &Check, scene: &Scene) -> R {
    let cam = &scene.camera;
    c.finite_all("camera.position", &cam.position)?;
    c.finite_all("camera.look_at", &cam.look_at)?;
    c.finite_all("camera.up", &cam.up)?;
    if !(cam.fov_y.is_finite() && cam.fov_y > 0.0 && cam.fov_y < 180.0) {
        return Err(c.err(
            "camera.fov_y",
            format!("must be in (0, 180) degrees, got {}", num(cam.fov_y)),
        ));
    }
    c.positive("camera.near", cam.near)?;
    c.finite("camera.far", cam.far)?;
    if cam.far <= cam.near {
        let key = c.blame("camera.near", "camera.far");
        let msg = if key == "camera.far" {
            format!("must be > near ({}), got {}", num(cam.near), num(cam.far))
        } else {
            format!("must be < far ({}), got {}", num(cam.far), num(cam.near))
        };
        return Err(c.err(key, msg));
    }
    c.non_negative("camera.aperture", cam.aperture)?;
    c.positive("camera.focus_distance", cam.focus_distance)?;
    c.finite_all("camera.shutter", &cam.shutter)?;
    if cam.shutter[0] > cam.shutter[1] {
        return Err(c.err(
            "camera.shutter",
            format!(
                "must have shutter[0] <= shutter[1], got {}",
                nums(&cam.shutter)
            ),
        ));
    }
    let position = Vec3::from(cam.position);
    let view = Vec3::from(cam.look_at) - position;
    if view.length_squared() <= f32::MIN_POSITIVE || !view.is_finite() {
        let key = c.blame("camera.position", "camera.look_at");
        return Err(c.err(key, "look_at must differ from position"));
    }
    let up = Vec3::from(cam.up);
    if up.length_squared() <= f32::MIN_POSITIVE {
        return Err(c.err("camera.up", "must be nonzero"));
    }
    if view.normalize().cross(up.normalize()).length() < 1e-4 {
        return Err(c.err(
            "camera.up",
            format!(
                "must not be parallel to the view direction (look_at - position = {})",
                nums(&view.to_array())
            ),
        ));
    }
    Ok(())
}

/// Ambient and the lights.
fn lights(c: &Check, scene: &Scene) -> R {
    c.color("ambient.color", &scene.ambient.color)?;

    if scene.lights.len() > MAX_LIGHTS {
        return Err(c.err(
            &format!("lights[{MAX_LIGHTS}]"),
            format!(
                "at most {MAX_LIGHTS} lights are supported, the scene has {}",
                scene.lights.len()
            ),
        ));
    }

    for (i, l) in scene.lights.iter().enumerate() {
        let key = format!("lights[{i}]");
        c.color(&format!("{key}.color"), &l.color)?;
        c.non_negative(&format!("{key}.intensity"), l.intensity)?;
        match &l.kind {
            LightKind::Directional { direction } => {
                let dkey = format!("{key}.direction");
                c.finite_all(&dkey, direction)?;
                if Vec3::from(*direction).length_squared() <= f32::MIN_POSITIVE {
                    return Err(c.err(&dkey, "must be nonzero"));
                }
            }
            LightKind::Point { position } => c.finite_all(&format!("{key}.position"), position)?,
        }
    }
    Ok(())
}

/// `environment.sky`: colours, a sun direction that has one, a disc the map can show.
fn sky(c: &Check, s: &Sky) -> R {
    c.color("environment.sky.zenith", &s.zenith)?;
    c.color("environment.sky.horizon", &s.horizon)?;
    c.color("environment.sky.ground", &s.ground)?;
    c.color("environment.sky.sun_color", &s.sun_color)?;
    c.finite_all("environment.sky.sun_direction", &s.sun_direction)?;
    if Vec3::from(s.sun_direction).length() == 0.0 {
        return Err(c.err("environment.sky.sun_direction", "must not be zero"));
    }
    if !(s.sun_size.is_finite() && (0.0..=180.0).contains(&s.sun_size)) {
        return Err(c.err(
            "environment.sky.sun_size",
            format!("must be in [0, 180] degrees, got {}", num(s.sun_size)),
        ));
    }
    c.non_negative("environment.sky.sun_intensity", s.sun_intensity)?;
    c.int_range("environment.sky.resolution", s.resolution, 8, 8192)
}

/// The environment and fog.
fn environment_and_fog(c: &Check, scene: &Scene) -> R {
    if let Some(env) = &scene.environment {
        if let EnvironmentSource::Color(col) = &env.source {
            c.color("environment.color", col)?;
        }
        if let EnvironmentSource::Sky(sky) = &env.source {
            self::sky(c, sky)?;
        }
    }

    if let Some(f) = &scene.fog {
        c.color("fog.color", &f.color)?;
        c.non_negative("fog.density", f.density)?;
        c.finite("fog.start", f.start)?;
        c.finite("fog.end", f.end)?;
        if f.mode == FogMode::Linear && f.start >= f.end {
            let key = c.blame("fog.start", "fog.end");
            let msg = if key == "fog.end" {
                format!(
                    "must be > start ({}) for linear fog, got {}",
                    num(f.start),
                    num(f.end)
                )
            } else {
                format!(
                    "must be < end ({}) for linear fog, got {}",
                    num(f.end),
                    num(f.start)
                )
            };
            return Err(c.err(key, msg));
        }
    }
    Ok(())
}

/// A procedural texture of `size` x `size` under the rule image files obey (at most
/// [`crate::image_io::MAX_IMAGE_PIXELS`] texels): 16384 made 4 GiB of float texels.
fn procedural_texels(c: &Check, key: &str, size: u32) -> R {
    let texels = u64::from(size) * u64::from(size);
    if texels > crate::image_io::MAX_IMAGE_PIXELS {
        return Err(c.err(
            &format!("{key}.size"),
            format!(
                "{size} makes {texels} texels, more than the {} (8192x8192) an image may have",
                crate::image_io::MAX_IMAGE_PIXELS
            ),
        ));
    }
    Ok(())
}

/// The textures.
fn textures(c: &Check, scene: &Scene) -> R {
    for (i, t) in scene.textures.iter().enumerate() {
        let key = format!("textures[{i}].procedural");
        match &t.source {
            TextureSource::Path(_) => {}
            TextureSource::Checker {
                size,
                cells,
                colors,
            } => {
                c.int_range(&format!("{key}.size"), *size, 1, MAX_IMAGE_SIDE)?;
                procedural_texels(c, &key, *size)?;
                c.int_range(&format!("{key}.cells"), *cells, 1, *size)?;
                for (k, col) in colors.iter().enumerate() {
                    c.color(&format!("{key}.colors[{k}]"), col)?;
                }
            }
            TextureSource::Dimples { size, cells } => {
                c.int_range(&format!("{key}.size"), *size, 1, MAX_IMAGE_SIDE)?;
                procedural_texels(c, &key, *size)?;
                c.int_range(&format!("{key}.cells"), *cells, 1, *size)?;
            }
        }
    }
    Ok(())
}

/// The materials.
fn materials(c: &Check, scene: &Scene) -> R {
    for (i, m) in scene.materials.iter().enumerate() {
        let key = format!("materials[{i}]");
        // Weighted blended OIT composites "over" only: other blends have no weighted form.
        if scene.output.transparency == Transparency::Weighted
            && m.is_translucent()
            && m.logic_op.is_none()
            && m.blend != Blend::ALPHA
        {
            return Err(c.err(
                &format!("{key}.blend"),
                "output.transparency = \"weighted\" composites \"alpha\" blending only",
            ));
        }
        c.color(&format!("{key}.color"), &m.color)?;
        for (k, &s) in m.mapping_scale.iter().enumerate() {
            if !(s.is_finite() && s != 0.0) {
                return Err(c.err(
                    &format!("{key}.mapping_scale[{k}]"),
                    format!("must be finite and nonzero, got {}", num(s)),
                ));
            }
        }
        c.finite_all(&format!("{key}.mapping_offset"), &m.mapping_offset)?;
        c.finite(&format!("{key}.mapping_rotation"), m.mapping_rotation)?;
        if let Some(rows) = &m.mapping_matrix {
            for (r, row) in rows.iter().enumerate() {
                c.finite_all(&format!("{key}.mapping_matrix[{r}]"), row)?;
            }
            // As a zero mapping_scale: a singular map squashes the texture to a line.
            let det = rows[0][0] as f64 * rows[1][1] as f64 - rows[0][1] as f64 * rows[1][0] as f64;
            if det == 0.0 {
                return Err(c.err(
                    &format!("{key}.mapping_matrix"),
                    "its linear part [[a, b], [d, e]] must be invertible (a e - b d != 0)",
                ));
            }
        }
        c.int_range(
            &format!("{key}.filter.anisotropy"),
            m.filter.anisotropy,
            1,
            MAX_ANISOTROPY,
        )?;
        footprint(c, &key, &m.filter)?;
        c.color(&format!("{key}.specular"), &m.specular)?;
        c.non_negative(&format!("{key}.shininess"), m.shininess)?;
        if let Some(b) = &m.bump {
            c.finite(&format!("{key}.bump.scale"), b.scale)?;
        }
        c.unit(&format!("{key}.reflectivity"), m.reflectivity)?;
        if m.mirror_size != 0 {
            c.int_range(&format!("{key}.mirror_size"), m.mirror_size, 16, 4096)?;
        }
        c.unit(&format!("{key}.opacity"), m.opacity)?;
        if m.reflect == Reflect::Environment && scene.environment.is_none() {
            return Err(c.err(
                &format!("{key}.reflect"),
                "\"environment\" needs an [environment] table",
            ));
        }
    }
    Ok(())
}

/// `filter.footprint`: 0 is off; its taps are the sampler's trilinear lookups, so the
/// sampler must be trilinear and without anisotropy of its own.
fn footprint(c: &Check, key: &str, f: &Filter) -> R {
    if f.footprint == 0 {
        return Ok(());
    }
    let key = format!("{key}.filter.footprint");
    if f.footprint > MAX_FOOTPRINT {
        return Err(c.err(
            &key,
            format!(
                "must be 0 (off) or in 1..={MAX_FOOTPRINT}, got {}",
                f.footprint
            ),
        ));
    }
    let linear = FilterMode::Linear;
    if f.mag != linear || f.min != linear || f.mip != MipFilter::Linear {
        return Err(c.err(
            &key,
            "its taps are trilinear: needs mag, min and mip = \"linear\"",
        ));
    }
    if f.anisotropy != 1 {
        return Err(c.err(
            &key,
            "replaces the sampler's anisotropy: needs anisotropy = 1",
        ));
    }
    Ok(())
}

/// The objects.
fn objects(c: &Check, scene: &Scene) -> R {
    for (i, o) in scene.objects.iter().enumerate() {
        let key = format!("objects[{i}]");
        c.finite_all(&format!("{key}.translate"), &o.translate)?;
        c.finite_all(&format!("{key}.rotate"), &o.rotate)?;
        let skey = format!("{key}.scale");
        let uniform = !scene.spans.contains(&format!("{skey}[0]"));
        for (k, &s) in o.scale.iter().enumerate() {
            if !(s.is_finite() && s != 0.0) {
                let at = if uniform {
                    skey.clone()
                } else {
                    format!("{skey}[{k}]")
                };
                return Err(c.err(&at, format!("must be finite and nonzero, got {}", num(s))));
            }
        }
        c.int_range(
            &format!("{key}.subdivide"),
            o.subdivide,
            1,
            crate::scene::subdivide::MAX_SUBDIVIDE,
        )?;
        if let Some(m) = &o.motion {
            c.finite_all(&format!("{key}.motion.translate"), &m.translate)?;
            c.finite_all(&format!("{key}.motion.rotate"), &m.rotate)?;
        }
    }
    Ok(())
}

/// The checks that need the device: output size against the largest image
/// and framebuffer, procedural texture sizes, and anisotropy.
pub fn check_limits(scene: &Scene, limits: &DeviceLimits) -> Result<(), SceneError> {
    let over = |key: &str, value: String, limit: String, name: &str| {
        let mut e = scene.error_at(
            key,
            format!("{value} exceeds the device's limit {limit} ({name})"),
        );
        e.kind = ErrorKind::DeviceLimit;
        e
    };
    let o = &scene.output;
    for (key, v, fb, fb_name) in [
        (
            "output.width",
            o.width,
            limits.max_framebuffer_width,
            "maxFramebufferWidth",
        ),
        (
            "output.height",
            o.height,
            limits.max_framebuffer_height,
            "maxFramebufferHeight",
        ),
    ] {
        if v > limits.max_image_dimension_2d {
            return Err(over(
                key,
                v.to_string(),
                limits.max_image_dimension_2d.to_string(),
                "maxImageDimension2D",
            ));
        }
        if v > fb {
            return Err(over(key, v.to_string(), fb.to_string(), fb_name));
        }
    }
    for (i, t) in scene.textures.iter().enumerate() {
        if let TextureSource::Checker { size, .. } | TextureSource::Dimples { size, .. } = t.source
        {
            if size > limits.max_image_dimension_2d {
                return Err(over(
                    &format!("textures[{i}].procedural.size"),
                    size.to_string(),
                    limits.max_image_dimension_2d.to_string(),
                    "maxImageDimension2D",
                ));
            }
        }
    }
    for (i, m) in scene.materials.iter().enumerate() {
        if m.filter.anisotropy > 1 && m.filter.anisotropy as f32 > limits.max_sampler_anisotropy {
            return Err(over(
                &format!("materials[{i}].filter.anisotropy"),
                m.filter.anisotropy.to_string(),
                num(limits.max_sampler_anisotropy),
                "maxSamplerAnisotropy",
            ));
        }
    }
    Ok(())
}

/// For the caller that knows the device: a loaded texture's size against the largest 2D
/// image (`maxImageDimension2D`). `key` is the scene key that named the image (for a
/// texture, `textures[i].path`; for a glTF's image, `objects[i].gltf`) and `what` the file.
pub fn check_texture_size(
    scene: &Scene,
    key: &str,
    what: &str,
    (width, height): (u32, u32),
    max_image_dimension_2d: u32,
) -> Result<(), SceneError> {
    if width > max_image_dimension_2d || height > max_image_dimension_2d {
        let mut e = scene.error_at(
            key,
            format!(
                "{what} is {width}x{height}, over the device's limit of {max_image_dimension_2d} \
                 a side (maxImageDimension2D)"
            ),
        );
        e.kind = ErrorKind::DeviceLimit;
        return Err(e);
    }
    Ok(())
}
