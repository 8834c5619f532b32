//! What the accumulation buffer needs for a scene, and each sample's camera and time (pure).
//!
//! A sample varies along up to three dimensions: the sub-pixel position (`antialias`), the
//! lens position (`camera.aperture > 0`) and the time (`camera.shutter`, when something moves).
//! Samples that vary along none are all the same image, so the frame renders one
//! ("only what the scene needs"): the plan is then exactly the single-sample plan.

use crate::sampling::{self, concentric_disk, Sample};
use crate::scene::Scene;
use glam::{Mat4, Vec3, Vec4};

/// Which dimensions the scene's samples vary along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Jitter {
    pub pixel: bool,
    pub lens: bool,
    pub time: bool,
}

impl Jitter {
    pub fn of(scene: &Scene) -> Self {
        let many = scene.output.samples > 1;
        Jitter {
            pixel: many && scene.output.antialias,
            lens: many && scene.camera.aperture > 0.0,
            time: many && scene.has_motion() && scene.camera.shutter[0] < scene.camera.shutter[1],
        }
    }

    pub fn any(&self) -> bool {
        self.pixel || self.lens || self.time
    }
}

/// The number of sub-frames the frame renders and adds: 1 when nothing varies.
pub fn sample_count(scene: &Scene) -> u32 {
    if Jitter::of(scene).any() {
        scene.output.samples
    } else {
        1
    }
}

/// Whether the frame needs the accumulation image and the resolve pass.
pub fn needs_accumulation(scene: &Scene) -> bool {
    sample_count(scene) > 1
}

/// One sample's camera and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSample {
    pub view: Mat4,
    pub proj: Mat4,
    /// The world position of the point on the lens (the eye for this sample).
    pub eye: Vec3,
    /// Scene time for the objects' motion.
    pub time: f32,
}

impl CameraSample {
    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }
}

/// The sample sequence of the scene's pattern and seed, `sample_count` long.
pub fn scene_samples(scene: &Scene) -> Vec<Sample> {
    let j = Jitter::of(scene);
    sampling::samples_varying(
        scene.output.pattern,
        sample_count(scene) as usize,
        scene.output.seed,
        [j.pixel, j.lens, j.time],
    )
}

/// Sample `s`'s camera. `base` = (view, proj) of the pinhole camera at the pixel centres;
/// a dimension the scene doesn't vary leaves those matrices bit-for-bit as they are.
///
/// Thin lens (pbrt-v4's PerspectiveCamera): the eye moves to `aperture * d` in the lens plane,
/// d = the concentric map of the lens sample; the frustum is sheared so the plane at
/// `focus_distance` along the view axis projects where the pinhole projects it.
pub fn camera_sample(
    scene: &Scene,
    base: (Mat4, Mat4),
    jitter: Jitter,
    s: &Sample,
) -> CameraSample {
    let (mut view, mut proj) = base;
    let mut eye = Vec3::from(scene.camera.position);
    if jitter.lens {
        let d = concentric_disk(s.lens);
        let r = scene.camera.aperture as f64;
        let (lx, ly) = ((d[0] * r) as f32, (d[1] * r) as f32);
        let f = scene.camera.focus_distance;
        // Eye space: move the eye to (lx, ly, 0); x' = x - lx - (lx / f) z keeps z = -f fixed.
        let shift = Mat4::from_translation(Vec3::new(-lx, -ly, 0.0));
        let shear = Mat4::from_cols(
            Vec4::X,
            Vec4::Y,
            Vec4::new(-lx / f, -ly / f, 1.0, 0.0),
            Vec4::W,
        );
        eye = view.inverse().transform_point3(Vec3::new(lx, ly, 0.0));
        view = shift * view;
        proj *= shear;
    }
    if jitter.pixel {
        // Offset in pixels from the centre, as a translation of clip space by w * 2 d / size.
        let (w, h) = (scene.output.width as f64, scene.output.height as f64);
        let dx = (2.0 * (s.pixel[0] - 0.5) / w) as f32;
        let dy = (2.0 * (s.pixel[1] - 0.5) / h) as f32;
        let j = Mat4::from_cols(Vec4::X, Vec4::Y, Vec4::Z, Vec4::new(dx, dy, 0.0, 1.0));
        proj = j * proj;
    }
    let time = if jitter.time {
        let [t0, t1] = scene.camera.shutter;
        (t0 as f64 + s.time * (t1 as f64 - t0 as f64)) as f32
    } else {
        0.0
    };
    CameraSample {
        view,
        proj,
        eye,
        time,
    }
}

