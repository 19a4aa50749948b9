//! `gyroarray allan`: Allan-family deviations with confidence intervals and the noise terms.

use crate::input::CsvArgs;
use crate::output::Output;
use crate::{Failure, Global};
use anyhow::anyhow;
use gyroarray::allan::{Curve, Deviation, NoiseFit, ONE_SIGMA, TauMax, Taus, Term};
use gyroarray::metrics::RunningStats;
use gyroarray_io::Source;
use gyroarray_io::pipeline::AllanJobError;
use gyroarray_io::{
    ACC_B_M_S2, ACC_K_M_S2_SQRT_H, ACC_N_M_S_SQRT_H, ACC_Q_M_S, ACC_R_M_S2_H, B_DEG_H, ChannelAnalysis as Analysis,
    K_DEG_H_SQRT_H, KalibrImu, N_DEG_SQRT_H, Q_DEG, Quantity, R_DEG_H2, Recording, allan_json,
    kalibr_accel_noise_density, kalibr_accel_random_walk, kalibr_imu_yaml, kalibr_noise_density, kalibr_random_walk,
};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
Rates in deg/s (or rad/s with --units rads); accelerometer columns (--columns accel, or by
name) in m/s^2, a column in g converted, with velocity random walk, bias instability and
acceleration random walk. The noise terms are fitted to the Allan variance
(oadev or adev) by weighted non-negative least squares; a term the data do not show is an upper
bound (<=). Averaging times reach the usable limit by default (Stable32's stop ratios: N/4 for
oadev, mdev and ohdev, N/5 for adev); --tau-max full goes as far as the estimator is defined.

Examples:
  gyroarray allan paper.csv
  gyroarray allan log.csv --columns gx,gy --taus per-decade:10 --format json
  gyroarray simulate --preset mpu6050 | gyroarray allan - --format csv
  gyroarray allan gyro.bin --input-format f64 --channels 3 --rate 100
  gyroarray allan phone.csv --columns accel
  gyroarray allan phone.csv --kalibr imu.yaml"
)]
pub struct Args {
    /// Input files (`-` for stdin): CSV, ROS 2 MCAP, ROS 1 bag, PX4 ULog, or raw with
    /// --input-format f64|f32|i16. Several files (one per IMU, say) are aligned by time
    /// stamp on the first.
    #[arg(required = true, num_args = 1..)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    input: CsvArgs,
    /// Averaging times: octave, decade, all, per-decade:N, or seconds T1,T2,...
    #[arg(long, default_value = "octave", value_name = "GRID")]
    taus: String,
    /// Longest averaging time: usable, full, or seconds.
    #[arg(long, default_value = "usable", value_name = "LIMIT")]
    tau_max: String,
    /// Deviation: oadev, adev, mdev, ohdev.
    #[arg(long, default_value = "oadev", value_parser = Deviation::NAMES)]
    deviation: String,
    /// Fit the noise terms from this averaging time up, s. Default: from the first tau from
    /// which the IEEE 952 model describes the curve (reduced chi-square below 3), which skips
    /// the taus a sensor low-pass or sample doubling shapes.
    #[arg(long, value_name = "S")]
    fit_tau_min: Option<f64>,
    /// Confidence level of the intervals (default 0.683, one sigma).
    #[arg(long, value_name = "LEVEL")]
    ci: Option<f64>,
    /// Output format (default: from the output file's extension, .json or .csv, else table).
    #[arg(long, value_parser = ["table", "json", "csv"])]
    format: Option<String>,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Also write a log-log SVG plot: deviations with their intervals, the fitted model and
    /// the -1/2, 0, +1/2 slope lines.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Also write a Kalibr imu.yaml: the gyroscope and accelerometer noise densities and
    /// random walks (each the largest over its columns, the usual conservative choice for one
    /// IMU) and the update rate. With --columns all (the default) the accelerometer columns
    /// are analysed too.
    #[arg(long, value_name = "FILE.yaml")]
    kalibr: Option<PathBuf>,
    #[command(flatten)]
    raw: crate::input::RawArgs,
    #[command(flatten)]
    pub(crate) stretch: crate::input::StretchArgs,
    /// Stream the input instead of loading it: memory stays bounded (about 27 MB per
    /// channel by default) for inputs of any length. OADEV at octave taus up to 2^18 samples,
    /// or to --tau-max seconds (with --rate), with the mergeable accumulator of the Python
    /// package's OadevAccumulator.
    #[arg(long)]
    stream: bool,
}

