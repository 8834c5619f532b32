//! A shading pass as a node: a view (the camera, a cube face, a mirrored camera), its
//! targets, and a filter over the scene's draw list. The same description serves the main
//! pass, each mirror face, the logic ops, the OIT layers and the accumulation samples.

use super::{Draw, SampleData, ShadeIo, ShadePass, ShadeRun, ShadeSetup, Targets};
use crate::camera::View;
use crate::gpu_scene::ShadeMaterial;
use crate::graph::execute::Pass;
use crate::graph::{Declared, FrameDesc, ImageId, PassBuilder, PassKind};
use crate::node::{BuildCtx, Node};
use crate::passes::envset::{EnvBinding, EnvSet};
use crate::shading::{blend_state, frame_uniforms, ObjectPush};
use crate::vk::Gpu;
use anyhow::Result;
use ash::vk;
use glam::Mat4;

/// Which items of the draw list a pass draws (logic-op items only ever by the logic-op pass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DrawFilter {
    /// Every item but the logic-op ones; without the translucent ones when `opaque_only`
    /// (weighted OIT draws those).
    Main { opaque_only: bool },
    /// A mirror's pre-pass: every item but the logic-op ones and the mirror object's own.
    AllBut(usize),
    /// Only the logic-op items.
    LogicOps,
    /// Only the translucent items, unblended by their own state (the OIT targets blend).
    Translucent,
}

/// What the pass writes, which decides its pipelines' state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShadeOutput {
    /// Depth-tested colour: the main pass and the mirror faces.
    Color,
    /// Accumulation samples, added after each sample's depth pre-pass (EQUAL test); `pingpong`
    /// writes each sample into its own image instead.
    Accumulate { pingpong: bool },
    /// Logic ops onto the stored bits, tested against the kept depth.
    LogicOps,
    /// Weighted blended OIT: `targets.color` is the accumulation target, this the revealage.
    Oit { revealage: ImageId },
    /// Weighted blended OIT of each accumulation sample (its camera and matrices), tested
    /// against that sample's pre-pass depth.
    OitSamples { revealage: ImageId },
}

/// A shading pass's view, targets and draws.
#[derive(Clone, Debug)]
pub struct ShadeView {
    pub view: View,
    pub targets: Targets,
    /// Every image its draws sample (textures, environment, mirrors' pre-pass images).
    pub sampled: Vec<ImageId>,
    /// Bound where a material has no texture (the 1x1 white texture, when the frame has it).
    pub white: ImageId,
    pub filter: DrawFilter,
    pub output: ShadeOutput,
    /// Set 2 for every draw without one of its own: the environment, where a material
    /// reflects it or accumulated samples draw it behind the objects.
    pub env: Option<EnvBinding>,
    /// Set 2 for a draw whose object has one of its own (a mirror reads its pre-pass).
    pub own_env: Vec<(usize, EnvBinding)>,
    /// Accumulated samples draw the environment as their background.
    pub env_background: bool,
    /// Draw the environment behind everything first, inside this pass (the shown sky of a
    /// single-sample frame or of a mirror's face): the colour target is not cleared.
    pub sky: Option<EnvBinding>,
    /// Store the depth for a later pass (logic ops, OIT).
    pub keep_depth: bool,
    /// Inside a mirror's pre-pass, mirrors show the environment (one bounce).
    pub pre_pass: bool,
}

/// A shading pass of the frame: `view` under a name and kind.
pub struct ShadeNode {
    pub name: String,
    pub kind: PassKind,
    pub view: ShadeView,
}

impl Node for ShadeNode {
    type Io = ShadeIo;

