//! Converts an environment map into another layout on the GPU: every target pixel's
//! direction looked up in the source through shaders/common/envmap.glsl (the lookups the
//! shading pass uses), with the source's mips chosen by the target's pixel footprint.
//! A cube target is one pass per face (a layer each: naga has no gl_Layer); an OpenEXR
//! cube strip (the `envmap` command's EXR output) is one image drawn in six viewports.

use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, Declared, FrameDesc, ImageId, ImageRef, PassBuilder, PassKind};
use crate::graph::{ReadSet, Subresource, Write};
use crate::node::{BuildCtx, Node};
use crate::passes::envset::EnvUniforms;
use crate::passes::envset::{EnvImages, EnvPipeline, EnvSet};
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
    target: ImageRef<Write>,
    source: ReadSet,
    kind: ConvertTarget,
    source_layout: u32,
    env: EnvSet,
    pipeline: EnvPipeline,
}

/// The handles of a conversion: the target face or image, the source's images.
pub struct ConvertIo {
    target: ImageRef<Write>,
    source: ReadSet,
}

impl Pass for EnvConvertPass {
    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let extent = ctx.extent(&self.target, 0);
        let layer = match self.kind {
            ConvertTarget::CubeFace(f) => f,
            _ => 0,
        };
        let view = ctx.attachment_view(&self.target, 0, layer)?;
        self.pipeline
            .begin(ctx, &self.env, &self.source, view, extent)?;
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
    type Io = ConvertIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<ConvertIo> {
        let layer = match self.kind {
            ConvertTarget::CubeFace(f) => f,
            _ => 0,
        };
        let name = format!("envmap {} {:?}", frame.image(self.target).name, self.kind);
        let mut p = PassBuilder::new(frame, name, PassKind::Mirror);
        let range = Subresource::mip_layer(0, layer);
        // Every pixel is drawn.
        let target = p.discard_write(self.target, range, Access::ColorAttachmentWrite);
        let source = self.source.declare(&mut p);
        p.pure(); // its output depends on its inputs alone
        p.finish(ConvertIo { target, source })
    }

    fn build(&self, io: &ConvertIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let uniforms = EnvUniforms {
            color: [0.0, 0.0, 0.0, self.layout as f32],
            params: [f32::from(u8::from(self.centres)), 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let env = EnvSet::new(ctx.gpu, self.source, uniforms)?;
        let format = ctx.desc.image(self.target).format;
        let frag = crate::passes::envset::convert_frag(self.layout);
        let size = std::mem::size_of::<ConvertPush>() as u32;
        let frag = frag?;
        let pipeline = EnvPipeline::new(ctx.gpu, "envmap convert", &env, &frag, size, format)?;
        Ok(Box::new(EnvConvertPass {
            target: io.target,
            source: io.source.clone(),
            kind: self.kind,
            source_layout: self.layout,
            env,
            pipeline,
        }))
    }
}
