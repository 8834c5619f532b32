//! Accumulation samples: one shading pass that draws every sample's depth pre-pass and
//! its shading (EQUAL-tested, added into the accumulation image), each sample with its own
//! camera (lens, sub-pixel jitter) and object matrices (motion), from one uniform buffer.
//!
//! Each sample is what a single-sample frame with its camera would draw: MASK materials
//! alpha-test in the pre-pass as in their shading (a depth-only variant of the same shaders),
//! and translucent draws come after the opaque ones and the background, tested against the
//! sample's depth without writing it and blended in the single-sample order. They blend within
//! the sample's own image (the add-pass path, `Features::pingpong`), never with the sum.

use super::variant::ShadeVariant;
use super::{
    additive, begin_rendering, bind_if_new, cull_mode, draw_variant, Draw, ShadeIo, ShadePass,
    ShadeSetup,
};
use crate::camera::View;
use crate::graph::execute::RecordCtx;
use crate::scene::Scene;
use crate::shading::{frame_uniforms, FrameUniforms, ObjectPush};
use crate::vk::pipeline::{GraphicsDesc, VertexInput};
use crate::vk::{Buffer, Gpu, Owned};
use anyhow::Result;
use ash::vk;
use glam::Mat4;

/// What an accumulating shade pass draws per sample (src/passes/accumulate.rs records it).
pub struct SampleData {
    /// Each sample's frame uniforms (camera on the lens, sub-pixel jitter).
    pub frames: Vec<FrameUniforms>,
    /// `pushes[sample][draw]`: each draw's matrices at the sample's time.
    pub pushes: Vec<Vec<ObjectPush>>,
    /// Added where no object covers the pixel.
    pub background: [f32; 4],
    /// With `[environment] show`: each sample's inverse view-projection, for the environment
    /// background drawn (instead of `background`) where no object covers the pixel.
    pub env_background: Option<Vec<[[f32; 4]; 4]>>,
    /// Write each sample into its own image without blending (the device cannot blend into
    /// RGBA32F; an add pass sums the samples): every draw overwrites, every sample clears.
    pub pingpong: bool,
    /// Each sample has a depth pre-pass (EQUAL-tested shading); else the draws come in the
    /// painter's order and write the sample's depth (`Features::sample_order`).
    pub pre_pass: bool,
}

/// Whether the sum starts at samples x background and each opaque fragment adds its colour
/// less the background (the MINUS_BACKGROUND variant), instead of a full-screen background
/// draw per sample, which cost about 15% of a main pass on llvmpipe. Not with a sample image
/// of its own (`pingpong`: its translucent draws blend over the background) nor an
/// environment background (it differs per pixel). A view's refinement step, which holds only
/// the first samples of such a sum, resolves it less the background still to come
/// (src/frame/shading.rs).
pub fn folds_background(pingpong: bool, env_background: bool) -> bool {
    !pingpong && !env_background
}

impl SampleData {
    pub fn folds_background(&self) -> bool {
        folds_background(self.pingpong, self.env_background.is_some())
    }
}

/// Each accumulation sample's frame uniforms and object matrices.
pub fn sample_data(scene: &Scene, draws: &[Draw], pingpong: bool) -> Result<SampleData> {
    let camera = View::camera(scene);
    let bg = scene.output.background;
    let mut base = frame_uniforms(scene, &camera)?;
    base.background = [bg[0], bg[1], bg[2], 1.0];
    let cams = (camera.view, camera.proj);
    let jitter = crate::accum::Jitter::of(scene);
    let mut frames = Vec::new();
    let mut pushes = Vec::new();
    for s in crate::accum::scene_samples(scene) {
        let c = crate::accum::camera_sample(scene, cams, jitter, &s);
        let mut u = base;
        if jitter.lens || jitter.pixel {
            u.view_proj = c.view_proj().to_cols_array_2d();
            u.view = c.view.to_cols_array_2d();
            u.camera_pos = [c.eye.x, c.eye.y, c.eye.z, 1.0];
        }
        frames.push(u);
        pushes.push(
            draws
                .iter()
                .map(|d| {
                    let o = &scene.objects[d.object];
                    ObjectPush {
                        model: o.model_matrix(c.time).to_cols_array_2d(),
                        normal_matrix: Mat4::from_mat3(o.normal_matrix(c.time)).to_cols_array_2d(),
                    }
                })
                .collect(),
        );
    }
    Ok(SampleData {
        frames,
        pushes,
        background: base.background,
        env_background: None,
        pingpong,
        pre_pass: true,
    })
}

