//! `gyroarray denoise`: fuse and filter an array recording into one rate.

use crate::output::{Output, progress};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::ConfigError;
use gyroarray::filter::{
    Average, CenteredMean, Denoiser, Filter, FilterError, FilterSpec, SampleError, Smoother, Tuning, WaveletSmoother,
    cutoff_hz, hold_first,
};
use gyroarray::fusion::Weights;
use gyroarray::wavelet::{Mode, Rule, Thresholding, Wavelet};
use gyroarray_io::{Break, longest_complete, spans};
use gyroarray_io::{Model, Recording, load_model, write_f64};
use std::io::Write;
use std::path::PathBuf;

#[derive(ClapArgs)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
The Kalman filters are adaptive by default: low noise at rest (0.5 Hz, or --bandwidth), open
in motion, the sensor's own low-pass undone (its bandwidth from the calibration). They are
tuned from a calibration (--model from `gyroarray calibrate` on a recording at rest), or
without --model from the recording itself, which must then be at rest. --motion rw|ca|cj
gives the textbook filter of that motion model instead, and kalman-like --motion rw --sensor
off the paper's (its rate random walk from --q-omega, or for a 2 Hz bandwidth). The moving
average and the wavelet denoiser filter the array's weighted average (optimal weights from
the noise model, or --weights equal), or each column with --each. The output is `time_s,rate`
in deg/s (with --each, `time_s` and the input's column names), full precision, or raw f64
with --output-format f64.

Examples:
  gyroarray simulate --preset paper -o static.csv
  gyroarray simulate --preset paper --seed 2 --profile sine:20:0.1 -o moving.csv
  gyroarray calibrate static.csv -o model.json
  gyroarray denoise moving.csv --method kalman --model model.json -o fused.csv
  gyroarray denoise static.csv --method sage-husa -o fused.csv
  gyroarray denoise moving.csv --method kalman --model model.json --motion cj --bandwidth 5
  gyroarray denoise static.csv --method average --columns gyro_1,gyro_2
  gyroarray denoise static.csv --method moving-average --window 15 --centered
  gyroarray denoise static.csv --method wavelet --wavelet sym8 --threshold sure --transform swt
  gyroarray denoise static.csv --method wavelet --causal-window 256 --causal-delay 32 --each
  gyroarray denoise moving.csv --method kalman --model model.json -o fused.csv --plot fused.svg"
)]
pub struct Args {
    /// Input files (`-` or absent: stdin): CSV, ROS 2 MCAP, ROS 1 bag, PX4 ULog, or raw with
    /// --input-format f64|f32|i16. Several files (one per IMU, say) are aligned by time
    /// stamp on the first.
    #[arg(default_value = "-", num_args = 1..)]
    pub(crate) files: Vec<PathBuf>,
    /// Filter: average, kalman (the adaptive array Kalman filter), sage-husa (the same with
    /// the improved Sage-Husa noise estimate), moving-average, wavelet; kalman-paper and
    /// sage-husa-paper are the paper's exact forms (--motion rw --sensor off, and the paper's R
    /// update).
    #[arg(long, default_value = "sage-husa",
          value_parser = ["average", "kalman", "sage-husa", "moving-average", "wavelet", "kalman-paper", "sage-husa-paper"])]
    pub(crate) method: String,
    #[command(flatten)]
    pub(crate) input: crate::input::CsvArgs,
    #[command(flatten)]
    pub(crate) raw: crate::input::RawArgs,
    /// The noise model: a calibration from `gyroarray calibrate` (gyroarray.model/1), or the
    /// paper filter's explicit matrices {"dt":DT,"q":[[..]],"r":[[..]],"x0":[..],"p0":[[..]]}
    /// (state [b_1..b_N, w], deg/s: exactly that model). For average, moving-average and
    /// wavelet, its R gives the weights.
    #[arg(long, value_name = "FILE.json")]
    pub(crate) model: Option<PathBuf>,
    /// Kalman and Sage-Husa: the true rate's motion model: adaptive (the default), rw (random
    /// walk, the paper's, and the default of the -paper forms), ca (constant acceleration),
    /// cj (constant jerk).
    #[arg(long, value_parser = ["adaptive", "rw", "ca", "cj"])]
    pub(crate) motion: Option<String>,
    /// Kalman and Sage-Husa: the sensor's low-pass as a state: auto (when its bandwidth is
    /// known: the default), on, off (the default of the -paper forms).
    #[arg(long, value_parser = ["auto", "on", "off"])]
    pub(crate) sensor: Option<String>,
    /// The bandwidth, Hz: of the Kalman filters with a fixed motion model (default 2), the
    /// adaptive ones at rest (default 0.5).
    #[arg(long, value_name = "HZ")]
    pub(crate) bandwidth: Option<f64>,
    /// Sage-Husa forgetting factor b, in (0, 1).
    #[arg(long, default_value_t = gyroarray::filter::DEFAULT_FORGETTING, value_name = "B")]
    forgetting: f64,
    /// Sage-Husa: adapt R only (r) or R and Q (rq).
    #[arg(long, default_value = "r", value_parser = ["r", "rq"])]
    adapt: String,
    /// Sage-Husa: the form of the R estimate: differential (the default), residual, paper (the
    /// default of sage-husa-paper), biased.
    #[arg(long, value_parser = ["differential", "residual", "paper", "biased"])]
    r_update: Option<String>,
    /// The paper's filter (--motion rw --sensor off): PSD of the true rate's random walk,
    /// (deg/s)^2/s. Default: the value that gives the rate estimate a 2 Hz bandwidth.
    #[arg(long, value_name = "Q")]
    q_omega: Option<f64>,
    /// Weights of the array average: optimal (from R, correlations included) or equal.
    #[arg(long, default_value = "optimal", value_parser = ["optimal", "equal"])]
    pub(crate) weights: String,
    /// Kalman: the Rauch-Tung-Striebel smoother instead of the filter (offline and
    /// non-causal: each output uses the samples after it too; no lag, lower noise). Keeps
    /// (N+1)(N+4)/2 values per sample in memory (160 bytes for 4 gyros).
    #[arg(long)]
    pub(crate) smooth: bool,
    /// Moving average and wavelet: filter each column on its own instead of the average.
    #[arg(long)]
    pub(crate) each: bool,
    /// Moving average: window, samples.
    #[arg(long, value_name = "M")]
    pub(crate) window: Option<usize>,
    /// Moving average: centred (offline, no delay) instead of causal (delay (M-1)/2).
    #[arg(long)]
    pub(crate) centered: bool,
    /// Wavelet: haar, db1..db20, sym2..sym20, coif1..coif17.
    #[arg(long, default_value = "db4", value_name = "NAME")]
    wavelet: String,
    /// Wavelet: decomposition level (default: the deepest, floor(log2(n / (taps - 1)))).
    #[arg(long, value_name = "L")]
    level: Option<usize>,
    /// Wavelet: extension mode (zero, constant, symmetric, reflect, periodic, smooth,
    /// antisymmetric, antireflect, periodization).
    #[arg(long, default_value = "symmetric", value_name = "MODE")]
    mode: String,
    /// Wavelet: threshold rule: universal, sure, heursure, minimax, bayes.
    #[arg(long, default_value = "universal", value_name = "RULE")]
    threshold: String,
    /// Wavelet: soft, hard or garrote.
    #[arg(long, default_value = "soft", value_name = "KIND")]
    thresholding: String,
    /// Wavelet: dwt (decimated) or swt (stationary, translation invariant).
    #[arg(long, default_value = "dwt", value_parser = ["dwt", "swt"])]
    transform: String,
    /// Wavelet: noise sigma from the finest details (finest) or per level (per-level).
    #[arg(long, default_value = "finest", value_parser = ["finest", "per-level"])]
    noise: String,
    /// Wavelet (dwt): cycle spinning, the average over this many circular shifts.
    #[arg(long, default_value_t = 1, value_name = "S")]
    shifts: usize,
    /// Wavelet: denoise in real time over a sliding window of W samples. The first W - 1
    /// rows are not denoised: until the window is full each output is the (fused) input D
    /// samples back, the first sample for the first D rows.
    #[arg(long, value_name = "W")]
    pub(crate) causal_window: Option<usize>,
    /// Wavelet with --causal-window: output delay D, samples (0 <= D < W).
    #[arg(long, default_value_t = 0, value_name = "D")]
    causal_delay: usize,
    /// Output format: csv (time_s and the rates) or f64 (raw little-endian rates, interleaved).
    #[arg(long, default_value = "csv", value_parser = ["csv", "f64"])]
    output_format: String,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    pub(crate) output: Option<PathBuf>,
    /// Also write an SVG of the input and the filtered rate over time (each series drawn as
    /// its envelope of 2,000 points, so hours of data stay a small file with every spike).
    #[arg(long, value_name = "FILE.svg")]
    pub(crate) plot: Option<PathBuf>,
}

