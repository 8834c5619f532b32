//! Image error metrics: RMSE and PSNR on display-referred values, and LDR-FLIP.
//!
//! All metrics look at what a PNG of the image would show: the RGB channels, clamped
//! to [0, 1] (NaN as 0) and sRGB-encoded. Alpha is ignored.

use crate::image_io::{clamp01, linear_to_srgb8, srgb8_to_linear, Rgba32f};

/// How far a test image is from a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    /// See [`rmse`].
    pub rmse: f64,
    /// Decibels; `f64::INFINITY` when the images are identical.
    pub psnr: f64,
    /// Mean LDR-FLIP error in [0, 1].
    pub mean_flip: f64,
}

/// Why two images cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error("image sizes differ: reference is {}x{}, test is {}x{}", .reference.0, .reference.1, .test.0, .test.1)]
    SizeMismatch {
        reference: (u32, u32),
        test: (u32, u32),
    },
    #[error("cannot compare empty {0}x{1} images")]
    Empty(u32, u32),
}

fn check_sizes(a: &Rgba32f, b: &Rgba32f) -> Result<(), MetricsError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(MetricsError::SizeMismatch {
            reference: (a.width, a.height),
            test: (b.width, b.height),
        });
    }
    if a.width == 0 || a.height == 0 {
        return Err(MetricsError::Empty(a.width, a.height));
    }
    Ok(())
}

/// A linear value as a display would get it: clamped to [0, 1] (NaN -> 0), then
/// sRGB-encoded, in f64 so the metric adds no rounding of its own.
fn display(x: f32) -> f64 {
    let x = f64::from(clamp01(x));
    if x <= 0.003_130_8 {
        x * 12.92
    } else {
        // As image_io::srgb_encode: 1 maps to exactly 1.
        1.0 + 1.055 * (x.powf(1.0 / 2.4) - 1.0)
    }
}

