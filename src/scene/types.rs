//! The validated scene: plain data, names resolved to indices, paths resolved
//! against the scene file's directory.
//!
//! Every type mirrors a table of `shared/SCENE-FORMAT.md`; the defaults noted on
//! the fields are the contract's. Angles are degrees, colours linear RGB.

use std::path::PathBuf;

use crate::scene::error::SceneError;
use crate::scene::spans::SpanMap;

/// Declares a `Copy` enum whose values are spelled as fixed strings in the scene
/// file, with `NAMES`, `as_str`, `from_name`, `Display` and a serde impl whose
/// error for an unknown string lists the allowed ones.
macro_rules! string_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $var:ident = $s:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $var),+ }

        impl $name {
            /// Every value, in the order the contract lists them.
            pub const ALL: &'static [$name] = &[$($name::$var),+];
            /// The spelling of every value in the scene file, in the order of `ALL`.
            pub const NAMES: &'static [&'static str] = &[$($s),+];

            /// The scene-file spelling.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$var => $s),+ }
            }

            /// The value spelled `s` in a scene file.
            pub fn from_name(s: &str) -> Option<Self> {
                match s { $($s => Some($name::$var),)+ _ => None }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl serde::de::Visitor<'_> for V {
                    type Value = $name;
                    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                        f.write_str("one of ")?;
                        f.write_str(&quoted_list($name::NAMES))
                    }
                    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<$name, E> {
                        $name::from_name(v).ok_or_else(|| {
                            E::custom(format!(
                                "unknown value {:?} (expected one of {})",
                                v,
                                quoted_list($name::NAMES)
                            ))
                        })
                    }
                }
                d.deserialize_str(V)
            }
        }
    };
}

/// `"a", "b", "c"`: the allowed spellings for messages.
pub(crate) fn quoted_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