/// Circle of confusion radius in pixels for a point at eye depth `z` (> 0) with the thin
/// lens of `scene`: the lens radius scaled by |z - f| / z, projected at the image plane.
pub fn blur_radius_px(scene: &Scene, z: f64) -> f64 {
    let f = scene.camera.focus_distance as f64;
    let a = scene.camera.aperture as f64;
    let half_h = (scene.camera.fov_y as f64).to_radians() * 0.5;
    // World units at depth z spanned by one pixel: 2 z tan(fov/2) / height.
    let px_per_unit = scene.output.height as f64 / (2.0 * z * half_h.tan());
    a * (z - f).abs() / f * px_per_unit
}

// Refinement (`view`, `render --tev`): the image shown after 1, 2, 4, ... samples.
/// The most samples one refinement step adds: input waits while a step runs, and a step of
/// 64 samples takes about half a second on lavapipe here (a doubling step past 2048 took 4.8 s).
pub const MAX_STEP: u32 = 64;

/// The sample counts refinement shows: doubling from 1, then [`MAX_STEP`] more at a time, the
/// last one `target`.
pub fn next_level(done: u32, target: u32) -> Option<u32> {
    if done >= target {
        None
    } else if done == 0 {
        Some(1)
    } else {
        Some((done + done.min(MAX_STEP)).min(target))
    }
}

/// The most samples any step after the first adds on the way to `target`: the sample slots
/// of the view's refinement frame, which every such step reuses.
pub fn largest_step(target: u32) -> u32 {
    let (mut done, mut most) = (1, 0);
    while let Some(n) = next_level(done, target) {
        most = most.max(n - done);
        done = n;
    }
    most
}

/// A CPU model in f64 of a convergence scene's accumulation: one white quad facing the camera
/// at a single depth (`scenes/defocus_edge.toml`, `scenes/defocus_corners.toml`), a thin lens
/// and the sub-pixel jitter, with nothing of the renderer in it but the [`sampling`] code.
///
/// For such a quad the thin lens moves every point of it by the same image-plane offset:
/// sample `s` shows the sharp (pinhole) quad shifted, so a pixel centred at `c` is covered
/// when `c + q` lies in the sharp quad, with (in pixels, rows down)
/// `q = (-(s.pixel[0] - 1/2) + k d_x, (s.pixel[1] - 1/2) - k d_y)`, `d` the concentric map of
/// `s.lens` and `k = aperture (1/z - 1/focus) f` (f the focal length in pixels). A pixel's
/// converged value is the quad's coverage of the unit box (the sub-pixel jitter) averaged over
/// the lens disk: [`DefocusQuad::exact`] integrates the box's exact clipped area over a fine
/// grid of the disk.
pub mod model {
    use crate::sampling::{concentric_disk, Sample};
    use crate::scene::{MeshKind, Scene, Shape};

    /// The scene's quad as the pinhole camera sees it, and the lens's shift per unit of disk.
    #[derive(Clone, Debug)]
    pub struct DefocusQuad {
        pub width: usize,
        pub height: usize,
        /// The sharp quad's corners in pixel coordinates (x right, y down from the top-left).
        pub corners: [[f64; 2]; 4],
        /// k above: the circle of confusion's radius in pixels, signed (+ in front of the focus).
        pub k: f64,
    }

    fn rotate(deg: [f32; 3], p: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = deg.map(|a| (a as f64).to_radians());
        let p = [
            p[0],
            p[1] * x.cos() - p[2] * x.sin(),
            p[1] * x.sin() + p[2] * x.cos(),
        ];
        let p = [
            p[0] * y.cos() + p[2] * y.sin(),
            p[1],
            -p[0] * y.sin() + p[2] * y.cos(),
        ];
        [
            p[0] * z.cos() - p[1] * z.sin(),
            p[0] * z.sin() + p[1] * z.cos(),
            p[2],
        ]
    }

