//! `[[composite]]`: the frame that combines the renders (each accum or load step's scene,
//! rendered once to RGBA32F by `render::composite_renders`): it uploads them and applies the
//! steps to the RGBA32F accumulation image with the glAccum passes (ACCUM, LOAD, MULT, ADD),
//! then RETURN into the scene's colour format. That frame is what `Renderer::run` runs; the
//! renders are preparation (once per scene), as uploads are.

use crate::frame::FrameLayout;
use crate::graph::{ImageDesc, ImageId};
use crate::node::NodeGraph;
use crate::passes::accumulate::{AccumOp, AccumStep, Clear, ACCUM_FORMAT};
use crate::passes::output::Output;
use crate::passes::resolve::{Resolve, Scale};
use crate::passes::upload::{Texels, Upload};
use crate::scene::{CompositeOp, Scene};

/// The combining frame: uploads, a cleared accumulation image, the steps, RETURN (the last
/// step's weight when it is `return`, else 1) into `color`, and the output.
pub fn describe(scene: &Scene, renders: Vec<Option<Vec<u8>>>) -> FrameLayout {
    let (w, h) = (scene.output.width, scene.output.height);
    let mut g = NodeGraph::new();
    let image = |g: &mut NodeGraph, name: String, format| {
        g.desc.add_image(ImageDesc::transient(name, format, w, h))
    };
    let sources: Vec<Option<ImageId>> = renders
        .into_iter()
        .enumerate()
        .map(|(i, texels)| {
            texels.map(|t| {
                let id = image(&mut g, format!("render {i}"), ACCUM_FORMAT);
                g.add(Upload {
                    image: id,
                    texels: Texels::Owned(t),
                });
                id
            })
        })
        .collect();
    let accum = image(&mut g, "accumulation".into(), ACCUM_FORMAT);
    let color = image(
        &mut g,
        "color".into(),
        crate::shading::color_format(scene.output.color),
    );
    g.add(Clear { image: accum });
    let mut ret = 1.0;
    for (step, source) in scene.composite.iter().zip(&sources) {
        let op = match step.op {
            CompositeOp::Accum => AccumOp::Accumulate {
                source: source.expect("a render"),
                scale: step.weight,
            },
            CompositeOp::Load => AccumOp::Load {
                source: source.expect("a render"),
                scale: step.weight,
            },
            CompositeOp::Mult => AccumOp::Multiply { scale: step.weight },
            CompositeOp::Add => AccumOp::Add { value: step.value },
            CompositeOp::Return => {
                ret = step.weight;
                continue;
            }
        };
        g.add(AccumStep { accum, op });
    }
    g.add(Resolve {
        sum: accum,
        output: color,
        scale: Scale::By(ret),
    });
    // Read back in bands like the frame's own output (frame::memory::READBACK_BAND_BYTES).
    g.add(Output {
        image: color,
        band_bytes: Some(super::memory::READBACK_BAND_BYTES),
    });
    FrameLayout {
        desc: g.desc,
        nodes: g.nodes,
        color,
        // No depth: each render had its own.
        depth: color,
        white: None,
        textures: vec![None; scene.textures.len()],
        accum: Some(accum),
        env: None,
        mirrors: Vec::new(),
        bits: None,
        oit: None,
    }
}
