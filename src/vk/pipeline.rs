//! Shader modules and graphics pipelines for dynamic rendering.

use super::{Gpu, Owned};
use anyhow::{Context as _, Result};
use ash::vk;

/// An interleaved vertex buffer's layout as a pipeline reads it: the stride, and each
/// attribute's (location, float components, byte offset). The CPU side says what it is
/// (`assets::Vertex::LAYOUT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexLayout {
    pub stride: u32,
    pub attributes: &'static [(u32, u32, u32)],
}

/// Blending for one colour attachment: (src, dst, op) for colour, and for alpha unless
/// `alpha` gives its own; `mask` is what it writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlendState {
    pub src: vk::BlendFactor,
    pub dst: vk::BlendFactor,
    pub op: vk::BlendOp,
    /// Alpha's own (src, dst, op); `None`: the colour's.
    pub alpha: Option<(vk::BlendFactor, vk::BlendFactor, vk::BlendOp)>,
    /// The components written (a logic op writes R, G and B whatever this says).
    pub mask: vk::ColorComponentFlags,
}

impl BlendState {
    /// R, G and B written, the stored alpha kept.
    pub const RGB: vk::ColorComponentFlags = vk::ColorComponentFlags::from_raw(0b0111);

    /// (src, dst, op) for colour and alpha alike, all four components written.
    pub const fn same(src: vk::BlendFactor, dst: vk::BlendFactor, op: vk::BlendOp) -> Self {
        BlendState {
            src,
            dst,
            op,
            alpha: None,
            mask: vk::ColorComponentFlags::RGBA,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub enum VertexInput {
    /// No vertex buffer: the vertex shader makes a fullscreen triangle from gl_VertexIndex.
    None,
    /// One buffer of this layout, every attribute read.
    Mesh(VertexLayout),
    /// One buffer of this layout, only its first attribute (the position) read: depth-only
    /// passes.
    MeshPosition(VertexLayout),
    /// One buffer of this layout, the attributes of mask bit k (location k) read.
    Attributes(VertexLayout, u32),
}

pub struct GraphicsDesc<'a> {
    pub name: &'a str,
    pub vert: &'a [u8],
    pub frag: &'a [u8],
    pub layout: vk::PipelineLayout,
    pub color_formats: &'a [vk::Format],
    pub depth_format: Option<vk::Format>,
    pub depth_test: Option<vk::CompareOp>,
    pub depth_write: bool,
    pub blend: Option<BlendState>,
    pub logic_op: Option<vk::LogicOp>,
    pub input: VertexInput,
    pub cull: vk::CullModeFlags,
}

/// Graphics pipelines this process has created (bench prints it beside the module count).
static PIPELINES_CREATED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

pub fn pipelines_created() -> usize {
    PIPELINES_CREATED.load(std::sync::atomic::Ordering::Relaxed)
}

impl Gpu {
    pub fn shader_module(&self, spirv: &[u8]) -> Result<Owned<vk::ShaderModule>> {
        let words =
            ash::util::read_spv(&mut std::io::Cursor::new(spirv)).context("reading SPIR-V")?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        Ok(self.own(unsafe { self.device.create_shader_module(&info, None) }?))
    }

    pub fn create_graphics_pipeline(&self, d: &GraphicsDesc) -> Result<Owned<vk::Pipeline>> {
        self.create_graphics_pipeline_blends(d, &vec![d.blend; d.color_formats.len()])
    }

    /// [`Gpu::create_graphics_pipeline`] with a blend state per colour attachment (`d.blend`
    /// is ignored): weighted blended OIT adds into one target and multiplies into another.
    pub fn create_graphics_pipeline_blends(
        &self,
        d: &GraphicsDesc,
        blends: &[Option<BlendState>],
    ) -> Result<Owned<vk::Pipeline>> {
        PIPELINES_CREATED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let vs = self.shader_module(d.vert)?;
        let fs = self.shader_module(d.frag)?;
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(*vs)
                .name(c"main"),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(*fs)
                .name(c"main"),
        ];
        let (layout, mask) = match d.input {
            VertexInput::None => (None, 0),
            VertexInput::Mesh(l) => (Some(l), u32::MAX),
            VertexInput::MeshPosition(l) => (Some(l), 1),
            VertexInput::Attributes(l, mask) => (Some(l), mask),
        };
        let bindings: Vec<_> = layout
            .iter()
            .map(|l| vk::VertexInputBindingDescription {
                binding: 0,
                stride: l.stride,
                input_rate: vk::VertexInputRate::VERTEX,
            })
            .collect();
        let attrs: Vec<_> = layout
            .iter()
            .flat_map(|l| l.attributes.iter())
            .filter(|(location, _, _)| mask & 1 << location != 0)
            .map(
                |&(location, n, offset)| vk::VertexInputAttributeDescription {
                    location,
                    binding: 0,
                    format: [
                        vk::Format::R32_SFLOAT,
                        vk::Format::R32G32_SFLOAT,
                        vk::Format::R32G32B32_SFLOAT,
                        vk::Format::R32G32B32A32_SFLOAT,
                    ][n as usize - 1],
                    offset,
                },
            )
            .collect();
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&bindings)
            .vertex_attribute_descriptions(&attrs);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(d.cull)
            // Meshes wind counter-clockwise seen from outside; the viewport is flipped
            // (negative height), so clip space keeps +y up and CCW stays front-facing.
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(d.depth_test.is_some())
            .depth_write_enable(d.depth_write)
            .depth_compare_op(d.depth_test.unwrap_or(vk::CompareOp::ALWAYS));
        let attachments: Vec<_> = blends
            .iter()
            .map(|blend| {
                // A writing mode (logic op) acts on the colour bits, as on the lecture's RGB
                // frame buffer: the stored alpha is kept (an XOR cursor must not punch holes).
                let mask = if d.logic_op.is_some() {
                    BlendState::RGB
                } else {
                    blend.map_or(vk::ColorComponentFlags::RGBA, |b| b.mask)
                };
                let mut a = vk::PipelineColorBlendAttachmentState::default().color_write_mask(mask);
                if let Some(b) = blend {
                    let (src_a, dst_a, op_a) = b.alpha.unwrap_or((b.src, b.dst, b.op));
                    a = a
                        .blend_enable(true)
                        .src_color_blend_factor(b.src)
                        .dst_color_blend_factor(b.dst)
                        .color_blend_op(b.op)
                        .src_alpha_blend_factor(src_a)
                        .dst_alpha_blend_factor(dst_a)
                        .alpha_blend_op(op_a);
                }
                a
            })
            .collect();
        let mut blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments);
        if let Some(op) = d.logic_op {
            blend = blend.logic_op_enable(true).logic_op(op);
        }
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(d.color_formats)
            .depth_attachment_format(d.depth_format.unwrap_or(vk::Format::UNDEFINED));
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(d.layout)
            .push_next(&mut rendering);
        let result = unsafe {
            self.device
                .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
        };
        drop((vs, fs));
        let pipeline = result
            .map_err(|(_, e)| e)
            .with_context(|| format!("creating pipeline {}", d.name))?[0];
        self.name_object(pipeline, d.name);
        Ok(self.own(pipeline))
    }

    /// Set the viewport (flipped: negative height keeps +y up in clip space, row 0 at the top
    /// of the image) and the scissor to the whole `extent`.
    pub fn set_viewport(&self, cmd: vk::CommandBuffer, extent: vk::Extent2D) {
        let viewport = vk::Viewport {
            x: 0.0,
            y: extent.height as f32,
            width: extent.width as f32,
            height: -(extent.height as f32),
            min_depth: 0.0,
            max_depth: 1.0,
        };
        let scissor = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        unsafe {
            self.device.cmd_set_viewport(cmd, 0, &[viewport]);
            self.device.cmd_set_scissor(cmd, 0, &[scissor]);
        }
    }
}
