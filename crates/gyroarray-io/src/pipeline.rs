//! The jobs every front end runs on a recording, once: tune the filters (from a model file or
//! the data itself), fuse the array and filter it over the stretches between gaps
//! ([`Denoise`]), calibrate the noise model at rest ([`calibrate`]). The CLI's `denoise`,
//! `stream`, `calibrate` and the Python functions map their arguments to these and word the
//! [`JobError`]s in their own vocabulary (flags, keywords).
//!
//! ```
//! use gyroarray_io::pipeline::Denoise;
//! # let dir = tempfile::tempdir()?;
//! # let path = dir.path().join("four.csv");
//! # let sim = gyroarray::sim::ArraySim::new(&gyroarray::sim::presets::paper())?;
//! # let mut csv = Vec::new();
//! # gyroarray_io::SimCsvWriter::default().write(&mut sim.run(), &mut csv, |_| ())?;
//! # std::fs::write(&path, csv)?;
//! let rec = gyroarray_io::open(&path, &gyroarray_io::ReadOptions::default())?;
//! let fused = Denoise::new("sage-husa".parse()?).run(&rec, &mut |_| ())?;
//! assert_eq!((fused.names.as_slice(), fused.outputs[0].len()), (&["rate".to_string()][..], 72_000));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{Model, Recording, longest_complete, spans};
use gyroarray::ConfigError;
use gyroarray::allan::{AllanError, AllanPlan, Curve, Deviation, ONE_SIGMA, TauMax, Taus};
use gyroarray::filter::{
    AdaptiveKalman, Average, Calibration, CenteredMean, DEFAULT_BANDWIDTH_HZ, Denoiser, FaultEvent, Filter,
    FilterError, FilterSpec, KalmanModel, Ladder, SampleError, Smoother, Tuning, WaveletSmoother, cutoff_hz,
    hold_first, screened_average,
};
use gyroarray::fusion::Weights;
use gyroarray::metrics::{Motion, MotionScan};
use rayon::prelude::*;

/// What a job reports while it runs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Event<'a> {
    /// This many more array samples done (for a progress meter).
    Progress(u64),
    /// What the filter is and costs (its delay, its cut-off), once built; for an offline
    /// smoother, once it has run over the first stretch.
    Filter(&'a str),
    /// A gyro the fault screen found wrong (its samples 0-based, of the whole recording),
    /// once its stretch has been filtered.
    Fault(&'a FaultEvent),
    /// Something the filter noticed in the data (a sensor model the samples contradict),
    /// from `sample` on (0-based, of the whole recording).
    Notice {
        /// The sample, 0-based.
        sample: u64,
        /// What it noticed.
        text: &'a str,
    },
}

/// Why a job could not run. Every variant carries what a front end needs to word it as its
/// own options.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JobError {
    /// A parameter of the filter (by its key, [`ConfigError::field`]), or data too short for
    /// it.
    #[error(transparent)]
    Config(ConfigError),
    /// Each column filtered on its own is for the smoothers of one signal only.
    #[error("each: filters each column with moving-average or wavelet only")]
    Each,
    /// The model is for another number of gyros.
    #[error("the model is for {model} gyros, the data has {data}")]
    ModelGyros {
        /// Gyros of the model.
        model: usize,
        /// Gyro columns of the data.
        data: usize,
    },
    /// The model was calibrated at another sample rate (by more than 1%).
    #[error("the model was calibrated at {model_hz} Hz, the data is at {data_hz} Hz")]
    ModelRate {
        /// The calibration's rate, Hz.
        model_hz: f64,
        /// The data's, Hz.
        data_hz: f64,
    },
    /// The filter needs a noise model, and the data (not at rest, say) gives none.
    #[error("cannot tune the filter from the data: {0}")]
    Untunable(ConfigError),
    /// The array has no usable gyro count.
    #[error("{0}")]
    Columns(ConfigError),
    /// The tuning refused the data's rate or the model.
    #[error("{0}")]
    Tuning(ConfigError),
    /// The paper model's rate random walk is not usable.
    #[error("q_omega: {}", .0.why())]
    QOmega(ConfigError),
    /// The bandwidth is not usable at this rate.
    #[error("bandwidth: {}", .0.why())]
    Bandwidth(ConfigError),
    /// A moving average of no samples.
    #[error("window: the window must hold at least 1 sample")]
    WindowZero,
    /// A window longer than the data.
    #[error("window: a window of {window} samples is longer than the data ({len} samples)")]
    WindowTooLong {
        /// The window, samples.
        window: usize,
        /// The data (or the stretch), samples.
        len: usize,
    },
    /// A sliding wavelet window longer than the data.
    #[error("causal_window: a window of {window} samples is longer than the data ({len} samples)")]
    CausalWindowTooLong {
        /// The window, samples.
        window: usize,
        /// The data, samples.
        len: usize,
    },
    /// A streaming filter refused a sample.
    #[error("sample {}: {source}", .sample + 1)]
    Sample {
        /// The sample, 0-based, of the whole recording.
        sample: usize,
        /// Why.
        source: FilterError,
    },
    /// An offline smoother refused the data.
    #[error("the data: {0}")]
    Data(FilterError),
    /// Every sample of the array is missing.
    #[error("every sample is missing (NaN)")]
    AllMissing,
}