    fn declare(&self, frame: &FrameDesc) -> Declared<ShadeIo> {
        let v = &self.view;
        let mut p = PassBuilder::new(frame, self.name.clone(), self.kind);
        let io = match v.output {
            ShadeOutput::LogicOps => {
                ShadePass::declare_logic(&mut p, v.targets.color, v.targets.depth, &v.sampled)
            }
            ShadeOutput::Oit { revealage } | ShadeOutput::OitSamples { revealage } => {
                ShadePass::declare_oit(
                    &mut p,
                    crate::passes::oit::OitImages {
                        accum: v.targets.color,
                        revealage,
                    },
                    v.targets.depth,
                    &v.sampled,
                )
            }
            _ => {
                // A mirror's face is one layer of its cube; every other pass draws layer 0.
                let mut targets = v.targets;
                if self.kind != PassKind::Mirror {
                    targets.layer = 0;
                }
                ShadePass::declare(&mut p, targets, &v.sampled, v.sky.is_some())
            }
        };
        p.finish(io)
    }

    fn build(&self, io: &ShadeIo, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        Ok(Box::new(ShadeRun {
            pass: self.view.build(ctx)?,
            io: io.clone(),
        }))
    }
}

/// The index of `v` in `list`, appended when absent (one pipeline per distinct state).
fn index_of<T: PartialEq>(list: &mut Vec<T>, v: T) -> usize {
    list.iter().position(|x| *x == v).unwrap_or_else(|| {
        list.push(v);
        list.len() - 1
    })
}

/// Opaque draws first, nearest first by `eye_distance[draw.mesh]` (so the depth test rejects
/// what they hide before it is shaded), then the others back to front by the view depth
/// `view_z[draw.mesh]` (more negative is farther). Both sorts are stable: ties keep scene
/// order, so they resolve the same every run.
pub fn draw_order(draws: Vec<Draw>, eye_distance: &[f32], view_z: &[f32]) -> Vec<Draw> {
    let (mut opaque, mut translucent): (Vec<_>, Vec<_>) =
        draws.into_iter().partition(|d| d.pipeline == 0);
    opaque.sort_by(|a, b| eye_distance[a.mesh].total_cmp(&eye_distance[b.mesh]));
    translucent.sort_by(|a, b| view_z[a.mesh].total_cmp(&view_z[b.mesh]));
    opaque.into_iter().chain(translucent).collect()
}

/// The opaque draws in the painter's `order` of their objects; the stable sort keeps the
/// translucent ones last, in their order.
fn painter_sort(draws: &mut [Draw], order: &[usize]) {
    let rank = |d: &Draw| match d.pipeline {
        0 => order
            .iter()
            .position(|&o| o == d.object)
            .unwrap_or(usize::MAX),
        _ => usize::MAX,
    };
    draws.sort_by_key(rank);
}

/// A shade view's draws, in the order it records them, with what they index.
struct DrawList<'a> {
    meshes: Vec<crate::gpu_scene::MeshRef>,
    draws: Vec<Draw>,
    /// Each draw's own set 2 (a mirror's), if any.
    own_env: Vec<Option<&'a EnvBinding>>,
    /// The distinct blend states, which a draw's `pipeline` 1.. indexes, or in a logic-op
    /// pass the distinct logic ops.
    blends: Vec<crate::scene::Blend>,
    logic_ops: Vec<vk::LogicOp>,
    /// The proved painter's order the accumulation samples draw in, if any.
    painter: Option<&'a Vec<usize>>,
}

