//! The scene file as serde reads it: every table `deny_unknown_fields`, every default the
//! contract's; fixed-length arrays that reject extra elements, and values with more than one
//! form. `parse` turns these into `Scene`.

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use std::fmt;

use crate::scene::types::*;

// ---------------------------------------------------------------------------
// The file as serde reads it.

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawScene {
    pub(super) output: RawOutput,
    pub(super) camera: RawCamera,
    pub(super) ambient: RawAmbient,
    pub(super) lights: Vec<RawLight>,
    pub(super) environment: Option<RawEnvironment>,
    pub(super) fog: Option<RawFog>,
    pub(super) textures: Vec<RawTexture>,
    pub(super) materials: Vec<RawMaterial>,
    pub(super) objects: Vec<RawObject>,
    pub(super) overlays: Vec<RawOverlay>,
    pub(super) filter: Option<RawImageFilter>,
    pub(super) composite: Vec<RawComposite>,
}

/// One `[[composite]]` step.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawComposite {
    pub(super) op: CompositeOp,
    pub(super) weight: f32,
    #[serde(deserialize_with = "exact")]
    pub(super) value: [f32; 4],
    pub(super) set: Vec<String>,
}

impl Default for RawComposite {
    fn default() -> Self {
        RawComposite {
            op: CompositeOp::Accum,
            weight: 1.0,
            value: [0.0; 4],
            set: Vec::new(),
        }
    }
}

/// `[filter]`: a named `kernel`, or `weights` with their `size`.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawImageFilter {
    pub(super) kernel: Option<FilterKernel>,
    pub(super) size: Option<u32>,
    pub(super) weights: Option<Vec<f32>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawOutput {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) color: ColorFormat,
    pub(super) depth: DepthFormat,
    pub(super) samples: u32,
    pub(super) pattern: SamplePattern,
    pub(super) antialias: bool,
    pub(super) seed: u64,
    #[serde(deserialize_with = "exact")]
    pub(super) background: [f32; 3],
    pub(super) transparency: Transparency,
    pub(super) sample_clamp: Option<f32>,
}

