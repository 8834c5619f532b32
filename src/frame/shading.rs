//! The frame's shading: the background, then one main pass, or per accumulation sample a
//! depth pre-pass (where no painter's order makes it unnecessary) and the sample's shading
//! (and, without RGBA32F blending, an add pass), then the resolve; weighted OIT's two passes;
//! the logic-op pass onto the stored bits.

use super::base::Base;
use super::mirrors::MirrorLayout;
use crate::camera::View;
use crate::graph::{ImageDesc, ImageId, PassKind};
use crate::node::NodeGraph;
use crate::passes::accumulate::{AccumAdd, Sample, ACCUM_FORMAT};
use crate::passes::depth::SampleDepth;
use crate::passes::envset::{EnvBinding, EnvImages};
use crate::passes::oit::{OitComposite, OitImages};
use crate::passes::oit_sample::OitSample;
use crate::passes::resolve::{End, Resolve, Scale};
use crate::passes::shade::{DrawFilter, ShadeNode, ShadeOutput, ShadeView, Targets};
use std::rc::Rc;

/// A view of the scene's camera drawing into `targets`, seeing the mirrors' pre-passes.
fn camera_view(base: &Base, targets: Targets, mirrors: &[MirrorLayout]) -> ShadeView {
    let env = base.env.filter(|e| e.shade);
    let mut sampled = base.sampled(env);
    sampled.extend(mirrors.iter().map(|m| m.color));
    ShadeView {
        view: main_view(base),
        targets,
        sampled,
        white: base.white.unwrap_or(base.color),
        filter: DrawFilter::Main { opaque_only: false },
        output: ShadeOutput::Color,
        env: env.map(|e| e.binding()),
        own_env: mirrors
            .iter()
            .map(|m| (m.object, mirror_env(base, m)))
            .collect(),
        env_background: false,
        sky: None,
        keep_depth: false,
        pre_pass: false,
    }
}

/// The scene's camera, or with `RenderOptions::only_sample` that accumulation sample's.
fn main_view(base: &Base) -> View {
    let camera = View::camera(base.scene);
    let Some(k) = base.features.options.only_sample else {
        return camera;
    };
    let samples = crate::accum::scene_samples(base.scene);
    let jitter = crate::accum::Jitter::of(base.scene);
    let c = crate::accum::camera_sample(
        base.scene,
        (camera.view, camera.proj),
        jitter,
        &samples[k % samples.len()],
    );
    View {
        view: c.view,
        proj: c.proj,
        eye: c.eye,
        mirrored: false,
        ray_proj: c.proj,
    }
}

/// What a mirror's own draws bind as set 2: a curved mirror's cube, or a flat mirror's image
/// and the flag that reads it.
fn mirror_env(base: &Base, m: &MirrorLayout) -> EnvBinding {
    // The mirror's image already holds the sun its pre-pass drew: lookups must not add it again.
    let mut uniforms = base
        .env
        .map(|e| e.uniforms.without_sun())
        .unwrap_or_default();
    let images = match &m.flat {
        None => EnvImages {
            cube: Some(m.color),
            ..Default::default()
        },
        Some(f) => {
            uniforms.params[1] = 1.0;
            uniforms.mirror_view_proj = (f.proj * f.view).to_cols_array_2d();
            EnvImages {
                latlong: Some(m.color),
                ..Default::default()
            }
        }
    };
    EnvBinding { images, uniforms }
}

/// What the main shading declared.
pub struct Main {
    /// The accumulation image (the sample image with add passes), when accumulating.
    pub accum: Option<ImageId>,
    pub oit: Option<OitImages>,
}

/// Declare the background, the main shading (one pass, or the samples and the resolve) and
/// weighted OIT's passes.
pub fn declare(g: &mut NodeGraph, base: &Base, mirrors: &[MirrorLayout]) -> Main {
    let features = base.features;
    // With accumulation each sample adds its own view of the background (jittered, through
    // the lens); a single-sample frame's shading pass draws the sky first.
    let show = base.env.filter(|e| e.show);
    if features.samples > 1 {
        let accum = declare_samples(g, base, mirrors, show.is_some());
        return Main {
            accum: Some(accum),
            oit: None,
        };
    }
    let mut view = camera_view(base, base.targets(base.color, false), mirrors);
    if let Some(e) = show {
        view.sky = Some(e.binding());
        view.sampled.extend(e.images.ids());
        view.sampled.sort();
        view.sampled.dedup();
    }
    view.filter = DrawFilter::Main {
        opaque_only: features.weighted_oit,
    };
    view.keep_depth = features.keep_depth;
    g.add(ShadeNode {
        name: "shade".into(),
        kind: PassKind::Shade,
        view,
    });
    // Weighted blended OIT: the translucent draws leave the shade pass for these two.
    let oit = features.weighted_oit.then(|| {
        let (w, h) = (base.scene.output.width, base.scene.output.height);
        let images = OitImages::declare(&mut g.desc, w, h);
        let mut view = camera_view(base, base.targets(images.accum, false), mirrors);
        view.filter = DrawFilter::Translucent;
        view.output = ShadeOutput::Oit {
            revealage: images.revealage,
        };
        g.add(ShadeNode {
            name: "oit accumulate".into(),
            kind: PassKind::Oit,
            view,
        });
        g.add(OitComposite {
            images,
            color: base.color,
        });
        images
    });
    Main { accum: None, oit }
}

