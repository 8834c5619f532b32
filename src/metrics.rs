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
    let (errors, heat_map) = flip_map(a, b)?;
    let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
    Ok((mean, heat_map))
}

/// Per-pixel LDR-FLIP errors (row-major, in [0, 1]) of `b` against `a`, and the magma heat
/// map of [`flip`].
pub fn flip_map(a: &Rgba32f, b: &Rgba32f) -> Result<(Vec<f32>, Rgba32f), MetricsError> {
    check_sizes(a, b)?;
    let error_map = nv_flip::flip(
        flip_input(a),
        flip_input(b),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let errors = error_map.to_vec();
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
    Ok((errors, heat_map))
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

/// The `p`-th percentile (0 < p <= 100) of `values` by nearest rank: sorted ascending, the
/// value at 1-based rank ceil(p/100 * n). So p = 100 is the maximum and, of 10 values,
/// p = 50 is the 5th smallest. 0 for no values; NaN counts as 0.
pub fn percentile(values: &[f32], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v: Vec<f64> = values
        .iter()
        .map(|&x| if x.is_nan() { 0.0 } else { f64::from(x) })
        .collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    // The small epsilon keeps p/100 * n exact where it is an integer (0.99 * 100 = 99).
    let rank = ((p / 100.0) * n as f64 - 1e-9).ceil().clamp(1.0, n as f64) as usize;
    v[rank - 1]
}

/// How many of `errors` exceed `delta` (strictly).
pub fn pixels_over(errors: &[f32], delta: f64) -> u64 {
    errors.iter().filter(|&&e| f64::from(e) > delta).count() as u64
}

/// A rectangle of an image: x, y (top left), width, height, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Crop {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl std::str::FromStr for Crop {
    type Err = String;
    /// `X,Y,W,H` (also `WxH+X+Y`, as ImageMagick writes it).
    fn from_str(s: &str) -> Result<Crop, String> {
        let bad = || format!("expected X,Y,W,H (or WxH+X+Y) in pixels, got {s:?}");
        let nums: Vec<u32> = if s.contains('x') && s.contains('+') {
            let (wh, xy) = s.split_once('+').ok_or_else(bad)?;
            let (w, h) = wh.split_once('x').ok_or_else(bad)?;
            let (x, y) = xy.split_once('+').ok_or_else(bad)?;
            [x, y, w, h]
                .iter()
                .map(|t| t.trim().parse().map_err(|_| bad()))
                .collect::<Result<_, _>>()?
        } else {
            s.split(',')
                .map(|t| t.trim().parse().map_err(|_| bad()))
                .collect::<Result<_, _>>()?
        };
        if nums.len() != 4 || nums[2] == 0 || nums[3] == 0 {
            return Err(bad());
        }
        Ok(Crop {
            x: nums[0],
            y: nums[1],
            width: nums[2],
            height: nums[3],
        })
    }
}

/// The part of `img` inside `c`; an error when it does not fit.
pub fn crop(img: &Rgba32f, c: Crop) -> Result<Rgba32f, String> {
    if u64::from(c.x) + u64::from(c.width) > u64::from(img.width)
        || u64::from(c.y) + u64::from(c.height) > u64::from(img.height)
    {
        return Err(format!(
            "crop {}x{}+{}+{} does not fit in the {}x{} image",
            c.width, c.height, c.x, c.y, img.width, img.height
        ));
    }
    let mut pixels = Vec::with_capacity((c.width * c.height) as usize);
    for y in c.y..c.y + c.height {
        let row = (y * img.width) as usize;
        pixels.extend_from_slice(&img.pixels[row + c.x as usize..row + (c.x + c.width) as usize]);
    }
    Ok(Rgba32f {
        width: c.width,
        height: c.height,
        pixels,
    })
}

/// A limit on how many pixels may differ by more than the delta.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PixelLimit {
    Count(u64),
    /// A fraction of the pixels, in [0, 1].
    Fraction(f64),
}

impl PixelLimit {
    /// The largest allowed count among `total` pixels.
    pub fn allowed(self, total: u64) -> u64 {
        match self {
            PixelLimit::Count(n) => n,
            PixelLimit::Fraction(f) => (f * total as f64).floor() as u64,
        }
    }
}