/// A bad flag value (exit 2), named as the user typed it.
pub(crate) fn flag(name: &str, e: impl std::fmt::Display) -> Failure {
    Failure::input(anyhow!("--{name}: {e}"))
}

/// A filter's parameter error (exit 2): a parameter of `spec` by its flag (the spec's keys are
/// the flags' names), data too short as the data's fault, anything else as it is.
pub(crate) fn spec_error(spec: &FilterSpec, e: ConfigError) -> Failure {
    match &e {
        ConfigError::TooShort { why, .. } => Failure::input(anyhow!("the data: {why}")),
        e if spec.has_parameter(e.field()) => flag(&e.field().replace('_', "-"), e.why()),
        _ => Failure::input(e),
    }
}

/// The filter the flags name, every flag the method takes set (their values checked here where
/// the message names the flag; ranges are checked when the filter is built).
pub(crate) fn spec(args: &Args) -> Result<FilterSpec, Failure> {
    let mut spec = FilterSpec::named(&args.method).ok_or_else(|| flag("method", &args.method))?;
    if args.method == "wavelet" {
        // Names checked first, for messages that name the flag.
        Wavelet::new(&args.wavelet).map_err(|e| flag("wavelet", e.why()))?;
        let mode: Mode = args.mode.parse().map_err(|e: ConfigError| flag("mode", e.why()))?;
        let rule: Rule = args.threshold.parse().map_err(|e: ConfigError| flag("threshold", e.why()))?;
        let thresholding: Thresholding =
            args.thresholding.parse().map_err(|e: ConfigError| flag("thresholding", e.why()))?;
        let none = |v: Option<usize>| v.map_or("none".to_string(), |v| v.to_string());
        for (k, v) in [
            ("wavelet", args.wavelet.clone()),
            ("mode", mode.name().into()),
            ("level", none(args.level)),
            ("threshold", rule.name().into()),
            ("thresholding", thresholding.name().into()),
            ("noise", args.noise.clone()),
            ("transform", args.transform.clone()),
            ("shifts", args.shifts.to_string()),
            ("causal-window", none(args.causal_window)),
            ("causal-delay", args.causal_delay.to_string()),
        ] {
            spec.set(k, &v).map_err(|e| flag(k, e.why()))?;
        }
    }
    let none = |v: Option<usize>| v.map_or("none".to_string(), |v| v.to_string());
    for (k, v) in [
        ("weights", Some(args.weights.clone())),
        ("smooth", Some(args.smooth.to_string())),
        ("forgetting", Some(args.forgetting.to_string())),
        ("adapt", Some(args.adapt.clone())),
        ("r-update", args.r_update.clone()),
        ("window", Some(none(args.window))),
        ("centered", Some(args.centered.to_string())),
        ("motion", args.motion.clone()),
        ("sensor", args.sensor.clone()),
    ] {
        if let Some(v) = v
            && spec.has_parameter(k)
        {
            spec.set(k, &v).map_err(|e| flag(k, e.why()))?;
        }
    }
    Ok(spec)
}

