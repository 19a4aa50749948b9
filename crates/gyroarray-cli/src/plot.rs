//! SVG plots (plotters' SVG backend: text is written as SVG text, no font files needed).
//!
//! Every plot keeps its legend in a panel to the right of the plot area (it never covers a
//! point), draws major grid lines only (minor lines packed at the top of a log decade read as
//! a band), gives each reference line its own swatch, and says when a series lies on an
//! earlier one (drawn dashed over it, `(on NAME)` in the legend) instead of hiding it.

use gyroarray::allan::{Curve, NoiseFit};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One channel on an Allan plot.
pub struct Series<'a> {
    pub name: &'a str,
    pub curve: &'a Curve,
    pub fit: Option<&'a NoiseFit>,
}

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(90, 90, 90),
];

/// Width of the legend panel right of the plot area, px.
pub const LEGEND_WIDTH: u32 = 270;
/// Width of every plot, px.
pub const PLOT_WIDTH: u32 = 1000;
const GRID: RGBColor = RGBColor(225, 225, 225);
const GUIDE: RGBColor = RGBColor(70, 70, 70);

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    Dot,
    Line,
    Dashed(u32, u32),
    DotLine,
}

struct Entry {
    label: String,
    color: RGBColor,
    swatch: Swatch,
}

/// The axes of every plot: labels by [`tick`], major grid lines only, light grey.
macro_rules! mesh {
    ($chart:expr, $x:expr, $y:expr) => {
        $chart
            .configure_mesh()
            .x_desc($x)
            .y_desc($y)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(err)?
    };
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// `c` blended with white: `amount` of it kept (an opaque colour, so that the SVG needs no
/// transparency and overlapping faint lines do not darken).
fn mix(c: RGBColor, amount: f64) -> RGBColor {
    let m = |v: u8| (255.0 - (255.0 - v as f64) * amount).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// `s` cut to `n` characters, with an ellipsis.
fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n { s.to_string() } else { s.chars().take(n - 1).collect::<String>() + "…" }
}

/// The legend panel: one row per entry, from the top of the plot area.
fn draw_legend(area: &DrawingArea<SVGBackend<'_>, Shift>, entries: &[Entry], top: i32) -> Result<(), String> {
    let font = ("sans-serif", 13).into_font();
    for (i, e) in entries.iter().enumerate() {
        let y = top + 22 * i as i32;
        let (x0, x1) = (8, 38);
        match e.swatch {
            Swatch::Dot => area.draw(&Circle::new((x0 + 15, y), 4, e.color.filled())).map_err(err)?,
            Swatch::Line => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], e.color.stroke_width(2))).map_err(err)?
            }
            Swatch::DotLine => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], e.color.stroke_width(2))).map_err(err)?;
                area.draw(&Circle::new((x0 + 15, y), 4, e.color.filled())).map_err(err)?;
            }
            Swatch::Dashed(size, gap) => area
                .draw(&plotters::element::DashedPathElement::new(
                    vec![(x0, y), (x1, y)],
                    size,
                    gap,
                    e.color.stroke_width(2),
                ))
                .map_err(err)?,
        }
        area.draw(&Text::new(short(&e.label, 34), (x1 + 8, y - 7), font.clone())).map_err(err)?;
    }
    Ok(())
}

/// A tick label: two significant digits, without trailing zeros; powers of ten beyond
/// 1e-3..1e4.
pub fn tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e4).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let digits = (1 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Tick values of a log axis from `lo` to `hi`: 1, 2 and 5 of each decade, or every digit
/// when that gives fewer than four (a range of less than a decade or so).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let ticks = |digits: &[f64]| -> Vec<f64> {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (a..=b).flat_map(|e| digits.iter().map(move |d| d * 10f64.powi(e))).filter(|v| (lo..=hi).contains(v)).collect()
    };
    let coarse = ticks(&[1.0, 2.0, 5.0]);
    if coarse.len() >= 4 { coarse } else { ticks(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]) }
}

