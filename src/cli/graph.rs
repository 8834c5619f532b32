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
    let scene = load_scene_with(scene_path, overrides)?;
    let assets = assets::load(&scene)?;
    let layout = frame::describe(&scene, &assets);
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
        for (i, pid) in plan.order.iter().enumerate() {
            let p = layout.desc.pass(*pid);
            println!(
                "{:>3} {:<10} {:<28} {} barrier(s) before",
                i,
                p.kind.as_str(),
                p.name,
                plan.barriers[i].len()
            );
        }
        for c in &plan.culled {
            println!(
                "    culled: {} ({})",
                layout.desc.pass(c.pass).name,
                c.reason
            );
        }
    }
    Ok(0)
}
