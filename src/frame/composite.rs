//! `[[composite]]`: the frame that combines the renders (each accum or load step's scene,
//! rendered once to RGBA32F by `render::composite_renders`): it uploads them and applies the
//! steps to the RGBA32F accumulation image with the glAccum passes (ACCUM, LOAD, MULT, ADD),
//! then RETURN into the scene's colour format. That frame is what `Renderer::run` runs; the
//! renders are preparation (once per scene), as uploads are.

use crate::assets::Assets;
use crate::budget::Ledger;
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

/// What a composite holds beyond its steps' own frames (each checked alone when it renders,
/// and released before the next): on the device, the combining frame ([`describe`]: an
/// RGBA32F image per render, the accumulation image, the colour image and the readback
/// buffer); on the host, each render's texels kept until combined and the last one's
/// read-back copy. Each render is under its step's key (`composite[i]`).
pub fn ledger(scene: &Scene) -> Ledger {
    let texels = u64::from(scene.output.width) * u64::from(scene.output.height) * 16;
    let placeholders = scene
        .composite
        .iter()
        .map(|s| s.scene.as_ref().map(|_| Vec::new()))
        .collect();
    let layout = describe(scene, placeholders);
    let mut l = Ledger::default();
    let mut renders = 0;
    for (i, step) in scene.composite.iter().enumerate() {
        if step.scene.is_some() {
            l.device("composite", format!("composite[{i}]"), texels);
            l.host("composite", format!("composite[{i}]"), texels);
            renders += texels;
        }
    }
    let images: u64 = layout.desc.images.iter().map(|d| d.bytes()).sum();
    let out = layout.desc.image(layout.color).bytes();
    l.device(
        "output",
        "output.width",
        images.saturating_sub(renders) + out.min(super::memory::READBACK_BAND_BYTES),
    );
    // The last render read back as RGBA32F and copied into its held texels.
    l.host("output", "output.width", texels);
    l
}

/// The composite's [`ledger`] with the scene's own (`assets`), against the device's and the
/// host's memory, before any step renders: one line naming the key that takes most.
pub fn check(gpu: &crate::vk::Gpu, scene: &Scene, assets: &Assets) -> anyhow::Result<()> {
    super::memory::check(gpu, scene, &assets.ledger, &ledger(scene))?;
    Ok(())
}