    impl DefocusQuad {
        /// The model of `scene`: `None` unless it is one static `quad` seen by a camera looking
        /// straight down -Z with +Y up, the quad facing it (every corner at one depth).
        pub fn of(scene: &Scene) -> Option<Self> {
            let c = &scene.camera;
            let [o, at, up] = [c.position, c.look_at, c.up].map(|v| v.map(f64::from));
            let ok_camera = at[0] == o[0]
                && at[1] == o[1]
                && at[2] < o[2]
                && up[0] == 0.0
                && up[2] == 0.0
                && up[1] > 0.0;
            let [obj] = scene.objects.as_slice() else {
                return None;
            };
            if !ok_camera || obj.shape != Shape::Builtin(MeshKind::Quad) || obj.motion.is_some() {
                return None;
            }
            let (w, h) = (scene.output.width as f64, scene.output.height as f64);
            let f = h / (2.0 * ((c.fov_y as f64).to_radians() * 0.5).tan());
            let mut corners = [[0.0; 2]; 4];
            let mut depth = None;
            for (i, q) in [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]]
                .iter()
                .enumerate()
            {
                let s = obj.scale.map(f64::from);
                let p = rotate(obj.rotate, [q[0] * s[0], q[1] * s[1], 0.0]);
                let p = [0, 1, 2].map(|k| p[k] + obj.translate[k] as f64 - o[k]);
                let z = -p[2];
                if z <= 0.0 || depth.is_some_and(|d: f64| (d - z).abs() > 1e-9 * z) {
                    return None;
                }
                depth = Some(z);
                corners[i] = [w / 2.0 + p[0] / z * f, h / 2.0 - p[1] / z * f];
            }
            let z = depth?;
            let k = if Jitter::of(scene).lens {
                c.aperture as f64 * (1.0 / z - 1.0 / c.focus_distance as f64) * f
            } else {
                0.0
            };
            Some(DefocusQuad {
                width: w as usize,
                height: h as usize,
                corners,
                k,
            })
        }

        fn inside(&self, p: [f64; 2]) -> bool {
            let q = &self.corners;
            let mut sign = 0.0;
            for i in 0..4 {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                let c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
                if sign == 0.0 {
                    sign = c.signum();
                } else if c.signum() != sign {
                    return false;
                }
            }
            true
        }

        /// The offset in pixels at which sample `s` looks into the sharp quad (see the module).
        pub fn offset(&self, s: &Sample) -> [f64; 2] {
            let d = concentric_disk(s.lens);
            [
                -(s.pixel[0] - 0.5) + self.k * d[0],
                (s.pixel[1] - 0.5) - self.k * d[1],
            ]
        }

        /// What the renderer accumulates for `scene` (this model's scene with its own pattern,
        /// seed and sample count), in f64: [`scene_samples`](super::scene_samples), each
        /// dimension the scene does not vary left at its centre as `camera_sample` leaves it
        /// (one sample is the pinhole image).
        pub fn scene_estimate(&self, scene: &Scene) -> Vec<f64> {
            let j = Jitter::of(scene);
            let samples: Vec<Sample> = super::scene_samples(scene)
                .into_iter()
                .map(|mut s| {
                    if !j.pixel {
                        s.pixel = [0.5, 0.5];
                    }
                    if !j.lens {
                        s.lens = [0.5, 0.5];
                    }
                    s
                })
                .collect();
            self.estimate(&samples)
        }

        /// Whether the pixel centred at `c` lies within the blur and the box of an edge: if
        /// not, every sample's offset (at most |k| + sqrt(1/2) long) leaves it on the side it
        /// is on, and its value is exactly 0 or 1.
        fn near_an_edge(&self, c: [f64; 2]) -> bool {
            let q = &self.corners;
            (0..4).any(|i| {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let t = (((c[0] - a[0]) * dx + (c[1] - a[1]) * dy) / (dx * dx + dy * dy))
                    .clamp(0.0, 1.0);
                (a[0] + t * dx - c[0]).hypot(a[1] + t * dy - c[1]) <= self.k.abs() + 0.75
            })
        }

