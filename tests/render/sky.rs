//! The procedural sky (`[environment] sky`) as the renderer draws it, against the sky's own
//! formula evaluated in f64 along each pixel's view ray: checks the lat-long map's texel
//! placement, the GPU lookup and the camera together.

use crate::common;
use common::*;
use glam::DVec3;
use specula::envmap::sky;
use specula::scene::EnvironmentSource;

const SCENE: &str = r#"
[output]
width = 192
height = 108
color = "rgba16f"

[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.2, 0.45, -1.0]
fov_y = 70.0

[environment]
sky = { zenith = [0.1, 0.25, 0.8], horizon = [0.9, 0.85, 0.7], ground = [0.2, 0.15, 0.1], sun_direction = [0.35, 0.5, -1.0], sun_size = 6.0, sun_intensity = 8.0 }
"#;

/// The scene's procedural sky.
fn sky_of(scene: &specula::scene::Scene) -> specula::scene::Sky {
    match scene.environment.as_ref().map(|e| &e.source) {
        Some(EnvironmentSource::Sky(k)) => k.clone(),
        _ => panic!("a sky"),
    }
}

/// The fraction of pixel (x, y) the sun's disc covers: 16 x 16 sub-pixel rays in f64.
fn disc_coverage(
    c: &specula::scene::Camera,
    k: &specula::scene::Sky,
    w: u32,
    h: u32,
    x: u32,
    y: u32,
) -> f64 {
    const SUB: u32 = 16;
    let inside = (0..SUB * SUB)
        .filter(|i| {
            let (sx, sy) = ((i % SUB) as f64 + 0.5, (i / SUB) as f64 + 0.5);
            let d = ray_at(
                c,
                w,
                h,
                x as f64 + sx / SUB as f64,
                y as f64 + sy / SUB as f64,
            );
            sky::in_sun(k, d)
        })
        .count();
    inside as f64 / (SUB * SUB) as f64
}

/// The world direction through the centre of pixel (x, y), row 0 at the top.
fn ray(c: &specula::scene::Camera, w: u32, h: u32, x: u32, y: u32) -> DVec3 {
    ray_at(c, w, h, x as f64 + 0.5, y as f64 + 0.5)
}

/// The world direction through the point (px, py) of the image, in pixels from its top left.
fn ray_at(c: &specula::scene::Camera, w: u32, h: u32, px: f64, py: f64) -> DVec3 {
    let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let f = (v(c.look_at) - v(c.position)).normalize();
    let r = f.cross(v(c.up)).normalize();
    let u = r.cross(f);
    let t = (c.fov_y as f64).to_radians() / 2.0;
    let t = t.tan();
    let nx = 2.0 * px / w as f64 - 1.0;
    let ny = 1.0 - 2.0 * py / h as f64;
    (f + r * nx * t * (w as f64 / h as f64) + u * ny * t).normalize()
}

#[test]
fn sky_background_matches_the_formula_per_pixel() {
    let scene = scene_from_str(SCENE);
    let k = sky_of(&scene);
    let img = render(&scene);
    let (w, h) = (img.width, img.height);
    let sun = DVec3::new(0.35, 0.5, -1.0).normalize();
    let (mut sum, mut n, mut worst) = (0.0f64, 0usize, (0.0f64, 0, 0));
    let mut sun_pixels = 0;
    for y in 0..h {
        for x in 0..w {
            let d = ray(&scene.camera, w, h, x, y);
            let p = img.pixels[(y * w + x) as usize];
            let angle = d.dot(sun).clamp(-1.0, 1.0).acos().to_degrees();
            if angle < 2.0 {
                // Well inside the 3-degree radius: the disc's radiance on top of the sky.
                assert!(p[0] > 7.0, "sun pixel ({x}, {y}) {p:?}");
                sun_pixels += 1;
            }
            // Filtering (the map's mips at this pixel size) spreads the disc over a few texels,
            // and the horizon's kink: compare the gradient away from both.
            if angle < 6.0 || d.y.abs() < 0.05 {
                continue;
            }
            let e = sky::radiance(&k, d);
            for (c, want) in [e.x, e.y, e.z].into_iter().enumerate() {
                let err = (p[c] as f64 - want).abs();
                sum += err;
                n += 1;
                if err > worst.0 {
                    worst = (err, x, y);
                }
            }
        }
    }
    assert!(
        sun_pixels > 20,
        "the sun disc is in view ({sun_pixels} pixels)"
    );
    let mean = sum / n as f64;
    assert!(n > 40_000, "compared {n} values");
    assert!(mean < 0.003, "mean error {mean}");
    assert!(
        worst.0 < 0.02,
        "worst error {} at {:?}",
        worst.0,
        (worst.1, worst.2)
    );
}

