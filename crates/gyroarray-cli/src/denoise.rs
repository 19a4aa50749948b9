//! `gyroarray denoise`: fuse and filter an array recording into one rate.

use crate::output::{Output, progress};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::ConfigError;
use gyroarray::filter::FilterSpec;
use gyroarray::filter::params::Scope;
use gyroarray::wavelet::{Mode, Rule, Thresholding, Wavelet};
use gyroarray_io::pipeline::{self, Denoise, Event, JobError};
use gyroarray_io::{Break, RateTable, load_model};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(ClapArgs)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
The Kalman filters are adaptive by default: low noise at rest (0.5 Hz, or --bandwidth), open
in motion, the sensor's own low-pass undone (its bandwidth from the calibration). They are
tuned from a calibration (--model from `gyroarray calibrate` on a recording at rest), or
without --model from the recording itself: at rest, or, for an array, in motion (from the
differences between its gyros; one gyro's must be at rest). --motion rw|ca|cj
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
    #[arg(long, default_value = "sage-husa", value_parser = gyroarray::filter::METHODS)]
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
    /// The filters' parameters and how they are tuned: one flag per row of the engine's
    /// table (`gyroarray::filter::params`).
    #[command(flatten)]
    pub(crate) params: crate::params::FilterArgs,
    /// Output format: csv (time_s and the rates) or f64 (raw little-endian rates, interleaved).
    #[arg(long, default_value = "csv", value_parser = ["csv", "f64"])]
    output_format: String,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    pub(crate) output: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) stretch: crate::input::StretchArgs,
    /// Also write an SVG of the input and the filtered rate over time (each series drawn as
    /// its envelope of 2,000 points, so hours of data stay a small file with every spike).
    #[arg(long, value_name = "FILE.svg")]
    pub(crate) plot: Option<PathBuf>,
    /// Also write the gyros the fault screen found wrong (stuck, dead, saturated, spikes, a
    /// bias jump, much noisier, dropped out; each with its column, from and to, s) as JSON.
    /// Each is also said on stderr.
    #[arg(long, value_name = "FILE.json")]
    pub(crate) faults: Option<PathBuf>,
    /// Keep every gyro in the fusion: no fault screen (a faulty gyro then spoils the output).
    #[arg(long)]
    pub(crate) no_screen: bool,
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
    let p = &args.params;
    // The wavelet's names checked first, for messages that name the flag; set by their
    // canonical names.
    let mut canonical: Vec<(&str, String)> = Vec::new();
    if args.method == "wavelet" {
        Wavelet::new(p.get("wavelet").unwrap_or_default()).map_err(|e| flag("wavelet", e.why()))?;
        let text = |k| p.get(k).unwrap_or_default();
        let mode: Mode = text("mode").parse().map_err(|e: ConfigError| flag("mode", e.why()))?;
        let rule: Rule = text("threshold").parse().map_err(|e: ConfigError| flag("threshold", e.why()))?;
        let thresholding: Thresholding =
            text("thresholding").parse().map_err(|e: ConfigError| flag("thresholding", e.why()))?;
        canonical = vec![
            ("mode", mode.name().into()),
            ("threshold", rule.name().into()),
            ("thresholding", thresholding.name().into()),
        ];
    }
    for (param, value) in p.values() {
        let value = canonical.iter().find(|(k, _)| *k == param.key).map(|(_, v)| v.as_str()).or(value);
        if let Some(v) = value
            && param.scope == Scope::Spec
            && spec.has_parameter(param.key)
        {
            spec.set(param.key, v).map_err(|e| flag(&param.key.replace('_', "-"), e.why()))?;
        }
    }
    Ok(spec)
}

/// A job's error in this tool's words: a parameter by its flag, the data by its file.
pub(crate) fn job_error(e: JobError, spec: &FilterSpec, src: &str, names: &[String], model: Option<&Path>) -> Failure {
    let model = model.map_or(String::new(), |p| format!(" {}", p.display()));
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    match e {
        JobError::Config(c) => spec_error(spec, c),
        JobError::Each => flag("each", "filters each column with --method moving-average or wavelet only"),
        JobError::ModelGyros { model: m, data: n } => Failure::input(anyhow!(
            "--model{model} is for {m} gyro{}, {src} has {n} gyro column{} ({})",
            plural(m),
            plural(n),
            names.join(", ")
        )),
        JobError::ModelRate { model_hz, data_hz } => {
            Failure::input(anyhow!("--model{model}: calibrated at {model_hz} Hz, {src} is at {data_hz} Hz"))
        }
        JobError::Untunable(e) => Failure::input(anyhow!(
            "{src}: cannot tune the filter from the data: {e}; run `gyroarray calibrate` on a recording at rest and give its model with --model"
        )),
        JobError::Columns(e) => flag("columns", e),
        JobError::QOmega(e) => flag("q-omega", e.why()),
        JobError::Bandwidth(e) => flag("bandwidth", e.why()),
        JobError::WindowZero => flag("window", "the window must hold at least 1 sample"),
        JobError::WindowTooLong { window, len } => {
            flag("window", format!("a window of {window} samples is longer than the data ({len} samples)"))
        }
        JobError::CausalWindowTooLong { window, len } => {
            flag("causal-window", format!("a window of {window} samples is longer than the data ({len} samples)"))
        }
        JobError::Sample { sample, source } => Failure::input(anyhow!("{src}: sample {}: {source}", sample + 1)),
        JobError::AllMissing => Failure::input(anyhow!("{src}: every sample is missing (NaN)")),
        e => Failure::input(e),
    }
}