fn open_input(args: &Args) -> Result<Source, Failure> {
    match args.files.as_slice() {
        [one] => crate::input::open(one),
        _ => Err(Failure::input(anyhow!("--stream reads one input"))),
    }
}

/// The default largest averaging factor of --stream.
const STREAM_M_MAX: usize = 1 << 18;

/// --stream: feeds one accumulator per channel, keeps nothing else but each channel's
/// running statistics (for saturation).
fn stream_input(args: &Args) -> Result<(Recording, Vec<Curve>, Vec<RunningStats>), Failure> {
    use gyroarray::allan::StreamingOadev;
    if args.deviation != "oadev" || args.taus != "octave" {
        return Err(Failure::input(anyhow!("--stream computes oadev at octave taus; drop --deviation/--taus")));
    }
    let m_max = match (parse_tau_max(&args.tau_max)?, args.input.rate) {
        (TauMax::Seconds(t), Some(r)) => ((t * r).floor() as usize).max(1),
        (TauMax::Seconds(_), None) => {
            return Err(Failure::input(anyhow!("--stream with --tau-max in seconds needs --rate")));
        }
        _ => STREAM_M_MAX,
    };
    let (kind, Source { name, reader, .. }) = args.raw.kind(open_input(args)?)?;
    if kind.is_message_log() {
        return Err(Failure::input(anyhow!(
            "{}: --stream reads CSV or raw input; MCAP, bag and ULog recordings are read whole (drop --stream)",
            name.display()
        )));
    }
    let scale = args.input.scale();
    let new_acc = || StreamingOadev::new(m_max).and_then(|a| a.with_ci_level(args.ci.unwrap_or(ONE_SIGMA)));
    let mut acc: Vec<StreamingOadev> = Vec::new();
    let mut stats: Vec<RunningStats> = Vec::new();
    let (names, rate) = if let Some(format) = kind.raw() {
        let rate = args.raw.rate(&args.input)?;
        for _ in 0..args.raw.channels {
            acc.push(new_acc().map_err(Failure::input)?);
        }
        stats = vec![RunningStats::default(); args.raw.channels];
        gyroarray_io::for_each_raw(reader, &name, args.raw.channels, format, |c, v| {
            acc[c].push(v * scale);
            stats[c].push(v * scale);
        })?;
        ((1..=args.raw.channels).map(|i| format!("ch{i}")).collect(), rate)
    } else {
        let opts = args.input.options();
        let mut err = None;
        let info = gyroarray_io::for_each_csv_row(
            reader,
            &name,
            &opts,
            |_, _| (),
            |_, row| {
                if acc.is_empty() {
                    for _ in row {
                        match new_acc() {
                            Ok(a) => acc.push(a),
                            Err(e) => err = Some(e),
                        }
                    }
                    stats = vec![RunningStats::default(); row.len()];
                }
                for ((a, st), v) in acc.iter_mut().zip(&mut stats).zip(row) {
                    a.push(*v);
                    st.push(*v);
                }
            },
        )?;
        if let Some(e) = err {
            return Err(Failure::input(e));
        }
        (info.names, info.rate_hz)
    };
    let curves: Vec<Curve> = acc
        .iter_mut()
        .map(|a| a.curve(rate))
        .collect::<Result<_, _>>()
        .map_err(|e| Failure::input(anyhow!("{}: {e}", name.display())))?;
    let channels = vec![Vec::new(); names.len()];
    let rec = Recording::new(name, names, channels, rate);
    Ok((rec, curves, stats))
}

fn parse_taus(s: &str) -> Result<Taus, Failure> {
    s.parse().map_err(|e: gyroarray::ConfigError| Failure::input(anyhow!("--taus: {}", e.why())))
}

fn parse_tau_max(s: &str) -> Result<TauMax, Failure> {
    s.parse().map_err(|e: gyroarray::ConfigError| Failure::input(anyhow!("--tau-max: {}", e.why())))
}