impl JobError {
    /// A filter's sample error, its sample counted from `offset`.
    fn sample(e: SampleError, offset: usize) -> Self {
        JobError::Sample { sample: offset + e.index, source: e.source }
    }
}

/// The tuning of a model file (either kind) for data of `gyros` gyros at `rate_hz` (when
/// known): the gyro count must match, a calibration's rate within 1%.
pub fn tuning_from_model(model: Model, gyros: usize, rate_hz: Option<f64>) -> Result<Tuning, JobError> {
    if model.gyros() != gyros {
        return Err(JobError::ModelGyros { model: model.gyros(), data: gyros });
    }
    Ok(match model {
        Model::Matrices(m) => Tuning::from_model(m),
        Model::Calibration(cal, _) => {
            if let Some(r) = rate_hz
                && (cal.rate_hz / r - 1.0).abs() > 0.01
            {
                return Err(JobError::ModelRate { model_hz: cal.rate_hz, data_hz: r });
            }
            Tuning::from_calibration(cal).map_err(JobError::Tuning)?
        }
    })
}

/// What `spec` is tuned to on `rec`: its noise model when the method needs one (`model`, or
/// calibrated on the longest stretch of the recording with every gyro present and no gap);
/// the rate, `q_omega` and `bandwidth_hz` applied.
pub fn tune(
    spec: &FilterSpec,
    rec: &Recording,
    model: Option<Model>,
    bandwidth_hz: Option<f64>,
    q_omega: Option<f64>,
) -> Result<Tuning, JobError> {
    let n = rec.channels.len();
    let mut t = if !spec.needs_model(n) {
        Tuning::new(n).map_err(JobError::Columns)?
    } else if let Some(m) = model {
        tuning_from_model(m, n, Some(rec.rate_hz))?
    } else {
        let (from, to) = longest_complete(&rec.channels, &rec.breaks());
        let refs: Vec<&[f64]> = rec.channels.iter().map(|c| &c[from..to]).collect();
        Tuning::from_data(&refs, rec.rate_hz).map_err(JobError::Untunable)?
    };
    t = t.with_rate(rec.rate_hz).map_err(JobError::Tuning)?;
    if let Some(q) = q_omega {
        t = t.with_q_omega(q).map_err(JobError::QOmega)?;
    }
    if let Some(b) = bandwidth_hz {
        t = t.with_bandwidth(b).map_err(JobError::Bandwidth)?;
    }
    Ok(t)
}

/// Refuses `each` (every column filtered on its own) for a method that fuses through its
/// model.
pub fn check_each(spec: &FilterSpec, each: bool) -> Result<(), JobError> {
    if each && !matches!(spec.method(), "moving-average" | "wavelet") {
        return Err(JobError::Each);
    }
    Ok(())
}

/// The moving average's window against the data's length `len`.
fn check_window(spec: &FilterSpec, len: usize) -> Result<(), JobError> {
    match spec {
        FilterSpec::MovingAverage { window: Some(0), .. } => Err(JobError::WindowZero),
        FilterSpec::MovingAverage { window: Some(m), .. } if *m > len => {
            Err(JobError::WindowTooLong { window: *m, len })
        }
        _ => Ok(()),
    }
}

