//! The accumulation buffer's other uses (issue 16, item 4): `[filter]` against a CPU
//! convolution in f32 (bit-exact), `[[composite]]` against the same weights applied on the CPU
//! to the separate renders, and the precision study (8-bit against RGBA32F, f64 reference).

use crate::common;
use common::*;
use specula::scene::image_filter::{convolve_f32, ImageFilter};
use specula::scene::{ColorFormat, Scene};

/// scenes/simple.toml at a small size in RGBA32F, its TOML text with `extra` appended and
/// `sets` applied.
fn simple_sets(extra: &str, sets: &[&str]) -> Scene {
    let text = std::fs::read_to_string(manifest().join("scenes/simple.toml")).unwrap();
    let text = format!("{text}\n{extra}\n");
    let sets: Vec<String> = [
        "output.width=96",
        "output.height=64",
        "output.color=\"rgba32f\"",
    ]
    .iter()
    .chain(sets)
    .map(|s| s.to_string())
    .collect();
    specula::scene::parse_with_overrides(&text, &manifest().join("scenes/simple.toml"), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn simple_with(extra: &str) -> Scene {
    simple_sets(extra, &[])
}

#[test]
fn filter_is_bit_exact_against_the_cpu_convolution() {
    let plain = simple_with("");
    assert_eq!(plain.output.color, ColorFormat::Rgba32f);
    let src = render(&plain);
    // A 7x7 kernel of uneven weights (some zero, some negative), beside the named ones.
    let weights: Vec<String> = (0..49)
        .map(|i| {
            let w = ((i * 37 % 23) as f32 - 9.0) / 61.0;
            if i % 5 == 3 {
                "0.0".into()
            } else {
                format!("{w}")
            }
        })
        .collect();
    let custom = format!("[filter]\nsize = 7\nweights = [{}]\n", weights.join(", "));
    for extra in [
        "[filter]\nkernel = \"blur3\"\n".to_string(),
        "[filter]\nkernel = \"gauss5\"\n".to_string(),
        "[filter]\nkernel = \"sharpen\"\n".to_string(),
        "[filter]\nkernel = \"edge\"\n".to_string(),
        custom,
    ] {
        let scene = simple_with(&extra);
        let filter: &ImageFilter = scene.filter.as_ref().unwrap();
        let got = render(&scene);
        let want = convolve_f32(filter, src.width, src.height, &src.pixels);
        let differ = got
            .pixels
            .iter()
            .zip(&want)
            .filter(|(g, w)| (0..4).any(|c| g[c].to_bits() != w[c].to_bits()))
            .count();
        assert_eq!(
            differ, 0,
            "{extra}: pixels that differ from the CPU convolution"
        );
        // And it did something: the filtered image is not the source.
        assert!(got.pixels != src.pixels, "{extra}");
    }
}

/// A background of `bg` with a black unlit quad over the middle, in `color`, filtered by
/// `filter` (a `[filter]` section).
fn filtered_block(color: &str, bg: f32, filter: &str) -> (Scene, Scene) {
    let text = |f: &str| {
        format!(
            r#"
[output]
width = 32
height = 24
color = "{color}"
background = [{bg:e}, {bg:e}, {bg:e}]
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
[[materials]]
name = "black"
shading = "unlit"
color = [0.0, 0.0, 0.0]
[[objects]]
mesh = "quad"
material = "black"
scale = 0.5
{f}
"#
        )
    };
    (scene_from_str(&text("")), scene_from_str(&text(filter)))
}

/// Hard case: a kernel with negative weights over values near f32's largest. The taps of
/// [-5 at the left, 5 at the centre] over a background of 1e38 are +5e38 and -5e38: +Inf and
/// -Inf in f32, whose sum is NaN. The taps read the image clamped to +-bound (f32::MAX over
/// twice the weights' absolute sum), so every pixel is finite, the flat background filters to
/// 0 as it should, and the GPU still matches the CPU convolution bit for bit.
#[test]
fn filter_of_huge_values_never_meets_inf_minus_inf() {
    let (plain, filtered) = filtered_block(
        "rgba32f",
        1e38,
        "[filter]\nsize = 3\nweights = [0, 0, 0, -5, 5, 0, 0, 0, 0]\n",
    );
    let src = render(&plain);
    assert!(
        src.pixels.iter().any(|p| p[0] == 1e38),
        "the background is 1e38"
    );
    let got = render(&filtered);
    assert!(
        got.pixels.iter().flatten().all(|v| v.is_finite()),
        "a non-finite pixel"
    );
    // Far from the quad the background is flat: -5 b + 5 b = 0 exactly.
    assert_eq!(got.pixels[0][0], 0.0);
    let want = convolve_f32(
        filtered.filter.as_ref().unwrap(),
        src.width,
        src.height,
        &src.pixels,
    );
    let differ = got
        .pixels
        .iter()
        .zip(&want)
        .filter(|(g, w)| (0..4).any(|c| g[c].to_bits() != w[c].to_bits()))
        .count();
    assert_eq!(differ, 0, "pixels that differ from the CPU convolution");
}

/// Hard case: a sharpen over a half-float image at its top (a background of 60000, as an HDR
/// sun stored at 65504 is): next to the black quad the sum is 5 x 60000 - 3 x 60000 = 120000,
/// past half's largest finite value. Vulkan lets a conversion to a 16-bit float attachment
/// round that to Inf; lavapipe saturates it, so on lavapipe this holds without the resolve's
/// clamp too (tried): the clamp to the output's range makes it hold on every driver, and this
/// checks that it leaves the flat background at 60000 and saturates at exactly 65504.
#[test]
fn sharpened_half_float_image_saturates_instead_of_inf() {
    let (_, filtered) = filtered_block("rgba16f", 60000.0, "[filter]\nkernel = \"sharpen\"\n");
    let got = render(&filtered);
    assert!(
        got.pixels.iter().flatten().all(|v| v.is_finite()),
        "a non-finite pixel"
    );
    assert_eq!(got.pixels[0][0], 60000.0, "the flat background");
    let top = got.pixels.iter().filter(|p| p[0] == 65504.0).count();
    assert!(top > 8, "{top} pixels saturate at 65504 around the quad");
}

/// `specula graph` of a `[[composite]]` scene shows the frame `render` runs for it: the
/// renders uploaded, the glAccum steps and RETURN, with no shading of its own (each render is
/// a frame of its own, made once before; the table names them).
#[test]
fn graph_of_a_composite_scene_is_its_combining_frame() {
    let scene = manifest().join("scenes/composite.toml");
    let (code, json, err) = specula(&["graph", path_str(&scene), "--json"], &[]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let passes: Vec<(&str, &str, bool)> = v["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["name"].as_str().unwrap(),
                p["kind"].as_str().unwrap(),
                p["culled"].as_bool().unwrap(),
            )
        })
        .collect();
    let live: Vec<&str> = passes.iter().filter(|p| !p.2).map(|p| p.0).collect();
    assert_eq!(
        live,
        [
            "upload render 0",
            "upload render 1",
            "upload render 2",
            "accum load",
            "accum",
            "accum",
            "resolve",
            "output color"
        ],
        "{passes:?}"
    );
    // The first step LOADs, so the clear is culled: nothing reads what it writes.
    assert!(
        passes.contains(&("accum clear", "accumulate", true)),
        "{passes:?}"
    );
    let (code, table, err) = specula(&["graph", path_str(&scene)], &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        table
            .lines()
            .filter(|l| l.trim_start().starts_with("render "))
            .count(),
        3,
        "{table}"
    );
}

#[test]
fn filter_is_a_pass_of_its_own_in_the_graph() {
    let scene = simple_with("[filter]\nkernel = \"gauss5\"\n");
    let assets = specula::assets::load(&scene).unwrap();
    let layout = specula::frame::describe(&scene, &assets);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    specula::graph::check_hazards(&layout.desc, &plan).unwrap();
    let names: Vec<String> = plan
        .order
        .iter()
        .map(|id| layout.desc.pass(*id).name.clone())
        .collect();
    let at = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .unwrap_or_else(|| panic!("{n} in {names:?}"))
    };
    assert!(at("shade") < at("filter 25 taps"));
    assert!(at("filter 25 taps") < at("resolve"));
    assert_eq!(layout.desc.image(layout.color).name, "filtered");
}

