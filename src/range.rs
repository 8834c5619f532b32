//! The range rule (README, "HDR range"), shared by every writer of a 16-bit float format.

/// The largest finite value of RGBA16F.
pub const HALF_MAX: f32 = 65504.0;

/// The largest finite value `format` stores: [`HALF_MAX`] for 16-bit floats, f32::MAX
/// otherwise (normalized formats clamp to [0, 1] as they store).
pub fn format_max(format: ash::vk::Format) -> f32 {
    use ash::vk::Format;
    match format {
        Format::R16G16B16A16_SFLOAT | Format::R16_SFLOAT | Format::R16G16_SFLOAT => HALF_MAX,
        _ => f32::MAX,
    }
}

/// A finite f32 as the nearest half, clamped to [-65504, 65504] first (the README's range
/// rule: a finite value stored in a narrower float format becomes that format's largest
/// finite value, never Inf). NaN stays NaN (callers sanitize first).
pub fn to_half(v: f32) -> half::f16 {
    half::f16::from_f32(v.clamp(-HALF_MAX, HALF_MAX))
}