/// The recording, from --start to --end, the breaks of its gaps in that stretch, and the
/// time of its first sample there, s.
fn read_input(args: &Args) -> Result<(Recording, Vec<usize>, f64), Failure> {
    let keep_time = args.stretch.given();
    let mut rec = crate::input::read_inputs_with_accel(&args.files, &args.input, &args.raw, keep_time)?;
    let breaks = rec.breaks();
    if !keep_time {
        return Ok((rec, breaks, 0.0));
    }
    let (from, to) = args.stretch.of(&rec)?;
    let offset = rec.times.as_ref().and_then(|t| t.get(from).copied()).unwrap_or(from as f64 / rec.rate_hz);
    rec.crop(from, to);
    rec.times = None;
    let breaks = rec.breaks();
    Ok((rec, breaks, offset))
}

/// Warns on stderr when the recording is not a gyro at rest (its noise terms would describe
/// the motion): the columns whose Allan deviation rises or that saturate, where they move,
/// and the --start/--end of the longest stretch still in every column. `motion` is per
/// column (None when the data were streamed, not kept). `offset_s` is the time of the first
/// sample analysed (--start).
fn warn_not_at_rest(
    rec: &Recording,
    curves: &[Curve],
    motion: &[Option<gyroarray::metrics::Motion>],
    saturated: &[usize],
    offset_s: f64,
) {
    use gyroarray::metrics::{PLAUSIBLE_ACCEL_NOISE_M_S2, PLAUSIBLE_NOISE_DPS, curve_louder_than, curve_rises};
    let at = |k: usize| offset_s + k as f64 / rec.rate_hz;
    let mut lines = Vec::new();
    let mut moving: Vec<std::ops::Range<usize>> = Vec::new();
    for (c, curve) in curves.iter().enumerate() {
        let quantity = Quantity::of(rec.names.get(c).map_or("", String::as_str));
        let limit = match quantity {
            Quantity::AngularRate => PLAUSIBLE_NOISE_DPS,
            Quantity::Acceleration => PLAUSIBLE_ACCEL_NOISE_M_S2,
        };
        let (rise, loud) = (curve_rises(curve), curve_louder_than(curve, limit));
        let m = motion.get(c).and_then(Option::as_ref);
        let saturated = saturated.get(c).copied().unwrap_or(0);
        if rise.is_none() && loud.is_none() && saturated == 0 && m.is_none_or(|m| m.moving.is_empty()) {
            continue;
        }
        let unit = quantity.unit();
        let mut why = Vec::new();
        if let Some(m) = m
            && let (Some(first), Some(last)) = (m.moving.first(), m.moving.last())
        {
            why.push(format!(
                "moves from {:.1} s to {:.1} s ({} stretch{}, {:.0}% of the samples), up to {:.1} {unit} from its \
                     level against a noise of {:.3} {unit} per sample",
                at(first.start),
                at(last.end),
                m.moving.len(),
                if m.moving.len() == 1 { "" } else { "es" },
                100.0 * m.moving_samples() as f64 / curve.samples.max(1) as f64,
                m.peak,
                m.noise
            ));
            moving.extend(m.moving.iter().cloned());
        }
        if saturated > 0 {
            why.push(format!("{saturated} samples held at the sensor's full scale"));
        }
        if let Some(p) = loud {
            why.push(format!(
                "its deviation at tau = {:.4} s is {:.1} {unit}, beyond any sensor's noise ({} {unit})",
                p.tau_s, p.dev, limit
            ));
        }
        if let Some(r) = rise {
            why.push(format!(
                "its Allan deviation rises from {:.4} {unit} at tau = {:.4} s to {:.4} {unit} at tau = {:.3} s, where \
                 noise averages down",
                r.from.dev, r.from.tau_s, r.to.dev, r.to.tau_s
            ));
        }
        lines.push(format!("  `{}`: {}", rec.names.get(c).map_or("?", String::as_str), why.join("; ")));
    }
    if lines.is_empty() {
        return;
    }
    const SHOWN: usize = 4;
    if lines.len() > SHOWN {
        let more = lines.len() - SHOWN + 1;
        lines.truncate(SHOWN - 1);
        lines.push(format!("  and {more} more columns alike"));
    }
    let mut text = format!(
        "{}: not at rest, so the noise terms describe the motion, not the {}:\n{}",
        rec.source.display(),
        if rec.names.iter().any(|n| Quantity::of(n) == Quantity::Acceleration) { "sensor" } else { "gyro" },
        lines.join("\n")
    );
    if motion.iter().all(Option::is_none) {
        text.push_str(
            "\n  to find where it moves, run without --stream; then analyse a still stretch with --start/--end",
        );
        return crate::output::warn(&text);
    }
    // The longest stretch that is still in every column.
    moving.sort_by_key(|r| r.start);
    let best = gyroarray::metrics::longest_still(&moving, curves.first().map_or(0, |c| c.samples));
    if best.len() as f64 >= 10.0 * rec.rate_hz {
        text.push_str(&format!(
            "\n  the longest still stretch: --start {:.1} --end {:.1} ({:.0} s)",
            at(best.start),
            at(best.end),
            best.len() as f64 / rec.rate_hz
        ));
    } else {
        text.push_str(
            "\n  no stretch of 10 s is still in every column: record the gyro at rest, or pick one with --start/--end",
        );
    }
    crate::output::warn(&text);
}

