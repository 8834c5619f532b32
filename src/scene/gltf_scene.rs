//! A glTF 2.0 file (`.gltf` or `.glb`) as a scene: `specula render model.glb`. The file is
//! made into a scene's TOML text, which is then parsed as any scene file is, `--set` and the
//! size flags applied on it first, so every command takes a glTF where it takes a scene:
//!
//! - `[[objects]] gltf = FILE`: the file's meshes and materials as `gltf` objects load them;
//! - `[camera]`: the first camera of the default scene (in node order), its node's world
//!   transform giving `position`, the view direction (-Z) and `up` (+Y), `yfov` giving
//!   `fov_y`, `znear`/`zfar` `near`/`far` (an infinite projection: far at the bounds); its
//!   `aspectRatio` the output's width at 720 rows. Without one (or with an orthographic
//!   one), a camera that frames the bounds of the positions (their accessors' `min`/`max`,
//!   node transforms applied), from the front (+Z) and a little above;
//! - `[[lights]]`: `KHR_lights_punctual` directional and point lights at their nodes (color
//!   and intensity as written); a spot light is drawn as a point light at its place (a
//!   warning says so: specula has no cone); at most `MAX_LIGHTS`. Without any, one
//!   directional light from above the camera's right shoulder;
//! - `[environment] sky = {}`: the default procedural sky.
//!
//! Only the JSON is read here (a `.glb`'s first chunk); the meshes and images are the
//! object loader's (`scene::gltf`), with its checks of hostile files.

use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use serde_json::Value;

use super::error::{ErrorKind, SceneError};
use super::MAX_LIGHTS;

/// Whether `path` names a glTF file (by its extension).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// The output's height for a camera with an aspect ratio.
const ROWS: f32 = 720.0;

/// The scene's TOML text for the glTF file `path` whose bytes are `bytes`.
pub fn scene_text(path: &Path, bytes: &[u8]) -> Result<String, SceneError> {
    let err = |m: String| SceneError::at(path, None, "", ErrorKind::Syntax, m);
    let json = json_of(bytes).map_err(|m| err(format!("not a glTF file: {m}")))?;
    let doc: Value =
        serde_json::from_slice(json).map_err(|e| err(format!("not a glTF file: {e}")))?;
    let nodes = world_transforms(&doc);
    let bounds = bounds(&doc, &nodes);
    let mut t = toml::Table::new();
    let mut output = toml::Table::new();
    let mut camera = toml::Table::new();
    let mut warnings = Vec::new();
    match first_camera(&doc, &nodes) {
        Some((m, cam)) => {
            let position = m.transform_point3(Vec3::ZERO);
            let forward = m.transform_vector3(-Vec3::Z).normalize_or_zero();
            let up = m.transform_vector3(Vec3::Y).normalize_or_zero();
            // The look-at point at the bounds' depth along the view (or 1 ahead).
            let depth = bounds
                .map(|(lo, hi)| ((lo + hi) * 0.5 - position).dot(forward))
                .filter(|d| *d > 1e-6)
                .unwrap_or(1.0);
            camera.insert("position".into(), vec3(position));
            camera.insert("look_at".into(), vec3(position + forward * depth));
            camera.insert("up".into(), vec3(up));
            let p = &cam["perspective"];
            if let Some(y) = p["yfov"].as_f64() {
                camera.insert("fov_y".into(), num(y.to_degrees() as f32));
            }
            let near = p["znear"].as_f64().map(|n| n as f32);
            if let Some(n) = near {
                camera.insert("near".into(), num(n));
            }
            let far = p["zfar"].as_f64().map(|f| f as f32).or_else(|| {
                // An infinite projection: far enough for the whole model.
                bounds.map(|(lo, hi)| {
                    let r = (hi - lo).length() * 0.5;
                    ((lo + hi) * 0.5 - position).length() + 2.0 * r.max(1e-3)
                })
            });
            if let Some(f) = far {
                camera.insert("far".into(), num(f));
            }
            if let Some(a) = p["aspectRatio"].as_f64().filter(|a| *a > 0.0) {
                let w = (ROWS * a as f32).round().clamp(1.0, 16384.0);
                output.insert("width".into(), toml::Value::Integer(w as i64));
                output.insert("height".into(), toml::Value::Integer(ROWS as i64));
            }
        }
        None => {
            if let Some((lo, hi)) = bounds {
                frame_bounds(&mut camera, lo, hi);
            }
        }
    }
    let lights = lights(&doc, &nodes, &mut warnings);
    for w in warnings {
        log::warn!("{}: {w}", path.display());
    }
    if !output.is_empty() {
        t.insert("output".into(), toml::Value::Table(output));
    }
    let mut env = toml::Table::new();
    env.insert("sky".into(), toml::Value::Table(toml::Table::new()));
    t.insert("environment".into(), toml::Value::Table(env));
    let lights = if lights.is_empty() {
        // A key light over the camera's right shoulder: down and ahead along the view, so
        // what the camera sees is lit from the front.
        let v = |k: &str, d: Vec3| -> Vec3 {
            camera
                .get(k)
                .and_then(|a| a.as_array())
                .map(|a| {
                    let f: Vec<f32> = a
                        .iter()
                        .map(|x| x.as_float().unwrap_or(0.0) as f32)
                        .collect();
                    Vec3::from_slice(&f)
                })
                .unwrap_or(d)
        };
        let (pos, at, up) = (
            v("position", Vec3::new(0.0, 1.5, 5.0)),
            v("look_at", Vec3::new(0.0, 0.5, 0.0)),
            v("up", Vec3::Y),
        );
        let fwd = (at - pos).normalize_or_zero();
        let right = fwd.cross(up).normalize_or_zero();
        let up = right.cross(fwd);
        let d = (fwd - 0.8 * up - 0.4 * right).normalize_or(Vec3::new(-0.3, -1.0, -0.2));
        let mut l = toml::Table::new();
        l.insert("kind".into(), "directional".into());
        l.insert("direction".into(), vec3(d));
        vec![toml::Value::Table(l)]
    } else {
        lights
    };
    t.insert("lights".into(), toml::Value::Array(lights));
    if !camera.is_empty() {
        t.insert("camera".into(), toml::Value::Table(camera));
    }
    let mut object = toml::Table::new();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    object.insert("gltf".into(), toml::Value::String(name));
    t.insert(
        "objects".into(),
        toml::Value::Array(vec![toml::Value::Table(object)]),
    );
    toml::to_string(&t).map_err(|e| err(format!("as a scene: {e}")))
}

