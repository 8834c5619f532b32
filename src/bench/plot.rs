//! The bench studies' plots, drawn with `plotters` as SVG: log axes where the study spans
//! decades, tick marks with numbers, a grid, axis titles, a legend. The plots take generic
//! series (named points, fits, labelled marks); each study turns its rows into them
//! (`convergence::plot`, `filters::plot`, `subdivision::plot`), so this file knows no study.
//!
//! - [`fits_and_lines_svg`]: two log-log panels, points with each series' fitted power law
//!   (the legend gives the slope), and lines through series.
//! - [`marks_svg`]: one panel of labelled points on linear axes, a legend entry each.
//! - [`lines_and_marks_svg`]: a log-log panel of lines, and a panel (linear x, log y) of
//!   labelled points joined in order.

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A panel's caption and its axes' titles.
#[derive(Clone, Copy, Debug)]
pub struct Axes<'a> {
    pub caption: &'a str,
    pub x: &'a str,
    pub y: &'a str,
}

/// A named series of (x, y) points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// A fitted power law y = e^intercept * x^slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    pub slope: f64,
    pub intercept: f64,
}

/// One labelled point: `tag` is written beside it, `legend` (if any) in the legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    pub at: (f64, f64),
    pub tag: String,
    pub legend: Option<String>,
}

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

