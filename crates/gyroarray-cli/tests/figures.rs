//! Every figure, rendered in headless Chromium (issue 17, item 7): drawn (not blank, in
//! several colours), its legend in the panel right of the plot area and never over the
//! points, a series that lies on another named so, and the log axes labelled where the points
//! are.

#[path = "common/browser.rs"]
mod browser;
mod common;

use browser::Shot;
use common::{gyroarray, stderr};
use std::path::Path;

/// The plot area ends here, px: the legend panel (`plot::LEGEND_WIDTH` = 270 of the 1000 px)
/// starts after it.
const PANEL_X: usize = 1000 - 270;

fn run(args: &[&str]) {
    let o = gyroarray(args, None);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
}

/// The height an SVG declares.
fn svg_height(svg: &str) -> u32 {
    let at = svg.find("height=\"").expect("a height") + 8;
    svg[at..].split('"').next().and_then(|h| h.parse().ok()).expect("a number")
}

/// The checks every figure passes, `name` for messages.
fn check(shot: &Shot, name: &str) {
    let (w, h) = (shot.width, shot.height);
    assert!(w >= 1000, "{name}: {w} px wide");
    // Drawn: ink over more than 1% of the plot area, in three colours or more.
    let ink = shot.drawn(0..PANEL_X, 0..h);
    assert!(ink * 100 > PANEL_X * h, "{name}: the plot is blank ({ink} pixels drawn)");
    let mut colours = std::collections::BTreeSet::new();
    for y in 0..h {
        for x in 0..PANEL_X {
            let [r, g, b] = shot.at(x, y);
            let (hi, lo) = (r.max(g).max(b), r.min(g).min(b));
            if hi - lo > 80 {
                colours.insert([r / 32, g / 32, b / 32]);
            }
        }
    }
    assert!(colours.len() >= 3, "{name}: {} colours", colours.len());
    // The x axis: the longest run of dark pixels in a row, the frame's bottom edge; it ends
    // before the legend panel.
    let (mut best, mut axis_row, mut axis_end) = (0, 0, 0);
    for y in h / 2..h {
        let mut run = 0;
        for x in 0..w {
            if shot.at(x, y).iter().all(|&c| c < 170) {
                run += 1;
                if run > best {
                    (best, axis_row, axis_end) = (run, y, x);
                }
            } else {
                run = 0;
            }
        }
    }
    assert!(best > 400, "{name}: no x axis found (longest dark run {best} px)");
    assert!(axis_end < PANEL_X, "{name}: the plot area runs to x = {axis_end}, into the legend panel");
    // The legend is in the panel: text and swatches there, above the axis.
    let legend = shot.drawn(PANEL_X..w, 0..axis_row);
    assert!(legend > 200, "{name}: no legend in the panel ({legend} pixels)");
    // Coloured swatches are in the panel.
    let swatches = (0..axis_row)
        .flat_map(|y| (PANEL_X..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let [r, g, b] = shot.at(x, y);
            r.max(g).max(b) - r.min(g).min(b) > 80
        })
        .count();
    assert!(swatches > 20, "{name}: the legend shows no coloured swatch ({swatches} pixels)");
}

#[test]
fn every_figure_renders_with_its_legend_outside_the_plot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |f: &str| dir.path().join(f).to_str().expect("utf-8").to_string();
    run(&["simulate", "-q", "--duration", "240", "-o", &p("static.csv")]);
    run(&["simulate", "-q", "--seed", "2", "--duration", "30", "--profile", "sine:20:0.1", "-o", &p("moving.csv")]);
    run(&["allan", &p("static.csv"), "-q", "--plot", &p("allan.svg"), "-o", &p("allan.txt")]);
    run(&["calibrate", &p("static.csv"), "-q", "-o", &p("model.json"), "--plot", &p("spectrum.svg")]);
    run(&["denoise", &p("moving.csv"), "-q", "--method", "kalman", "--model", &p("model.json"), "-o", &p("f.csv")]);
    run(&[
        "denoise",
        &p("moving.csv"),
        "-q",
        "--method",
        "kalman",
        "--model",
        &p("model.json"),
        "-o",
        &p("f.csv"),
        "--plot",
        &p("denoise.svg"),
    ]);
    run(&["compare", "-q", "-o", &p("report.html")]);
    let report = std::fs::read_to_string(p("report.html")).expect("report");
    let mut svgs: Vec<(String, String)> = vec![
        ("allan --plot".into(), std::fs::read_to_string(p("allan.svg")).expect("svg")),
        ("denoise --plot".into(), std::fs::read_to_string(p("denoise.svg")).expect("svg")),
    ];
    let mut rest = report.as_str();
    while let Some(at) = rest.find("<svg") {
        let end = rest[at..].find("</svg>").expect("closed") + at + 6;
        svgs.push((format!("report figure {}", svgs.len() - 1), rest[at..end].to_string()));
        rest = &rest[end..];
    }
    // allan and denoise's, then the report's: six Allan panels, three moving tests, the trade-off.
    assert_eq!(svgs.len(), 12);
    let spectrum = std::fs::read_to_string(p("spectrum.svg")).expect("svg");
    assert!(spectrum.contains("noise spectrum, low-pass"), "the spectrum's title says the corner");
    svgs.push(("calibrate --plot".into(), spectrum));
    // What the SVGs say, browser or not: overlaps named, the trade-off's log axis labelled
    // below 0.05 where the array points are, every slope guide its own legend entry.
    assert!(svgs.iter().any(|(_, s)| s.contains("(on ")), "no overlap named in any figure");
    let trade = &svgs[11].1;
    assert!(trade.contains(">0.02<") || trade.contains(">\n0.02\n<"), "the trade-off's y axis has no 0.02 label");
    let allan = &svgs[0].1;
    for guide in ["slope -1/2: N", "slope 0: 0.664 B"] {
        assert!(allan.contains(guide), "no legend entry `{guide}`");
    }
    let Some(chromium) = browser::chromium() else { return };
    for (name, svg) in &svgs {
        let file = dir.path().join("figure.svg");
        std::fs::write(&file, svg).expect("write");
        let shot = browser::screenshot(chromium, Path::new(&file), 1000, svg_height(svg));
        check(&shot, name);
    }
}