/// The JSON of a `.gltf` (the whole file) or a `.glb` (its first chunk, which must be JSON).
fn json_of(bytes: &[u8]) -> Result<&[u8], String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(bytes);
    }
    let u32_at = |i: usize| {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
    };
    let len = u32_at(12).ok_or("a .glb shorter than its header")?;
    if u32_at(16) != Some(0x4E4F_534A) {
        return Err("a .glb whose first chunk is not JSON".into());
    }
    bytes
        .get(20..20usize.saturating_add(len))
        .ok_or_else(|| "a .glb whose JSON chunk runs past its end".into())
}

/// A number as TOML (an f32 written as the shortest text that reads back as it).
fn num(x: f32) -> toml::Value {
    toml::Value::Float(format!("{x:?}").parse().unwrap_or(x as f64))
}

fn vec3(v: Vec3) -> toml::Value {
    toml::Value::Array(vec![num(v.x), num(v.y), num(v.z)])
}

/// A node's local transform: `matrix`, or `translation`, `rotation`, `scale`.
fn local(node: &Value) -> Mat4 {
    let f = |v: &Value, n: usize| -> Option<Vec<f32>> {
        let a = v.as_array()?;
        (a.len() == n).then(|| a.iter().map(|x| x.as_f64().unwrap_or(0.0) as f32).collect())
    };
    if let Some(m) = f(&node["matrix"], 16) {
        return Mat4::from_cols_slice(&m);
    }
    let t = f(&node["translation"], 3).map_or(Vec3::ZERO, |v| Vec3::from_slice(&v));
    let r = f(&node["rotation"], 4).map_or(Quat::IDENTITY, |v| Quat::from_slice(&v).normalize());
    let s = f(&node["scale"], 3).map_or(Vec3::ONE, |v| Vec3::from_slice(&v));
    Mat4::from_scale_rotation_translation(s, r, t)
}

/// The world transform of each node of the default scene (its first without `scene`), in
/// the order they are reached (depth first, as written), walked without recursion; a node
/// reached twice (not a tree) is skipped here (the object loader refuses the file).
fn world_transforms(doc: &Value) -> Vec<(usize, Mat4)> {
    let empty = Vec::new();
    let all = doc["nodes"].as_array().unwrap_or(&empty);
    let scene = doc["scene"].as_u64().unwrap_or(0) as usize;
    let roots = doc["scenes"][scene]["nodes"].as_array().unwrap_or(&empty);
    let mut seen = vec![false; all.len()];
    let mut out = Vec::new();
    let mut stack: Vec<(usize, Mat4)> = roots
        .iter()
        .rev()
        .filter_map(|r| r.as_u64())
        .map(|r| (r as usize, Mat4::IDENTITY))
        .collect();
    while let Some((i, parent)) = stack.pop() {
        if i >= all.len() || seen[i] {
            continue;
        }
        seen[i] = true;
        let m = parent * local(&all[i]);
        out.push((i, m));
        if let Some(children) = all[i]["children"].as_array() {
            for c in children.iter().rev().filter_map(|c| c.as_u64()) {
                stack.push((c as usize, m));
            }
        }
    }
    out
}