string_enum! {
    /// `output.color`: the format of the shading target.
    ColorFormat { Rgba8 = "rgba8", Rgba16f = "rgba16f", Rgba32f = "rgba32f" }
}
string_enum! {
    /// `output.depth`: the depth buffer's format.
    DepthFormat { D16 = "d16", D24 = "d24", D32f = "d32f" }
}
string_enum! {
    /// `output.pattern`: how lens, time and sub-pixel samples are placed.
    SamplePattern { Random = "random", Stratified = "stratified", Halton = "halton", R2 = "r2", Sobol = "sobol", Fibonacci = "fibonacci" }
}
string_enum! {
    /// `output.transparency`: how translucent draws are composited.
    Transparency { Sorted = "sorted", Weighted = "weighted" }
}
string_enum! {
    /// `environment.cube_layout`: how a single-file cube is laid out and oriented. `openexr`:
    /// OpenEXR's vertical strip (the default for an EXR); `opengl`: faces +X -X +Y -Y +Z -Z
    /// each in OpenGL's (= Vulkan's) orientation, as a 1:6 or 6:1 strip or a 4:3 or 3:4 cross.
    CubeLayout { OpenExr = "openexr", OpenGl = "opengl" }
}
string_enum! {
    /// `fog.mode`.
    FogMode { Linear = "linear", Exp = "exp", Exp2 = "exp2" }
}
string_enum! {
    /// `fog.distance`: radial (eye distance) or eye-space depth.
    FogDistance { Radial = "radial", Depth = "depth" }
}
string_enum! {
    /// `textures[].color_space`: how stored texel values are read.
    ColorSpace { Srgb = "srgb", Linear = "linear" }
}
string_enum! {
    /// `textures[].channel`: the one channel of the file the texture holds.
    Channel { R = "r", G = "g", B = "b", A = "a" }
}
string_enum! {
    /// `textures[].procedural.kind`.
    ProceduralKind { Checker = "checker", Dimples = "dimples" }
}
string_enum! {
    /// `materials[].shading`.
    Shading { Phong = "phong", Unlit = "unlit" }
}
string_enum! {
    /// `materials[].mapping`: how (s, t) are made.
    Mapping { Uv = "uv", Planar = "planar", Cylindrical = "cylindrical", Spherical = "spherical", Box = "box" }
}
string_enum! {
    /// `materials[].mapping_rule`: the two-part mapping's second step, from the actual surface
    /// to the intermediate one (README "The second mapping").
    MappingRule {
        IntermediateNormal = "intermediate_normal",
        ActualNormal = "actual_normal",
        Centre = "centre",
    }
}
string_enum! {
    /// `[filter] kernel`: the named kernels of the accumulation-buffer image filter.
    FilterKernel { Blur3 = "blur3", Gauss5 = "gauss5", Sharpen = "sharpen", Edge = "edge" }
}
string_enum! {
    /// `composite[].op`: glAccum's operations (RETURN only last).
    CompositeOp { Accum = "accum", Load = "load", Mult = "mult", Add = "add", Return = "return" }
}
string_enum! {
    /// `materials[].interpolation` of texture coordinates.
    Interpolation { Perspective = "perspective", Affine = "affine" }
}
string_enum! {
    /// `filter.mag` and `filter.min`.
    FilterMode { Nearest = "nearest", Linear = "linear" }
}
string_enum! {
    /// `filter.mip`.
    MipFilter { None = "none", Nearest = "nearest", Linear = "linear" }
}
string_enum! {
    /// `filter.wrap` (both directions).
    WrapMode { Repeat = "repeat", Mirror = "mirror", Clamp = "clamp" }
}
string_enum! {
    /// `materials[].reflect`.
    Reflect { None = "none", Environment = "environment", Mirror = "mirror" }
}
string_enum! {
    /// `materials[].lookup`: how the reflection vector reads a map.
    Lookup { Cube = "cube", Sphere = "sphere", Latlong = "latlong" }
}
string_enum! {
    /// The string form of `materials[].blend`.
    BlendPreset { Alpha = "alpha", Additive = "additive", Multiply = "multiply" }
}
string_enum! {
    /// A blend factor, named as Vulkan's `VkBlendFactor` in lower case.
    BlendFactor {
        Zero = "zero", One = "one",
        SrcColor = "src_color", OneMinusSrcColor = "one_minus_src_color",
        DstColor = "dst_color", OneMinusDstColor = "one_minus_dst_color",
        SrcAlpha = "src_alpha", OneMinusSrcAlpha = "one_minus_src_alpha",
        DstAlpha = "dst_alpha", OneMinusDstAlpha = "one_minus_dst_alpha",
    }
}
string_enum! {
    /// A blend operation, named as Vulkan's `VkBlendOp` in lower case.
    BlendOp { Add = "add", Subtract = "subtract", ReverseSubtract = "reverse_subtract", Min = "min", Max = "max" }
}
string_enum! {
    /// The 16 logic operations, in the contract's order, which is Vulkan's
    /// `VkLogicOp` order: `op as u32` is the Vulkan value.
    LogicOp {
        Clear = "clear", And = "and", AndReverse = "and_reverse", Copy = "copy",
        AndInverted = "and_inverted", NoOp = "no_op", Xor = "xor", Or = "or",
        Nor = "nor", Equivalent = "equivalent", Invert = "invert", OrReverse = "or_reverse",
        CopyInverted = "copy_inverted", OrInverted = "or_inverted", Nand = "nand", Set = "set",
    }
}
string_enum! {
    /// `objects[].mesh`: the built-in meshes (see `mesh.rs` for their geometry).
    MeshKind { Plane = "plane", Quad = "quad", Cube = "cube", Sphere = "sphere", Cylinder = "cylinder", Torus = "torus" }
}
string_enum! {
    /// `lights[].kind`.
    LightKindName { Directional = "directional", Point = "point" }
}