        /// Each pixel's mean coverage over `samples` (row-major from the top-left): what the
        /// accumulation of those samples renders, in f64.
        pub fn estimate(&self, samples: &[Sample]) -> Vec<f64> {
            let q: Vec<[f64; 2]> = samples.iter().map(|s| self.offset(s)).collect();
            let mut out = vec![0.0; self.width * self.height];
            for y in 0..self.height {
                for x in 0..self.width {
                    let c = [x as f64 + 0.5, y as f64 + 0.5];
                    out[y * self.width + x] = if self.near_an_edge(c) {
                        let n = q
                            .iter()
                            .filter(|o| self.inside([c[0] + o[0], c[1] + o[1]]))
                            .count();
                        n as f64 / samples.len() as f64
                    } else {
                        self.inside(c) as u8 as f64
                    };
                }
            }
            out
        }

        /// The area of the unit box centred at `c` inside the quad (the box clipped by each
        /// edge's half-plane, Sutherland-Hodgman, then the shoelace formula).
        pub fn box_coverage(&self, c: [f64; 2]) -> f64 {
            let q = &self.corners;
            let turn: f64 = (0..4)
                .map(|i| q[i][0] * q[(i + 1) % 4][1] - q[(i + 1) % 4][0] * q[i][1])
                .sum::<f64>()
                .signum();
            let mut poly = vec![
                [c[0] - 0.5, c[1] - 0.5],
                [c[0] + 0.5, c[1] - 0.5],
                [c[0] + 0.5, c[1] + 0.5],
                [c[0] - 0.5, c[1] + 0.5],
            ];
            for i in 0..4 {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                let side = |p: [f64; 2]| {
                    turn * ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]))
                };
                let mut next = Vec::with_capacity(poly.len() + 1);
                for j in 0..poly.len() {
                    let (p, r) = (poly[j], poly[(j + 1) % poly.len()]);
                    let (sp, sr) = (side(p), side(r));
                    if sp >= 0.0 {
                        next.push(p);
                    }
                    if (sp >= 0.0) != (sr >= 0.0) {
                        let t = sp / (sp - sr);
                        next.push([p[0] + t * (r[0] - p[0]), p[1] + t * (r[1] - p[1])]);
                    }
                }
                poly = next;
                if poly.is_empty() {
                    return 0.0;
                }
            }
            let n = poly.len();
            ((0..n)
                .map(|i| poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1])
                .sum::<f64>()
                * 0.5)
                .abs()
        }

        /// Each pixel's converged value: the box coverage averaged over `grid`^2 cells of the
        /// lens square (midpoints, through the concentric map, which keeps areas). Pixels
        /// farther than the blur and the box from every edge are exactly 0 or 1.
        pub fn exact(&self, grid: usize) -> Vec<f64> {
            let disk: Vec<[f64; 2]> = (0..grid * grid)
                .map(|i| {
                    concentric_disk([
                        ((i % grid) as f64 + 0.5) / grid as f64,
                        ((i / grid) as f64 + 0.5) / grid as f64,
                    ])
                })
                .collect();
            let mut out = vec![0.0; self.width * self.height];
            for y in 0..self.height {
                for x in 0..self.width {
                    let c = [x as f64 + 0.5, y as f64 + 0.5];
                    let near = self.near_an_edge(c);
                    out[y * self.width + x] = if near {
                        disk.iter()
                            .map(|d| {
                                self.box_coverage([c[0] + self.k * d[0], c[1] - self.k * d[1]])
                            })
                            .sum::<f64>()
                            / disk.len() as f64
                    } else {
                        self.inside(c) as u8 as f64
                    };
                }
            }
            out
        }
    }

    /// The error `bench --convergence` reports (`metrics::rmse` of the RGB of two renders of a
    /// white object on black): the RMS difference of the sRGB-encoded values.
    pub fn display_rmse(a: &[f64], b: &[f64]) -> f64 {
        let srgb = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            if x <= 0.003_130_8 {
                x * 12.92
            } else {
                1.0 + 1.055 * (x.powf(1.0 / 2.4) - 1.0)
            }
        };
        let se: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (srgb(*x) - srgb(*y)).powi(2))
            .sum();
        (se / a.len() as f64).sqrt()
    }

    use super::Jitter;
}