impl ShadeView {
    /// The scene's draws this view keeps (its filter), each with its pipeline state and
    /// matrices, in recording order: logic ops in scene order, the others by `draw_order`,
    /// and accumulation samples without a pre-pass in the proved painter's order.
    fn draw_list<'a>(&'a self, res: &'a crate::node::SceneRes<'a>) -> DrawList<'a> {
        let (scene, list) = (res.scene, &res.gpu_scene.draws);
        let logic = self.filter == DrawFilter::LogicOps;
        let oit = self.filter == DrawFilter::Translucent;
        let mut meshes = Vec::new();
        let mut draws = Vec::new();
        let mut own_env = Vec::new();
        let mut view_z = Vec::new();
        let mut eye_distance = Vec::new();
        let mut blends: Vec<crate::scene::Blend> = Vec::new();
        let mut logic_ops: Vec<vk::LogicOp> = Vec::new();
        for (k, item) in list.items.iter().enumerate() {
            let keep = match self.filter {
                DrawFilter::AllBut(object) => item.object != object,
                DrawFilter::Main { opaque_only } => !(opaque_only && item.blend.is_some()),
                DrawFilter::Translucent => item.blend.is_some(),
                DrawFilter::LogicOps => true,
            };
            if !keep || item.logic_op.is_some() != logic {
                continue;
            }
            let blend = item.blend.filter(|_| !oit);
            // A pass holds either logic-op draws or opaque and translucent ones.
            let pipeline = match (item.logic_op, blend) {
                (Some(op), _) => 1 + index_of(&mut logic_ops, op),
                (None, Some(b)) => 1 + index_of(&mut blends, b),
                (None, None) => 0,
            };
            meshes.push(res.gpu_scene.meshes[k].handle());
            view_z.push(item.view_z);
            let model = scene.objects[item.object].model_matrix(0.0);
            eye_distance.push(model.transform_point3(item.centre).distance(self.view.eye));
            let own = self.own_env.iter().find(|(o, _)| *o == item.object);
            own_env.push(own.map(|(_, b)| b));
            draws.push(Draw {
                object: item.object,
                item: k,
                mesh: meshes.len() - 1,
                material: item.material,
                push: ObjectPush {
                    model: model.to_cols_array_2d(),
                    normal_matrix: Mat4::from_mat3(scene.objects[item.object].normal_matrix(0.0))
                        .to_cols_array_2d(),
                },
                pipeline,
                cull_back: item.back_faces.cull(model, self.view.eye),
            });
        }
        // Logic ops draw in scene order: each writes onto what the ones before it left.
        let mut draws = if logic {
            draws
        } else {
            draw_order(draws, &eye_distance, &view_z)
        };
        // Accumulation samples without a pre-pass draw their opaque objects in the proved
        // painter's order (a stable sort keeps the translucent ones last).
        let painter = match self.output {
            ShadeOutput::Accumulate { .. } => res.features.sample_order.as_ref(),
            _ => None,
        };
        if let Some(order) = painter {
            painter_sort(&mut draws, order);
        }
        DrawList {
            meshes,
            draws,
            own_env,
            blends,
            logic_ops,
            painter,
        }
    }

    /// The pass: the draw list, each draw's set 2, the frame uniforms of the view (and each
    /// sample's, when accumulating).
    pub fn build(&self, ctx: &BuildCtx) -> Result<ShadePass> {
        let gpu = ctx.gpu;
        let res = ctx.scene();
        let (scene, list) = (res.scene, &res.gpu_scene.draws);
        let materials: Vec<ShadeMaterial> = list
            .materials
            .iter()
            .map(|m| {
                let mut m = m.clone();
                if self.pre_pass {
                    m.uniforms.reflection = m.pre_pass_reflection;
                }
                m
            })
            .collect();
        let DrawList {
            meshes,
            mut draws,
            own_env,
            blends,
            logic_ops,
            painter,
        } = self.draw_list(res);
        let desc = ctx.desc;
        // A 32-bit float target keeps the whole range; the shader clamps to 65504 elsewhere.
        let target_format = desc.image(self.targets.color).format;
        let wide = u32::from(target_format == vk::Format::R32G32B32A32_SFLOAT);
        let mut frame = frame_uniforms(scene, &self.view)?;
        frame.counts[2] = wide;
        let sampled = match self.output {
            ShadeOutput::Accumulate { pingpong } => Some(pingpong),
            // Its draws blend into the OIT targets, never into a sum.
            ShadeOutput::OitSamples { .. } => Some(true),
            _ => None,
        };
        let samples = match sampled {
            Some(pingpong) => {
                let mut d = self.samples(scene, &draws, pingpong, painter.is_none())?;
                for f in &mut d.frames {
                    f.counts[2] = wide;
                }
                // A back face stays hidden only if it is hidden from every sample's eye
                // (the lens) at every sample's time (motion).
                for (k, draw) in draws.iter_mut().enumerate() {
                    let faces = list.items[draw.item].back_faces;
                    draw.cull_back = d.frames.iter().zip(&d.pushes).all(|(f, p)| {
                        let model = Mat4::from_cols_array_2d(&p[k].model);
                        let eye = glam::Vec3::from_slice(&f.camera_pos[..3]);
                        faces.cull(model, eye)
                    });
                }
                Some(d)
            }
            None => None,
        };
        // A draw without a set 2 of its own and no scene environment reads no set 2 (its
        // variant has no reflection), so it binds none.
        let (env, draw_env, sky_set) =
            env_sets(gpu, self.env.as_ref(), &own_env, self.sky.as_ref())?;
        let sky = sky_set.map(|set| super::Sky {
            set,
            // Each pixel's ray from depths 1 and 0 of `ray_proj` (a flat mirror's has no
            // oblique near plane).
            inv_view_proj: (self.view.ray_proj * self.view.view)
                .inverse()
                .to_cols_array_2d(),
        });
        let setup = ShadeSetup {
            targets: self.targets,
            sky,
            white: self.white,
            color_format: desc.image(self.targets.color).format,
            depth_format: desc.image(self.targets.depth).format,
            frame,
            materials: &materials,
            meshes,
            draws,
            env,
            draw_env,
            blends: blends.iter().map(blend_state).collect(),
            logic_ops,
            load: matches!(
                self.output,
                ShadeOutput::LogicOps | ShadeOutput::Oit { .. } | ShadeOutput::OitSamples { .. }
            ),
            oit: match self.output {
                ShadeOutput::Oit { revealage } | ShadeOutput::OitSamples { revealage } => {
                    Some(revealage)
                }
                _ => None,
            },
        };
        let mut pass = match samples {
            Some(d) => ShadePass::new_accumulating(gpu, setup, d)?,
            None => ShadePass::new(gpu, setup)?,
        };
        pass.keep_depth = self.keep_depth;
        Ok(pass)
    }

    /// Each sample's uniforms and matrices, with the environment background's inverse
    /// view-projections where the samples draw it.
    fn samples(
        &self,
        scene: &crate::scene::Scene,
        draws: &[Draw],
        pingpong: bool,
        pre_pass: bool,
    ) -> Result<SampleData> {
        let mut d = super::samples::sample_data(scene, draws, pingpong)?;
        d.pre_pass = pre_pass;
        if self.env_background {
            let inverse = |f: &crate::shading::FrameUniforms| {
                Mat4::from_cols_array_2d(&f.view_proj)
                    .inverse()
                    .to_cols_array_2d()
            };
            d.env_background = Some(d.frames.iter().map(inverse).collect());
        }
        Ok(d)
    }
}

