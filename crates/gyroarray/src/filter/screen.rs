//! Fault detection, isolation and recovery for a gyro array: the stage before every array
//! filter that sets a gyro aside (its slot NaN, so that the filter leaves it out as a missing
//! gyro) while it disagrees with the others, and takes it back once it agrees again.
//!
//! The gyros measure one rate, so their differences carry no motion: the parity space of
//! redundant inertial sensors (Potter & Suman 1977; Sturza 1988), here for gyros on one axis.
//! Each gyro's residual is its reading, less its learnt offset from the array, less the mean
//! of the gyros in use; each gyro's noise is learnt from its own samples (the variance of its
//! residual's change). Then:
//!
//! - a per-sample gate: a gyro beyond 6 sigma of the median of those in use is left out of
//!   that one sample (a spike never reaches the filter: the array outlier suppression of
//!   Kamata et al. 2020); beyond [`GROSS`] sigma it is set aside;
//! - a high-frequency test: the EWMA over [`WINDOW`] samples of each gyro's squared residual
//!   change over its noise, against the array's median of the same; a gyro above the
//!   [`FALSE_ALARM`] quantile of that ratio, and above 6 robust sigmas of how the gyros differ
//!   now, is set aside (the largest first, one at a time, while three or more agree);
//! - a bias test: the EWMA of the residual itself against 6 sigma of its long-run spread and
//!   of how the gyros' means differ now;
//! - recovery: a gyro set aside is taken back once it has stayed within the recovery bounds
//!   for [`HOLD_S`] (and [`HOLD_MIN`] samples);
//! - self tests that need no other gyro: a value that repeats exactly for longer than the
//!   gyro's own repeat rate makes likely once in 1e9 (stuck, reads 0, saturated), and a
//!   stretch with no value (dropped out).
//!
//! Every bound also takes in the disagreement motion explains on real boards
//! ([`MOTION_SHARE`] of the array's change, [`RATE_SHARE`] of its rate). Against the array's
//! own median rather than a calibrated noise: a run noisier than the calibration raises every
//! gyro's residual alike and leaves the ratios where they were.
//!
//! With two gyros a disagreement is seen but not who caused it: it is reported (against the
//! level learnt before it), both gyros stay in. With one, the self tests only. docs/filters.md
//! derives each constant.

use super::{
    Denoiser, FilterError, SampleError, Smoother, check_columns, check_sample, gather, plain_series, step_each,
};
use crate::ConfigError;
use crate::fusion::Weights;
use serde::Serialize;

/// The windowed tests' averaging, samples (an EWMA of weight 1 / WINDOW; its thresholds are
/// the quantiles of the level it gives white noise, see `level_quantile`).
pub const WINDOW: f64 = 16.0;
/// The false-alarm probability per gyro and sample of the high-frequency test (Gaussian
/// noise).
pub const FALSE_ALARM: f64 = 1e-9;
/// The probability that a good gyro's ratio is still above the level it must stay under to
/// be taken back.
pub const RECOVERY_QUANTILE: f64 = 1e-3;
/// The per-sample gate, in standard deviations of the array's spread.
pub const GATE_SIGMA: f64 = 6.0;
/// Samples between two computations of the array-wide statistics (the medians of the
/// gyros' noise, level and spread, and the robust bounds: they move over [`WINDOW`]).
pub const REFRESH: u64 = 4;
/// A single sample this many sigma from the array sets its gyro aside (beyond
/// [`GATE_SIGMA`] it is only left out of that sample): no Gaussian noise gets there (1e-23), and
/// real noise's heavier tails seldom; a spike does.
pub const GROSS: f64 = 10.0;
/// How long a gyro set aside must agree before it is taken back, s.
pub const HOLD_S: f64 = 0.25;
/// The fewest samples of agreement before it is taken back.
pub const HOLD_MIN: u64 = 64;
/// The offsets' memory (relative biases drift with bias instability, over tens of seconds),
/// s, and the fewest samples.
pub const OFFSET_S: f64 = 2.0;
/// The fewest samples the offsets average.
pub const OFFSET_MIN: f64 = 256.0;
/// The samples at the start the offsets are learnt on before any decision.
pub const WARM_UP: u64 = 64;
/// How long a gyro has no value before it is said to have dropped out, s (and at least
/// [`WINDOW`] samples).
pub const DROPOUT_S: f64 = 0.1;
/// How far healthy gyros of one board disagree in motion, as a share of the motion's change
/// from one sample to the next: scale factors (1-3%), misalignment and cross-axis coupling
/// (1-2 degrees: the rates about the other axes leak in), sampling skew. Measured on the KTH
/// board's 8 IMUs: 2-18% in its turns, 3% in its random motion. A fault must stand out of it.
pub const MOTION_SHARE: f64 = 0.2;
/// The same for the mean residual, as a share of the rate itself (the scale factors and
/// misalignment; 1.2% on the KTH board's random motion of 1000 deg/s rms).
pub const RATE_SHARE: f64 = 0.05;
/// The memory of the two-gyro test's reference level, s.
pub const PAIR_LEVEL_S: f64 = 10.0;

/// What went wrong with a gyro.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
#[non_exhaustive]
pub enum FaultKind {
    /// The value stopped changing.
    Stuck {
        /// The value it holds, deg/s.
        value: f64,
    },
    /// It reads exactly 0.
    Dead,
    /// It holds the largest magnitude the array has read.
    Saturated {
        /// The value it holds, deg/s.
        value: f64,
    },
    /// Single samples far from the others.
    Spikes {
        /// The largest departure seen, deg/s.
        largest: f64,
    },
    /// Its bias changed.
    BiasJump {
        /// By how much, deg/s.
        jump: f64,
    },
    /// Its noise grew.
    Noisier {
        /// Its residual's standard deviation over the array's, at detection.
        ratio: f64,
    },
    /// No value for a while.
    Dropout,
    /// Two gyros disagree, and with two nothing says which is wrong.
    Disagree {
        /// The other gyro (0-based).
        with: usize,
        /// The disagreement's root mean square over the test window, deg/s.
        by: f64,
    },
}

impl FaultKind {
    /// The kind in words (`stuck at 12.3 deg/s`).
    pub fn describe(&self, names: &[String]) -> String {
        match self {
            FaultKind::Stuck { value } => format!("stuck at {value} deg/s"),
            FaultKind::Dead => "reads 0 (dead)".into(),
            FaultKind::Saturated { value } => format!("saturated at {value} deg/s"),
            FaultKind::Spikes { largest } => format!("spikes (up to {largest:.3} deg/s off the array)"),
            FaultKind::BiasJump { jump } => format!("bias jump of {jump:+.3} deg/s"),
            FaultKind::Noisier { ratio } => format!("{ratio:.1} times noisier than the others"),
            FaultKind::Dropout => "dropped out (no values)".into(),
            FaultKind::Disagree { with, by } => format!(
                "disagrees with {} by {by:.3} deg/s rms (two gyros: which one is wrong is not known)",
                names.get(*with).map_or_else(|| format!("gyro {}", with + 1), Clone::clone)
            ),
        }
    }
}

/// One fault: a gyro, what went wrong, from which sample and until which (None: still).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[non_exhaustive]
pub struct FaultEvent {
    /// The gyro, 0-based.
    pub gyro: usize,
    /// What went wrong.
    #[serde(flatten)]
    pub kind: FaultKind,
    /// The sample it was found at (counted from the start or the last reset).
    pub from: u64,
    /// The sample it was taken back at (None: to the end so far).
    pub to: Option<u64>,
    /// Whether the gyro was left out of the output meanwhile (not when nothing could
    /// replace it: one gyro, two that disagree, every gyro stuck at once).
    pub set_aside: bool,
}

impl FaultEvent {
    /// The same fault, of gyro `gyro` (a filter of one column among several: its gyro 0 is
    /// that column).
    pub fn of_gyro(mut self, gyro: usize) -> Self {
        self.gyro = gyro;
        self
    }
}