/// Root-mean-square error over the RGB channels of the display-referred values: each
/// linear value clamped to [0, 1] (NaN -> 0) and sRGB-encoded, not quantized to 8 bits.
/// So 1/255 is one PNG code value. Empty images give 0.
///
/// # Panics
/// If the sizes differ; [`compare`] checks them and returns an error instead.
pub fn rmse(a: &Rgba32f, b: &Rgba32f) -> f64 {
    assert_eq!(
        (a.width, a.height, a.pixels.len()),
        (b.width, b.height, b.pixels.len()),
        "rmse of images of different sizes"
    );
    if a.pixels.is_empty() {
        return 0.0;
    }
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..3).map(move |c| display(p[c]) - display(q[c])))
        .map(|d| d * d)
        .sum();
    (sum / (3 * a.pixels.len()) as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB for a peak of 1: 20 log10(1 / rmse); infinite for 0.
pub fn psnr(rmse: f64) -> f64 {
    20.0 * (1.0 / rmse).log10()
}

/// RGB bytes as FLIP takes them: the image's sRGB-encoded 8-bit values, as a PNG holds.
fn flip_input(img: &Rgba32f) -> nv_flip::FlipImageRgb8 {
    let bytes: Vec<u8> = img
        .pixels
        .iter()
        .flat_map(|p| [p[0], p[1], p[2]].map(linear_to_srgb8))
        .collect();
    nv_flip::FlipImageRgb8::with_data(img.width, img.height, &bytes)
}

/// LDR-FLIP (nv-flip, default 67 pixels per degree) of test image `b` against reference
/// `a`, both taken as sRGB 8-bit. Returns the mean FLIP error and the error map coloured
/// with FLIP's magma map, as a linear image whose [`crate::image_io::save_png_srgb`]
/// reproduces the magma colours exactly.
pub fn flip(a: &Rgba32f, b: &Rgba32f) -> Result<(f64, Rgba32f), MetricsError> {
    check_sizes(a, b)?;
    let error_map = nv_flip::flip(
        flip_input(a),
        flip_input(b),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let errors = error_map.to_vec();
    let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
    let heat = error_map.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    let pixels = heat
        .chunks_exact(3)
        .map(|c| {
            [
                srgb8_to_linear(c[0]),
                srgb8_to_linear(c[1]),
                srgb8_to_linear(c[2]),
                1.0,
            ]
        })
        .collect();
    let heat_map = Rgba32f {
        width: a.width,
        height: a.height,
        pixels,
    };
    Ok((mean, heat_map))
}

/// RMSE, PSNR and mean FLIP of test image `b` against reference `a`; the sizes must match.
pub fn compare(a: &Rgba32f, b: &Rgba32f) -> Result<ErrorStats, MetricsError> {
    check_sizes(a, b)?;
    let rmse = rmse(a, b);
    let (mean_flip, _) = flip(a, b)?;
    Ok(ErrorStats {
        rmse,
        psnr: psnr(rmse),
        mean_flip,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::srgb_decode;

    /// A smooth test pattern with colour and structure for FLIP to see.
    fn pattern(width: u32, height: u32) -> Rgba32f {
        let pixels = (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as f32, (i / width) as f32);
                [
                    x / width as f32,
                    y / height as f32,
                    0.5 + 0.5 * (x * 0.3).sin() * (y * 0.2).cos(),
                    1.0,
                ]
            })
            .collect();
        Rgba32f {
            width,
            height,
            pixels,
        }
    }

    #[test]
    fn identical_images_have_no_error() {
        let a = pattern(64, 48);
        let stats = compare(&a, &a.clone()).unwrap();
        assert_eq!(stats.rmse, 0.0);
        assert_eq!(stats.psnr, f64::INFINITY);
        assert_eq!(stats.mean_flip, 0.0);
        let (_, heat) = flip(&a, &a).unwrap();
        assert_eq!((heat.width, heat.height), (64, 48));
        // Zero error is the first magma colour everywhere.
        assert!(heat.pixels.iter().all(|p| *p == heat.pixels[0]));
    }

    #[test]
    fn constant_offset_gives_analytic_rmse() {
        // Offsets are in display (sRGB-encoded) values, which is what rmse measures.
        let (x, y) = (0.25f32, 0.35f32);
        let a = Rgba32f::filled(5, 3, [srgb_decode(x), srgb_decode(x), srgb_decode(x), 1.0]);
        let mut b = Rgba32f::filled(5, 3, [srgb_decode(y), srgb_decode(y), srgb_decode(y), 0.0]);
        let e = rmse(&a, &b);
        assert!((e - 0.1).abs() < 1e-6, "{e}");
        assert!((psnr(e) - 20.0).abs() < 1e-4);
        // Only one channel of three off by 0.3: rmse = 0.3 / sqrt(3).
        b.pixels = vec![[srgb_decode(0.55), a.pixels[0][1], a.pixels[0][2], 1.0]; 15];
        let e = rmse(&a, &b);
        assert!((e - 0.3 / 3f64.sqrt()).abs() < 1e-6, "{e}");
        // Black vs white: 1 exactly; out-of-range and NaN values are clamped first.
        let black = Rgba32f::filled(2, 2, [f32::NAN, -1.0, 0.0, 1.0]);
        let white = Rgba32f::filled(2, 2, [1.0, 5.0, f32::INFINITY, 1.0]);
        assert_eq!(rmse(&black, &white), 1.0);
        assert_eq!(psnr(1.0), 0.0);
    }

    #[test]
    fn flip_of_black_against_white_is_large() {
        let black = Rgba32f::filled(32, 32, [0.0, 0.0, 0.0, 1.0]);
        let white = Rgba32f::filled(32, 32, [1.0, 1.0, 1.0, 1.0]);
        let (mean, heat) = flip(&black, &white).unwrap();
        assert!(mean > 0.5, "{mean}");
        assert!(mean <= 1.0, "{mean}");
        assert_eq!(heat.pixels.len(), 32 * 32);
        // A small change scores far lower than black against white.
        let a = pattern(64, 64);
        let mut b = a.clone();
        b.pixels[100][0] += 0.05;
        let small = compare(&a, &b).unwrap();
        assert!(small.mean_flip > 0.0 && small.mean_flip < 0.01, "{small:?}");
        assert!(small.psnr.is_finite() && small.psnr > 40.0, "{small:?}");
    }

    #[test]
    fn size_mismatch_is_an_error_naming_both_sizes() {
        let a = Rgba32f::filled(4, 3, [0.0; 4]);
        let b = Rgba32f::filled(3, 4, [0.0; 4]);
        let err = compare(&a, &b).unwrap_err().to_string();
        assert_eq!(err, "image sizes differ: reference is 4x3, test is 3x4");
        assert!(flip(&a, &b).is_err());
        let empty = Rgba32f::filled(0, 0, [0.0; 4]);
        assert!(compare(&empty, &empty).is_err());
        assert_eq!(rmse(&empty, &empty), 0.0);
    }
}
