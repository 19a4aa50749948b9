//! `gyroarray compare`: every method on the single gyro and on the array, at rest and in motion
//! (the paper's sine, a broadband motion, or a recording of yours), with what each costs in
//! bandwidth and delay; markdown, JSON or a self-contained HTML report that leads with the
//! verdict.

use crate::output::{Output, progress};
use crate::plot::{Line, Series, allan_svg, xy_svg};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::allan::Term;
use gyroarray::experiment::{Row, Setup, Signal, Traces, ma_window, paper};
use gyroarray::filter::FilterSpec;
use gyroarray::metrics::PROBE_TOP;
use gyroarray_io::compare::{
    Broadband, CompareJob, CompareJobError, MovingRecording, Source, Static, parse_sine, rmse_ratio, std_ratio,
};
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(ClapArgs)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
With no FILE it runs on a simulation, by default the paper's 4-gyro MPU-6050 array (150 Hz,
72,000 samples): at rest, then in motion on two tests, the paper's sine 20 sin(0.628 t) deg/s
and a broadband motion (by default a hand-held one built in: the KTH MIMU4444 array's random
motion, std 40 deg/s, 103 s). On a FILE (a recording at rest) each motion goes through the
sensor's low-pass (its bandwidth estimated from the noise) and is added to the recording's own
noise; --moving takes the motion from a recording with a `truth` column instead. The filters
are tuned from the static data (or --model); the bandwidth and delay are measured with two
multi-tone probes over the data's noise, a small one (at rest) and a large one (in motion),
through the same path as the data.

Examples:
  gyroarray compare
  gyroarray compare --format html -o report.html
  gyroarray compare --simulate mpu6050 --methods raw,kalman,sage-husa --format json
  gyroarray compare --bandwidth 2 --methods raw,kalman,kalman-paper,moving-average
  gyroarray simulate --preset paper --seed 7 -o static.csv
  gyroarray compare static.csv --methods raw,kalman,sage-husa,kalman:motion=cj"
)]
pub struct Args {
    /// A static recording (CSV with a header, `-` for stdin). Without it: --simulate.
    file: Option<PathBuf>,
    /// Simulate instead: a preset (paper, mpu6050) or a config file (CONFIG.toml).
    #[arg(long, value_name = "PRESET|CONFIG.toml")]
    simulate: Option<String>,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    input: crate::input::CsvArgs,
    #[command(flatten)]
    raw: crate::input::RawArgs,
    /// The stretch of FILE the static tests take (a recording that also moves).
    #[command(flatten)]
    stretch: crate::input::StretchArgs,
    /// The single gyro: a column name or 1-based index (default: the first column).
    #[arg(long, value_name = "COL")]
    single: Option<String>,
    /// Methods, comma-separated (default: all): raw, average, kalman, moving-average, wavelet,
    /// wavelet-swt, sage-husa, kalman-paper, sage-husa-paper, each with parameters as
    /// NAME:key=value:... (kalman:motion=cj, moving-average:window=15, sage-husa:forgetting=0.97).
    #[arg(long, value_name = "LIST")]
    methods: Option<String>,
    /// The sine test's true rate, AMPLITUDE_DPS:FREQUENCY_HZ.
    #[arg(long, default_value = "20:0.1", value_name = "A:F")]
    sine: String,
    /// The broadband test's true rate: kth (built in), none, or a CSV of time_s,rate_dps.
    #[arg(long, default_value = "kth", value_name = "kth|none|FILE.csv")]
    broadband: String,
    /// The moving test from a recording instead: a CSV with the same gyro columns and a
    /// column `truth` (deg/s), e.g. from `gyroarray simulate --profile ...` or a rate table.
    #[arg(long, value_name = "FILE.csv")]
    moving: Option<PathBuf>,
    /// Tune the filters from this model (gyroarray calibrate) instead of the static data.
    #[arg(long, value_name = "FILE.json")]
    model: Option<PathBuf>,
    /// A bandwidth for every filter without its own, Hz (default: each method's own: the
    /// adaptive filters rest at 0.5 Hz, the paper's Kalman filter 2 Hz, the moving average 0.5).
    #[arg(long, value_name = "HZ")]
    bandwidth: Option<f64>,
    /// Output format (default: from the output's extension, .json or .html, else markdown).
    #[arg(long, value_parser = ["markdown", "json", "html"])]
    format: Option<String>,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
}