/// A filter behind the screen: every array sample screened, then filtered (a gyro set
/// aside reaches the filter as a missing one).
pub struct Screened {
    screen: Screen,
    inner: Box<dyn Denoiser>,
    buf: Vec<f64>,
}

impl Screened {
    /// `inner` behind `screen` (of its width).
    pub fn new(screen: Screen, inner: Box<dyn Denoiser>) -> Result<Self, ConfigError> {
        same_width(&screen, inner.width(), "filter")?;
        Ok(Self { buf: vec![0.0; screen.width()], screen, inner })
    }

    /// The screen.
    pub fn screen(&self) -> &Screen {
        &self.screen
    }

    /// The filter behind it.
    pub fn inner(&self) -> &dyn Denoiser {
        self.inner.as_ref()
    }
}

impl Denoiser for Screened {
    fn width(&self) -> usize {
        self.buf.len()
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.buf.len())?;
        self.screen.screen(z, &mut self.buf);
        self.inner.step(&self.buf)
    }

    /// Sample after sample, as [`Denoiser::step`]; on two threads for a long series (see
    /// [`Screened::pipelined`]), the same numbers.
    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        let len = check_columns(cols, self.width(), out.len())?;
        // Two threads where rayon has two (RAYON_NUM_THREADS=1 keeps a run on one core), and
        // not from inside a rayon task (compare runs its filters on every core already).
        if len >= PIPE_MIN && rayon::current_num_threads() >= 2 && rayon::current_thread_index().is_none() {
            return self.pipelined(cols, len, out);
        }
        step_each(self, cols, len, out)
    }

    fn delay(&self) -> usize {
        self.inner.delay()
    }

    fn group_delay(&self) -> f64 {
        self.inner.group_delay()
    }

    fn reset(&mut self) {
        self.screen.reset();
        self.inner.reset();
    }

    fn notices(&self) -> Vec<super::Notice> {
        self.inner.notices()
    }

    fn faults(&self) -> &[FaultEvent] {
        self.screen.events()
    }
}

/// Samples of a block of [`Screened::pipelined`]: a channel's hand-over (about a
/// microsecond) is a thousandth of the screen's time for them (150 ns a sample at 4 gyros),
/// and the filter waits for the first block alone.
const PIPE_BLOCK: usize = 2048;
/// Blocks the screen may run ahead of the filter (the stalls of either evened out).
const PIPE_DEPTH: usize = 4;
/// The shortest series [`Screened::pipelined`] runs: the thread's start (tens of
/// microseconds) and the wait for the first block are a few percent of it.
const PIPE_MIN: usize = 8 * PIPE_BLOCK;

/// A block of screened samples on its way to the filter: its first sample, the frames
/// (`width` values each), the screen as it was before them, and the sample it refused
/// after them (a value not finite), if it did.
struct Block {
    start: usize,
    frames: Vec<f64>,
    before: Screen,
    refused: Option<(usize, FilterError)>,
}

impl Screened {
    /// [`Denoiser::process_into`] on two threads: the screen runs ahead on a thread of its
    /// own, a block of [`PIPE_BLOCK`] samples at a time, while this thread filters the
    /// blocks it has screened. The screen's state does not depend on the filter's, so each
    /// sample is screened, then filtered, as one thread does it: the same numbers, for a
    /// third less time at 4 gyros (the screen is a third of the work). A sample the screen
    /// refuses stops it there, as on one thread. Where the filter refuses one, the screen
    /// (which ran ahead) is put back: to its state at the start of that block, kept with
    /// the block, then through the block's samples again up to and including the refused
    /// one.
    fn pipelined(&mut self, cols: &[&[f64]], len: usize, out: &mut [f64]) -> Result<(), SampleError> {
        use std::sync::mpsc;
        let w = cols.len();
        let (full_tx, full_rx) = mpsc::sync_channel::<Block>(PIPE_DEPTH);
        let (free_tx, free_rx) = mpsc::channel::<Vec<f64>>();
        let (screen, inner) = (&mut self.screen, &mut self.inner);
        let result = std::thread::scope(|s| {
            s.spawn(move || {
                let mut z = vec![0.0; w];
                for start in (0..len).step_by(PIPE_BLOCK) {
                    let end = (start + PIPE_BLOCK).min(len);
                    let mut frames = free_rx.try_recv().unwrap_or_default();
                    frames.clear();
                    frames.resize((end - start) * w, 0.0);
                    let before = screen.clone();
                    let mut refused = None;
                    for (j, f) in frames.chunks_exact_mut(w).enumerate() {
                        gather(&mut z, cols, start + j);
                        if let Err(e) = check_sample(&z, w) {
                            refused = Some((start + j, e));
                            break;
                        }
                        screen.screen(&z, f);
                    }
                    if let Some((k, _)) = refused {
                        frames.truncate((k - start) * w);
                    }
                    let stop = refused.is_some();
                    // The filter stopped (and dropped its end) or the screen did: done.
                    if full_tx.send(Block { start, frames, before, refused }).is_err() || stop {
                        return;
                    }
                }
            });
            filter_blocks(full_rx, free_tx, inner.as_mut(), w, out)
        });
        match result {
            Ok(()) => Ok(()),
            Err(Refusal::Screen(k, e)) => Err(SampleError::new(k, e)),
            Err(Refusal::Filter(k, e, block)) => {
                // Back to where one thread would have left the screen: through sample k.
                self.screen = block.before;
                let mut z = vec![0.0; w];
                for j in block.start..=k {
                    gather(&mut z, cols, j);
                    self.screen.screen(&z, &mut self.buf);
                }
                Err(SampleError::new(k, e))
            }
        }
    }
}

/// Why [`Screened::pipelined`] stopped early: the screen refused sample k, or the filter
/// did (with the block it was in, to put the screen back).
enum Refusal {
    Screen(usize, FilterError),
    Filter(usize, FilterError, Box<Block>),
}

/// The filter's side of [`Screened::pipelined`]: each block's frames filtered into `out`,
/// its buffer handed back; `blocks` dropped on return, which stops the screen's thread
/// (blocked on a full channel or not).
fn filter_blocks(
    blocks: std::sync::mpsc::Receiver<Block>,
    free: std::sync::mpsc::Sender<Vec<f64>>,
    inner: &mut dyn Denoiser,
    w: usize,
    out: &mut [f64],
) -> Result<(), Refusal> {
    for block in blocks {
        for (j, f) in block.frames.chunks_exact(w).enumerate() {
            let k = block.start + j;
            match inner.step(f) {
                Ok(y) => out[k] = y,
                Err(e) => return Err(Refusal::Filter(k, e, Box::new(block))),
            }
        }
        if let Some((k, e)) = block.refused {
            return Err(Refusal::Screen(k, e));
        }
        // The screen's thread may have finished: the buffer is then not needed.
        let _ = free.send(block.frames);
    }
    Ok(())
}

/// An offline smoother behind the screen: the series screened sample by sample (into a
/// copy, only where a gyro was set aside), then smoothed.
pub struct ScreenedSmoother {
    screen: Screen,
    inner: Box<dyn Smoother>,
}

impl ScreenedSmoother {
    /// `inner` behind `screen` (of its width).
    pub fn new(screen: Screen, inner: Box<dyn Smoother>) -> Result<Self, ConfigError> {
        same_width(&screen, inner.width(), "smoother")?;
        Ok(Self { screen, inner })
    }

    /// The smoother behind it.
    pub fn inner(&self) -> &dyn Smoother {
        self.inner.as_ref()
    }
}

/// Whether one gyro's series passes its screen untouched, seen in one vectorised pass: a gyro
/// alone is judged by its self-tests only, which need a missing sample (a dropout) or a value
/// repeated (stuck, dead, saturated: runs of at least 8); with no missing, infinite or
/// repeated value nothing is set aside and nothing changes (`screen` sample by sample gives
/// the series back, no fault: tested).
fn passes_alone(c: &[f64]) -> bool {
    plain_series::<true, false>(c)
}