/// The flags of the array filters that only some methods take (shared with `stream`).
pub(crate) fn check_each(args: &Args) -> Result<(), Failure> {
    match FilterSpec::named(&args.method) {
        Some(spec) => {
            pipeline::check_each(&spec, args.params.flag("each")).map_err(|e| job_error(e, &spec, "", &[], None))
        }
        None => Ok(()),
    }
}

/// --faults: the faults' JSON (`gyroarray.faults/1`) to `path`, whole or not at all.
pub(crate) fn write_faults(path: &Path, json: &serde_json::Value) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(json).map_err(|e| Failure::input(anyhow!("--faults: {e}")))?;
    let mut out = Output::open(Some(path))?;
    out.write_all(text.as_bytes()).and_then(|_| out.write_all(b"\n")).map_err(|e| Failure::write(&out.name(), e))?;
    out.finish()
}

/// This tool asks for the moving average's window (the library would take the window of the
/// bandwidth).
pub(crate) fn need_window(args: &Args) -> Result<(), Failure> {
    if args.method == "moving-average" && args.params.count("window").is_none() {
        return Err(Failure::input(anyhow!("--method moving-average needs --window M (samples)")));
    }
    Ok(())
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let map = crate::input::map_with_model(&args.input, args.model.as_deref())?;
    let mut rec = crate::input::read_inputs_mapped(&args.files, &args.input, &args.raw, true, Some(&map))?;
    let (from, to) = args.stretch.of(&rec)?;
    rec.crop(from, to);
    let src = rec.source.display().to_string();
    if !args.params.flag("each") {
        crate::input::one_axis(&rec.names, &map, &src, "denoise")?;
    }
    let len = rec.len();
    let verbose = !global.quiet;
    check_each(&args)?;
    if args.params.flag("smooth") && !args.method.starts_with("kalman") {
        return Err(flag("smooth", "the RTS smoother is for --method kalman or kalman-paper"));
    }
    if args.method != "moving-average" && (args.params.count("window").is_some() || args.params.flag("centered")) {
        return Err(flag("window", "--window and --centered are for --method moving-average"));
    }
    let spec = spec(&args)?;
    let mut job = Denoise::new(spec.clone());
    job.each = args.params.flag("each");
    job.bandwidth_hz = args.params.number("bandwidth");
    job.q_omega = args.params.number("q_omega");
    job.screen = !args.no_screen;
    if spec.needs_model(rec.channels.len()) && !args.params.flag("each") {
        job.model = args.model.as_deref().map(load_model).transpose()?;
    }
    need_window(&args)?;
    let bar = progress(
        len as u64 * if args.params.flag("each") { rec.channels.len() as u64 } else { 1 },
        "samples",
        global.quiet,
    );
    let mut faults = Vec::new();
    let out = job
        .run(&rec, &mut |e| match e {
            Event::Progress(n) => bar.inc(n),
            Event::Filter(text) if verbose => eprintln!("{text}"),
            Event::Notice { sample, text } => {
                eprintln!("gyroarray: warning: {src}: from sample {}: {text}", sample + 1)
            }
            Event::Fault(f) => {
                bar.suspend(|| eprintln!("gyroarray: warning: {src}: {}", pipeline::fault_text(f, &rec)));
                faults.push(*f);
            }
            _ => {}
        })
        .map_err(|e| job_error(e, &spec, &src, &rec.names, args.model.as_deref()))?;
    bar.finish_and_clear();
    if let Some(path) = &args.faults {
        write_faults(path, &pipeline::faults_json(&faults, &rec))?;
    }
    let plot =
        args.plot.as_ref().map(|p| plot(&args, &rec, &out.outputs, &out.names).map(|svg| (p, svg))).transpose()?;
    write(&args, &out.outputs, &out.names, rec.rate_hz, rec.times.as_deref(), rec.origin, &rec.gaps, from, global)?;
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
    let filtered: Vec<String> = if args.params.flag("each") {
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
/// counting the samples missing in the `gaps` before sample k (--gaps split) and the `first`
/// samples --start left out.
#[allow(clippy::too_many_arguments)]
fn write(
    args: &Args,
    outs: &[Vec<f64>],
    names: &[String],
    rate: f64,
    times: Option<&[f64]>,
    origin: Option<gyroarray_io::TimeOrigin>,
    gaps: &[Break],
    first: usize,
    global: &Global,
) -> Result<(), Failure> {
    let times = times.filter(|t| t.len() == outs[0].len());
    let origin = origin.filter(|_| times.is_some()).unwrap_or(gyroarray_io::TimeOrigin::Seconds(0.0));
    let len = outs[0].len();
    let mut out = Output::open(args.output.as_deref())?;
    let name = out.name();
    let bar = progress(len as u64, "rows", global.quiet);
    if args.output_format != "f64" {
        let table = RateTable { names, series: outs, times, origin, rate_hz: rate, gaps, first };
        table.write_csv(&mut out, |k| bar.set_position(k)).map_err(|e| Failure::write(&name, e))?;
        bar.finish_and_clear();
        return out.finish();
    }
    // Raw: the values' bytes, a block of samples at a time.
    const BLOCK: usize = 1 << 17;
    let mut buf = Vec::with_capacity(8 * BLOCK * outs.len());
    for a in (0..len).step_by(BLOCK) {
        let b = (a + BLOCK).min(len);
        buf.clear();
        if let [o] = outs {
            // One channel: no loop over the channels per sample.
            buf.extend(o[a..b].iter().flat_map(|v| v.to_le_bytes()));
        } else {
            buf.extend((a..b).flat_map(|k| outs.iter().flat_map(move |o| o[k].to_le_bytes())));
        }
        out.write_all(&buf).map_err(|e| Failure::write(&name, e))?;
        bar.set_position(b as u64);
    }
    bar.finish_and_clear();
    out.finish()
}
