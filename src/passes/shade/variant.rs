//! The shading pipelines' specialization: what one draw of one pass uses, as the defines of
//! shaders/shade.vert and shade.frag. Each distinct variant is one module pair (compiled once
//! per process, src/shader_compile.rs) and one pipeline per blend state; nothing a material
//! or frame does not use is in its shader.

use crate::shader_compile::{self, Defines};
use crate::shading::{FrameUniforms, MaterialUniforms, RULE_ACTUAL_NORMAL};
use anyhow::Result;
use std::sync::Arc;

/// A compiled module, shared with the process's cache.
pub type Spirv = Arc<[u8]>;

/// Reflection lookups (REFLECT): the environment's layouts, a constant colour, a flat mirror.
pub const REFLECT_COLOR: u32 = 4;
pub const REFLECT_FLAT_MIRROR: u32 = 5;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShadeVariant {
    /// 0 uv, 1 planar, 2 cylindrical, 3 spherical, 4 box.
    pub mapping: u32,
    /// The second mapping's rule (`shading::mapping_rule_code`): 0 none, or a `shading::RULE_*`.
    pub mapping_rule: u32,
    pub affine: bool,
    /// The material samples a base texture (else its colour alone).
    pub texture: bool,
    pub unlit: bool,
    pub lights: u32,
    /// Bit i: light i is a point light (else directional).
    pub point_lights: u32,
    /// 0 none, 1 linear, 2 exp, 3 exp2.
    pub fog: u32,
    /// Fog by eye-space depth (else radial distance).
    pub fog_depth: bool,
    /// glTF alpha mode: 0 none (scene materials), 1 OPAQUE, 2 MASK.
    pub alpha: u32,
    /// Output sRGB-encoded for a logic op onto the stored bits.
    pub logic_op: bool,
    /// 0 none, 1 cube, 2 lat-long, 3 sphere, [`REFLECT_COLOR`], [`REFLECT_FLAT_MIRROR`].
    pub reflect: u32,
    pub bump: bool,
    pub normal_map: bool,
    /// Writes the weighted blended OIT targets.
    pub oit: bool,
    /// A mirrored view (the winding turns over).
    pub mirrored: bool,
    /// A 32-bit float target: no clamp to the half-float range.
    pub wide: bool,
    /// Test-only: write (uv, affine u, 2).
    pub show_uv: bool,
    /// Test-only: write (u, v, 0, 3), the transformed texture coordinates.
    pub show_st: bool,
    /// An accumulation sample's depth pre-pass of a MASK material: the alpha test, no colour.
    pub depth_only: bool,
    /// The draw culls its back faces, so every fragment faces the eye: no two-sided flip.
    pub one_sided: bool,
    /// An opaque accumulation sample whose sum starts at samples x background: the fragment
    /// adds its colour less the background (fragment only).
    pub minus_background: bool,
    /// The texture transform has a rotation, shear or offset (else a scale alone, two
    /// multiplies; fragment only).
    pub transform: bool,
    /// Footprint filtering of the base and normal maps, at most this many taps (0: the
    /// sampler's own lookups; shaders/common/footprint.glsl).
    pub footprint: u32,
    /// The reflection lookups add the procedural sky's sun disc (ENV_SUN; fragment only).
    pub sun: bool,
}

impl ShadeVariant {
    /// The variant of a draw of material `m` in a pass with frame uniforms `f`. `reflect`
    /// is the lookup the draw's set 2 serves (0 where the pass binds none); `texture` whether
    /// the material has a base texture.
    pub fn of(
        f: &FrameUniforms,
        m: &MaterialUniforms,
        texture: bool,
        reflect: u32,
        oit: bool,
    ) -> Self {
        let lights = f.counts[0];
        let point_lights = (0..lights as usize)
            .filter(|&i| f.lights[i].position[3] > 0.5)
            .fold(0, |mask, i| mask | 1 << i);
        ShadeVariant {
            mapping: m.mapping[2] as u32,
            mapping_rule: m.surface[2] as u32,
            affine: m.mapping[3] > 0.5,
            texture,
            unlit: m.flags[0] == 1,
            lights,
            point_lights,
            fog: f.fog_color[3] as u32,
            fog_depth: f.fog_color[3] != 0.0 && f.fog_params[3] > 0.5,
            alpha: m.alpha[0] as u32,
            logic_op: m.flags[3] == 1,
            reflect,
            bump: m.flags[1] == 1,
            normal_map: m.flags[2] == 1,
            oit,
            mirrored: f.counts[1] == 1,
            wide: f.counts[2] == 1,
            show_uv: m.surface[3] == 1.0,
            show_st: m.surface[3] == 2.0,
            depth_only: false,
            one_sided: false,
            minus_background: false,
            transform: m.transform[1] != 0.0
                || m.transform[2] != 0.0
                || m.mapping[0] != 0.0
                || m.mapping[1] != 0.0,
            footprint: 0,
            sun: false,
        }
    }

    /// The depth pre-pass variant of this (MASK) variant: what its alpha reads (the mapping
    /// and the base texture), discarding as the shading does, with no colour output.
    pub fn depth_only(&self) -> Self {
        ShadeVariant {
            mapping: self.mapping,
            mapping_rule: self.mapping_rule,
            affine: self.affine,
            texture: self.texture,
            unlit: true,
            alpha: self.alpha,
            mirrored: self.mirrored,
            depth_only: true,
            footprint: self.footprint,
            transform: self.transform,
            ..Default::default()
        }
    }

