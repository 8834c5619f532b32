//! KTX 1.1 and KTX2 textures end to end: the shared Vulkan-Samples files against their own
//! bytes, `mipmaps = "file"` in the plan, stored levels sampled as stored, 16-bit heights
//! filtered at 16 bits, the height in the crate's alpha, formats the device cannot sample,
//! and hostile containers (one line, exit 2, no output). Containers the shared data lacks
//! (KTX2, block-compressed) are written here byte by byte.

use crate::common;
use common::*;
use specula::assets;
use std::path::{Path, PathBuf};

fn u32s(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A KTX 1.1 file of RGBA8 (GL_RGBA8) levels, level 0 first (rows of RGBA8 need no padding).
fn ktx1_rgba8(w: u32, h: u32, levels: &[Vec<u8>]) -> Vec<u8> {
    let mut b = vec![
        0xAB, b'K', b'T', b'X', b' ', b'1', b'1', 0xBB, b'\r', b'\n', 0x1A, b'\n',
    ];
    b.extend(u32s(&[
        0x0403_0201,
        0x1401,
        1,
        0x1908,
        0x8058,
        0x1908,
        w,
        h,
        0,
        0,
        1,
        levels.len() as u32,
        0,
    ]));
    for l in levels {
        b.extend(u32s(&[l.len() as u32]));
        b.extend(l);
    }
    b
}

/// A KTX2 file: `format` (a VkFormat), levels level 0 first, no supercompression, and a
/// DFD the `ktx2` crate builds for the format.
fn ktx2(format: u32, w: u32, h: u32, faces: u32, type_size: u32, levels: &[Vec<u8>]) -> Vec<u8> {
    let basic = ktx2::dfd::Basic::from_format(ktx2::Format::new(format).unwrap())
        .map(|(b, _)| ktx2::dfd::Block::Basic(b).to_vec())
        .unwrap_or_else(|_| {
            // A format the crate cannot describe: an empty descriptor of another vendor.
            u32s(&[1, 8 << 16])
        });
    let mut dfd = u32s(&[4 + basic.len() as u32]);
    dfd.extend(basic);
    let dfd_at = 80 + 24 * levels.len();
    let mut b = vec![
        0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, b'\r', b'\n', 0x1A, b'\n',
    ];
    b.extend(u32s(&[
        format,
        type_size,
        w,
        h,
        0,
        0,
        faces,
        levels.len() as u32,
        0,
        dfd_at as u32,
        dfd.len() as u32,
        0,
        0,
    ]));
    b.extend([0u8; 16]);
    let mut at = (dfd_at + dfd.len()) as u64;
    for l in levels {
        for v in [at, l.len() as u64, l.len() as u64] {
            b.extend(v.to_le_bytes());
        }
        at += l.len() as u64;
    }
    b.extend(dfd);
    for l in levels {
        b.extend(l);
    }
    b
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let p = out_dir("ktx").join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Level 0 of a shared KTX 1.1 file read straight from its bytes: after the 64-byte header,
/// the key/value data and the level's imageSize (rows of RGBA8 and of a 1024-wide R16 image
/// need no padding).
fn raw_level0(path: &Path) -> (Vec<u8>, u32) {
    let b = std::fs::read(path).unwrap();
    let word = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let at = 64 + word(60) as usize;
    let size = word(at) as usize;
    (b[at + 4..at + 4 + size].to_vec(), word(56))
}

fn scene_with(texture: &str, material: &str) -> String {
    format!(
        r#"
[output]
width = 64
height = 64
color = "rgba32f"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
fov_y = 90.0
[[textures]]
name = "t"
{texture}
[[materials]]
name = "m"
shading = "unlit"
{material}
[[objects]]
mesh = "quad"
material = "m"
translate = [0.0, 0.0, -1.0]
"#
    )
}

fn plan_kinds(scene: &specula::scene::Scene) -> Vec<(String, String)> {
    let a = assets::load(scene).unwrap();
    let layout = specula::frame::describe(scene, &a);
    let plan = specula::graph::compile(&layout.desc).unwrap();
    plan.order
        .iter()
        .map(|p| {
            let d = layout.desc.pass(*p);
            (d.kind.as_str().to_owned(), d.name.clone())
        })
        .collect()
}

#[test]
fn shared_ktx_files_load_as_stored() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("vulkan-samples-assets");
    let cases = [
        ("checkerboard_rgba.ktx", 512, 1, "true"),
        ("transparent_glass_rgba.ktx", 512, 10, "\"file\""),
        ("crate01_color_height_rgba.ktx", 512, 10, "\"file\""),
        ("terrain_heightmap_r16.ktx", 1024, 1, "true"),
    ];
    for (file, size, levels, mipmaps) in cases {
        let path = dir.join(file);
        let (raw, count) = raw_level0(&path);
        assert_eq!(count, levels, "{file}");
        let scene = scene_from_str(&scene_with(
            &format!("path = {:?}\nmipmaps = {mipmaps}", path_str(&path)),
            "texture = \"t\"",
        ));
        let a = assets::load(&scene).unwrap();
        let t = &a.textures[0];
        assert_eq!((t.width, t.height), (size, size), "{file}");
        assert_eq!(t.bytes, raw, "{file}: level 0 as stored");
        assert_eq!(
            t.stored_levels(),
            if mipmaps == "true" { 1 } else { levels }
        );
        let want = if file.contains("r16") {
            ash::vk::Format::R16_UNORM
        } else {
            ash::vk::Format::R8G8B8A8_SRGB
        };
        assert_eq!(t.format, want, "{file}");
    }
}

#[test]
fn stored_levels_are_uploaded_without_mip_passes() {
    let Some(data) = data_dir() else { return };
    let glass = data.join("vulkan-samples-assets/transparent_glass_rgba.ktx");
    let kinds = |mipmaps: &str| {
        plan_kinds(&scene_from_str(&scene_with(
            &format!("path = {:?}\nmipmaps = {mipmaps}", path_str(&glass)),
            "texture = \"t\"",
        )))
    };
    let file = kinds("\"file\"");
    assert!(file.iter().all(|(k, _)| k != "mipgen"), "{file:?}");
    assert_eq!(
        file.iter().filter(|(k, _)| k == "upload").count(),
        1,
        "one upload of every level: {file:?}"
    );
    let generated = kinds("true");
    assert_eq!(
        generated.iter().filter(|(k, _)| k == "mipgen").count(),
        9,
        "{generated:?}"
    );
    // The graph's JSON shows the image with all ten levels either way.
    let out = out_dir("ktx").join("glass-plan.json");
    let scene = out_dir("ktx").join("glass.toml");
    std::fs::write(
        &scene,
        scene_with(
            &format!("path = {:?}\nmipmaps = \"file\"", path_str(&glass)),
            "texture = \"t\"",
        ),
    )
    .unwrap();
    let (code, _, err) = specula(&["graph", path_str(&scene), "--json", path_str(&out)], &[]);
    assert_eq!(code, 0, "{err}");
    let json = std::fs::read_to_string(&out).unwrap();
    assert!(json.contains("\"mip_levels\": 10"), "{json}");
    assert!(!json.contains("\"mipgen\""), "{json}");
}

#[test]
fn mipmaps_file_without_stored_levels_names_the_key() {
    let Some(data) = data_dir() else { return };
    let checker = data.join("vulkan-samples-assets/checkerboard_rgba.ktx");
    let scene = out_dir("ktx").join("no-levels.toml");
    std::fs::write(
        &scene,
        scene_with(
            &format!("path = {:?}\nmipmaps = \"file\"", path_str(&checker)),
            "texture = \"t\"",
        ),
    )
    .unwrap();
    let out = out_dir("ktx").join("no-levels.png");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(&["render", path_str(&scene), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("textures[0].mipmaps"), "{err}");
    assert!(err.contains("stores no mip levels"), "{err}");
    assert!(!out.exists());
}

/// A 4x4 RGBA8 KTX2 texture whose level 0 is red, level 1 green and level 2 blue, with
/// `mipmaps = "file"`: magnified it shows level 0; minified by 2 and by 4 across the quad,
/// levels 1 and 2 (nearest mip), as stored.
#[test]
fn ktx2_stored_levels_are_sampled_as_stored() {
    let level = |n: usize, c: [u8; 4]| c.repeat(n * n);
    let file = ktx2(
        37, // VK_FORMAT_R8G8B8A8_UNORM
        4,
        4,
        1,
        1,
        &[
            level(4, [255, 0, 0, 255]),
            level(2, [0, 255, 0, 255]),
            level(1, [0, 0, 255, 255]),
        ],
    );
    let path = write("levels.ktx2", &file);
    let gpu = gpu();
    for (uv, want) in [
        (1.0f32, [1.0, 0.0, 0.0]),
        (32.0, [0.0, 1.0, 0.0]),
        (64.0, [0.0, 0.0, 1.0]),
    ] {
        let scene = scene_from_str(&scene_with(
            &format!("path = {:?}\nmipmaps = \"file\"\ncolor_space = \"linear\"", path_str(&path)),
            &format!(
                "texture = \"t\"\nmapping_scale = [{uv}, {uv}]\nfilter = {{ mag = \"nearest\", min = \"nearest\", mip = \"nearest\" }}"
            ),
        ));
        let r = specula::render::Renderer::new(&gpu, &scene).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        let img = r.read_output().unwrap();
        // 64 pixels over uv texels of a 4-texel level 0: LOD log2(uv * 4 / 64) per pixel.
        let p = img.pixels[(32 * 64 + 32) as usize];
        for c in 0..3 {
            assert!(
                (p[c] - want[c]).abs() < 1e-3,
                "mapping {uv}: {p:?}, want {want:?}"
            );
        }
    }
    assert_clean(&gpu);
}

/// R16_UNORM filtered at 16 bits: a 2x1 texture of 1000 and 1064 (of 65535), magnified,
/// reads back the linear interpolation to within 1e-5 (8-bit filtering is 1/255 coarse).
#[test]
fn r16_heights_are_filtered_at_16_bits() {
    let texels: Vec<u8> = [1000u16, 1064]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let path = write("ramp.ktx2", &ktx2(70, 2, 1, 1, 2, &[texels])); // VK_FORMAT_R16_UNORM
    let scene = scene_from_str(&scene_with(
        &format!("path = {:?}\nmipmaps = false\ncolor_space = \"linear\"", path_str(&path)),
        "texture = \"t\"\nfilter = { mag = \"linear\", min = \"linear\", mip = \"none\", wrap = \"clamp\" }",
    ));
    assert_eq!(
        assets::load(&scene).unwrap().textures[0].format,
        ash::vk::Format::R16_UNORM
    );
    let img = render(&scene);
    let (a, b) = (1000.0 / 65535.0, 1064.0 / 65535.0);
    let mut worst = 0.0f64;
    for i in 0..64u32 {
        // Texel space x = (i + 0.5) / 64 * 2; texel centres at 0.5 and 1.5, clamped.
        let x = (i as f64 + 0.5) / 32.0;
        let t = (x - 0.5).clamp(0.0, 1.0);
        let want = a + (b - a) * t;
        let got = img.pixels[(32 * 64 + i) as usize][0] as f64;
        worst = worst.max((got - want).abs());
    }
    assert!(
        worst < 1e-5,
        "worst error {worst} (one 8-bit step is {})",
        1.0 / 255.0
    );
}

#[test]
fn the_crate_height_in_alpha_is_a_channel_texture() {
    let Some(data) = data_dir() else { return };
    let crate_ktx = data.join("vulkan-samples-assets/crate01_color_height_rgba.ktx");
    let (raw, _) = raw_level0(&crate_ktx);
    let scene = scene_from_str(&scene_with(
        &format!(
            "path = {:?}\nmipmaps = \"file\"\nchannel = \"a\"",
            path_str(&crate_ktx)
        ),
        "bump = { height = \"t\", scale = 0.05 }",
    ));
    let a = assets::load(&scene).unwrap();
    let t = &a.textures[0];
    assert_eq!(t.format, ash::vk::Format::R32_SFLOAT);
    assert_eq!(t.stored_levels(), 10);
    let heights: Vec<f32> = t
        .bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let alpha: Vec<f32> = raw.chunks_exact(4).map(|p| p[3] as f32 / 255.0).collect();
    assert_eq!(heights, alpha);
    assert!(alpha.iter().any(|&h| h != alpha[0]), "the alpha varies");
    render(&scene);
    // A channel the format lacks names the key.
    let r16 = data.join("vulkan-samples-assets/terrain_heightmap_r16.ktx");
    let bad = scene_from_str(&scene_with(
        &format!("path = {:?}\nchannel = \"a\"", path_str(&r16)),
        "texture = \"t\"",
    ));
    let e = assets::load(&bad).err().unwrap().to_string();
    assert!(
        e.contains("textures[0].channel") && e.contains("R16_UNORM has no channel a"),
        "{e}"
    );
}

/// Block-compressed levels are uploaded as stored where the device samples them; where it
/// does not (lavapipe samples no BC), one line naming the format, exit 2, no output.
#[test]
fn block_compressed_formats_the_device_cannot_sample_exit_2() {
    // BC7 (VK_FORMAT_BC7_SRGB_BLOCK = 146) 4x4: one 16-byte block, mode 6 (bit 6 set).
    let mut block = vec![0u8; 16];
    block[0] = 0x40;
    let path = write("bc7.ktx2", &ktx2(146, 4, 4, 1, 1, &[block]));
    let scene = out_dir("ktx").join("bc7.toml");
    std::fs::write(
        &scene,
        scene_with(
            &format!("path = {:?}\nmipmaps = false", path_str(&path)),
            "texture = \"t\"\nfilter = { mip = \"none\" }",
        ),
    )
    .unwrap();
    let out = out_dir("ktx").join("bc7.png");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = specula(
        &[
            "render",
            path_str(&scene),
            "-o",
            path_str(&out),
            "--validate",
        ],
        &[],
    );
    if code == 0 {
        eprintln!("this device samples BC7: rendered");
        assert!(out.exists());
        return;
    }
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("textures[0].path") && err.contains("BC7_SRGB_BLOCK"),
        "{err}"
    );
    assert!(!out.exists());
    // Generating the mips of a compressed format is refused before any device.
    std::fs::write(
        &scene,
        scene_with(&format!("path = {:?}", path_str(&path)), "texture = \"t\""),
    )
    .unwrap();
    let (code, _, err) = specula(&["render", path_str(&scene), "-o", path_str(&out)], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("textures[0].mipmaps") && err.contains("cannot be generated"),
        "{err}"
    );
}

#[test]
fn hostile_containers_are_one_line_and_exit_2() {
    let good = ktx1_rgba8(2, 2, &[vec![9; 16], vec![7; 4]]);
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", good[..good.len() - 3].to_vec(), "truncated"),
        ("header", good[..40].to_vec(), "truncated"),
    ];
    let mut lying = good.clone();
    lying[56..60].copy_from_slice(&5u32.to_le_bytes()); // 5 levels for a 2x2 image
    cases.push(("count", lying, "5 mip levels"));
    let mut size = good.clone();
    size[64..68].copy_from_slice(&12u32.to_le_bytes()); // imageSize of a 2x2 RGBA8 level is 16
    cases.push(("size", size, "imageSize 12"));
    let mut format = good.clone();
    format[28..32].copy_from_slice(&0xDEADu32.to_le_bytes());
    cases.push(("format", format, "glInternalFormat 0xdead"));
    let mut huge = good.clone();
    huge[36..40].copy_from_slice(&70_000u32.to_le_bytes());
    cases.push(("huge", huge, "at most 16384"));
    let mut window = ktx2(37, 2, 2, 1, 1, &[vec![1; 16]]);
    window[80..88].copy_from_slice(&(1u64 << 40).to_le_bytes()); // a level past the end
    cases.push(("ktx2-window", window, "unexpected end"));
    // A DFD texel block dimension of 255 panicked inside the ktx2 crate (issue 29).
    let mut dfd = ktx2(37, 2, 2, 1, 1, &[vec![1; 16]]);
    let at = u32::from_le_bytes(dfd[48..52].try_into().unwrap()) as usize;
    dfd[at + 4 + 12] = 255;
    cases.push(("ktx2-dfd-255", dfd, "texelBlockDimension0 is 255"));
    // A cube of 8192x8192 RGBA32F faces inflates to 6 GiB: refused from the header, over all
    // faces and levels (each face alone is within the per-image rule).
    let cube = ktx2(109, 8192, 8192, 6, 4, &[vec![0; 64]]);
    cases.push(("ktx2-cube-total", cube, "bytes of texels, over the"));
    for (name, bytes, want) in cases {
        let path = write(&format!("bad-{name}.ktx"), &bytes);
        let scene = out_dir("ktx").join(format!("bad-{name}.toml"));
        std::fs::write(
            &scene,
            scene_with(&format!("path = {:?}", path_str(&path)), "texture = \"t\""),
        )
        .unwrap();
        let out = out_dir("ktx").join(format!("bad-{name}.png"));
        let _ = std::fs::remove_file(&out);
        let (code, _, err) = specula(&["render", path_str(&scene), "-o", path_str(&out)], &[]);
        assert_eq!(code, 2, "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(
            err.contains("textures[0].path") && err.contains(want),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!out.exists(), "{name}");
    }
}

