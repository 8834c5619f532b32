//! Fullscreen passes: a fragment shader over one fullscreen triangle, reading N declared
//! images (set 0: bindings 0..N the images, binding N a nearest sampler) into one colour
//! target, with blending or a logic op and typed push constants. A pass of this shape is a
//! [`FullscreenPass`]: it says what it reads and writes with [`Fullscreen`]'s named options
//! and records its draws ([`FullscreenPass::record`]); the node, the handles, the pipeline
//! and the descriptor set come from here. The resolve, encode, overlay, filter and
//! accumulation passes are written this way; the OIT composite uses [`FullscreenPipeline`]
//! directly for its second pipeline.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{
    Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder, PassKind, Read, Subresource, Write,
};
use crate::node::{BuildCtx, Node};
use crate::vk::pipeline::{BlendState, GraphicsDesc, VertexInput};
use crate::vk::{Gpu, Owned};
use anyhow::Result;
use ash::vk;
use std::cell::RefCell;
use std::marker::PhantomData;

/// How a fullscreen pass writes its target.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Onto {
    /// Every pixel overwritten: the old contents are dropped (not loaded).
    Overwrite,
    /// Blended onto what the target holds (loaded).
    Blend(BlendState),
    /// Written with a logic op onto the stored bits (loaded).
    LogicOp(vk::LogicOp),
}

/// A fullscreen pass's named options: its name and kind, the fragment shader, the images it
/// samples (bindings 0.., in order) and how it writes its target.
///
/// ```
/// # use specula::passes::fullscreen::Fullscreen;
/// # use specula::graph::{ImageId, PassKind};
/// let (sum, output) = (ImageId(0), ImageId(1));
/// let o = Fullscreen::new("resolve", PassKind::Resolve, specula::shaders::ACCUM_RESOLVE_FRAG)
///     .input(sum)
///     .target(output);
/// assert_eq!(o.inputs(), [sum]);
/// ```
#[derive(Clone, Debug)]
pub struct Fullscreen {
    name: String,
    kind: PassKind,
    frag: &'static [u8],
    /// Each input, and the one level it samples where not all of them.
    inputs: Vec<(ImageId, Option<u32>)>,
    target: Option<(ImageId, Onto)>,
    /// The target is declared before the inputs (the order the graph sees the uses in).
    target_first: bool,
}

impl Fullscreen {
    pub fn new(name: impl Into<String>, kind: PassKind, frag: &'static [u8]) -> Self {
        Fullscreen {
            name: name.into(),
            kind,
            frag,
            inputs: Vec::new(),
            target: None,
            target_first: false,
        }
    }

    /// Samples every subresource of `image` (the next binding).
    pub fn input(mut self, image: ImageId) -> Self {
        self.inputs.push((image, None));
        self
    }

    /// Samples one mip level of `image` (layer 0; the next binding).
    pub fn input_level(mut self, image: ImageId, level: u32) -> Self {
        self.inputs.push((image, Some(level)));
        self
    }

    pub fn inputs(&self) -> Vec<ImageId> {
        self.inputs.iter().map(|i| i.0).collect()
    }

    fn onto(mut self, image: ImageId, onto: Onto) -> Self {
        self.target_first = self.inputs.is_empty();
        self.target = Some((image, onto));
        self
    }

    /// Writes every pixel of mip 0 of `image`: its old contents are dropped.
    pub fn target(self, image: ImageId) -> Self {
        self.onto(image, Onto::Overwrite)
    }

    /// Blends onto mip 0 of `image` with `blend` (the old contents are loaded).
    pub fn blend_onto(self, image: ImageId, blend: BlendState) -> Self {
        self.onto(image, Onto::Blend(blend))
    }

    /// Writes onto the bits of mip 0 of `image` with the logic op `op`.
    pub fn logic_op_onto(self, image: ImageId, op: vk::LogicOp) -> Self {
        self.onto(image, Onto::LogicOp(op))
    }