impl Default for RawOutput {
    fn default() -> Self {
        RawOutput {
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
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawCamera {
    #[serde(deserialize_with = "exact")]
    pub(super) position: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) look_at: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) up: [f32; 3],
    pub(super) fov_y: f32,
    pub(super) near: f32,
    pub(super) far: f32,
    pub(super) aperture: f32,
    pub(super) focus_distance: f32,
    #[serde(deserialize_with = "exact")]
    pub(super) shutter: [f32; 2],
}

impl Default for RawCamera {
    fn default() -> Self {
        RawCamera {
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
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawAmbient {
    #[serde(deserialize_with = "exact")]
    pub(super) color: [f32; 3],
}

impl Default for RawAmbient {
    fn default() -> Self {
        RawAmbient { color: [0.05; 3] }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawLight {
    pub(super) kind: LightKindName,
    #[serde(deserialize_with = "exact_opt")]
    pub(super) direction: Option<[f32; 3]>,
    #[serde(deserialize_with = "exact_opt")]
    pub(super) position: Option<[f32; 3]>,
    #[serde(deserialize_with = "exact")]
    pub(super) color: [f32; 3],
    pub(super) intensity: f32,
}

impl Default for RawLight {
    fn default() -> Self {
        RawLight {
            kind: LightKindName::Directional,
            direction: None,
            position: None,
            color: [1.0; 3],
            intensity: 1.0,
        }
    }
}

/// The contract's default light direction.
pub const DEFAULT_LIGHT_DIRECTION: [f32; 3] = [-0.3, -1.0, -0.2];

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawEnvironment {
    pub(super) cube: Option<CubeValue>,
    pub(super) cube_layout: Option<CubeLayout>,
    pub(super) equirect: Option<String>,
    pub(super) sphere: Option<String>,
    #[serde(deserialize_with = "exact_opt")]
    pub(super) color: Option<[f32; 3]>,
    pub(super) sky: Option<RawSky>,
    pub(super) show: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawSky {
    #[serde(deserialize_with = "exact")]
    pub(super) zenith: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) horizon: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) ground: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) sun_direction: [f32; 3],
    pub(super) sun_size: f32,
    pub(super) sun_intensity: f32,
    #[serde(deserialize_with = "exact")]
    pub(super) sun_color: [f32; 3],
    pub(super) resolution: u32,
}

impl Default for RawSky {
    fn default() -> Self {
        RawSky {
            zenith: [0.15, 0.3, 0.7],
            horizon: [0.8, 0.85, 0.95],
            ground: [0.3, 0.28, 0.26],
            sun_direction: [0.3, 0.5, -0.8],
            sun_size: 3.0,
            sun_intensity: 20.0,
            sun_color: [1.0, 0.95, 0.85],
            resolution: 1024,
        }
    }
}

impl Default for RawEnvironment {
    fn default() -> Self {
        RawEnvironment {
            cube: None,
            cube_layout: None,
            equirect: None,
            sphere: None,
            color: None,
            sky: None,
            show: true,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawFog {
    pub(super) mode: FogMode,
    #[serde(deserialize_with = "exact")]
    pub(super) color: [f32; 3],
    pub(super) density: f32,
    pub(super) start: f32,
    pub(super) end: f32,
    pub(super) distance: FogDistance,
}

impl Default for RawFog {
    fn default() -> Self {
        RawFog {
            mode: FogMode::Exp2,
            color: [0.7, 0.7, 0.8],
            density: 0.05,
            start: 1.0,
            end: 20.0,
            distance: FogDistance::Radial,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawTexture {
    pub(super) name: Option<String>,
    pub(super) path: Option<String>,
    pub(super) procedural: Option<RawProcedural>,
    pub(super) color_space: ColorSpace,
    pub(super) mipmaps: MipmapsValue,
    pub(super) channel: Option<Channel>,
}

impl Default for RawTexture {
    fn default() -> Self {
        RawTexture {
            name: None,
            path: None,
            procedural: None,
            color_space: ColorSpace::Srgb,
            mipmaps: MipmapsValue(Mipmaps::Generate),
            channel: None,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawProcedural {
    pub(super) kind: ProceduralKind,
    pub(super) size: Option<u32>,
    pub(super) cells: Option<u32>,
    #[serde(deserialize_with = "exact_colors")]
    pub(super) colors: Option<[[f32; 3]; 2]>,
}

impl Default for RawProcedural {
    fn default() -> Self {
        RawProcedural {
            kind: ProceduralKind::Checker,
            size: None,
            cells: None,
            colors: None,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawMaterial {
    pub(super) name: Option<String>,
    pub(super) shading: Shading,
    #[serde(deserialize_with = "exact")]
    pub(super) color: [f32; 3],
    pub(super) texture: Option<String>,
    pub(super) mapping: Mapping,
    pub(super) mapping_rule: Option<MappingRule>,
    // Options, so that giving both forms of the texture transform can be refused.
    #[serde(deserialize_with = "exact_opt")]
    pub(super) mapping_scale: Option<[f32; 2]>,
    #[serde(deserialize_with = "exact_opt")]
    pub(super) mapping_offset: Option<[f32; 2]>,
    pub(super) mapping_rotation: Option<f32>,
    #[serde(deserialize_with = "exact_rows")]
    pub(super) mapping_matrix: Option<[[f32; 3]; 2]>,
    pub(super) interpolation: Interpolation,
    pub(super) filter: RawFilter,
    #[serde(deserialize_with = "exact")]
    pub(super) specular: [f32; 3],
    pub(super) shininess: f32,
    pub(super) bump: Option<RawBump>,
    pub(super) normal_map: Option<String>,
    pub(super) reflect: Reflect,
    pub(super) reflectivity: f32,
    pub(super) mirror_size: u32,
    pub(super) lookup: Option<Lookup>,
    pub(super) opacity: f32,
    pub(super) blend: Option<BlendValue>,
    pub(super) logic_op: Option<LogicOp>,
}

impl Default for RawMaterial {
    fn default() -> Self {
        let m = Material::default();
        RawMaterial {
            name: None,
            shading: m.shading,
            color: m.color,
            texture: None,
            mapping: m.mapping,
            mapping_rule: None,
            mapping_scale: None,
            mapping_offset: None,
            mapping_rotation: None,
            mapping_matrix: None,
            interpolation: m.interpolation,
            filter: RawFilter::default(),
            specular: m.specular,
            shininess: m.shininess,
            bump: None,
            normal_map: None,
            reflect: m.reflect,
            reflectivity: m.reflectivity,
            mirror_size: m.mirror_size,
            lookup: None,
            opacity: m.opacity,
            blend: None,
            logic_op: None,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawFilter {
    pub(super) mag: FilterMode,
    pub(super) min: FilterMode,
    pub(super) mip: MipFilter,
    pub(super) anisotropy: u32,
    pub(super) wrap: WrapMode,
    pub(super) footprint: u32,
}

impl Default for RawFilter {
    fn default() -> Self {
        let f = Filter::default();
        RawFilter {
            mag: f.mag,
            min: f.min,
            mip: f.mip,
            anisotropy: f.anisotropy,
            wrap: f.wrap,
            footprint: f.footprint,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawBump {
    pub(super) height: Option<String>,
    pub(super) scale: f32,
}

impl Default for RawBump {
    fn default() -> Self {
        RawBump {
            height: None,
            scale: 0.02,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawBlendTable {
    pub(super) src: BlendFactor,
    pub(super) dst: BlendFactor,
    pub(super) op: BlendOp,
}

impl Default for RawBlendTable {
    fn default() -> Self {
        RawBlendTable {
            src: Blend::ALPHA.src,
            dst: Blend::ALPHA.dst,
            op: Blend::ALPHA.op,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawObject {
    pub(super) mesh: Option<MeshKind>,
    pub(super) gltf: Option<String>,
    pub(super) material: Option<String>,
    #[serde(deserialize_with = "exact")]
    pub(super) translate: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) rotate: [f32; 3],
    pub(super) scale: ScaleValue,
    pub(super) motion: Option<RawMotion>,
    pub(super) subdivide: u32,
}

impl Default for RawObject {
    fn default() -> Self {
        RawObject {
            mesh: None,
            gltf: None,
            material: None,
            translate: [0.0; 3],
            rotate: [0.0; 3],
            scale: ScaleValue([1.0; 3]),
            motion: None,
            subdivide: 1,
        }
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawMotion {
    #[serde(deserialize_with = "exact")]
    pub(super) translate: [f32; 3],
    #[serde(deserialize_with = "exact")]
    pub(super) rotate: [f32; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawOverlay {
    pub(super) image: Option<String>,
    #[serde(deserialize_with = "exact")]
    pub(super) at: [i32; 2],
    pub(super) op: LogicOp,
}

impl Default for RawOverlay {
    fn default() -> Self {
        RawOverlay {
            image: None,
            at: [16, 16],
            op: LogicOp::Xor,
        }
    }
}

/// The contract's default `overlays[].image`.
pub const DEFAULT_OVERLAY_IMAGE: &str = "cursor";

// --- fixed-length arrays ------------------------------------------------------

/// serde's own `[T; N]` ignores extra elements in TOML; this one rejects them.
#[derive(Clone, Copy)]
pub(super) struct Arr<T, const N: usize>(pub(super) [T; N]);

/// How an array's elements are named in messages.
pub(super) trait Element: Copy + Default {
    fn plural() -> String;
}

impl Element for f32 {
    fn plural() -> String {
        "numbers".into()
    }
}

impl Element for i32 {
    fn plural() -> String {
        "integers".into()
    }
}

impl<T: Element, const M: usize> Element for Arr<T, M> {
    fn plural() -> String {
        format!("arrays of {M} {}", T::plural())
    }
}

impl<T: Copy + Default, const N: usize> Default for Arr<T, N> {
    fn default() -> Self {
        Arr([T::default(); N])
    }
}

impl<'de, T: Element + Deserialize<'de>, const N: usize> Deserialize<'de> for Arr<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T, const N: usize>(std::marker::PhantomData<T>);
        impl<'de, T: Element + Deserialize<'de>, const N: usize> Visitor<'de> for V<T, N> {
            type Value = Arr<T, N>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "an array of {N} {}", T::plural())
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Arr<T, N>, A::Error> {
                let mut out = [T::default(); N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element::<T>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                let mut extra = 0;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    extra += 1;
                }
                if extra > 0 {
                    return Err(de::Error::invalid_length(N + extra, &self));
                }
                Ok(Arr(out))
            }
        }
        d.deserialize_seq(V::<T, N>(std::marker::PhantomData))
    }
}

pub(super) fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Element + Deserialize<'de>,
{
    Arr::<T, N>::deserialize(d).map(|a| a.0)
}

pub(super) fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Element + Deserialize<'de>,
{
    exact(d).map(Some)
}

pub(super) fn exact_colors<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<[[f32; 3]; 2]>, D::Error> {
    exact_rows(d)
}

/// Two rows of three numbers, exactly.
pub(super) fn exact_rows<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<[[f32; 3]; 2]>, D::Error> {
    Arr::<Arr<f32, 3>, 2>::deserialize(d).map(|a| Some(a.0.map(|c| c.0)))
}

// --- values with more than one form ----------------------------------------

/// `scale`: a number or [x, y, z].
pub(super) struct ScaleValue(pub(super) [f32; 3]);

impl<'de> Deserialize<'de> for ScaleValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ScaleValue;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or an array of 3 numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<ScaleValue, E> {
                Ok(ScaleValue([v as f32; 3]))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<ScaleValue, E> {
                Ok(ScaleValue([v as f32; 3]))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<ScaleValue, E> {
                Ok(ScaleValue([v as f32; 3]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ScaleValue, A::Error> {
                let mut out = [0.0f32; 3];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element::<f32>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(4, &self));
                }
                Ok(ScaleValue(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// `mipmaps`: true, false or "file".
pub(super) struct MipmapsValue(pub(super) Mipmaps);

impl<'de> Deserialize<'de> for MipmapsValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = MipmapsValue;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("true, false or \"file\"")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<MipmapsValue, E> {
                Ok(MipmapsValue(if v {
                    Mipmaps::Generate
                } else {
                    Mipmaps::Off
                }))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<MipmapsValue, E> {
                match v {
                    "file" => Ok(MipmapsValue(Mipmaps::File)),
                    _ => Err(E::custom(format!(
                        "unknown value {v:?} (expected true, false or \"file\")"
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `cube`: six file names or one.
pub(super) enum CubeValue {
    Six([String; 6]),
    One(String),
}

impl<'de> Deserialize<'de> for CubeValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = CubeValue;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a file name or an array of 6 file names (+X, -X, +Y, -Y, +Z, -Z)")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<CubeValue, E> {
                Ok(CubeValue::One(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<CubeValue, A::Error> {
                let mut out: [String; 6] = Default::default();
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element::<String>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(7, &self));
                }
                Ok(CubeValue::Six(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// `blend`: a preset name or a table of factors.
pub(super) enum BlendValue {
    Preset(BlendPreset),
    Table(RawBlendTable),
}

impl<'de> Deserialize<'de> for BlendValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = BlendValue;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(
                    f,
                    "one of {} or a table {{ src, dst, op }}",
                    quoted_list(BlendPreset::NAMES)
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<BlendValue, E> {
                BlendPreset::from_name(v)
                    .map(BlendValue::Preset)
                    .ok_or_else(|| {
                        E::custom(format!(
                        "unknown value {v:?} (expected one of {} or a table {{ src, dst, op }})",
                        quoted_list(BlendPreset::NAMES)
                    ))
                    })
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<BlendValue, A::Error> {
                RawBlendTable::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(BlendValue::Table)
            }
        }
        d.deserialize_any(V)
    }
}
