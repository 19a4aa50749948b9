//! Figures as a reader sees them: an SVG or HTML page rendered by headless Chromium, the
//! screenshot decoded to RGB pixels.

use std::path::Path;

/// A screenshot: width, height, RGB pixels row by row.
pub struct Shot {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[u8; 3]>,
}

impl Shot {
    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.width + x]
    }

    /// Pixels that are not near white.
    pub fn drawn(&self, x: std::ops::Range<usize>, y: std::ops::Range<usize>) -> usize {
        y.flat_map(|y| x.clone().map(move |x| (x, y))).filter(|&(x, y)| self.at(x, y).iter().any(|&c| c < 200)).count()
    }
}

/// Debian's Chromium, if installed. Without it the caller skips, saying so, unless
/// GYROARRAY_REQUIRE_CHROMIUM is set (as `.ci/run` does where it could install it).
pub fn chromium() -> Option<&'static str> {
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| Path::new(p).exists());
    if found.is_none() {
        assert!(std::env::var_os("GYROARRAY_REQUIRE_CHROMIUM").is_none(), "GYROARRAY_REQUIRE_CHROMIUM: no chromium");
        println!("SKIPPED the Chromium screenshot: no chromium on this machine (.ci/run installs Debian's)");
    }
    found
}

/// Renders `page` (an .svg or .html file) in a `width` x `height` window.
pub fn screenshot(chromium: &str, page: &Path, width: u32, height: u32) -> Shot {
    let dir = tempfile::tempdir().expect("tempdir");
    let png_path = dir.path().join("shot.png");
    let run = std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", dir.path().join("profile").display()))
        .arg(format!("--window-size={width},{height}"))
        .arg(format!("--screenshot={}", png_path.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png_path).expect("screenshot")));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let n = info.color_type.samples();
    let rgb = buf[..info.buffer_size()].chunks(n).map(|p| [p[0], p[1], p[2]]).collect();
    Shot { width: info.width as usize, height: info.height as usize, rgb }
}