/// The array's weighted average of each sample of `cols`, behind `screen` when one is given
/// (run over the columns from its start): what [`Screened`] before an [`Average`] gives
/// sample by sample, the leading samples with every gyro missing taking the first average
/// (the same bits: tested), a column at a time where nothing was set aside. The series is
/// written into `out`, or is the column itself for a lone gyro that needs nothing done
/// (as the crate's column-wise average gives it). The faults found are the screen's
/// [`events`](Screen::events). A screen of another width than the weights is a
/// [`ConfigError`] (as [`Screened::new`] says), every sample missing a
/// [`FilterError::AllMissing`].
///
/// [`Average`]: super::Average
pub fn screened_average<'a>(
    weights: &Weights,
    screen: Option<&mut Screen>,
    cols: &[&'a [f64]],
    out: &'a mut Vec<f64>,
) -> Result<Result<&'a [f64], SampleError>, ConfigError> {
    let Some(screen) = screen else { return Ok(super::fuse_series(weights, cols, out)) };
    same_width(screen, weights.len(), "filter")?;
    Ok(screen_then_fuse(weights, screen, cols, out))
}

/// [`screened_average`] behind a screen of the weights' width.
fn screen_then_fuse<'a>(
    weights: &Weights,
    screen: &mut Screen,
    cols: &[&'a [f64]],
    out: &'a mut Vec<f64>,
) -> Result<&'a [f64], SampleError> {
    // A lone gyro of weight 1 that its screen passes untouched and that is its own average
    // (no -0: the sum from +0 gives +0), seen in one pass instead of the screen's and the
    // average's two.
    if let ([c], [wi]) = (cols, weights.as_slice())
        && *wi == 1.0
        && screen.width() == 1
        && !c.is_empty()
        && plain_series::<true, true>(c)
    {
        screen.reset();
        return Ok(c);
    }
    let Some(mut copy) = screen_columns(screen, cols)? else { return super::fuse_series(weights, cols, out) };
    let view: Vec<&[f64]> = copy.iter().map(Vec::as_slice).collect();
    let mut fused = Vec::new();
    // The average is written into `fused`, or is the lone screened column itself: either is
    // moved into `out`, not copied.
    let at = super::fuse_series(weights, &view, &mut fused)?.as_ptr();
    *out = if std::ptr::eq(at, fused.as_ptr()) { fused } else { copy.swap_remove(0) };
    Ok(out)
}

/// A screen before an `inner` filter or smoother (`what`) of `width` gyros: the same width.
fn same_width(screen: &Screen, width: usize, what: &str) -> Result<(), ConfigError> {
    if screen.width() != width {
        return Err(ConfigError::invalid(
            "gyros",
            format!("a screen of {} gyros before a {what} of {width}", screen.width()),
        ));
    }
    Ok(())
}

/// Screens the columns `cols` from the screen's start: None when no gyro was set aside (nor
/// a spike gated), else the screened copy.
pub fn screen_columns(screen: &mut Screen, cols: &[&[f64]]) -> Result<Option<Vec<Vec<f64>>>, SampleError> {
    let n = screen.width();
    let len = check_columns(cols, n, cols.first().map_or(0, |c| c.len()))?;
    screen.reset();
    if n == 1 && passes_alone(cols[0]) {
        return Ok(None);
    }
    let (mut z, mut out) = (vec![0.0; n], vec![0.0; n]);
    let mut copy: Option<Vec<Vec<f64>>> = None;
    for k in 0..len {
        gather(&mut z, cols, k);
        check_sample(&z, n).map_err(|e| SampleError::new(k, e))?;
        screen.screen(&z, &mut out);
        let changed = out.iter().zip(&z).any(|(a, b)| a.to_bits() != b.to_bits());
        if changed && copy.is_none() {
            copy = Some(cols.iter().map(|c| c.to_vec()).collect());
        }
        if let Some(c) = copy.as_mut() {
            for (ci, &o) in c.iter_mut().zip(&out) {
                ci[k] = o;
            }
        }
    }
    Ok(copy)
}

impl Smoother for ScreenedSmoother {
    fn width(&self) -> usize {
        self.inner.width()
    }

    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        self.process_observed(cols, out, &mut |_| ())
    }

    fn process_observed(
        &mut self,
        cols: &[&[f64]],
        out: &mut [f64],
        progress: &mut dyn FnMut(usize),
    ) -> Result<(), SampleError> {
        match screen_columns(&mut self.screen, cols)? {
            Some(copy) => {
                let view: Vec<&[f64]> = copy.iter().map(Vec::as_slice).collect();
                self.inner.process_observed(&view, out, progress)
            }
            None => self.inner.process_observed(cols, out, progress),
        }
    }

    fn delay(&self) -> usize {
        self.inner.delay()
    }

    fn faults(&self) -> &[FaultEvent] {
        self.screen.events()
    }

    /// The smoother behind the screen (what it reports is the smoother's).
    fn as_any(&self) -> &dyn std::any::Any {
        self.inner.as_any()
    }
}

/// Per-gyro state.
#[derive(Debug, Clone, Default)]
struct Gyro {
    /// The variance of its residual's change from one sample to the next, (deg/s)^2 (learnt:
    /// the mean over the warm-up, then an EWMA over 20 s while in use).
    noise: f64,
    /// What its residuals are measured against: `noise`, at least the array's median of it
    /// (a gyro much quieter than the others, or quantized to few levels, is judged on the
    /// array's scale: a coarse step is not a fault).
    var: f64,
    /// 1 / var and its square root (0 while var is not known).
    inv_var: f64,
    inv_sd: f64,
    /// Changes averaged into `var` so far.
    var_count: u64,
    /// Offset from the array's median, deg/s.
    offset: f64,
    /// EWMA of the squared residual over `var`, and of the residual.
    level: f64,
    mean: f64,
    /// Set aside (or reported) now: the open event's index.
    open: Option<usize>,
    /// Samples of agreement since it was set aside.
    quiet: u64,
    /// The largest |value| it has read.
    peak: f64,
    /// The last value, and how many samples in a row it has repeated.
    last: f64,
    run: u64,
    /// Samples seen and repeats among them (for the repeat rate).
    seen: u64,
    repeats: u64,
    /// The run length past which a repeat is a fault.
    stuck_after: u64,
    /// Samples in a row with no value.
    missing: u64,
    /// The first samples after a set-aside, which tell its kind: samples left, samples
    /// beyond the gate, the sum of the residuals and of their squares over `var`, and the
    /// largest departure.
    probe_left: u64,
    probe: [f64; 6],
    largest: f64,
    /// Samples of the probe window held at the largest magnitude it has read, and that value.
    at_peak: u64,
    peak_value: f64,
    /// Left out of this sample by the gate; the share of the window left out (an EWMA); the
    /// largest departure left out since it was last set aside or taken back.
    gated: bool,
    gated_rate: f64,
    /// Gated by more than [`GROSS`] sigma this sample.
    gross: bool,
    spike: f64,
    /// The last sample's residual (NaN: none), and whether it was beyond the gate.
    prev: f64,
    prev_beyond: bool,
    /// The long-run mean of `mean^2 / var` while in use, and the samples in it.
    mvar: f64,
    mcount: u64,
}

/// The fault screen of an array (see the module docs).
#[derive(Debug, Clone)]
pub struct Screen {
    gyros: Vec<Gyro>,
    a_offset: f64,
    a_var: f64,
    a_pair: f64,
    on: f64,
    off: f64,
    gate: f64,
    hold: u64,
    dropout: u64,
    /// The two-gyro test's reference level.
    pair_level: f64,
    /// EWMAs over the window of the array mean's change squared and of its square, and the
    /// last mean.
    motion: (f64, f64),
    last_mean: f64,
    /// The mean residual's spread (see [`Screen::bounds`]), last sample's.
    spread: f64,
    /// The last sample's median (NaN: none).
    last_centre: f64,
    /// The array-wide statistics, as last computed: the median noise, level and the bounds;
    /// whether the gyros in use changed since.
    floor: f64,
    level: f64,
    bounds: Option<Bounds>,
    dirty: bool,
    step: u64,
    events: Vec<FaultEvent>,
    scratch: Vec<f64>,
}