/// Two log-log panels side by side under `title`: on the left each series' points and its
/// fitted power law (a series without points is left out), on the right lines through each
/// series' points.
pub fn fits_and_lines_svg(
    title: &str,
    (fit_axes, fits): (&Axes, &[(Series, Fit)]),
    (line_axes, lines): (&Axes, &[Series]),
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e}"))?;
        let (left, right) = root.split_horizontally(550);
        fits_panel(&left, fit_axes, fits)?;
        lines_panel(&right, line_axes, lines, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

fn fits_panel(
    area: &DrawingArea<SVGBackend, Shift>,
    axes: &Axes,
    fits: &[(Series, Fit)],
) -> Result<()> {
    let all = || fits.iter().flat_map(|(s, _)| s.points.iter());
    let xs = log_range(all().map(|p| p.0), 1.3);
    let ys = log_range(all().map(|p| p.1), 1.4);
    let mut chart = log_log_chart(area, axes.caption, (xs.clone(), ys), (axes.x, axes.y))?;
    for (k, (s, fit)) in fits.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        if s.points.is_empty() {
            continue;
        }
        let Fit { slope, intercept } = *fit;
        // The fitted power law, over the points' x range.
        let line = [xs.start * 1.3, xs.end / 1.3].map(|n| (n, (intercept + slope * n.ln()).exp()));
        chart
            .draw_series(DashedLineSeries::new(line, 6, 4, color.stroke_width(1)))
            .map_err(|e| anyhow!("{e}"))?
            .label(format!("{}: slope {slope:+.2}", s.name))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    Ok(())
}

fn lines_panel(
    area: &DrawingArea<SVGBackend, Shift>,
    axes: &Axes,
    lines: &[Series],
    at: SeriesLabelPosition,
) -> Result<()> {
    let all = || lines.iter().flat_map(|s| s.points.iter());
    let xs = log_range(all().map(|p| p.0), 1.3);
    let ys = log_range(all().map(|p| p.1), 1.4);
    let mut chart = log_log_chart(area, axes.caption, (xs, ys), (axes.x, axes.y))?;
    for (k, s) in lines.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        chart
            .draw_series(LineSeries::new(s.points.clone(), color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(s.name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    legend(&mut chart, at)?;
    Ok(())
}

/// One panel of labelled points on linear axes, each its own colour and legend entry
/// (room on the right for the last point's tag), `axes.caption` its title.
pub fn marks_svg(axes: &Axes, marks: &[Mark]) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let xs = lin_range(marks.iter().map(|m| m.at.0));
        let xs = xs.start..xs.end + 0.15 * (xs.end - xs.start);
        let ys = lin_range(marks.iter().map(|m| m.at.1));
        let mut chart = ChartBuilder::on(&root)
            .caption(axes.caption, ("sans-serif", 16))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(62)
            .build_cartesian_2d(xs, ys)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .max_light_lines(2)
            .y_desc(axes.y)
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (k, m) in marks.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            // The point, and its tag a few pixels above and to the right of it.
            let mark = EmptyElement::at(m.at)
                + Circle::new((0, 0), 5, color.filled())
                + Text::new(
                    m.tag.clone(),
                    (7, -17),
                    ("sans-serif", 12).into_font().color(&color),
                );
            let drawn = chart
                .draw_series(std::iter::once(mark))
                .map_err(|e| anyhow!("{e}"))?;
            if let Some(l) = &m.legend {
                drawn
                    .label(l.as_str())
                    .legend(move |(x, y)| Circle::new((x + 8, y), 5, color.filled()));
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

/// Two panels side by side under `title`: lines through each series (log-log), and the
/// marks joined in order, linear x against log y.
pub fn lines_and_marks_svg(
    title: &str,
    (line_axes, lines): (&Axes, &[Series]),
    (mark_axes, marks): (&Axes, &[Mark]),
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e}"))?;
        let (left, right) = root.split_horizontally(550);
        lines_panel(&left, line_axes, lines, SeriesLabelPosition::LowerLeft)?;

        let xs = lin_range(marks.iter().map(|m| m.at.0));
        let xs = xs.start..xs.end + 0.15 * (xs.end - xs.start);
        let ys = log_range(marks.iter().map(|m| m.at.1), 1.4);
        let mut chart = ChartBuilder::on(&right)
            .caption(mark_axes.caption, ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(62)
            .build_cartesian_2d(xs, ys.log_scale())
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc(mark_axes.x)
            .y_desc(mark_axes.y)
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&sci)
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let color = COLORS[1];
        let pts: Vec<(f64, f64)> = marks.iter().map(|m| m.at).collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?;
        for m in marks {
            let mark = EmptyElement::at(m.at)
                + Circle::new((0, 0), 4, color.filled())
                + Text::new(m.tag.clone(), (7, -14), ("sans-serif", 12).into_font());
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

    fn axes() -> Axes<'static> {
        Axes {
            caption: "the caption",
            x: "x title (log)",
            y: "y title (log)",
        }
    }

    /// Points on exact power laws y = 0.1 * x^slope and their fits.
    fn power_laws() -> Vec<(Series, Fit)> {
        [("a", -0.5), ("b", -0.95)]
            .iter()
            .map(|&(name, slope)| {
                let points = (0..9)
                    .map(|k| (f64::from(1u32 << k), 0.1 * f64::from(1u32 << k).powf(slope)))
                    .collect();
                let fit = Fit {
                    slope,
                    intercept: 0.1f64.ln(),
                };
                (
                    Series {
                        name: name.into(),
                        points,
                    },
                    fit,
                )
            })
            .collect()
    }

    #[test]
    fn fits_and_lines_have_ticks_titles_and_each_slope() {
        let fits = power_laws();
        let lines: Vec<Series> = fits.iter().map(|(s, _)| s.clone()).collect();
        let svg = fits_and_lines_svg("test", (&axes(), &fits), (&axes(), &lines)).unwrap();
        for want in [
            "a: slope -0.50",
            "b: slope -0.95",
            "x title (log)",
            "the caption",
        ] {
            assert!(svg.contains(want), "{want} missing");
        }
        // Tick numbers are text elements of their own lines.
        for tick in ["1e-2", "1e-3", "10", "100"] {
            assert!(svg.lines().any(|l| l.trim() == tick), "tick {tick} missing");
        }
    }

    #[test]
    fn marks_carry_their_tags_and_legends() {
        let marks: Vec<Mark> = (0..3)
            .map(|k| Mark {
                at: (1.0 + k as f64, 0.05 - 0.01 * k as f64),
                tag: format!("m{k}"),
                legend: (k != 1).then(|| format!("mark {k} in the legend")),
            })
            .collect();
        let svg = marks_svg(&axes(), &marks).unwrap();
        for want in ["m0", "m1", "mark 0 in the legend", "mark 2 in the legend"] {
            assert!(svg.contains(want), "{want} missing");
        }
        assert!(!svg.contains("mark 1 in the legend"));
        assert!(svg.lines().any(|l| l.trim() == "3.00"), "an x tick");
        let both = lines_and_marks_svg(
            "both",
            (&axes(), &[power_laws()[0].0.clone()]),
            (&axes(), &marks),
        )
        .unwrap();
        assert!(both.contains("m2") && both.contains("the caption"));
    }
}
