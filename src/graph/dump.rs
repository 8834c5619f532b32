//! The plan as Graphviz (for `specula graph --dot`) and as JSON (for `bench` and tests).
//! Both walk passes and images in declaration order, so the output is deterministic.

use std::fmt::Write as _;

use ash::vk;
use serde_json::{json, Value};

use crate::graph::compile::{ImageBarrier, Plan};
use crate::graph::declare::{mip_extent, FrameDesc, ImageUse, Lifetime, Subresource};

/// A short name for a format: "rgba8_srgb", "rgba16f", "d32f".
pub fn format_name(f: vk::Format) -> &'static str {
    use vk::Format as F;
    match f {
        F::R8G8B8A8_UNORM => "rgba8",
        F::R8G8B8A8_SRGB => "rgba8_srgb",
        F::B8G8R8A8_UNORM => "bgra8",
        F::B8G8R8A8_SRGB => "bgra8_srgb",
        F::R16G16B16A16_SFLOAT => "rgba16f",
        F::R32G32B32A32_SFLOAT => "rgba32f",
        F::R16_SFLOAT => "r16f",
        F::R32_SFLOAT => "r32f",
        F::R8_UNORM => "r8",
        F::R8G8_UNORM => "rg8",
        F::R16_UNORM => "r16",
        F::R16G16_UNORM => "rg16",
        F::R16G16B16A16_UNORM => "rgba16",
        F::R16G16_SFLOAT => "rg16f",
        F::R32G32_SFLOAT => "rg32f",
        f if crate::graph::format_block(f).is_some() => "block-compressed",
        F::D16_UNORM => "d16",
        F::X8_D24_UNORM_PACK32 => "x8d24",
        F::D24_UNORM_S8_UINT => "d24s8",
        F::D32_SFLOAT => "d32f",
        _ => "unknown",
    }
}

/// Position of each declared pass in `plan.order`, or `None` when culled.
fn positions(desc: &FrameDesc, plan: &Plan) -> Vec<Option<usize>> {
    let mut pos = vec![None; desc.passes.len()];
    for (i, p) in plan.order.iter().enumerate() {
        pos[p.0 as usize] = Some(i);
    }
    pos
}

fn reasons<'p>(desc: &FrameDesc, plan: &'p Plan) -> Vec<Option<&'p str>> {
    let mut reasons = vec![None; desc.passes.len()];
    for c in &plan.culled {
        reasons[c.pass.0 as usize] = Some(c.reason.as_str());
    }
    reasons
}

/// `{"passes": [{"name", "kind", "culled", ...}], "images": [...allocated...], "barriers": N}`.
pub fn to_json(desc: &FrameDesc, plan: &Plan) -> Value {
    let pos = positions(desc, plan);
    let reasons = reasons(desc, plan);
    let passes: Vec<Value> = desc
        .passes
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut v =
                json!({ "name": p.name, "kind": p.kind.as_str(), "culled": pos[i].is_none() });
            if let Some(reason) = reasons[i] {
                v["reason"] = json!(reason);
            }
            if let Some(at) = pos[i] {
                v["barriers_before"] = json!(plan.barriers[at].len());
            }
            v
        })
        .collect();
    let images: Vec<Value> = plan
        .images
        .iter()
        .filter(|ip| ip.allocated)
        .map(|ip| {
            let d = desc.image(ip.image);
            json!({
                "name": d.name,
                "format": format_name(d.format),
                "width": d.width,
                "height": d.height,
                "mip_levels": d.mip_levels,
                "layers": d.layers,
                "bytes": d.bytes(),
            })
        })
        .collect();
    json!({ "passes": passes, "images": images, "barriers": plan.barrier_count() })
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// "TRANSFER_DST_OPTIMAL" -> "TRANSFER_DST".
fn layout_name(l: vk::ImageLayout) -> String {
    let s = format!("{l:?}");
    s.strip_suffix("_OPTIMAL").map(str::to_string).unwrap_or(s)
}