/// The level of a good gyro is a Gaussian quadratic form: the EWMA (weights a (1 - a)^j)
/// of the squared change of white noise, d_k = e_k - e_(k-1) (unit variance of d, correlation
/// -1/2 between neighbours), so sum_i lambda_i chi2_1 with lambda the eigenvalues of
/// W^(1/2) C W^(1/2) (W the weights, C the changes' correlation; 12 / a terms, the rest of the
/// weight under 1e-5). Its tail is far heavier than the chi-square of equal variance (its
/// largest eigenvalue is 2a: the window's newest changes): this is where it exceeds with
/// probability `p`, by the Lugannani-Rice saddlepoint approximation. (The screen's two
/// thresholds, [`ON`] and [`OFF`], are stored; this derives them in the tests.)
#[cfg(test)]
fn level_quantile_of(a: f64, p: f64) -> f64 {
    let m = (12.0 / a).ceil() as usize;
    let w: Vec<f64> = (0..m).map(|j| (a * (1.0 - a).powi(j as i32)).sqrt()).collect();
    let c = nalgebra::DMatrix::from_fn(m, m, |i, j| {
        let r = if i == j {
            1.0
        } else if i.abs_diff(j) == 1 {
            -0.5
        } else {
            0.0
        };
        w[i] * r * w[j]
    });
    let lambda: Vec<f64> = c.symmetric_eigenvalues().iter().copied().filter(|l| *l > 1e-15).collect();
    let top = lambda.iter().fold(0.0f64, |x, l| x.max(*l));
    let k = |s: f64| -0.5 * lambda.iter().map(|l| (1.0 - 2.0 * s * l).ln()).sum::<f64>();
    let k1 = |s: f64| lambda.iter().map(|l| l / (1.0 - 2.0 * s * l)).sum::<f64>();
    let k2 = |s: f64| lambda.iter().map(|l| 2.0 * l * l / (1.0 - 2.0 * s * l).powi(2)).sum::<f64>();
    let tail = |t: f64| {
        // The saddlepoint s in (0, 1 / (2 top)) with K'(s) = t (t above the mean K'(0)).
        let (mut lo, mut hi) = (0.0, 0.5 / top);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let was = (lo, hi);
            if k1(mid) < t {
                lo = mid
            } else {
                hi = mid
            }
            // A step that changed nothing is a fixed point: every later step is the same.
            if (lo, hi) == was {
                break;
            }
        }
        let s = 0.5 * (lo + hi);
        let w = (2.0 * (s * t - k(s))).max(0.0).sqrt();
        let u = s * k2(s).sqrt();
        let phi = (-0.5 * w * w).exp() / (2.0 * std::f64::consts::PI).sqrt();
        0.5 * libm::erfc(w / std::f64::consts::SQRT_2) + phi * (1.0 / u - 1.0 / w)
    };
    let mean = k1(0.0);
    let (mut lo, mut hi) = (mean * 1.0001, mean * 100.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        let was = (lo, hi);
        if tail(mid) > p {
            lo = mid
        } else {
            hi = mid
        }
        if (lo, hi) == was {
            break;
        }
    }
    0.5 * (lo + hi) / mean
}

/// The ratio to the array's level above which a gyro is set aside: `level_quantile_of(1 /
/// WINDOW, FALSE_ALARM)`, stored (test `the_stored_thresholds_are_their_quantiles`): its
/// eigenvalues (a dense 192 x 192 problem) took 8 ms at every start, half of a short run.
const ON: f64 = f64::from_bits(0x4014_a905_4483_5522); // 5.16505915690985
/// The ratio a gyro set aside must stay under to be taken back: `level_quantile_of(1 /
/// WINDOW, RECOVERY_QUANTILE)`, stored as [`ON`] is.
const OFF: f64 = f64::from_bits(0x4002_fd9c_157d_4c1c); // 2.3738328627455427

impl Screen {
    /// The screen of `gyros` gyros at `rate_hz` (None: times counted in samples at the
    /// minimum counts). Each gyro's noise is learnt from its own samples (the variance of its
    /// residual's change), so gyros of different noise are judged alike.
    pub fn new(gyros: usize, rate_hz: Option<f64>) -> Result<Self, ConfigError> {
        if gyros == 0 {
            return Err(ConfigError::invalid("gyros", "an array needs at least one gyro"));
        }
        if let Some(r) = rate_hz
            && !(r.is_finite() && r > 0.0)
        {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {r}")));
        }
        let samples = |s: f64, min: f64| rate_hz.map_or(min, |r| (s * r).max(min));
        let n = gyros;
        let gyros = (0..n).map(|_| Gyro::new()).collect();
        Ok(Self {
            gyros,
            a_offset: 1.0 / samples(OFFSET_S, OFFSET_MIN),
            a_var: 1.0 / samples(10.0 * OFFSET_S, 4.0 * OFFSET_MIN),
            a_pair: 1.0 / samples(PAIR_LEVEL_S, 4.0 * OFFSET_MIN),
            on: ON,
            off: OFF,
            gate: GATE_SIGMA * GATE_SIGMA,
            hold: samples(HOLD_S, HOLD_MIN as f64).ceil() as u64,
            dropout: samples(DROPOUT_S, WINDOW).ceil() as u64,
            pair_level: 0.0,
            motion: (0.0, 0.0),
            last_mean: f64::NAN,
            spread: 0.0,
            last_centre: f64::NAN,
            floor: 0.0,
            level: 0.0,
            bounds: None,
            dirty: false,
            step: 0,
            events: Vec::new(),
            scratch: Vec::with_capacity(n),
        })
    }

    /// Gyros screened.
    pub fn width(&self) -> usize {
        self.gyros.len()
    }

    /// The ratio to the array's level above which a gyro is set aside, and the one it must
    /// stay under to be taken back.
    pub fn thresholds(&self) -> (f64, f64) {
        (self.on, self.off)
    }

    /// The faults so far, in the order they were found.
    pub fn events(&self) -> &[FaultEvent] {
        &self.events
    }

