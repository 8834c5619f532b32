//! Decisions computed once, as data: what the device can do, the render options (test and
//! bench switches, never scene keys), and what the scene needs of the frame. Every node reads
//! these instead of working the facts out again.

use crate::assets::Assets;
use crate::scene::{self, Scene};
use ash::vk;

/// `specula view`'s refinement window: a per-run argument ([`Bindings::window`]), not a
/// decision of the frame.
///
/// [`Bindings::window`]: crate::graph::execute::Bindings::window
pub use crate::graph::execute::SampleWindow;

/// An accumulation sample pass's slot: the sample it draws, moved by the run's window where
/// the frame is `windowed` ([`RenderOptions::windowed`]).
#[derive(Clone, Copy, Debug)]
pub struct SampleSlot {
    pub slot: usize,
    pub windowed: bool,
}

impl SampleSlot {
    /// The sample to draw in a run given `window` (None: skip the pass). A windowed slot run
    /// without a window draws nothing.
    pub fn sample(&self, window: Option<SampleWindow>) -> Option<usize> {
        match self.windowed {
            true => window.unwrap_or_default().sample(self.slot),
            false => Some(self.slot),
        }
    }
}

/// Switches that are not scene keys: tests, benches and environment variables set them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderOptions {
    /// Test-only: the shade pass writes (u, v, affine u, 2) instead of a colour, so tests can
    /// read interpolated attributes exactly (hard cases 6 and 7).
    pub show_uv: bool,
    /// Test-only: the shade pass writes (u, v, 0, 3), the texture coordinates after the
    /// mapping and the material's texture transform, for materials that sample a texture.
    pub show_st: bool,
    /// Build mips with the CPU box-filter fallback even where linear blits work (tests, and
    /// `SPECULA_MIP_FALLBACK=1`); see `passes::mipfallback`.
    pub force_mip_fallback: bool,
    /// Sum accumulation samples by add passes even where RGBA32F blends (tests, and
    /// `SPECULA_ACCUM_PINGPONG=1`); see `passes::accumulate::AddPass`.
    pub force_accum_pingpong: bool,
    /// Forces the curved mirrors' cube face size (`specula bench --mirror-sizes`); None sizes
    /// each from its mirror on screen (`mirror::mirror_face_size`).
    pub mirror_face_size: Option<u32>,
    /// Test-only: render sample `k` of the scene's accumulation sequence as a single-sample
    /// frame (that sample's sub-pixel offset and lens position; not its time, so for scenes
    /// without motion), the reference an accumulated sample must equal.
    pub only_sample: Option<usize>,
    /// `specula view`'s refinement: render only these samples of the scene's accumulation
    /// sequence, added onto the accumulation image as the samples before them left it (an
    /// external image the caller keeps between frames), and resolve the sum of the first
    /// `end`. Needs a blending accumulation image (not the add passes).
    pub sample_range: Option<std::ops::Range<u32>>,
    /// With `sample_range`: its sample passes are slots that each run's window
    /// ([`crate::graph::execute::Bindings::window`]) moves to the samples of that run.
    pub windowed: bool,
    /// Keep every accumulation sample's depth pre-pass even where the painter's order makes
    /// it unnecessary (tests and benches compare the two; `SPECULA_DEPTH_PRE_PASS=1`).
    pub force_depth_pre_pass: bool,
    /// The output's readback staging buffer, in bytes (`SPECULA_READBACK_BAND`, for tests of
    /// the banded readback); None, `frame::memory::READBACK_BAND_BYTES`.
    pub readback_band_bytes: Option<u64>,
}

impl RenderOptions {
    /// The defaults, with the switches the environment sets (`SPECULA_MIP_FALLBACK=1`,
    /// `SPECULA_ACCUM_PINGPONG=1`, `SPECULA_DEPTH_PRE_PASS=1`, and in debug builds the test
    /// hook `SPECULA_READBACK_BAND`): see [`crate::config`].
    pub fn from_env() -> Self {
        Self::from_config(crate::config::Config::get())
    }

    /// The defaults, with the switches `config` sets.
    pub fn from_config(config: &crate::config::Config) -> Self {
        RenderOptions {
            force_mip_fallback: config.mip_fallback,
            force_accum_pingpong: config.accum_pingpong,
            force_depth_pre_pass: config.depth_pre_pass,
            readback_band_bytes: config.hooks.readback_band,
            ..Default::default()
        }
    }
}

/// What the device can do, as far as the frame's shape depends on it.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceCaps {
    /// Formats whose mips cannot be built by linear blits (`passes::mipfallback` builds them).
    pub no_linear_blit: Vec<vk::Format>,
    /// Whether the RGBA32F accumulation image blends (else add passes sum the samples).
    pub accum_blend: bool,
    pub sampler_anisotropy: bool,
}

impl DeviceCaps {
    /// A device that can do everything specula asks (for `specula graph` and plan tests).
    pub fn capable() -> Self {
        DeviceCaps {
            no_linear_blit: Vec::new(),
            accum_blend: true,
            sampler_anisotropy: true,
        }
    }

    /// The capabilities of `gpu` for the texture formats of `assets`.
    pub fn of(gpu: &crate::vk::Gpu, assets: &Assets) -> Self {
        let mut no_linear_blit: Vec<vk::Format> = assets
            .textures
            .iter()
            .map(|t| t.format)
            .filter(|&f| !can_blit_linear(gpu.format_features(f)))
            .collect();
        no_linear_blit.sort_by_key(|f| f.as_raw());
        no_linear_blit.dedup();
        DeviceCaps {
            no_linear_blit,
            accum_blend: can_blend(gpu.format_features(ACCUM_FORMAT)),
            sampler_anisotropy: gpu.features.sampler_anisotropy == vk::TRUE,
        }
    }
}