fn fmt_term(t: &Term, factor: f64) -> String {
    if t.upper_bound_only {
        format!("<= {:.4}", t.value * factor)
    } else {
        format!("{:.4}  [{:.4}, {:.4}]", t.value * factor, t.ci_low * factor, t.ci_high * factor)
    }
}

/// The fitted IEEE 952 terms of one channel, a line each, in its quantity's units.
fn terms(f: &NoiseFit, q: Quantity) -> String {
    match q {
        Quantity::AngularRate => [
            format!("    quantization Q       {} deg\n", fmt_term(&f.quantization, Q_DEG)),
            format!(
                "    angle random walk N  {} deg/sqrt(h)   = {:.4e} rad/s/sqrt(Hz) (Kalibr gyroscope_noise_density)\n",
                fmt_term(&f.arw, N_DEG_SQRT_H),
                kalibr_noise_density(f)
            ),
            format!("    bias instability B   {} deg/h\n", fmt_term(&f.bias_instability, B_DEG_H)),
            format!(
                "    rate random walk K   {} deg/h/sqrt(h) = {:.4e} rad/s^2/sqrt(Hz) (Kalibr gyroscope_random_walk)\n",
                fmt_term(&f.rrw, K_DEG_H_SQRT_H),
                kalibr_random_walk(f)
            ),
            format!("    rate ramp R          {} deg/h^2\n", fmt_term(&f.rate_ramp, R_DEG_H2)),
        ],
        Quantity::Acceleration => [
            format!("    velocity quantization Q      {} m/s\n", fmt_term(&f.quantization, ACC_Q_M_S)),
            format!(
                "    velocity random walk N       {} m/s/sqrt(h)   = {:.4e} m/s^2/sqrt(Hz) (Kalibr accelerometer_noise_density)\n",
                fmt_term(&f.arw, ACC_N_M_S_SQRT_H),
                kalibr_accel_noise_density(f)
            ),
            format!(
                "    bias instability B           {} m/s^2 = {:.4} mg\n",
                fmt_term(&f.bias_instability, ACC_B_M_S2),
                f.bias_instability.value / gyroarray_io::STANDARD_GRAVITY * 1e3
            ),
            format!(
                "    acceleration random walk K   {} m/s^2/sqrt(h) = {:.4e} m/s^3/sqrt(Hz) (Kalibr accelerometer_random_walk)\n",
                fmt_term(&f.rrw, ACC_K_M_S2_SQRT_H),
                kalibr_accel_random_walk(f)
            ),
            format!("    acceleration ramp R          {} m/s^2/h\n", fmt_term(&f.rate_ramp, ACC_R_M_S2_H)),
        ],
    }
    .concat()
}

