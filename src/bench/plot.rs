//! The bench studies' plots, drawn with `plotters` as SVG: log axes where the study spans
//! decades, tick marks with numbers, a grid, axis titles, a legend.
//!
//! - [`convergence_svg`]: RMSE against samples per pattern (points, and the least-squares
//!   line whose slope the legend gives), and RMSE against the frame's GPU time.
//! - [`filters_svg`]: mean FLIP against the shade pass's GPU time, one point per filter mode.
//! - [`subdivision_svg`]: RMSE and mean FLIP against the subdivision level, and RMSE against
//!   the shade pass's GPU time.

use super::convergence::{convergence_fit, ConvergenceRow, PATTERNS};
use super::filters::Row as FilterRow;
use super::subdivision::Row as SubdivisionRow;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

const COLORS: [RGBColor; 6] = [
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x8c, 0x56, 0x4b),
];

/// The range of `v` widened by `pad` (a factor on log axes), never empty.
fn log_range(v: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) = v
        .filter(|x| x.is_finite() && *x > 0.0)
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        return 0.1..1.0;
    }
    let hi = if hi > lo { hi } else { lo * 10.0 };
    lo / pad..hi * pad
}

fn lin_range(v: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.12).max(hi.abs() * 0.05).max(1e-6);
    (lo - pad).max(0.0)..hi + pad
}

fn sci(v: &f64) -> String {
    format!("{v:.0e}")
}

fn short(v: &f64) -> String {
    if *v >= 10.0 || (*v >= 1.0 && v.fract().abs() < 1e-9) {
        format!("{v:.0}")
    } else if *v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The convergence study: two panels side by side (error against samples with fitted
/// slopes, and error against GPU time).
/// A chart with logarithmic axes on an SVG drawing.
type LogLogChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// A log-log chart on `area` in the style every panel shares: its caption, axis titles, the
/// tick formatters and a light grid.
fn log_log_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    caption: &str,
    (xs, ys): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> Result<LogLogChart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(62)
        .build_cartesian_2d(xs.log_scale(), ys.log_scale())
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&short)
        .y_label_formatter(&sci)
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(chart)
}

/// The series legend in the style every panel shares, at `at`.
fn legend<'a, 'b: 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    at: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| anyhow!("{e}"))
}

pub fn convergence_svg(rows: &[ConvergenceRow], title: &str) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e}"))?;
        let (left, right) = root.split_horizontally(550);
        samples_panel(&left, rows)?;
        time_panel(&right, rows)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