    /// Declare the pass: the inputs sampled, the target written; the handles in use order.
    pub fn declare(&self, frame: &FrameDesc) -> Declared<FullscreenIo> {
        let (target, onto) = self.target.expect("a fullscreen pass has a target");
        let mut p = PassBuilder::new(frame, self.name.clone(), self.kind);
        let write = |p: &mut PassBuilder| match onto {
            Onto::Overwrite => {
                p.discard_write(target, Subresource::mip(0), Access::ColorAttachmentWrite)
            }
            // Blending and logic ops read the target.
            _ => p.write(target, Subresource::mip(0), Access::ColorAttachmentBlend),
        };
        let first = self.target_first.then(|| write(&mut p));
        let inputs = (self.inputs.iter())
            .map(|&(i, level)| match level {
                None => p.sampled(i),
                Some(l) => p.read(i, Subresource::mip(l), Access::FragmentSampled),
            })
            .collect();
        let target = first.unwrap_or_else(|| write(&mut p));
        p.finish(FullscreenIo {
            inputs,
            target,
            options: self.clone(),
        })
    }
}

/// A fullscreen pass's handles: its inputs (bindings 0..) and its target.
#[derive(Clone, Debug)]
pub struct FullscreenIo {
    pub inputs: Vec<ImageRef<Read>>,
    pub target: ImageRef<Write>,
    options: Fullscreen,
}

impl FullscreenIo {
    /// The options the pass was declared with (its pipeline's).
    pub fn options(&self) -> &Fullscreen {
        &self.options
    }
}

/// A pass that is one fullscreen shader: what it reads and writes ([`Fullscreen`]) and what
/// it draws each run with its push constants (`Push`, `#[repr(C)]` and Pod; `()` for none).
/// Every such type is a [`Node`].
pub trait FullscreenPass: Clone + 'static {
    type Push: bytemuck::Pod;
    fn describe(&self, frame: &FrameDesc) -> Fullscreen;
    /// The draws of one run, into the begun rendering (most passes: `r.draw(&push)`).
    fn record(&self, ctx: &RecordCtx, r: &Drawing<Self::Push>) -> Result<()>;
}

impl<T: FullscreenPass> Node for T {
    type Io = FullscreenIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<FullscreenIo> {
        self.describe(frame).declare(frame)
    }

    fn build(&self, io: &FullscreenIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let format = ctx.desc.image(io.target.image()).format;
        let pipe = FullscreenPipeline::new(ctx.gpu, &io.options, format)?;
        Ok(Box::new(FullscreenRun {
            pass: self.clone(),
            inputs: io.inputs.clone(),
            target: io.target,
            pipe,
        }))
    }
}

struct FullscreenRun<T: FullscreenPass> {
    pass: T,
    inputs: Vec<ImageRef<Read>>,
    target: ImageRef<Write>,
    pipe: FullscreenPipeline<T::Push>,
}

impl<T: FullscreenPass> Pass for FullscreenRun<T> {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        self.pipe.record(ctx, &self.inputs, &self.target, |r| {
            self.pass.record(ctx, r)
        })
    }
}

/// A fullscreen-triangle pipeline reading N textures (texelFetch) into one colour target,
/// with push constants of type `P`.
pub struct FullscreenPipeline<P> {
    pub pipeline: Owned<vk::Pipeline>,
    pub layout: Owned<vk::PipelineLayout>,
    _set_layout: Owned<vk::DescriptorSetLayout>,
    /// The set is freed with its pool.
    pub set: vk::DescriptorSet,
    _pool: Owned<vk::DescriptorPool>,
    sampler: Owned<vk::Sampler>,
    /// How many images the set holds (bindings 0..sources).
    sources: u32,
    /// The views the set holds (None before the first write, the sampler's too): written
    /// again when a source's view changes (an external image bound to another handle gets a
    /// new view, and its old one is destroyed).
    written: RefCell<Option<Vec<vk::ImageView>>>,
    push: PhantomData<fn(P)>,
}

/// The rendering a fullscreen pipeline has begun: its draws.
pub struct Drawing<'a, P> {
    ctx: &'a RecordCtx<'a>,
    pipe: &'a FullscreenPipeline<P>,
    extent: vk::Extent2D,
}