/// A tuning from a model file (either kind), checked against the data: its gyros (`names`),
/// its rate.
pub(crate) fn from_model(
    model: Model,
    path: &std::path::Path,
    src: &str,
    names: &[String],
    rate: Option<f64>,
) -> Result<Tuning, Failure> {
    if model.gyros() != names.len() {
        return Err(Failure::input(anyhow!(
            "--model {} is for {} gyro{}, {src} has {} gyro column{} ({})",
            path.display(),
            model.gyros(),
            if model.gyros() == 1 { "" } else { "s" },
            names.len(),
            if names.len() == 1 { "" } else { "s" },
            names.join(", ")
        )));
    }
    Ok(match model {
        Model::Matrices(m) => Tuning::from_model(m),
        Model::Calibration(cal, _) => {
            if let Some(r) = rate
                && (cal.rate_hz / r - 1.0).abs() > 0.01
            {
                return Err(Failure::input(anyhow!(
                    "--model {}: calibrated at {} Hz, {src} is at {r} Hz",
                    path.display(),
                    cal.rate_hz
                )));
            }
            Tuning::from_calibration(cal).map_err(Failure::input)?
        }
    })
}

/// What `spec` is tuned to on this recording: its noise model when the method needs one (from
/// --model, or calibrated on the longest stretch of the recording with every gyro present);
/// --q-omega and --bandwidth applied.
fn tuning(args: &Args, rec: &Recording, breaks: &[usize], spec: &FilterSpec) -> Result<Tuning, Failure> {
    let n = rec.channels.len();
    let src = rec.source.display().to_string();
    let mut t = if !spec.needs_model(n) {
        Tuning::new(n).map_err(|e| flag("columns", e))?
    } else if let Some(p) = &args.model {
        from_model(load_model(p)?, p, &src, &rec.names, Some(rec.rate_hz))?
    } else {
        let (from, to) = longest_complete(&rec.channels, breaks);
        let refs: Vec<&[f64]> = rec.channels.iter().map(|c| &c[from..to]).collect();
        Tuning::from_data(&refs, rec.rate_hz).map_err(|e| {
            Failure::input(anyhow!(
                "{src}: cannot tune the filter from the data: {e}; run `gyroarray calibrate` on a recording at rest and give its model with --model"
            ))
        })?
    };
    t = t.with_rate(rec.rate_hz).map_err(Failure::input)?;
    if let Some(q) = args.q_omega {
        t = t.with_q_omega(q).map_err(|e| flag("q-omega", e.why()))?;
    }
    if let Some(b) = args.bandwidth {
        t = t.with_bandwidth(b).map_err(|e| flag("bandwidth", e.why()))?;
    }
    Ok(t)
}

