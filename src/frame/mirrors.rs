//! Mirrors in the frame: the scene without the mirror, into a cube map from a curved mirror's
//! centre (six faces, then mips), or into a 2D image from the camera mirrored in a flat
//! mirror's plane; each face's pass draws the sky first when the environment is shown.

use super::base::Base;
use crate::camera::View;
use crate::graph::{ImageDesc, ImageId, PassKind};
use crate::mirror::{flat_mirror_view, mirror_face_size, object_centre, FlatMirrorView};
use crate::node::NodeGraph;
use crate::passes::mipgen::MipPass;
use crate::passes::shade::{DrawFilter, ShadeNode, ShadeOutput, ShadeView, Targets};
use ash::vk;

/// A mirror's pre-pass images.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorLayout {
    /// The scene object that is the mirror.
    pub object: usize,
    /// What the pre-pass draws: a cube map (curved mirror) or a 2D image (flat mirror).
    pub color: ImageId,
    pub depth: ImageId,
    /// A flat mirror's mirrored camera; None for a curved mirror.
    pub flat: Option<FlatMirrorView>,
}

/// Declare every mirror's pre-pass.
pub fn declare(g: &mut NodeGraph, base: &Base) -> Vec<MirrorLayout> {
    let scene = base.scene;
    let mut mirrors = Vec::new();
    for i in 0..scene.objects.len() {
        let flat = flat_mirror_view(scene, i);
        let (width, height) = match (flat, mirror_face_size(scene, i)) {
            (Some(f), _) => (f.width, f.height),
            (None, Some(n)) => {
                let n = base.features.options.mirror_face_size.unwrap_or(n);
                (n, n)
            }
            (None, None) => continue,
        };
        mirrors.push(declare_one(g, base, i, flat, width, height));
    }
    mirrors
}

fn declare_one(
    g: &mut NodeGraph,
    base: &Base,
    i: usize,
    flat: Option<FlatMirrorView>,
    width: u32,
    height: u32,
) -> MirrorLayout {
    let scene = base.scene;
    let cube = flat.is_none();
    let name = if cube { "cube" } else { "image" };
    let mut d = ImageDesc::transient(
        format!("mirror {i} {name}"),
        vk::Format::R16G16B16A16_SFLOAT,
        width,
        height,
    );
    if cube {
        d = d.cube().with_full_mips();
    }
    let color = g.desc.add_image(d);
    let depth_format = super::depth_format(scene.output.depth);
    let depth = g.desc.add_image(ImageDesc::transient(
        format!("mirror {i} depth"),
        depth_format,
        width,
        height,
    ));
    let sky = base.env.filter(|e| e.show);
    let bg = scene.output.background;
    // What every face samples: the textures, the reflected environment, the shown sky.
    let mut sampled = base.sampled(base.env.filter(|e| e.shade));
    if let Some(e) = sky {
        sampled.extend(e.images.ids());
        sampled.sort();
        sampled.dedup();
    }
    for face in 0..if cube { 6 } else { 1 } {
        let view = match &flat {
            Some(f) => f.view(),
            None => View::cube_face(
                object_centre(scene, i),
                face,
                scene.camera.near,
                scene.camera.far,
            ),
        };
        g.add(ShadeNode {
            name: if cube {
                format!("mirror {i} face {face}")
            } else {
                format!("mirror {i}")
            },
            kind: PassKind::Mirror,
            view: ShadeView {
                view,
                targets: Targets {
                    color,
                    depth,
                    clear: [bg[0], bg[1], bg[2], 1.0],
                    load: false,
                    layer: face,
                },
                sampled: sampled.clone(),
                white: base.white.unwrap_or(base.color),
                filter: DrawFilter::AllBut(i),
                output: ShadeOutput::Color,
                env: base.env.filter(|e| e.shade).map(|e| e.binding()),
                own_env: Vec::new(),
                env_background: false,
                // The shown environment behind the scene, drawn first in the face's pass.
                sky: sky.map(|e| e.binding()),
                keep_depth: false,
                pre_pass: true,
            },
        });
    }
    // A flat mirror's image has one level: it is read about one texel per pixel.
    for m in MipPass::chain(&g.desc, color) {
        g.add(m);
    }
    MirrorLayout {
        object: i,
        color,
        depth,
        flat,
    }
}