impl<P: bytemuck::Pod> Drawing<'_, P> {
    /// The target's size.
    pub fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// One fullscreen triangle with `push`.
    pub fn draw(&self, push: &P) {
        let (dev, cmd) = (&self.ctx.gpu.device, self.ctx.cmd);
        unsafe {
            if std::mem::size_of::<P>() > 0 {
                let stage = vk::ShaderStageFlags::FRAGMENT;
                let bytes = bytemuck::bytes_of(push);
                dev.cmd_push_constants(cmd, *self.pipe.layout, stage, 0, bytes);
            }
            dev.cmd_draw(cmd, 3, 1, 0, 0);
        }
    }

    /// Draw only inside `rect` from here on.
    pub fn scissor(&self, rect: vk::Rect2D) {
        unsafe {
            self.ctx
                .gpu
                .device
                .cmd_set_scissor(self.ctx.cmd, 0, &[rect])
        };
    }

    /// Draw with `pipeline` (made with this pipeline's layout) from here on.
    pub fn bind(&self, pipeline: vk::Pipeline) {
        let bind = vk::PipelineBindPoint::GRAPHICS;
        unsafe {
            self.ctx
                .gpu
                .device
                .cmd_bind_pipeline(self.ctx.cmd, bind, pipeline)
        };
    }
}