/// A whole scene, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The scene file (as given to `load`/`parse_str`); errors name it.
    pub path: PathBuf,
    pub output: Output,
    pub camera: Camera,
    pub ambient: Ambient,
    /// `[[lights]]`; none unless given.
    pub lights: Vec<Light>,
    /// `[environment]`; absent unless given.
    pub environment: Option<Environment>,
    /// `[fog]`; absent unless given.
    pub fog: Option<Fog>,
    pub textures: Vec<Texture>,
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    pub overlays: Vec<Overlay>,
    /// `[filter]`: the image convolved by the accumulation buffer; absent unless given.
    pub filter: Option<ImageFilter>,
    /// `[[composite]]`: renders combined by the accumulation buffer; none unless given.
    pub composite: Vec<CompositeStep>,
    /// Where each key (and array element) was written: for errors found after
    /// parsing (device limits, asset decoding) through [`Scene::error_at`].
    pub spans: SpanMap,
}

/// `[filter]`'s kernel (`image_filter` makes the named ones and the taps): a square of odd
/// side `size`, row-major from the top-left tap (dy = -r, dx = -r).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageFilter {
    pub size: u32,
    pub weights: Vec<f32>,
}

/// One `[[composite]]` entry (`composite`).
#[derive(Clone, Debug, PartialEq)]
pub struct CompositeStep {
    pub op: CompositeOp,
    /// The scale of accum, load, mult and return; 1.
    pub weight: f32,
    /// The constant `add` adds; [0, 0, 0, 0].
    pub value: [f32; 4],
    /// `key=value` overrides of this step's render.
    pub sets: Vec<String>,
    /// The render of an accum or load step: the scene with `sets` applied, built by the
    /// parser with the file (`parse`).
    pub scene: Option<Box<Scene>>,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Pixels; 640. 1..=16384 (and the device's limit, see `check_limits`).
    pub width: u32,
    /// Pixels; 360.
    pub height: u32,
    /// Shading target; rgba16f.
    pub color: ColorFormat,
    /// Depth buffer; d32f.
    pub depth: DepthFormat,
    /// Accumulation samples; 1.
    pub samples: u32,
    /// halton.
    pub pattern: SamplePattern,
    /// Jitter sub-pixel positions across samples; true.
    pub antialias: bool,
    /// 0.
    pub seed: u64,
    /// Where nothing is drawn and no environment is shown; black.
    pub background: [f32; 3],
    /// Translucent draws sorted back to front (exact "alpha" blending) or McGuire and
    /// Bavoil's weighted blended order-independent approximation; sorted.
    pub transparency: Transparency,
    /// Each sample's colour clamped to at most this (per channel) before it is accumulated:
    /// biased, but no lone sample that sees the sun speckles a silhouette; absent: off. > 0.
    pub sample_clamp: Option<f32>,
}

/// `[camera]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// [0, 1.5, 5].
    pub position: [f32; 3],
    /// [0, 0.5, 0]; differs from `position`.
    pub look_at: [f32; 3],
    /// [0, 1, 0]; not parallel to the view direction.
    pub up: [f32; 3],
    /// Full vertical field of view in degrees, in (0, 180); 45.
    pub fov_y: f32,
    /// 0 < near < far; 0.1.
    pub near: f32,
    /// 100.
    pub far: f32,
    /// Lens radius, >= 0; 0 is a pinhole.
    pub aperture: f32,
    /// Distance of the plane in focus along the view axis, > 0; 5.
    pub focus_distance: f32,
    /// Time interval sampled for motion blur, `shutter[0] <= shutter[1]`; `[0, 1]`.
    pub shutter: [f32; 2],
}

/// `[ambient]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Ambient {
    /// [0.05, 0.05, 0.05].
    pub color: [f32; 3],
}

/// One `[[lights]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// [1, 1, 1].
    pub color: [f32; 3],
    /// >= 0; 1.
    pub intensity: f32,
}

/// A light's kind with the data only it has.
#[derive(Clone, Debug, PartialEq)]
pub enum LightKind {
    /// `direction`: the direction light travels (nonzero, not normalised);
    /// default [-0.3, -1, -0.2].
    Directional { direction: [f32; 3] },
    /// `position` is required for a point light. Falloff 1/d^2.
    Point { position: [f32; 3] },
}