/// The glAccum operations, on the CPU in f64: the reference the GPU passes are tested against.
pub mod reference {
    /// `GL_ACCUM`: acc += scale * src.
    pub fn accumulate(acc: &mut [[f64; 4]], src: &[[f64; 4]], scale: f64) {
        for (a, s) in acc.iter_mut().zip(src) {
            for c in 0..4 {
                a[c] += scale * s[c];
            }
        }
    }
    /// `GL_LOAD`: acc = scale * src.
    pub fn load(acc: &mut [[f64; 4]], src: &[[f64; 4]], scale: f64) {
        for (a, s) in acc.iter_mut().zip(src) {
            for c in 0..4 {
                a[c] = scale * s[c];
            }
        }
    }
    /// `GL_MULT`: acc *= scale.
    pub fn multiply(acc: &mut [[f64; 4]], scale: f64) {
        for a in acc.iter_mut() {
            for v in a.iter_mut() {
                *v *= scale;
            }
        }
    }
    /// `GL_ADD`: acc += value.
    pub fn add(acc: &mut [[f64; 4]], value: [f64; 4]) {
        for a in acc.iter_mut() {
            for c in 0..4 {
                a[c] += value[c];
            }
        }
    }
    /// `GL_RETURN`: out = scale * acc.
    pub fn ret(acc: &[[f64; 4]], scale: f64) -> Vec<[f64; 4]> {
        acc.iter().map(|a| a.map(|v| v * scale)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The defocus model's convergence tests live here, with the model, so `sampling` needs no
    // `accum` (the layering test counts test code too).
    use crate::scene::SamplePattern;

    const PATTERNS: [SamplePattern; 6] = [
        SamplePattern::Random,
        SamplePattern::Stratified,
        SamplePattern::Halton,
        SamplePattern::R2,
        SamplePattern::Sobol,
        SamplePattern::Fibonacci,
    ];

    /// A convergence scene with its f64 model (`accum::model`) and its converged image.
    struct ModelScene {
        scene: crate::scene::Scene,
        model: crate::accum::model::DefocusQuad,
        exact: Vec<f64>,
    }

    fn model_scene(name: &str) -> ModelScene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name);
        let scene = crate::scene::load(&path).unwrap();
        let model = crate::accum::model::DefocusQuad::of(&scene).unwrap();
        let exact = model.exact(32);
        ModelScene {
            scene,
            model,
            exact,
        }
    }

    /// The RMS over `seeds` seeds (0, 2, 4, ...: `bench --convergence --seeds`'s) of the
    /// display RMSE of `n` samples of `p` against the converged image, in the model.
    fn scene_model_rmse(m: &ModelScene, p: SamplePattern, n: u32, seeds: u64) -> f64 {
        let mut s = m.scene.clone();
        s.output.pattern = p;
        s.output.samples = n;
        let ms: f64 = (0..seeds)
            .map(|k| {
                s.output.seed = 2 * k;
                let est = m.model.scene_estimate(&s);
                crate::accum::model::display_rmse(&est, &m.exact).powi(2)
            })
            .sum();
        (ms / seeds as f64).sqrt()
    }