fn table(rec: &Recording, an: &[Analysis], dev: Deviation, level: f64) -> String {
    let mut s = String::new();
    let pct = level * 100.0;
    s.push_str(&format!(
        "{}: {} samples at {} Hz, {}, {pct:.1}% confidence intervals\n",
        rec.source.display(),
        an.first().map_or(0, |a| a.curve.samples),
        rec.rate_hz,
        dev.name()
    ));
    for a in an {
        s.push_str(&format!("\n{}\n", a.name));
        s.push_str(&format!(
            "{:>12} {:>9} {:>13} {:>13} {:>13} {:>10} {:>6}\n",
            "tau_s",
            "m",
            format!("{}_{}", dev.name(), a.quantity.unit_tag()),
            "ci_low",
            "ci_high",
            "edf",
            "alpha"
        ));
        for p in &a.curve.points {
            s.push_str(&format!(
                "{:>12.6} {:>9} {:>13.6e} {:>13.6e} {:>13.6e} {:>10.1} {:>5}{}\n",
                p.tau_s,
                p.m,
                p.dev,
                p.ci_low,
                p.ci_high,
                p.edf,
                p.alpha,
                if p.alpha_identified { " " } else { "*" }
            ));
        }
        match &a.fit {
            Some(f) => {
                s.push_str(&format!("  noise terms (weighted fit of IEEE 952, {pct:.1}% intervals):\n"));
                s.push_str(&terms(f, a.quantity));
            }
            None if !matches!(dev.name(), "oadev" | "adev") => {
                s.push_str(&format!("  noise terms: the IEEE 952 fit needs oadev or adev, not {}\n", dev.name()))
            }
            None => s.push_str("  noise terms: no fit (the deviations are not finite and positive)\n"),
        }
        if let Some(r) = a.read {
            let o = |v: Option<f64>, f: f64| v.map_or("-".to_string(), |v| format!("{:.4}", v * f));
            s.push_str(&match a.quantity {
                Quantity::AngularRate => format!(
                    "  slope read-off: N {} deg/sqrt(h), B {} deg/h, K {} deg/h/sqrt(h)\n",
                    o(r.arw, N_DEG_SQRT_H),
                    o(r.bias_instability, B_DEG_H),
                    o(r.rrw, K_DEG_H_SQRT_H)
                ),
                Quantity::Acceleration => format!(
                    "  slope read-off: N {} m/s/sqrt(h), B {} m/s^2, K {} m/s^2/sqrt(h)\n",
                    o(r.arw, ACC_N_M_S_SQRT_H),
                    o(r.bias_instability, ACC_B_M_S2),
                    o(r.rrw, ACC_K_M_S2_SQRT_H)
                ),
            });
        }
    }
    if an.iter().any(|a| a.curve.points.iter().any(|p| !p.alpha_identified)) {
        s.push_str("\n* noise type carried on from a shorter tau (fewer than 30 averages to identify it here)\n");
    }
    s
}

/// Kalibr's imu.yaml, from the fits of the analysed gyro and accelerometer columns.
fn kalibr_yaml(rec: &Recording, an: &[Analysis]) -> Result<String, Failure> {
    let fits = |q: Quantity| -> Vec<(&str, &NoiseFit)> {
        an.iter().filter(|a| a.quantity == q).filter_map(|a| a.fit.as_ref().map(|f| (a.name.as_str(), f))).collect()
    };
    let (gyros, accelerometers) = (fits(Quantity::AngularRate), fits(Quantity::Acceleration));
    if gyros.is_empty() && accelerometers.is_empty() {
        return Err(Failure::input(anyhow!(
            "--kalibr: no column has a noise fit (it needs --deviation oadev or adev)"
        )));
    }
    // An IMU log's channels are TOPIC:x: the topic, when they share one.
    let topics: Vec<&str> = rec.names.iter().filter_map(|n| n.rsplit_once(':').map(|(t, _)| t)).collect();
    let topic = topics.first().copied().filter(|t| topics.len() == rec.names.len() && topics.iter().all(|u| u == t));
    let made_by = format!("gyroarray allan {}", rec.source.display());
    Ok(kalibr_imu_yaml(&KalibrImu {
        made_by: &made_by,
        rate_hz: rec.rate_hz,
        gyros: &gyros,
        accelerometers: &accelerometers,
        topic,
    }))
}

fn csv(an: &[Analysis], dev: Deviation) -> String {
    let mut s = format!("channel,tau_s,m,{},ci_low,ci_high,edf,alpha,alpha_identified\n", dev.name());
    for a in an {
        for p in &a.curve.points {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{}\n",
                a.name, p.tau_s, p.m, p.dev, p.ci_low, p.ci_high, p.edf, p.alpha, p.alpha_identified
            ));
        }
    }
    s
}

