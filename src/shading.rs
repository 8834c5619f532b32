//! What the scene means to the shaders: the uniform blocks shaders/common/*.glsl declare
//! (std140 mirrors), filled from the scene, and the samplers and blend states of its
//! materials. No GPU objects here.

use crate::camera::View;
use crate::scene::{self, Scene};
use crate::InputError;
use anyhow::Result;
use ash::vk;
use glam::Vec3;

pub const MAX_LIGHTS: usize = 8;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightUniform {
    pub position: [f32; 4],
    pub color: [f32; 4],
}

/// Mirrors `FrameUniforms` in shaders/common/frame.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub view: [[f32; 4]; 4],
    pub camera_pos: [f32; 4],
    pub ambient: [f32; 4],
    pub fog_color: [f32; 4],
    pub fog_params: [f32; 4],
    pub counts: [u32; 4],
    /// An accumulation sample's background (rgba): its opaque fragments add their colour less
    /// this, onto a sum that starts at samples x background (the MINUS_BACKGROUND variant).
    pub background: [f32; 4],
    pub lights: [LightUniform; MAX_LIGHTS],
}

/// Mirrors `MaterialUniforms` in shaders/common/material.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialUniforms {
    pub color: [f32; 4],
    pub specular: [f32; 4],
    /// xy: the texture transform's offset (c, f); z: the mapping; w: 1 = affine.
    pub mapping: [f32; 4],
    pub flags: [u32; 4],
    /// x: bump scale, y: normal map scale, z: the second mapping's rule ([`mapping_rule_code`]).
    pub surface: [f32; 4],
    /// x reflectivity, y lookup (crate::envmap::material_reflection).
    pub reflection: [f32; 4],
    /// x: glTF alpha mode (0 none, 1 OPAQUE, 2 MASK), y: MASK's alphaCutoff.
    pub alpha: [f32; 4],
    /// The texture transform's linear part (a, d, b, e): a column-major mat2.
    pub transform: [f32; 4],
}

/// Mirrors `ObjectPush` in shaders/common/object.glsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ObjectPush {
    pub model: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 4],
}

/// The frame uniforms of the scene seen through `view` (lights, fog, ambient).
pub fn frame_uniforms(scene: &Scene, view: &View) -> Result<FrameUniforms> {
    let mut u = FrameUniforms {
        view_proj: view.view_proj().to_cols_array_2d(),
        view: view.view.to_cols_array_2d(),
        camera_pos: view.eye.extend(1.0).to_array(),
        ambient: [
            scene.ambient.color[0],
            scene.ambient.color[1],
            scene.ambient.color[2],
            0.0,
        ],
        ..Default::default()
    };
    if scene.lights.len() > MAX_LIGHTS {
        return Err(InputError(format!(
            "{}: lights: at most {} lights are supported, the scene has {}",
            scene.path.display(),
            MAX_LIGHTS,
            scene.lights.len()
        ))
        .into());
    }
    for (i, l) in scene.lights.iter().enumerate() {
        let c = l.color.map(|c| c * l.intensity);
        let position = match l.kind {
            scene::LightKind::Directional { direction } => {
                let d = Vec3::from(direction).normalize();
                [d.x, d.y, d.z, 0.0]
            }
            scene::LightKind::Point { position } => [position[0], position[1], position[2], 1.0],
        };
        u.lights[i] = LightUniform {
            position,
            color: [c[0], c[1], c[2], 0.0],
        };
    }
    u.counts[0] = scene.lights.len() as u32;
    u.counts[1] = u32::from(view.mirrored);
    // output.sample_clamp, as f32 bits (0: off): the view's own samples only, not a mirror's
    // cube faces (their reflection is clamped where the view shades it).
    u.counts[3] = match scene.output.sample_clamp {
        Some(m) if !view.mirrored => m.to_bits(),
        _ => 0,
    };
    if let Some(f) = &scene.fog {
        let mode = match f.mode {
            scene::FogMode::Linear => 1.0,
            scene::FogMode::Exp => 2.0,
            scene::FogMode::Exp2 => 3.0,
        };
        let distance = match f.distance {
            scene::FogDistance::Radial => 0.0,
            scene::FogDistance::Depth => 1.0,
        };
        u.fog_color = [f.color[0], f.color[1], f.color[2], mode];
        u.fog_params = [f.density, f.start, f.end, distance];
    }
    Ok(u)
}

pub fn address_mode(w: scene::WrapMode) -> vk::SamplerAddressMode {
    match w {
        scene::WrapMode::Repeat => vk::SamplerAddressMode::REPEAT,
        scene::WrapMode::Mirror => vk::SamplerAddressMode::MIRRORED_REPEAT,
        scene::WrapMode::Clamp => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    }
}