    /// The convergence study of docs/accumulation.md in the f64 model, without a GPU:
    /// `SEEDS=64 cargo test --release --lib -- --ignored defocus_convergence_study --nocapture`
    /// prints, per scene and pattern, the samples the fitted line needs to reach random's
    /// 256-sample RMSE, the slope, and the RMSE at 64 and 256 samples (SEEDS = 4: the bench's).
    #[test]
    #[ignore = "a study (minutes): run it by name"]
    fn defocus_convergence_study() {
        let seeds = std::env::var("SEEDS").map_or(4, |s| s.parse().unwrap());
        for scene in ["defocus_edge.toml", "defocus_corners.toml"] {
            let m = model_scene(scene);
            let rows: Vec<(SamplePattern, Vec<f64>)> = PATTERNS
                .iter()
                .map(|&p| {
                    (
                        p,
                        (0..9)
                            .map(|k| scene_model_rmse(&m, p, 1 << k, seeds))
                            .collect(),
                    )
                })
                .collect();
            let target = rows[0].1[8];
            for (p, e) in &rows {
                let pts: Vec<(f64, f64)> = e
                    .iter()
                    .enumerate()
                    .map(|(k, v)| ((1u32 << k) as f64, *v))
                    .collect();
                let m = pts.len() as f64;
                let mx = pts.iter().map(|p| p.0.ln()).sum::<f64>() / m;
                let my = pts.iter().map(|p| p.1.ln()).sum::<f64>() / m;
                let sxy: f64 = pts.iter().map(|p| (p.0.ln() - mx) * (p.1.ln() - my)).sum();
                let sxx: f64 = pts.iter().map(|p| (p.0.ln() - mx).powi(2)).sum();
                let slope = sxy / sxx;
                let needs = ((target.ln() - (my - slope * mx)) / slope).exp();
                println!(
                    "{scene} {:<10} {needs:6.1} samples ({slope:+.3}); RMSE at 64 {:.5}, at 256 {:.5} ({seeds} seeds)",
                    p.as_str(),
                    e[6],
                    e[8]
                );
            }
        }
    }

    #[test]
    fn fibonacci_beats_sobol_on_the_defocused_corners_at_64_samples() {
        // The f64 model of scenes/defocus_corners.toml reproduces `bench --convergence` to 1-2 %
        // (docs/accumulation.md); over these 16 seeds the spiral lens's RMSE at 64 samples is
        // 12 % below the Sobol' pair's (0.0111 against 0.0127; 9 % over 256 seeds), asserted
        // with a margin of 5 %.
        let m = model_scene("defocus_corners.toml");
        let f = scene_model_rmse(&m, SamplePattern::Fibonacci, 64, 16);
        let s = scene_model_rmse(&m, SamplePattern::Sobol, 64, 16);
        let r = scene_model_rmse(&m, SamplePattern::Random, 64, 16);
        eprintln!("defocus_corners at 64 samples, 16 seeds: fibonacci {f:.5}, sobol {s:.5}, random {r:.5}");
        assert!(f < 0.95 * s, "fibonacci {f} sobol {s}");
        assert!(s < 0.6 * r, "sobol {s} random {r}");
    }

    fn scene(src: &str) -> Scene {
        crate::scene::parse_str(src, std::path::Path::new("t.toml")).unwrap()
    }

    #[test]
    fn nothing_to_vary_renders_one_sample() {
        let s = scene("[output]\nsamples = 16\nantialias = false\n");
        assert_eq!(sample_count(&s), 1);
        assert!(!needs_accumulation(&s));
        let s = scene("[output]\nsamples = 16\n");
        assert_eq!(sample_count(&s), 16);
        let s = scene("[output]\nsamples = 1\n[camera]\naperture = 0.2\n");
        assert_eq!(sample_count(&s), 1);
    }

    #[test]
    fn focal_plane_projects_where_the_pinhole_projects_it() {
        let s = scene(
            "[output]\nsamples = 4\nantialias = false\n[camera]\naperture = 0.3\nfocus_distance = 4\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n",
        );
        let v = crate::camera::View::camera(&s);
        let base = (v.view, v.proj);
        let j = Jitter::of(&s);
        assert!(j.lens && !j.pixel && !j.time);
        let pin = base.1 * base.0;
        for smp in sampling::samples(crate::scene::SamplePattern::Random, 16, 1) {
            let c = camera_sample(&s, base, j, &smp);
            let vp = c.view_proj();
            // In focus: the same pixel. Off focus (z = -8): it moves.
            let p = Vec3::new(0.7, -0.4, -4.0);
            let a = vp.project_point3(p);
            let b = pin.project_point3(p);
            assert!((a - b).length() < 1e-5, "{a} vs {b}");
            let lens = (c.eye - Vec3::ZERO).length();
            assert!(lens <= 0.3 + 1e-6);
        }
    }

    #[test]
    fn unjittered_dimensions_keep_the_matrices_bit_for_bit() {
        let s = scene("[output]\nsamples = 4\nantialias = false\n");
        let v = crate::camera::View::camera(&s);
        let base = (v.view, v.proj);
        let c = camera_sample(
            &s,
            base,
            Jitter::of(&s),
            &sampling::samples(crate::scene::SamplePattern::Random, 1, 0)[0],
        );
        assert_eq!(c.view, base.0);
        assert_eq!(c.proj, base.1);
        assert_eq!(c.time, 0.0);
    }

