//! Where results go (stdout or a file written whole or not at all) and progress bars.

use crate::Failure;
use gyroarray_io::AtomicFile;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// An output destination: `-` or none is stdout, anything else a file that appears only when
/// the command succeeds.
pub enum Output {
    Stdout(std::io::BufWriter<std::io::StdoutLock<'static>>),
    File(AtomicFile),
}

impl Output {
    pub fn open(path: Option<&Path>) -> Result<Self, Failure> {
        match path {
            None => Ok(Self::Stdout(std::io::BufWriter::with_capacity(1 << 20, std::io::stdout().lock()))),
            Some(p) if p == Path::new("-") => {
                Ok(Self::Stdout(std::io::BufWriter::with_capacity(1 << 20, std::io::stdout().lock())))
            }
            Some(p) => Ok(Self::File(AtomicFile::create(p)?)),
        }
    }

    /// A name for messages.
    pub fn name(&self) -> PathBuf {
        match self {
            Self::Stdout(_) => PathBuf::from("<stdout>"),
            Self::File(f) => f.path().to_path_buf(),
        }
    }

    /// Makes the output final.
    pub fn finish(self) -> Result<(), Failure> {
        match self {
            Self::Stdout(mut w) => w.flush().map_err(|e| Failure::write(Path::new("<stdout>"), e)),
            Self::File(f) => Ok(f.commit()?),
        }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Self::Stdout(w) => w.write(buf),
            Self::File(f) => f.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match self {
            Self::Stdout(w) => w.write_all(buf),
            Self::File(f) => f.write_all(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Self::Stdout(w) => w.flush(),
            Self::File(f) => f.flush(),
        }
    }
}

/// A progress bar on stderr when stderr is a terminal and `--quiet` is off; hidden otherwise.
pub fn progress(total: u64, unit: &str, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(&format!(
        "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{human_pos}}/{{human_len}} {unit} ({{per_sec}}, eta {{eta}})"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Whether `--quiet` was given (set once by `main`).
pub static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A reader that shows on a progress bar the bytes read and their rate (the bar appears on a
/// terminal only, and is cleared when the reader is dropped).
pub struct ProgressReader<R> {
    inner: R,
    bar: ProgressBar,
}

impl<R> ProgressReader<R> {
    /// `inner`, of `size` bytes when known.
    pub fn new(inner: R, size: Option<u64>) -> Self {
        let quiet = QUIET.load(std::sync::atomic::Ordering::Relaxed);
        if quiet || !std::io::stderr().is_terminal() {
            return Self { inner, bar: ProgressBar::hidden() };
        }
        let bar = ProgressBar::with_draw_target(size, ProgressDrawTarget::stderr());
        let template = match size {
            Some(_) => {
                "{spinner} [{elapsed_precise}] {wide_bar} {binary_bytes}/{binary_total_bytes} read ({binary_bytes_per_sec}, eta {eta})"
            }
            None => "{spinner} [{elapsed_precise}] {binary_bytes} read ({binary_bytes_per_sec})",
        };
        bar.set_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()));
        Self { inner, bar }
    }
}

impl<R: std::io::Read> std::io::Read for ProgressReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.bar.inc(n as u64);
        Ok(n)
    }
}

impl<R> Drop for ProgressReader<R> {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// A note on stderr (`gyroarray: ...`: what was assumed about an input), unless --quiet.
pub fn note(text: &str) {
    if !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("gyroarray: {text}");
    }
}

/// A warning on stderr (`gyroarray: warning: ...`), unless --quiet.
pub fn warn(text: &str) {
    if !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("gyroarray: warning: {text}");
    }
}