/// `[environment]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    pub source: EnvironmentSource,
    /// Draw it as the background; true.
    pub show: bool,
}

/// Exactly one of `cube`, `equirect`, `sphere`, `color`.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvironmentSource {
    /// `cube = [px, nx, py, ny, pz, nz]`: six images, Vulkan's face order.
    Cube6([PathBuf; 6]),
    /// `cube = "env.exr"`: one image laid out as `cube_layout` says; without it, six faces
    /// stacked vertically in OpenEXR's layout (an EXR), or a KTX cube map.
    CubeFile(PathBuf, Option<CubeLayout>),
    /// `equirect = "sky.exr"`: a latitude-longitude map.
    Equirect(PathBuf),
    /// `sphere = "probe.png"`: a sphere map.
    Sphere(PathBuf),
    /// `color = [r, g, b]`: one colour in every direction.
    Color([f32; 3]),
    /// `sky = { ... }`: a procedural sky, made into a lat-long map on the CPU at load time.
    Sky(Sky),
}

/// `[environment] sky`: a gradient from the horizon up to the zenith (and down to the
/// ground) with a sun disc; `envmap::sky` evaluates it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    pub zenith: [f32; 3],
    pub horizon: [f32; 3],
    pub ground: [f32; 3],
    /// Towards the sun (normalised when evaluated); not the direction light travels.
    pub sun_direction: [f32; 3],
    /// The sun disc's angular diameter, degrees.
    pub sun_size: f32,
    /// The disc's radiance: `sun_color * sun_intensity`, added to the gradient.
    pub sun_intensity: f32,
    pub sun_color: [f32; 3],
    /// The lat-long map's width; its height is half of it.
    pub resolution: u32,
}

impl EnvironmentSource {
    /// The map's own layout, which a material's `lookup` defaults to
    /// (`None` for a constant colour, which every lookup reads alike).
    pub fn layout(&self) -> Option<Lookup> {
        match self {
            EnvironmentSource::Cube6(_) | EnvironmentSource::CubeFile(..) => Some(Lookup::Cube),
            EnvironmentSource::Equirect(_) | EnvironmentSource::Sky(_) => Some(Lookup::Latlong),
            EnvironmentSource::Sphere(_) => Some(Lookup::Sphere),
            EnvironmentSource::Color(_) => None,
        }
    }

    /// The files this source reads.
    pub fn files(&self) -> Vec<&PathBuf> {
        match self {
            EnvironmentSource::Cube6(faces) => faces.iter().collect(),
            EnvironmentSource::CubeFile(p, _)
            | EnvironmentSource::Equirect(p)
            | EnvironmentSource::Sphere(p) => vec![p],
            EnvironmentSource::Color(_) | EnvironmentSource::Sky(_) => Vec::new(),
        }
    }
}

/// `[fog]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Fog {
    /// exp2.
    pub mode: FogMode,
    /// [0.7, 0.7, 0.8].
    pub color: [f32; 3],
    /// >= 0; 0.05 (exp, exp2).
    pub density: f32,
    /// 1 (linear; start < end).
    pub start: f32,
    /// 20 (linear).
    pub end: f32,
    /// radial.
    pub distance: FogDistance,
}

/// One `[[textures]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Unique among the textures.
    pub name: String,
    pub source: TextureSource,
    /// srgb.
    pub color_space: ColorSpace,
    /// `mipmaps`: true (generate a chain on the GPU), false, or "file" (the file's own
    /// levels, uploaded as stored); true.
    pub mipmaps: Mipmaps,
    /// `channel`: the texture is this one channel of the file (a height in alpha); None, all.
    pub channel: Option<Channel>,
}

/// `textures[].mipmaps`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mipmaps {
    /// `false`: level 0 only.
    Off,
    /// `true`: generated from level 0 (blits, or the CPU box filter).
    Generate,
    /// `"file"`: the levels the file stores (KTX, KTX2, EXR mipmaps), no mip pass.
    File,
}