/// What the frame needs, decided once from the scene, its assets, the device and the options.
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    pub caps: DeviceCaps,
    pub options: RenderOptions,
    /// The 1x1 white texture: some material or object samples no texture of its own.
    pub white: bool,
    /// Some built-in object has no material (it is drawn with plain white Phong).
    pub default_material: bool,
    /// Accumulation samples per frame (1: the single-sample plan).
    pub samples: u32,
    /// Samples are summed by add passes (no RGBA32F blending, forced, or translucent draws,
    /// which blend within their sample's own image as a single-sample frame would).
    pub pingpong: bool,
    /// Weighted blended OIT: asked for and something translucent to draw (with accumulation,
    /// each sample composites its own OIT targets).
    pub weighted_oit: bool,
    /// Some glTF MASK material: an accumulation sample's depth pre-pass alpha-tests, sampling
    /// the textures.
    pub alpha_tested: bool,
    /// Logic-op materials: their pass draws onto the stored bits.
    pub logic_ops: bool,
    /// The 8-bit output's stored bits (overlays or logic ops): an encode pass, the PNG from them.
    pub bits: bool,
    /// The main pass stores its depth for a later pass (logic ops, OIT) to test against.
    pub keep_depth: bool,
    /// Samplers may use anisotropy.
    pub anisotropy: bool,
    /// Accumulation samples without a depth pre-pass: the opaque objects in the painter's
    /// order that `visibility::sample_order` proved; None keeps the pre-pass.
    pub sample_order: Option<Vec<usize>>,
}

impl Features {
    pub fn decide(
        scene: &Scene,
        assets: &Assets,
        caps: DeviceCaps,
        options: RenderOptions,
    ) -> Self {
        let file_material =
            |g: &&crate::assets::GltfDraw| scene.objects[g.object].material.is_none();
        let gltf_draws: Vec<_> = assets.gltf.iter().filter(file_material).collect();
        let default_material = scene
            .objects
            .iter()
            .any(|o| o.material.is_none() && matches!(o.shape, scene::Shape::Builtin(_)));
        let white = scene.materials.iter().any(|m| m.texture.is_none())
            || scene.materials.is_empty()
            || gltf_draws.iter().any(|g| g.texture.is_none())
            || default_material;
        let samples = match options.only_sample {
            Some(_) => 1,
            None => crate::accum::sample_count(scene),
        };
        let logic_ops = has_logic_ops(scene);
        let translucent = scene.objects.iter().any(|o| {
            o.material.is_some_and(|m| {
                let m = &scene.materials[m];
                m.is_translucent() && m.logic_op.is_none()
            })
        }) || gltf_draws
            .iter()
            .any(|g| g.material.alpha_mode == scene::AlphaMode::Blend);
        let weighted_oit =
            scene.output.transparency == scene::Transparency::Weighted && translucent;
        let sample_order = (samples > 1 && !options.force_depth_pre_pass)
            .then(|| crate::visibility::sample_order(scene, assets))
            .flatten();
        Features {
            pingpong: options.force_accum_pingpong
                || !caps.accum_blend
                || (samples > 1 && translucent),
            anisotropy: caps.sampler_anisotropy,
            caps,
            options,
            white,
            default_material,
            samples,
            weighted_oit,
            alpha_tested: gltf_draws
                .iter()
                .any(|g| matches!(g.material.alpha_mode, scene::AlphaMode::Mask(_))),
            logic_ops,
            bits: !scene.overlays.is_empty() || logic_ops,
            keep_depth: logic_ops || (weighted_oit && samples <= 1),
            sample_order,
        }
    }

    /// Whether mips of `format` are built by linear blits (else by the CPU box filter).
    pub fn blits_linear(&self, format: vk::Format) -> bool {
        !self.options.force_mip_fallback && !self.caps.no_linear_blit.contains(&format)
    }
}

/// Whether some object is drawn with a logic-op material.
pub fn has_logic_ops(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| {
        o.material
            .is_some_and(|m| scene.materials[m].logic_op.is_some())
    })
}

/// Whether the device can build mips of `format` by linear blits.
pub fn can_blit_linear(features: vk::FormatFeatureFlags) -> bool {
    features.contains(
        vk::FormatFeatureFlags::BLIT_SRC
            | vk::FormatFeatureFlags::BLIT_DST
            | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR,
    )
}

/// The accumulation image's format: RGBA32F, which must be blendable as a colour attachment.
pub const ACCUM_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// Whether the device can blend into the accumulation format (Vulkan does not guarantee it).
pub fn can_blend(features: vk::FormatFeatureFlags) -> bool {
    features.contains(
        vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A windowed slot draws what the run's window moves it to (skipped past its end, and
    /// when the run has no window); a plain slot draws its own sample whatever it is given.
    #[test]
    fn a_slot_draws_what_the_runs_window_gives() {
        let window = SampleWindow { shift: 3, end: 6 };
        let moved = |slot| SampleSlot {
            slot,
            windowed: true,
        };
        assert_eq!(moved(1).sample(Some(window)), Some(4));
        assert_eq!(moved(2).sample(Some(window)), Some(5));
        assert_eq!(moved(3).sample(Some(window)), None);
        assert_eq!(moved(0).sample(None), None);
        let fixed = SampleSlot {
            slot: 2,
            windowed: false,
        };
        assert_eq!(fixed.sample(Some(window)), Some(2));
        assert_eq!(fixed.sample(None), Some(2));
    }
}
