//! The environment's descriptor set (set 2 of shaders/common/envmap.glsl): its uniforms, a
//! cube, a lat-long and a sphere slot, and two samplers. The shading, background and
//! conversion passes each own one. A set writes only the slots that hold an image: every
//! shader reading set 2 is specialized to one layout (`ENV_LAYOUT`) and declares only that
//! image, so an empty slot is never statically used and needs no placeholder.

use crate::envmap::EnvLayout;
use crate::graph::execute::RecordCtx;
use crate::graph::{ImageId, PassBuilder, ReadSet};
use crate::vk::{Buffer, Gpu, Owned};
use anyhow::Result;
use ash::vk;
use std::cell::Cell;

/// Layout codes of envmap.glsl: `envmap::EnvLayout`'s.
pub const LAYOUT_COLOR: u32 = EnvLayout::Color.code();
pub const LAYOUT_CUBE: u32 = EnvLayout::Cube.code();
pub const LAYOUT_LATLONG: u32 = EnvLayout::Latlong.code();
pub const LAYOUT_SPHERE: u32 = EnvLayout::Sphere.code();

/// Mirrors `EnvUniforms` in shaders/common/envmap.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EnvUniforms {
    pub color: [f32; 4],
    /// x: lat-long directions on pixel centres; y: 1 in a flat mirror's own set.
    pub params: [f32; 4],
    /// A flat mirror's pre-pass view-projection (world -> its image).
    pub mirror_view_proj: [[f32; 4]; 4],
    /// The procedural sky's sun (`env_sun`): xyz the unit direction towards it, w its angular
    /// radius in radians.
    pub sun: [f32; 4],
    /// rgb: `sun_color * sun_intensity`; w: 1 when there is a sun (the ENV_SUN variants).
    pub sun_radiance: [f32; 4],
}

impl EnvUniforms {
    /// Whether lookups through these uniforms add the sun disc.
    pub fn has_sun(&self) -> bool {
        self.sun_radiance[3] > 0.5
    }

    /// These uniforms without the sun: for an image that already holds it (a mirror's pre-pass).
    pub fn without_sun(self) -> Self {
        EnvUniforms {
            sun: [0.0; 4],
            sun_radiance: [0.0; 4],
            ..self
        }
    }
}

/// The images a set binds: a slot is empty where nothing reads that layout.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvImages {
    pub cube: Option<ImageId>,
    pub latlong: Option<ImageId>,
    pub sphere: Option<ImageId>,
}

impl EnvImages {
    /// Every bound image, each once, in id order.
    pub fn ids(&self) -> Vec<ImageId> {
        let mut ids: Vec<ImageId> = [self.cube, self.latlong, self.sphere]
            .into_iter()
            .flatten()
            .collect();
        ids.sort();
        ids.dedup();
        ids
    }

    /// The slot of layout `code` (LAYOUT_CUBE, LAYOUT_LATLONG or LAYOUT_SPHERE).
    pub fn slot(&mut self, code: u32) -> &mut Option<ImageId> {
        match code {
            LAYOUT_CUBE => &mut self.cube,
            LAYOUT_LATLONG => &mut self.latlong,
            _ => &mut self.sphere,
        }
    }

    /// Declare the pass's sampled reads of every bound image (each image once).
    pub fn declare(&self, p: &mut PassBuilder) -> ReadSet {
        ReadSet::new(self.ids().into_iter().map(|i| p.sampled(i)).collect())
    }
}

/// What a pass binds as its environment set: the images and their uniforms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvBinding {
    pub images: EnvImages,
    pub uniforms: EnvUniforms,
}

pub struct EnvSet {
    pub layout: Owned<vk::DescriptorSetLayout>,
    /// Freed with its pool.
    set: vk::DescriptorSet,
    _pool: Owned<vk::DescriptorPool>,
    ubo: Buffer,
    samplers: [Owned<vk::Sampler>; 2],
    images: EnvImages,
    written: Cell<bool>,
    /// A flat mirror's own set (its image in the lat-long slot): the REFLECT variant reads it.
    pub flat_mirror: bool,
    /// The environment's own layout (LAYOUT_*): what a background drawn from this set reads.
    pub own_layout: u32,
    /// Lookups through this set add the sky's sun disc (the ENV_SUN variants).
    pub sun: bool,
}

impl EnvSet {
    pub fn new(gpu: &Gpu, images: EnvImages, uniforms: EnvUniforms) -> Result<Self> {
        // The one allocation first; then the handles, each released on a later failure.
        let ubo = gpu.upload_buffer(
            bytemuck::bytes_of(&uniforms),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            "environment uniforms",
        )?;
        let (layout, pool, set, samplers) = Self::create_handles(gpu)?;
        Ok(EnvSet {
            layout,
            set,
            _pool: pool,
            ubo,
            samplers,
            images,
            written: Cell::new(false),
            flat_mirror: uniforms.params[1] > 0.5,
            own_layout: uniforms.color[3] as u32,
            sun: uniforms.has_sun(),
        })
    }