pub fn run(mut args: Args, _global: &Global) -> Result<(), Failure> {
    // Kalibr's file holds the accelerometer's terms too: read them where the IMU has them.
    if args.kalibr.is_some() && args.input.columns == "all" && args.input.axis.is_none() {
        args.input.columns = "imu".into();
    }
    let dev = Deviation::from_name(&args.deviation).unwrap_or(Deviation::Oadev);
    let taus = parse_taus(&args.taus)?;
    let tau_max = parse_tau_max(&args.tau_max)?;
    let (rec, curves, ci_level, motion, saturated, offset) = if args.stream {
        if args.stretch.given() {
            return Err(Failure::input(anyhow!("--start/--end need the recording whole: drop --stream")));
        }
        let (rec, curves, stats) = stream_input(&args)?;
        let level = curves.first().map_or(ONE_SIGMA, |c| c.ci_level);
        // Saturation: runs at an extreme far beyond the noise (the deviation at one sample).
        let saturated: Vec<usize> = stats
            .iter()
            .zip(&curves)
            .map(|(st, c)| {
                // Motion inflates the short-tau deviations: the smallest of the curve bounds
                // the noise instead.
                let noise = c.points.iter().map(|p| p.dev).fold(f64::INFINITY, f64::min);
                let far = |e: f64| (e - st.mean()).abs() > gyroarray::metrics::SATURATION_FACTOR * noise;
                let high = if far(st.max()) { st.held_at_max(3) } else { 0 };
                let low = if far(st.min()) { st.held_at_min(3) } else { 0 };
                (high + low) as usize
            })
            .collect();
        (rec, curves, level, vec![None; saturated.len()], saturated, 0.0)
    } else {
        let (mut rec, breaks, offset) = read_input(&args)?;
        let src = rec.source.display().to_string();
        let level = args.ci.unwrap_or(ONE_SIGMA);
        let mut job = gyroarray_io::pipeline::AllanJob::new(taus, dev);
        job.tau_max = tau_max;
        job.ci_level = level;
        // Missing samples (NaN) exist only when --missing skip let them in: no scan otherwise.
        let skip = args.input.missing == "skip";
        let channels = std::mem::take(&mut rec.channels);
        // The curves, and where each column moves.
        let (curves, motion) = job.run_judged(channels, &breaks, rec.rate_hz, skip).map_err(|e| match e {
            AllanJobError::Column { column, source } => {
                Failure::input(anyhow!("{src}: column `{}`: {source}", rec.names[column]))
            }
            e => Failure::input(anyhow!("{src}: {e}")),
        })?;
        let saturated = motion.iter().map(|m| m.as_ref().map_or(0, |m| m.saturated)).collect();
        (rec, curves, level, motion, saturated, offset)
    };
    warn_not_at_rest(&rec, &curves, &motion, &saturated, offset);
    let an: Vec<Analysis> = rec
        .names
        .iter()
        .zip(curves)
        .map(|(name, curve)| Analysis::new(name.clone(), curve, args.fit_tau_min, rec.rate_hz))
        .collect();
    let format = args.format.clone().unwrap_or_else(|| {
        match args.output.as_deref().and_then(|p| p.extension()).and_then(|e| e.to_str()) {
            Some("json") => "json",
            Some("csv") => "csv",
            _ => "table",
        }
        .to_string()
    });
    let text = match format.as_str() {
        "json" => {
            let mut t =
                serde_json::to_string(&allan_json(rec.rate_hz, dev, ci_level, &an)).map_err(Failure::internal)?;
            t.push('\n');
            t
        }
        "csv" => csv(&an, dev),
        _ => table(&rec, &an, dev, ci_level),
    };
    let kalibr = args.kalibr.as_ref().map(|p| kalibr_yaml(&rec, &an).map(|y| (p, y))).transpose()?;
    let plot = match &args.plot {
        Some(p) => {
            let series: Vec<crate::plot::Series<'_>> = an
                .iter()
                .map(|a| crate::plot::Series { name: &a.name, curve: &a.curve, fit: a.fit.as_ref() })
                .collect();
            let title = format!("{} of {}", dev.name(), rec.source.display());
            let svg = crate::plot::allan_svg(&series, &title, &format!("{}, deg/s", dev.name()))
                .map_err(|e| Failure::input(anyhow!("--plot: {e}")))?;
            Some((p, svg))
        }
        None => None,
    };
    let mut out = Output::open(args.output.as_deref())?;
    out.write_all(text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
    if let Some((path, svg)) = plot {
        let mut k = Output::open(Some(path))?;
        k.write_all(svg.as_bytes()).map_err(|e| Failure::write(&k.name(), e))?;
        k.finish()?;
    }
    if let Some((path, yaml)) = kalibr {
        let mut k = Output::open(Some(path))?;
        k.write_all(yaml.as_bytes()).map_err(|e| Failure::write(&k.name(), e))?;
        k.finish()?;
    }
    out.finish()
}