/// The output format: --format, else the output's extension, else markdown.
fn format(args: &Args) -> &str {
    if let Some(f) = &args.format {
        return f;
    }
    match args.output.as_deref().and_then(Path::extension).and_then(|e| e.to_str()) {
        Some("json") => "json",
        Some("html" | "htm") => "html",
        _ => "markdown",
    }
}

/// The experiment's error in this tool's flags.
fn compare_error(e: CompareJobError, args: &Args) -> Failure {
    let model = args.model.as_ref().map_or(String::new(), |p| p.display().to_string());
    match e {
        CompareJobError::Io(e) => Failure::from(e),
        CompareJobError::Preset(e) => Failure::input(anyhow!("--simulate: {}", e.why())),
        CompareJobError::Simulation(e) => {
            Failure::input(anyhow!("--simulate {}: {e}", args.simulate.as_deref().unwrap_or("paper")))
        }
        CompareJobError::Gaps { file } => {
            Failure::input(anyhow!("{file}: compare needs one stretch without gaps: give --gaps interpolate"))
        }
        CompareJobError::ModelArray { gyros, rate_hz, file, data_gyros, data_hz } => Failure::input(anyhow!(
            "--model {model}: for {gyros} gyros at {rate_hz} Hz, {file} has {data_gyros} at {data_hz} Hz"
        )),
        CompareJobError::ModelMatrices => Failure::input(anyhow!(
            "--model {model}: compare tunes every method from a calibration (gyroarray calibrate), not explicit matrices"
        )),
        e @ (CompareJobError::MovingGyros { .. } | CompareJobError::MovingRate { .. }) => {
            Failure::input(anyhow!("--moving {e}"))
        }
        CompareJobError::Single { column, names } => Failure::input(anyhow!(
            "--single: no column `{column}`; one of {} or 1..={}",
            names.join(", "),
            names.len()
        )),
        CompareJobError::Experiment { title, source } => Failure::input(anyhow::Error::new(source).context(title)),
        e => Failure::input(e),
    }
}