impl std::fmt::Display for PixelLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PixelLimit::Count(n) => write!(f, "{n}"),
            PixelLimit::Fraction(x) => write!(f, "{}%", x * 100.0),
        }
    }
}

impl std::str::FromStr for PixelLimit {
    type Err = String;
    /// `N` (a count) or `F%` (a percentage of the pixels).
    fn from_str(s: &str) -> Result<PixelLimit, String> {
        let s = s.trim();
        if let Some(pct) = s.strip_suffix('%') {
            match pct.trim().parse::<f64>() {
                Ok(v) if (0.0..=100.0).contains(&v) => Ok(PixelLimit::Fraction(v / 100.0)),
                _ => Err(format!(
                    "expected a percentage in [0, 100] like 0.5%, got {s:?}"
                )),
            }
        } else {
            s.parse::<u64>()
                .map(PixelLimit::Count)
                .map_err(|_| format!("expected a pixel count or a percentage like 0.5%, got {s:?}"))
        }
    }
}

/// `P:T`: the P-th percentile (0 < P <= 100) of the per-pixel FLIP error must be at most T.
pub fn parse_percentile(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("expected P:T like 99:0.1 (0 < P <= 100, T >= 0), got {s:?}");
    let (p, t) = s.split_once(':').ok_or_else(bad)?;
    let p: f64 = p.trim().parse().map_err(|_| bad())?;
    let t: f64 = t.trim().parse().map_err(|_| bad())?;
    let p_ok = p > 0.0 && p <= 100.0;
    let t_ok = t.is_finite() && t >= 0.0;
    if !p_ok || !t_ok {
        return Err(bad());
    }
    Ok((p, t))
}

/// The default per-pixel FLIP error over which a pixel counts for [`Limits::max_pixels`].
pub const DEFAULT_DELTA: f64 = 0.1;

/// Limits on the error of a test image against its reference; `None` is not checked.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Limits {
    pub max_mean_flip: Option<f64>,
    /// (P, T): the P-th percentile of the per-pixel FLIP error at most T.
    pub percentile: Option<(f64, f64)>,
    /// At most this many pixels with a FLIP error over `delta`.
    pub max_pixels: Option<PixelLimit>,
    /// The per-pixel FLIP error that counts a pixel for `max_pixels` (default [`DEFAULT_DELTA`]).
    pub delta: Option<f64>,
}

/// What a comparison measured, for [`Limits::violations`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Figures {
    pub rmse: f64,
    pub mean_flip: f64,
    /// The percentile value for the limit's P (None without a percentile limit).
    pub percentile: Option<f64>,
    /// Pixels whose FLIP error exceeds the delta.
    pub pixels_over: u64,
    pub delta: f64,
    pub pixels: u64,
}

/// Measure `b` against `a` (each optionally cropped first) for `limits`.
pub fn measure(
    a: &Rgba32f,
    b: &Rgba32f,
    limits: &Limits,
) -> Result<(Figures, Rgba32f), MetricsError> {
    measure_ignoring(a, b, limits, &[])
}

/// As [`measure`], the pixels inside any of `ignore` counting for nothing: FLIP is computed
/// over the whole image (its filters see the ignored pixels' neighbourhood as it is), then
/// every figure (RMSE, mean, percentile, pixels over delta, the pixel count) is over the
/// other pixels only; none left gives zeros. Ignored pixels are grey in the heat map.
/// Rectangles are clipped to the image.
pub fn measure_ignoring(
    a: &Rgba32f,
    b: &Rgba32f,
    limits: &Limits,
    ignore: &[Crop],
) -> Result<(Figures, Rgba32f), MetricsError> {
    let (mut errors, mut heat) = flip_map(a, b)?;
    let (rmse, mean_flip) = if ignore.is_empty() {
        let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
        (rmse(a, b), mean)
    } else {
        let w = a.width as usize;
        let inside = |i: usize| {
            let (x, y) = ((i % w) as u64, (i / w) as u64);
            ignore.iter().any(|c| {
                x >= u64::from(c.x)
                    && x < u64::from(c.x) + u64::from(c.width)
                    && y >= u64::from(c.y)
                    && y < u64::from(c.y) + u64::from(c.height)
            })
        };
        let mut kept = Vec::with_capacity(errors.len());
        let mut sq = 0.0;
        for (i, e) in errors.iter().enumerate() {
            if inside(i) {
                heat.pixels[i] = [0.2, 0.2, 0.2, 1.0];
                continue;
            }
            kept.push(*e);
            let (p, q) = (a.pixels[i], b.pixels[i]);
            for c in 0..3 {
                let d = display(p[c]) - display(q[c]);
                sq += d * d;
            }
        }
        errors = kept;
        let n = errors.len().max(1) as f64;
        let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / n;
        ((sq / (3.0 * n)).sqrt(), mean)
    };
    let delta = limits.delta.unwrap_or(DEFAULT_DELTA);
    Ok((
        Figures {
            rmse,
            mean_flip,
            percentile: limits.percentile.map(|(p, _)| percentile(&errors, p)),
            pixels_over: pixels_over(&errors, delta),
            delta,
            pixels: errors.len() as u64,
        },
        heat,
    ))
}