#[test]
fn composite_matches_the_weights_applied_on_the_cpu() {
    let key = "lights[1].intensity=0";
    let fill = "lights[0].intensity=0";
    let a = render(&simple_sets("", &[key]));
    let b = render(&simple_sets("", &[fill]));
    // LOAD 0.3 A, ACCUM 0.7 B, RETURN 1; then MULT 0.5, ADD 0.1 (red), RETURN 2.
    let s1 = simple_with(&format!(
        "[[composite]]\nop = \"load\"\nweight = 0.3\nset = [\"{key}\"]\n\
         [[composite]]\nop = \"accum\"\nweight = 0.7\nset = [\"{fill}\"]\n"
    ));
    let s2 = simple_with(&format!(
        "[[composite]]\nop = \"load\"\nweight = 0.3\nset = [\"{key}\"]\n\
         [[composite]]\nop = \"accum\"\nweight = 0.7\nset = [\"{fill}\"]\n\
         [[composite]]\nop = \"mult\"\nweight = 0.5\n\
         [[composite]]\nop = \"add\"\nvalue = [0.1, 0.0, 0.0, 0.0]\n\
         [[composite]]\nop = \"return\"\nweight = 2.0\n"
    ));
    let got1 = render(&s1);
    let got2 = render(&s2);
    let mut worst = (0f64, 0f64);
    for i in 0..a.pixels.len() {
        for c in 0..4 {
            let (pa, pb) = (a.pixels[i][c] as f64, b.pixels[i][c] as f64);
            let w1 = 0.3 * pa + 0.7 * pb;
            let w2 = 2.0 * (0.5 * w1 + if c == 0 { 0.1 } else { 0.0 });
            worst.0 = worst.0.max((got1.pixels[i][c] as f64 - w1).abs());
            worst.1 = worst.1.max((got2.pixels[i][c] as f64 - w2).abs());
        }
    }
    // f32 arithmetic on the GPU against f64 here: a few ulps of values near 1.
    assert!(
        worst.0 < 1e-6 && worst.1 < 1e-6,
        "largest differences {worst:?}"
    );
    // The two renders differ (the composite is not one of them).
    assert!(a.pixels != b.pixels);
}