/// `run(stretch)` on each stretch of the array samples between `breaks` (the samples after
/// gaps, with --gaps split), one slice per gyro, the outputs joined; a refused sample is named
/// by its 1-based number in the whole input.
fn over_spans(
    cols: &[&[f64]],
    breaks: &[usize],
    source: &str,
    mut run: impl FnMut(&[&[f64]], &mut [f64]) -> Result<(), SampleError>,
) -> Result<Vec<f64>, Failure> {
    let len = cols.first().map_or(0, |c| c.len());
    let mut out = vec![0.0; len];
    for (from, to) in spans(len, breaks) {
        let part: Vec<&[f64]> = cols.iter().map(|c| &c[from..to]).collect();
        run(&part, &mut out[from..to])
            .map_err(|e| Failure::input(anyhow!("{source}: sample {}: {}", from + e.index + 1, e.source)))?;
    }
    Ok(out)
}

/// Samples a streaming filter takes between two steps of the progress bar.
const PROGRESS_STEP: usize = 1 << 16;

/// Runs a streaming filter over the array samples, one slice per gyro, starting it again
/// (`reset`) at each of `breaks`.
fn stream(
    f: &mut dyn Denoiser,
    cols: &[&[f64]],
    breaks: &[usize],
    source: &str,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<f64>, Failure> {
    let starts: Vec<usize> = spans(cols.first().map_or(0, |c| c.len()), breaks).iter().map(|s| s.0).collect();
    let mut span = 0;
    let out = over_spans(cols, breaks, source, |part, out| {
        // The notices of the span before (the filter is reset for each span).
        if span > 0 {
            say_notices(f, source, starts[span - 1]);
        }
        span += 1;
        f.reset();
        let len = out.len();
        for from in (0..len).step_by(PROGRESS_STEP) {
            let to = (from + PROGRESS_STEP).min(len);
            let piece: Vec<&[f64]> = part.iter().map(|c| &c[from..to]).collect();
            f.process_into(&piece, &mut out[from..to]).map_err(|e| SampleError::new(from + e.index, e.source))?;
            if to - from == PROGRESS_STEP {
                bar.inc(PROGRESS_STEP as u64);
            }
        }
        Ok(())
    })?;
    if span > 0 {
        say_notices(f, source, starts[span - 1]);
    }
    Ok(out)
}

/// What a filter noticed (a sensor model the samples contradict), on stderr, its sample
/// counted from the start of the recording (`offset` the span's first sample).
fn say_notices(f: &dyn Denoiser, source: &str, offset: usize) {
    for n in f.notices() {
        eprintln!("gyroarray: warning: {source}: from sample {}: {}", offset as u64 + n.sample + 1, n.text);
    }
}

/// The flags of the array filters that only some methods take (shared with `stream`).
pub(crate) fn check_each(args: &Args) -> Result<(), Failure> {
    if args.each && !matches!(args.method.as_str(), "moving-average" | "wavelet") {
        return Err(flag("each", "filters each column with --method moving-average or wavelet only"));
    }
    Ok(())
}

/// The array's weighted average, a gyro missing (NaN) left out; a sample with every gyro
/// missing takes the last average (the first, at the start).
fn fused(w: &Weights, cols: &[&[f64]], source: &str) -> Result<Vec<f64>, Failure> {
    let mut y = stream(&mut Average::new(w.clone()), cols, &[], source, &indicatif::ProgressBar::hidden())?;
    hold_first(&mut y).ok_or_else(|| Failure::input(anyhow!("{source}: every sample is missing (NaN)")))?;
    Ok(y)
}

/// An offline smoother of one fused series (the average, or a column), each stretch between
/// `breaks` on its own (--gaps split); what it did is reported for the first.
fn offline(
    args: &Args,
    spec: &FilterSpec,
    x: Vec<f64>,
    breaks: &[usize],
    rate: f64,
    verbose: bool,
) -> Result<Vec<f64>, Failure> {
    let tuning = Tuning::new(1).and_then(|t| t.with_rate(rate)).map_err(Failure::input)?;
    let mut y = vec![0.0; x.len()];
    for (i, (from, to)) in spans(x.len(), breaks).into_iter().enumerate() {
        if spec.method() == "moving-average" {
            window(args, to - from)?;
        }
        let Filter::Offline(mut f) = spec.build(&tuning).map_err(|e| spec_error(spec, e))? else {
            unreachable!("an offline spec builds a smoother");
        };
        f.process_into(&[&x[from..to]], &mut y[from..to]).map_err(|e| match e.source {
            FilterError::Unfit(c) => spec_error(spec, c),
            other => Failure::input(anyhow!("the data: {other}")),
        })?;
        if verbose && i == 0 {
            report_offline(spec, f.as_ref(), rate);
        }
    }
    Ok(y)
}

/// Says on stderr what an offline smoother did.
fn report_offline(spec: &FilterSpec, f: &dyn Smoother, rate: f64) {
    if let Some(m) = f.as_any().downcast_ref::<CenteredMean>() {
        let m = m.window();
        eprintln!("moving average of {m} samples, centred (offline, no delay): -3 dB at {:.4} Hz", cutoff_hz(rate, m));
    } else if let (Some(d), Some(Ok(cfg))) =
        (f.as_any().downcast_ref::<WaveletSmoother>().and_then(WaveletSmoother::last), spec.wavelet_config())
    {
        let t: Vec<String> = d.thresholds().iter().map(|t| format!("{t:.4}")).collect();
        eprintln!(
            "wavelet {} {} level {} ({:?}, {:?}, {:?}, offline): thresholds finest first [{}] deg/s",
            cfg.wavelet.name(),
            cfg.mode,
            d.level(),
            cfg.transform,
            cfg.rule,
            cfg.thresholding,
            t.join(", ")
        );
    }
}

fn window(args: &Args, len: usize) -> Result<usize, Failure> {
    let m = args.window.ok_or_else(|| Failure::input(anyhow!("--method moving-average needs --window M (samples)")))?;
    if m == 0 {
        return Err(flag("window", "the window must hold at least 1 sample"));
    }
    if m > len {
        return Err(flag("window", format!("a window of {m} samples is longer than the data ({len} samples)")));
    }
    Ok(m)
}

/// The causal filter `spec` names, for `tuning`'s array: the window flags checked against the
/// data's length `len` (when known), what it is reported on stderr when `verbose`.
pub(crate) fn causal(
    args: &Args,
    spec: &FilterSpec,
    tuning: &Tuning,
    len: Option<usize>,
    verbose: bool,
) -> Result<Box<dyn Denoiser>, Failure> {
    if spec.method() == "moving-average" {
        window(args, len.unwrap_or(usize::MAX))?;
    }
    if let (Some(win), Some(len)) = (args.causal_window.filter(|_| spec.method() == "wavelet"), len)
        && win > len
    {
        return Err(flag(
            "causal-window",
            format!("a window of {win} samples is longer than the data ({len} samples)"),
        ));
    }
    let Filter::Causal(f) = spec.build(tuning).map_err(|e| spec_error(spec, e))? else {
        unreachable!("a causal spec builds a streaming filter");
    };
    if verbose && let Some(rate) = tuning.rate_hz() {
        if let Some(m) = args.window.filter(|_| spec.method() == "moving-average") {
            eprintln!(
                "moving average of {m} samples, causal: delay {} samples ({:.4} s), -3 dB at {:.4} Hz",
                f.group_delay(),
                f.group_delay() / rate,
                cutoff_hz(rate, m)
            );
        } else if let Some(Ok(cfg)) = spec.wavelet_config() {
            eprintln!(
                "wavelet {} {} over a sliding window of {} samples, causal: delay {} samples ({:.4} s)",
                cfg.wavelet.name(),
                cfg.mode,
                args.causal_window.unwrap_or(0),
                args.causal_delay,
                args.causal_delay as f64 / rate
            );
        }
    }
    Ok(f)
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let mut rec = crate::input::read_inputs(&args.files, &args.input, &args.raw, true)?;
    let gaps = crate::input::apply_gaps(&mut rec, &args.input)?;
    let breaks: Vec<usize> = gaps.iter().map(|g| g.sample).collect();
    let src = rec.source.display().to_string();
    if !args.each {
        crate::input::one_axis(&rec.names, &src, "denoise")?;
    }
    let cols: Vec<&[f64]> = rec.channels.iter().map(Vec::as_slice).collect();
    let len = cols[0].len();
    let rate = rec.rate_hz;
    let verbose = !global.quiet;
    check_each(&args)?;
    if args.smooth && !args.method.starts_with("kalman") {
        return Err(flag("smooth", "the RTS smoother is for --method kalman or kalman-paper"));
    }
    if args.method != "moving-average" && (args.window.is_some() || args.centered) {
        return Err(flag("window", "--window and --centered are for --method moving-average"));
    }
    let spec = spec(&args)?;
    let bar = progress(len as u64 * if args.each { cols.len() as u64 } else { 1 }, "samples", global.quiet);
    let (names, outs): (Vec<String>, Vec<Vec<f64>>) = if args.each {
        // Each column on its own, through a one-gyro filter.
        let one = Tuning::new(1).and_then(|t| t.with_rate(rate)).map_err(Failure::input)?;
        let mut outs = Vec::with_capacity(cols.len());
        for c in &cols {
            outs.push(if spec.causal() {
                let mut f = causal(&args, &spec, &one, Some(len), verbose)?;
                stream(f.as_mut(), &[c], &breaks, &src, &bar)?
            } else {
                let x = fused(&Weights::equal(1).map_err(|e| flag("each", e))?, &[c], &src)?;
                offline(&args, &spec, x, &breaks, rate, verbose && outs.is_empty())?
            });
        }
        (rec.names.clone(), outs)
    } else {
        let tuning = tuning(&args, &rec, &breaks, &spec)?;
        let y = match spec.weights() {
            // The smoothers of one signal: the array fused first, then smoothed.
            Some(w) if !spec.causal() => {
                let w = tuning.weights(w).map_err(|e| spec_error(&spec, e))?;
                offline(&args, &spec, fused(&w, &cols, &src)?, &breaks, rate, verbose)?
            }
            _ if !spec.causal() => {
                let Filter::Offline(mut f) = spec.build(&tuning).map_err(|e| spec_error(&spec, e))? else {
                    unreachable!("an offline spec builds a smoother");
                };
                if verbose {
                    eprintln!("Kalman RTS smoother (offline, non-causal: each output also uses the samples after it)");
                }
                over_spans(&cols, &breaks, &src, |part, out| {
                    f.process_observed(part, out, &mut |_| bar.inc(PROGRESS_STEP as u64))
                })?
            }
            _ => {
                let mut f = causal(&args, &spec, &tuning, Some(len), verbose)?;
                stream(f.as_mut(), &cols, &breaks, &src, &bar)?
            }
        };
        (vec!["rate".into()], vec![y])
    };
    bar.finish_and_clear();
    let plot = args.plot.as_ref().map(|p| plot(&args, &rec, &outs, &names).map(|svg| (p, svg))).transpose()?;
    write(&args, &outs, &names, rec.rate_hz, rec.times.as_deref(), rec.origin_s, &gaps, global)?;
    if let Some((path, svg)) = plot {
        let mut out = Output::open(Some(path))?;
        out.write_all(svg.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
        out.finish()?;
    }
    Ok(())
}

/// --plot: the filtered rate (or each column's) and the input over time: up to four input
/// columns, else their mean.
fn plot(args: &Args, rec: &gyroarray_io::Recording, outs: &[Vec<f64>], names: &[String]) -> Result<String, Failure> {
    use crate::plot::{Line, envelope, xy_svg};
    const BUCKETS: usize = 2000;
    let len = outs[0].len();
    let t: Vec<f64> = match rec.times.as_deref().filter(|t| t.len() == len) {
        Some(t) => t.to_vec(),
        None => (0..len).map(|k| k as f64 / rec.rate_hz).collect(),
    };
    let filtered: Vec<String> = if args.each {
        names.iter().map(|n| format!("{n}, {}", args.method)).collect()
    } else {
        vec![format!("{} output", args.method)]
    };
    // The input first, light, under the output.
    let mut lines: Vec<Line<'_>> = Vec::new();
    let mean_name = format!("input: mean of {} columns", rec.channels.len());
    let mean: Vec<f64>;
    if rec.channels.len() <= 4 {
        for (c, y) in rec.channels.iter().enumerate() {
            lines.push(Line { name: &rec.names[c], points: envelope(&t, y, BUCKETS), joined: true, faint: true });
        }
    } else {
        let n = rec.channels.len() as f64;
        mean = (0..len).map(|k| rec.channels.iter().map(|c| c[k]).sum::<f64>() / n).collect();
        lines.push(Line { name: &mean_name, points: envelope(&t, &mean, BUCKETS), joined: true, faint: true });
    }
    for (y, name) in outs.iter().zip(&filtered) {
        lines.push(Line { name, points: envelope(&t, y, BUCKETS), joined: true, faint: false });
    }
    let title = format!("{}: {} (input and output)", rec.source.display(), args.method);
    xy_svg(&lines, &title, "time, s", "rate, deg/s", false).map_err(|e| Failure::input(anyhow!("--plot: {e}")))
}

/// Writes the outputs at the input's time stamps when it has them (`times` s since the first,
/// `origin` the first: the stamps as the input has them, not rebased), else at k / rate,
/// counting the samples missing in the `gaps` before sample k (--gaps split).
#[allow(clippy::too_many_arguments)]
fn write(
    args: &Args,
    outs: &[Vec<f64>],
    names: &[String],
    rate: f64,
    times: Option<&[f64]>,
    origin: Option<f64>,
    gaps: &[Break],
    global: &Global,
) -> Result<(), Failure> {
    let origin = origin.filter(|_| times.is_some()).unwrap_or(0.0);
    let times = times.filter(|t| t.len() == outs[0].len());
    let len = outs[0].len();
    let mut out = Output::open(args.output.as_deref())?;
    let bar = progress(len as u64, "rows", global.quiet);
    let mut buf = Vec::with_capacity(1 << 20);
    let raw = args.output_format == "f64";
    if !raw {
        buf.extend_from_slice(b"time_s");
        for n in names {
            buf.push(b',');
            buf.extend_from_slice(n.as_bytes());
        }
        buf.push(b'\n');
    }
    let dt = 1.0 / rate;
    let (mut skipped, mut next_gap) = (0usize, 0usize);
    for k in 0..len {
        while next_gap < gaps.len() && gaps[next_gap].sample == k {
            skipped += gaps[next_gap].missing;
            next_gap += 1;
        }
        if raw {
            for o in outs {
                buf.extend_from_slice(&o[k].to_le_bytes());
            }
        } else {
            write_f64(&mut buf, times.map_or((k + skipped) as f64 * dt, |t| origin + t[k]));
            for o in outs {
                buf.push(b',');
                write_f64(&mut buf, o[k]);
            }
            buf.push(b'\n');
        }
        if buf.len() > (1 << 20) - 64 * (outs.len() + 1) {
            out.write_all(&buf).map_err(|e| Failure::write(&out.name(), e))?;
            buf.clear();
            bar.set_position(k as u64);
        }
    }
    out.write_all(&buf).map_err(|e| Failure::write(&out.name(), e))?;
    bar.finish_and_clear();
    out.finish()
}