impl Limits {
    /// Every limit the figures exceed, each as one phrase ("mean FLIP 0.031 > 0.02").
    pub fn violations(&self, f: &Figures) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(m) = self.max_mean_flip {
            if f.mean_flip > m {
                v.push(format!("mean FLIP {:.5} > {m}", f.mean_flip));
            }
        }
        if let (Some((p, t)), Some(value)) = (self.percentile, f.percentile) {
            if value > t {
                v.push(format!("p{p} FLIP {value:.5} > {t}"));
            }
        }
        if let Some(limit) = self.max_pixels {
            let allowed = limit.allowed(f.pixels);
            if f.pixels_over > allowed {
                v.push(format!(
                    "{} pixels over FLIP {} > {limit} (of {})",
                    f.pixels_over, f.delta, f.pixels
                ));
            }
        }
        v
    }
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

    #[test]
    fn percentile_by_nearest_rank() {
        // 0.0, 0.1, ..., 0.9 in a scrambled order.
        let v: Vec<f32> = [3, 9, 0, 5, 1, 8, 2, 7, 4, 6]
            .iter()
            .map(|&i| i as f32 / 10.0)
            .collect();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-7;
        assert!(close(percentile(&v, 50.0), 0.4)); // rank ceil(5) = 5
        assert!(close(percentile(&v, 51.0), 0.5)); // rank ceil(5.1) = 6
        assert!(close(percentile(&v, 99.0), 0.9)); // rank ceil(9.9) = 10
        assert!(close(percentile(&v, 100.0), 0.9));
        assert!(close(percentile(&v, 10.0), 0.0)); // rank 1
        assert!(close(percentile(&v, 0.001), 0.0));
        // 1000 values with 10 ones: p99 is rank 990, still 0; p99.1 is rank 991, a one.
        let mut w = vec![0.0f32; 990];
        w.extend([1.0; 10]);
        assert_eq!(percentile(&w, 99.0), 0.0);
        assert_eq!(percentile(&w, 99.1), 1.0);
        assert_eq!(percentile(&[], 50.0), 0.0);
        assert_eq!(percentile(&[f32::NAN, 0.5], 50.0), 0.0);
    }

    #[test]
    fn pixels_over_counts_strictly_greater() {
        // Values exact in f32, so the comparison in f64 is exact too.
        let e = [0.0f32, 0.125, 0.25, 0.5, 0.75, 1.0];
        assert_eq!(pixels_over(&e, 0.125), 4);
        assert_eq!(pixels_over(&e, 0.0), 5);
        assert_eq!(pixels_over(&e, 1.0), 0);
        assert_eq!(PixelLimit::Count(3).allowed(1000), 3);
        assert_eq!(PixelLimit::Fraction(0.005).allowed(57_600), 288);
        assert_eq!(
            "0.5%".parse::<PixelLimit>(),
            Ok(PixelLimit::Fraction(0.005))
        );
        assert_eq!("300".parse::<PixelLimit>(), Ok(PixelLimit::Count(300)));
        assert!("-3".parse::<PixelLimit>().is_err());
        assert!("101%".parse::<PixelLimit>().is_err());
    }

    #[test]
    fn percentile_and_crop_arguments_parse() {
        assert_eq!(parse_percentile("99:0.1"), Ok((99.0, 0.1)));
        assert_eq!(parse_percentile(" 99.9 : 0 "), Ok((99.9, 0.0)));
        for bad in ["99", "0:0.1", "101:0.1", "99:-1", "a:b", "99:inf"] {
            assert!(parse_percentile(bad).is_err(), "{bad}");
        }
        let c = Crop {
            x: 1,
            y: 2,
            width: 3,
            height: 4,
        };
        assert_eq!("1,2,3,4".parse::<Crop>(), Ok(c));
        assert_eq!("3x4+1+2".parse::<Crop>(), Ok(c));
        assert!("1,2,0,4".parse::<Crop>().is_err());
        assert!("1,2,3".parse::<Crop>().is_err());
    }

    #[test]
    fn crop_takes_the_rectangle_and_refuses_what_does_not_fit() {
        let mut img = Rgba32f::filled(5, 4, [0.0; 4]);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            p[0] = i as f32;
        }
        let c = crop(&img, "1,2,3,2".parse().unwrap()).unwrap();
        assert_eq!((c.width, c.height), (3, 2));
        let got: Vec<f32> = c.pixels.iter().map(|p| p[0]).collect();
        assert_eq!(got, [11.0, 12.0, 13.0, 16.0, 17.0, 18.0]);
        let err = crop(&img, "3,0,3,1".parse().unwrap()).unwrap_err();
        assert_eq!(err, "crop 3x1+3+0 does not fit in the 5x4 image");
    }

    /// A 320x180 grey-blue image with a w x h yellow block at (150, 80).
    fn with_block(w: usize, h: usize) -> (Rgba32f, Rgba32f) {
        let a = Rgba32f::filled(320, 180, [0.2, 0.3, 0.4, 1.0]);
        let mut b = a.clone();
        for y in 80..80 + h {
            for x in 150..150 + w {
                b.pixels[y * 320 + x] = [1.0, 1.0, 0.0, 1.0];
            }
        }
        (a, b)
    }

    #[test]
    fn small_local_changes_pass_the_mean_and_fail_the_other_limits() {
        // The numbers: mean FLIP 0.02 on 320x180 (57,600 pixels) lets about 1,150
        // pixels at full error through.
        let limits = Limits {
            max_mean_flip: Some(0.02),
            percentile: Some((99.0, 0.1)),
            max_pixels: Some(PixelLimit::Count(100)),
            delta: None,
        };
        // 600 pixels (25x24, 1%): p99 is rank 57,024, and FLIP spreads the 600 over more than
        // the 576 worst pixels.
        let (a, b) = with_block(25, 24);
        let (f, heat) = measure(&a, &b, &limits).unwrap();
        eprintln!("600 px: {f:?}");
        assert_eq!((heat.width, heat.height), (320, 180));
        assert!(f.mean_flip < 0.02, "{f:?}");
        assert!(f.percentile.unwrap() > 0.1, "{f:?}");
        // A missing 300-pixel object (20x15, 0.5%): the count sees it. FLIP's spatial
        // filters spread a strong edge over its neighbours (about 800 pixels over 0.1 here),
        // so p99 sees this one too; the mean stays under 0.02.
        let (a, b) = with_block(20, 15);
        let (f, _) = measure(&a, &b, &limits).unwrap();
        eprintln!("300 px: {f:?}");
        assert!(f.mean_flip < 0.02 && f.mean_flip > 0.002, "{f:?}");
        assert!(f.pixels_over >= 300 && f.pixels_over < 1000, "{f:?}");
        let v = limits.violations(&f);
        assert_eq!(v.len(), 2, "{v:?}");
        assert!(v[0].starts_with("p99 FLIP"), "{v:?}");
        assert!(v[1].contains("pixels over FLIP 0.1 > 100"), "{v:?}");
        // With a limit of 1,000 pixels (and no percentile) it passes: the limits are exact.
        let loose = Limits {
            max_pixels: Some(PixelLimit::Count(1000)),
            ..limits
        };
        let loose = Limits {
            percentile: None,
            ..loose
        };
        assert!(loose.violations(&f).is_empty());
        // Identical images pass every limit.
        let (same, _) = measure(&a, &a, &limits).unwrap();
        assert_eq!(
            (same.mean_flip, same.percentile, same.pixels_over),
            (0.0, Some(0.0), 0)
        );
        assert!(limits.violations(&same).is_empty());
    }
}