impl Mipmaps {
    /// Whether the texture has levels past 0 (where a material's filter uses them).
    pub fn any(self) -> bool {
        self != Mipmaps::Off
    }
}

/// Exactly one of `path` and `procedural`.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureSource {
    /// `path`: a PNG, JPEG, EXR (or Radiance HDR) file, resolved against the
    /// scene file's directory.
    Path(PathBuf),
    /// `procedural = { kind = "checker", size, cells, colors }`: a `size` x
    /// `size` image of `cells` x `cells` squares, `colors[0]` in the top-left
    /// one, alternating. Defaults 256, 8, `[[1,1,1],[0,0,0]]`.
    Checker {
        size: u32,
        cells: u32,
        colors: [[f32; 3]; 2],
    },
    /// `procedural = { kind = "dimples", size, cells }`: a height map (all
    /// channels equal, alpha 1) of `cells` x `cells` round dimples, 1 on the
    /// flat land between them, down to 0 at each dimple's centre — an orange's
    /// skin, for `bump`. Defaults 512, 48.
    Dimples { size: u32, cells: u32 },
}

/// One `[[materials]]` entry. `Material::default()` is every key's default
/// (white Phong, specular 0.5, shininess 32, no texture): the material of an
/// object that names none.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Unique among the materials (empty for `Material::default()`).
    pub name: String,
    /// phong.
    pub shading: Shading,
    /// Multiplies the texture; white.
    pub color: [f32; 3],
    /// Index into `Scene::textures`; none unless given.
    pub texture: Option<usize>,
    /// uv.
    pub mapping: Mapping,
    /// The second mapping's rule; `None`, the mapping's own default
    /// ([`Mapping::default_rule`]).
    pub mapping_rule: Option<MappingRule>,
    /// Multiplies (s, t), whatever the mapping; each component finite and
    /// nonzero; [1, 1]. The S of the texture transform T * R * S.
    pub mapping_scale: [f32; 2],
    /// The texture transform's T: added after the rotation; [0, 0].
    pub mapping_offset: [f32; 2],
    /// The texture transform's R, degrees, as glTF's KHR_texture_transform turns (u, v); 0.
    pub mapping_rotation: f32,
    /// The texture transform as the lecture's linear map, rows (a, b, c) and (d, e, f):
    /// u = a s + b t + c, v = d s + e t + f. Given instead of offset, rotation and scale.
    pub mapping_matrix: Option<[[f32; 3]; 2]>,
    /// perspective.
    pub interpolation: Interpolation,
    pub filter: Filter,
    /// [0.5, 0.5, 0.5].
    pub specular: [f32; 3],
    /// >= 0; 32.
    pub shininess: f32,
    /// none unless given.
    pub bump: Option<Bump>,
    /// Index into `Scene::textures` of a tangent-space normal map.
    pub normal_map: Option<usize>,
    /// none.
    pub reflect: Reflect,
    /// In [0, 1]; 0.
    pub reflectivity: f32,
    /// `reflect = "mirror"`: the pre-pass image size, 0 (the default) to follow the mirror's
    /// size on screen; else the cube face size of a curved mirror, or the longer side of a
    /// flat mirror's image (its aspect kept). In [16, 4096] (within every device's limits).
    pub mirror_size: u32,
    /// `None`: the environment's own layout (`EnvironmentSource::layout`).
    pub lookup: Option<Lookup>,
    /// In [0, 1]; 1.
    pub opacity: f32,
    /// The `alpha` preset unless given.
    pub blend: Blend,
    /// Whether `blend` was written in the file (a blend given explicitly makes
    /// the material translucent even at opacity 1).
    pub blend_explicit: bool,
    /// none unless given.
    pub logic_op: Option<LogicOp>,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: String::new(),
            shading: Shading::Phong,
            color: [1.0; 3],
            texture: None,
            mapping: Mapping::Uv,
            mapping_rule: None,
            mapping_scale: [1.0, 1.0],
            mapping_offset: [0.0, 0.0],
            mapping_rotation: 0.0,
            mapping_matrix: None,
            interpolation: Interpolation::Perspective,
            filter: Filter::default(),
            specular: [0.5; 3],
            shininess: 32.0,
            bump: None,
            normal_map: None,
            reflect: Reflect::None,
            reflectivity: 0.0,
            mirror_size: 0,
            lookup: None,
            opacity: 1.0,
            blend: Blend::ALPHA,
            blend_explicit: false,
            logic_op: None,
        }
    }
}

