//! A scene prepared on a device: the compiled plan, its images and its passes, ready to run
//! once (a render) or many times (a benchmark).

use crate::assets::{self, Assets, TextureData};
use crate::frame::{self, FrameLayout, Role};
use crate::graph::execute::{Executor, FrameStats, Pass};
use crate::graph::{self, Plan};
use crate::image_io::Rgba32f;
use crate::passes::encode::EncodePass;
use crate::passes::mipgen::{can_blit_linear, MipPass};
use crate::passes::output::{readback_buffer, OutputPass};
use crate::passes::overlay::OverlayPass;
use crate::passes::shade::{self, ShadeMaterial, ShadePass, ShadeSetup};
use crate::passes::upload::UploadPass;
use crate::scene::{self, Scene};
use crate::vk::{Buffer, Gpu};
use crate::InputError;
use anyhow::{Context as _, Result};
use ash::vk;
use glam::{Mat4, Vec3};
use std::time::Instant;

pub struct Renderer<'g> {
    gpu: &'g Gpu,
    pub layout: FrameLayout,
    pub plan: Plan,
    /// Time `graph::compile` took for this frame, in microseconds.
    pub compile_us: f64,
    exec: Option<Executor>,
    passes: Vec<Box<dyn Pass>>,
    readback: Option<Buffer>,
}

/// The camera's view and reversed-Z projection (near maps to depth 1, far to 0).
pub fn camera_matrices(scene: &Scene) -> (Mat4, Mat4) {
    let c = &scene.camera;
    let view = Mat4::look_at_rh(
        Vec3::from(c.position),
        Vec3::from(c.look_at),
        Vec3::from(c.up),
    );
    let aspect = scene.output.width as f32 / scene.output.height as f32;
    // glam's perspective_rh maps z_near to 0 and z_far to 1: swapping them reverses Z.
    let proj = Mat4::perspective_rh(c.fov_y.to_radians(), aspect, c.far, c.near);
    (view, proj)
}