    pub fn defines(&self) -> Defines {
        let b = u32::from;
        [
            ("MAPPING", self.mapping),
            ("MAPPING_RULE", self.mapping_rule),
            ("AFFINE", b(self.affine)),
            ("TEXTURE", b(self.texture)),
            ("UNLIT", b(self.unlit)),
            ("NUM_LIGHTS", self.lights),
            ("POINT_LIGHTS", self.point_lights),
            ("FOG_MODE", self.fog),
            ("FOG_DEPTH", b(self.fog_depth)),
            ("ALPHA_MODE", self.alpha),
            ("LOGIC_OP", b(self.logic_op)),
            ("REFLECT", self.reflect),
            ("BUMP", b(self.bump)),
            ("NORMAL_MAP", b(self.normal_map)),
            ("OIT", b(self.oit)),
            ("MIRRORED", b(self.mirrored)),
            ("WIDE", b(self.wide)),
            ("SHOW_UV", b(self.show_uv)),
            ("SHOW_ST", b(self.show_st)),
            ("DEPTH_ONLY", b(self.depth_only)),
            ("ONE_SIDED", b(self.one_sided)),
            ("MINUS_BACKGROUND", b(self.minus_background)),
            ("TRANSFORM", b(self.transform)),
            ("FOOTPRINT", self.footprint),
            ("ENV_SUN", b(self.sun)),
            ("NATIVE_AFFINE", b(native_affine())),
        ]
        .into_iter()
        .collect()
    }

    /// The mesh attributes the vertex shader reads (bit k: location k).
    pub fn attributes(&self) -> u32 {
        let st = self.texture || self.bump || self.normal_map;
        let uv = (st && self.mapping == 0) || self.show_uv;
        // The actual-normal rule reads the object-space normal (varyings.glsl NEEDS_OBJECT_NORMAL).
        let normal = !self.unlit
            || self.reflect != 0
            || self.normal_map
            || self.bump
            || (st && self.mapping_rule == RULE_ACTUAL_NORMAL);
        1 | u32::from(normal) << 1 | u32::from(uv) << 2 | u32::from(self.normal_map) << 3
    }

    /// The (vertex, fragment) SPIR-V of this variant.
    pub fn modules(&self) -> Result<(Spirv, Spirv)> {
        let d = self.defines();
        // The fragment-only switches leave the vertex stage's module (and its cache key) alone.
        let mut vd = d.clone();
        vd.remove("ONE_SIDED");
        vd.remove("MINUS_BACKGROUND");
        vd.remove("TRANSFORM");
        vd.remove("SHOW_ST");
        vd.remove("ENV_SUN");
        // The vertex stage sees the rule only as whether it reads the object-space normal.
        let reads_normal = self.mapping_rule == RULE_ACTUAL_NORMAL;
        vd.insert(
            "MAPPING_RULE",
            if reads_normal { RULE_ACTUAL_NORMAL } else { 0 },
        );
        vd.remove("FOOTPRINT");
        Ok((
            shader_compile::compile(
                "shade.vert",
                crate::shaders::SHADE_VERT_SOURCE,
                naga::ShaderStage::Vertex,
                &vd,
            )?,
            shader_compile::compile(
                "shade.frag",
                crate::shaders::SHADE_FRAG_SOURCE,
                naga::ShaderStage::Fragment,
                &d,
            )?,
        ))
    }
}

impl ShadeVariant {
    /// `n` variants for tests (unit tests and spirv-val): a deterministic spread in which
    /// every value of every switch appears in varied company (a 64-bit LCG picks them).
    pub fn spread(n: usize) -> Vec<ShadeVariant> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |n: u32| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % u64::from(n)) as u32
        };
        (0..n)
            .map(|_| {
                let lights = next(9);
                ShadeVariant {
                    mapping: next(5),
                    mapping_rule: next(4),
                    affine: next(2) == 1,
                    texture: next(2) == 1,
                    unlit: next(2) == 1,
                    lights,
                    point_lights: next(256) & ((1 << lights) - 1),
                    fog: next(4),
                    fog_depth: next(2) == 1,
                    alpha: next(3),
                    logic_op: next(2) == 1,
                    reflect: next(6),
                    bump: next(2) == 1,
                    normal_map: next(2) == 1,
                    oit: next(2) == 1,
                    mirrored: next(2) == 1,
                    wide: next(2) == 1,
                    show_uv: next(2) == 1,
                    show_st: next(2) == 1,
                    depth_only: next(2) == 1,
                    one_sided: next(2) == 1,
                    minus_background: next(2) == 1,
                    transform: next(2) == 1,
                    footprint: [0, 0, 1, 4, 16][next(5) as usize],
                    sun: next(2) == 1,
                }
            })
            .collect()
    }
}

/// `SPECULA_NATIVE_NOPERSPECTIVE=1`: affine varyings as the driver's own `noperspective`
/// (wrong on lavapipe past the frame: docs/scene-format.md, materials[].interpolation), for
/// comparison only. By default they are emulated: a * w and w perspective-correct, divided
/// per fragment.
pub fn native_affine() -> bool {
    crate::config::Config::get().native_noperspective
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variant_in_the_spread_compiles_and_validates() {
        for v in ShadeVariant::spread(48) {
            if let Err(e) = v.modules() {
                panic!("{v:?}: {e:#}");
            }
        }
    }

    #[test]
    fn the_same_variant_is_compiled_once() {
        let v = ShadeVariant {
            lights: 3,
            point_lights: 0b101,
            ..Default::default()
        };
        let (a, _) = v.modules().unwrap();
        let (b, _) = v.modules().unwrap();
        assert!(Arc::ptr_eq(&a, &b));
    }
}