/// The causal filter `spec` names for `tuning`'s array, its windows checked against the data's
/// length `len` (when known); what it is and costs said through `events`.
pub fn build_causal(
    spec: &FilterSpec,
    tuning: &Tuning,
    len: Option<usize>,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<Box<dyn Denoiser>, JobError> {
    check_window(spec, len.unwrap_or(usize::MAX))?;
    if let (FilterSpec::Wavelet { causal_window: Some(win), .. }, Some(len)) = (spec, len)
        && *win > len
    {
        return Err(JobError::CausalWindowTooLong { window: *win, len });
    }
    if let Some(text) = explicit_form(spec, tuning) {
        events(Event::Filter(&text));
    }
    let f = match spec.build(tuning).map_err(JobError::Config)? {
        Filter::Causal(f) => f,
        Filter::Offline(_) => return Err(JobError::Config(ConfigError::invalid("method", "not a causal filter"))),
    };
    if let Some(rate) = tuning.rate_hz() {
        let delay = f.group_delay();
        if let FilterSpec::MovingAverage { window, .. } = spec {
            // A causal moving average of M samples is delayed (M - 1) / 2.
            let m = window.unwrap_or((2.0 * delay + 1.0).round() as usize);
            events(Event::Filter(&format!(
                "moving average of {m} samples, causal: delay {delay} samples ({:.4} s), -3 dB at {:.4} Hz",
                delay / rate,
                cutoff_hz(rate, m)
            )));
        } else if let (FilterSpec::Wavelet { causal_window, causal_delay, .. }, Some(Ok(cfg))) =
            (spec, spec.wavelet_config())
        {
            events(Event::Filter(&format!(
                "wavelet {} {} over a sliding window of {} samples, causal: delay {} samples ({:.4} s)",
                cfg.wavelet.name(),
                cfg.mode,
                causal_window.unwrap_or(0),
                causal_delay,
                *causal_delay as f64 / rate
            )));
        }
    }
    Ok(f)
}

/// What an adaptive method becomes on explicit matrices, said rather than swapped silently:
/// `kalman` and `sage-husa` are the adaptive filters on a calibration, and on the paper
/// filter's explicit matrices exactly the paper's filters of those matrices.
fn explicit_form(spec: &FilterSpec, tuning: &Tuning) -> Option<String> {
    use gyroarray::filter::Motion;
    if tuning.calibration().is_some() || tuning.model().is_none() {
        return None;
    }
    let (name, filter) = match spec {
        FilterSpec::Kalman { smooth: false, motion: Motion::Adaptive, .. } => ("kalman", "array Kalman filter"),
        FilterSpec::SageHusa { motion: Motion::Adaptive, .. } => ("sage-husa", "Sage-Husa filter"),
        _ => return None,
    };
    Some(format!(
        "{name} on explicit matrices: the paper's {filter} with exactly those matrices (no motion model, no sensor \
         state); a calibration at rest gives the adaptive filter"
    ))
}

/// Array samples a streaming filter takes between two progress events.
const PROGRESS_STEP: usize = 1 << 16;

/// Runs a streaming filter over the array samples `cols`, one slice per gyro, starting it
/// again (`reset`) at each of `breaks`; what it noticed said after each stretch.
fn stream(
    f: &mut dyn Denoiser,
    cols: &[&[f64]],
    breaks: &[usize],
    events: &mut dyn FnMut(Event<'_>),
) -> Result<Vec<f64>, JobError> {
    let len = cols.first().map_or(0, |c| c.len());
    let mut out = vec![0.0; len];
    for (from, to) in spans(len, breaks) {
        f.reset();
        for a in (from..to).step_by(PROGRESS_STEP) {
            let b = (a + PROGRESS_STEP).min(to);
            let piece: Vec<&[f64]> = cols.iter().map(|c| &c[a..b]).collect();
            f.process_into(&piece, &mut out[a..b]).map_err(|e| JobError::sample(e, a))?;
            if b - a == PROGRESS_STEP {
                events(Event::Progress(PROGRESS_STEP as u64));
            }
        }
        for n in f.notices() {
            events(Event::Notice { sample: from as u64 + n.sample, text: &n.text });
        }
        for e in f.faults() {
            events(Event::Fault(&shifted(e, from)));
        }
    }
    Ok(out)
}

/// A fault found in a stretch starting at sample `from`, in samples of the whole recording.
fn shifted(e: &FaultEvent, from: usize) -> FaultEvent {
    let mut e = *e;
    e.from += from as u64;
    e.to = e.to.map(|t| t + from as u64);
    e
}

/// The time of sample `k` of `rec`, s since its first sample.
fn time_of(rec: &Recording, k: u64) -> f64 {
    rec.times.as_deref().and_then(|t| t.get(k as usize).copied()).unwrap_or(k as f64 / rec.rate_hz)
}

/// A fault as the front ends say it: `gyro_2 set aside from 39.100 s: stuck at 12.3 deg/s`
/// (`, taken back at 45.000 s` when it was).
pub fn fault_text(e: &FaultEvent, rec: &Recording) -> String {
    fault_words(e, &rec.names, &|k| time_of(rec, k))
}

/// [`fault_text`] for columns `names`, sample k at `time(k)` s.
pub fn fault_words(e: &FaultEvent, names: &[String], time: &dyn Fn(u64) -> f64) -> String {
    let name = names.get(e.gyro).map_or_else(|| format!("gyro {}", e.gyro + 1), Clone::clone);
    let what = e.kind.describe(names);
    let from = time(e.from);
    let back = e.to.map_or_else(String::new, |t| format!(", taken back at {:.3} s", time(t)));
    if e.set_aside {
        format!("{name} set aside from {from:.3} s: {what}{back}")
    } else {
        format!("{name} from {from:.3} s: {what}; not set aside (nothing to replace it){back}")
    }
}

/// The faults as JSON (`gyroarray.faults/1`): each with its column, kind and size, from and
/// to as samples (0-based) and seconds since the first sample.
pub fn faults_json(events: &[FaultEvent], rec: &Recording) -> serde_json::Value {
    faults_json_of(events, &rec.names, &rec.source.display().to_string(), &|k| time_of(rec, k))
}

/// [`faults_json`] for columns `names` of `source`, sample k at `time(k)` s.
pub fn faults_json_of(
    events: &[FaultEvent],
    names: &[String],
    source: &str,
    time: &dyn Fn(u64) -> f64,
) -> serde_json::Value {
    let list: Vec<serde_json::Value> = events
        .iter()
        .map(|e| {
            let mut v = serde_json::to_value(e).unwrap_or_default();
            if let Some(m) = v.as_object_mut() {
                m.insert("column".into(), names.get(e.gyro).cloned().unwrap_or_default().into());
                m.insert("from_s".into(), time(e.from).into());
                m.insert("to_s".into(), e.to.map(time).into());
                m.insert("text".into(), fault_words(e, names, time).into());
            }
            v
        })
        .collect();
    serde_json::json!({ "schema": "gyroarray.faults/1", "source": source, "faults": list })
}

/// The array's weighted average, a gyro missing (NaN) left out; a sample with every gyro
/// missing takes the last average (the first, at the start).
pub fn fuse(w: &Weights, cols: &[&[f64]]) -> Result<Vec<f64>, JobError> {
    let mut y = stream(&mut Average::new(w.clone()), cols, &[], &mut |_| ())?;
    hold_first(&mut y).ok_or(JobError::AllMissing)?;
    Ok(y)
}

/// A denoising job: a filter, how it is tuned, and whether each column is filtered alone.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Denoise {
    /// The filter and its parameters.
    pub spec: FilterSpec,
    /// Filter each column on its own (the smoothers of one signal) instead of fusing them.
    pub each: bool,
    /// The noise model (a calibration or explicit matrices); None: calibrated on the data
    /// when the method needs one.
    pub model: Option<Model>,
    /// The bandwidth, Hz, of the filters that take one from the tuning.
    pub bandwidth_hz: Option<f64>,
    /// The paper model's rate random walk, (deg/s)^2/s.
    pub q_omega: Option<f64>,
    /// Whether the fault screen sets faulty gyros aside (on by default).
    pub screen: bool,
}

/// What a denoising job gives: the fused rate (`rate`), or with `each` every column filtered.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Denoised {
    /// The output columns' names.
    pub names: Vec<String>,
    /// One vector per output column, as long as the recording, deg/s.
    pub outputs: Vec<Vec<f64>>,
}