/// The experiment the flags describe.
fn job(args: &Args) -> Result<CompareJob, Failure> {
    let sine = parse_sine(&args.sine).ok_or_else(|| {
        Failure::input(anyhow!("--sine: expected AMPLITUDE_DPS:FREQUENCY_HZ, e.g. 20:0.1, got `{}`", args.sine))
    })?;
    let broadband = Broadband::parse(&args.broadband)?;
    let statics = match &args.file {
        Some(_) if args.simulate.is_some() => {
            return Err(Failure::input(anyhow!("give a FILE or --simulate, not both")));
        }
        Some(file) => {
            let mut rec =
                crate::input::read_inputs(std::slice::from_ref(file), &args.input, &args.raw, args.stretch.given())?;
            if args.stretch.given() {
                let (from, to) = args.stretch.of(&rec)?;
                rec.crop(from, to);
                rec.times = None;
            }
            if !rec.gaps.is_empty() {
                return Err(compare_error(CompareJobError::Gaps { file: file.display().to_string() }, args));
            }
            crate::input::one_axis(&rec.names, args.input.map(), &rec.source.display().to_string(), "compare")?;
            Static::Recording(Box::new(rec))
        }
        None if args.stretch.given() => {
            return Err(Failure::input(anyhow!("--start/--end pick a stretch of FILE: give one, or drop them")));
        }
        None => Static::simulation(args.simulate.as_deref().unwrap_or("paper"), args.seed)
            .map_err(|e| compare_error(e, args))?,
    };
    let mut job = CompareJob::new(statics);
    job.sine = sine;
    job.broadband = broadband;
    job.model = args.model.as_deref().map(gyroarray_io::load_model).transpose()?;
    job.moving = args
        .moving
        .as_deref()
        .map(|p| MovingRecording::read(crate::input::open(p)?, &args.input.read_options()).map_err(Failure::from))
        .transpose()?;
    job.single = args.single.clone();
    job.setup.bandwidth_hz = args.bandwidth;
    if args.bandwidth.is_some_and(|b| !(b.is_finite() && b > 0.0)) {
        return Err(Failure::input(anyhow!("--bandwidth: a frequency > 0 Hz expected")));
    }
    if let Some(list) = &args.methods {
        job.setup.methods = list
            .split(',')
            .map(|m| m.trim().parse::<FilterSpec>().map_err(|e| Failure::input(anyhow!("--methods: {}", e.why()))))
            .collect::<Result<_, _>>()?;
    }
    Ok(job)
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let job = job(&args)?;
    let bar = progress(1, "filter runs", global.quiet);
    let done = job
        .run(|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .map_err(|e| compare_error(e, &args))?;
    bar.finish_and_clear();
    let truths: Vec<&[f64]> = done.tests.iter().map(|t| t.truth.as_slice()).collect();
    let len = done.statics[0].len();
    let (source, setup, rows) = (&done.source, &done.setup, &done.rows);
    let text = match format(&args) {
        "json" => done.to_json_text().map_err(Failure::internal)?,
        "html" => html(source, setup, rows, &done.traces, &truths, len)?,
        _ => markdown(source, setup, rows, len),
    };
    let mut out = Output::open(args.output.as_deref())?;
    out.write_all(text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
    out.finish()
}

fn term(t: Option<Term>) -> String {
    match t {
        Some(t) if t.upper_bound_only => format!("< {:.3}", t.value),
        Some(t) => format!("{:.3} [{:.3}, {:.3}]", t.value, t.ci_low, t.ci_high),
        None => "-".into(),
    }
}

fn bw(b: Option<f64>, rate: f64) -> String {
    match b {
        Some(b) => format!("{b:.3}"),
        None => format!("> {:.0}", PROBE_TOP * rate),
    }
}

/// A ratio to raw, marked when it is worse.
fn ratio(r: Option<f64>) -> String {
    match r {
        Some(v) if v >= 1.005 => format!("{v:.2}x (worse)"),
        Some(v) => format!("{v:.2}x"),
        None => String::new(),
    }
}

fn header(source: &Source, setup: &Setup, len: usize) -> String {
    let tests: Vec<String> = source.tests.iter().map(|(_, what, _)| what.clone()).collect();
    format!(
        "{} gyros ({}) at {} Hz, {} samples at rest ({:.0} s); single gyro: {}. Filters tuned from {}; bandwidth: {} \
         (moving average: {} samples). In motion: {}. The first {} s of every output left out.",
        source.names.len(),
        source.names.join(", "),
        source.rate_hz,
        len,
        len as f64 / source.rate_hz,
        source.names[setup.single],
        if setup.calibration.is_some() && !source.simulated { "the calibration" } else { "the static data" },
        setup.bandwidth_hz.map_or("each method's own".to_string(), |b| format!("{b} Hz")),
        ma_window(setup, source.rate_hz),
        tests.join("; "),
        setup.burn_in_s
    )
}

/// The verdict: every method, at rest and in motion against raw, and the price.
fn verdict(source: &Source, rows: &[Row]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut head = vec!["signal".to_string(), "method".into(), "at rest: std vs raw".into()];
    for (name, _, _) in &source.tests {
        head.push(format!("{name}: RMSE vs raw"));
    }
    head.extend(["bandwidth at rest / in motion, Hz".into(), "delay at rest, s".into()]);
    let body = rows
        .iter()
        .filter(|r| r.method.to_string() != "raw")
        .map(|r| {
            let mut c = vec![r.signal.name().to_string(), r.method.to_string(), ratio(std_ratio(rows, r))];
            for t in 0..source.tests.len() {
                c.push(ratio(rmse_ratio(rows, r, t)));
            }
            c.push(format!(
                "{} / {}{}",
                bw(r.bandwidth_hz, source.rate_hz),
                bw(r.bandwidth_motion_hz, source.rate_hz),
                if r.causal { "" } else { " (offline)" }
            ));
            c.push(format!("{:.3}", r.delay_s));
            c
        })
        .collect();
    (head, body)
}

fn paper_cell(signal: Signal, m: &FilterSpec, on: bool) -> String {
    match paper::std_dps(signal, m) {
        Some(v) if on => format!("{v:.4}"),
        _ => "".into(),
    }
}

/// Table rows as cells: (static, one table per moving test).
fn cells(source: &Source, rows: &[Row]) -> (Vec<Vec<String>>, Vec<Vec<Vec<String>>>) {
    let rate = source.rate_hz;
    let st = rows
        .iter()
        .map(|r| {
            let flag = if r.allan_below_filter { " *" } else { "" };
            vec![
                r.signal.name().into(),
                r.method.to_string(),
                if r.causal { "yes".into() } else { "no (offline)".into() },
                format!("{:.4}", r.std_dps),
                paper_cell(r.signal, &r.method, source.paper),
                ratio(std_ratio(rows, r)),
                format!("{:+.4}", r.bias_dps),
                format!("{}{flag}", term(r.arw_deg_sqrt_h)),
                term(r.bias_instability_deg_h),
                bw(r.bandwidth_hz, rate),
                bw(r.bandwidth_motion_hz, rate),
                format!("{:.3}", r.delay_s),
            ]
        })
        .collect();
    let mv = (0..source.tests.len())
        .map(|t| {
            rows.iter()
                .map(|r| {
                    let p = match paper::dynamic_error_std(&r.method) {
                        Some(v) if source.tests[t].2 => format!("{v:.4}"),
                        _ => String::new(),
                    };
                    vec![
                        r.signal.name().into(),
                        r.method.to_string(),
                        format!("{:.4}", r.moving[t].rmse_dps),
                        ratio(rmse_ratio(rows, r, t)),
                        format!("{:.4}", r.moving[t].error_std_dps),
                        p,
                        format!("{:.3}", r.moving[t].lag_s),
                    ]
                })
                .collect()
        })
        .collect();
    (st, mv)
}

const STATIC_HEAD: [&str; 12] = [
    "signal",
    "method",
    "causal",
    "std, deg/s",
    "paper's std",
    "vs raw",
    "bias, deg/s",
    "ARW, deg/sqrt(h) [68% CI]",
    "bias instability, deg/h",
    "bandwidth at rest, Hz",
    "in motion, Hz",
    "delay, s",
];
const MOVING_HEAD: [&str; 7] =
    ["signal", "method", "RMSE, deg/s", "vs raw", "error std, deg/s", "paper's error std", "lag, s"];

fn md_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|{}\n", head.join(" | "), " --- |".repeat(head.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

fn notes(source: &Source) -> Vec<String> {
    let mut v = vec![
        "kalman and sage-husa are adaptive (docs/filters.md): a ladder of Kalman filters on the fused array, from a \
         random walk at the rest bandwidth to the sensor's own inverse, each trusted while it agrees with the next \
         wider one; the sensor's low-pass is a state, so in motion they undo its lag instead of adding their own. \
         Their price is the bandwidth at rest; in motion they open (the next column)."
            .to_string(),
        "kalman-paper and sage-husa-paper are the paper's exact forms (the rate a random walk, A = I, no sensor \
         state; Sage-Husa with its eq. (27) R update), tuned to 2 Hz: the paper's experiment, as it reads."
            .to_string(),
        "Every noise figure is bought with bandwidth: a fixed filter's std and ARW fall as its bandwidth does, and \
         its lag grows. Each row carries its measured -3 dB bandwidth and delay, at rest (a small probe) and in \
         motion (a large one); the moving average is given the adaptive filters' rest bandwidth on purpose."
            .to_string(),
        "ARW marked * was fitted at averaging times shorter than the filter's time constant 1/(2 pi bandwidth): \
         there the Allan deviation describes the filter, not the sensor (docs/model.md)."
            .to_string(),
        "The wavelet rows are offline (non-causal): they see the whole record, future included.".to_string(),
        "A ratio to raw above 1 (marked worse) means the method is worse than the raw signal on that test: the \
         raw error in motion is mostly the sensor's own low-pass lag, which only a filter that models it can undo."
            .to_string(),
    ];
    if source.paper {
        v.push(
            "Against the paper: our `paper` preset is tuned to the paper's Allan terms (ARW 0.70 deg/sqrt(h), bias \
             instability 222.79 deg/h for one gyro), and its raw std follows from them at 150 Hz; the paper's raw \
             std (0.4784 deg/s) is not consistent with its own ARW and white noise at that rate (docs/model.md), \
             so the raw rows differ. The paper's filtered figures (Sage-Husa 0.0066 deg/s on the array) come with no \
             bandwidth; the paper's improvement far beyond sqrt(N) is mostly bandwidth given away. The paper \
             prints one dynamic figure pair for single and array (a typo); it is shown beside both."
                .to_string(),
        );
    }
    if !source.simulated {
        v.push(
            "The moving tests pass each true rate through the sensor's low-pass (its bandwidth estimated from the \
             noise) and add it to this recording's own noise (each gyro's mean removed): the truth is known, the \
             noise is real."
                .to_string(),
        );
    }
    v
}

/// The paper's Table 1 layout: rows single and array, a column per method, std in deg/s
/// (the paper's beside ours on the paper preset).
fn table1(source: &Source, rows: &[Row]) -> (Vec<String>, Vec<Vec<String>>) {
    // The paper's filters beside their figures, the adaptive defaults beside them.
    let methods = ["raw", "kalman", "kalman-paper", "moving-average", "wavelet", "sage-husa", "sage-husa-paper"];
    let present: Vec<&str> = methods.into_iter().filter(|m| rows.iter().any(|r| r.method.to_string() == *m)).collect();
    let mut head = vec!["1-sigma std, deg/s".to_string()];
    head.extend(present.iter().map(|m| if *m == "raw" { "before (raw)".to_string() } else { m.to_string() }));
    let body = [Signal::Single, Signal::Array]
        .into_iter()
        .map(|sig| {
            let mut r = vec![if sig == Signal::Single { "single gyro".to_string() } else { "array".to_string() }];
            for m in &present {
                let ours = rows.iter().find(|x| x.signal == sig && x.method.to_string() == *m);
                let cell = match (ours.map(|x| x.std_dps), ours.and_then(|x| paper::std_dps(sig, &x.method))) {
                    (Some(o), Some(p)) if source.paper => format!("{o:.4} ({p:.4})"),
                    (Some(o), _) => format!("{o:.4}"),
                    (None, _) => "-".into(),
                };
                r.push(cell);
            }
            r
        })
        .collect();
    (head, body)
}

fn table1_title(source: &Source) -> &'static str {
    if source.paper { "Table 1 (ours, the paper's in brackets)" } else { "Table 1" }
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn markdown(source: &Source, setup: &Setup, rows: &[Row], len: usize) -> String {
    let (st, mv) = cells(source, rows);
    let mut s = format!("# gyroarray compare: {}\n\n{}\n\n", source.title, header(source, setup, len));
    let (vh, vb) = verdict(source, rows);
    s += "## Verdict\n\n";
    s += &md_table(&strs(&vh), &vb);
    let (h1, t1) = table1(source, rows);
    let _ = write!(s, "\n## {}\n\n", table1_title(source));
    s += &md_table(&strs(&h1), &t1);
    s += "\n## At rest\n\n";
    s += &md_table(&STATIC_HEAD, &st);
    for ((_, what, _), table) in source.tests.iter().zip(&mv) {
        let _ = write!(s, "\n## In motion: {what}\n\n");
        s += &md_table(&MOVING_HEAD, table);
    }
    s += "\n## Notes\n\n";
    for n in notes(source) {
        let _ = writeln!(s, "- {n}");
    }
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn html_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s += "</tr></thead><tbody>";
    for r in rows {
        s += "<tr>";
        for c in r {
            let class = if c.ends_with("(worse)") { " class=\"worse\"" } else { "" };
            let _ = write!(s, "<td{class}>{}</td>", esc(c));
        }
        s += "</tr>";
    }
    s + "</tbody></table>"
}

fn html(
    source: &Source,
    setup: &Setup,
    rows: &[Row],
    traces: &Traces,
    truths: &[&[f64]],
    len: usize,
) -> Result<String, Failure> {
    let (st, mv) = cells(source, rows);
    let rate = source.rate_hz;
    let burn = (setup.burn_in_s * rate) as usize;
    let plot_err = |e: String| Failure::internal(anyhow!("plot: {e}"));
    let mut figures = Vec::new();
    let allan_names: Vec<String> = traces.allan.iter().map(|(_, m, _, _)| m.to_string()).collect();
    // Three panels per signal, a few series each: the defaults, the paper's own filters, the
    // smoothers; raw (and the array's weighted mean) in each as the reference. The IEEE 952 model
    // describes a gyro's noise, so only the unfiltered signals (raw, the weighted mean) get
    // its fitted line; a filter's output is drawn as its points.
    let fused = |name: &str| matches!(name, "raw" | "average");
    let panels: [(&str, &[&str]); 3] = [
        ("the defaults", &["raw", "average", "kalman", "sage-husa"]),
        ("the paper's filters", &["raw", "average", "kalman-paper", "sage-husa-paper"]),
        ("the smoothers", &["raw", "average", "moving-average", "wavelet", "wavelet-swt"]),
    ];
    for signal in [Signal::Single, Signal::Array] {
        for (what, names) in panels {
            let series: Vec<Series<'_>> = traces
                .allan
                .iter()
                .zip(&allan_names)
                .filter(|((s, _, _, _), name)| *s == signal && names.contains(&name.as_str()))
                .map(|((_, _, c, f), name)| Series { name, curve: c, fit: f.as_ref().filter(|_| fused(name)) })
                .collect();
            // A panel with nothing but the unfiltered signals (its methods not asked for) is left out.
            if series.iter().all(|s| fused(s.name)) {
                continue;
            }
            let title = format!("Allan deviation at rest, {} signal: {what}", signal.name());
            let svg = allan_svg(&series, &title, "OADEV, deg/s").map_err(plot_err)?;
            let caption = format!(
                "Allan deviation at rest of the {} signal and of {what} on it. Dots: the deviation at each \
                 averaging time with its confidence interval; lines: the fitted IEEE 952 noise model of the \
                 unfiltered signals (a filter's output is not such a noise, so it has its points only); dashed: \
                 the slope guides of angle random walk, bias instability and rate random walk. Lower is less \
                 noise: a filter lowers the short-tau end (white noise) and cannot lower the floor (bias \
                 instability).",
                signal.name()
            );
            figures.push((svg, caption));
        }
    }
    // Each moving test: the array's error after the burn-in, 20 s of the sine, 3 s of a
    // broadband motion (so that its cycles can be told apart). A method whose error dwarfs
    // the raw signal's (more than 10x its RMS) would flatten every other line to zero: it is
    // left out and named in the title (its figures are in the tables).
    let names: Vec<String> = traces.moving_out.iter().map(|(_, m, _, _)| m.to_string()).collect();
    for (t, ((test, what, _), truth)) in source.tests.iter().zip(truths).enumerate() {
        let secs = if test == "sine" { 20.0 } else { 3.0 };
        let span = burn..(burn + (secs * rate) as usize).min(truth.len());
        let rms = |y: &[f64]| {
            (span.clone().map(|k| (y[k] - truth[k]).powi(2)).sum::<f64>() / span.len().max(1) as f64).sqrt()
        };
        let chosen: Vec<(&String, &Vec<f64>)> = traces
            .moving_out
            .iter()
            .zip(&names)
            .filter(|((s, _, k, _), name)| {
                *s == Signal::Array
                    && *k == t
                    && matches!(name.as_str(), "raw" | "kalman" | "sage-husa" | "kalman-paper")
            })
            .map(|((_, _, _, y), name)| (name, y))
            .collect();
        let raw_rms = chosen.iter().find(|(n, _)| n.as_str() == "raw").map_or(f64::INFINITY, |(_, y)| rms(y));
        let (shown, off): (Vec<_>, Vec<_>) = chosen.into_iter().partition(|(_, y)| rms(y) <= 10.0 * raw_rms);
        let lines: Vec<Line<'_>> = shown
            .into_iter()
            .map(|(name, y)| Line {
                name,
                points: span.clone().map(|k| (k as f64 / rate, y[k] - truth[k])).collect(),
                joined: true,
                faint: false,
            })
            .collect();
        let mut title = format!("In motion ({test}), array: output minus truth");
        if !off.is_empty() {
            let off: Vec<&str> = off.iter().map(|(n, _)| n.as_str()).collect();
            title += &format!("; off scale: {}", off.join(", "));
        }
        let caption = format!(
            "In motion ({test}): each method's output minus the true rate on the array, over {secs} s after the \
             {} s burn-in. The nearer zero, the better; the raw line is the fused signal unfiltered. A method whose \
             error exceeds ten times the raw signal's is left out of the plot (named in its title; its figures are \
             in the tables); a method whose line lies on another's is drawn dashed and named (on ...).",
            setup.burn_in_s
        );
        let caption = if test == "one bad gyro" {
            format!(
                "{caption} The test: {what}. Every method, the raw line too, sees the array through the fault screen, \
                 which sets that gyro aside from the sample it sticks: the lines go on as before it."
            )
        } else {
            caption
        };
        figures.push((xy_svg(&lines, &title, "time, s", "error, deg/s", false).map_err(plot_err)?, caption));
    }
    // The trade-off at rest: static std against the bandwidth at rest.
    let nyq = PROBE_TOP * rate;
    let trade_names: Vec<String> = setup.methods.iter().map(|m| format!("{m} (single, array)")).collect();
    let trade: Vec<Line<'_>> = setup
        .methods
        .iter()
        .zip(&trade_names)
        .map(|(m, name)| Line {
            name,
            points: rows
                .iter()
                .filter(|r| r.method == *m)
                .map(|r| (r.bandwidth_hz.unwrap_or(nyq), r.std_dps))
                .collect(),
            joined: true,
            faint: false,
        })
        .collect();
    figures.push((
        xy_svg(
            &trade,
            "Noise against bandwidth at rest: each method's single-gyro and array points, joined",
            &format!("measured -3 dB bandwidth at rest, Hz (above the probe: plotted at {PROBE_TOP} fs)"),
            "static std, deg/s",
            true,
        )
        .map_err(plot_err)?,
        "The trade-off at rest, both axes logarithmic: each method's static 1-sigma std against the -3 dB \
         bandwidth it leaves, its single-gyro point (upper) joined to its array point (lower). Down is less \
         noise, right is more of the signal kept; a method with no measurable roll-off is plotted at the probe's \
         top frequency."
            .to_string(),
    ));
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>gyroarray compare</title><style>\
         body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
         table{border-collapse:collapse;margin:1em 0;font-size:0.9em}th,td{border:1px solid #bbb;padding:4px 8px;text-align:right}\
         th{background:#eef}td:nth-child(-n+2){text-align:left}td.worse{background:#fdd}figure{margin:1.5em 0}figcaption{font-size:0.9em;color:#444;max-width:60em}svg{max-width:100%;height:auto}\
         </style></head><body>",
    );
    let _ = write!(s, "<h1>gyroarray compare: {}</h1><p>{}</p>", esc(&source.title), esc(&header(source, setup, len)));
    let (vh, vb) = verdict(source, rows);
    s += "<h2>Verdict</h2>";
    s += &html_table(&strs(&vh), &vb);
    let (h1, t1) = table1(source, rows);
    let _ = write!(s, "<h2>{}</h2>", table1_title(source));
    s += &html_table(&strs(&h1), &t1);
    s += "<h2>At rest</h2>";
    s += &html_table(&STATIC_HEAD, &st);
    for ((_, what, _), table) in source.tests.iter().zip(&mv) {
        let _ = write!(s, "<h2>In motion: {}</h2>", esc(what));
        s += &html_table(&MOVING_HEAD, table);
    }
    s += "<h2>Figures</h2>";
    for (k, (f, caption)) in figures.iter().enumerate() {
        let _ = write!(s, "<figure>{f}<figcaption>Figure {}. {}</figcaption></figure>", k + 1, esc(caption));
    }
    s += "<h2>Notes</h2><ul>";
    for n in notes(source) {
        let _ = write!(s, "<li>{}</li>", esc(&n));
    }
    s += "</ul></body></html>\n";
    Ok(s)
}
