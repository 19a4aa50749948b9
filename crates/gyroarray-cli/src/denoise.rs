//! `gyroarray denoise`: fuse and filter an array recording into one rate.

use crate::input::spans;
use crate::output::{Output, progress};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::filter::{
    Adapt, ArrayKalman, Average, CausalWavelet, Denoiser, KalmanModel, MovingAverage, RUpdate, RunningMean, SageHusa,
    hold_first, rts_smooth, run_columns,
};
use gyroarray::fusion::Weights;
use gyroarray::wavelet::{DenoiseConfig, Mode, NoiseLevel, Rule, Thresholding, Transform, Wavelet, WaveletDenoiser};
use gyroarray_io::{Recording, load_kalman_model, write_f64};
use std::io::Write;
use std::path::PathBuf;

#[derive(ClapArgs)]
#[command(after_help = "\
Without --model the filters tune themselves from the data: R and the bias random walk from
the recording's own Allan covariance, the rate's random walk from --q-omega or a 2 Hz
bandwidth. The moving average and the wavelet denoiser filter the array's weighted average
(optimal weights from the same R, or --weights equal), or each column with --each. The output
is `time_s,rate` in deg/s (with --each, `time_s` and the input's column names), full
precision, or raw f64 with --output-format f64.

Examples:
  gyroarray simulate --preset paper -o paper.csv
  gyroarray denoise paper.csv --method sage-husa -o fused.csv
  gyroarray denoise paper.csv --method kalman --model model.json -o fused.csv
  gyroarray denoise paper.csv --method average --columns gyro_1,gyro_2
  gyroarray denoise paper.csv --method moving-average --window 15 --centered
  gyroarray denoise paper.csv --method wavelet --wavelet sym8 --threshold sure --transform swt
  gyroarray denoise paper.csv --method wavelet --causal-window 256 --causal-delay 32 --each")]
pub struct Args {
    /// Input files (`-` or absent: stdin): CSV, ROS 2 MCAP, ROS 1 bag, PX4 ULog, or raw with
    /// --input-format f64|f32|i16. Several files (one per IMU, say) are aligned by time
    /// stamp on the first.
    #[arg(default_value = "-", num_args = 1..)]
    pub(crate) files: Vec<PathBuf>,
    /// Filter: average, kalman (the array Kalman filter), sage-husa, moving-average, wavelet.
    #[arg(long, default_value = "sage-husa",
          value_parser = ["average", "kalman", "sage-husa", "moving-average", "wavelet"])]
    pub(crate) method: String,
    #[command(flatten)]
    pub(crate) input: crate::input::CsvArgs,
    #[command(flatten)]
    pub(crate) raw: crate::input::RawArgs,
    /// Explicit discrete matrices: {"dt":DT,"q":[[..]],"r":[[..]],"x0":[..],"p0":[[..]]},
    /// state order [b_1..b_N, w], deg/s. For sage-husa, the starting matrices; for average,
    /// moving-average and wavelet, R gives the weights.
    #[arg(long, value_name = "FILE.json")]
    pub(crate) model: Option<PathBuf>,
    /// Sage-Husa forgetting factor b, in (0, 1).
    #[arg(long, default_value_t = gyroarray::filter::DEFAULT_FORGETTING, value_name = "B")]
    forgetting: f64,
    /// Sage-Husa: adapt R only (r) or R and Q (rq).
    #[arg(long, default_value = "r", value_parser = ["r", "rq"])]
    adapt: String,
    /// Sage-Husa: the form of the R estimate.
    #[arg(long, default_value = "differential", value_parser = ["differential", "residual", "paper", "biased"])]
    r_update: String,
    /// PSD of the true rate's random walk, (deg/s)^2/s (without --model). Default: the value
    /// that gives the rate estimate a 2 Hz bandwidth.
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
    /// Wavelet: denoise in real time over a sliding window of W samples.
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
}

/// A bad flag value (exit 2), named as the user typed it.
pub(crate) fn flag(name: &str, e: impl std::fmt::Display) -> Failure {
    Failure::input(anyhow!("--{name}: {e}"))
}