    /// The set's layout, pool, set and samplers (on a failure, those made before drop).
    #[allow(clippy::type_complexity)]
    fn create_handles(
        gpu: &Gpu,
    ) -> Result<(
        Owned<vk::DescriptorSetLayout>,
        Owned<vk::DescriptorPool>,
        vk::DescriptorSet,
        [Owned<vk::Sampler>; 2],
    )> {
        let dev = &gpu.device;
        let ty = [
            vk::DescriptorType::UNIFORM_BUFFER,
            vk::DescriptorType::SAMPLED_IMAGE,
            vk::DescriptorType::SAMPLED_IMAGE,
            vk::DescriptorType::SAMPLED_IMAGE,
            vk::DescriptorType::SAMPLER,
            vk::DescriptorType::SAMPLER,
        ];
        let bindings: Vec<_> = ty
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(t)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::FRAGMENT)
            })
            .collect();
        let layout = gpu.own(unsafe {
            dev.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )?
        });
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: 1,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: 3,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLER,
                descriptor_count: 2,
            },
        ];
        let pool = gpu.own(unsafe {
            dev.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1)
                    .pool_sizes(&sizes),
                None,
            )?
        });
        let set = unsafe {
            dev.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(*pool)
                    .set_layouts(&[*layout]),
            )?[0]
        };
        let sampler = |u: vk::SamplerAddressMode| {
            vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::LINEAR)
                .min_filter(vk::Filter::LINEAR)
                .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
                .address_mode_u(u)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .min_lod(0.0)
                .max_lod(vk::LOD_CLAMP_NONE)
        };
        let [repeat, clamp] = [
            vk::SamplerAddressMode::REPEAT,
            vk::SamplerAddressMode::CLAMP_TO_EDGE,
        ]
        .map(sampler);
        let repeat = gpu.own(unsafe { dev.create_sampler(&repeat, None)? });
        let clamp = gpu.own(unsafe { dev.create_sampler(&clamp, None)? });
        Ok((layout, pool, set, [repeat, clamp]))
    }

    /// Write the descriptors (once) and bind the set as `index` of `pipeline_layout`.
    /// `reads`: the recording pass's handles of the images.
    pub fn bind(
        &self,
        ctx: &RecordCtx,
        reads: &ReadSet,
        pipeline_layout: vk::PipelineLayout,
        index: u32,
    ) -> Result<()> {
        let dev = &ctx.gpu.device;
        if !self.written.get() {
            let ubo = [vk::DescriptorBufferInfo {
                buffer: self.ubo.handle,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }];
            let image = |id: Option<ImageId>| -> Result<Option<[vk::DescriptorImageInfo; 1]>> {
                id.map(|id| {
                    Ok([vk::DescriptorImageInfo {
                        sampler: vk::Sampler::null(),
                        image_view: ctx.sampled_view(reads.get(id)?)?,
                        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    }])
                })
                .transpose()
            };
            let images = [
                image(self.images.cube)?,
                image(self.images.latlong)?,
                image(self.images.sphere)?,
            ];
            let samplers = self.samplers.each_ref().map(|s| {
                [vk::DescriptorImageInfo {
                    sampler: **s,
                    image_view: vk::ImageView::null(),
                    image_layout: vk::ImageLayout::UNDEFINED,
                }]
            });
            let mut writes = vec![vk::WriteDescriptorSet::default()
                .dst_set(self.set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&ubo)];
            for (i, info) in images.iter().enumerate() {
                let Some(info) = info else { continue };
                writes.push(
                    vk::WriteDescriptorSet::default()
                        .dst_set(self.set)
                        .dst_binding(1 + i as u32)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(info),
                );
            }
            for (i, info) in samplers.iter().enumerate() {
                writes.push(
                    vk::WriteDescriptorSet::default()
                        .dst_set(self.set)
                        .dst_binding(4 + i as u32)
                        .descriptor_type(vk::DescriptorType::SAMPLER)
                        .image_info(info),
                );
            }
            unsafe { dev.update_descriptor_sets(&writes, &[]) };
            self.written.set(true);
        }
        unsafe {
            dev.cmd_bind_descriptor_sets(
                ctx.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                pipeline_layout,
                index,
                &[self.set],
                &[],
            )
        };
        Ok(())
    }
}

