//! Parser tests: the contract's example, defaults, and one-line errors.

use std::path::{Path, PathBuf};

use super::*;

/// SCENE-FORMAT.md's example, verbatim (it uses every key).
const EXAMPLE: &str = r#"[output]
width = 640                 # pixels
height = 360
color = "rgba16f"           # shading target: "rgba8" | "rgba16f" | "rgba32f"
depth = "d32f"              # "d16" | "d24" | "d32f"
samples = 1                 # accumulation samples for AA / depth of field / motion blur
pattern = "halton"          # "random" | "stratified" | "halton" | "r2": lens, time and sub-pixel samples
antialias = true            # jitter sub-pixel positions across samples
seed = 0
background = [0.0, 0.0, 0.0]   # where nothing is drawn and no environment is shown

[camera]
position = [0.0, 1.5, 5.0]
look_at = [0.0, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 45.0
near = 0.1
far = 100.0
aperture = 0.0              # lens radius; 0 is a pinhole (exactly the same image as no DOF)
focus_distance = 5.0        # distance of the plane in focus, along the view axis
shutter = [0.0, 1.0]        # time interval sampled for motion blur

[ambient]
color = [0.05, 0.05, 0.05]

[[lights]]
kind = "directional"        # "directional" | "point"
direction = [-0.3, -1.0, -0.2]   # directional: the direction light travels
# position = [0, 4, 0]      # point
color = [1.0, 1.0, 1.0]
intensity = 1.0

[environment]               # what reflections and the background see beyond the scene
# one of:
cube = ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]
# cube = "env.exr"          # or one EXR cube map: six faces stacked vertically, in OpenEXR's layout
# equirect = "sky.exr"      # latitude-longitude map (Blinn-Newell), in OpenEXR's layout
# EXR maps place directions on pixels as OpenEXR does: positions run over the pixel centres,
# x = u * (width - 1), so the first and last columns sit exactly at the map's edges.
# sphere = "probe.png"      # sphere map (image of a perfectly reflective ball)
# color = [0.2, 0.3, 0.5]
show = true                 # draw it as the background

[fog]
mode = "exp2"               # "linear" | "exp" | "exp2"  (f = (end-d)/(end-start), exp(-density*d), exp(-(density*d)^2), clamped to [0,1])
color = [0.7, 0.7, 0.8]     # C = f*C_surface + (1-f)*C_fog
density = 0.05
start = 1.0
end = 20.0
distance = "radial"         # "radial" (eye distance) | "depth" (eye-space z)

[[textures]]
name = "checker"
path = "textures/checker.png"    # PNG, JPEG or EXR
# procedural = { kind = "checker", size = 256, cells = 8, colors = [[1,1,1],[0,0,0]] }  # (these are its defaults)
color_space = "srgb"        # "srgb" | "linear"
mipmaps = true              # generated on the GPU by a chain of blits

[[materials]]
name = "floor"
shading = "phong"           # "phong": C = ambient * base + sum over lights of light.color * intensity * falloff *
                            #   (base * max(n.l, 0) + specular * max(n.h, 0)^shininess), Blinn's half vector h,
                            #   falloff 1 for directional and 1/d^2 for point lights; "unlit": C = base.
                            # base = color * texture (texture 1 where there is none)
color = [1.0, 1.0, 1.0]     # multiplies the texture
texture = "checker"
mapping = "uv"              # "uv" | "planar" | "cylindrical" | "spherical" | "box": how (s, t) are made
mapping_scale = [1.0, 1.0]   # multiplies (s, t), whatever the mapping
interpolation = "perspective"    # "perspective" | "affine" (screen-space, to show the difference)
filter = { mag = "linear", min = "linear", mip = "linear", anisotropy = 1, wrap = "repeat" }
                            # mag/min: "nearest" | "linear"; mip: "none" | "nearest" | "linear";
                            # wrap: "repeat" | "mirror" | "clamp"; anisotropy: 1..16
specular = [0.5, 0.5, 0.5]
shininess = 32.0
bump = { height = "bumps", scale = 0.02 }   # height map h in [0, 1] (its first channel): shades as if displaced by
                            # scale * h along its normal (object units); Blinn's perturbed normal
# normal_map = "normals"    # tangent-space normal map
reflect = "none"            # "none" | "environment" (the [environment] map) | "mirror" (the scene without this
                            # object, from a pre-pass: a cube map from the object's centre, or the mirrored
                            # camera for a flat object)
reflectivity = 0.0          # C = (1 - reflectivity) * shaded + reflectivity * reflection
lookup = "cube"             # how the reflection vector reads a map: "cube" | "sphere" | "latlong";
                            # defaults to the environment's own layout; another layout converts the map first
opacity = 1.0               # multiplies the texture's alpha; < 1 (or a blend) is drawn after opaque objects,
                            # sorted back to front, blended: "alpha" is C = a*Cs + (1 - a)*Cd
blend = "alpha"             # "alpha" | "additive" | "multiply" | { src = "src_alpha", dst = "one_minus_src_alpha", op = "add" }
# logic_op = "xor"          # drawn onto the 8-bit output image's stored bits, depth-tested; one of the 16 modes: "clear" "and" "and_reverse" "copy"
                            # "and_inverted" "no_op" "xor" "or" "nor" "equivalent" "invert" "or_reverse"
                            # "copy_inverted" "or_inverted" "nand" "set"

[[objects]]
mesh = "sphere"             # "plane" | "quad" | "cube" | "sphere" | "cylinder" | "torus"
# gltf = "models/box.gltf"  # or a glTF 2.0 file (.gltf or .glb): its meshes, UVs, normals, tangents
material = "floor"
translate = [0.0, 1.0, 0.0]
rotate = [0.0, 45.0, 0.0]
scale = 1.0
motion = { translate = [0.5, 0.0, 0.0], rotate = [0.0, 0.0, 0.0] }  # per unit of time: at time t the object is
                            # moved by t*translate and turned by t*rotate after its own transform (absent: static)