    /// Whether each gyro is in use now.
    pub fn in_use(&self) -> impl Iterator<Item = bool> + '_ {
        self.gyros.iter().map(|g| !self.masked(g))
    }

    fn masked(&self, g: &Gyro) -> bool {
        g.open.is_some_and(|e| self.events[e].set_aside)
    }

    /// Back to the state right after construction (the faults forgotten).
    pub fn reset(&mut self) {
        for g in &mut self.gyros {
            *g = Gyro::new();
        }
        self.pair_level = 0.0;
        self.motion = (0.0, 0.0);
        self.last_mean = f64::NAN;
        self.spread = 0.0;
        self.last_centre = f64::NAN;
        self.floor = 0.0;
        self.level = 0.0;
        self.bounds = None;
        self.dirty = false;
        self.step = 0;
        self.events.clear();
    }

    /// Screens one array sample `z` (deg/s, NaN: missing; as many as the screen's gyros)
    /// into `out`: the same, with the gyros set aside (and this sample's spikes) NaN.
    pub fn screen(&mut self, z: &[f64], out: &mut [f64]) {
        out.copy_from_slice(z);
        let n = self.gyros.len();
        let k = self.step;
        self.step += 1;
        self.self_tests(z, k);
        if n >= 2 {
            self.residuals(z, out, k);
        } else {
            let none = Bounds {
                level: 0.0,
                on: 0.0,
                off: 0.0,
                centre: 0.0,
                bias_on: 0.0,
                bias_off: 0.0,
                motion_hf: 0.0,
                motion_lf: 0.0,
                outside: 1.0,
            };
            self.recover(z, k, &none);
        }
        for (o, g) in out.iter_mut().zip(&self.gyros) {
            if self.masked(g) {
                *o = f64::NAN;
            }
        }
    }

    /// The residual tests (two gyros or more).
    fn residuals(&mut self, z: &[f64], out: &mut [f64], k: u64) {
        // The array-wide statistics move over the window, not from one sample to the next:
        // they are recomputed every REFRESH samples (and after a gyro was set aside or taken
        // back).
        let refresh = self.dirty || k < WARM_UP + REFRESH || k.is_multiple_of(REFRESH);
        if refresh {
            self.scratch.clear();
            self.scratch.extend(self.gyros.iter().filter(|g| g.var_count > 0).map(|g| g.noise));
            self.floor = if self.scratch.is_empty() { 0.0 } else { median(&mut self.scratch) };
            // The array's level: the median of the windowed levels of the gyros in use.
            self.scratch.clear();
            self.scratch.extend(self.gyros.iter().filter(|g| g.open.is_none() && g.seen > 0).map(|g| g.level));
            self.level = if self.scratch.is_empty() { 0.0 } else { median(&mut self.scratch) }.max(f64::MIN_POSITIVE);
        }
        let (floor, level) = (self.floor, self.level);
        for g in &mut self.gyros {
            g.var = if g.var_count > 0 { g.noise.max(floor) } else { 0.0 };
            g.inv_var = if g.var > 0.0 { 1.0 / g.var } else { 0.0 };
            g.inv_sd = g.inv_var.sqrt();
        }
        // The offsets are learnt from the first sample; the windows start once they have
        // settled (half the warm-up), and decisions at its end.
        let warm = k >= WARM_UP;
        let half = WARM_UP / 2;
        let a_level = if k < half { 0.0 } else { 1.0 / ((k - half + 1) as f64).min(WINDOW) };
        // The gate: each gyro in use against the median of the others (robust to the one
        // spike). Its variance is (1 + pi / 2m) that of a gyro (the median of m normals has
        // variance pi / 2m of one, asymptotically; 0.45 for m = 3 where pi / 6 = 0.52); the
        // level is of the change of the residual from the mean, 2 (1 - 1/m) a gyro's.
        self.scratch.clear();
        for (g, &v) in self.gyros.iter().zip(z) {
            if !v.is_nan() && g.open.is_none() {
                self.scratch.push(v - g.offset);
            }
        }
        let in_use = self.scratch.len();
        if in_use == 0 {
            return;
        }
        let isolate = warm && in_use >= 3;
        let m = in_use as f64;
        // The residual also wanders with the biases (the bias test's spread, last sample's).
        let gate = self.gate * (0.5 * level * (1.0 + std::f64::consts::PI / (2.0 * m)) / (1.0 - 1.0 / m) + self.spread);
        let centre = if isolate { median(&mut self.scratch) } else { 0.0 };
        // Plus the disagreement the motion explains: its shares of the rate and of its change,
        // over the window or at this sample, whichever is larger (a turn's first samples are
        // not yet in the window).
        let dc = centre - self.last_centre;
        self.last_centre = centre;
        let moving = MOTION_SHARE * MOTION_SHARE * self.motion.0.max(if dc.is_nan() { 0.0 } else { dc * dc })
            + RATE_SHARE * RATE_SHARE * self.motion.1.max(centre * centre);
        // The parity residual: each gyro less its offset, less the mean of those in use and
        // not gated (equal weights: a gyro's share of the residual does not depend on noise
        // the screen is still learning).
        let (mut sw, mut swy) = (0.0, 0.0);
        for (i, (g, &v)) in self.gyros.iter_mut().zip(z).enumerate() {
            g.gated = false;
            g.gross = false;
            if v.is_nan() || g.open.is_some() {
                continue;
            }
            let d = v - g.offset - centre;
            let bound = gate + moving * g.inv_var;
            let u = d * d * g.inv_var;
            let gated = isolate && u > bound;
            g.gross = gated && u > GROSS * GROSS / self.gate * bound;
            g.gated_rate += (1.0 / WINDOW) * (f64::from(u8::from(gated)) - g.gated_rate);
            if gated {
                g.gated = true;
                g.spike = g.spike.max(d.abs());
                out[i] = f64::NAN;
            } else {
                sw += 1.0;
                swy += v - g.offset;
            }
        }
        if sw == 0.0 {
            return;
        }
        let mean = swy / sw;
        let dm = mean - self.last_mean;
        self.last_mean = mean;
        let a = 1.0 / WINDOW;
        if !dm.is_nan() {
            self.motion.0 += a * (dm * dm - self.motion.0);
        }
        self.motion.1 += a * (mean * mean - self.motion.1);
        // The high-frequency level is of the residual's change from the last sample (white
        // noise doubled, the biases' slow wander gone); capped once the level is known, so
        // that one spike does not hold the gyro out for long after it.
        let cap = if warm { 4.0 * self.gate * level } else { f64::INFINITY };
        let (a_var, long) = (self.a_var, 1.0 / self.a_var);
        let a_long = |count: u64| if (count as f64) + 1.0 < long { 1.0 / (count as f64 + 1.0) } else { a_var };
        for (g, &v) in self.gyros.iter_mut().zip(z) {
            if v.is_nan() {
                continue;
            }
            let r = v - g.offset - mean;
            let d = r - g.prev;
            g.prev = r;
            if g.open.is_none() && !g.gated && !d.is_nan() {
                // The first changes set the variance, the later ones move it slowly (each at
                // most 16 times it: a fault is caught long before it is learnt).
                let a = a_long(g.var_count);
                g.noise += a * (if g.var_count > 0 { (d * d).min(16.0 * g.noise) } else { d * d } - g.noise);
                g.noise = g.noise.max(f64::MIN_POSITIVE);
                g.var_count += 1;
                if g.var < g.noise {
                    g.var = g.noise;
                    g.inv_var = 1.0 / g.var;
                    g.inv_sd = g.inv_var.sqrt();
                }
            }
            if g.var == 0.0 {
                continue;
            }
            if g.probe_left > 0 {
                g.probe_left -= 1;
                let beyond = r * r * g.inv_var > gate;
                g.probe[0] += 1.0;
                g.probe[1] += f64::from(u8::from(beyond));
                g.probe[2] += r;
                g.probe[3] += r * r * g.inv_var;
                if !beyond && !g.prev_beyond && !d.is_nan() {
                    g.probe[4] += d * d * g.inv_var;
                    g.probe[5] += 1.0;
                }
                g.largest = g.largest.max(r.abs());
            }
            g.prev_beyond = r * r * g.inv_var > gate;
            if !d.is_nan() {
                g.level += a_level * ((d * d * g.inv_var).min(cap) - g.level);
            }
            // (A sample the gate left out does not move the mean: a spike is not a bias.)
            if !g.gated {
                g.mean += a_level * (r - g.mean);
            }
            if g.open.is_none() && !g.gated {
                g.offset += if warm { self.a_offset } else { 1.0 / (k as f64 + 1.0) } * r;
                if a_level > 0.0 {
                    g.mvar += a_long(g.mcount) * (g.mean * g.mean * g.inv_var - g.mvar);
                    g.mcount += 1;
                }
            }
        }
        // The spread of the windowed mean residual in use (bias wander and noise): the median
        // of the gyros' long-run mean squares, at least what white noise alone gives it (the
        // EWMA's a / (2 - a) of the residual's variance, half the level of its change).
        let white = 0.5 * level / (2.0 * WINDOW - 1.0);
        if refresh {
            self.scratch.clear();
            self.scratch.extend(self.gyros.iter().filter(|g| g.open.is_none() && g.mcount > 0).map(|g| g.mvar));
            self.spread = if self.scratch.is_empty() { white } else { median(&mut self.scratch).max(white) };
        }
        let spread = self.spread;
        if !warm {
            return;
        }
        if refresh || self.bounds.is_none() {
            self.bounds = Some(self.bounds(level, spread, in_use));
            self.dirty = false;
        }
        let Some(b) = self.bounds else { return };
        self.recover(z, k, &b);
        if self.gyros.len() == 2 {
            self.pair_test(z, k, level);
        } else if isolate {
            self.isolate(k, &b);
        }
        self.classify(&b);
    }

    /// The bounds of this sample's decisions, from the gyros in use: the statistical ones
    /// (the level's [`FALSE_ALARM`] and [`RECOVERY_QUANTILE`] quantiles, 6 and 3 sigma of the mean's
    /// spread on the bias), widened to 6 and 3 robust sigmas (1.4826 times the median
    /// absolute deviation) of how the gyros in use differ from each other right now, in log
    /// level and in mean. In motion real boards disagree by more than noise (scale factors,
    /// misalignment, timing): by 10-20 deg/s rms on the KTH board, a factor of 2-3 between
    /// its gyros; a fault has to stand out of that.
    fn bounds(&mut self, level: f64, spread: f64, in_use: usize) -> Bounds {
        const MAD: f64 = 1.482_602_218_505_602;
        self.scratch.clear();
        self.scratch.extend(self.gyros.iter().filter(|g| g.open.is_none() && g.level > 0.0).map(|g| g.level.ln()));
        let (med_l, mad_l) = median_mad(&mut self.scratch);
        self.scratch.clear();
        self.scratch.extend(self.gyros.iter().filter(|g| g.open.is_none() && g.var > 0.0).map(|g| g.mean * g.inv_sd));
        let (centre, mad_m) = median_mad(&mut self.scratch);
        let med_l = if med_l.is_finite() { med_l } else { level.ln() };
        let centre = if centre.is_finite() { centre } else { 0.0 };
        let s = self.gate.sqrt();
        Bounds {
            level,
            on: (med_l + self.on.ln().max(s * MAD * mad_l)).exp(),
            off: (med_l + self.off.ln().max(0.5 * s * MAD * mad_l)).exp(),
            centre,
            bias_on: (self.gate * spread).max((s * MAD * mad_m).powi(2)),
            bias_off: (0.25 * self.gate * spread).max((0.5 * s * MAD * mad_m).powi(2)),
            motion_hf: MOTION_SHARE * MOTION_SHARE * self.motion.0,
            motion_lf: RATE_SHARE * RATE_SHARE * self.motion.1,
            outside: if in_use > 1 { (in_use as f64 + 1.0) / (in_use as f64 - 1.0) } else { 1.0 },
        }
    }

    /// Takes back the gyros that have agreed for the hold time: a value, not held, and (with
    /// three gyros or more to judge by) within the recovery bounds.
    fn recover(&mut self, z: &[f64], k: u64, b: &Bounds) {
        let judge = self.gyros.len() >= 3;
        for (g, &v) in self.gyros.iter_mut().zip(z) {
            let Some(e) = g.open else { continue };
            if matches!(self.events[e].kind, FaultKind::Disagree { .. }) {
                continue;
            }
            let agrees = !v.is_nan()
                && g.run < g.stuck_after
                && (!judge || (g.level < b.level_bound(b.off, g) && b.bias(g) < b.bias_bound(b.bias_off, g)));
            g.quiet = if agrees { g.quiet + 1 } else { 0 };
            if g.quiet >= self.hold {
                self.events[e].to = Some(k);
                g.open = None;
                g.quiet = 0;
                g.probe_left = 0;
                g.spike = 0.0;
                self.dirty = true;
            }
        }
    }

    /// Sets aside the gyro furthest beyond the bounds (one a step, while three or more are
    /// in use); its kind is told by the samples that follow ([`Screen::classify`]).
    fn isolate(&mut self, k: u64, b: &Bounds) {
        // The ratios only for the gyros beyond a bound (none, nearly always).
        let beyond = |g: &Gyro| {
            g.gross || g.gated_rate > 0.5 || g.level > b.level_bound(b.on, g) || b.bias(g) > b.bias_bound(b.bias_on, g)
        };
        let worst = self
            .gyros
            .iter()
            .enumerate()
            .filter(|(_, g)| g.open.is_none() && g.seen > 0 && g.missing == 0 && beyond(g))
            .map(|(i, g)| {
                // Gated now by more than GROSS sigma (a spike: set aside until it agrees again),
                // or in more than half the window.
                let gated = if g.gross { 2.0 } else { 2.0 * g.gated_rate };
                (i, (g.level / b.level_bound(b.on, g)).max(b.bias(g) / b.bias_bound(b.bias_on, g)).max(gated))
            })
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((i, excess)) = worst
            && excess > 1.0
        {
            let g = &self.gyros[i];
            let kind = FaultKind::Noisier { ratio: (g.level / b.level).sqrt() };
            self.open(i, kind, k, true);
            let g = &mut self.gyros[i];
            g.probe_left = WINDOW as u64;
            g.probe = [0.0; 6];
            g.largest = g.prev.abs().max(g.spike);
            g.spike = 0.0;
            g.gated_rate = 0.0;
            g.at_peak = 0;
        }
    }

    /// The kind of a residual fault, from the window after it was set aside:
    /// 1. a value held the whole window: stuck, dead or saturated;
    /// 2. held at its largest magnitude more than once: saturated;
    /// 3. a mean residual beyond the bias bound that holds more than half its mean square: a
    ///    bias jump;
    /// 4. a quarter of the window beyond the gate, or the high-frequency level of the samples
    ///    within it above the noise's bound (motion aside: this names the fault, it does not
    ///    decide it): noisier;
    /// 5. else spikes (single samples, gone in the window after).
    fn classify(&mut self, b: &Bounds) {
        for i in 0..self.gyros.len() {
            let g = &self.gyros[i];
            let Some(e) = g.open else { continue };
            if g.probe_left > 0 || g.probe[0] == 0.0 {
                continue;
            }
            let [n, beyond, sum, sq, hf, n_hf] = g.probe;
            let (mean, ms) = (sum / n, sq / n * g.var);
            let hf = if n_hf > 0.0 { hf / n_hf / b.level } else { 0.0 };
            let deviation = (mean / g.var.sqrt() - b.centre).powi(2);
            let kind = if g.run + 1 >= n as u64 {
                self.held_kind(i)
            } else if g.at_peak >= 2 {
                FaultKind::Saturated { value: g.peak_value }
            } else if mean * mean > 0.5 * ms && deviation > b.bias_bound(b.bias_on, g) {
                FaultKind::BiasJump { jump: mean }
            } else if hf > self.on * b.outside || beyond > 0.25 * n {
                // Its residual's spread over a gyro's in use (half the level, in variance).
                FaultKind::Noisier { ratio: (sq / n / (0.5 * b.level)).sqrt() }
            } else {
                FaultKind::Spikes { largest: g.largest }
            };
            self.events[e].kind = kind;
            self.gyros[i].probe = [0.0; 6];
        }
    }

    /// Two gyros: a disagreement against the level learnt before it, reported.
    fn pair_test(&mut self, z: &[f64], k: u64, level: f64) {
        if self.pair_level == 0.0 {
            self.pair_level = level;
        }
        let open = self.gyros[0].open.or(self.gyros[1].open);
        match open {
            None if level > self.on * self.pair_level && !z[0].is_nan() && !z[1].is_nan() => {
                let by = (level * self.gyros[0].var).sqrt();
                self.open(0, FaultKind::Disagree { with: 1, by }, k, false);
            }
            Some(e) if matches!(self.events[e].kind, FaultKind::Disagree { .. }) => {
                let g = &mut self.gyros[0];
                g.quiet = if level < self.off * self.pair_level { g.quiet + 1 } else { 0 };
                if g.quiet >= self.hold {
                    self.events[e].to = Some(k);
                    g.open = None;
                    g.quiet = 0;
                }
            }
            _ => {}
        }
        if self.gyros.iter().all(|g| g.open.is_none()) {
            self.pair_level += self.a_pair * (level - self.pair_level);
        }
    }

    /// The self tests each gyro passes on its own: repeats and missing values.
    fn self_tests(&mut self, z: &[f64], k: u64) {
        let n = self.gyros.len();
        let mut stuck_now = 0;
        for (g, &v) in self.gyros.iter_mut().zip(z) {
            if v.is_nan() {
                g.missing += 1;
                continue;
            }
            g.missing = 0;
            g.peak = g.peak.max(v.abs());
            if v == g.last {
                g.run += 1;
                g.repeats += 1;
            } else {
                g.run = 0;
            }
            if g.probe_left > 0 && g.run >= 1 && v.abs() >= g.peak {
                g.at_peak += 1;
                g.peak_value = v;
            }
            g.last = v;
            g.seen += 1;
            // The run a repeat rate p makes with probability FALSE_ALARM: p^K = FALSE_ALARM,
            // p estimated with a prior of one repeat in two samples (so a gyro not yet seen
            // for long needs a long run).
            if g.seen.is_power_of_two() || g.seen.is_multiple_of(4096) {
                let p = ((g.repeats as f64 + 1.0) / (g.seen as f64 + 2.0)).min(0.5);
                g.stuck_after = (FALSE_ALARM.ln() / p.ln()).ceil().max(8.0) as u64;
            }
            stuck_now += usize::from(g.run >= g.stuck_after);
        }
        for i in 0..n {
            let g = &self.gyros[i];
            if g.open.is_some() {
                continue;
            }
            if g.missing == self.dropout {
                self.open(i, FaultKind::Dropout, k + 1 - self.dropout, n >= 2);
            } else if g.run >= g.stuck_after {
                // Set aside while a gyro that is not stuck remains (from the first repeat; the
                // bound may have fallen under a run already going, as the repeat rate is
                // learnt).
                let kind = self.held_kind(i);
                self.open(i, kind, k + 1 - g.run, n >= 2 && stuck_now < n);
            }
        }
    }

    /// What a gyro holding one value is: dead (0), saturated (the largest magnitude it has
    /// read), or stuck.
    fn held_kind(&self, i: usize) -> FaultKind {
        let g = &self.gyros[i];
        let v = g.last;
        if v == 0.0 {
            FaultKind::Dead
        } else if v.abs() >= g.peak {
            FaultKind::Saturated { value: v }
        } else {
            FaultKind::Stuck { value: v }
        }
    }

    fn open(&mut self, i: usize, kind: FaultKind, from: u64, set_aside: bool) {
        let g = &mut self.gyros[i];
        if g.open.is_none() {
            g.open = Some(self.events.len());
            g.quiet = 0;
            self.dirty = true;
            self.events.push(FaultEvent { gyro: i, kind, from, to: None, set_aside });
        }
    }
}