impl Mapping {
    /// The rule each mapping used before `mapping_rule` existed: the plane and the cylinder
    /// along their own normals, the sphere from its centre (the same thing for a sphere), the
    /// box by the actual normal's face.
    pub fn default_rule(self) -> Option<MappingRule> {
        match self {
            Mapping::Uv => None,
            Mapping::Planar | Mapping::Cylindrical => Some(MappingRule::IntermediateNormal),
            Mapping::Spherical => Some(MappingRule::Centre),
            Mapping::Box => Some(MappingRule::ActualNormal),
        }
    }
}

impl Material {
    /// The second mapping's rule this material's mapping uses (`None` for `uv`).
    pub fn rule(&self) -> Option<MappingRule> {
        match self.mapping {
            Mapping::Uv => None,
            _ => self.mapping_rule.or(self.mapping.default_rule()),
        }
    }

    /// The texture transform as rows (a, b, c), (d, e, f): `mapping_matrix`, or T * R * S
    /// from `mapping_offset`, `mapping_rotation` and `mapping_scale` in KHR_texture_transform's
    /// order and sense (R = [[cos, sin], [-sin, cos]]: counter-clockwise with v down).
    pub fn texture_transform(&self) -> [[f32; 3]; 2] {
        if let Some(m) = self.mapping_matrix {
            return m;
        }
        let [sx, sy] = self.mapping_scale;
        let [ox, oy] = self.mapping_offset;
        // No rotation is exactly the scale (sin 0 = 0, cos 0 = 1): the identity stays bit-exact.
        let (s, c) = (self.mapping_rotation as f64).to_radians().sin_cos();
        let (s, c) = (s as f32, c as f32);
        [[c * sx, s * sy, ox], [-s * sx, c * sy, oy]]
    }

    /// Drawn after the opaque objects, sorted back to front, blended:
    /// `opacity < 1` or a `blend` written in the file.
    pub fn is_translucent(&self) -> bool {
        self.opacity < 1.0 || self.blend_explicit
    }

    /// The layout the reflection vector reads `env` with: `lookup`, or the
    /// environment's own.
    pub fn lookup_for(&self, env: &Environment) -> Option<Lookup> {
        self.lookup.or(env.source.layout())
    }
}

/// `materials[].filter`; defaults linear, linear, linear, 1, repeat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    pub mag: FilterMode,
    pub min: FilterMode,
    pub mip: MipFilter,
    /// 1..=16 (and the device's limit, see `check_limits`).
    pub anisotropy: u32,
    pub wrap: WrapMode,
    /// Footprint filtering: at most this many trilinear taps along the pixel's footprint
    /// (shaders/common/footprint.glsl); 0 (the default) leaves the lookup to the sampler.
    pub footprint: u32,
}

impl Default for Filter {
    fn default() -> Self {
        Filter {
            mag: FilterMode::Linear,
            min: FilterMode::Linear,
            mip: MipFilter::Linear,
            anisotropy: 1,
            wrap: WrapMode::Repeat,
            footprint: 0,
        }
    }
}

/// `materials[].bump`.
#[derive(Clone, Debug, PartialEq)]
pub struct Bump {
    /// Index into `Scene::textures` of the height map (its first channel).
    pub height: usize,
    /// Displacement per unit of height in object units (finite; may be
    /// negative); 0.02.
    pub scale: f32,
}