fn model(args: &Args, rec: &Recording, breaks: &[usize]) -> Result<KalmanModel, Failure> {
    let src = rec.source.display().to_string();
    let m = match &args.model {
        Some(p) => load_kalman_model(p)?,
        None => {
            // Tuned on the longest stretch with every gyro present (all of it, without gaps).
            let (from, to) = crate::input::longest_complete(&rec.channels, breaks);
            let refs: Vec<&[f64]> = rec.channels.iter().map(|c| &c[from..to]).collect();
            KalmanModel::from_data(&refs, rec.rate_hz, args.q_omega).map_err(|e| {
                Failure::input(anyhow!("{src}: cannot tune the filter from the data ({e}); give --model"))
            })?
        }
    };
    if m.gyros() != rec.channels.len() {
        return Err(Failure::input(anyhow!(
            "--model is for {} gyros, {src} has {} gyro columns ({})",
            m.gyros(),
            rec.channels.len(),
            rec.names.join(", ")
        )));
    }
    Ok(m)
}

/// The array average's weights.
fn weights(args: &Args, rec: &Recording, breaks: &[usize]) -> Result<Weights, Failure> {
    let n = rec.channels.len();
    if n == 1 || args.weights == "equal" {
        return Weights::equal(n).map_err(|e| flag("columns", e));
    }
    let m = model(args, rec, breaks)?;
    Weights::optimal(m.r(), n).map_err(|e| Failure::input(anyhow!("R: {e}")))
}

pub(crate) fn kalman_filter(args: &Args, m: KalmanModel) -> Result<Box<dyn Denoiser>, Failure> {
    if args.method == "kalman" {
        return Ok(Box::new(ArrayKalman::new(&m)));
    }
    let update = match args.r_update.as_str() {
        "residual" => RUpdate::Residual,
        "paper" => RUpdate::Paper,
        "biased" => RUpdate::Biased,
        _ => RUpdate::DifferentialScale,
    };
    let adapt = if args.adapt == "rq" { Adapt::RQ } else { Adapt::R };
    let sh = SageHusa::builder(m)
        .forgetting(args.forgetting)
        .r_update(update)
        .adapt(adapt)
        .check()
        .map_err(|e| flag(&e.field().replace('_', "-"), e.why()))?;
    Ok(Box::new(sh))
}

fn wavelet_config(args: &Args) -> Result<DenoiseConfig, Failure> {
    let wavelet = Wavelet::new(&args.wavelet).map_err(|e| flag("wavelet", e.why()))?;
    let mode: Mode = args.mode.parse().map_err(|e: gyroarray::ConfigError| flag("mode", e.why()))?;
    let rule: Rule = args.threshold.parse().map_err(|e: gyroarray::ConfigError| flag("threshold", e.why()))?;
    let thresholding: Thresholding =
        args.thresholding.parse().map_err(|e: gyroarray::ConfigError| flag("thresholding", e.why()))?;
    Ok(DenoiseConfig {
        mode,
        level: args.level,
        rule,
        thresholding,
        noise: if args.noise == "per-level" { NoiseLevel::PerLevel } else { NoiseLevel::Finest },
        transform: if args.transform == "swt" { Transform::Swt } else { Transform::Dwt },
        shifts: args.shifts,
        ..DenoiseConfig::new(wavelet)
    })
}

/// A wavelet parameter error, named by its flag.
fn wavelet_flag(e: gyroarray::ConfigError, causal: bool) -> Failure {
    let name = match e.field() {
        "length" if causal => "causal-window",
        "length" => "file",
        "window" => "causal-window",
        "delay" => "causal-delay",
        f => f,
    };
    if name == "file" {
        return Failure::input(anyhow!("the data: {}", e.why()));
    }
    flag(name, e.why())
}