/// shaders/env_background.frag for the environment of `set`: its own layout, and its sun.
pub fn background_frag(set: &EnvSet) -> Result<std::sync::Arc<[u8]>> {
    specialized(
        "env_background.frag",
        crate::shaders::ENV_BACKGROUND_FRAG_SOURCE,
        set.own_layout,
        set.sun,
    )
}

/// shaders/env_convert.frag reading a source of layout `code` (LAYOUT_*). A conversion never
/// adds the sun: the converted map is looked up with the scene's uniforms, which add it.
pub fn convert_frag(code: u32) -> Result<std::sync::Arc<[u8]>> {
    specialized(
        "env_convert.frag",
        crate::shaders::ENV_CONVERT_FRAG_SOURCE,
        code,
        false,
    )
}

fn specialized(
    name: &'static str,
    source: &str,
    code: u32,
    sun: bool,
) -> Result<std::sync::Arc<[u8]>> {
    let defines = [("ENV_LAYOUT", code), ("ENV_SUN", u32::from(sun))]
        .into_iter()
        .collect();
    crate::shader_compile::compile(name, source, naga::ShaderStage::Fragment, &defines)
}

/// A fullscreen pipeline whose fragment shader reads the environment as set 2 (sets 0 and
/// 1 empty) and takes `push_size` bytes of fragment push constants.
pub struct EnvPipeline {
    pub pipeline: Owned<vk::Pipeline>,
    pub layout: Owned<vk::PipelineLayout>,
    pub empty: Owned<vk::DescriptorSetLayout>,
}

impl EnvPipeline {
    pub fn new(
        gpu: &Gpu,
        name: &str,
        env: &EnvSet,
        frag: &[u8],
        push_size: u32,
        format: vk::Format,
    ) -> Result<Self> {
        Self::with_state(gpu, name, env, frag, push_size, format, None, None)
    }

    /// [`EnvPipeline::new`] with a depth test (no writes) and blending: the environment
    /// added into an accumulation image where the depth pre-pass left the far plane.
    #[allow(clippy::too_many_arguments)]
    pub fn with_state(
        gpu: &Gpu,
        name: &str,
        env: &EnvSet,
        frag: &[u8],
        push_size: u32,
        format: vk::Format,
        depth: Option<(vk::Format, vk::CompareOp)>,
        blend: Option<crate::vk::pipeline::BlendState>,
    ) -> Result<Self> {
        let dev = &gpu.device;
        let empty = gpu.own(unsafe {
            dev.create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default(), None)?
        });
        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: push_size,
        }];
        let sets = [*empty, *empty, *env.layout];
        let layout = gpu.own(unsafe {
            dev.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&sets)
                    .push_constant_ranges(&push),
                None,
            )?
        });
        let pipeline = gpu.create_graphics_pipeline(&crate::vk::pipeline::GraphicsDesc {
            name,
            vert: crate::shaders::FULLSCREEN_VERT,
            frag,
            layout: *layout,
            color_formats: &[format],
            depth_format: depth.map(|d| d.0),
            depth_test: depth.map(|d| d.1),
            depth_write: false,
            blend,
            logic_op: None,
            input: crate::vk::pipeline::VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        })?;
        Ok(EnvPipeline {
            empty,
            layout,
            pipeline,
        })
    }

    /// Draw the fullscreen triangle into `view` (`extent`, viewport `area`) with `push`.
    pub fn begin(
        &self,
        ctx: &RecordCtx,
        env: &EnvSet,
        reads: &ReadSet,
        view: vk::ImageView,
        extent: vk::Extent2D,
    ) -> Result<()> {
        let dev = &ctx.gpu.device;
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)];
        let info = vk::RenderingInfo::default()
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent,
            })
            .layer_count(1)
            .color_attachments(&color);
        unsafe {
            dev.cmd_begin_rendering(ctx.cmd, &info);
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, *self.pipeline);
        }
        env.bind(ctx, reads, *self.layout, 2)
    }

    /// One fullscreen triangle over `area` with `push`.
    pub fn draw(&self, ctx: &RecordCtx, area: vk::Rect2D, push: &[u8]) {
        let dev = &ctx.gpu.device;
        unsafe {
            dev.cmd_set_viewport(
                ctx.cmd,
                0,
                &[vk::Viewport {
                    x: area.offset.x as f32,
                    y: area.offset.y as f32,
                    width: area.extent.width as f32,
                    height: area.extent.height as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            dev.cmd_set_scissor(ctx.cmd, 0, &[area]);
            dev.cmd_push_constants(
                ctx.cmd,
                *self.layout,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                push,
            );
            dev.cmd_draw(ctx.cmd, 3, 1, 0, 0);
        }
    }

    pub fn end(&self, ctx: &RecordCtx) {
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
    }
}