fn stage_name(s: vk::PipelineStageFlags2) -> String {
    if s.is_empty() {
        "NONE".to_string()
    } else {
        format!("{s:?}").replace(" | ", "|")
    }
}

/// What a barrier does, in one line: the layout transition, else the stages it orders.
fn barrier_label(b: &ImageBarrier) -> String {
    if b.old_layout != b.new_layout {
        format!(
            "{} -> {}",
            layout_name(b.old_layout),
            layout_name(b.new_layout)
        )
    } else {
        format!("{} -> {}", stage_name(b.src_stage), stage_name(b.dst_stage))
    }
}

fn range_name(r: &Subresource, mips: u32, layers: u32) -> String {
    let part = |base: u32, count: u32, all: u32, what: &str| match (count == all, count) {
        (true, _) => String::new(),
        (false, 1) => format!("{what} {base}"),
        (false, _) => format!("{what}s {base}-{}", base + count - 1),
    };
    let parts: Vec<String> = [
        part(r.base_mip, r.mip_count, mips, "mip"),
        part(r.base_layer, r.layer_count, layers, "layer"),
    ]
    .into_iter()
    .filter(|p| !p.is_empty())
    .collect();
    parts.join(" ")
}

fn edge_label(desc: &FrameDesc, u: &ImageUse, batch: &[ImageBarrier]) -> String {
    let img = desc.image(u.image);
    let mut lines = vec![];
    let range = range_name(&u.range, img.mip_levels, img.layers);
    lines.push(if range.is_empty() {
        format!("{:?}", u.access)
    } else {
        format!("{:?} {range}", u.access)
    });
    for b in batch
        .iter()
        .filter(|b| b.image == u.image && b.range.overlaps(&u.range))
    {
        let l = barrier_label(b);
        if !lines.contains(&l) {
            lines.push(l);
        }
    }
    lines.join("\n")
}

