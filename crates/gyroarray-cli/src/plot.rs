//! SVG plots (plotters' SVG backend: text is written as SVG text, no font files needed).

use gyroarray::allan::{Curve, NoiseFit};
use plotters::prelude::*;

/// One channel on an Allan plot.
pub struct Series<'a> {
    pub name: &'a str,
    pub curve: &'a Curve,
    pub fit: Option<&'a NoiseFit>,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// A log-log Allan deviation plot: points with their confidence intervals, the fitted model
/// of each channel, and reference lines of slope -1/2 (ARW), 0 (bias instability) and +1/2
/// (RRW) through the first channel's fitted terms.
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
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("averaging time tau, s")
            .y_desc(ylabel)
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        let grid: Vec<f64> = (0..=200).map(|k| x0 * (x1 / x0).powf(k as f64 / 200.0)).collect();
        for (c, s) in series.iter().enumerate() {
            let color = COLORS[c % COLORS.len()];
            let good: Vec<_> = s.curve.points.iter().filter(|p| p.dev > 0.0 && p.ci_low > 0.0).collect();
            chart
                .draw_series(
                    good.iter().map(|p| ErrorBar::new_vertical(p.tau_s, p.ci_low, p.dev, p.ci_high, color.filled(), 6)),
                )
                .map_err(|e| e.to_string())?
                .label(s.name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
            chart
                .draw_series(good.iter().map(|p| Circle::new((p.tau_s, p.dev), 3, color.filled())))
                .map_err(|e| e.to_string())?;
            if let Some(f) = s.fit {
                let params = f.params();
                chart
                    .draw_series(LineSeries::new(
                        grid.iter().map(|&t| (t, params.adev(t))).filter(|&(_, v)| v > y0 && v < y1),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(format!("{} model", s.name))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            }
        }
        // Slope references through the first fitted channel's terms.
        if let Some(f) = series.iter().find_map(|s| s.fit) {
            let p = f.params();
            let n = p.arw.deg_per_sqrt_s_value();
            let b = p.bias_instability.deg_per_s_value() * gyroarray::noise::FLICKER_FLOOR;
            let k = p.rrw.deg_per_s_per_sqrt_s_value();
            // (label, value at tau_ref, slope, tau_ref): N at 1 s, 0.664 B flat, K at 3 s.
            let refs =
                [("slope -1/2: N", n, -0.5, 1.0), ("slope 0: 0.664 B", b, 0.0, 1.0), ("slope +1/2: K", k, 0.5, 3.0)];
            for (label, v, slope, tref) in refs {
                let line = move |t: f64| v * (t / tref).powf(slope);
                if v > 0.0 {
                    chart
                        .draw_series(LineSeries::new(
                            grid.iter().map(|&t| (t, line(t))).filter(|&(_, v)| v > y0 && v < y1),
                            BLACK.mix(0.5).stroke_width(1),
                        ))
                        .map_err(|e| e.to_string())?
                        .label(label)
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// One named set of (x, y) points for [`xy_svg`].
pub struct Line<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
    /// Joined by a line (else markers only).
    pub joined: bool,
}

/// A plot of lines or markers, linear or log axes.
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
    let (x0, x1, y0, y1) = if log {
        (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.5)
    } else {
        let pad = (y1 - y0).max(1e-12) * 0.08;
        (x0, x1, y0 - pad, y1 + pad)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut builder = ChartBuilder::on(&root);
        builder.caption(title, ("sans-serif", 20)).margin(16).x_label_area_size(44).y_label_area_size(72);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart.configure_mesh().x_desc(xlabel).y_desc(ylabel).draw().map_err(|e| e.to_string())?;
                for (c, l) in lines.iter().enumerate() {
                    let color = COLORS[c % COLORS.len()];
                    let pts: Vec<(f64, f64)> =
                        l.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
                    if l.joined && log {
                        // Markers joined by a line (few points per series).
                        chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))
                            .map_err(|e| e.to_string())?;
                        chart
                            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                            .map_err(|e| e.to_string())?
                            .label(l.name)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
                    } else if l.joined {
                        chart
                            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                            .map_err(|e| e.to_string())?
                            .label(l.name)
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                    } else {
                        chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))
                            .map_err(|e| e.to_string())?
                            .label(l.name)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
                    }
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }};
        }
        if log {
            draw!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()).map_err(|e| e.to_string())?);
        } else {
            draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| e.to_string())?);
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