impl<P: bytemuck::Pod> FullscreenPipeline<P> {
    /// The pipeline of `o` into a target of `target` format.
    pub fn new(gpu: &Gpu, o: &Fullscreen, target: vk::Format) -> Result<Self> {
        let (blend, logic_op) = match o.target.map(|t| t.1) {
            Some(Onto::Blend(b)) => (Some(b), None),
            Some(Onto::LogicOp(op)) => (None, Some(op)),
            _ => (None, None),
        };
        let push_size = std::mem::size_of::<P>() as u32;
        let sources = o.inputs.len() as u32;
        let dev = &gpu.device;
        let binding = |b: u32, ty| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        };
        let mut bindings: Vec<_> = (0..sources)
            .map(|b| binding(b, vk::DescriptorType::SAMPLED_IMAGE))
            .collect();
        bindings.push(binding(sources, vk::DescriptorType::SAMPLER));
        let set_layout = gpu.own(unsafe {
            dev.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )?
        });
        let ranges = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: push_size,
        }];
        let layouts = [*set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts);
        if push_size > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        let layout = gpu.own(unsafe { dev.create_pipeline_layout(&info, None)? });
        let pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
            name: &o.name,
            vert: crate::shaders::FULLSCREEN_VERT,
            frag: o.frag,
            layout: *layout,
            color_formats: &[target],
            depth_format: None,
            depth_test: None,
            depth_write: false,
            blend,
            logic_op,
            input: VertexInput::None,
            cull: vk::CullModeFlags::NONE,
        })?;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLED_IMAGE,
                descriptor_count: sources,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::SAMPLER,
                descriptor_count: 1,
            },
        ];
        // A pool size of no descriptors is invalid: a pass without inputs holds the sampler.
        let sizes: Vec<_> = sizes
            .into_iter()
            .filter(|s| s.descriptor_count > 0)
            .collect();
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
                    .set_layouts(&layouts),
            )?[0]
        };
        let sampler = gpu.own(unsafe {
            dev.create_sampler(
                &vk::SamplerCreateInfo::default()
                    .mag_filter(vk::Filter::NEAREST)
                    .min_filter(vk::Filter::NEAREST)
                    .max_lod(0.0),
                None,
            )?
        });
        Ok(FullscreenPipeline {
            pipeline,
            layout,
            _set_layout: set_layout,
            set,
            _pool: pool,
            sampler,
            sources,
            written: RefCell::new(None),
            push: PhantomData,
        })
    }

    /// Point the set at `inputs`, begin rendering into `target` (loaded unless its
    /// declaration drops the old contents), bind, record `draws`, end the rendering.
    pub fn record<A>(
        &self,
        ctx: &RecordCtx,
        inputs: &[ImageRef<Read>],
        target: &ImageRef<A>,
        draws: impl FnOnce(&Drawing<P>) -> Result<()>,
    ) -> Result<()> {
        let extent = self.begin(ctx, inputs, target)?;
        let r = Drawing {
            ctx,
            pipe: self,
            extent,
        };
        let drawn = draws(&r);
        unsafe { ctx.gpu.device.cmd_end_rendering(ctx.cmd) };
        drawn
    }

    fn begin<A>(
        &self,
        ctx: &RecordCtx,
        inputs: &[ImageRef<Read>],
        target: &ImageRef<A>,
    ) -> Result<vk::Extent2D> {
        let dev = &ctx.gpu.device;
        assert_eq!(inputs.len(), self.sources as usize, "one image per binding");
        let views = inputs
            .iter()
            .map(|s| ctx.sampled_view(s))
            .collect::<Result<Vec<_>>>()?;
        if self.written.borrow().as_ref() != Some(&views) {
            let images: Vec<_> = views
                .iter()
                .map(|&v| {
                    [vk::DescriptorImageInfo {
                        sampler: vk::Sampler::null(),
                        image_view: v,
                        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    }]
                })
                .collect();
            let sampler = [vk::DescriptorImageInfo {
                sampler: *self.sampler,
                image_view: vk::ImageView::null(),
                image_layout: vk::ImageLayout::UNDEFINED,
            }];
            let mut writes: Vec<_> = images
                .iter()
                .enumerate()
                .map(|(b, info)| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(self.set)
                        .dst_binding(b as u32)
                        .descriptor_type(vk::DescriptorType::SAMPLED_IMAGE)
                        .image_info(info)
                })
                .collect();
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(self.sources)
                    .descriptor_type(vk::DescriptorType::SAMPLER)
                    .image_info(&sampler),
            );
            // The last run that read the set has finished (each run waits for its fence).
            unsafe { dev.update_descriptor_sets(&writes, &[]) };
            *self.written.borrow_mut() = Some(views);
        }
        let extent = ctx.extent(target, 0);
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(ctx.attachment_view(target, 0, 0)?)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if target.discards() {
                vk::AttachmentLoadOp::DONT_CARE
            } else {
                vk::AttachmentLoadOp::LOAD
            })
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
            ctx.gpu.set_viewport(ctx.cmd, extent);
            dev.cmd_bind_pipeline(ctx.cmd, vk::PipelineBindPoint::GRAPHICS, *self.pipeline);
            dev.cmd_bind_descriptor_sets(
                ctx.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                *self.layout,
                0,
                &[self.set],
                &[],
            );
        }
        Ok(extent)
    }
}

/// A full-screen pipeline that writes a push-constant colour, blended with `blend`, optionally
/// depth-tested (read only) against `depth`.
pub fn constant_pipeline(
    gpu: &Gpu,
    color_format: vk::Format,
    depth: Option<(vk::Format, vk::CompareOp)>,
    blend: Option<BlendState>,
) -> Result<(Owned<vk::PipelineLayout>, Owned<vk::Pipeline>)> {
    let push = [vk::PushConstantRange {
        stage_flags: vk::ShaderStageFlags::FRAGMENT,
        offset: 0,
        size: 16,
    }];
    let layout = gpu.own(unsafe {
        gpu.device.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&push),
            None,
        )?
    });
    let pipeline = gpu.create_graphics_pipeline(&GraphicsDesc {
        name: "accumulate constant",
        vert: crate::shaders::FULLSCREEN_VERT,
        frag: crate::shaders::ACCUM_CONST_FRAG,
        layout: *layout,
        color_formats: &[color_format],
        depth_format: depth.map(|d| d.0),
        depth_test: depth.map(|d| d.1),
        depth_write: false,
        blend,
        logic_op: None,
        input: VertexInput::None,
        cull: vk::CullModeFlags::NONE,
    })?;
    Ok((layout, pipeline))
}