/// `digraph frame { ... }`: passes as ellipses (culled ones greyed, with the reason),
/// images as boxes (imported: notes), write edges pass -> image, read edges image -> pass,
/// labelled with the access and the barriers recorded before the pass.
pub fn to_dot(desc: &FrameDesc, plan: &Plan) -> String {
    let pos = positions(desc, plan);
    let reasons = reasons(desc, plan);
    let mut s = String::from("digraph frame {\n  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\" fontsize=10];\n");
    for (i, p) in desc.passes.iter().enumerate() {
        let mut label = format!("{}\n({})", p.name, p.kind.as_str());
        let mut style = String::new();
        if let Some(reason) = reasons[i] {
            let _ = write!(label, "\nculled: {reason}");
            style = " style=filled fillcolor=grey85 fontcolor=grey40".to_string();
        } else if p.root {
            style = " peripheries=2".to_string();
        }
        let _ = writeln!(
            s,
            "  p{i} [shape=ellipse label=\"{}\"{style}];",
            escape(&label)
        );
    }
    for (i, img) in desc.images.iter().enumerate() {
        let (w, h) = mip_extent(img.width, img.height, 0);
        let mut label = format!("{}\n{w}x{h} {}", img.name, format_name(img.format));
        if img.mip_levels > 1 {
            let _ = write!(label, ", {} mips", img.mip_levels);
        }
        if img.layers > 1 {
            let _ = write!(label, ", {} layers", img.layers);
        }
        let shape = match img.lifetime {
            Lifetime::Transient => "box",
            Lifetime::Imported { .. } => "note",
        };
        let unused = if plan.images[i].allocated {
            ""
        } else {
            " style=dashed fontcolor=grey40"
        };
        let _ = writeln!(
            s,
            "  i{i} [shape={shape} label=\"{}\"{unused}];",
            escape(&label)
        );
    }
    for (i, p) in desc.passes.iter().enumerate() {
        for u in &p.uses {
            let (label, style) = match pos[i] {
                Some(at) => (edge_label(desc, u, &plan.barriers[at]), ""),
                None => (
                    format!("{:?}", u.access),
                    " style=dashed color=grey60 fontcolor=grey40",
                ),
            };
            let img = u.image.0;
            let edge = if u.access.info().write {
                format!("p{i} -> i{img}")
            } else {
                format!("i{img} -> p{i}")
            };
            let _ = writeln!(s, "  {edge} [label=\"{}\"{style}];", escape(&label));
        }
    }
    // Imported images leave the frame in their final state.
    let finals: Vec<(usize, vk::ImageLayout)> = desc
        .images
        .iter()
        .enumerate()
        .filter_map(|(i, img)| img.final_access().map(|a| (i, a.info().layout)))
        .collect();
    if !finals.is_empty() {
        s.push_str("  end [shape=doublecircle label=\"end\"];\n");
        for (i, layout) in finals {
            let mut lines = vec![format!("final {}", layout_name(layout))];
            for b in plan
                .final_barriers
                .iter()
                .filter(|b| b.image.0 as usize == i)
            {
                let l = barrier_label(b);
                if !lines.contains(&l) {
                    lines.push(l);
                }
            }
            let _ = writeln!(
                s,
                "  i{i} -> end [label=\"{}\"];",
                escape(&lines.join("\n"))
            );
        }
    }
    s.push_str("}\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::access::Access;
    use crate::graph::compile::compile;
    use crate::graph::declare::{ImageDesc, PassDesc, PassKind};
    use crate::graph::fixtures::mip_chain_5x3;

    /// The mip chain plus a disabled mirror pass with its own (unallocated) image and an
    /// imported output read back at the end.
    fn frame() -> FrameDesc {
        let (mut f, tex) = mip_chain_5x3();
        let env =
            f.add_image(ImageDesc::transient("env", vk::Format::R16G16B16A16_SFLOAT, 4, 4).cube());
        let out = f.add_image(ImageDesc::imported(
            "out",
            vk::Format::R8G8B8A8_SRGB,
            5,
            3,
            None,
            Some(Access::CopySrc),
        ));
        f.add_pass(
            PassDesc::new("mirror", PassKind::Mirror)
                .discard_write(
                    env,
                    Subresource::all(f.image(env)),
                    Access::ColorAttachmentWrite,
                )
                .disabled_because("no mirror in the scene"),
        );
        f.add_pass(
            PassDesc::new("encode", PassKind::Encode)
                .read(tex, Subresource::mip(0), Access::FragmentSampled)
                .discard_write(out, Subresource::mip(0), Access::ColorAttachmentWrite),
        );
        f
    }

    #[test]
    fn json_schema() {
        let f = frame();
        let plan = compile(&f).unwrap();
        let v = to_json(&f, &plan);
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["barriers", "images", "passes"]);
        assert_eq!(v["barriers"], json!(plan.barrier_count()));
        // 7 for the chain; before "encode" only `out` (shading already sampled level 0); 1 final.
        assert_eq!(plan.barrier_count(), 9);

        let passes = v["passes"].as_array().unwrap();
        let names: Vec<&str> = passes.iter().map(|p| p["name"].as_str().unwrap()).collect();
        assert_eq!(
            names,
            ["upload", "mip 1", "mip 2", "shade", "mirror", "encode"]
        );
        let culled: Vec<bool> = passes
            .iter()
            .map(|p| p["culled"].as_bool().unwrap())
            .collect();
        assert_eq!(culled, [false, false, false, false, true, false]);
        assert_eq!(passes[4]["kind"], "mirror");
        assert_eq!(passes[4]["reason"], "no mirror in the scene");
        assert_eq!(passes[5]["kind"], "encode");
        assert_eq!(passes[1]["barriers_before"], 2);

        // Only allocated images: `env` is not.
        let images = v["images"].as_array().unwrap();
        assert_eq!(
            images[0],
            json!({"name": "tex", "format": "rgba8_srgb", "width": 5, "height": 3, "mip_levels": 3, "layers": 1, "bytes": 72})
        );
        assert_eq!(images[1]["name"], "out");
        assert_eq!(images.len(), 2);
        for image in images {
            let mut keys: Vec<&str> = image
                .as_object()
                .unwrap()
                .keys()
                .map(String::as_str)
                .collect();
            keys.sort_unstable();
            assert_eq!(
                keys,
                [
                    "bytes",
                    "format",
                    "height",
                    "layers",
                    "mip_levels",
                    "name",
                    "width"
                ]
            );
        }
    }

    #[test]
    fn dot_nodes_edges_and_grey_culled_passes() {
        let f = frame();
        let plan = compile(&f).unwrap();
        let dot = to_dot(&f, &plan);
        assert!(dot.starts_with("digraph frame {\n") && dot.ends_with("}\n"));
        for i in 0..6 {
            assert!(
                dot.contains(&format!("  p{i} [shape=ellipse")),
                "pass node {i}"
            );
        }
        assert!(dot.contains("p4 [shape=ellipse label=\"mirror\\n(mirror)\\nculled: no mirror in the scene\" style=filled fillcolor=grey85 fontcolor=grey40];"));
        assert_eq!(dot.matches("fillcolor=grey85").count(), 1);
        assert!(dot.contains("i0 [shape=box label=\"tex\\n5x3 rgba8_srgb, 3 mips\"];"));
        assert!(dot.contains("i1 [shape=box label=\"env\\n4x4 rgba16f, 6 layers\" style=dashed"));
        assert!(dot.contains("i2 [shape=note label=\"out\\n5x3 rgba8_srgb\"];"));
        // Writes go pass -> image, reads image -> pass, labelled with the transition.
        assert!(dot.contains("p0 -> i0 [label=\"CopyDst mip 0\\nUNDEFINED -> TRANSFER_DST\"];"));
        assert!(dot.contains("i0 -> p1 [label=\"BlitSrc mip 0\\nTRANSFER_DST -> TRANSFER_SRC\"];"));
        assert!(dot.contains("i0 -> p3 [label=\"FragmentSampled\\nTRANSFER_SRC -> SHADER_READ_ONLY\\nTRANSFER_DST -> SHADER_READ_ONLY\"];"));
        assert!(dot.contains("p4 -> i1 [label=\"ColorAttachmentWrite\" style=dashed"));
        assert!(dot.contains(
            "i2 -> end [label=\"final TRANSFER_SRC\\nCOLOR_ATTACHMENT -> TRANSFER_SRC\"];"
        ));
        assert_eq!(dot, to_dot(&f, &compile(&f).unwrap()), "deterministic");
    }

    #[test]
    fn names() {
        assert_eq!(format_name(vk::Format::R8G8B8A8_SRGB), "rgba8_srgb");
        assert_eq!(format_name(vk::Format::R16G16B16A16_SFLOAT), "rgba16f");
        assert_eq!(format_name(vk::Format::D32_SFLOAT), "d32f");
        assert_eq!(format_name(vk::Format::R16_UNORM), "r16");
        assert_eq!(
            format_name(vk::Format::BC1_RGB_UNORM_BLOCK),
            "block-compressed"
        );
        assert_eq!(format_name(vk::Format::R8G8B8_UNORM), "unknown");
        assert_eq!(
            layout_name(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
            "COLOR_ATTACHMENT"
        );
        assert_eq!(layout_name(vk::ImageLayout::GENERAL), "GENERAL");
        assert_eq!(stage_name(vk::PipelineStageFlags2::NONE), "NONE");
        let depth = vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
            | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS;
        assert_eq!(
            stage_name(depth),
            "EARLY_FRAGMENT_TESTS|LATE_FRAGMENT_TESTS"
        );
        assert_eq!(escape("a \"b\"\\c\nd"), "a \\\"b\\\"\\\\c\\nd");
    }
}
