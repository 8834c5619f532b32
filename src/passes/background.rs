//! The environment drawn as the background (`[environment] show = true`): a fullscreen pass
//! before the shading pass, which then loads the colour target instead of clearing it.

use crate::camera::View;
use crate::graph::execute::{Pass, RecordCtx};
use crate::graph::{Access, FrameDesc, ImageId, ImageUse, PassDesc, PassKind, Subresource};
use crate::node::{BuildCtx, Node};
use crate::passes::envset::EnvUniforms;
use crate::passes::envset::{EnvImages, EnvPipeline, EnvSet};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;

pub struct BackgroundPass {
    color: ImageId,
    /// The layer of `color` drawn (a cube face of a mirror's pre-pass; 0 otherwise).
    layer: u32,
    env: EnvSet,
    pipeline: EnvPipeline,
    inv_view_proj: [[f32; 4]; 4],
}

impl BackgroundPass {
    pub fn declare(frame: &FrameDesc, color: ImageId, images: &EnvImages) -> PassDesc {
        let mut uses = vec![ImageUse {
            image: color,
            range: Subresource::mip(0),
            access: Access::ColorAttachmentWrite,
            discard: true, // every pixel is drawn
        }];
        uses.extend(images.uses(frame));
        PassDesc {
            name: "background".into(),
            kind: PassKind::Shade,
            uses,
            root: false,
            disabled: None,
        }
    }

    pub fn new(
        gpu: &Gpu,
        color: ImageId,
        layer: u32,
        format: vk::Format,
        env: EnvSet,
        inv_view_proj: [[f32; 4]; 4],
    ) -> Result<Self> {
        let pipeline = EnvPipeline::new(
            gpu,
            "background",
            &env,
            crate::shaders::ENV_BACKGROUND_FRAG,
            64,
            format,
        )?;
        Ok(BackgroundPass {
            color,
            layer,
            env,
            pipeline,
            inv_view_proj,
        })
    }
}

impl Pass for BackgroundPass {
    fn destroy(self: Box<Self>, gpu: &Gpu) {
        self.pipeline.destroy(gpu);
        self.env.destroy(gpu);
    }

    fn record(&self, ctx: &RecordCtx) -> Result<()> {
        let extent = ctx.extent(self.color, 0);
        let view = ctx.attachment_view(self.color, 0, self.layer)?;
        self.pipeline.begin(ctx, &self.env, view, extent)?;
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        self.pipeline
            .draw(ctx, area, bytemuck::bytes_of(&self.inv_view_proj));
        self.pipeline.end(ctx);
        Ok(())
    }
}

/// The environment (`images`, `uniforms`) as the background of layer `layer` of `target`,
/// seen through `view`: the frame's background, or a mirror face's sky.
pub struct Background {
    pub target: ImageId,
    pub layer: u32,
    pub images: EnvImages,
    pub uniforms: EnvUniforms,
    pub view: View,
    /// The pass's name and kind in the graph: "background" (Shade), or a mirror's sky (Mirror).
    pub name: String,
    pub kind: PassKind,
}

impl Node for Background {
    fn declare(&self, frame: &FrameDesc) -> PassDesc {
        let mut p = BackgroundPass::declare(frame, self.target, &self.images);
        p.name.clone_from(&self.name);
        p.kind = self.kind;
        if self.kind == PassKind::Mirror {
            p.uses[0].range = Subresource::mip_layer(0, self.layer);
        }
        p
    }

    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        let set = EnvSet::new(ctx.gpu, self.images, self.uniforms)?;
        // The sky reconstructs each pixel's ray from depths 1 and 0 of `ray_proj`.
        let inv = (self.view.ray_proj * self.view.view)
            .inverse()
            .to_cols_array_2d();
        let format = ctx.desc.image(self.target).format;
        let pass = BackgroundPass::new(ctx.gpu, self.target, self.layer, format, set, inv)?;
        Ok(Box::new(pass))
    }
}