fn filter(f: scene::FilterMode) -> vk::Filter {
    match f {
        scene::FilterMode::Nearest => vk::Filter::NEAREST,
        scene::FilterMode::Linear => vk::Filter::LINEAR,
    }
}

/// The sampler for a material's filter: exactly Vulkan's semantics. `mip = "none"` is
/// maxLod 0.25 with nearest mip selection, the spec's way to sample level 0 only while still
/// choosing between the magnification and minification filters by the LOD.
pub fn sampler_info(f: &scene::Filter, gpu_anisotropy: bool) -> vk::SamplerCreateInfo<'static> {
    let wrap = address_mode(f.wrap);
    let (mipmap_mode, max_lod) = match f.mip {
        scene::MipFilter::None => (vk::SamplerMipmapMode::NEAREST, 0.25),
        scene::MipFilter::Nearest => (vk::SamplerMipmapMode::NEAREST, vk::LOD_CLAMP_NONE),
        scene::MipFilter::Linear => (vk::SamplerMipmapMode::LINEAR, vk::LOD_CLAMP_NONE),
    };
    vk::SamplerCreateInfo::default()
        .mag_filter(filter(f.mag))
        .min_filter(filter(f.min))
        .mipmap_mode(mipmap_mode)
        .address_mode_u(wrap)
        .address_mode_v(wrap)
        .address_mode_w(wrap)
        .min_lod(0.0)
        .max_lod(max_lod)
        .anisotropy_enable(gpu_anisotropy && f.anisotropy > 1)
        .max_anisotropy(f.anisotropy as f32)
}

/// The MAPPING_RULE values of shaders/common/mapping.glsl (0: none, the `uv` mapping).
pub const RULE_INTERMEDIATE_NORMAL: u32 = 1;
pub const RULE_ACTUAL_NORMAL: u32 = 2;
pub const RULE_CENTRE: u32 = 3;

/// A material's MAPPING_RULE. A sphere's normals are the rays from its centre, so there the
/// two rules are one (one shader module).
pub fn mapping_rule_code(m: &scene::Material) -> u32 {
    use scene::MappingRule as R;
    match (m.mapping, m.rule()) {
        (_, None) => 0,
        (scene::Mapping::Spherical, Some(R::IntermediateNormal | R::Centre)) => RULE_CENTRE,
        (_, Some(R::IntermediateNormal)) => RULE_INTERMEDIATE_NORMAL,
        (_, Some(R::ActualNormal)) => RULE_ACTUAL_NORMAL,
        (_, Some(R::Centre)) => RULE_CENTRE,
    }
}

/// A scene material's uniforms (reflection is filled in by the draw list, and a glTF
/// primitive's own alpha mode replaces `alpha`).
pub fn material_uniforms(m: &scene::Material) -> MaterialUniforms {
    let mapping = match m.mapping {
        scene::Mapping::Uv => 0.0,
        scene::Mapping::Planar => 1.0,
        scene::Mapping::Cylindrical => 2.0,
        scene::Mapping::Spherical => 3.0,
        scene::Mapping::Box => 4.0,
    };
    let affine = if m.interpolation == scene::Interpolation::Affine {
        1.0
    } else {
        0.0
    };
    let [[a, b, c], [d, e, f]] = bounded_transform(m.texture_transform(), m.filter.wrap);
    MaterialUniforms {
        color: [m.color[0], m.color[1], m.color[2], m.opacity],
        specular: [m.specular[0], m.specular[1], m.specular[2], m.shininess],
        mapping: [c, f, mapping, affine],
        flags: [
            u32::from(m.shading == scene::Shading::Unlit),
            u32::from(m.bump.is_some()),
            u32::from(m.normal_map.is_some()),
            u32::from(m.logic_op.is_some()),
        ],
        surface: [
            m.bump.as_ref().map_or(0.0, |b| b.scale),
            1.0,
            mapping_rule_code(m) as f32,
            0.0,
        ],
        reflection: [0.0; 4],
        // Output alpha is coverage: an opaque material covers its pixel whatever its texture's
        // alpha says (glTF's OPAQUE mode, 1). Translucent materials blend their alpha, and
        // logic ops write the source's bits as they are (0: alpha as computed).
        alpha: if m.is_translucent() || m.logic_op.is_some() {
            [0.0; 4]
        } else {
            [1.0, 0.0, 0.0, 0.0]
        },
        transform: [a, d, b, e],
    }
}

/// The largest texture-transform coefficient the shader gets (2^24: past it an f32 (u, v)
/// holds no fraction, so no picture changes beyond it but for being finite).
const TRANSFORM_BOUND: f32 = 16_777_216.0;

