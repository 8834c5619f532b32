//! The convergence scenes (scenes/defocus_edge.toml, scenes/defocus_corners.toml,
//! scenes/motion_edge.toml) render validation-clean with `pattern = "sobol"`, and show the
//! analytic edge profiles they are built for: the moving edge a linear ramp over its travel,
//! the defocused edge the coverage of a uniform disk of the thin lens's circle of confusion,
//! centred on the focused edge; the defocused quad renders what the f64 model of its samples
//! (`accum::model`) gives, so the error `bench --convergence` measures there is the points'.

use crate::common;
use common::*;

/// Pixels per world unit on the plane z = 0 for these scenes' camera (z = 4, fov_y 40, 90 rows).
fn px_per_unit() -> f64 {
    90.0 / (2.0 * 4.0 * 20f64.to_radians().tan())
}

/// The quad's right edge at world y = 0 (object x = 1, scaled 1.6, turned 8 degrees about z,
/// moved by -1.4): x = 1.6 / cos 8 - 1.4.
fn edge_x() -> f64 {
    1.6 / 8f64.to_radians().cos() - 1.4
}

fn row(img: &specula::image_io::Rgba32f, y: u32) -> Vec<f64> {
    (0..img.width)
        .map(|x| img.pixels[(y * img.width + x) as usize][0] as f64)
        .collect()
}

#[test]
fn motion_edge_smears_into_a_linear_ramp() {
    let scene = specula::scene::load(&manifest().join("scenes/motion_edge.toml")).unwrap();
    assert_eq!(scene.output.pattern.as_str(), "sobol");
    let img = render(&scene);
    // Row 45 straddles y = 0 (its centre is 1/60 unit below: the tilt moves the edge 0.002 px).
    let r = row(&img, 45);
    let x0 = 80.0 + edge_x() * px_per_unit();
    let x1 = x0 + 0.5 * px_per_unit();
    // A pixel centre at c is covered while the edge is right of it: for x0 < c < x1 that is
    // the fraction (x1 - c) / (x1 - x0) of the shutter (box-filtered: linear away from the ends).
    let mut checked = 0;
    for (x, v) in r.iter().enumerate() {
        let c = x as f64 + 0.5;
        if c > x0 + 1.0 && c < x1 - 1.0 {
            let want = (x1 - c) / (x1 - x0);
            // (64 samples: within 0.04 of the exact ramp.)
            assert!((v - want).abs() < 0.04, "column {x}: {v} vs {want}");
            checked += 1;
        } else if c > 10.0 && c < x0 - 1.0 {
            // (The quad's left edge enters the image at the left: columns 0 to 3.)
            assert!((v - 1.0).abs() < 1e-4, "column {x}: {v}");
        } else if c > x1 + 1.0 {
            assert!(v.abs() < 1e-4, "column {x}: {v}");
        }
    }
    assert!(checked >= 12, "{checked}");
}

#[test]
fn defocus_edge_blurs_as_the_thin_lens_disk() {
    let scene = specula::scene::load(&manifest().join("scenes/defocus_edge.toml")).unwrap();
    assert_eq!(scene.output.pattern.as_str(), "sobol");
    let img = render(&scene);
    let r = row(&img, 45);
    // The circle of confusion's radius in pixels: aperture * (1/z - 1/focus) * focal length in
    // pixels (90 / (2 tan 20) per radian of the image plane at distance 1).
    let f = 90.0 / (2.0 * 20f64.to_radians().tan());
    let radius = 0.25 * (1.0 / 4.0 - 1.0 / 20.0) * f;
    let x0 = 80.0 + edge_x() * px_per_unit();
    // Coverage at offset u from the edge: the area of a uniform disk of radius R left of u,
    // averaged over the box pixel (the sub-pixel jitter), by quadrature.
    let disk = |u: f64| {
        let q = 200;
        (0..q)
            .map(|i| {
                let px = (i as f64 + 0.5) / q as f64 - 0.5;
                let t = ((u - px) / radius).clamp(-1.0, 1.0);
                0.5 + (t * (1.0 - t * t).sqrt() + t.asin()) / std::f64::consts::PI
            })
            .sum::<f64>()
            / q as f64
    };
    // 64 samples: sobol's worst error over this family of edges is about 0.05 (a CPU model of
    // the same integral gives 0.036 to 0.048 over three seeds; halton 0.05 to 0.06).
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for (x, v) in r.iter().enumerate() {
        let c = x as f64 + 0.5;
        let want = disk(x0 - c);
        if (c - x0).abs() < radius + 2.0 {
            worst = worst.max((v - want).abs());
            assert!((v - want).abs() < 0.06, "column {x}: {v} vs {want}");
            checked += 1;
        }
    }
    println!("defocused edge: worst |coverage - analytic| {worst:.4} over {checked} columns");
    assert!(checked >= 12, "{checked}");
}

#[test]
fn defocus_corners_renders_what_the_f64_model_of_its_samples_gives() {
    use specula::accum::model::{display_rmse, DefocusQuad};
    let mut scene = specula::scene::load(&manifest().join("scenes/defocus_corners.toml")).unwrap();
    assert_eq!(scene.output.pattern.as_str(), "sobol");
    let m = DefocusQuad::of(&scene).expect("one quad facing the camera");
    let exact = m.exact(32);
    for (pattern, seed) in [("sobol", 0), ("fibonacci", 2)] {
        scene.output.pattern = specula::scene::SamplePattern::from_name(pattern).unwrap();
        scene.output.seed = seed;
        let img = render(&scene);
        let gpu: Vec<f64> = img.pixels.iter().map(|p| p[0] as f64).collect();
        let model = m.scene_estimate(&scene);
        // Pixel for pixel the same coverage, but where a sample falls within float rounding of
        // an edge (one sample is 1/64) and the RGBA16F output's rounding.
        let off = gpu
            .iter()
            .zip(&model)
            .filter(|(g, c)| (*g - *c).abs() > 1e-3)
            .count();
        let worst = gpu
            .iter()
            .zip(&model)
            .map(|(g, c)| (g - c).abs())
            .fold(0.0, f64::max);
        let (e_gpu, e_model) = (display_rmse(&gpu, &exact), display_rmse(&model, &exact));
        println!(
            "{pattern}: {off} of {} pixels off the model by > 1e-3 (worst {worst:.4}); RMSE against the converged image: GPU {e_gpu:.5}, model {e_model:.5}",
            gpu.len()
        );
        assert!(off < gpu.len() / 200, "{pattern}: {off} pixels differ");
        assert!(worst <= 2.0 / 64.0 + 1e-3, "{pattern}: worst {worst}");
        assert!(
            (e_gpu / e_model - 1.0).abs() < 0.03,
            "{pattern}: GPU {e_gpu} model {e_model}"
        );
    }
}