    fn convergence_scene(name: &str) -> Scene {
        crate::scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenes")
                .join(name),
        )
        .unwrap()
    }

    #[test]
    fn the_defocus_model_sees_the_scenes_quads_and_blur() {
        let s = convergence_scene("defocus_corners.toml");
        let m = model::DefocusQuad::of(&s).expect("one quad facing the camera");
        // The thin lens's circle of confusion, as blur_radius_px has it.
        assert!(
            (m.k - blur_radius_px(&s, 4.0)).abs() < 1e-4,
            "{} vs {}",
            m.k,
            blur_radius_px(&s, 4.0)
        );
        // Two corners in the frame, two out of it (left).
        let inside = |p: &[f64; 2]| (0.0..160.0).contains(&p[0]) && (0.0..90.0).contains(&p[1]);
        assert_eq!(
            m.corners.iter().filter(|p| inside(p)).count(),
            2,
            "{:?}",
            m.corners
        );
        assert!(m.corners.iter().filter(|p| !inside(p)).all(|p| p[0] < 0.0));
        // Nothing else is modelled: no lens, or a second object, is no model.
        let mut t = s.clone();
        t.objects.push(t.objects[0].clone());
        assert!(model::DefocusQuad::of(&t).is_none());
    }

    #[test]
    fn the_defocus_models_converged_edge_is_the_analytic_disk_and_box() {
        // scenes/defocus_edge.toml: only the quad's right edge is in view, so each pixel's value
        // is P(u + k v < e): e the pixel centre's distance inside the edge, u the unit box's
        // projection on the edge normal (two uniforms of widths |n_x|, |n_y|), v the disk's
        // (density 2/pi sqrt(1 - v^2)); by nested midpoint sums of continuous integrands.
        let s = convergence_scene("defocus_edge.toml");
        let m = model::DefocusQuad::of(&s).unwrap();
        let exact = m.exact(48);
        // The right edge: the corners' x are largest there (corners 1 and 2).
        let (a, b) = (m.corners[1], m.corners[2]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = [(b[1] - a[1]) / len, -(b[0] - a[0]) / len];
        let n = if n[0] > 0.0 { n } else { [-n[0], -n[1]] }; // outward: to the right
        let cdf_u = |z: f64| {
            let q = 200;
            (0..q)
                .map(|i| {
                    let x = ((i as f64 + 0.5) / q as f64 - 0.5) * n[0].abs();
                    ((z - x) / n[1].abs() + 0.5).clamp(0.0, 1.0)
                })
                .sum::<f64>()
                / q as f64
        };
        let mut worst: f64 = 0.0;
        for y in (0..90).step_by(7) {
            for x in 0..160 {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let e = -((c[0] - a[0]) * n[0] + (c[1] - a[1]) * n[1]);
                let q = 200;
                let want: f64 = (0..q)
                    .map(|i| {
                        let th = ((i as f64 + 0.5) / q as f64 - 0.5) * std::f64::consts::PI;
                        cdf_u(e - m.k.abs() * th.sin()) * 2.0 * th.cos().powi(2) / q as f64
                    })
                    .sum();
                // (Columns 0 to 3 see the quad's left edge too.)
                if x >= 4 {
                    worst = worst.max((exact[y * 160 + x] - want).abs());
                }
            }
        }
        assert!(worst < 2e-3, "worst {worst}");
    }

    #[test]
    fn blur_radius_follows_the_thin_lens() {
        let s = scene(
            "[output]\nheight = 100\n[camera]\naperture = 0.1\nfocus_distance = 5\nfov_y = 90\n",
        );
        assert_eq!(blur_radius_px(&s, 5.0), 0.0);
        // z = 10: lens radius 0.1 * 5/5 = 0.1 units at z = 10 where one unit spans 100/20 = 5 px.
        let r = blur_radius_px(&s, 10.0);
        assert!((r - 0.5).abs() < 1e-6, "{r}");
    }
}