impl Denoise {
    /// The job of `spec`, tuned from the data, the array fused.
    pub fn new(spec: FilterSpec) -> Self {
        Self { spec, each: false, model: None, bandwidth_hz: None, q_omega: None, screen: true }
    }

    /// The same job tuned to `model` (a calibration, or explicit matrices).
    pub fn with_model(mut self, model: Model) -> Self {
        self.model = Some(model);
        self
    }

    /// Runs the job over `rec` (its gaps, [`Recording::gaps`], start the filters again),
    /// reporting through `events`.
    pub fn run(&self, rec: &Recording, events: &mut dyn FnMut(Event<'_>)) -> Result<Denoised, JobError> {
        let spec = &self.spec;
        check_each(spec, self.each)?;
        let cols = rec.columns();
        let len = rec.len();
        let breaks = rec.breaks();
        if self.each {
            let one = self.one_signal(rec.rate_hz)?;
            let mut outputs = Vec::with_capacity(cols.len());
            for (i, c) in cols.iter().enumerate() {
                outputs.push(if spec.causal() {
                    let mut f = build_causal(spec, &one, Some(len), events)?;
                    // Each column's filter sees one gyro: its faults are of column i.
                    stream(f.as_mut(), &[c], &breaks, &mut |e| match e {
                        Event::Fault(f) => events(Event::Fault(&f.of_gyro(i))),
                        e => events(e),
                    })?
                } else {
                    let first = outputs.is_empty();
                    let x = fuse(&Weights::equal(1).map_err(JobError::Columns)?, &[c])?;
                    self.offline(&x, &breaks, &one, &mut |e| {
                        if first {
                            events(e)
                        }
                    })?
                });
            }
            return Ok(Denoised { names: rec.names.clone(), outputs });
        }
        let tuning = tune(spec, rec, self.model.clone(), self.bandwidth_hz, self.q_omega)?.with_screen(self.screen);
        let y = match spec.weights() {
            // The smoothers of one signal: the array fused first (through the screen), then
            // smoothed.
            Some(w) if !spec.causal() => {
                let w = tuning.weights(w).map_err(JobError::Config)?;
                let mut screen = tuning.screen().map_err(JobError::Config)?;
                let mut buf = Vec::new();
                let x =
                    screened_average(&w, screen.as_mut(), &cols, &mut buf).map_err(JobError::Config)?.map_err(|e| {
                        match e.source {
                            FilterError::AllMissing => JobError::AllMissing,
                            _ => JobError::sample(e, 0),
                        }
                    })?;
                // What a step-by-step pass would have said: its progress, then the faults.
                for _ in 0..len / PROGRESS_STEP {
                    events(Event::Progress(PROGRESS_STEP as u64));
                }
                for e in screen.iter().flat_map(|s| s.events()) {
                    events(Event::Fault(e));
                }
                self.offline(x, &breaks, &self.one_signal(rec.rate_hz)?, events)?
            }
            _ if !spec.causal() => {
                let Filter::Offline(mut f) = spec.build(&tuning).map_err(JobError::Config)? else {
                    unreachable!("a spec that is not causal builds a smoother");
                };
                events(Event::Filter(
                    "Kalman RTS smoother (offline, non-causal: each output also uses the samples after it)",
                ));
                let mut out = vec![0.0; len];
                for (from, to) in spans(len, &breaks) {
                    let part: Vec<&[f64]> = cols.iter().map(|c| &c[from..to]).collect();
                    f.process_observed(&part, &mut out[from..to], &mut |_| {
                        events(Event::Progress(PROGRESS_STEP as u64))
                    })
                    .map_err(|e| JobError::sample(e, from))?;
                    for e in f.faults() {
                        events(Event::Fault(&shifted(e, from)));
                    }
                }
                out
            }
            _ => {
                let mut f = build_causal(spec, &tuning, Some(len), events)?;
                stream(f.as_mut(), &cols, &breaks, events)?
            }
        };
        Ok(Denoised { names: vec!["rate".into()], outputs: vec![y] })
    }

    /// The tuning of one signal (the fused array, or a column) at `rate_hz`, the job's
    /// bandwidth applied.
    fn one_signal(&self, rate_hz: f64) -> Result<Tuning, JobError> {
        let mut t = Tuning::new(1).and_then(|t| t.with_rate(rate_hz)).map_err(JobError::Tuning)?;
        if let Some(b) = self.bandwidth_hz {
            t = t.with_bandwidth(b).map_err(JobError::Bandwidth)?;
        }
        Ok(t)
    }

    /// An offline smoother of one signal `x`, each stretch between `breaks` on its own; what
    /// it did said for the first.
    fn offline(
        &self,
        x: &[f64],
        breaks: &[usize],
        one: &Tuning,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Vec<f64>, JobError> {
        let spec = &self.spec;
        let mut y = gyroarray::memory::zeroed_long_vec(x.len());
        for (i, (from, to)) in spans(x.len(), breaks).into_iter().enumerate() {
            check_window(spec, to - from)?;
            let Filter::Offline(mut f) = spec.build(one).map_err(JobError::Config)? else {
                unreachable!("an offline spec builds a smoother");
            };
            f.process_into(&[&x[from..to]], &mut y[from..to]).map_err(|e| match e.source {
                FilterError::Unfit(c) => JobError::Config(c),
                other => JobError::Data(other),
            })?;
            if i == 0
                && let Some(rate) = one.rate_hz()
                && let Some(text) = describe_offline(spec, f.as_ref(), rate)
            {
                events(Event::Filter(&text));
            }
        }
        Ok(y)
    }
}

/// What an offline smoother did, in a line.
fn describe_offline(spec: &FilterSpec, f: &dyn Smoother, rate: f64) -> Option<String> {
    if let Some(m) = f.as_any().downcast_ref::<CenteredMean>() {
        let m = m.window();
        return Some(format!(
            "moving average of {m} samples, centred (offline, no delay): -3 dB at {:.4} Hz",
            cutoff_hz(rate, m)
        ));
    }
    let (d, cfg) = (f.as_any().downcast_ref::<WaveletSmoother>()?.last()?, spec.wavelet_config()?.ok()?);
    let t: Vec<String> = d.thresholds().iter().map(|t| format!("{t:.4}")).collect();
    Some(format!(
        "wavelet {} {} level {} ({:?}, {:?}, {:?}, offline): thresholds finest first [{}] deg/s",
        cfg.wavelet.name(),
        cfg.mode,
        d.level(),
        cfg.transform,
        cfg.rule,
        cfg.thresholding,
        t.join(", ")
    ))
}

/// A noise model calibrated at rest, and what it implies for the filters.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Calibrated {
    /// The calibration.
    pub calibration: Calibration,
    /// The samples it came from, of the recording: `from..to`.
    pub from: usize,
    /// End (exclusive).
    pub to: usize,
    /// The adaptive filters' ladder at the rest bandwidth.
    pub ladder: Ladder,
    /// The paper filter's model at its default bandwidth.
    pub paper: KalmanModel,
    /// The rest bandwidth the ladder was built for, Hz.
    pub rest_bandwidth_hz: f64,
}

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrateError {
    /// The data does not give a noise model.
    #[error("cannot calibrate: {0}")]
    Data(ConfigError),
    /// The rest bandwidth is not usable.
    #[error("bandwidth: {}", .0.why())]
    Bandwidth(ConfigError),
    /// The calibration does not tune the adaptive filters.
    #[error("cannot tune the filters from this calibration: {}", .0.why())]
    Tune(ConfigError),
    /// The calibration does not give the paper filter's model.
    #[error("{0}")]
    Paper(ConfigError),
}

/// Calibrates the array's noise model on the samples `from..to` of `rec` (its longest stretch
/// there with no gap and every gyro present), the sensor's bandwidth given or estimated, the
/// adaptive filters tuned to rest at `rest_bandwidth_hz`.
pub fn calibrate(
    rec: &Recording,
    (from, to): (usize, usize),
    sensor_bandwidth_hz: Option<f64>,
    rest_bandwidth_hz: f64,
) -> Result<Calibrated, CalibrateError> {
    let part: Vec<&[f64]> = rec.channels.iter().map(|c| &c[from..to]).collect();
    let breaks: Vec<usize> =
        rec.gaps.iter().filter(|g| g.sample > from && g.sample < to).map(|g| g.sample - from).collect();
    let (a, b) = longest_complete(&part, &breaks);
    let refs: Vec<&[f64]> = part.iter().map(|c| &c[a..b]).collect();
    let cal = Calibration::from_data(&refs, rec.rate_hz, sensor_bandwidth_hz).map_err(CalibrateError::Data)?;
    // Only a bad rest bandwidth is the caller's fault; anything else is about the data.
    let ladder = AdaptiveKalman::new(&cal, rest_bandwidth_hz, true)
        .map_err(|e| match e.field() {
            "bandwidth" | "bandwidth_hz" => CalibrateError::Bandwidth(e),
            _ => CalibrateError::Tune(e),
        })?
        .ladder()
        .clone();
    let paper = KalmanModel::from_calibration(&cal, None, &[]).map_err(CalibrateError::Paper)?;
    Ok(Calibrated { calibration: cal, from: from + a, to: from + b, ladder, paper, rest_bandwidth_hz })
}

impl Calibrated {
    /// The calibration as the model a [`Denoise`] job takes, its gyros named `names`.
    pub fn into_model(self, names: &[String]) -> Model {
        Model::Calibration(self.calibration, names.to_vec())
    }