#[test]
fn accumulation_buffer_is_far_more_precise_than_an_8_bit_frame_buffer() {
    let sets = [
        "output.width=64".to_string(),
        "output.height=36".to_string(),
    ];
    let scene =
        specula::scene::load_with_overrides(&manifest().join("scenes/precision.toml"), &sets)
            .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.composite.len(), 64);
    let gpu = gpu();
    let (rows, mean) = specula::bench::precision::run(&gpu, &scene).unwrap();
    assert_clean(&gpu);
    eprint!("{}", specula::bench::precision::table(&rows));
    let rmse = |name: &str| {
        rows.iter()
            .find(|r| r.buffer.starts_with(name))
            .unwrap()
            .rmse
    };
    assert!(mean > 0.05, "the composite is lit (mean {mean})");
    let (eight, float) = (rmse("8-bit UNORM"), rmse("RGBA32F"));
    // 64 adds rounded to 1/255 each against f32 adds.
    assert!(eight > 1e-3, "8-bit RMSE {eight}");
    assert!(
        float < eight / 1000.0,
        "RGBA32F {float} against 8-bit {eight}"
    );
}

#[test]
fn bad_filter_and_composite_keys_are_one_line_naming_the_key() {
    let dir = out_dir("accum_uses");
    let base = "[[objects]]\nmesh = \"cube\"\n";
    for (extra, want) in [
        ("[filter]\nkernel = \"blurry\"\n", "filter.kernel"),
        (
            "[filter]\nsize = 4\nweights = [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n",
            "filter.size",
        ),
        ("[filter]\nsize = 17\nweights = [1]\n", "filter.size"),
        ("[filter]\nsize = 3\nweights = [1, 2]\n", "filter.weights"),
        ("[filter]\nsize = 1\nweights = [nan]\n", "filter.weights"),
        (
            "[filter]\nkernel = \"edge\"\nweights = [1]\n",
            "filter.weights",
        ),
        ("[filter]\nweights = [1]\n", "filter.size"),
        ("[filter]\nkernel = \"edge\"\nsmooth = 1\n", "smooth"),
        (
            "[[composite]]\nset = [\"lights[3].intensity=0\"]\n",
            "composite[0].set",
        ),
        (
            "[[composite]]\nset = [\"output.samples=0\"]\n",
            "composite[0].set",
        ),
        (
            "[[composite]]\nset = [\"output.width=10\"]\n",
            "composite[0].set",
        ),
        ("[[composite]]\nop = \"blend\"\n", "composite[0].op"),
        (
            "[[composite]]\nop = \"return\"\n[[composite]]\n",
            "composite[0].op",
        ),
        ("[[composite]]\nop = \"mult\"\nweight = 2\n", "composite"),
        (
            "[[composite]]\nop = \"mult\"\nset = [\"a=1\"]\n",
            "composite[0].set",
        ),
        ("[[composite]]\nweight = nan\n", "composite[0].weight"),
        ("[[composite]]\nlight = 1\n", "light"),
        (
            "[output]\nwidth = 8192\nheight = 8192\n[[composite]]\n[[composite]]\n[[composite]]\n",
            "composite",
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, format!("{base}{extra}")).unwrap();
        let out = dir.join("bad.png");
        let _ = std::fs::remove_file(&out);
        let (code, _, err) = specula(&["render", path_str(&path), "-o", path_str(&out)], &[]);
        assert_eq!(code, 2, "{extra}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{extra}: one line: {err}");
        assert!(
            err.contains(want) && err.contains("bad.toml"),
            "{extra}: {err}"
        );
        assert!(!out.exists());
    }
}
