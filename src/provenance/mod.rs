//! What made an image: written into every PNG (tEXt chunks) and EXR (header attributes)
//! `render` writes, and compared by `specula diff`.
//!
//! EXR: the standard `worldToCamera` and `worldToNDC` (m44f) and `software` (string)
//! attributes, and string attributes of the names below. PNG: `Software` (a registered
//! keyword) and tEXt chunks of the same names, matrices as 16 numbers in Imath's order.
//! The matrices are Imath's row-vector convention (a point times the matrix; glam's column
//! order read as rows); the NDC is Vulkan's, reversed Z (near at 1).

use crate::camera::View;
use crate::scene::Scene;
use crate::vk::Gpu;
use std::collections::BTreeMap;
use std::path::Path;

pub use record::{Provenance, KEYS};

pub mod record;

impl Provenance {
    /// The provenance of `scene` rendered on `gpu` in `seconds`; `path`: its file (None:
    /// the built-in showcase), `sets`: the `--set`s applied to it.
    pub fn of(
        gpu: &Gpu,
        scene: &Scene,
        path: Option<&Path>,
        sets: &[String],
        seconds: f64,
    ) -> Provenance {
        let view = View::camera(scene);
        let values = [
            format!("{seconds:.6}"),
            crate::accum::sample_count(scene).to_string(),
            scene.output.seed.to_string(),
            gpu.name.clone(),
            gpu.driver.clone(),
            path.map_or("(built-in showcase)".into(), |p| p.display().to_string()),
            scene_hash(path),
            sets.join(" "),
        ];
        Provenance {
            software: software(),
            world_to_camera: view.view.to_cols_array(),
            world_to_ndc: view.view_proj().to_cols_array(),
            text: KEYS.iter().map(|k| k.to_string()).zip(values).collect(),
        }
    }

    /// Every entry as text, matrices included: what a PNG carries and `diff` compares.
    pub fn entries(&self) -> BTreeMap<String, String> {
        let mut m = self.text.clone();
        m.insert("software".into(), self.software.clone());
        m.insert("worldToCamera".into(), matrix_text(&self.world_to_camera));
        m.insert("worldToNDC".into(), matrix_text(&self.world_to_ndc));
        m
    }

    /// The JSON line `render --json` prints for an image written to `out`.
    pub fn summary(&self, out: &Path) -> serde_json::Value {
        let mut v = serde_json::json!({
            "output": out.display().to_string(),
            "software": self.software,
            "worldToCamera": self.world_to_camera,
            "worldToNDC": self.world_to_ndc,
        });
        for (k, val) in &self.text {
            // Numbers as numbers, for scripts.
            let num = match k.as_str() {
                "renderTimeSeconds" => val.parse::<f64>().ok().map(serde_json::Value::from),
                "samples" | "seed" => val.parse::<u64>().ok().map(serde_json::Value::from),
                _ => None,
            };
            v[k] = num.unwrap_or_else(|| serde_json::Value::String(val.clone()));
        }
        v
    }
}

impl Provenance {
    /// (keyword, text) for a PNG: `Software` as PNG registers it, the rest by name.
    pub fn png_chunks(&self) -> Vec<(String, String)> {
        let mut v = vec![("Software".to_string(), self.software.clone())];
        v.push(("worldToCamera".into(), matrix_text(&self.world_to_camera)));
        v.push(("worldToNDC".into(), matrix_text(&self.world_to_ndc)));
        v.extend(self.text.iter().map(|(k, t)| (k.clone(), t.clone())));
        v
    }

    /// The standard attributes and the rest as strings, in an EXR layer's header.
    pub fn set_exr_attributes(&self, a: &mut exr::meta::header::LayerAttributes) {
        use exr::meta::attribute::{AttributeValue, Text};
        a.software_name = Some(Text::from(self.software.as_str()));
        a.world_to_camera = Some(self.world_to_camera);
        a.world_to_normalized_device = Some(self.world_to_ndc);
        for (k, v) in &self.text {
            a.other.insert(
                Text::from(k.as_str()),
                AttributeValue::Text(Text::from(v.as_str())),
            );
        }
    }
}

