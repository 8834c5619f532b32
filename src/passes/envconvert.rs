//! Converts an environment map into another layout on the GPU: every target pixel's
//! direction looked up in the source through shaders/common/envmap.glsl (the lookups the
//! shading pass uses), with the source's mips chosen by the target's pixel footprint.
//! A cube target is one pass per face (a layer each: naga has no gl_Layer); an OpenEXR
//! cube strip (the `envmap` command's EXR output) is one image drawn in six viewports.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::envset::EnvUniforms;
use crate::passes::envset::{EnvImages, EnvPipeline, EnvSet};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

/// What the pass writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConvertTarget {
    /// One face (layer) of a Vulkan cube image.
    CubeFace(u32),
    /// A lat-long map; `centres`: directions on pixel centres (OpenEXR).
    Latlong {
        centres: bool,
    },
    Sphere,
    /// Six square faces stacked vertically in OpenEXR's layout (one 2D image).
    OpenexrCube,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct ConvertPush {
    p: [u32; 4],
    size: [f32; 4],
}

pub struct EnvConvertPass {
    target: ImageId,
    kind: ConvertTarget,
    source_layout: u32,
    env: EnvSet,
    pipeline: EnvPipeline,
}

impl EnvConvertPass {
    pub fn declare(
        frame: &FrameDesc,
        target: ImageId,
        kind: ConvertTarget,
        source: &EnvImages,
    ) -> PassDesc {
        let layer = match kind {
            ConvertTarget::CubeFace(f) => f,
            _ => 0,
        };
        let mut uses = vec![ImageUse {
            image: target,
            range: Subresource::mip_layer(0, layer),
            access: Access::ColorAttachmentWrite,
            discard: true, // every pixel is drawn
        }];
        uses.extend(source.uses(frame));
        PassDesc {
            name: format!("envmap {} {kind:?}", frame.image(target).name),
            kind: PassKind::Mirror,
            uses,
            root: false,
            disabled: None,
            pure: true, // its output depends on its inputs alone
        }
    }

    pub fn new(
        gpu: &Gpu,
        target: ImageId,
        format: vk::Format,
        kind: ConvertTarget,
        source_layout: u32,
        env: EnvSet,
    ) -> Result<Self> {
        let pipeline = EnvPipeline::new(
            gpu,
            "envmap convert",
            &env,
            &crate::passes::envset::convert_frag(source_layout)?,
            std::mem::size_of::<ConvertPush>() as u32,
            format,
        )?;
        Ok(EnvConvertPass {
            target,
            kind,
            source_layout,
            env,
            pipeline,
        })
    }
}

impl Pass for EnvConvertPass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipeline.destroy(gpu);
        self.env.destroy(gpu);
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let extent = ctx.extent(self.target, 0);
        let layer = match self.kind {
            ConvertTarget::CubeFace(f) => f,
            _ => 0,
        };
        let view = ctx.attachment_view(self.target, 0, layer)?;
        self.pipeline.begin(ctx, &self.env, view, extent)?;
        let full = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        let push = |target: u32, face: u32, centres: bool, w: u32, h: u32| ConvertPush {
            p: [target, face, self.source_layout, u32::from(centres)],
            size: [w as f32, h as f32, 0.0, 0.0],
        };
        match self.kind {
            ConvertTarget::CubeFace(f) => {
                let p = push(1, f, false, extent.width, extent.height);
                self.pipeline.draw(ctx, full, bytemuck::bytes_of(&p));
            }
            ConvertTarget::Latlong { centres } => {
                let p = push(2, 0, centres, extent.width, extent.height);
                self.pipeline.draw(ctx, full, bytemuck::bytes_of(&p));
            }
            ConvertTarget::Sphere => {
                let p = push(3, 0, false, extent.width, extent.height);
                self.pipeline.draw(ctx, full, bytemuck::bytes_of(&p));
            }
            ConvertTarget::OpenexrCube => {
                let n = extent.width;
                for f in 0..6 {
                    let area = vk::Rect2D {
                        offset: vk::Offset2D {
                            x: 0,
                            y: (f * n) as i32,
                        },
                        extent: vk::Extent2D {
                            width: n,
                            height: n,
                        },
                    };
                    let p = push(4, f, false, n, n);
                    self.pipeline.draw(ctx, area, bytemuck::bytes_of(&p));
                }
            }
        }
        self.pipeline.end(ctx);
        Ok(())
    }
}

/// `target` (one face, for a cube) drawn from the environment in `source`, whose own layout
/// is `layout` (envset::LAYOUT_*), lat-long directions on pixel centres when `centres`.
pub struct EnvConvert {
    pub target: ImageId,
    pub kind: ConvertTarget,
    pub source: EnvImages,
    pub layout: u32,
    pub centres: bool,
}

impl Node for EnvConvert {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        EnvConvertPass::declare(frame, self.target, self.kind, &self.source)
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let uniforms = EnvUniforms {
            color: [0.0, 0.0, 0.0, self.layout as f32],
            params: [f32::from(u8::from(self.centres)), 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let set = EnvSet::new(ctx.gpu, self.source, uniforms)?;
        let format = ctx.desc.image(self.target).format;
        let pass = EnvConvertPass::new(ctx.gpu, self.target, format, self.kind, self.layout, set)?;
        Ok(Box::new(pass))
    }
}