/// Index of an earlier series `ys[i]` lies on, as the eye sees it: the same length, the rms
/// difference within `tol` and no value farther than five times it.
fn lies_on(ys: &[Vec<f64>], i: usize, tol: f64) -> Option<usize> {
    (0..i).find(|&j| {
        let d: Vec<f64> =
            ys[i].iter().zip(&ys[j]).map(|(a, b)| a - b).filter(|d| d.is_finite() || d.is_nan()).collect();
        let d: Vec<f64> = d.into_iter().map(|d| if d.is_nan() { 0.0 } else { d }).collect();
        ys[j].len() == ys[i].len()
            && !d.is_empty()
            && (d.iter().map(|d| d * d).sum::<f64>() / d.len() as f64).sqrt() <= tol
            && d.iter().all(|d| d.abs() <= 5.0 * tol)
    })
}

/// A log-log Allan deviation plot: points with their confidence intervals, the fitted model
/// of each channel, and reference lines of slope -1/2 (ARW), 0 (bias instability) and +1/2
/// (RRW) through the first channel's fitted terms, each with its own swatch and value.
pub fn allan_svg(series: &[Series<'_>], title: &str, ylabel: &str) -> Result<String, String> {
    let pts = series.iter().flat_map(|s| s.curve.points.iter()).filter(|p| p.dev > 0.0 && p.ci_low > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for p in pts {
        x0 = x0.min(p.tau_s);
        x1 = x1.max(p.tau_s);
        y0 = y0.min(p.ci_low);
        y1 = y1.max(p.ci_high.min(p.dev * 10.0));
    }
    if !(x0.is_finite() && x1 > x0 && y0.is_finite() && y1 > y0) {
        return Err("no positive points to plot".into());
    }
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 2.0, y1 * 2.0);
    // Compared in log: 2% apart is a pixel or two on these axes.
    let devs: Vec<Vec<f64>> = series.iter().map(|s| s.curve.points.iter().map(|p| p.dev.ln()).collect()).collect();
    // The channels first, then the guides, then how to read them.
    let (mut entries, mut guides) = (Vec::new(), Vec::new());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PLOT_WIDTH, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (left, right) = root.split_horizontally(PLOT_WIDTH - LEGEND_WIDTH);
        let mut chart = ChartBuilder::on(&left)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        mesh!(chart, "averaging time tau, s", ylabel);
        let grid: Vec<f64> = (0..=200).map(|k| x0 * (x1 / x0).powf(k as f64 / 200.0)).collect();
        // Slope references through the first fitted channel's terms, under the data.
        if let Some(f) = series.iter().find_map(|s| s.fit) {
            let p = f.params();
            let n = p.arw.deg_per_sqrt_s_value();
            let b = p.bias_instability.deg_per_s_value() * gyroarray::noise::FLICKER_FLOOR;
            let k = p.rrw.deg_per_s_per_sqrt_s_value();
            let (sh, h) = (gyroarray::units::SQRT_S_PER_H, gyroarray::units::S_PER_H);
            // (label, value at tau_ref, slope, tau_ref, dash): N at 1 s, 0.664 B flat, K at 3 s.
            let refs = [
                (format!("slope -1/2: N {} deg/√h", tick(&(n * sh))), n, -0.5, 1.0, (8, 4)),
                (
                    format!("slope 0: 0.664 B, B {} deg/h", tick(&(b / gyroarray::noise::FLICKER_FLOOR * h))),
                    b,
                    0.0,
                    1.0,
                    (2, 3),
                ),
                (format!("slope +1/2: K {} deg/h/√h", tick(&(k * h * sh))), k, 0.5, 3.0, (14, 5)),
            ];
            for (label, v, slope, tref, (size, gap)) in refs {
                let line = move |t: f64| v * (t / tref).powf(slope);
                if v > 0.0 {
                    chart
                        .draw_series(DashedLineSeries::new(
                            grid.iter().map(|&t| (t, line(t))).filter(|&(_, v)| v > y0 && v < y1),
                            size,
                            gap,
                            GUIDE.stroke_width(1),
                        ))
                        .map_err(err)?;
                    guides.push(Entry { label, color: GUIDE, swatch: Swatch::Dashed(size, gap) });
                }
            }
        }
        for (c, s) in series.iter().enumerate() {
            let color = COLORS[c % COLORS.len()];
            let good: Vec<_> = s.curve.points.iter().filter(|p| p.dev > 0.0 && p.ci_low > 0.0).collect();
            let on = lies_on(&devs, c, 0.02);
            chart
                .draw_series(
                    good.iter().map(|p| ErrorBar::new_vertical(p.tau_s, p.ci_low, p.dev, p.ci_high, color.filled(), 6)),
                )
                .map_err(err)?;
            // A channel equal to an earlier one: hollow rings around its points.
            match on {
                Some(_) => chart
                    .draw_series(good.iter().map(|p| Circle::new((p.tau_s, p.dev), 6, color.stroke_width(2))))
                    .map_err(err)?,
                None => chart
                    .draw_series(good.iter().map(|p| Circle::new((p.tau_s, p.dev), 3, color.filled())))
                    .map_err(err)?,
            };
            if let Some(f) = s.fit {
                let params = f.params();
                let model = grid.iter().map(|&t| (t, params.adev(t))).filter(|&(_, v)| v > y0 && v < y1);
                match on {
                    Some(_) => {
                        chart.draw_series(DashedLineSeries::new(model, 6, 4, color.stroke_width(2))).map_err(err)?
                    }
                    None => chart.draw_series(LineSeries::new(model, color.stroke_width(2))).map_err(err)?,
                };
            }
            let label = match on {
                Some(j) => format!("{} (on {})", s.name, series[j].name),
                None => s.name.to_string(),
            };
            let swatch = if s.fit.is_some() { Swatch::DotLine } else { Swatch::Dot };
            entries.push(Entry { label, color, swatch });
        }
        entries.append(&mut guides);
        for note in ["dots: the deviation", "bars: its confidence interval", "line: the fitted noise model"] {
            entries.push(Entry { label: note.into(), color: WHITE, swatch: Swatch::Dot });
        }
        draw_legend(&right, &entries, 60)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// One named set of (x, y) points for [`xy_svg`].
pub struct Line<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
    /// Joined by a line (else markers only).
    pub joined: bool,
    /// Drawn light and thin (an input under its output).
    pub faint: bool,
}

/// A plot of lines or markers, linear or log axes. A line that lies on an earlier one (rms
/// difference within 0.3% of the y range) is drawn dashed over it and named `(on NAME)`.
pub fn xy_svg(lines: &[Line<'_>], title: &str, xlabel: &str, ylabel: &str, log: bool) -> Result<String, String> {
    let pts = lines
        .iter()
        .flat_map(|l| l.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!log || (*x > 0.0 && *y > 0.0)));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && x1 > x0 && y0.is_finite() && y1 >= y0) {
        return Err("no points to plot".into());
    }
    let tol = if log { 0.003 * (y1 / y0).ln().max(1e-12) } else { 0.003 * (y1 - y0).max(1e-12) };
    let (x0, x1, y0, y1) = if log {
        (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.5)
    } else {
        let pad = (y1 - y0).max(1e-12) * 0.08;
        (x0, x1, y0 - pad, y1 + pad)
    };
    // On log axes lines are compared in log y.
    let ys: Vec<Vec<f64>> =
        lines.iter().map(|l| l.points.iter().map(|&(_, y)| if log { y.ln() } else { y }).collect()).collect();
    let mut entries = Vec::new();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PLOT_WIDTH, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (left, right) = root.split_horizontally(PLOT_WIDTH - LEGEND_WIDTH);
        let mut builder = ChartBuilder::on(&left);
        builder.caption(title, ("sans-serif", 18)).margin(16).x_label_area_size(44).y_label_area_size(72);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                mesh!(chart, xlabel, ylabel);
                for (c, l) in lines.iter().enumerate() {
                    let color = COLORS[c % COLORS.len()];
                    let (color, width) = if l.faint { (mix(color, 0.45), 1) } else { (color, 2) };
                    let pts: Vec<(f64, f64)> =
                        l.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
                    let on = lies_on(&ys, c, tol);
                    let markers = !l.joined || log;
                    if markers {
                        let r = if on.is_some() { 8 } else { 5 };
                        match on {
                            Some(_) => chart
                                .draw_series(pts.iter().map(|&p| Circle::new(p, r, color.stroke_width(2))))
                                .map_err(err)?,
                            None => chart
                                .draw_series(pts.iter().map(|&p| Circle::new(p, r, color.filled())))
                                .map_err(err)?,
                        };
                    }
                    if l.joined {
                        match on {
                            Some(_) => chart
                                .draw_series(DashedLineSeries::new(pts, 7, 5, color.stroke_width(2)))
                                .map_err(err)?,
                            None => chart.draw_series(LineSeries::new(pts, color.stroke_width(width))).map_err(err)?,
                        };
                    }
                    let label = match on {
                        Some(j) => format!("{} (on {})", l.name, lines[j].name),
                        None => l.name.to_string(),
                    };
                    let swatch = match (on, l.joined, markers) {
                        (Some(_), true, _) => Swatch::Dashed(7, 5),
                        (_, true, true) => Swatch::DotLine,
                        (_, true, false) => Swatch::Line,
                        _ => Swatch::Dot,
                    };
                    entries.push(Entry { label, color, swatch });
                }
            }};
        }
        if log {
            use plotters::coord::combinators::BindKeyPoints;
            let (xk, yk) = (log_ticks(x0, x1), log_ticks(y0, y1));
            draw!(
                builder
                    .build_cartesian_2d(
                        (x0..x1).log_scale().with_key_points(xk),
                        (y0..y1).log_scale().with_key_points(yk)
                    )
                    .map_err(err)?
            );
        } else {
            draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?);
        }
        draw_legend(&right, &entries, 60)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// At most `2 * buckets` points of `y` against `x` that draw as the whole: each bucket's