/// A KTX2 cube map (RGBA32F, six 4x4 faces of one colour each, Vulkan's face order) as
/// `environment.cube`: looking along each axis, the background is that face's colour.
#[test]
fn ktx2_cube_map_environment_shows_each_face() {
    let colours: [[f32; 4]; 6] = [
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [1.0, 1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0, 1.0],
        [1.0, 0.0, 1.0, 1.0],
    ];
    let level: Vec<u8> = colours
        .iter()
        .flat_map(|c| std::iter::repeat_n(*c, 16))
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let path = write("cube.ktx2", &ktx2(109, 4, 4, 6, 4, &[level]));
    let gpu = gpu();
    let dirs = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.001],
        [0.0, -1.0, 0.001],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for (face, d) in dirs.iter().enumerate() {
        let scene = scene_from_str(&format!(
            r#"
[output]
width = 16
height = 16
color = "rgba32f"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [{}, {}, {}]
fov_y = 20.0
[environment]
cube = {:?}
show = true
"#,
            d[0],
            d[1],
            d[2],
            path_str(&path)
        ));
        let r = specula::render::Renderer::new(&gpu, &scene).unwrap_or_else(|e| panic!("{e:#}"));
        r.run().unwrap();
        let p = r.read_output().unwrap().pixels[8 * 16 + 8];
        for c in 0..3 {
            assert!((p[c] - colours[face][c]).abs() < 1e-3, "face {face}: {p:?}");
        }
    }
    assert_clean(&gpu);
    // A 2D file where a cube is needed, and a cube where a 2D map is, name the key.
    let flat = write("flat.ktx2", &ktx2(109, 4, 4, 1, 4, &[vec![0; 256]]));
    for (key, file, want) in [
        ("cube", &flat, "environment.cube needs a cube map"),
        ("equirect", &path, "a 2D image"),
    ] {
        let toml = format!("[environment]\n{key} = {:?}\n", path_str(file));
        let scene = scene_from_str(&toml);
        let e = assets::load(&scene).err().unwrap().to_string();
        assert!(
            e.contains(want) && e.contains(&format!("environment.{key}")),
            "{e}"
        );
    }
}