impl Gyro {
    fn new() -> Self {
        Self { noise: 0.0, var: 0.0, stuck_after: u64::MAX, last: f64::NAN, prev: f64::NAN, ..Self::default() }
    }
}

/// The bounds of one sample's decisions (see [`Screen::bounds`]).
#[derive(Debug, Clone, Copy)]
struct Bounds {
    /// The median high-frequency level of the gyros in use.
    level: f64,
    /// The high-frequency level above which a gyro is set aside, and under which it may be
    /// taken back.
    on: f64,
    off: f64,
    /// The median normalised mean residual, and the squared departures from it beyond which
    /// a gyro is set aside and within which it may be taken back.
    centre: f64,
    bias_on: f64,
    bias_off: f64,
    /// The disagreement motion explains, (deg/s)^2: in the change, and in the mean.
    motion_hf: f64,
    motion_lf: f64,
    /// A gyro outside the mean of m has residual variance (1 + 1/m) of one, one inside
    /// (1 - 1/m): their ratio (m + 1) / (m - 1).
    outside: f64,
}

impl Bounds {
    /// A gyro's squared departure of its normalised mean residual from the array's.
    fn bias(&self, g: &Gyro) -> f64 {
        if g.var > 0.0 { (g.mean * g.inv_sd - self.centre).powi(2) } else { 0.0 }
    }

