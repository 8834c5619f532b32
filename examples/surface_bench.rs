//! Speed against error for bump mapping: a plane shaded with Blinn's perturbed normal from the
//! "dimples" height map, against the real geometry (scene::grid(n) displaced by the same
//! height map, normals from the displaced surface), both compared with a finely tessellated
//! displaced reference. Run: `cargo run --release --example surface_bench [-- --frames N]`.
//! Prints GPU ms of the shade pass (median over N frames after one warm-up) and the error
//! (RMSE, mean FLIP) against the reference.

use anyhow::Result;
use specula::assets::{self, MeshData};
use specula::image_io::Rgba32f;
use specula::render::Renderer;
use specula::scene::{self, Scene};
use specula::vk::{Gpu, GpuOptions};

const SCALE: f32 = 0.03;
/// The bumped material's mapping_scale: 12 x 12 of the 48 x 48 dimples across the plane.
const MAP: f64 = 0.25;
const SCENE: &str = r#"
[output]
width = 320
height = 180
color = "rgba16f"
depth = "d32f"
background = [0.0, 0.0, 0.0]
[camera]
position = [0.0, 1.2, 1.6]
look_at = [0.0, 0.0, 0.0]
fov_y = 50.0
[ambient]
color = [0.05, 0.05, 0.05]
[[lights]]
kind = "directional"
direction = [-0.8, -0.5, -0.3]
color = [1.0, 1.0, 1.0]
[[textures]]
name = "dimples"
procedural = { kind = "dimples", size = 512, cells = 48 }
color_space = "linear"
mipmaps = true
[[materials]]
name = "bumped"
color = [0.9, 0.35, 0.03]
specular = [0.3, 0.3, 0.3]
shininess = 32.0
bump = { height = "dimples", scale = 0.03 }
mapping_scale = [0.25, 0.25]
[[materials]]
name = "plain"
color = [0.9, 0.35, 0.03]
specular = [0.3, 0.3, 0.3]
shininess = 32.0
[[objects]]
mesh = "plane"
material = "bumped"
"#;

/// The height map as the GPU sees it: 8-bit texels, bilinear, repeating.
struct Heights {
    size: usize,
    h: Vec<f64>,
}

impl Heights {
    fn new(scene: &Scene) -> Self {
        let img = scene::generate_procedural(&scene.textures[0].source).expect("procedural");
        let h = img
            .texels
            .iter()
            .map(|t| (t[0].clamp(0.0, 1.0) * 255.0).round() as f64 / 255.0)
            .collect();
        Heights {
            size: img.width as usize,
            h,
        }
    }
    fn at(&self, s: f64, t: f64) -> f64 {
        let n = self.size as f64;
        let (x, y) = (s * n - 0.5, t * n - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |i: f64, j: f64| {
            let i = (i as i64).rem_euclid(self.size as i64) as usize;
            let j = (j as i64).rem_euclid(self.size as i64) as usize;
            self.h[j * self.size + i]
        };
        let a = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1.0, y0) * fx;
        let b = texel(x0, y0 + 1.0) * (1.0 - fx) + texel(x0 + 1.0, y0 + 1.0) * fx;
        a * (1.0 - fy) + b * fy
    }
}

/// scene::grid(n) displaced by SCALE * h along +Y, normals of the displaced surface.
fn displaced(n: u32, h: &Heights) -> MeshData {
    let mut m = scene::grid(n);
    let e = 0.5 / h.size as f64;
    for i in 0..m.positions.len() {
        let [s, t] = m.uvs[i].map(|v| v as f64 * MAP);
        m.positions[i][1] += SCALE * h.at(s, t) as f32;
        // p = (2s/MAP - 1, SCALE h, 2t/MAP - 1): n ~ (-dy/dx, 1, -dy/dz).
        let dhds = MAP * (h.at(s + e, t) - h.at(s - e, t)) / (2.0 * e);
        let dhdt = MAP * (h.at(s, t + e) - h.at(s, t - e)) / (2.0 * e);
        let nn = [
            -(SCALE as f64) * dhds / 2.0,
            1.0,
            -(SCALE as f64) * dhdt / 2.0,
        ];
        let l = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
        m.normals[i] = nn.map(|v| (v / l) as f32);
    }
    MeshData::from_mesh(&m)
}

/// (median shade-pass GPU ms, image).
fn measure(
    gpu: &Gpu,
    scene: &Scene,
    mesh: Option<MeshData>,
    frames: usize,
) -> Result<(f64, Rgba32f)> {
    let mut a = assets::load(scene)?;
    if let Some(m) = mesh {
        a.meshes[0] = m;
    }
    let r = Renderer::with_assets(gpu, scene, &a)?;
    r.run()?;
    let mut ms: Vec<f64> = (0..frames)
        .map(|_| {
            r.run().map(|f| {
                f.passes
                    .iter()
                    .filter(|p| p.name == "shade")
                    .map(|p| p.gpu_ms)
                    .sum::<f64>()
            })
        })
        .collect::<Result<_>>()?;
    let img = r.read_output()?;
    Ok((specula::bench::summary(&mut ms).0, img))
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let frames = args
        .iter()
        .position(|a| a == "--frames")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let gpu = Gpu::new(&GpuOptions {
        validate: false,
        device: None,
    })?;
    let bumped = scene::parse_str(SCENE, std::path::Path::new("surface_bench.toml"))?;
    let mut plain = bumped.clone();
    plain.objects[0].material = Some(1);
    let h = Heights::new(&bumped);
    println!(
        "device: {} ({}); {}x{}, shade pass, median of {frames} frames",
        gpu.name, gpu.driver, bumped.output.width, bumped.output.height
    );
    let (ref_ms, reference) = measure(&gpu, &plain, Some(displaced(1024, &h)), frames.min(5))?;
    println!("reference: grid(1024) displaced, {ref_ms:.3} ms");
    println!(
        "{:<34} {:>10} {:>10} {:>10}",
        "method", "GPU ms", "RMSE", "mean FLIP"
    );
    // --save DIR writes each image (named by its first word) and the reference.
    let save = args
        .iter()
        .position(|a| a == "--save")
        .and_then(|i| args.get(i + 1))
        .map(std::path::PathBuf::from);
    if let Some(dir) = &save {
        std::fs::create_dir_all(dir)?;
        specula::image_io::save(&dir.join("reference.png"), &reference)?;
    }
    let row = |name: &str, ms: f64, img: &Rgba32f| -> Result<()> {
        let e = specula::metrics::compare(img, &reference)?;
        if let Some(dir) = &save {
            let file: String = name
                .chars()
                .take_while(|c| *c != ' ' && *c != '(')
                .collect();
            specula::image_io::save(&dir.join(format!("{file}.png")), img)?;
        }
        println!(
            "{name:<34} {ms:>10.3} {:>10.5} {:>10.5}",
            e.rmse, e.mean_flip
        );
        Ok(())
    };
    let (ms, img) = measure(&gpu, &bumped, None, frames)?;
    row("bump map on plane (2 triangles)", ms, &img)?;
    let (ms, img) = measure(&gpu, &plain, None, frames)?;
    row("flat plane, no bump", ms, &img)?;
    for n in [16, 64, 256, 512] {
        let (ms, img) = measure(&gpu, &plain, Some(displaced(n, &h)), frames)?;
        row(&format!("displaced_grid{n} ({} tris)", 2 * n * n), ms, &img)?;
    }
    Ok(())
}