/// Measurements for the closing note (`cargo test --release --test ktx -- --ignored
/// --nocapture`): per shared KTX file, the load (file to texels) and prepare + first frame
/// (upload and mips on the GPU) against the same level 0 as a PNG with generated mips; and
/// the glass texture's stored levels against the levels the CPU box filter generates.
#[test]
#[ignore]
fn measure_ktx_against_png() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("vulkan-samples-assets");
    let gpu = gpu();
    for (file, mipmaps) in [
        ("checkerboard_rgba.ktx", "true"),
        ("transparent_glass_rgba.ktx", "\"file\""),
        ("crate01_color_height_rgba.ktx", "\"file\""),
        ("terrain_heightmap_r16.ktx", "true"),
    ] {
        let ktx = dir.join(file);
        let t = assets::load(&scene_from_str(&scene_with(
            &format!("path = {:?}\nmipmaps = {mipmaps}", path_str(&ktx)),
            "texture = \"t\"",
        )))
        .unwrap()
        .textures
        .remove(0);
        // The same level 0 as a PNG (16-bit grey for the R16 map).
        let png = out_dir("ktx").join(file.replace(".ktx", ".png"));
        if t.format == ash::vk::Format::R16_UNORM {
            let px: Vec<u16> = t
                .bytes
                .chunks_exact(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]))
                .collect();
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(t.width, t.height, px)
                .unwrap()
                .save(&png)
                .unwrap();
        } else {
            image::RgbaImage::from_raw(t.width, t.height, t.bytes.clone())
                .unwrap()
                .save(&png)
                .unwrap();
        }
        let time = |path: &Path, mipmaps: &str| -> (f64, f64, f64) {
            let mut loads = Vec::new();
            let mut frames = Vec::new();
            let mut gpu_ms = 0.0;
            for _ in 0..5 {
                let scene = scene_from_str(&scene_with(
                    &format!(
                        "path = {:?}\nmipmaps = {mipmaps}\ncolor_space = \"linear\"",
                        path_str(path)
                    ),
                    "texture = \"t\"",
                ));
                let t0 = std::time::Instant::now();
                let a = assets::load(&scene).unwrap();
                loads.push(t0.elapsed().as_secs_f64() * 1e3);
                let t1 = std::time::Instant::now();
                let r = specula::render::Renderer::with_assets(&gpu, &scene, &a).unwrap();
                let stats = r.run().unwrap();
                frames.push(t1.elapsed().as_secs_f64() * 1e3);
                gpu_ms = stats
                    .passes
                    .iter()
                    .filter(|p| p.kind == "upload" || p.kind == "mipgen")
                    .map(|p| p.gpu_ms)
                    .sum();
            }
            loads.sort_by(f64::total_cmp);
            frames.sort_by(f64::total_cmp);
            (loads[2], frames[2], gpu_ms)
        };
        let (kl, kf, kg) = time(&ktx, mipmaps);
        let (pl, pf, pg) = time(&png, "true");
        eprintln!(
            "{file} (mipmaps = {mipmaps}): KTX load {kl:.1} ms, prepare + frame {kf:.1} ms (upload + mip passes {kg:.2} GPU ms); PNG load {pl:.1} ms, prepare + frame {pf:.1} ms ({pg:.2} GPU ms)"
        );
    }
    assert_clean(&gpu);
    // Stored against generated (CPU box filter, as SPECULA_MIP_FALLBACK=1 builds them).
    let glass = assets::load(&scene_from_str(&scene_with(
        &format!(
            "path = {:?}\nmipmaps = \"file\"\ncolor_space = \"linear\"",
            path_str(&dir.join("transparent_glass_rgba.ktx"))
        ),
        "texture = \"t\"",
    )))
    .unwrap()
    .textures
    .remove(0);
    for srgb in [false, true] {
        let format = if srgb {
            ash::vk::Format::R8G8B8A8_SRGB
        } else {
            ash::vk::Format::R8G8B8A8_UNORM
        };
        let generated =
            specula::passes::mipfallback::cpu_chain(format, 512, 512, 10, &glass.bytes).unwrap();
        let mut line = String::new();
        for (l, (g, s)) in generated.iter().zip(&glass.mips).enumerate() {
            let n = g.len() as f64;
            let mse = g
                .iter()
                .zip(s)
                .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                .sum::<f64>()
                / n;
            let max = g.iter().zip(s).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
            line += &format!(" L{}: rmse {:.2} max {max};", l + 1, mse.sqrt());
        }
        eprintln!(
            "glass, generated ({}) vs stored, 8-bit steps:{line}",
            if srgb {
                "box filter in linear light, sRGB"
            } else {
                "box filter on the stored values"
            }
        );
    }
}