/// The provenance entries of a PNG or EXR file (empty for a file without them, or another
/// format), as [`Provenance::entries`] names them.
pub fn read(path: &Path) -> BTreeMap<String, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => read_png(path),
        Some("exr") => read_exr(path),
        _ => None,
    }
    .unwrap_or_default()
}

fn read_png(path: &Path) -> Option<BTreeMap<String, String>> {
    let (file, _) = crate::image_io::open_input(path).ok()?;
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .ok()?;
    let info = reader.info();
    let mut m = BTreeMap::new();
    for c in &info.uncompressed_latin1_text {
        m.insert(c.keyword.clone(), c.text.clone());
    }
    for c in &info.utf8_text {
        if let Ok(t) = c.get_text() {
            m.insert(c.keyword.clone(), t);
        }
    }
    if let Some(s) = m.remove("Software") {
        m.insert("software".into(), s);
    }
    Some(m)
}

fn read_exr(path: &Path) -> Option<BTreeMap<String, String>> {
    use exr::meta::attribute::AttributeValue;
    let (file, _) = crate::image_io::open_input(path).ok()?;
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::BufReader::new(file), false).ok()?;
    let a = &meta.headers.first()?.own_attributes;
    let mut m = BTreeMap::new();
    if let Some(s) = &a.software_name {
        m.insert("software".into(), s.to_string());
    }
    if let Some(w) = &a.world_to_camera {
        m.insert("worldToCamera".into(), matrix_text(w));
    }
    if let Some(w) = &a.world_to_normalized_device {
        m.insert("worldToNDC".into(), matrix_text(w));
    }
    for (k, v) in &a.other {
        if let AttributeValue::Text(t) = v {
            m.insert(k.to_string(), t.to_string());
        }
    }
    Some(m)
}

/// "specula" and the crate's version.
pub fn software() -> String {
    format!("specula {}", env!("CARGO_PKG_VERSION"))
}

/// 16 numbers, space-separated, shortest round-trip form.
pub fn matrix_text(m: &[f32; 16]) -> String {
    m.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Where the provenance of two files differs: one "key: A vs B" per differing key
/// (render time excepted: it always differs), a key one lacks as "(none)".
pub fn differences(a: &BTreeMap<String, String>, b: &BTreeMap<String, String>) -> Vec<String> {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| *k != "renderTimeSeconds")
        .filter_map(|k| {
            let (x, y) = (a.get(k), b.get(k));
            (x != y).then(|| {
                let show =
                    |v: Option<&String>| v.map_or("(none)".to_string(), |s| format!("{s:?}"));
                format!("{k}: {} vs {}", show(x), show(y))
            })
        })
        .collect()
}

/// FNV-1a (64-bit) of the scene file's bytes (the built-in showcase's text without one), so
/// runs of different scenes are not compared by mistake.
pub fn scene_hash(path: Option<&std::path::Path>) -> String {
    let bytes = match path {
        Some(p) => std::fs::read(p).unwrap_or_default(),
        None => crate::SHOWCASE.as_bytes().to_vec(),
    };
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(kv: &[(&str, &str)]) -> BTreeMap<String, String> {
        kv.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn differences_name_each_key_and_skip_render_time() {
        let a = map(&[("seed", "1"), ("device", "x"), ("renderTimeSeconds", "1.0")]);
        let b = map(&[("seed", "2"), ("renderTimeSeconds", "2.0")]);
        assert_eq!(
            differences(&a, &b),
            vec![
                "device: \"x\" vs (none)".to_string(),
                "seed: \"1\" vs \"2\"".to_string()
            ]
        );
        assert!(differences(&a, &a).is_empty());
    }

    #[test]
    fn matrices_round_trip_through_text() {
        let m = glam::Mat4::look_at_rh(
            glam::Vec3::new(0.1, 2.0, 3.0),
            glam::Vec3::ZERO,
            glam::Vec3::Y,
        )
        .to_cols_array();
        let back: Vec<f32> = matrix_text(&m)
            .split(' ')
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(back, m.to_vec());
    }
}