/// The depth pre-pass pipelines, by (depth-only variant of a MASK draw, or None; cull mode).
pub(super) type DepthPipelines = Vec<((Option<ShadeVariant>, u32), Owned<vk::Pipeline>)>;

pub(super) struct AccumState {
    /// Bytes between samples' frame uniforms (a dynamic offset).
    pub(super) stride: u32,
    /// The pre-pass pipelines, by (depth-only variant of a MASK draw, or None; cull mode).
    pub(super) _depth_pipelines: DepthPipelines,
    /// Each draw's pre-pass pipeline; None for translucent draws, which write no depth.
    pub(super) depth_draws: Vec<Option<vk::Pipeline>>,
    /// The constant background's pipeline (with its layout), where a sample draws it: in a
    /// sample image of its own without an environment background.
    pub(super) background_pipeline: Option<(Owned<vk::PipelineLayout>, Owned<vk::Pipeline>)>,
    pub(super) pushes: Vec<Vec<ObjectPush>>,
    pub(super) background: [f32; 4],
    /// Samples overwrite their own image (see `SampleData::pingpong`).
    pub(super) pingpong: bool,
    /// See `SampleData::pre_pass`.
    pub(super) pre_pass: bool,
    /// The environment background's pipeline and each sample's inverse view-projection.
    pub(super) env_background: Option<(crate::passes::envset::EnvPipeline, Vec<[[f32; 4]; 4]>)>,
}

impl AccumState {
    /// The per-sample uniform buffer and the pre-pass and background pipelines.
    pub(super) fn new(
        gpu: &Gpu,
        s: &ShadeSetup,
        layout: vk::PipelineLayout,
        d: SampleData,
    ) -> Result<(Buffer, AccumState)> {
        if !d.pingpong && s.draws.iter().any(|d| d.pipeline != 0) {
            // Blending into the running sum would weigh the earlier samples by the draw's alpha.
            anyhow::bail!("translucent accumulation samples need a sample image of their own");
        }
        let align = gpu.limits().min_uniform_buffer_offset_alignment.max(16) as usize;
        let size = std::mem::size_of::<FrameUniforms>();
        let stride = size.div_ceil(align) * align;
        let mut bytes = vec![0u8; stride * d.frames.len()];
        for (i, f) in d.frames.iter().enumerate() {
            bytes[i * stride..i * stride + size].copy_from_slice(bytemuck::bytes_of(f));
        }
        let ubo = gpu.upload_buffer(
            &bytes,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            "sample frame uniforms",
        )?;
        let (depth_pipelines, depth_draws) = match d.pre_pass {
            true => depth_pipelines(gpu, s, layout)?,
            false => (Vec::new(), Vec::new()),
        };
        let background_pipeline = match !d.folds_background() && d.env_background.is_none() {
            true => Some(crate::passes::fullscreen::constant_pipeline(
                gpu,
                s.color_format,
                Some((s.depth_format, vk::CompareOp::EQUAL)),
                additive(d.pingpong),
            )?),
            false => None,
        };
        let env_background = match (d.env_background, s.env.as_ref()) {
            (Some(m), Some(env)) => Some((
                crate::passes::envset::EnvPipeline::with_state(
                    gpu,
                    "environment background (accumulated)",
                    env,
                    &crate::passes::envset::background_frag(env)?,
                    64,
                    s.color_format,
                    Some((s.depth_format, vk::CompareOp::EQUAL)),
                    additive(d.pingpong),
                )?,
                m,
            )),
            (Some(_), None) => {
                anyhow::bail!("an environment background without an environment set")
            }
            (None, _) => None,
        };
        Ok((
            ubo,
            AccumState {
                pingpong: d.pingpong,
                pre_pass: d.pre_pass,
                env_background,
                stride: stride as u32,
                _depth_pipelines: depth_pipelines,
                depth_draws,
                background_pipeline,
                pushes: d.pushes,
                background: d.background,
            },
        ))
    }
}