/// Hard case: the sun disc magnified far past its map's texels (5 degrees over 96 pixels, so
/// a 1024-wide map's texel covers about 7 pixels). Baked into the map, its edge followed the
/// texel grid in stairs (bilinear filtering of a bright step): its edge pixels' coverage was
/// off by 0.26 on average, 0.49 at worst. Drawn by the lookup, each edge pixel's value is the
/// disc's area coverage of the pixel against 16 x 16 sub-pixel rays in f64 (0.017 and 0.044
/// here), so the disc is round.
#[test]
fn magnified_sun_edge_is_the_pixel_coverage_of_the_disc() {
    let scene = scene_from_str(
        r#"
[output]
width = 96
height = 96
color = "rgba32f"

[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.35, 0.5, -1.0]
fov_y = 5.0

[environment]
sky = { sun_direction = [0.35, 0.5, -1.0], sun_size = 3.0, sun_intensity = 4.0, sun_color = [1.0, 1.0, 1.0] }
"#,
    );
    let k = sky_of(&scene);
    let img = render(&scene);
    let (w, h) = (img.width, img.height);
    let (mut edge, mut sum, mut worst) = (0usize, 0.0f64, (0.0f64, 0, 0));
    for y in 0..h {
        for x in 0..w {
            let want = disc_coverage(&scene.camera, &k, w, h, x, y);
            let d = ray(&scene.camera, w, h, x, y);
            let p = img.pixels[(y * w + x) as usize];
            let got = (p[0] as f64 - sky::gradient(&k, d).x) / 4.0;
            let err = (got - want).abs();
            if want > 0.0 && want < 1.0 {
                edge += 1;
                sum += err;
            }
            if err > worst.0 {
                worst = (err, x, y);
            }
        }
    }
    // The disc is 3 degrees across in a 5-degree view: its rim crosses about 180 pixels.
    assert!(edge > 150, "{edge} edge pixels");
    let mean = sum / edge as f64;
    eprintln!(
        "sun edge: {edge} pixels, coverage error mean {mean:.4}, worst {:.4} at {:?}",
        worst.0,
        (worst.1, worst.2)
    );
    assert!(
        mean < 0.03,
        "mean coverage error {mean} over {edge} edge pixels"
    );
    assert!(
        worst.0 < 0.1,
        "worst coverage error {} at {:?}",
        worst.0,
        (worst.1, worst.2)
    );
}

/// Hard case: a sun far smaller than a pixel (0.3 degrees across, a pixel 0.63 degrees). A
/// pixel's value is the disc's area in it times its radiance, so the image's excess over the
/// gradient must sum to the disc's area in pixels (about 0.17), measured by 16 x 16 sub-pixel
/// rays per pixel in f64, wherever the sun falls among the pixels (three placements: a pixel
/// corner, an edge, inside). The pixel-wide ramp alone, sampled at pixel centres, held 0.092
/// with the sun on a corner (tried): how bright a small sun shone depended on where it fell.
#[test]
fn sub_pixel_sun_keeps_the_disc_energy() {
    for look_at in [
        "[0.0, 0.2, -1.0]",
        "[0.004, 0.2, -1.0]",
        "[0.0031, 0.2047, -1.0]",
    ] {
        let scene = scene_from_str(&format!(
            r#"
[output]
width = 64
height = 64
color = "rgba32f"

[camera]
position = [0.0, 0.0, 0.0]
look_at = {look_at}
fov_y = 40.0

[environment]
sky = {{ sun_direction = [0.0, 0.2, -1.0], sun_size = 0.3, sun_intensity = 1000.0, sun_color = [1.0, 1.0, 1.0] }}
"#
        ));
        let k = sky_of(&scene);
        let img = render(&scene);
        let (w, h) = (img.width, img.height);
        let (mut got, mut want) = (0.0f64, 0.0f64);
        for y in 0..h {
            for x in 0..w {
                want += disc_coverage(&scene.camera, &k, w, h, x, y);
                // Near the sun only: elsewhere the map's gradient (about 1e-3 from the f64
                // formula) would add up over the image to as much as the disc.
                let d = ray(&scene.camera, w, h, x, y);
                if sky::sun_angle(&k, d).to_degrees() < 2.0 {
                    let p = img.pixels[(y * w + x) as usize];
                    got += (p[0] as f64 - sky::gradient(&k, d).x) / 1000.0;
                }
            }
        }
        eprintln!("sub-pixel sun at {look_at}: {got:.4} pixels of disc, the rays say {want:.4}");
        assert!(want > 0.1 && want < 0.3, "{want}");
        assert!(
            (got - want).abs() < 0.1 * want,
            "{look_at}: the image holds {got} pixels of sun, the disc is {want}"
        );
    }
}

#[test]
fn sky_keys_are_checked() {
    for (bad, key) in [
        (
            "sky = { sun_direction = [0.0, 0.0, 0.0] }",
            "environment.sky.sun_direction",
        ),
        ("sky = { sun_size = 200.0 }", "environment.sky.sun_size"),
        (
            "sky = { zenith = [-1.0, 0.0, 0.0] }",
            "environment.sky.zenith[0]",
        ),
        ("sky = { resolution = 4 }", "environment.sky.resolution"),
        ("sky = { colour = [1.0, 1.0, 1.0] }", "colour"),
        ("sky = {}\ncolor = [1.0, 1.0, 1.0]", "environment.sky"),
    ] {
        let toml = format!("[environment]\n{bad}\n");
        let e = specula::scene::parse_str(&toml, std::path::Path::new("s.toml"))
            .expect_err(bad)
            .to_string();
        assert!(e.contains(key), "{bad}: {e}");
        assert!(e.starts_with("s.toml:"), "{bad}: names the file: {e}");
    }
}