    /// The model file (`gyroarray.model/1`) of this calibration, the gyros named `names`, its
    /// origin said in `note`.
    pub fn to_json(&self, names: &[String], note: &str) -> Result<String, crate::IoError> {
        self.to_json_mapped(names, note, &[])
    }

    /// [`Calibrated::to_json`] of a recording read with the rotated sensors' `map`, which the
    /// file keeps.
    pub fn to_json_mapped(
        &self,
        names: &[String],
        note: &str,
        map: &[crate::AxisMap],
    ) -> Result<String, crate::IoError> {
        crate::calibration_to_json_mapped(
            &self.calibration,
            names,
            note,
            &self.ladder,
            self.rest_bandwidth_hz,
            (DEFAULT_BANDWIDTH_HZ, &self.paper),
            map,
        )
    }
}

/// What an Allan analysis of a recording is asked for: the deviation, its taus and their
/// limit, the intervals' confidence level.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct AllanJob {
    /// The tau grid.
    pub taus: Taus,
    /// The deviation.
    pub deviation: Deviation,
    /// The largest tau.
    pub tau_max: TauMax,
    /// The confidence level of the intervals.
    pub ci_level: f64,
}

/// Why an Allan analysis failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AllanJobError {
    /// The plan refused the arguments (taus, level) for this length and rate.
    #[error(transparent)]
    Plan(ConfigError),
    /// A column could not be analysed.
    #[error("column {column}: {source}")]
    Column {
        /// The column, 0-based.
        column: usize,
        /// Why.
        source: AllanError,
    },
}