/// Colour blending: `C = op(src * Cs, dst * Cd)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Blend {
    pub src: BlendFactor,
    pub dst: BlendFactor,
    pub op: BlendOp,
}

impl Blend {
    /// `"alpha"`: C = a*Cs + (1 - a)*Cd.
    pub const ALPHA: Blend = Blend {
        src: BlendFactor::SrcAlpha,
        dst: BlendFactor::OneMinusSrcAlpha,
        op: BlendOp::Add,
    };
    /// `"additive"`: C = a*Cs + Cd (with opacity 1 a plain sum).
    pub const ADDITIVE: Blend = Blend {
        src: BlendFactor::SrcAlpha,
        dst: BlendFactor::One,
        op: BlendOp::Add,
    };
    /// `"multiply"`: C = Cs * Cd.
    pub const MULTIPLY: Blend = Blend {
        src: BlendFactor::DstColor,
        dst: BlendFactor::Zero,
        op: BlendOp::Add,
    };

    /// The factors a preset stands for.
    pub fn preset(p: BlendPreset) -> Blend {
        match p {
            BlendPreset::Alpha => Blend::ALPHA,
            BlendPreset::Additive => Blend::ADDITIVE,
            BlendPreset::Multiply => Blend::MULTIPLY,
        }
    }
}

/// One `[[objects]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub shape: Shape,
    /// Index into `Scene::materials`. `None`: a built-in mesh uses
    /// `Material::default()` (white Phong); a glTF object uses the file's own
    /// materials. `Some` on a glTF object overrides every primitive's material.
    pub material: Option<usize>,
    /// [0, 0, 0].
    pub translate: [f32; 3],
    /// Degrees about the fixed X, then Y, then Z axes; [0, 0, 0].
    pub rotate: [f32; 3],
    /// Per axis, each nonzero; 1 (a number is uniform).
    pub scale: [f32; 3],
    /// Per unit of time; absent: static.
    pub motion: Option<Motion>,
    /// Each triangle split into subdivide^2 (`scene::subdivide`); 1, in 1..=MAX_SUBDIVIDE.
    pub subdivide: u32,
}

/// What an object draws: exactly one of `mesh` and `gltf`.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Builtin(MeshKind),
    /// A .gltf or .glb file, resolved against the scene file's directory.
    Gltf(PathBuf),
}

/// `objects[].motion`; both default to [0, 0, 0].
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Scene units per unit of time.
    pub translate: [f32; 3],
    /// Degrees per unit of time about the fixed X, then Y, then Z axes, turning
    /// the object about its own origin (its translated position).
    pub rotate: [f32; 3],
}

impl Motion {
    /// Whether it moves at all.
    pub fn is_moving(&self) -> bool {
        self.translate.iter().chain(&self.rotate).any(|&v| v != 0.0)
    }
}

/// One `[[overlays]]` entry: a bit-block write onto the 8-bit output.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// Index into `Scene::textures` (the contract's default name is "cursor").
    pub image: usize,
    /// The output pixel [x, y] that receives the block's top-left texel
    /// (may be negative or past the edge: the block is clipped); [16, 16].
    pub at: [i32; 2],
    /// xor.
    pub op: LogicOp,
}

impl Scene {
    /// Whether any object moves (then time samples over `camera.shutter` matter).
    pub fn has_motion(&self) -> bool {
        self.objects
            .iter()
            .any(|o| o.motion.as_ref().is_some_and(Motion::is_moving))
    }

    /// Whether any material reflects the scene itself (needs the mirror pre-pass).
    pub fn has_mirror(&self) -> bool {
        self.materials.iter().any(|m| m.reflect == Reflect::Mirror)
    }

    /// A one-line error at `key` (a path such as `textures[2].path`), placed at
    /// the key's line and column, or its nearest enclosing table's where the key
    /// was left out: for problems found after parsing (decoding an asset, device
    /// limits).
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::at(
            &self.path,
            self.spans.locate(key),
            key,
            crate::scene::error::ErrorKind::Asset,
            message,
        )
    }
}