/// The bounds of every mesh node's positions (their accessors' min/max corners through the
/// node's transform), if any are finite.
fn bounds(doc: &Value, nodes: &[(usize, Mat4)]) -> Option<(Vec3, Vec3)> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (i, m) in nodes {
        let Some(mesh) = doc["nodes"][*i]["mesh"].as_u64() else {
            continue;
        };
        let Some(prims) = doc["meshes"][mesh as usize]["primitives"].as_array() else {
            continue;
        };
        for p in prims {
            let Some(a) = p["attributes"]["POSITION"].as_u64() else {
                continue;
            };
            let acc = &doc["accessors"][a as usize];
            let v3 = |v: &Value| -> Option<Vec3> {
                let a = v.as_array()?;
                (a.len() == 3).then(|| {
                    Vec3::new(
                        a[0].as_f64().unwrap_or(0.0) as f32,
                        a[1].as_f64().unwrap_or(0.0) as f32,
                        a[2].as_f64().unwrap_or(0.0) as f32,
                    )
                })
            };
            let (Some(a), Some(b)) = (v3(&acc["min"]), v3(&acc["max"])) else {
                continue;
            };
            for k in 0..8 {
                let c = Vec3::new(
                    if k & 1 == 0 { a.x } else { b.x },
                    if k & 2 == 0 { a.y } else { b.y },
                    if k & 4 == 0 { a.z } else { b.z },
                );
                let w = m.transform_point3(c);
                if w.is_finite() {
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
            }
        }
    }
    (lo.cmple(hi).all()).then_some((lo, hi))
}

/// The first node (in the walk's order) with a perspective camera: its transform and the
/// camera's JSON.
fn first_camera<'a>(doc: &'a Value, nodes: &[(usize, Mat4)]) -> Option<(Mat4, &'a Value)> {
    nodes.iter().find_map(|(i, m)| {
        let c = doc["nodes"][*i]["camera"].as_u64()?;
        let cam = &doc["cameras"][c as usize];
        (cam["type"].as_str() == Some("perspective")).then_some((*m, cam))
    })
}

/// A camera that frames the bounds: 45 degrees, from +Z and a little above the centre, far
/// enough that the bounding sphere fits the view.
fn frame_bounds(camera: &mut toml::Table, lo: Vec3, hi: Vec3) {
    let centre = (lo + hi) * 0.5;
    let r = ((hi - lo).length() * 0.5).max(1e-3);
    let fov = 45.0f32;
    let distance = 1.1 * r / (fov.to_radians() * 0.5).sin();
    let dir = Vec3::new(0.0, 0.35, 1.0).normalize();
    camera.insert("position".into(), vec3(centre + dir * distance));
    camera.insert("look_at".into(), vec3(centre));
    camera.insert("fov_y".into(), num(fov));
    camera.insert(
        "near".into(),
        num((distance - 2.0 * r).max(distance * 1e-3)),
    );
    camera.insert("far".into(), num(distance + 2.0 * r));
    camera.insert("focus_distance".into(), num(distance));
}

/// The `KHR_lights_punctual` lights at their nodes (in the walk's order), as `[[lights]]`.
fn lights(doc: &Value, nodes: &[(usize, Mat4)], warnings: &mut Vec<String>) -> Vec<toml::Value> {
    let defs = &doc["extensions"]["KHR_lights_punctual"]["lights"];
    let mut out = Vec::new();
    for (i, m) in nodes {
        let Some(l) = doc["nodes"][*i]["extensions"]["KHR_lights_punctual"]["light"].as_u64()
        else {
            continue;
        };
        let def = &defs[l as usize];
        let mut t = toml::Table::new();
        match def["type"].as_str() {
            Some("directional") => {
                t.insert("kind".into(), "directional".into());
                let d = m.transform_vector3(-Vec3::Z).normalize_or_zero();
                t.insert("direction".into(), vec3(d));
            }
            Some(kind @ ("point" | "spot")) => {
                if kind == "spot" {
                    warnings.push(format!(
                        "KHR_lights_punctual light {l} (node {i}) is a spot light: drawn as a point light (no cone)"
                    ));
                }
                t.insert("kind".into(), "point".into());
                t.insert("position".into(), vec3(m.transform_point3(Vec3::ZERO)));
            }
            other => {
                warnings.push(format!(
                    "KHR_lights_punctual light {l} (node {i}): type {other:?} is not a light specula draws: left out"
                ));
                continue;
            }
        }
        if let Some(c) = def["color"].as_array().filter(|c| c.len() == 3) {
            let c: Vec<f32> = c.iter().map(|x| x.as_f64().unwrap_or(1.0) as f32).collect();
            t.insert("color".into(), vec3(Vec3::from_slice(&c)));
        }
        if let Some(x) = def["intensity"].as_f64() {
            t.insert("intensity".into(), num(x as f32));
        }
        if out.len() == MAX_LIGHTS {
            warnings.push(format!(
                "more than {MAX_LIGHTS} KHR_lights_punctual lights: the first {MAX_LIGHTS} are drawn"
            ));
            break;
        }
        out.push(toml::Value::Table(t));
    }
    out
}