/// The pass's environment sets: the scene's (`env`), each draw's own (`own`, a mirror's), and
/// the sky's, made last so that no failure before them leaves one behind; a failure among
/// them releases the ones made before it.
type EnvSets = (Option<EnvSet>, Vec<Option<EnvSet>>, Option<EnvSet>);

fn env_sets(
    gpu: &Gpu,
    env: Option<&EnvBinding>,
    own: &[Option<&EnvBinding>],
    sky: Option<&EnvBinding>,
) -> Result<EnvSets> {
    let wanted = env
        .into_iter()
        .chain(own.iter().flatten().copied())
        .chain(sky);
    // On a failure the sets made before drop.
    let mut made = Vec::new();
    for b in wanted {
        made.push(EnvSet::new(gpu, b.images, b.uniforms)?);
    }
    let mut made = made.into_iter();
    let mut next = || made.next().expect("one set per binding");
    let env = env.map(|_| next());
    let own = own.iter().map(|o| o.map(|_| next())).collect();
    let sky = sky.map(|_| next());
    Ok((env, own, sky))
}

/// The accumulating shade pass the samples' depth and shading passes share (built by the
/// first of them).
pub fn accumulating(ctx: &BuildCtx, view: &ShadeView) -> Result<std::rc::Rc<ShadePass>> {
    let key = match view.output {
        ShadeOutput::OitSamples { .. } => "oit accumulation samples",
        _ => "accumulation samples",
    };
    ctx.shared(key, || view.build(ctx))
}