    /// Gyro `g`'s high-frequency bound (`on` or `off`) with the motion's share added; for a
    /// gyro set aside, scaled by what being outside the mean adds to its residual.
    fn level_bound(&self, bound: f64, g: &Gyro) -> f64 {
        let outside = if g.open.is_some() { self.outside } else { 1.0 };
        bound * outside + self.motion_hf * g.inv_var
    }

    /// Gyro `g`'s bias bound (`bias_on` or `bias_off`) with the motion's share added.
    fn bias_bound(&self, bound: f64, g: &Gyro) -> f64 {
        bound + self.motion_lf * g.inv_var
    }
}

/// The median of `v` and the median absolute deviation from it (reordered; NaN for none).
fn median_mad(v: &mut [f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = median(v);
    v.iter_mut().for_each(|x| *x = (*x - m).abs());
    (m, median(v))
}

/// The median of `v` (reordered; not empty).
fn median(v: &mut [f64]) -> f64 {
    let m = v.len();
    match m {
        1 => v[0],
        2 => 0.5 * (v[0] + v[1]),
        3 => v[0].max(v[1]).min(v[0].min(v[1]).max(v[2])),
        // The middle two of four: the sum less the extremes (branch free).
        4 => {
            let (lo, hi) = (v[0].min(v[1]).min(v[2].min(v[3])), v[0].max(v[1]).max(v[2].max(v[3])));
            0.5 * (v[0] + v[1] + v[2] + v[3] - lo - hi)
        }
        _ if m <= 16 => {
            // Insertion sort: a few dozen comparisons, no branch mispredicted for long.
            for i in 1..m {
                let x = v[i];
                let mut j = i;
                while j > 0 && v[j - 1] > x {
                    v[j] = v[j - 1];
                    j -= 1;
                }
                v[j] = x;
            }
            if m % 2 == 1 { v[m / 2] } else { 0.5 * (v[m / 2 - 1] + v[m / 2]) }
        }
        _ => {
            let (lo, mid, _) = v.select_nth_unstable_by(m / 2, f64::total_cmp);
            let hi = *mid;
            if m % 2 == 1 { hi } else { 0.5 * (hi + lo.iter().copied().fold(f64::NEG_INFINITY, f64::max)) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The screened average a column at a time is, bit for bit and fault for fault, a
    /// screen before an average sample by sample: arrays of 1 to 5 gyros with dropouts, a
    /// stuck gyro and a drifting one, and clean ones.
    #[test]
    fn the_screened_average_is_the_screened_step_by_step() {
        use super::super::Average;
        let mut rng = crate::rng::Stream::new(27, 12, 24);
        for case in 0..10 {
            let n = 1 + case % 5;
            let len = 20_000;
            let mut cols: Vec<Vec<f64>> =
                (0..n).map(|_| (0..len).map(|_| 0.2 * rng.normal() + 1.5).collect()).collect();
            if case >= 5 {
                // A dropout, a stuck stretch, a drift.
                let g = (rng.next_u64() % n as u64) as usize;
                cols[g][3_000..3_040].fill(f64::NAN);
                cols[(g + 1) % n][8_000..9_000].fill(2.25);
                for (k, v) in cols[(g + 2) % n][12_000..].iter_mut().enumerate() {
                    *v += 1e-3 * k as f64;
                }
            }
            let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let w = Weights::equal(n).expect("weights");
            let mut stepped =
                Screened::new(Screen::new(n, Some(100.0)).expect("screen"), Box::new(Average::new(w.clone())))
                    .expect("same width");
            let mut want = stepped.process_columns(&view).expect("runs");
            super::super::hold_first(&mut want);
            let mut screen = Screen::new(n, Some(100.0)).expect("screen");
            let mut buf = Vec::new();
            let got = screened_average(&w, Some(&mut screen), &view, &mut buf).expect("same width").expect("runs");
            assert_eq!(got.len(), want.len());
            assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "case {case}: {n} gyros");
            assert_eq!(screen.events(), stepped.faults(), "case {case}");
            if case >= 5 && n > 2 {
                assert!(!screen.events().is_empty(), "case {case}: the stuck gyro is found");
            }
        }
        let w = Weights::equal(2).expect("weights");
        let mut three = Screen::new(3, Some(100.0)).expect("screen");
        assert!(screened_average(&w, Some(&mut three), &[&[1.0], &[2.0]], &mut Vec::new()).is_err());
    }

    /// A filter that refuses one sample (as if it were infinite) and is `inner` otherwise: what
    /// puts the pipelined screen back (no filter behind a screen refuses a sample the screen
    /// passed).
    struct RefusesAt {
        inner: Box<dyn Denoiser>,
        at: u64,
        k: u64,
    }

    impl Denoiser for RefusesAt {
        fn width(&self) -> usize {
            self.inner.width()
        }
        fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
            self.k += 1;
            if self.k - 1 == self.at {
                return Err(FilterError::Infinite { gyro: 0, value: f64::INFINITY });
            }
            self.inner.step(z)
        }
        fn delay(&self) -> usize {
            self.inner.delay()
        }
        fn reset(&mut self) {
            self.k = 0;
            self.inner.reset();
        }
    }

    /// The screen on its own thread ahead of the filter gives, bit for bit, what one thread
    /// stepping sample by sample gives: the outputs, the faults and the screen's whole state
    /// after, on fresh seeded arrays of 2 to 6 gyros with a stuck gyro, spikes and a dropout;
    /// and where the screen refuses a sample (an infinite rate) or the filter does, the same
    /// error at the same sample, the screen left where one thread leaves it (then both go on
    /// alike).
    #[test]
    fn the_pipelined_screen_is_the_screen_step_by_step() {
        use super::super::Average;
        let seed = crate::rng::clock_seed(5);
        let mut rng = crate::rng::Stream::new(seed, 27, 0);
        for case in 0..9u64 {
            let n = 2 + (case % 5) as usize;
            let len = PIPE_MIN * 2 + (rng.next_u64() % 10_000) as usize;
            let mut cols: Vec<Vec<f64>> =
                (0..n).map(|_| (0..len).map(|k| 0.2 * rng.normal() + (k as f64 * 1e-3).sin()).collect()).collect();
            let g = (rng.next_u64() % n as u64) as usize;
            cols[g][5_000..5_600].fill(0.75);
            cols[(g + 1) % n][11_000] += 40.0;
            cols[(g + 1) % n][20_000..20_100].fill(f64::NAN);
            // Where it is refused: nowhere, by the screen (an infinite rate), by the filter.
            let at = PIPE_BLOCK * 5 + (rng.next_u64() % (2 * PIPE_BLOCK as u64)) as usize;
            if case % 3 == 1 {
                cols[g][at] = f64::INFINITY;
            }
            let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let build = || -> Screened {
                let avg: Box<dyn Denoiser> = Box::new(Average::new(Weights::equal(n).expect("weights")));
                let inner: Box<dyn Denoiser> =
                    if case % 3 == 2 { Box::new(RefusesAt { inner: avg, at: at as u64, k: 0 }) } else { avg };
                Screened::new(Screen::new(n, Some(200.0)).expect("screen"), inner).expect("same width")
            };
            let (mut one, mut two) = (build(), build());
            let mut want = vec![f64::NAN; len];
            let mut want_err = None;
            for (k, w) in want.iter_mut().enumerate() {
                let z: Vec<f64> = view.iter().map(|c| c[k]).collect();
                match one.step(&z) {
                    Ok(y) => *w = y,
                    Err(e) => {
                        want_err = Some(k);
                        assert!(case % 3 != 0, "seed {seed} case {case}: refused {k}: {e}");
                        break;
                    }
                }
            }
            let mut got = vec![f64::NAN; len];
            let got_err = two.pipelined(&view, len, &mut got).err().map(|e| e.index);
            let what = format!("seed {seed} case {case}: {n} gyros, {len} samples");
            assert_eq!(got_err, want_err, "{what}");
            let done = want_err.unwrap_or(len);
            assert!(got[..done].iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{what}");
            assert_eq!(format!("{:?}", two.screen()), format!("{:?}", one.screen()), "{what}");
            assert!(!one.faults().is_empty(), "{what}: the stuck gyro is found");
            // Both go on alike from the refused sample on.
            for k in done..(done + 3 * PIPE_BLOCK).min(len) {
                let z: Vec<f64> = view.iter().map(|c| c[k]).collect();
                let (a, b) = (one.step(&z), two.step(&z));
                assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}: sample {k}");
            }
            assert_eq!(format!("{:?}", two.screen()), format!("{:?}", one.screen()), "{what}");
        }
    }

    /// The thresholds stored are the quantiles computed (to the last bits a platform's own
    /// `ln`, `exp` and `erfc` may move).
    #[test]
    fn the_stored_thresholds_are_their_quantiles() {
        let a = 1.0 / WINDOW;
        for (stored, p) in [(ON, FALSE_ALARM), (OFF, RECOVERY_QUANTILE)] {
            let q = level_quantile_of(a, p);
            assert!((stored - q).abs() <= 1e-13 * q, "stored {stored:?}, computed {q:?} ({:#018x})", q.to_bits());
        }
    }

    /// The saddlepoint quantiles of the level against a simulation of it: 4e6 levels of
    /// white noise's change, the share beyond each.
    #[test]
    fn the_level_quantiles_are_the_levels() {
        let a = 1.0 / WINDOW;
        let (q3, q5) = (level_quantile_of(a, 1e-3), level_quantile_of(a, 1e-5));
        let mut s = crate::rng::Stream::new(8, 0, 0);
        let (mut prev, mut level) = (s.normal(), 1.0);
        let (mut over3, mut over5, n) = (0u32, 0u32, 4_000_000);
        for _ in 0..n {
            let e = s.normal();
            // d has variance 2: the level of d^2 / 2.
            level += a * ((e - prev) * (e - prev) / 2.0 - level);
            prev = e;
            over3 += u32::from(level > q3);
            over5 += u32::from(level > q5);
        }
        let (p3, p5) = (f64::from(over3) / n as f64, f64::from(over5) / n as f64);
        assert!((0.7e-3..1.4e-3).contains(&p3), "beyond the 1e-3 quantile {q3:.3}: {p3:e}");
        assert!((0.3e-5..3e-5).contains(&p5), "beyond the 1e-5 quantile {q5:.3}: {p5:e}");
    }

    /// What lets `screen_columns` skip a lone gyro's series: one with no missing and no
    /// repeated value goes through the screen sample by sample unchanged and without a fault
    /// (fresh seeded series, of noise and of smooth motion, at several rates).
    #[test]
    fn a_lone_gyro_without_repeats_passes_its_screen_untouched() {
        let seed = crate::rng::clock_seed(3);
        for (case, rate) in [(0u32, 100.0), (1, 1000.0), (2, 50.0)] {
            let mut s = crate::rng::Stream::new(seed, case, 0);
            let x: Vec<f64> = (0..200_000)
                .map(|k| 0.05 * s.normal() + 30.0 * (k as f64 * 2.0 / rate).sin() * f64::from(u8::from(case == 1)))
                .collect();
            assert!(passes_alone(&x), "seed {seed}: a repeat in fresh noise");
            let mut sc = Screen::new(1, Some(rate)).expect("valid");
            let mut out = [0.0];
            for &v in &x {
                sc.screen(&[v], &mut out);
                assert_eq!(out[0].to_bits(), v.to_bits(), "seed {seed}");
            }
            assert!(sc.events().is_empty(), "seed {seed}: {:?}", sc.events());
            let mut sc = Screen::new(1, Some(rate)).expect("valid");
            assert!(screen_columns(&mut sc, &[&x]).expect("runs").is_none());
        }
        // A stuck stretch, a missing sample: the per-sample pass.
        let mut x: Vec<f64> = (0..10_000).map(|k| (k as f64 * 0.37).sin()).collect();
        x[5_000..5_400].fill(0.25);
        assert!(!passes_alone(&x));
        let mut sc = Screen::new(1, Some(100.0)).expect("valid");
        let _ = screen_columns(&mut sc, &[&x]).expect("runs");
        assert!(!sc.events().is_empty(), "a stuck gyro is reported");
        x[5_000..5_400].iter_mut().enumerate().for_each(|(i, v)| *v = i as f64);
        x[7_000] = f64::NAN;
        assert!(!passes_alone(&x));
    }
}