[[overlays]]                # bit-block writes onto the 8-bit output image's stored bits, after everything else
                            # (overlays and logic_op materials need an 8-bit output: PNG, not EXR)
image = "cursor"            # a texture
at = [16, 16]               # [x, y]: the output pixel that receives the block's top-left texel
op = "xor"                  # a logic_op name; "copy" is a plain blit
"#;

/// The example names textures "bumps" and "cursor" that it does not define.
const EXAMPLE_EXTRA: &str = r#"
[[textures]]
name = "bumps"
procedural = { kind = "dimples" }
color_space = "linear"

[[textures]]
name = "cursor"
procedural = { kind = "checker", size = 16, cells = 2, colors = [[1, 1, 1], [0.5, 0.25, 0]] }
mipmaps = false
"#;

const FILE: &str = "scenes/a.toml";

fn parse(text: &str) -> Result<Scene, SceneError> {
    parse_str_unchecked(text, Path::new(FILE))
}

/// The one-line message for `text` (which must fail).
fn err(text: &str) -> String {
    let e = parse(text).expect_err("expected an error");
    let s = e.to_string();
    assert!(!s.contains('\n'), "not one line: {s}");
    s
}

fn example() -> Scene {
    parse(&format!("{EXAMPLE}{EXAMPLE_EXTRA}")).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn example_reads_every_value_as_written() {
    let s = example();
    let base = Path::new("scenes");
    assert_eq!(s.path, PathBuf::from(FILE));
    assert_eq!(
        s.output,
        Output {
            width: 640,
            height: 360,
            color: ColorFormat::Rgba16f,
            depth: DepthFormat::D32f,
            samples: 1,
            pattern: SamplePattern::Halton,
            antialias: true,
            seed: 0,
            background: [0.0; 3],
            transparency: Transparency::Sorted,
            sample_clamp: None,
        }
    );
    assert_eq!(
        s.camera,
        Camera {
            position: [0.0, 1.5, 5.0],
            look_at: [0.0, 0.5, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 45.0,
            near: 0.1,
            far: 100.0,
            aperture: 0.0,
            focus_distance: 5.0,
            shutter: [0.0, 1.0],
        }
    );
    assert_eq!(s.ambient.color, [0.05; 3]);
    assert_eq!(
        s.lights,
        vec![Light {
            kind: LightKind::Directional {
                direction: [-0.3, -1.0, -0.2]
            },
            color: [1.0; 3],
            intensity: 1.0,
        }]
    );
    let faces = ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"].map(|f| base.join(f));
    assert_eq!(
        s.environment,
        Some(Environment {
            source: EnvironmentSource::Cube6(faces),
            show: true,
        })
    );
    assert_eq!(
        s.fog,
        Some(Fog {
            mode: FogMode::Exp2,
            color: [0.7, 0.7, 0.8],
            density: 0.05,
            start: 1.0,
            end: 20.0,
            distance: FogDistance::Radial,
        })
    );
    assert_eq!(s.textures.len(), 3);
    assert_eq!(
        s.textures[0],
        Texture {
            name: "checker".into(),
            source: TextureSource::Path(base.join("textures/checker.png")),
            color_space: ColorSpace::Srgb,
            mipmaps: Mipmaps::Generate,
            channel: None,
        }
    );
    assert_eq!(
        s.textures[1].source,
        TextureSource::Dimples {
            size: 512,
            cells: 48
        }
    );
    assert_eq!(s.textures[1].color_space, ColorSpace::Linear);
    assert_eq!(
        s.textures[2].source,
        TextureSource::Checker {
            size: 16,
            cells: 2,
            colors: [[1.0, 1.0, 1.0], [0.5, 0.25, 0.0]],
        }
    );
    assert_eq!(s.textures[2].mipmaps, Mipmaps::Off);
    assert_eq!(
        s.materials,
        vec![Material {
            name: "floor".into(),
            shading: Shading::Phong,
            color: [1.0; 3],
            texture: Some(0),
            mapping: Mapping::Uv,
            mapping_rule: None,
            mapping_scale: [1.0, 1.0],
            mapping_offset: [0.0, 0.0],
            mapping_rotation: 0.0,
            mapping_matrix: None,
            interpolation: Interpolation::Perspective,
            filter: Filter {
                mag: FilterMode::Linear,
                min: FilterMode::Linear,
                mip: MipFilter::Linear,
                anisotropy: 1,
                wrap: WrapMode::Repeat,
                footprint: 0,
            },
            specular: [0.5; 3],
            shininess: 32.0,
            bump: Some(Bump {
                height: 1,
                scale: 0.02,
            }),
            normal_map: None,
            reflect: Reflect::None,
            reflectivity: 0.0,
            mirror_size: 0,
            lookup: Some(Lookup::Cube),
            opacity: 1.0,
            blend: Blend::ALPHA,
            blend_explicit: true,
            logic_op: None,
        }]
    );
    assert!(s.materials[0].is_translucent());
    assert_eq!(
        s.objects,
        vec![Object {
            shape: Shape::Builtin(MeshKind::Sphere),
            material: Some(0),
            translate: [0.0, 1.0, 0.0],
            rotate: [0.0, 45.0, 0.0],
            scale: [1.0; 3],
            motion: Some(Motion {
                translate: [0.5, 0.0, 0.0],
                rotate: [0.0; 3],
            }),
            subdivide: 1,
        }]
    );
    assert!(s.has_motion());
    assert!(!s.has_mirror());
    assert_eq!(
        s.overlays,
        vec![Overlay {
            image: 2,
            at: [16, 16],
            op: LogicOp::Xor,
        }]
    );
    // Positions are kept for later errors.
    assert_eq!(
        s.spans.get("output.width"),
        Some(Pos { line: 2, column: 1 })
    );
    assert_eq!(
        s.spans.get("materials[0]"),
        Some(Pos {
            line: 59,
            column: 1
        })
    );
    assert_eq!(
        s.spans
            .get("materials[0].filter.anisotropy")
            .map(|p| p.line),
        Some(70)
    );
}

#[test]
fn empty_file_gives_all_defaults() {
    let s = parse("").unwrap();
    let ex = example();
    assert_eq!(s.output, ex.output);
    assert_eq!(s.camera, ex.camera);
    assert_eq!(s.ambient, ex.ambient);
    assert!(s.lights.is_empty());
    assert!(s.environment.is_none());
    assert!(s.fog.is_none());
    assert!(s.textures.is_empty() && s.materials.is_empty());
    assert!(s.objects.is_empty() && s.overlays.is_empty());
    assert!(!s.has_motion());
}

#[test]
fn tables_left_empty_take_every_default() {
    let s = parse(
        "[fog]\n[environment]\ncolor = [0.2, 0.3, 0.5]\n[[lights]]\n[[materials]]\nname = \"m\"\n[[objects]]\nmesh = \"cube\"\nmotion = {}\n",
    )
    .unwrap();
    let ex = example();
    assert_eq!(s.fog, ex.fog);
    assert_eq!(
        s.environment,
        Some(Environment {
            source: EnvironmentSource::Color([0.2, 0.3, 0.5]),
            show: true,
        })
    );
    assert_eq!(s.lights, ex.lights);
    let m = Material {
        name: "m".into(),
        ..Material::default()
    };
    assert_eq!(s.materials, vec![m]);
    assert!(!s.materials[0].is_translucent());
    let o = &s.objects[0];
    assert_eq!(o.material, None);
    assert_eq!(
        (o.translate, o.rotate, o.scale),
        ([0.0; 3], [0.0; 3], [1.0; 3])
    );
    assert_eq!(
        o.motion,
        Some(Motion {
            translate: [0.0; 3],
            rotate: [0.0; 3],
        })
    );
    assert!(!s.has_motion());
}

#[test]
fn alternative_forms() {
    let s = parse(
        r#"
[environment]
cube = "env.exr"
show = false
[[textures]]
name = "t"
procedural = {}
[[materials]]
name = "a"
blend = "additive"
[[materials]]
name = "b"
blend = { dst = "one", op = "max" }
[[materials]]
name = "c"
blend = "multiply"
logic_op = "equivalent"
normal_map = "t"
bump = { height = "t" }
reflect = "mirror"
[[objects]]
gltf = "models/box.glb"
scale = [1, 2, 3]
[[objects]]
mesh = "torus"
scale = 2
material = "c"
[[lights]]
kind = "point"
position = [0, 4, 0]
[[overlays]]
image = "t"
at = [-3, 7]
op = "copy"
"#,
    )
    .unwrap();
    let env = s.environment.as_ref().unwrap();
    assert_eq!(
        env.source,
        EnvironmentSource::CubeFile(PathBuf::from("scenes/env.exr"), None)
    );
    assert!(!env.show);
    assert_eq!(s.materials[0].lookup_for(env), Some(Lookup::Cube));
    assert_eq!(
        s.textures[0].source,
        TextureSource::Checker {
            size: 256,
            cells: 8,
            colors: [[1.0; 3], [0.0; 3]],
        }
    );
    assert_eq!(s.materials[0].blend, Blend::ADDITIVE);
    assert!(s.materials[0].blend_explicit);
    assert_eq!(
        s.materials[1].blend,
        Blend {
            src: BlendFactor::SrcAlpha,
            dst: BlendFactor::One,
            op: BlendOp::Max,
        }
    );
    let c = &s.materials[2];
    assert_eq!(c.blend, Blend::MULTIPLY);
    assert_eq!(c.logic_op, Some(LogicOp::Equivalent));
    assert_eq!(c.logic_op.unwrap() as u32, 9);
    assert_eq!(c.normal_map, Some(0));
    assert_eq!(
        c.bump,
        Some(Bump {
            height: 0,
            scale: 0.02
        })
    );
    assert!(s.has_mirror());
    assert_eq!(
        s.objects[0].shape,
        Shape::Gltf(PathBuf::from("scenes/models/box.glb"))
    );
    assert_eq!(s.objects[0].scale, [1.0, 2.0, 3.0]);
    assert_eq!(s.objects[1].scale, [2.0; 3]);
    assert_eq!(s.objects[1].material, Some(2));
    assert_eq!(
        s.lights[0].kind,
        LightKind::Point {
            position: [0.0, 4.0, 0.0]
        }
    );
    assert_eq!(
        s.overlays[0],
        Overlay {
            image: 0,
            at: [-3, 7],
            op: LogicOp::Copy,
        }
    );
    assert_eq!(LogicOp::ALL.len(), 16);
    assert_eq!(LogicOp::Set as u32, 15);
}

/// (scene text, expected one-line error).
const BAD: &[(&str, &str)] = &[
    // TOML syntax.
    ("[output]\nwidth = 5.5.5\n", "scenes/a.toml:2:12: output.width: TOML syntax error: invalid float, expected nothing"),
    ("[output]\nwidth = 5\nwidth = 6\n", "scenes/a.toml:3:1: output.width: TOML syntax error: duplicate key"),
    ("[camera]\nfov_y = 45\n[camera]\n", "scenes/a.toml:3:2: camera: TOML syntax error: duplicate key"),
    ("[output]\nwidth = \n", "scenes/a.toml:2:9: output.width: TOML syntax error: string values must be quoted, expected literal string"),
    ("[output\nwidth = 5\n", "scenes/a.toml:1:8: TOML syntax error: unclosed table, expected `]`"),
    // Unknown keys, in tables, arrays of tables, inline tables, at the top.
    (
        "[output]\nwidth = 640\ncolour = \"rgba8\"\n",
        "scenes/a.toml:3:1: output.colour: unknown key (expected one of width, height, color, depth, samples, pattern, antialias, seed, background, transparency, sample_clamp)",
    ),
    ("[outptu]\n", "scenes/a.toml:1:2: outptu: unknown key (expected one of output, camera, ambient, lights, environment, fog, textures, materials, objects, overlays, filter, composite)"),
    (
        "[[materials]]\nname = \"a\"\nfilter = { mag = \"linear\", wrapp = \"clamp\" }\n",
        "scenes/a.toml:3:28: materials[0].filter.wrapp: unknown key (expected one of mag, min, mip, anisotropy, wrap, footprint)",
    ),
    (
        "[[objects]]\nmesh = \"cube\"\nmotion = { translate = [1, 0, 0], rotation = [0, 1, 0] }\n",
        "scenes/a.toml:3:35: objects[0].motion.rotation: unknown key (expected one of translate, rotate)",
    ),
    (
        "[[textures]]\nname = \"t\"\nprocedural = { kind = \"checker\", sise = 3 }\n",
        "scenes/a.toml:3:34: textures[0].procedural.sise: unknown key (expected one of kind, size, cells, colors)",
    ),
    (
        "[[materials]]\nname = \"a\"\nblend = { src = \"one\", dest = \"one\" }\n",
        "scenes/a.toml:3:24: materials[0].blend.dest: unknown key (expected one of src, dst, op)",
    ),
    // Wrong types.
    ("[output]\nwidth = \"640\"\n", "scenes/a.toml:2:1: output.width: wrong type: expected an integer >= 0, got string \"640\""),
    ("[output]\nantialias = 1\n", "scenes/a.toml:2:1: output.antialias: wrong type: expected true or false, got integer 1"),
    ("output = 3\n", "scenes/a.toml:1:1: output: wrong type: expected a table, got integer 3"),
    ("[camera]\nposition = [0, \"1\", 0]\n", "scenes/a.toml:2:16: camera.position[1]: wrong type: expected a number, got string \"1\""),
    ("[camera]\nposition = [0, 1]\n", "scenes/a.toml:2:1: camera.position: wrong length: expected an array of 3 numbers, got 2 elements"),
    ("[[lights]]\ncolor = [1, 1, 1, 1]\n", "scenes/a.toml:2:1: lights[0].color: wrong length: expected an array of 3 numbers, got 4 elements"),
    (
        "[[textures]]\nname = \"t\"\nprocedural = { colors = [[1, 1, 1], [0, 0]] }\n",
        "scenes/a.toml:3:37: textures[0].procedural.colors[1]: wrong length: expected an array of 3 numbers, got 2 elements",
    ),
    ("[[objects]]\nmesh = \"cube\"\nmotion = { translate = 1 }\n", "scenes/a.toml:3:12: objects[0].motion.translate: wrong type: expected an array of 3 numbers, got integer 1"),
    ("[materials]\nname = \"a\"\n", "scenes/a.toml:1:2: materials: wrong type: expected an array, got a table"),
    ("[[objects]]\nmesh = \"cube\"\nscale = \"big\"\n", "scenes/a.toml:3:1: objects[0].scale: wrong type: expected a number or an array of 3 numbers, got string \"big\""),
    ("[[objects]]\nmesh = \"cube\"\nscale = [1, 2]\n", "scenes/a.toml:3:1: objects[0].scale: wrong length: expected a number or an array of 3 numbers, got 2 elements"),
    ("[[textures]]\nname = \"t\"\npath = \"a.png\"\n[[overlays]]\nimage = \"t\"\nat = [1.5, 2]\n", "scenes/a.toml:6:7: overlays[0].at[0]: wrong type: expected an integer, got float 1.5"),
    ("[output]\nwidth = -5\n", "scenes/a.toml:2:1: output.width: out of range: expected an integer >= 0, got integer -5"),
    ("[output]\nseed = -1\n", "scenes/a.toml:2:1: output.seed: out of range: expected an integer >= 0, got integer -1"),
    ("[[lights]]\nkind = 3\n", "scenes/a.toml:2:1: lights[0].kind: wrong type: expected one of \"directional\", \"point\", got integer 3"),
    // Unknown strings list the allowed ones.
    ("[output]\ncolor = \"rgb8\"\n", "scenes/a.toml:2:1: output.color: unknown value \"rgb8\" (expected one of \"rgba8\", \"rgba16f\", \"rgba32f\")"),
    ("[[objects]]\nmesh = \"teapot\"\n", "scenes/a.toml:2:1: objects[0].mesh: unknown value \"teapot\" (expected one of \"plane\", \"quad\", \"cube\", \"sphere\", \"cylinder\", \"torus\")"),
    (
        "[[materials]]\nname = \"a\"\nblend = \"screen\"\n",
        "scenes/a.toml:3:1: materials[0].blend: unknown value \"screen\" (expected one of \"alpha\", \"additive\", \"multiply\" or a table { src, dst, op })",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { mip = \"trilinear\" }\n",
        "scenes/a.toml:3:12: materials[0].filter.mip: unknown value \"trilinear\" (expected one of \"none\", \"nearest\", \"linear\")",
    ),
    // NaN and infinities.
    (
        "[[materials]]\nname = \"a\"\n[[materials]]\nname = \"b\"\nshininess = nan\n",
        "scenes/a.toml:5:1: materials[1].shininess: must be finite and >= 0, got nan",
    ),
    ("[[objects]]\nmesh = \"cube\"\ntranslate = [0, nan, 0]\n", "scenes/a.toml:3:17: objects[0].translate[1]: must be finite, got nan"),
    ("[[lights]]\ndirection = [0, -inf, 0]\n", "scenes/a.toml:2:17: lights[0].direction[1]: must be finite, got -inf"),
    ("[camera]\nfar = inf\n", "scenes/a.toml:2:1: camera.far: must be finite, got inf"),
    ("[[objects]]\nmesh = \"cube\"\nscale = nan\n", "scenes/a.toml:3:1: objects[0].scale: must be finite and nonzero, got nan"),
    // A value too large for f32 becomes infinite.
    ("[camera]\naperture = 1e39\n", "scenes/a.toml:2:1: camera.aperture: must be finite and >= 0, got inf"),
    // Ranges.
    ("[output]\nwidth = 0\n", "scenes/a.toml:2:1: output.width: must be in 1..=16384, got 0"),
    ("[output]\nheight = 20000\n", "scenes/a.toml:2:1: output.height: must be in 1..=16384, got 20000"),
    ("[output]\nsamples = 0\n", "scenes/a.toml:2:1: output.samples: must be >= 1, got 0"),
    ("[output]\nbackground = [0, -1, 0]\n", "scenes/a.toml:2:18: output.background[1]: must be finite and >= 0, got -1"),
    ("[camera]\nfov_y = 180\n", "scenes/a.toml:2:1: camera.fov_y: must be in (0, 180) degrees, got 180"),
    ("[camera]\nfov_y = 0\n", "scenes/a.toml:2:1: camera.fov_y: must be in (0, 180) degrees, got 0"),
    ("[camera]\nnear = 0\n", "scenes/a.toml:2:1: camera.near: must be finite and > 0, got 0"),
    ("[camera]\nfar = 0.05\n", "scenes/a.toml:2:1: camera.far: must be > near (0.1), got 0.05"),
    ("[camera]\nnear = 200\n", "scenes/a.toml:2:1: camera.near: must be < far (100), got 200"),
    ("[camera]\naperture = -0.1\n", "scenes/a.toml:2:1: camera.aperture: must be finite and >= 0, got -0.1"),
    ("[camera]\nfocus_distance = 0\n", "scenes/a.toml:2:1: camera.focus_distance: must be finite and > 0, got 0"),
    ("[camera]\nshutter = [1, 0]\n", "scenes/a.toml:2:1: camera.shutter: must have shutter[0] <= shutter[1], got [1, 0]"),
    ("[camera]\nlook_at = [0, 1.5, 5]\n", "scenes/a.toml:2:1: camera.look_at: look_at must differ from position"),
    (
        "[camera]\nposition = [0, 5, 0]\nlook_at = [0, 0, 0]\n",
        "scenes/a.toml:1:2: camera.up: must not be parallel to the view direction (look_at - position = [0, -5, 0])",
    ),
    ("[camera]\nup = [0, 0, 0]\n", "scenes/a.toml:2:1: camera.up: must be nonzero"),
    ("[ambient]\ncolor = [0.1, 0.1, -0.1]\n", "scenes/a.toml:2:20: ambient.color[2]: must be finite and >= 0, got -0.1"),
    ("[[lights]]\nintensity = -1\n", "scenes/a.toml:2:1: lights[0].intensity: must be finite and >= 0, got -1"),
    ("[[lights]]\ndirection = [0, 0, 0]\n", "scenes/a.toml:2:1: lights[0].direction: must be nonzero"),
    ("[fog]\ndensity = -1\n", "scenes/a.toml:2:1: fog.density: must be finite and >= 0, got -1"),
    ("[fog]\nmode = \"linear\"\nstart = 30\n", "scenes/a.toml:3:1: fog.start: must be < end (20) for linear fog, got 30"),
    ("[fog]\nmode = \"linear\"\nend = 1\n", "scenes/a.toml:3:1: fog.end: must be > start (1) for linear fog, got 1"),
    (
        "[[materials]]\nname = \"a\"\nshininess = -2\n",
        "scenes/a.toml:3:1: materials[0].shininess: must be finite and >= 0, got -2",
    ),
    ("[[materials]]\nname = \"a\"\nopacity = 1.5\n", "scenes/a.toml:3:1: materials[0].opacity: must be in [0, 1], got 1.5"),
    ("[[materials]]\nname = \"a\"\nreflectivity = -0.5\n", "scenes/a.toml:3:1: materials[0].reflectivity: must be in [0, 1], got -0.5"),
    ("[[materials]]\nname = \"a\"\nmirror_size = 8\n", "scenes/a.toml:3:1: materials[0].mirror_size: must be in 16..=4096, got 8"),
    (
        "[[materials]]\nname = \"a\"\nfilter = { anisotropy = 32 }\n",
        "scenes/a.toml:3:12: materials[0].filter.anisotropy: must be in 1..=16, got 32",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { anisotropy = 0 }\n",
        "scenes/a.toml:3:12: materials[0].filter.anisotropy: must be in 1..=16, got 0",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { footprint = 17 }\n",
        "scenes/a.toml:3:12: materials[0].filter.footprint: must be 0 (off) or in 1..=16, got 17",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { mip = \"nearest\", footprint = 8 }\n",
        "scenes/a.toml:3:29: materials[0].filter.footprint: its taps are trilinear: needs mag, min and mip = \"linear\"",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { anisotropy = 4, footprint = 8 }\n",
        "scenes/a.toml:3:28: materials[0].filter.footprint: replaces the sampler's anisotropy: needs anisotropy = 1",
    ),
    (
        "[[materials]]\nname = \"a\"\nfilter = { footprint = -1 }\n",
        "scenes/a.toml:3:12: materials[0].filter.footprint: out of range: expected an integer >= 0, got integer -1",
    ),
    (
        "[[materials]]\nname = \"a\"\nmapping_scale = [2, 0]\n",
        "scenes/a.toml:3:21: materials[0].mapping_scale[1]: must be finite and nonzero, got 0",
    ),
    // The second mapping and the texture transform.
    (
        "[[materials]]\nname = \"a\"\nmapping = \"planar\"\nmapping_rule = \"center\"\n",
        "scenes/a.toml:4:1: materials[0].mapping_rule: unknown value \"center\" (expected one of \"intermediate_normal\", \"actual_normal\", \"centre\")",
    ),
    ("[[materials]]\nname = \"a\"\nmapping_rule = \"centre\"\n", "scenes/a.toml:3:1: materials[0].mapping_rule: mapping = \"uv\" has no second mapping: give a two-part mapping"),
    ("[[materials]]\nname = \"a\"\nmapping_transform = { offset = [1, 0] }\n", "scenes/a.toml:3:1: materials[0].mapping_transform: unknown key (expected one of name, shading, color, texture, mapping, mapping_rule, mapping_scale, mapping_offset, mapping_rotation, mapping_matrix, interpolation, filter, specular, shininess, bump, normal_map, reflect, reflectivity, mirror_size, lookup, opacity, blend, logic_op)"),
    ("[[materials]]\nname = \"a\"\nmapping_offset = [nan, 0]\n", "scenes/a.toml:3:19: materials[0].mapping_offset[0]: must be finite, got nan"),
    ("[[materials]]\nname = \"a\"\nmapping_rotation = inf\n", "scenes/a.toml:3:1: materials[0].mapping_rotation: must be finite, got inf"),
    ("[[materials]]\nname = \"a\"\nmapping_offset = [1, 2, 3]\n", "scenes/a.toml:3:1: materials[0].mapping_offset: wrong length: expected an array of 2 numbers, got 3 elements"),
    ("[[materials]]\nname = \"a\"\nmapping_matrix = [[1, 0], [0, 1]]\n", "scenes/a.toml:3:19: materials[0].mapping_matrix[0]: wrong length: expected an array of 3 numbers, got 2 elements"),
    ("[[materials]]\nname = \"a\"\nmapping_matrix = [[1, 0, 0], [0, nan, 0]]\n", "scenes/a.toml:3:34: materials[0].mapping_matrix[1][1]: must be finite, got nan"),
    ("[[materials]]\nname = \"a\"\nmapping_matrix = [[1, 2, 0], [2, 4, 0]]\n", "scenes/a.toml:3:1: materials[0].mapping_matrix: its linear part [[a, b], [d, e]] must be invertible (a e - b d != 0)"),
    (
        "[[materials]]\nname = \"a\"\nmapping_matrix = [[1, 0, 0], [0, 1, 0]]\nmapping_rotation = 30\n",
        "scenes/a.toml:3:1: materials[0].mapping_matrix: give either mapping_matrix or mapping_offset, mapping_rotation and mapping_scale, not both (this material also has mapping_rotation)",
    ),
    (
        "[[materials]]\nname = \"a\"\nmapping_scale = [2, 2]\nmapping_matrix = [[1, 0, 0], [0, 1, 0]]\n",
        "scenes/a.toml:4:1: materials[0].mapping_matrix: give either mapping_matrix or mapping_offset, mapping_rotation and mapping_scale, not both (this material also has mapping_scale)",
    ),
    ("[[objects]]\nmesh = \"cube\"\nscale = 0\n", "scenes/a.toml:3:1: objects[0].scale: must be finite and nonzero, got 0"),
    ("[[objects]]\nmesh = \"cube\"\nscale = [1, 0, 1]\n", "scenes/a.toml:3:13: objects[0].scale[1]: must be finite and nonzero, got 0"),
    (
        "[[textures]]\nname = \"t\"\nprocedural = { cells = 0 }\n",
        "scenes/a.toml:3:16: textures[0].procedural.cells: must be in 1..=256, got 0",
    ),
    (
        "[[materials]]\nname = \"a\"\nreflect = \"environment\"\n",
        "scenes/a.toml:3:1: materials[0].reflect: \"environment\" needs an [environment] table",
    ),
    // Missing and conflicting keys.
    ("[[lights]]\nkind = \"point\"\n", "scenes/a.toml:1:1: lights[0].position: missing (a point light needs a position)"),
    ("lights = [{ kind = \"point\" }]\n", "scenes/a.toml:1:11: lights[0].position: missing (a point light needs a position)"),
    ("[[lights]]\nposition = [0, 1, 0]\n", "scenes/a.toml:2:1: lights[0].position: only a point light has a position (this one is directional; add kind = \"point\")"),
    ("[[textures]]\npath = \"a.png\"\n", "scenes/a.toml:1:1: textures[0].name: missing (every texture needs a name)"),
    ("[[textures]]\nname = \"t\"\n", "scenes/a.toml:1:1: textures[0]: needs path or procedural"),
    (
        "[[textures]]\nname = \"t\"\npath = \"a.png\"\nprocedural = {}\n",
        "scenes/a.toml:4:1: textures[0].procedural: give either path or procedural, not both",
    ),
    (
        "[[textures]]\nname = \"t\"\nprocedural = { kind = \"dimples\", colors = [[1, 1, 1], [0, 0, 0]] }\n",
        "scenes/a.toml:3:34: textures[0].procedural.colors: only kind = \"checker\" has colors",
    ),
    ("[[textures]]\nname = \"t\"\npath = \"a.bmp\"\n", "scenes/a.toml:3:1: textures[0].path: unsupported file type \".bmp\" (expected .png, .jpg, .jpeg, .exr, .hdr, .ktx, .ktx2)"),
    ("[[textures]]\nname = \"t\"\nprocedural = { kind = \"checker\" }\nmipmaps = \"sometimes\"\n", "scenes/a.toml:4:1: textures[0].mipmaps: unknown value \"sometimes\" (expected true, false or \"file\")"),
    ("[[textures]]\nname = \"t\"\nprocedural = { kind = \"checker\" }\nmipmaps = \"file\"\n", "scenes/a.toml:4:1: textures[0].mipmaps: a procedural texture stores no mip levels: use true to generate them"),
    ("[[textures]]\nname = \"t\"\nprocedural = { kind = \"checker\" }\nchannel = \"alpha\"\n", "scenes/a.toml:4:1: textures[0].channel: unknown value \"alpha\" (expected one of \"r\", \"g\", \"b\", \"a\")"),
    (
        "[[textures]]\nname = \"t\"\npath = \"a.png\"\n[[textures]]\nname = \"t\"\npath = \"b.png\"\n",
        "scenes/a.toml:5:1: textures[1].name: duplicate name \"t\" (also textures[0].name)",
    ),
    ("[[objects]]\nmesh = \"cube\"\ngltf = \"a.glb\"\n", "scenes/a.toml:3:1: objects[0].gltf: give either mesh or gltf, not both"),
    ("\n[[objects]]\nmaterial = \"m\"\n", "scenes/a.toml:2:1: objects[0]: needs mesh or gltf"),
    ("[[objects]]\ngltf = \"a.obj\"\n", "scenes/a.toml:2:1: objects[0].gltf: unsupported file type \".obj\" (expected .gltf, .glb)"),
    ("[environment]\nshow = true\n", "scenes/a.toml:1:2: environment: needs one of cube, equirect, sphere, color, sky"),
    (
        "[environment]\ncube = \"a.exr\"\ncolor = [1, 1, 1]\n",
        "scenes/a.toml:3:1: environment.color: give only one of cube, equirect, sphere, color, sky (cube is also given)",
    ),
    ("[environment]\ncube = [\"a.png\", \"b.png\"]\n", "scenes/a.toml:2:1: environment.cube: wrong length: expected a file name or an array of 6 file names (+X, -X, +Y, -Y, +Z, -Z), got 2 elements"),
    (
        "[[materials]]\nname = \"a\"\nbump = { scale = 0.1 }\n",
        "scenes/a.toml:3:1: materials[0].bump.height: missing (a bump needs a height texture)",
    ),
    // Names that do not exist.
    ("[[materials]]\nname = \"a\"\ntexture = \"nope\"\n", "scenes/a.toml:3:1: materials[0].texture: no texture named \"nope\" (there are no textures)"),
    (
        "[[textures]]\nname = \"t\"\npath = \"a.png\"\n[[materials]]\nname = \"a\"\nnormal_map = \"n\"\n",
        "scenes/a.toml:6:1: materials[0].normal_map: no texture named \"n\" (textures: \"t\")",
    ),
    (
        "[[materials]]\nname = \"a\"\nbump = { height = \"h\" }\n",
        "scenes/a.toml:3:10: materials[0].bump.height: no texture named \"h\" (there are no textures)",
    ),
    ("[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\n", "scenes/a.toml:3:1: objects[0].material: no material named \"m\" (there are no materials)"),
    ("[[overlays]]\nimage = \"c\"\n", "scenes/a.toml:2:1: overlays[0].image: no texture named \"c\" (there are no textures)"),
    (
        "[[overlays]]\nop = \"xor\"\n",
        "scenes/a.toml:1:1: overlays[0].image: no texture named \"cursor\" (the default; name one with image = \"...\")",
    ),
];

#[test]
fn bad_scenes_give_one_line_errors_at_the_key() {
    let mut failures = Vec::new();
    for (text, expected) in BAD {
        let got = err(text);
        if got != *expected {
            failures.push(format!(
                "  scene {text:?}\n    expected {expected}\n    got      {got}"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} wrong:\n{}",
        failures.len(),
        BAD.len(),
        failures.join("\n")
    );
}

#[test]
fn the_default_overlay_image_is_cursor() {
    let s = parse("[[textures]]\nname = \"cursor\"\nprocedural = {}\n[[overlays]]\n").unwrap();
    assert_eq!(s.overlays[0].image, 0);
    assert_eq!(s.overlays[0].at, [16, 16]);
    assert_eq!(s.overlays[0].op, LogicOp::Xor);
}

#[test]
fn error_kinds() {
    let kind = |t: &str| parse(t).unwrap_err().kind;
    assert_eq!(kind("[output\n"), ErrorKind::Syntax);
    assert_eq!(kind("[output]\nx = 1\n"), ErrorKind::UnknownKey);
    assert_eq!(kind("[output]\nwidth = \"x\"\n"), ErrorKind::WrongType);
    assert_eq!(kind("[output]\nwidth = 0\n"), ErrorKind::Range);
    assert_eq!(
        kind("[[objects]]\nmesh = \"cube\"\nmaterial = \"m\"\n"),
        ErrorKind::Reference
    );
    assert_eq!(
        kind("[[objects]]\nmesh = \"cube\"\ngltf = \"a.glb\"\n"),
        ErrorKind::Conflict
    );
    assert_eq!(kind("[[objects]]\n"), ErrorKind::MissingKey);
    let e = parse_str(
        "[[textures]]\nname = \"t\"\npath = \"textures/x.png\"\n",
        Path::new(FILE),
    )
    .unwrap_err();
    assert_eq!(e.kind, ErrorKind::FileNotFound);
}

#[test]
fn missing_files_are_named_by_key() {
    let e = parse_str(
        "[[textures]]\nname = \"t\"\npath = \"textures/x.png\"\n",
        Path::new(FILE),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:3:1: textures[0].path: file not found: textures/x.png (looked for scenes/textures/x.png)"
    );
    let e = parse_str("[[objects]]\ngltf = \"m/box.glb\"\n", Path::new("a.toml")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "a.toml:2:1: objects[0].gltf: file not found: m/box.glb"
    );
    let e = parse_str(
        "[environment]\ncube = [\"px.png\", \"nx.png\", \"py.png\", \"ny.png\", \"pz.png\", \"nz.png\"]\n",
        Path::new("a.toml"),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "a.toml:2:9: environment.cube[0]: file not found: px.png"
    );
}

/// A scratch directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("specula-scene-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn load_resolves_paths_against_the_scene_directory() {
    let dir = TempDir::new("load");
    std::fs::create_dir_all(dir.0.join("textures")).unwrap();
    std::fs::write(dir.0.join("textures/x.png"), b"not really a png").unwrap();
    std::fs::write(dir.0.join("sky.hdr"), b"").unwrap();
    let scene_path = dir.0.join("s.toml");
    std::fs::write(
        &scene_path,
        "[environment]\nequirect = \"sky.hdr\"\n[[textures]]\nname = \"t\"\npath = \"textures/x.png\"\n",
    )
    .unwrap();
    let s = load(&scene_path).unwrap();
    assert_eq!(s.path, scene_path);
    assert_eq!(
        s.textures[0].source,
        TextureSource::Path(dir.0.join("textures/x.png"))
    );
    let env = s.environment.as_ref().unwrap();
    assert_eq!(
        env.source,
        EnvironmentSource::Equirect(dir.0.join("sky.hdr"))
    );
    assert_eq!(env.source.layout(), Some(Lookup::Latlong));

    let missing = dir.0.join("none.toml");
    let e = load(&missing).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Io);
    let line = e.to_string();
    assert!(
        line.starts_with(&format!(
            "{}: cannot read the scene file: ",
            missing.display()
        )),
        "{line}"
    );
    assert!(!line.contains('\n'));
}

#[test]
fn device_limits_name_the_key() {
    let s = parse(
        "[output]\nwidth = 4096\n[[materials]]\nname = \"a\"\nfilter = { anisotropy = 16 }\n[[textures]]\nname = \"t\"\nprocedural = { size = 8192 }\n",
    )
    .unwrap();
    let big = DeviceLimits {
        max_image_dimension_2d: 16384,
        max_sampler_anisotropy: 16.0,
        max_framebuffer_width: 16384,
        max_framebuffer_height: 16384,
    };
    check_limits(&s, &big).unwrap();
    let e = check_limits(
        &s,
        &DeviceLimits {
            max_image_dimension_2d: 2048,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(e.kind, ErrorKind::DeviceLimit);
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:2:1: output.width: 4096 exceeds the device's limit 2048 (maxImageDimension2D)"
    );
    let e = check_limits(
        &s,
        &DeviceLimits {
            max_framebuffer_width: 4000,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:2:1: output.width: 4096 exceeds the device's limit 4000 (maxFramebufferWidth)"
    );
    // Height left out: the error points at its table.
    let e = check_limits(
        &s,
        &DeviceLimits {
            max_framebuffer_height: 300,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:1:2: output.height: 360 exceeds the device's limit 300 (maxFramebufferHeight)"
    );
    let e = check_limits(
        &s,
        &DeviceLimits {
            max_sampler_anisotropy: 1.0,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:5:12: materials[0].filter.anisotropy: 16 exceeds the device's limit 1 (maxSamplerAnisotropy)"
    );
    let e = check_limits(
        &s,
        &DeviceLimits {
            max_image_dimension_2d: 4096,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:8:16: textures[0].procedural.size: 8192 exceeds the device's limit 4096 (maxImageDimension2D)"
    );
    // Nothing in the file at all: no position, still the key.
    let empty = parse("").unwrap();
    let e = check_limits(
        &empty,
        &DeviceLimits {
            max_framebuffer_width: 100,
            ..big
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenes/a.toml: output.width: 640 exceeds the device's limit 100 (maxFramebufferWidth)"
    );
}

#[test]
fn error_at_places_later_errors() {
    let s = example();
    let e = s.error_at("textures[0].path", "not a PNG");
    assert_eq!(
        e.to_string(),
        "scenes/a.toml:54:1: textures[0].path: not a PNG"
    );
    let e = s.error_at("materials[0].normal_map", "x");
    assert_eq!(
        e.pos,
        Some(Pos {
            line: 59,
            column: 1
        }),
        "a key left out points at its table"
    );
}

#[test]
fn builtin_material_default_is_white_phong() {
    let m = Material::default();
    assert_eq!(m.shading, Shading::Phong);
    assert_eq!(m.color, [1.0; 3]);
    assert_eq!(m.texture, None);
    assert!(!m.is_translucent());
}

#[test]
fn texture_transform_composes_offset_rotation_scale_as_khr_texture_transform() {
    let m = parse(
        "[[materials]]\nname = \"a\"\nmapping_offset = [0.5, -0.25]\nmapping_rotation = 30\n\
         mapping_scale = [2, 3]\n",
    )
    .unwrap()
    .materials
    .remove(0);
    let [[a, b, c], [d, e, f]] = m.texture_transform();
    // glTF's own composition of the same transform (radians), applied to a few (s, t).
    let gltf = crate::scene::UvTransform {
        offset: [0.5, -0.25],
        rotation: 30f32.to_radians(),
        scale: [2.0, 3.0],
    };
    for st in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.3, -0.7]] {
        let [u, v] = gltf.apply(st);
        let (mu, mv) = (a * st[0] + b * st[1] + c, d * st[0] + e * st[1] + f);
        assert!(
            (u - mu).abs() < 2e-6 && (v - mv).abs() < 2e-6,
            "{st:?}: {u} {v} vs {mu} {mv}"
        );
    }
    // Counter-clockwise with v down: +s turns towards -v.
    assert!(d < 0.0 && b > 0.0);
    // mapping_scale alone is exactly that diagonal; the default is the identity.
    let scaled = Material {
        mapping_scale: [2.0, 0.5],
        ..Material::default()
    };
    assert_eq!(
        scaled.texture_transform(),
        [[2.0, 0.0, 0.0], [-0.0, 0.5, 0.0]]
    );
    assert_eq!(
        Material::default().texture_transform(),
        [[1.0, 0.0, 0.0], [-0.0, 1.0, 0.0]]
    );
    // The six coefficients are taken as written.
    let rows = parse("[[materials]]\nname = \"a\"\nmapping_matrix = [[1, 2, 3], [4, 5, 6]]\n")
        .unwrap()
        .materials[0]
        .texture_transform();
    assert_eq!(rows, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
}

#[test]
fn mapping_rule_defaults_to_each_mappings_own() {
    let rule = |text: &str| parse(text).unwrap().materials[0].rule();
    let m = |mapping: &str, extra: &str| {
        format!("[[materials]]\nname = \"a\"\nmapping = \"{mapping}\"\n{extra}")
    };
    assert_eq!(rule(&m("uv", "")), None);
    assert_eq!(
        rule(&m("planar", "")),
        Some(MappingRule::IntermediateNormal)
    );
    assert_eq!(
        rule(&m("cylindrical", "")),
        Some(MappingRule::IntermediateNormal)
    );
    assert_eq!(rule(&m("spherical", "")), Some(MappingRule::Centre));
    assert_eq!(rule(&m("box", "")), Some(MappingRule::ActualNormal));
    for r in MappingRule::ALL {
        let extra = format!("mapping_rule = \"{r}\"\n");
        assert_eq!(rule(&m("cylindrical", &extra)), Some(*r));
    }
}