/// smallest and largest value, in the order they come (a long recording stays a small SVG
/// and every spike stays visible).
pub fn envelope(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 2 * buckets {
        return (0..n).map(|k| (x[k], y[k])).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (s, e) = (b * n / buckets, (b + 1) * n / buckets);
        let (mut lo, mut hi) = (s, s);
        for k in s..e {
            if y[k] < y[lo] || y[lo].is_nan() {
                lo = k;
            }
            if y[k] > y[hi] || y[hi].is_nan() {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_axes_label_where_the_points_are() {
        assert_eq!(log_ticks(0.015, 0.3), vec![0.02, 0.05, 0.1, 0.2]);
        assert_eq!(log_ticks(0.03, 0.09).len(), 7);
        assert_eq!(log_ticks(0.02, 200.0).len(), 13);
    }

    #[test]
    fn ticks_read_as_numbers() {
        let t = |v: f64| tick(&v);
        assert_eq!([t(0.05), t(0.2), t(0.035), t(1.0), t(20.0), t(150.0)], ["0.05", "0.2", "0.035", "1", "20", "150"]);
        assert_eq!([t(2e-5), t(1e6), t(0.0)], ["2e-5", "1e6", "0"]);
    }

    #[test]
    fn a_line_on_another_is_named_and_dashed() {
        let pts: Vec<(f64, f64)> = (0..100).map(|k| (k as f64, (k as f64 / 10.0).sin())).collect();
        let lines = [
            Line { name: "kalman", points: pts.clone(), joined: true, faint: false },
            Line { name: "sage-husa", points: pts.clone(), joined: true, faint: false },
            Line { name: "raw", points: pts.iter().map(|&(x, y)| (x, y + 0.5)).collect(), joined: true, faint: false },
        ];
        let svg = xy_svg(&lines, "t", "x", "y", false).unwrap();
        assert!(svg.contains("sage-husa (on kalman)"), "the legend names the overlap");
        assert!(!svg.contains("raw (on"));
        assert!(svg.contains("stroke-dasharray") || svg.matches("<polyline").count() > 3, "drawn dashed");
    }

    #[test]
    fn the_envelope_keeps_the_extremes() {
        let x: Vec<f64> = (0..100_000).map(|k| k as f64).collect();
        let mut y = vec![0.0; 100_000];
        y[54_321] = 9.0;
        y[7] = -3.0;
        let e = envelope(&x, &y, 500);
        assert!(e.len() <= 1000);
        assert!(e.contains(&(54_321.0, 9.0)) && e.contains(&(7.0, -3.0)));
        assert!(e.windows(2).all(|w| w[1].0 > w[0].0));
    }
}
