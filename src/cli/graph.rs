//! `specula graph`: the compiled frame graph, as a table, Graphviz or JSON (no GPU needed).

use super::{load_scene_with, write_or_print, SceneOverrides};
use crate::{assets, frame, graph};
use anyhow::Result;
use std::path::{Path, PathBuf};

pub fn graph(
    scene_path: Option<&Path>,
    dot: Option<Option<PathBuf>>,
    json: Option<Option<PathBuf>>,
    overrides: &SceneOverrides,
) -> Result<u8> {
    super::refuse_scene_as_output("--dot", dot.as_ref().and_then(|d| d.as_deref()))?;
    super::refuse_scene_as_output("--json", json.as_ref().and_then(|j| j.as_deref()))?;
    let scene = load_scene_with(scene_path, overrides)?;
    let assets = assets::load(&scene)?;
    // A `[[composite]]` scene's frame is the one that combines its renders; each render is a
    // frame of its own, made once before it (as uploads are). Their texels do not change the
    // graph, so none are made here.
    let layout = if scene.composite.is_empty() {
        frame::describe(&scene, &assets)
    } else {
        let renders = scene
            .composite
            .iter()
            .map(|step| step.scene.as_ref().map(|_| Vec::new()))
            .collect();
        frame::composite::describe(&scene, renders)
    };
    let plan = graph::compile(&layout.desc)?;
    let mut printed = false;
    if let Some(d) = &dot {
        write_or_print(d, &graph::to_dot(&layout.desc, &plan))?;
        printed = true;
    }
    if let Some(j) = &json {
        write_or_print(
            j,
            &serde_json::to_string_pretty(&graph::to_json(&layout.desc, &plan))?,
        )?;
        printed = true;
    }
    if !printed {
        for (step, s) in scene.composite.iter().enumerate() {
            let Some(s) = &s.scene else { continue };
            let render = frame::describe(s, &assets::load(s)?);
            let passes = graph::compile(&render.desc)?.order.len();
            super::out(&format!("    render {step}: composite step {step}'s scene, a frame of {passes} passes made once before this one"))?;
        }
        for (i, pid) in plan.order.iter().enumerate() {
            let p = layout.desc.pass(*pid);
            super::out(&format!(
                "{:>3} {:<10} {:<28} {} barrier(s) before",
                i,
                p.kind.as_str(),
                p.name,
                plan.barriers[i].len()
            ))?;
        }
        for c in &plan.culled {
            super::out(&format!(
                "    culled: {} ({})",
                layout.desc.pass(c.pass).name,
                c.reason
            ))?;
        }
    }
    Ok(0)
}