/// Per sample a depth pre-pass and its shading added into the accumulation image (or, with
/// `pingpong`, into a sample image that add passes sum into two images in turn; with weighted
/// OIT, the sample's translucent draws composited over it first), then the resolve. Returns
/// the image the samples draw into.
fn declare_samples(
    g: &mut NodeGraph,
    base: &Base,
    mirrors: &[MirrorLayout],
    show: bool,
) -> ImageId {
    let (w, h) = (base.scene.output.width, base.scene.output.height);
    let pingpong = base.features.pingpong;
    let range = base.features.options.sample_range.clone();
    assert!(
        !(pingpong && range.is_some()),
        "a sample range adds onto a blending accumulation image"
    );
    assert!(
        range.is_some() || !base.features.options.windowed,
        "a sample window moves a sample range"
    );
    let mut image = |name: &str| {
        g.desc
            .add_image(ImageDesc::transient(name, ACCUM_FORMAT, w, h))
    };
    let accum = image(if pingpong { "sample" } else { "accumulation" });
    let sums = pingpong.then(|| [image("accumulation"), image("accumulation 2")]);
    if let Some(r) = &range {
        // Kept by the caller between frames: the samples before `r` are in it.
        let blend = Some(crate::graph::Access::ColorAttachmentBlend);
        let initial = if r.start > 0 { blend } else { None };
        let d = &mut g.desc.images[accum.0 as usize];
        *d = ImageDesc::imported(d.name.clone(), ACCUM_FORMAT, w, h, initial, blend).external();
    }
    let range = range.unwrap_or(0..base.features.samples);
    let mut view = camera_view(base, base.targets(accum, false), mirrors);
    view.output = ShadeOutput::Accumulate { pingpong };
    let weighted = base.features.weighted_oit;
    view.filter = DrawFilter::Main {
        opaque_only: weighted,
    };
    // Accumulated samples draw the environment background themselves.
    view.env_background = show;
    if show {
        let env = base.env.expect("a shown environment");
        view.env = Some(env.binding());
        view.sampled = base.sampled(Some(env));
        view.sampled.extend(mirrors.iter().map(|m| m.color));
    }
    let view = Rc::new(view);
    // Weighted OIT: each sample's translucent draws into the OIT targets, composited over
    // the sample image (which is then added, as the single-sample frame's colour would be).
    let oit = weighted.then(|| {
        let images = OitImages::declare(&mut g.desc, w, h);
        let mut v = camera_view(base, base.targets(images.accum, false), mirrors);
        v.filter = DrawFilter::Translucent;
        v.output = ShadeOutput::OitSamples {
            revealage: images.revealage,
        };
        (images, Rc::new(v))
    });
    let mut sum = accum;
    // Without a pre-pass (the painter's order, src/visibility.rs) each sample clears and
    // writes its own depth, stored only for the sample's OIT pass.
    let pre_pass = base.features.sample_order.is_none();
    // A refinement frame's sample passes are moved by each run's window (the view's steps).
    let windowed = base.features.options.windowed;
    for sample in range.start as usize..range.end as usize {
        if pre_pass {
            g.add(SampleDepth {
                sample,
                view: view.clone(),
                alpha_tested: base.features.alpha_tested,
                windowed,
            });
        }
        g.add(Sample {
            sample,
            pingpong,
            pre_pass,
            keep_depth: weighted,
            view: view.clone(),
            windowed,
        });
        if let Some((images, v)) = &oit {
            // Weighted OIT draws translucent objects: that frame sums by add passes, which
            // take no window (asserted above).
            g.add(OitSample {
                sample,
                images: *images,
                view: v.clone(),
                windowed: false,
            });
            g.add(OitComposite {
                images: *images,
                color: accum,
            });
        }
        if let Some(sums) = sums {
            let previous = (sample > 0).then_some(sum);
            let target = sums[sample % 2];
            g.add(AccumAdd {
                sample_image: accum,
                previous,
                target,
                sample,
            });
            sum = target;
        }
    }
    let folds = crate::passes::shade::folds_background(pingpong, show);
    declare_resolve(g, base, sum, range.end, folds, windowed);
    accum
}

/// The RETURN of the first `end` samples' `sum` into the frame's colour. A refinement step's
/// sum started at all samples x background where the samples fold it in (`folds`): the
/// samples still to come take theirs back out. Windowed, each run takes its window's `end`.
fn declare_resolve(
    g: &mut NodeGraph,
    base: &Base,
    sum: ImageId,
    end: u32,
    folds: bool,
    windowed: bool,
) {
    let bg = base.scene.output.background;
    let background = match folds {
        true => [bg[0], bg[1], bg[2], 1.0],
        false => [0.0; 4],
    };
    g.add(Resolve {
        sum,
        output: base.color,
        scale: Scale::Mean {
            end: if windowed {
                End::Window
            } else {
                End::Fixed(end)
            },
            total: base.features.samples,
            background,
        },
    });
}

/// The logic-op materials' objects, drawn onto the stored `bits` after the encode pass,
/// depth-tested against the kept depth.
pub fn declare_logic_ops(g: &mut NodeGraph, base: &Base, mirrors: &[MirrorLayout], bits: ImageId) {
    let mut view = camera_view(base, base.targets(bits, false), mirrors);
    view.filter = DrawFilter::LogicOps;
    view.output = ShadeOutput::LogicOps;
    g.add(ShadeNode {
        name: "logic ops".into(),
        kind: PassKind::Shade,
        view,
    });
}