impl ShadePass {
    /// The number of samples an accumulating pass holds (0 for a plain pass).
    pub fn sample_count(&self) -> usize {
        self.accum.as_ref().map_or(0, |a| a.pushes.len())
    }

    /// Sample `sample`'s draws of `phase` with its matrices, each through its pipeline.
    fn draw_sample(
        &self,
        ctx: &RecordCtx,
        io: &ShadeIo,
        phase: Phase,
        sample: usize,
    ) -> Result<()> {
        self.ensure_frame_set(ctx);
        let a = self.accum.as_ref().expect("an accumulating shade pass");
        let mut bound = vk::Pipeline::null();
        unsafe {
            ctx.gpu.device.cmd_bind_descriptor_sets(
                ctx.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                *self.layout,
                0,
                &[self.frame_set],
                &[a.stride * sample as u32],
            );
        }
        for (k, d) in self.draws.iter().enumerate() {
            let (pipeline, materials) = match phase {
                Phase::Depth => match a.depth_draws[k] {
                    // A MASK draw's pre-pass reads its material (alpha and base texture).
                    Some(p) => (p, self.is_mask(d)),
                    None => continue,
                },
                Phase::Opaque if d.pipeline == 0 => (self.draw_pipelines[k], true),
                Phase::Translucent if d.pipeline != 0 => (self.draw_pipelines[k], true),
                _ => continue,
            };
            bind_if_new(ctx, &mut bound, pipeline);
            self.draw(ctx, io, d, &a.pushes[sample][k], materials)?;
        }
        Ok(())
    }

    fn is_mask(&self, d: &Draw) -> bool {
        self.materials_mask[d.material]
    }

    /// Sample `sample`'s depth pre-pass: clears and fills the depth target.
    pub fn record_depth(&self, ctx: &RecordCtx, io: &ShadeIo, sample: usize) -> Result<()> {
        let extent = ctx.extent(&io.depth, 0);
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(&io.depth, 0, 0)?)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 0.0,
                    stencil: 0,
                },
            });
        begin_rendering(ctx, extent, &[], &depth);
        self.draw_sample(ctx, io, Phase::Depth, sample)?;
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
        Ok(())
    }

    /// Sample `sample`'s shading, added into the accumulation image (cleared first when
    /// `clear`): the opaque draws, the background where the pre-pass (or the opaque draws)
    /// left the far plane, then the translucent draws (only in a sample image of its own,
    /// `pingpong`). Without a pre-pass the sample clears its depth, and stores it when
    /// `keep_depth`.
    pub fn record_sample(
        &self,
        ctx: &RecordCtx,
        io: &ShadeIo,
        sample: usize,
        clear: bool,
        keep_depth: bool,
    ) -> Result<()> {
        let a = self.accum.as_ref().expect("an accumulating shade pass");
        let clear = clear || a.pingpong;
        let start = match folds_background(a.pingpong, a.env_background.is_some()) {
            true => a.background.map(|c| c * a.pushes.len() as f32),
            false => [0.0; 4],
        };
        let dev = &ctx.gpu.device;
        let cmd = ctx.cmd;
        let extent = ctx.extent(io.color()?, 0);
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(io.color()?, 0, 0)?)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if clear {
                vk::AttachmentLoadOp::CLEAR
            } else {
                vk::AttachmentLoadOp::LOAD
            })
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                color: vk::ClearColorValue { float32: start },
            })];
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(&io.depth, 0, 0)?);
        let depth = match a.pre_pass {
            true => depth
                .image_layout(vk::ImageLayout::DEPTH_READ_ONLY_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::LOAD)
                .store_op(vk::AttachmentStoreOp::NONE),
            false => depth
                .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(match keep_depth {
                    true => vk::AttachmentStoreOp::STORE,
                    false => vk::AttachmentStoreOp::DONT_CARE,
                })
                .clear_value(vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue {
                        depth: 0.0, // reversed Z: the far plane
                        stencil: 0,
                    },
                }),
        };
        begin_rendering(ctx, extent, &color, &depth);
        self.draw_sample(ctx, io, Phase::Opaque, sample)?;
        if let (Some((p, inv)), Some(env)) = (&a.env_background, &self.env) {
            unsafe {
                dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, *p.pipeline);
            }
            env.bind(ctx, &io.sampled, *p.layout, 2)?;
            let area = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent,
            };
            p.draw(ctx, area, bytemuck::bytes_of(&inv[sample]));
            // Back to the shading passes' y-flipped viewport.
            ctx.gpu.set_viewport(cmd, extent);
        } else if let Some((layout, pipeline)) = &a.background_pipeline {
            unsafe {
                dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, **pipeline);
                dev.cmd_push_constants(
                    cmd,
                    **layout,
                    vk::ShaderStageFlags::FRAGMENT,
                    0,
                    bytemuck::bytes_of(&a.background),
                );
                dev.cmd_draw(cmd, 3, 1, 0, 0);
            }
        }
        self.draw_sample(ctx, io, Phase::Translucent, sample)?;
        unsafe { dev.cmd_end_rendering(cmd) };
        Ok(())
    }
}