fn samples_panel(area: &DrawingArea<SVGBackend, Shift>, rows: &[ConvergenceRow]) -> Result<()> {
    let xs = log_range(rows.iter().map(|r| r.samples as f64), 1.3);
    let ys = log_range(rows.iter().map(|r| r.rmse), 1.4);
    let mut chart = log_log_chart(
        area,
        "RMSE against samples per pixel",
        (xs.clone(), ys),
        (
            "samples per pixel (log)",
            "RMSE against the reference (log)",
        ),
    )?;
    for (k, p) in PATTERNS.iter().enumerate() {
        let name = p.as_str();
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.pattern == name && r.rmse > 0.0)
            .map(|r| (r.samples as f64, r.rmse))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let (slope, b) = convergence_fit(rows, name);
        // The fitted power law rmse = e^b * n^slope, over the measured samples.
        let fit = [xs.start * 1.3, xs.end / 1.3].map(|n| (n, (b + slope * n.ln()).exp()));
        chart
            .draw_series(DashedLineSeries::new(fit, 6, 4, color.stroke_width(1)))
            .map_err(|e| anyhow!("{e}"))?
            .label(format!("{name}: slope {slope:+.2}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    Ok(())
}

fn time_panel(area: &DrawingArea<SVGBackend, Shift>, rows: &[ConvergenceRow]) -> Result<()> {
    let xs = log_range(rows.iter().map(|r| r.gpu_ms), 1.3);
    let ys = log_range(rows.iter().map(|r| r.rmse), 1.4);
    let mut chart = log_log_chart(
        area,
        "RMSE against GPU time per frame",
        (xs, ys),
        ("GPU ms per frame (log)", "RMSE against the reference (log)"),
    )?;
    for (k, p) in PATTERNS.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.pattern == p.as_str() && r.rmse > 0.0 && r.gpu_ms > 0.0)
            .map(|r| (r.gpu_ms, r.rmse))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(p.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// The filter study: mean FLIP against the shade pass's median GPU time, a labelled point
/// per mode (speed to the left, error down: the best mode sits lower left).
pub fn filters_svg(rows: &[FilterRow], title: &str) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        // Room on the right for the last point's name.
        let xs = lin_range(rows.iter().map(|r| r.shade_ms));
        let xs = xs.start..xs.end + 0.15 * (xs.end - xs.start);
        let ys = lin_range(rows.iter().map(|r| r.stats.mean_flip));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(62)
            .build_cartesian_2d(xs, ys)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("shade pass, median GPU ms")
            .max_light_lines(2)
            .y_desc("mean FLIP against the supersampled reference")
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (k, r) in rows.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let p = (r.shade_ms, r.stats.mean_flip);
            let label = format!("{} (PSNR {:.1} dB)", r.mode, r.stats.psnr);
            // The point, and its name a few pixels above and to the right of it.
            let mark = EmptyElement::at(p)
                + Circle::new((0, 0), 5, color.filled())
                + Text::new(
                    r.mode.to_string(),
                    (7, -17),
                    ("sans-serif", 12).into_font().color(&color),
                );
            chart
                .draw_series(std::iter::once(mark))
                .map_err(|e| anyhow!("{e}"))?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, color.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

/// One figure of a subdivision row.
type RowValue = fn(&SubdivisionRow) -> f64;

/// The subdivision study: two panels, the error (RMSE and mean FLIP) against the level
/// (log-log), and RMSE against the shade pass's median GPU time.
pub fn subdivision_svg(rows: &[SubdivisionRow], title: &str) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e}"))?;
        let (left, right) = root.split_horizontally(550);
        let level = |r: &SubdivisionRow| r.level as f64;
        let series: [(&str, RowValue); 2] = [
            ("RMSE", |r| r.stats.rmse),
            ("mean FLIP", |r| r.stats.mean_flip),
        ];
        let xs = log_range(rows.iter().map(level), 1.3);
        let ys = log_range(
            rows.iter().flat_map(|r| [r.stats.rmse, r.stats.mean_flip]),
            1.4,
        );
        let mut chart = log_log_chart(
            &left,
            "Error against the subdivision level",
            (xs, ys),
            (
                "subdivide n (each triangle into n^2; log)",
                "affine against perspective-correct (log)",
            ),
        )?;
        for (k, (name, f)) in series.into_iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| f(r) > 0.0)
                .map(|r| (level(r), f(r)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerLeft)?;

        let xs = lin_range(rows.iter().map(|r| r.shade_ms));
        let xs = xs.start..xs.end + 0.15 * (xs.end - xs.start);
        let ys = log_range(rows.iter().map(|r| r.stats.rmse), 1.4);
        let mut chart = ChartBuilder::on(&right)
            .caption("RMSE against the shade pass's GPU time", ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(62)
            .build_cartesian_2d(xs, ys.log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("shade pass, median GPU ms")
            .y_desc("RMSE (log)")
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&sci)
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let color = COLORS[1];
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.stats.rmse > 0.0)
            .map(|r| (r.shade_ms, r.stats.rmse))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?;
        for (r, p) in rows.iter().zip(&pts) {
            let mark = EmptyElement::at(*p)
                + Circle::new((0, 0), 4, color.filled())
                + Text::new(
                    format!("n = {}", r.level),
                    (7, -14),
                    ("sans-serif", 12).into_font(),
                );
            chart
                .draw_series(std::iter::once(mark))
                .map_err(|e| anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows on exact power laws: rmse = 0.1 * n^slope, each pattern its own slope.
    pub fn synthetic_rows() -> Vec<ConvergenceRow> {
        let slopes = [-0.5, -0.75, -0.8, -0.85, -0.95];
        let mut rows = Vec::new();
        for (p, s) in PATTERNS.iter().zip(slopes) {
            for k in 0..9 {
                let n = 1u32 << k;
                rows.push(ConvergenceRow {
                    samples: n,
                    pattern: p.as_str().into(),
                    gpu_ms: 0.4 * n as f64,
                    rmse: 0.1 * (n as f64).powf(s),
                    psnr: 0.0,
                    flip: 0.0,
                });
            }
        }
        rows
    }

    #[test]
    fn convergence_plot_has_ticks_labels_and_each_fitted_slope() {
        let svg = convergence_svg(&synthetic_rows(), "test").unwrap();
        if let Some(dir) = &crate::config::Config::get().hooks.plot_dir {
            std::fs::write(dir.join("convergence-test.svg"), &svg).unwrap();
        }
        for want in [
            "random: slope -0.50",
            "sobol: slope -0.95",
            "samples per pixel (log)",
            "GPU ms per frame (log)",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
        // Tick numbers are text elements of their own lines.
        for tick in ["1e-2", "1e-3", "10", "100"] {
            assert!(svg.lines().any(|l| l.trim() == tick), "tick {tick} missing");
        }
    }

    #[test]
    fn filters_plot_names_every_mode_with_its_psnr() {
        let rows: Vec<FilterRow> = super::super::filters::MODES
            .iter()
            .enumerate()
            .map(|(k, m)| FilterRow {
                mode: m.name,
                anisotropy: m.anisotropy,
                footprint: m.footprint,
                shade_ms: 1.0 + k as f64,
                stats: crate::metrics::ErrorStats {
                    rmse: 0.1 / (1.0 + k as f64),
                    psnr: 20.0 + k as f64,
                    mean_flip: 0.05 - 0.01 * k as f64,
                },
            })
            .collect();
        let svg = filters_svg(&rows, "filters").unwrap();
        for want in [
            "nearest (PSNR 20.0 dB)",
            "trilinear+aniso16 (PSNR 24.0 dB)",
            "shade pass, median GPU ms",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
        assert!(svg.lines().any(|l| l.trim() == "3.00"), "an x tick");
    }

    #[test]
    fn subdivision_plot_has_both_panels_and_every_level() {
        let rows: Vec<SubdivisionRow> = super::super::subdivision::LEVELS
            .iter()
            .map(|&n| SubdivisionRow {
                level: n,
                triangles: 4 * (n * n) as usize,
                shade_ms: 1.0 + 0.01 * (n * n) as f64,
                stats: crate::metrics::ErrorStats {
                    rmse: 0.1 / (n * n) as f64,
                    psnr: 20.0,
                    mean_flip: 0.05 / n as f64,
                },
            })
            .collect();
        let svg = subdivision_svg(&rows, "subdivision").unwrap();
        for want in [
            "RMSE",
            "mean FLIP",
            "n = 1",
            "n = 32",
            "shade pass, median GPU ms",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
    }
}
