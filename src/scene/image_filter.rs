//! `[filter]`: the rendered image convolved with a kernel by the accumulation buffer, as the
//! OpenGL Programming Guide does it: one `glAccum(GL_ACCUM, w)` of the image shifted by whole
//! pixels per tap (`passes::filter`). Here the kernels and the CPU reference.

use crate::scene::types::FilterKernel;
pub use crate::scene::types::ImageFilter;

/// The largest kernel side (odd): 15 x 15 = 225 taps.
pub const MAX_FILTER_SIZE: u32 = 15;

/// One tap: the source pixel at (x + dx, y + dy) times `weight`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tap {
    pub dx: i32,
    pub dy: i32,
    pub weight: f32,
}

impl ImageFilter {
    /// A named kernel: blur3 (3x3 box), gauss5 (5x5 binomial, [1 4 6 4 1] / 16 squared),
    /// sharpen (5 at the centre, -1 at its four neighbours), edge (the 8-neighbour Laplacian).
    pub fn named(k: FilterKernel) -> Self {
        let (size, weights): (u32, Vec<f32>) = match k {
            FilterKernel::Blur3 => (3, vec![1.0 / 9.0; 9]),
            FilterKernel::Gauss5 => {
                let b = [1.0f32, 4.0, 6.0, 4.0, 1.0];
                (
                    5,
                    b.iter()
                        .flat_map(|y| b.iter().map(move |x| x * y / 256.0))
                        .collect(),
                )
            }
            FilterKernel::Sharpen => (3, vec![0.0, -1.0, 0.0, -1.0, 5.0, -1.0, 0.0, -1.0, 0.0]),
            FilterKernel::Edge => (3, vec![-1.0, -1.0, -1.0, -1.0, 8.0, -1.0, -1.0, -1.0, -1.0]),
        };
        ImageFilter { size, weights }
    }

    /// The taps in the order they are accumulated: row-major, zero weights left out (an
    /// ACCUM of weight 0 adds nothing).
    pub fn taps(&self) -> Vec<Tap> {
        let r = (self.size / 2) as i32;
        let n = self.size as i32;
        (0..n * n)
            .filter(|&i| self.weights[i as usize] != 0.0)
            .map(|i| Tap {
                dx: i % n - r,
                dy: i / n - r,
                weight: self.weights[i as usize],
            })
            .collect()
    }
}

/// What each source texel is clamped to (+-) before its tap's multiply: f32::MAX / (2 sum |w|),
/// so no product or partial sum of the taps can overflow, and a kernel with negative weights
/// never adds +Inf and -Inf (NaN). At least 7.5e35 for the largest kernel of unit weights:
/// real content never reaches it, so the clamp changes no bit of a real image.
pub fn bound(taps: &[Tap]) -> f32 {
    let sum: f64 = taps.iter().map(|t| f64::from(t.weight.abs())).sum();
    (f64::from(f32::MAX) / (2.0 * sum.max(1.0))) as f32
}

/// The CPU reference, in f32 with the GPU's order: per pixel, start from 0 and add
/// `weight * source` of each tap in [`ImageFilter::taps`]'s order (clamp to edge), each
/// source value first clamped to +-[`bound`]; the alpha is the pixel's own. Each product and
/// sum rounds as one f32 operation, as the shader's multiply and the blend's add do.
pub fn convolve_f32(
    filter: &ImageFilter,
    width: u32,
    height: u32,
    src: &[[f32; 4]],
) -> Vec<[f32; 4]> {
    let taps = filter.taps();
    let b = bound(&taps);
    let (w, h) = (width as i32, height as i32);
    let mut out = Vec::with_capacity(src.len());
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0f32; 4];
            for t in &taps {
                let sx = (x + t.dx).clamp(0, w - 1);
                let sy = (y + t.dy).clamp(0, h - 1);
                let p = src[(sy * w + sx) as usize];
                for c in 0..3 {
                    acc[c] += t.weight * p[c].clamp(-b, b);
                }
            }
            // The alpha draw adds rgb 0 and the pixel's alpha to an alpha of 0.
            let a = src[(y * w + x) as usize][3];
            for v in acc.iter_mut().take(3) {
                *v += 0.0;
            }
            acc[3] = 0.0 + a;
            out.push(acc);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_kernels_sum_to_their_gain() {
        let sum = |k| {
            ImageFilter::named(k)
                .weights
                .iter()
                .map(|&w| w as f64)
                .sum::<f64>()
        };
        assert!((sum(FilterKernel::Blur3) - 1.0).abs() < 1e-6);
        assert!((sum(FilterKernel::Gauss5) - 1.0).abs() < 1e-12);
        assert!((sum(FilterKernel::Sharpen) - 1.0).abs() < 1e-12);
        assert_eq!(sum(FilterKernel::Edge), 0.0);
        assert_eq!(ImageFilter::named(FilterKernel::Sharpen).taps().len(), 5);
        assert_eq!(ImageFilter::named(FilterKernel::Gauss5).taps().len(), 25);
    }

    #[test]
    fn taps_run_row_major_from_the_top_left() {
        let t = ImageFilter::named(FilterKernel::Blur3).taps();
        assert_eq!((t[0].dx, t[0].dy), (-1, -1));
        assert_eq!((t[1].dx, t[1].dy), (0, -1));
        assert_eq!((t[8].dx, t[8].dy), (1, 1));
    }

    #[test]
    fn cpu_convolution_clamps_to_the_edge() {
        // A 3x1 image [1, 2, 4] under a horizontal [1 0 0; ...] shift: each pixel takes its left
        // neighbour, the first its own value.
        let f = ImageFilter {
            size: 3,
            weights: vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
        let src = [
            [1.0, 0.0, 0.0, 0.5],
            [2.0, 0.0, 0.0, 0.5],
            [4.0, 0.0, 0.0, 0.5],
        ];
        let out = convolve_f32(&f, 3, 1, &src);
        assert_eq!(
            out.iter().map(|p| p[0]).collect::<Vec<_>>(),
            [1.0, 1.0, 2.0]
        );
        assert!(out.iter().all(|p| p[3] == 0.5));
    }
}