/// Which of a sample's draws `draw_sample` records.
#[derive(Clone, Copy, PartialEq)]
enum Phase {
    /// The depth pre-pass: every draw but the translucent ones.
    Depth,
    Opaque,
    Translucent,
}

/// The depth pre-pass pipelines and each draw's: the plain position-only one, or for a MASK
/// material the depth-only variant of its shaders (the same vertex shader as its shading, so
/// the same depth, and the same alpha test); culled as the draw's shading is, so that a face
/// its shading skips leaves nothing in the depth either.
fn depth_pipelines(
    gpu: &Gpu,
    s: &ShadeSetup,
    layout: vk::PipelineLayout,
) -> Result<(DepthPipelines, Vec<Option<vk::Pipeline>>)> {
    // On a failure the pipelines made before drop.
    let mut made: DepthPipelines = Vec::new();
    let mut per_draw = Vec::new();
    {
        for d in &s.draws {
            // Translucent draws write no depth (an OIT pass holds only those).
            if d.pipeline != 0 || s.oit.is_some() {
                per_draw.push(None);
                continue;
            }
            let mask = s.materials[d.material].uniforms.alpha[0] == 2.0;
            let key = (
                mask.then(|| draw_variant(s, d).depth_only()),
                cull_mode(s, d).as_raw(),
            );
            if let Some((_, p)) = made.iter().find(|(k, _)| *k == key) {
                per_draw.push(Some(p.raw()));
                continue;
            }
            let mut g = GraphicsDesc {
                name: "depth pre-pass",
                vert: crate::shaders::DEPTH_VERT,
                frag: crate::shaders::DEPTH_FRAG,
                layout,
                color_formats: &[],
                depth_format: Some(s.depth_format),
                depth_test: Some(vk::CompareOp::GREATER),
                depth_write: true,
                blend: None,
                logic_op: None,
                input: VertexInput::MeshPosition(super::MESH_LAYOUT),
                cull: vk::CullModeFlags::from_raw(key.1),
            };
            let modules = match key.0 {
                Some(v) => Some(v.modules()?),
                None => None,
            };
            if let (Some(v), Some((vert, frag))) = (key.0, modules.as_ref()) {
                g.name = "depth pre-pass (alpha test)";
                g.vert = vert;
                g.frag = frag;
                g.input = VertexInput::Attributes(super::MESH_LAYOUT, v.attributes());
            }
            let p = gpu.create_graphics_pipeline(&g)?;
            per_draw.push(Some(p.raw()));
            made.push((key, p));
        }
    }
    Ok((made, per_draw))
}
