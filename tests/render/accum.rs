//! The accumulation buffer: plans, the glAccum operations against the CPU, the identities of
//! hard case 14, depth of field against the thin-lens formula, motion blur coverage.

use crate::common;
use ash::vk;
use common::*;
use specula::accum::reference;
use specula::passes::accumulate::{run_ops, OpStep, ACCUM_FORMAT};

fn plan_of(scene: &specula::scene::Scene) -> (specula::frame::FrameLayout, specula::graph::Plan) {
    let assets = specula::assets::load(scene).unwrap();
    let layout = specula::frame::describe(scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    (layout, plan)
}

fn pass_names(l: &specula::frame::FrameLayout, p: &specula::graph::Plan) -> Vec<String> {
    p.order
        .iter()
        .map(|id| l.desc.pass(*id).name.clone())
        .collect()
}

fn image_names(l: &specula::frame::FrameLayout) -> Vec<String> {
    l.desc.images.iter().map(|i| i.name.clone()).collect()
}

#[test]
fn one_sample_pinhole_static_is_exactly_the_plain_plan() {
    let plain = simple_scene();
    let (l0, p0) = plan_of(&plain);
    assert!(l0.accum.is_none());
    // The same scene with samples but nothing to vary, or one sample with a lens and motion.
    for extra in [
        "[output]\nsamples = 16\nantialias = false\n",
        "[output]\nsamples = 1\n[camera]\naperture = 0.3\n",
    ] {
        let mut s = scene_from_str(extra);
        let mut base = plain.clone();
        base.output.samples = s.output.samples;
        base.output.antialias = s.output.antialias;
        base.camera.aperture = s.camera.aperture;
        s = base;
        let (l, p) = plan_of(&s);
        assert!(l.accum.is_none(), "{extra}");
        assert_eq!(pass_names(&l, &p), pass_names(&l0, &p0), "{extra}");
        assert_eq!(image_names(&l), image_names(&l0), "{extra}");
        assert_eq!(p.barrier_count(), p0.barrier_count());
    }
}

#[test]
fn accumulating_plan_repeats_only_the_per_sample_passes() {
    let mut s = simple_scene();
    s.output.samples = 4;
    let (l, p) = plan_of(&s);
    let names = pass_names(&l, &p);
    assert!(image_names(&l).contains(&"accumulation".to_string()));
    let accum = l.desc.image(l.accum.unwrap());
    assert_eq!(accum.format, vk::Format::R32G32B32A32_SFLOAT);
    // Uploads and mips once, before the sample loop; then one pass per sample: the floor,
    // ball and cube have a painter's order (src/visibility.rs), so no depth pre-pass
    // (tests/painter_order.rs has scenes that keep it).
    assert_eq!(names.iter().filter(|n| n.starts_with("upload")).count(), 2);
    assert_eq!(names.iter().filter(|n| n.starts_with("mip")).count(), 9);
    let first_sample = names.iter().position(|n| n == "accumulate 0").unwrap();
    assert!(names[..first_sample]
        .iter()
        .all(|n| n.starts_with("upload") || n.starts_with("mip")));
    let tail: Vec<&str> = names[first_sample..].iter().map(|s| s.as_str()).collect();
    assert_eq!(
        tail,
        [
            "accumulate 0",
            "accumulate 1",
            "accumulate 2",
            "accumulate 3",
            "resolve",
            "output color"
        ]
    );
}

fn texels_f32(px: &[[f32; 4]]) -> Vec<u8> {
    px.iter()
        .flat_map(|p| p.iter().flat_map(|v| v.to_le_bytes()))
        .collect()
}

fn f64px(px: &[[f32; 4]]) -> Vec<[f64; 4]> {
    px.iter().map(|p| p.map(|v| v as f64)).collect()
}

fn max_err(a: &specula::image_io::Rgba32f, b: &[[f64; 4]]) -> f64 {
    a.pixels
        .iter()
        .zip(b)
        .flat_map(|(x, y)| (0..4).map(move |c| (x[c] as f64 - y[c]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn glaccum_operations_match_the_cpu() {
    let gpu = gpu();
    let (w, h) = (8u32, 4u32);
    let n = (w * h) as usize;
    let a: Vec<[f32; 4]> = (0..n)
        .map(|i| [i as f32 / 31.0, 0.25, 1.0 - i as f32 / 40.0, 0.5])
        .collect();
    let b: Vec<[f32; 4]> = (0..n)
        .map(|i| [0.1, (i % 7) as f32 * 0.3, 2.5, 1.0])
        .collect();
    let sources = [
        (ACCUM_FORMAT, texels_f32(&a)),
        (ACCUM_FORMAT, texels_f32(&b)),
    ];
    let steps = [
        OpStep::Load {
            source: 0,
            scale: 0.5,
        },
        OpStep::Accumulate {
            source: 1,
            scale: 0.75,
        },
        OpStep::Multiply { scale: 1.5 },
        OpStep::Add {
            value: [0.125, -0.25, 0.5, 0.0],
        },
        OpStep::Accumulate {
            source: 0,
            scale: -2.0,
        },
    ];
    let got = run_ops(&gpu, w, h, ACCUM_FORMAT, &sources, &steps, 0.25).unwrap();
    let mut acc = vec![[0.0f64; 4]; n];
    let (fa, fb) = (f64px(&a), f64px(&b));
    reference::load(&mut acc, &fa, 0.5);
    reference::accumulate(&mut acc, &fb, 0.75);
    reference::multiply(&mut acc, 1.5);
    reference::add(&mut acc, [0.125, -0.25, 0.5, 0.0]);
    reference::accumulate(&mut acc, &fa, -2.0);
    let want = reference::ret(&acc, 0.25);
    let e = max_err(&got, &want);
    assert!(e < 1e-6, "max error {e}");
    // Each operation alone, too.
    for (step, f) in [
        (
            OpStep::Accumulate {
                source: 0,
                scale: 3.0,
            },
            Box::new(|acc: &mut Vec<[f64; 4]>| reference::accumulate(acc, &fa, 3.0))
                as Box<dyn Fn(&mut Vec<[f64; 4]>)>,
        ),
        (
            OpStep::Load {
                source: 1,
                scale: -1.0,
            },
            Box::new(|acc: &mut Vec<[f64; 4]>| reference::load(acc, &fb, -1.0)),
        ),
        (
            OpStep::Add {
                value: [1.0, 2.0, 3.0, 4.0],
            },
            Box::new(|acc: &mut Vec<[f64; 4]>| reference::add(acc, [1.0, 2.0, 3.0, 4.0])),
        ),
    ] {
        let got = run_ops(
            &gpu,
            w,
            h,
            ACCUM_FORMAT,
            &sources,
            &[
                OpStep::Load {
                    source: 1,
                    scale: 1.0,
                },
                step,
                OpStep::Multiply { scale: 0.5 },
            ],
            2.0,
        )
        .unwrap();
        let mut acc = fb.clone();
        f(&mut acc);
        reference::multiply(&mut acc, 0.5);
        let want = reference::ret(&acc, 2.0);
        let e = max_err(&got, &want);
        assert!(e < 1e-6, "{step:?}: max error {e}");
    }
    assert_clean(&gpu);
}

#[test]
fn eight_bit_accumulation_loses_the_signal_and_float_does_not() {
    // Hard case 15: 7/255 added 16 times at weight 1/16.
    let gpu = gpu();
    let (w, h) = (4u32, 4u32);
    let src: Vec<u8> = (0..w * h).flat_map(|_| [7u8, 7, 7, 255]).collect();
    let steps: Vec<OpStep> = (0..16)
        .map(|_| OpStep::Accumulate {
            source: 0,
            scale: 1.0 / 16.0,
        })
        .collect();
    let sources = [(vk::Format::R8G8B8A8_UNORM, src)];
    let float = run_ops(&gpu, w, h, ACCUM_FORMAT, &sources, &steps, 1.0).unwrap();
    let eight = run_ops(
        &gpu,
        w,
        h,
        vk::Format::R8G8B8A8_UNORM,
        &sources,
        &steps,
        1.0,
    )
    .unwrap();
    // The CPU model of an 8-bit accumulator: each add rounds to a multiple of 1/255.
    let mut acc8 = 0.0f64;
    for _ in 0..16 {
        acc8 = ((acc8 + 7.0 / 255.0 / 16.0) * 255.0).round() / 255.0;
    }
    assert_eq!(acc8, 0.0);
    for p in &eight.pixels {
        assert_eq!(p[0], 0.0, "8-bit accumulation kept {}", p[0]);
    }
    for p in &float.pixels {
        assert!(
            (p[0] as f64 - 7.0 / 255.0).abs() < 1e-6,
            "float gave {}",
            p[0]
        );
        assert!((p[3] - 1.0).abs() < 1e-6);
    }
    assert_clean(&gpu);
}

const SMALL: &str = r#"
[output]
width = 96
height = 64
background = [0.1, 0.2, 0.3]
pattern = "halton"

[camera]
position = [0, 1, 4]
look_at = [0, 0.3, 0]

[[lights]]
kind = "directional"
direction = [-0.3, -1, -0.4]

[[materials]]
name = "m"
color = [0.8, 0.3, 0.2]

[[objects]]
mesh = "sphere"
material = "m"
translate = [0.4, 0.3, 0]
scale = [0.6, 0.6, 0.6]

[[objects]]
mesh = "cube"
translate = [-0.8, 0.3, -0.5]
scale = [0.5, 0.5, 0.5]
"#;

fn bits(img: &specula::image_io::Rgba32f) -> Vec<u32> {
    img.pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect()
}

#[test]
fn hard_case_14_identities_are_bit_exact() {
    let base = scene_from_str(SMALL);
    // Aperture 0 with antialiasing over 8 samples: the same image as a pinhole's.
    let mut aa = base.clone();
    aa.output.samples = 8;
    let mut aa_lens0 = aa.clone();
    aa_lens0.camera.aperture = 0.0;
    aa_lens0.camera.focus_distance = 2.0;
    let a = render(&aa);
    let b = render(&aa_lens0);
    assert_eq!(bits(&a), bits(&b), "aperture 0 differs from the pinhole");

    // Zero motion: the same as static, over the same samples.
    let mut moving0 = aa.clone();
    moving0.objects[0].motion = Some(specula::scene::Motion {
        translate: [0.0; 3],
        rotate: [0.0; 3],
    });
    assert_eq!(bits(&render(&moving0)), bits(&a), "zero motion differs");

    // samples = N with nothing jittered equals samples = 1.
    let mut one = base.clone();
    one.output.antialias = false;
    let mut many = one.clone();
    many.output.samples = 16;
    assert_eq!(bits(&render(&many)), bits(&render(&one)));

    // And the accumulated image does differ from the single sample (the test can fail).
    assert_ne!(bits(&a), bits(&render(&base)));
}

#[test]
fn antialiased_samples_average_the_single_sample_image_where_it_is_flat() {
    // Interior pixels of a flat, unlit quad are the same in every sample: the accumulated
    // mean equals the single-sample value to f32 precision (the one division is exact enough).
    let s = r#"
[output]
width = 64
height = 64
samples = 12
pattern = "r2"
[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
[[materials]]
name = "flat"
color = [0.3, 0.6, 0.9]
shading = "unlit"
[[objects]]
mesh = "quad"
material = "flat"
scale = [4, 4, 4]
"#;
    let many = render(&scene_from_str(s));
    let mut one = scene_from_str(s);
    one.output.samples = 1;
    let one = render(&one);
    let c = (32 * 64 + 32) as usize;
    for k in 0..3 {
        assert!((many.pixels[c][k] - one.pixels[c][k]).abs() < 2e-3);
    }
}

/// Intensity-weighted radius of the spread of a bright dot: the radius at which the
/// cumulative energy around its centroid reaches `frac`.
fn spread(img: &specula::image_io::Rgba32f) -> (f64, f64, f64) {
    let (w, h) = (img.width as usize, img.height as usize);
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for y in 0..h {
        for x in 0..w {
            let v = img.pixels[y * w + x][0] as f64;
            sx += v * (x as f64 + 0.5);
            sy += v * (y as f64 + 0.5);
            sw += v;
        }
    }
    let (cx, cy) = (sx / sw, sy / sw);
    // The disc of confusion of radius R, uniformly lit: mean squared radius = R^2 / 2.
    let mut m2 = 0.0;
    for y in 0..h {
        for x in 0..w {
            let v = img.pixels[y * w + x][0] as f64;
            let d2 = (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2);
            m2 += v * d2;
        }
    }
    (cx, cy, (2.0 * m2 / sw).sqrt())
}

#[test]
fn thin_lens_keeps_the_focal_plane_sharp_and_blurs_by_the_formula() {
    // A small bright square at depth z seen on black, lens radius a, focus f.
    let mk = |z: f32, samples: u32| {
        let s = format!(
            r#"
[output]
width = 96
height = 96
samples = {samples}
antialias = false
pattern = "stratified"
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov_y = 40
aperture = 0.3
focus_distance = 4
[[materials]]
name = "w"
color = [1, 1, 1]
shading = "unlit"
[[objects]]
mesh = "quad"
material = "w"
translate = [0, 0, {t}]
scale = [{sc}, {sc}, 1]
"#,
            t = -z,
            sc = 0.02 * z / 4.0
        );
        scene_from_str(&s)
    };
    // Point size: a quad of side 2 * 0.02 z/4 covers ~1.4 px at any depth.
    for (z, expect_blur) in [(4.0f32, false), (8.0, true), (2.5, true)] {
        let sharp = render(&mk(z, 1));
        let blurred = render(&mk(z, 256));
        let (_, _, r0) = spread(&sharp);
        let (_, _, r) = spread(&blurred);
        let formula = specula::accum::blur_radius_px(&mk(z, 256), z as f64);
        // Spread adds in quadrature with the dot's own size.
        let measured = (r * r - r0 * r0).max(0.0).sqrt();
        eprintln!(
            "z {z}: spread {r:.3} px (dot {r0:.3}), blur {measured:.3}, thin lens {formula:.3}"
        );
        if expect_blur {
            assert!(formula > 3.0);
            assert!(
                (measured - formula).abs() < 0.12 * formula,
                "z {z}: blur {measured:.3} px vs thin lens {formula:.3} px"
            );
        } else {
            assert_eq!(formula, 0.0);
            assert!(measured < 0.3, "in focus but spread by {measured:.3} px");
        }
    }
}

#[test]
fn moving_quad_covers_the_pixels_it_sweeps() {
    // Unlit white quad moving along +x over the shutter, orthogonal view at z = 0 plane.
    let s = r#"
[output]
width = 128
height = 32
samples = 64
antialias = false
pattern = "stratified"
[camera]
position = [0, 0, 10]
look_at = [0, 0, 0]
fov_y = 20
shutter = [0, 1]
[[materials]]
name = "w"
color = [1, 1, 1]
shading = "unlit"
[[objects]]
mesh = "quad"
material = "w"
translate = [-1.0, 0, 0]
scale = [0.2, 0.2, 1]
motion = { translate = [2.0, 0, 0] }
"#;
    let scene = scene_from_str(s);
    let img = render(&scene);
    // World x -> pixel column: the image spans 2 * 10 tan(10 deg) * 4 world units across.
    let half_w = 10.0 * (10f64).to_radians().tan() * 128.0 / 32.0;
    let col = |x: f64| (x / half_w * 0.5 + 0.5) * 128.0;
    let row = 16usize;
    let v = |c: usize| img.pixels[row * 128 + c][0];
    // The quad (half side 0.2 with scale 0.2 of the unit quad) sweeps x in [-1.2, 1.2]:
    // inside the swept band (away from its ends) each pixel is covered for 0.4 / 2 of the time.
    let (a, b) = (col(-1.2 + 0.45), col(1.2 - 0.45));
    for c in a.ceil() as usize..b.floor() as usize {
        assert!(
            (v(c) - 0.2).abs() < 0.05,
            "column {c}: coverage {} (expected 0.2)",
            v(c)
        );
    }
    // Outside the sweep nothing.
    for c in 0..(col(-1.2) - 1.0).floor() as usize {
        assert_eq!(v(c), 0.0, "column {c}");
    }
    for c in (col(1.2) + 1.0).ceil() as usize..128 {
        assert_eq!(v(c), 0.0, "column {c}");
    }
}

#[test]
fn bench_convergence_writes_rows_and_a_plot() {
    let dir = out_dir("accum-convergence");
    let json = dir.join("conv.json");
    let (code, out, err) = specula(
        &[
            "bench",
            "scenes/simple.toml",
            "--convergence",
            "--max-samples",
            "4",
            "--width",
            "32",
            "--height",
            "18",
            "--validate",
            "--json",
            path_str(&json),
        ],
        &[],
    );
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6 * 3); // 6 patterns x N = 1, 2, 4
    for r in rows {
        for k in ["samples", "pattern", "gpu_ms", "rmse", "psnr", "flip"] {
            assert!(!r[k].is_null(), "{k} missing in {r}");
        }
    }
    assert_eq!(v["reference_samples"], 64);
    let svg = std::fs::read_to_string(json.with_extension("svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{svg}");
    // A point per row in each of the two panels, and each pattern's fitted slope in the legend.
    assert_eq!(svg.matches("<circle").count(), 2 * rows.len());
    for f in v["fits"].as_array().unwrap() {
        let want = format!(
            "{}: slope {:+.2}",
            f["pattern"].as_str().unwrap(),
            f["slope"].as_f64().unwrap()
        );
        assert!(svg.contains(&want), "{want} missing");
    }
    // A bad maximum is the user's to fix: exit 2, one line.
    let (code, _, err) = specula(
        &[
            "bench",
            "scenes/simple.toml",
            "--convergence",
            "--max-samples",
            "3",
        ],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn chunked_submission_gives_the_same_bits_and_reports_progress() {
    // The progress bar's path: the plan submitted a few passes at a time must produce the
    // very same image (the plan's barriers order work across submissions) and count every pass.
    let s = scene_from_str(
        r#"
[output]
width = 48
height = 32
color = "rgba32f"
samples = 9
pattern = "halton"
[camera]
position = [0, 0.5, 3]
look_at = [0, 0, 0]
aperture = 0.05
focus_distance = 3.0
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.4]
[[objects]]
mesh = "sphere"
[[objects]]
mesh = "plane"
translate = [0, -1, 0]
scale = 4
"#,
    );
    let gpu = gpu();
    let r = specula::render::Renderer::new(&gpu, &s).unwrap();
    r.run().unwrap();
    let whole = r.read_output().unwrap();
    let mut calls = Vec::new();
    r.run_with_progress(3, &mut |done, total| calls.push((done, total)))
        .unwrap();
    let chunked = r.read_output().unwrap();
    drop(r);
    assert_clean(&gpu);
    assert_eq!(bits(&whole), bits(&chunked));
    let total = calls.last().unwrap().1;
    assert_eq!(calls.last().unwrap().0, total);
    assert_eq!(calls.len(), total.div_ceil(3));
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0));
}

#[test]
fn add_passes_without_blending_give_the_blended_sum() {
    // The path for devices that cannot blend into RGBA32F, forced here: each sample into its
    // own image, summed by add passes into two images in turn. Same fp32 adds in the same
    // order as the blend unit, so the same bits.
    let s = scene_from_str(
        r#"
[output]
width = 48
height = 32
color = "rgba32f"
samples = 5
pattern = "r2"
[camera]
position = [0, 0.5, 3]
look_at = [0, 0, 0]
aperture = 0.08
focus_distance = 3.0
[environment]
color = [0.2, 0.3, 0.6]
show = true
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.4]
[[objects]]
mesh = "sphere"
motion = { translate = [0.3, 0.0, 0.0] }
"#,
    );
    let gpu = gpu();
    let assets = specula::assets::load(&s).unwrap();
    let blended = {
        let r = specula::render::Renderer::with_assets(&gpu, &s, &assets).unwrap();
        assert!(!pass_names(&r.layout, r.plan())
            .iter()
            .any(|n| n.contains("add")));
        r.run().unwrap();
        r.read_output().unwrap()
    };
    let options = specula::features::RenderOptions {
        force_accum_pingpong: true,
        ..Default::default()
    };
    let r = specula::render::Renderer::with_options(&gpu, &s, &assets, options).unwrap();
    let names = pass_names(&r.layout, r.plan());
    assert_eq!(
        names
            .iter()
            .filter(|n| n.starts_with("accumulate add"))
            .count(),
        5
    );
    assert!(image_names(&r.layout).contains(&"accumulation 2".to_string()));
    r.run().unwrap();
    let summed = r.read_output().unwrap();
    drop(r);
    assert_clean(&gpu);
    let diff = summed
        .pixels
        .iter()
        .zip(&blended.pixels)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0f32, f32::max);
    assert!(diff <= 1e-6, "max difference {diff}");
}