fn frame_uniforms(scene: &Scene) -> Result<shade::FrameUniforms> {
    let (view, proj) = camera_matrices(scene);
    let mut u = shade::FrameUniforms {
        view_proj: (proj * view).to_cols_array_2d(),
        view: view.to_cols_array_2d(),
        camera_pos: [
            scene.camera.position[0],
            scene.camera.position[1],
            scene.camera.position[2],
            1.0,
        ],
        ambient: [
            scene.ambient.color[0],
            scene.ambient.color[1],
            scene.ambient.color[2],
            0.0,
        ],
        ..Default::default()
    };
    if scene.lights.len() > shade::MAX_LIGHTS {
        return Err(InputError(format!(
            "{}: lights: at most {} lights are supported, the scene has {}",
            scene.path.display(),
            shade::MAX_LIGHTS,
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
        u.lights[i] = shade::LightUniform {
            position,
            color: [c[0], c[1], c[2], 0.0],
        };
    }
    u.counts[0] = scene.lights.len() as u32;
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

fn address_mode(w: scene::WrapMode) -> vk::SamplerAddressMode {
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

fn material_uniforms(m: &scene::Material) -> shade::MaterialUniforms {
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
    shade::MaterialUniforms {
        color: [m.color[0], m.color[1], m.color[2], m.opacity],
        specular: [m.specular[0], m.specular[1], m.specular[2], m.shininess],
        mapping: [m.mapping_scale[0], m.mapping_scale[1], mapping, affine],
        flags: [
            u32::from(m.shading == scene::Shading::Unlit),
            u32::from(m.bump.is_some()),
            u32::from(m.normal_map.is_some()),
            u32::from(m.logic_op.is_some()),
        ],
        surface: [m.bump.as_ref().map_or(0.0, |b| b.scale), 0.0, 0.0, 0.0],
    }
}

/// Opaque draws first in scene order, then the translucent ones back to front by the view
/// depth of their object's centre (`view_z[mesh]`, more negative is farther). The sort is
/// stable: layers at equal depth keep scene order, so a tie resolves the same every run.
pub fn translucent_order(draws: Vec<shade::Draw>, view_z: &[f32]) -> Vec<shade::Draw> {
    let (opaque, mut translucent): (Vec<_>, Vec<_>) =
        draws.into_iter().partition(|d| d.pipeline == 0);
    translucent.sort_by(|a, b| view_z[a.mesh].total_cmp(&view_z[b.mesh]));
    opaque.into_iter().chain(translucent).collect()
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

/// The scene's blending equation as the pipeline's (colour and alpha alike).
pub fn blend_state(b: &scene::Blend) -> crate::vk::pipeline::BlendState {
    use scene::BlendOp as O;
    crate::vk::pipeline::BlendState {
        src: blend_factor(b.src),
        dst: blend_factor(b.dst),
        op: match b.op {
            O::Add => vk::BlendOp::ADD,
            O::Subtract => vk::BlendOp::SUBTRACT,
            O::ReverseSubtract => vk::BlendOp::REVERSE_SUBTRACT,
            O::Min => vk::BlendOp::MIN,
            O::Max => vk::BlendOp::MAX,
        },
    }
}

/// The material objects without one are drawn with: plain white Phong.
fn default_material() -> scene::Material {
    scene::Material::default()
}

impl<'g> Renderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene) -> Result<Self> {
        let assets = assets::load(scene)?;
        Self::with_assets(gpu, scene, &assets)
    }

    pub fn with_assets(gpu: &'g Gpu, scene: &Scene, assets: &Assets) -> Result<Self> {
        check_device(gpu, scene)?;
        let layout = frame::describe(scene, assets);
        let t0 = Instant::now();
        let plan = graph::compile(&layout.desc).context("compiling the frame graph")?;
        let compile_us = t0.elapsed().as_secs_f64() * 1e6;
        // Debug builds (every test) replay each plan against its declared accesses.
        if cfg!(debug_assertions) {
            if let Err(problems) = graph::check_hazards(&layout.desc, &plan) {
                anyhow::bail!(
                    "the frame graph's plan has hazards:\n{}",
                    problems.join("\n")
                );
            }
        }
        let mut r = Renderer {
            gpu,
            layout,
            plan,
            compile_us,
            exec: None,
            passes: Vec::new(),
            readback: None,
        };
        r.build_passes(scene, assets)?;
        r.exec = Some(Executor::new(gpu, &r.layout.desc, &r.plan)?);
        Ok(r)
    }

    fn build_passes(&mut self, scene: &Scene, assets: &Assets) -> Result<()> {
        let gpu = self.gpu;
        let desc = &self.layout.desc;
        let white = TextureData::white();
        for role in self.layout.roles.clone() {
            let pass: Box<dyn Pass> = match role {
                Role::Upload { image, texture } => {
                    let data = texture.map(|t| &assets.textures[t]).unwrap_or(&white);
                    let name = &desc.image(image).name;
                    Box::new(UploadPass::new(
                        gpu,
                        image,
                        1,
                        &data.bytes,
                        &format!("staging {name}"),
                    )?)
                }
                Role::Mip { image, level } => {
                    let d = desc.image(image);
                    if !can_blit_linear(gpu.format_features(d.format)) {
                        return Err(InputError(format!(
                            "{}: textures: the device cannot build mips of {:?} by linear blits",
                            scene.path.display(),
                            d.format
                        ))
                        .into());
                    }
                    Box::new(MipPass { image, level })
                }
                Role::Shade => {
                    let mut p = self.shade_pass(scene, assets, false)?;
                    p.keep_depth = frame::has_logic_ops(scene);
                    Box::new(p)
                }
                Role::LogicOps => Box::new(self.shade_pass(scene, assets, true)?),
                Role::Encode => {
                    let bits = self.layout.bits.expect("encode writes the bits image");
                    Box::new(EncodePass::new(gpu, self.layout.color, bits)?)
                }
                Role::Overlay { index, image } => {
                    let o = &scene.overlays[index];
                    let srgb = desc.image(image).format == vk::Format::R8G8B8A8_SRGB;
                    Box::new(OverlayPass::new(
                        gpu,
                        image,
                        self.layout.bits.expect("overlays write the bits image"),
                        o.at,
                        srgb,
                        vk::LogicOp::from_raw(o.op as i32),
                    )?)
                }
                Role::Output => {
                    let out = self.layout.bits.unwrap_or(self.layout.color);
                    let buffer = readback_buffer(gpu, desc, out)?;
                    let pass = OutputPass {
                        image: out,
                        buffer: buffer.handle,
                    };
                    self.readback = Some(buffer);
                    Box::new(pass)
                }
            };
            self.passes.push(pass);
        }
        Ok(())
    }

    /// The shade pass (`logic` false: every object but the logic-op ones) or the logic-op
    /// pass (`logic` true: only those, onto the stored bits).
    fn shade_pass(&self, scene: &Scene, assets: &Assets, logic: bool) -> Result<ShadePass> {
        let gpu = self.gpu;
        let anisotropy = gpu.features.sampler_anisotropy == vk::TRUE;
        let mut materials: Vec<ShadeMaterial> = scene
            .materials
            .iter()
            .map(|m| ShadeMaterial {
                uniforms: material_uniforms(m),
                texture: m.texture.and_then(|t| self.layout.textures[t]),
                sampler: sampler_info(&m.filter, anisotropy),
                height: m.bump.as_ref().and_then(|b| self.layout.textures[b.height]),
                normal: m.normal_map.and_then(|t| self.layout.textures[t]),
            })
            .collect();
        let default_index = materials.len();
        let fallback = default_material();
        materials.push(ShadeMaterial {
            uniforms: material_uniforms(&fallback),
            texture: None,
            sampler: sampler_info(&fallback.filter, anisotropy),
            height: None,
            normal: None,
        });
        let mut meshes = Vec::new();
        let mut draws = Vec::new();
        let mut blends: Vec<scene::Blend> = Vec::new();
        let mut logic_ops: Vec<vk::LogicOp> = Vec::new();
        let (view, _) = camera_matrices(scene);
        let mut view_z = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let m = &assets.meshes[i];
            meshes.push(shade::GpuMesh::new(
                gpu,
                &m.vertices,
                &m.indices,
                &format!("object {i}"),
            )?);
            let model = o.model_matrix(0.0);
            let normal = Mat4::from_mat3(o.normal_matrix(0.0));
            let material = o.material.map(|m| &scene.materials[m]);
            let op = material.and_then(|m| m.logic_op);
            if op.is_some() != logic {
                view_z.push(0.0);
                continue;
            }
            let pipeline = match material {
                Some(m) if op.is_some() => {
                    let v = vk::LogicOp::from_raw(m.logic_op.map_or(0, |o| o as i32));
                    let k = logic_ops.iter().position(|o| *o == v).unwrap_or_else(|| {
                        logic_ops.push(v);
                        logic_ops.len() - 1
                    });
                    k + 1
                }
                Some(m) if m.is_translucent() => {
                    let k = blends
                        .iter()
                        .position(|b| *b == m.blend)
                        .unwrap_or_else(|| {
                            blends.push(m.blend);
                            blends.len() - 1
                        });
                    k + 1
                }
                _ => 0,
            };
            view_z.push((view * model).w_axis.z);
            draws.push(shade::Draw {
                mesh: i,
                material: o.material.unwrap_or(default_index),
                push: shade::ObjectPush {
                    model: model.to_cols_array_2d(),
                    normal_matrix: normal.to_cols_array_2d(),
                },
                pipeline,
            });
        }
        let draws = translucent_order(draws, &view_z);
        let bg = scene.output.background;
        let target = match (logic, self.layout.bits) {
            (true, Some(bits)) => bits,
            _ => self.layout.color,
        };
        ShadePass::new(
            gpu,
            ShadeSetup {
                targets: shade::Targets {
                    color: target,
                    depth: self.layout.depth,
                    clear: [bg[0], bg[1], bg[2], 1.0],
                },
                white: self.layout.white.unwrap_or(self.layout.color),
                color_format: self.layout.desc.image(target).format,
                depth_format: self.layout.desc.image(self.layout.depth).format,
                frame: frame_uniforms(scene)?,
                materials: &materials,
                meshes,
                draws,
                blends: blends.iter().map(blend_state).collect(),
                logic_ops,
                load: logic,
            },
        )
    }

    /// Run the plan once.
    pub fn run(&self) -> Result<FrameStats> {
        self.exec.as_ref().expect("executor").run(
            self.gpu,
            &self.layout.desc,
            &self.plan,
            &self.passes,
        )
    }

    /// The output image as linear float, after [`Renderer::run`].
    pub fn read_output(&self) -> Result<Rgba32f> {
        let bytes = self.readback.as_ref().expect("readback buffer").bytes();
        if let Some(bits) = self.layout.bits {
            // The stored bits are sRGB-encoded colour: decode them as such.
            let d = self.layout.desc.image(bits);
            return Ok(decode_texels(
                vk::Format::R8G8B8A8_SRGB,
                d.width,
                d.height,
                bytes,
            ));
        }
        let d = self.layout.desc.image(self.layout.color);
        Ok(decode_texels(d.format, d.width, d.height, bytes))
    }

    /// The 8-bit output's stored bits (what the PNG holds), when the scene works on them
    /// (overlays); None otherwise.
    pub fn read_output_bits(&self) -> Option<crate::image_io::Rgba8> {
        let bits = self.layout.bits?;
        let d = self.layout.desc.image(bits);
        let bytes = self.readback.as_ref().expect("readback buffer").bytes();
        let n = (d.width * d.height) as usize;
        Some(crate::image_io::Rgba8 {
            width: d.width,
            height: d.height,
            pixels: bytes[..n * 4]
                .chunks_exact(4)
                .map(|p| [p[0], p[1], p[2], p[3]])
                .collect(),
        })
    }

    /// Image memory the plan allocated, in bytes.
    pub fn image_bytes(&self) -> u64 {
        self.exec.as_ref().map_or(0, |e| e.image_bytes)
    }
}

/// Read back texels of `format` as linear RGBA float.
pub fn decode_texels(format: vk::Format, width: u32, height: u32, bytes: &[u8]) -> Rgba32f {
    let n = (width * height) as usize;
    let pixels = match format {
        vk::Format::R8G8B8A8_SRGB => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| {
                [
                    crate::image_io::srgb8_to_linear(p[0]),
                    crate::image_io::srgb8_to_linear(p[1]),
                    crate::image_io::srgb8_to_linear(p[2]),
                    p[3] as f32 / 255.0,
                ]
            })
            .collect(),
        vk::Format::R8G8B8A8_UNORM => bytes[..n * 4]
            .chunks_exact(4)
            .map(|p| [0, 1, 2, 3].map(|i| p[i] as f32 / 255.0))
            .collect(),
        vk::Format::R16G16B16A16_SFLOAT => bytes[..n * 8]
            .chunks_exact(8)
            .map(|p| {
                [0, 1, 2, 3].map(|i| half::f16::from_le_bytes([p[2 * i], p[2 * i + 1]]).to_f32())
            })
            .collect(),
        vk::Format::R32G32B32A32_SFLOAT => bytes[..n * 16]
            .chunks_exact(16)
            .map(|p| {
                [0, 1, 2, 3].map(|i| {
                    f32::from_le_bytes([p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]])
                })
            })
            .collect(),
        other => panic!("no decoder for {other:?}"),
    };
    Rgba32f {
        width,
        height,
        pixels,
    }
}

/// Check what the scene asks of the device: sizes, formats, anisotropy (exit 2 when it can't).
fn check_device(gpu: &Gpu, scene: &Scene) -> Result<()> {
    let l = gpu.limits();
    let limits = scene::DeviceLimits {
        max_image_dimension_2d: l.max_image_dimension2_d,
        max_sampler_anisotropy: if gpu.features.sampler_anisotropy == vk::TRUE {
            l.max_sampler_anisotropy
        } else {
            1.0
        },
        max_framebuffer_width: l.max_framebuffer_width,
        max_framebuffer_height: l.max_framebuffer_height,
    };
    scene::check_limits(scene, &limits).map_err(|e| InputError(e.to_string()))?;
    let checks = [
        (
            frame::color_format(scene.output.color),
            vk::FormatFeatureFlags::COLOR_ATTACHMENT,
            "output.color",
        ),
        (
            frame::depth_format(scene.output.depth),
            vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT,
            "output.depth",
        ),
    ];
    for (format, need, key) in checks {
        if !gpu.format_features(format).contains(need) {
            return Err(InputError(format!(
                "{}: {key}: the device cannot render to {format:?}",
                scene.path.display()
            ))
            .into());
        }
    }
    Ok(())
}

impl Drop for Renderer<'_> {
    fn drop(&mut self) {
        unsafe {
            let _ = self.gpu.device.device_wait_idle();
        }
        for p in self.passes.drain(..) {
            p.destroy(self.gpu);
        }
        if let Some(b) = self.readback.take() {
            self.gpu.destroy_buffer(b);
        }
        if let Some(e) = self.exec.take() {
            e.destroy(self.gpu);
        }
    }
}