impl AllanJob {
    /// The job for these taus and deviation, up to Stable32's usable limit, one-sigma
    /// intervals.
    pub fn new(taus: Taus, deviation: Deviation) -> Self {
        Self { taus, deviation, tau_max: TauMax::Usable, ci_level: ONE_SIGMA }
    }

    /// Each channel's curve at `rate_hz`. The stretches between `breaks` and between
    /// missing samples (NaN, looked for when `may_miss`) are pooled, as Stable32 treats gaps;
    /// a channel with neither goes through one planned pass, every channel in parallel.
    pub fn run(
        &self,
        channels: Vec<Vec<f64>>,
        breaks: &[usize],
        rate_hz: f64,
        may_miss: bool,
    ) -> Result<Vec<Curve>, AllanJobError> {
        let planned = |len: usize| {
            AllanPlan::new(len, rate_hz, &self.taus, self.deviation, self.tau_max)
                .and_then(|p| p.with_ci_level(self.ci_level))
                .map_err(AllanJobError::Plan)
        };
        let gapped = !breaks.is_empty() || may_miss && channels.iter().flatten().any(|v| v.is_nan());
        if !gapped {
            let len = channels.first().map_or(0, Vec::len);
            return planned(len)?
                .compute_many_owned(channels)
                .map_err(|(column, source)| AllanJobError::Column { column, source });
        }
        let mut curves = Vec::with_capacity(channels.len());
        for (column, y) in channels.iter().enumerate() {
            let pieces = crate::stretches(y, breaks);
            let total: usize = pieces.iter().map(|p| p.len()).sum();
            curves.push(
                planned(total)?.compute_pieces(&pieces).map_err(|source| AllanJobError::Column { column, source })?,
            );
        }
        Ok(curves)
    }

    /// [`AllanJob::run`], and where each channel moves ([`gyroarray::metrics::find_motion`],
    /// the same answer): the scan's pass over the samples first, then its judgement (medians
    /// over the windows, the wandering level) beside the analysis, which meanwhile integrates
    /// the samples in place.
    pub fn run_judged(
        &self,
        channels: Vec<Vec<f64>>,
        breaks: &[usize],
        rate_hz: f64,
        may_miss: bool,
    ) -> Result<(Vec<Curve>, Vec<Option<Motion>>), AllanJobError> {
        let scans: Vec<Option<MotionScan>> = channels.par_iter().map(|c| MotionScan::of(c, rate_hz)).collect();
        let (curves, motion) = rayon::join(
            || self.run(channels, breaks, rate_hz, may_miss),
            || scans.into_par_iter().map(|s| s.and_then(MotionScan::finish)).collect(),
        );
        Ok((curves?, motion))
    }
}