/// `run(stretch)` on each stretch of the array samples between `breaks` (the samples after
/// gaps, with --gaps split), one slice per gyro, the outputs joined; a refused sample is named
/// by its 1-based number in the whole input.
fn over_spans(
    cols: &[&[f64]],
    breaks: &[usize],
    source: &str,
    mut run: impl FnMut(&[&[f64]]) -> Result<Vec<f64>, (usize, gyroarray::filter::FilterError)>,
) -> Result<Vec<f64>, Failure> {
    let len = cols.first().map_or(0, |c| c.len());
    let mut out = Vec::with_capacity(len);
    for (from, to) in spans(len, breaks) {
        let part: Vec<&[f64]> = cols.iter().map(|c| &c[from..to]).collect();
        out.extend(run(&part).map_err(|(k, e)| Failure::input(anyhow!("{source}: sample {}: {e}", from + k + 1)))?);
    }
    Ok(out)
}

/// Runs a streaming filter over the array samples, one slice per gyro, starting it again
/// (`reset`) at each of `breaks`.
fn stream(
    f: &mut dyn Denoiser,
    cols: &[&[f64]],
    breaks: &[usize],
    source: &str,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<f64>, Failure> {
    over_spans(cols, breaks, source, |part| {
        f.reset();
        run_columns(f, part, |_| bar.inc(1 << 16))
    })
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

/// One output series per input series (the average, or each column).
fn offline(args: &Args, series: &[Vec<f64>], rate: f64, verbose: bool) -> Result<Vec<Vec<f64>>, Failure> {
    let len = series[0].len();
    let mut outs = Vec::with_capacity(series.len());
    if args.method == "moving-average" {
        let m = window(args, len)?;
        for x in series {
            let mut y = vec![0.0; len];
            RunningMean::centered(m, x, &mut y).map_err(|e| flag("window", e.why()))?;
            outs.push(y);
        }
        if verbose {
            eprintln!(
                "moving average of {m} samples, centred (offline, no delay): -3 dB at {:.4} Hz",
                0.443 * rate / m as f64
            );
        }
        return Ok(outs);
    }
    let cfg = wavelet_config(args)?;
    let mut d = WaveletDenoiser::new(&cfg, len).map_err(|e| wavelet_flag(e, false))?;
    for x in series {
        outs.push(d.denoise(x).map_err(|e| Failure::input(anyhow!("the data: {e}")))?);
    }
    if verbose {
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
    Ok(outs)
}

/// [`offline`] on one series, each stretch between `breaks` on its own (--gaps split); the
/// parameters are reported for the first.
fn offline_spans(args: &Args, x: Vec<f64>, breaks: &[usize], rate: f64, verbose: bool) -> Result<Vec<f64>, Failure> {
    if breaks.is_empty() {
        return Ok(offline(args, &[x], rate, verbose)?.remove(0));
    }
    let mut y = Vec::with_capacity(x.len());
    for (from, to) in spans(x.len(), breaks) {
        y.extend(offline(args, &[x[from..to].to_vec()], rate, verbose && from == 0)?.remove(0));
    }
    Ok(y)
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

/// A causal single-series or array filter for the moving average or the causal wavelet.
pub(crate) fn causal(
    args: &Args,
    w: Weights,
    len: usize,
    rate: f64,
    verbose: bool,
) -> Result<Box<dyn Denoiser>, Failure> {
    if args.method == "moving-average" {
        let m = window(args, len)?;
        let f = MovingAverage::new(w, m).map_err(|e| flag("window", e.why()))?;
        if verbose {
            eprintln!(
                "moving average of {m} samples, causal: delay {} samples ({:.4} s), -3 dB at {:.4} Hz",
                f.group_delay(),
                f.group_delay() / rate,
                0.443 * rate / m as f64
            );
        }
        return Ok(Box::new(f));
    }
    let cfg = wavelet_config(args)?;
    let win = args.causal_window.unwrap_or(0);
    if win > len {
        return Err(flag(
            "causal-window",
            format!("a window of {win} samples is longer than the data ({len} samples)"),
        ));
    }
    let f = CausalWavelet::new(w, &cfg, win, args.causal_delay).map_err(|e| wavelet_flag(e, true))?;
    if verbose {
        eprintln!(
            "wavelet {} {} over a sliding window of {win} samples, causal: delay {} samples ({:.4} s)",
            cfg.wavelet.name(),
            cfg.mode,
            args.causal_delay,
            args.causal_delay as f64 / rate
        );
    }
    Ok(Box::new(f))
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let mut rec = crate::input::read_inputs(&args.files, &args.input, &args.raw, true)?;
    let gaps = crate::input::apply_gaps(&mut rec, &args.input)?;
    let breaks: Vec<usize> = gaps.iter().map(|g| g.0).collect();
    let src = rec.source.display().to_string();
    let cols: Vec<&[f64]> = rec.channels.iter().map(Vec::as_slice).collect();
    let len = cols[0].len();
    let verbose = !global.quiet;
    let smoothing = matches!(args.method.as_str(), "moving-average" | "wavelet");
    check_each(&args)?;
    if args.smooth && args.method != "kalman" {
        return Err(flag("smooth", "the RTS smoother is for --method kalman"));
    }
    if args.method != "moving-average" && (args.window.is_some() || args.centered) {
        return Err(flag("window", "--window and --centered are for --method moving-average"));
    }
    if args.method == "wavelet" {
        wavelet_config(&args)?; // bad wavelet flags before any tuning
    }
    let bar = progress(len as u64 * if args.each { cols.len() as u64 } else { 1 }, "samples", global.quiet);
    let live =
        args.method == "wavelet" && args.causal_window.is_some() || args.method == "moving-average" && !args.centered;
    let (names, outs): (Vec<String>, Vec<Vec<f64>>) = if args.smooth {
        let m = model(&args, &rec, &breaks)?;
        if verbose {
            eprintln!("Kalman RTS smoother (offline, non-causal: each output also uses the samples after it)");
        }
        let y = over_spans(&cols, &breaks, &src, |part| rts_smooth(&m, part, |_| bar.inc(1 << 16)))?;
        (vec!["rate".into()], vec![y])
    } else if !smoothing {
        let mut f: Box<dyn Denoiser> = if args.method == "average" {
            Box::new(Average::new(weights(&args, &rec, &breaks)?))
        } else {
            kalman_filter(&args, model(&args, &rec, &breaks)?)?
        };
        (vec!["rate".into()], vec![stream(f.as_mut(), &cols, &breaks, &src, &bar)?])
    } else if args.each {
        let mut outs = Vec::with_capacity(cols.len());
        for c in &cols {
            if live {
                let mut f = causal(&args, Weights::equal(1).map_err(|e| flag("each", e))?, len, rec.rate_hz, verbose)?;
                outs.push(stream(f.as_mut(), &[c], &breaks, &src, &bar)?);
            } else {
                let x = fused(&Weights::equal(1).map_err(|e| flag("each", e))?, &[c], &src)?;
                outs.push(offline_spans(&args, x, &breaks, rec.rate_hz, verbose && outs.is_empty())?);
            }
        }
        (rec.names.clone(), outs)
    } else {
        let w = weights(&args, &rec, &breaks)?;
        let outs = if live {
            let mut f = causal(&args, w, len, rec.rate_hz, verbose)?;
            vec![stream(f.as_mut(), &cols, &breaks, &src, &bar)?]
        } else {
            vec![offline_spans(&args, fused(&w, &cols, &src)?, &breaks, rec.rate_hz, verbose)?]
        };
        (vec!["rate".into()], outs)
    };
    bar.finish_and_clear();
    write(&args, &outs, &names, rec.rate_hz, rec.times.as_deref(), &gaps, global)
}

/// Writes the outputs at the input's time stamps (s since the first) when it has them, else
/// at k / rate, counting the samples missing in the `gaps` before sample k (--gaps split).
#[allow(clippy::too_many_arguments)]
fn write(
    args: &Args,
    outs: &[Vec<f64>],
    names: &[String],
    rate: f64,
    times: Option<&[f64]>,
    gaps: &[(usize, usize)],
    global: &Global,
) -> Result<(), Failure> {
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
        while next_gap < gaps.len() && gaps[next_gap].0 == k {
            skipped += gaps[next_gap].1;
            next_gap += 1;
        }
        if raw {
            for o in outs {
                buf.extend_from_slice(&o[k].to_le_bytes());
            }
        } else {
            write_f64(&mut buf, times.map_or((k + skipped) as f64 * dt, |t| t[k]));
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