/// A texture transform as the shader gets it, finite however large its finite coefficients
/// (`mapping_offset = [3e38, -3e38]` rendered 1,130 NaN values, a huge invertible
/// `mapping_matrix` 570): a linear part past [`TRANSFORM_BOUND`] is scaled down as a whole
/// (its shape, invertibility and zeros kept), and an offset past it is reduced modulo the
/// wrap's period (1 for repeat, 2 for mirror: the same texel) or, clamped, to the bound (the
/// same edge). Transforms within the bound, every existing picture's, are returned as they are.
pub fn bounded_transform(t: [[f32; 3]; 2], wrap: scene::WrapMode) -> [[f32; 3]; 2] {
    let [[mut a, mut b, mut c], [mut d, mut e, mut f]] = t;
    let largest = a.abs().max(b.abs()).max(d.abs()).max(e.abs());
    if largest > TRANSFORM_BOUND {
        let k = (TRANSFORM_BOUND as f64) / (largest as f64);
        for x in [&mut a, &mut b, &mut d, &mut e] {
            *x = (*x as f64 * k) as f32;
        }
    }
    for x in [&mut c, &mut f] {
        if x.abs() > TRANSFORM_BOUND {
            *x = match wrap {
                scene::WrapMode::Repeat => x.rem_euclid(1.0),
                scene::WrapMode::Mirror => x.rem_euclid(2.0),
                scene::WrapMode::Clamp => TRANSFORM_BOUND.copysign(*x),
            };
        }
    }
    [[a, b, c], [d, e, f]]
}

fn blend_factor(f: scene::BlendFactor) -> vk::BlendFactor {
    use scene::BlendFactor as F;
    match f {
        F::Zero => vk::BlendFactor::ZERO,
        F::One => vk::BlendFactor::ONE,
        F::SrcColor => vk::BlendFactor::SRC_COLOR,
        F::OneMinusSrcColor => vk::BlendFactor::ONE_MINUS_SRC_COLOR,
        F::DstColor => vk::BlendFactor::DST_COLOR,
        F::OneMinusDstColor => vk::BlendFactor::ONE_MINUS_DST_COLOR,
        F::SrcAlpha => vk::BlendFactor::SRC_ALPHA,
        F::OneMinusSrcAlpha => vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
        F::DstAlpha => vk::BlendFactor::DST_ALPHA,
        F::OneMinusDstAlpha => vk::BlendFactor::ONE_MINUS_DST_ALPHA,
    }
}

/// The scene's blending equation as the pipeline's. Output alpha is coverage: `"alpha"`
/// composites alpha with "over" (ONE, ONE_MINUS_SRC_ALPHA: a + (1 - a) Ad), `"additive"` and
/// `"multiply"` (and a table spelling their factors) add no coverage and keep the stored
/// alpha; any other table blends alpha with its own factors, as colour.
pub fn blend_state(b: &scene::Blend) -> crate::vk::pipeline::BlendState {
    use crate::vk::pipeline::BlendState;
    use scene::BlendOp as O;
    let mut state = BlendState::same(
        blend_factor(b.src),
        blend_factor(b.dst),
        match b.op {
            O::Add => vk::BlendOp::ADD,
            O::Subtract => vk::BlendOp::SUBTRACT,
            O::ReverseSubtract => vk::BlendOp::REVERSE_SUBTRACT,
            O::Min => vk::BlendOp::MIN,
            O::Max => vk::BlendOp::MAX,
        },
    );
    if *b == scene::Blend::ALPHA {
        state.alpha = Some((
            vk::BlendFactor::ONE,
            vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
            vk::BlendOp::ADD,
        ));
    } else if *b == scene::Blend::ADDITIVE || *b == scene::Blend::MULTIPLY {
        // 0 * a + 1 * Ad: the stored alpha kept exactly (blended, not masked: a partial write
        // mask costs llvmpipe about twice the draw).
        state.alpha = Some((
            vk::BlendFactor::ZERO,
            vk::BlendFactor::ONE,
            vk::BlendOp::ADD,
        ));
    }
    state
}

/// The colour target's format for `output.color`.
pub fn color_format(c: scene::ColorFormat) -> vk::Format {
    match c {
        // 8 bits a channel, stored sRGB-encoded: the frame buffer holds the PNG's values.
        scene::ColorFormat::Rgba8 => vk::Format::R8G8B8A8_SRGB,
        scene::ColorFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
        scene::ColorFormat::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
    }
}

/// The depth target's format for `output.depth`.
pub fn depth_format(d: scene::DepthFormat) -> vk::Format {
    match d {
        scene::DepthFormat::D16 => vk::Format::D16_UNORM,
        scene::DepthFormat::D24 => vk::Format::X8_D24_UNORM_PACK32,
        scene::DepthFormat::D32f => vk::Format::D32_SFLOAT,
    }
}
