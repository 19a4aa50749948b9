//! `gyroarray compare`: every method on the single gyro and on the array, static and moving,
//! with what each costs in bandwidth and delay; markdown, JSON or a self-contained HTML report.

use crate::output::{Output, progress};
use crate::plot::{Line, Series, allan_svg, xy_svg};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::allan::Term;
use gyroarray::experiment::{Data, Row, Setup, Signal, Traces, compare, ma_window, paper};
use gyroarray::filter::FilterSpec;
use gyroarray::metrics::PROBE_TOP;
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig, presets};
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;

#[derive(ClapArgs)]
#[command(after_help = "\
With no FILE it runs on a simulation, by default the paper's 4-gyro MPU-6050 array (150 Hz,
72,000 samples): static, and again with the true rate 20 sin(0.628 t) deg/s. On a FILE (a
static recording) the moving test adds that sine to the recording's own noise; --moving takes
it from a recording with a `truth` column instead. The filters
are tuned from the static data; the bandwidth and delay are measured with a multi-tone probe
over the data's noise, through the same path as the data.

Examples:
  gyroarray compare
  gyroarray compare --format html -o report.html
  gyroarray compare --simulate mpu6050 --methods raw,kalman,sage-husa --format json
  gyroarray compare kth_static.csv --single imu6_gz_dps")]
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
    /// The single gyro: a column name or 1-based index (default: the first column).
    #[arg(long, value_name = "COL")]
    single: Option<String>,
    /// Methods, comma-separated: raw, average, kalman, moving-average, wavelet, wavelet-swt,
    /// sage-husa (default: all).
    #[arg(long, value_name = "LIST")]
    methods: Option<String>,
    /// The moving test's true rate, AMPLITUDE_DPS:FREQUENCY_HZ.
    #[arg(long, default_value = "20:0.1", value_name = "A:F")]
    sine: String,
    /// The moving test from a recording instead: a CSV with the same gyro columns and a
    /// column `truth` (deg/s), e.g. from `gyroarray simulate --profile ...` or a rate table.
    #[arg(long, value_name = "FILE.csv")]
    moving: Option<PathBuf>,
    /// Bandwidth the Kalman-type filters are tuned to (and the moving average's), Hz.
    #[arg(long, default_value_t = gyroarray::filter::DEFAULT_BANDWIDTH_HZ, value_name = "HZ")]
    bandwidth: f64,
    /// Output format.
    #[arg(long, default_value = "markdown", value_parser = ["markdown", "json", "html"])]
    format: String,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
}

/// What was compared, for the report's header.
struct Source {
    title: String,
    names: Vec<String>,
    rate_hz: f64,
    paper: bool,
    /// The moving test is the paper's (its preset and its sine).
    paper_moving: bool,
    simulated: bool,
}

fn sine(args: &Args) -> Result<(f64, f64), Failure> {
    let bad =
        || Failure::input(anyhow!("--sine: expected AMPLITUDE_DPS:FREQUENCY_HZ, e.g. 20:0.1, got `{}`", args.sine));
    let (a, f) = args.sine.split_once(':').ok_or_else(bad)?;
    let (a, f): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, f.trim().parse().map_err(|_| bad())?);
    if !(a.is_finite() && f.is_finite() && f > 0.0) {
        return Err(bad());
    }
    Ok((a, f))
}

fn sim_config(name: &str) -> Result<SimConfig, Failure> {
    if name.ends_with(".toml") {
        return Ok(gyroarray_io::load_sim_config(std::path::Path::new(name))?);
    }
    presets::preset(name).map_err(|e| Failure::input(anyhow!("--simulate: {}", e.why())))
}

type Channels = (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>);

fn load(args: &Args) -> Result<(Source, Channels), Failure> {
    let (amp, freq) = sine(args)?;
    if let Some(file) = &args.file {
        if args.simulate.is_some() {
            return Err(Failure::input(anyhow!("give a FILE or --simulate, not both")));
        }
        let mut rec = crate::input::read_recording(crate::input::open(file)?, &args.input, &args.raw)?;
        if !crate::input::apply_gaps(&mut rec, &args.input)?.is_empty() {
            return Err(Failure::input(anyhow!(
                "{}: compare needs one stretch without gaps: give --gaps interpolate",
                file.display()
            )));
        }
        let len = rec.channels[0].len();
        let truth: Vec<f64> =
            (0..len).map(|k| amp * (2.0 * std::f64::consts::PI * freq * k as f64 / rec.rate_hz).sin()).collect();
        let dynamic = rec
            .channels
            .iter()
            .map(|c| {
                let m = gyroarray::metrics::mean(c);
                c.iter().zip(&truth).map(|(v, t)| v - m + t).collect()
            })
            .collect();
        let source = Source {
            title: rec.source.display().to_string(),
            names: rec.names.clone(),
            rate_hz: rec.rate_hz,
            paper: false,
            paper_moving: false,
            simulated: false,
        };
        return Ok((source, (rec.channels, dynamic, truth)));
    }
    let name = args.simulate.clone().unwrap_or_else(|| "paper".into());
    let cfg = sim_config(&name)?;
    let sim = ArraySim::new(&cfg).map_err(|e| Failure::input(anyhow!("--simulate {name}: {e}")))?;
    let st = sim.generate(args.seed);
    let mut moving = cfg.clone();
    moving.profile =
        Some(ProfileSpec::Sine { amplitude_dps: amp, frequency_hz: freq, phase_deg: 0.0, offset_dps: 0.0 });
    let dy =
        ArraySim::new(&moving).map_err(|e| Failure::input(anyhow!("--simulate {name}: {e}")))?.generate(args.seed + 1);
    let n = st.gyros;
    let source = Source {
        title: format!("simulation `{name}` (seed {})", args.seed),
        names: (1..=n).map(|i| format!("gyro_{i}")).collect(),
        rate_hz: st.rate_hz,
        paper: name == "paper",
        paper_moving: name == "paper" && (amp, freq) == (20.0, 0.1),
        simulated: true,
    };
    Ok((source, ((0..n).map(|i| st.column(i)).collect(), (0..n).map(|i| dy.column(i)).collect(), dy.truth)))
}

fn setup(args: &Args, names: &[String]) -> Result<Setup, Failure> {
    let mut s = Setup::default();
    s.bandwidth_hz = args.bandwidth;
    if !(args.bandwidth.is_finite() && args.bandwidth > 0.0) {
        return Err(Failure::input(anyhow!("--bandwidth: a frequency > 0 Hz expected")));
    }
    if let Some(list) = &args.methods {
        s.methods = list
            .split(',')
            .map(|m| m.trim().parse::<FilterSpec>().map_err(|e| Failure::input(anyhow!("--methods: {}", e.why()))))
            .collect::<Result<_, _>>()?;
    }
    if let Some(col) = &args.single {
        s.single = match names.iter().position(|n| n == col) {
            Some(i) => i,
            None => match col.parse::<usize>() {
                Ok(i) if (1..=names.len()).contains(&i) => i - 1,
                _ => {
                    return Err(Failure::input(anyhow!(
                        "--single: no column `{col}`; one of {} or 1..={}",
                        names.join(", "),
                        names.len()
                    )));
                }
            },
        };
    }
    Ok(s)
}

/// The moving recording of --moving: its gyro columns (as the static ones) and its truth.
/// The input is read once (it may be stdin) and its columns picked twice from memory.
fn moving(path: &std::path::Path, args: &Args, gyros: usize, rate: f64) -> Result<(Vec<Vec<f64>>, Vec<f64>), Failure> {
    use std::io::Read;
    let (name, mut reader, _) = crate::input::open(path)?;
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).map_err(|e| Failure::input(anyhow!("{}: {e}", name.display())))?;
    let mut opts = args.input.options();
    let size = Some(bytes.len() as u64);
    let rec = crate::input::usable(gyroarray_io::read_csv_sized(&bytes[..], &name, &opts, size)?, name.clone())?;
    opts.columns = gyroarray_io::Columns::Named(vec!["truth".into()]);
    let truth = gyroarray_io::read_csv(&bytes[..], &name, &opts)?;
    if rec.channels.len() != gyros {
        return Err(Failure::input(anyhow!(
            "--moving {}: {} gyro columns, the static data has {gyros}",
            name.display(),
            rec.channels.len()
        )));
    }
    if (rec.rate_hz - rate).abs() > 1e-6 * rate {
        return Err(Failure::input(anyhow!(
            "--moving {}: {} Hz, the static data is at {rate} Hz",
            name.display(),
            rec.rate_hz
        )));
    }
    let truth = truth.channels.into_iter().next().unwrap_or_default();
    Ok((rec.channels, truth))
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let (mut source, (st, mut dy, mut truth)) = load(&args)?;
    if let Some(path) = &args.moving {
        (dy, truth) = moving(path, &args, st.len(), source.rate_hz)?;
        source.paper_moving = false;
    }
    let setup = setup(&args, &source.names)?;
    let s: Vec<&[f64]> = st.iter().map(Vec::as_slice).collect();
    let d: Vec<&[f64]> = dy.iter().map(Vec::as_slice).collect();
    let data = Data::new(source.rate_hz, &s, &d, &truth);
    let bar = progress(1, "filter runs", global.quiet);
    let (rows, traces) = compare(&setup, &data, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .map_err(|e| Failure::input(anyhow::Error::new(e).context(source.title.clone())))?;
    bar.finish_and_clear();
    let text = match args.format.as_str() {
        "json" => {
            let mut t = serde_json::to_string_pretty(&json(&source, &rows)).map_err(Failure::internal)?;
            t.push('\n');
            t
        }
        "html" => html(&source, &setup, &rows, &traces, &truth, st[0].len())?,
        _ => markdown(&source, &setup, &rows, st[0].len()),
    };
    let mut out = Output::open(args.output.as_deref())?;
    out.write_all(text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
    out.finish()
}

#[derive(Serialize)]
struct JsonRow {
    signal: &'static str,
    method: String,
    /// Static rows: the output's 1-sigma std; dynamic rows: null.
    std_dps: Option<f64>,
    bias_dps: Option<f64>,
    /// Dynamic rows: against the truth; static rows: null.
    rmse_dps: Option<f64>,
    error_std_dps: Option<f64>,
    lag_s: Option<f64>,
    arw_deg_sqrt_h: Option<f64>,
    arw_ci_deg_sqrt_h: Option<[f64; 2]>,
    arw_upper_bound_only: Option<bool>,
    bias_instability_deg_h: Option<f64>,
    bias_instability_ci_deg_h: Option<[f64; 2]>,
    allan_below_filter: Option<bool>,
    bandwidth_hz: Option<f64>,
    delay_s: f64,
    causal: bool,
}

#[derive(Serialize)]
struct Json {
    schema: &'static str,
    rate_hz: f64,
    #[serde(rename = "static")]
    static_rows: Vec<JsonRow>,
    dynamic: Vec<JsonRow>,
}

fn json(source: &Source, rows: &[Row]) -> Json {
    let row = |r: &Row, moving: bool| JsonRow {
        signal: r.signal.name(),
        method: r.method.to_string(),
        std_dps: (!moving).then_some(r.std_dps),
        bias_dps: (!moving).then_some(r.bias_dps),
        rmse_dps: moving.then_some(r.rmse_dps),
        error_std_dps: moving.then_some(r.error_std_dps),
        lag_s: moving.then_some(r.lag_s),
        arw_deg_sqrt_h: r.arw_deg_sqrt_h.filter(|_| !moving).map(|t| t.value),
        arw_ci_deg_sqrt_h: r.arw_deg_sqrt_h.filter(|_| !moving).map(|t| [t.ci_low, t.ci_high]),
        arw_upper_bound_only: r.arw_deg_sqrt_h.filter(|_| !moving).map(|t| t.upper_bound_only),
        bias_instability_deg_h: r.bias_instability_deg_h.filter(|_| !moving).map(|t| t.value),
        bias_instability_ci_deg_h: r.bias_instability_deg_h.filter(|_| !moving).map(|t| [t.ci_low, t.ci_high]),
        allan_below_filter: (!moving).then_some(r.allan_below_filter),
        bandwidth_hz: r.bandwidth_hz,
        delay_s: r.delay_s,
        causal: r.causal,
    };
    Json {
        schema: "gyroarray.compare/1",
        rate_hz: source.rate_hz,
        static_rows: rows.iter().map(|r| row(r, false)).collect(),
        dynamic: rows.iter().map(|r| row(r, true)).collect(),
    }
}

fn term(t: Option<Term>) -> String {
    match t {
        Some(t) if t.upper_bound_only => format!("< {:.3}", t.value),
        Some(t) => format!("{:.3} [{:.3}, {:.3}]", t.value, t.ci_low, t.ci_high),
        None => "-".into(),
    }
}

fn bw(r: &Row, nyquist: f64) -> String {
    match r.bandwidth_hz {
        Some(b) => format!("{b:.3}"),
        None => format!("> {:.0}", PROBE_TOP * 2.0 * nyquist),
    }
}

fn header(source: &Source, setup: &Setup, len: usize) -> String {
    format!(
        "{} gyros ({}) at {} Hz, {} samples ({:.0} s); single gyro: {}. Filters tuned from the static data to a {} Hz \
         bandwidth (moving average: {} samples); the first {} s of every output left out.",
        source.names.len(),
        source.names.join(", "),
        source.rate_hz,
        len,
        len as f64 / source.rate_hz,
        source.names[setup.single],
        setup.bandwidth_hz,
        ma_window(setup, source.rate_hz),
        setup.burn_in_s
    )
}

fn paper_cell(signal: Signal, m: &FilterSpec, on: bool) -> String {
    match paper::std_dps(signal, m) {
        Some(v) if on => format!("{v:.4}"),
        _ => "".into(),
    }
}

/// Table rows as cells: (static, dynamic).
fn cells(source: &Source, rows: &[Row]) -> (Vec<Vec<String>>, Vec<Vec<String>>) {
    let raw = |s: Signal| rows.iter().find(|r| r.signal == s && r.method.to_string() == "raw").map(|r| r.std_dps);
    let nyq = source.rate_hz / 2.0;
    let st = rows
        .iter()
        .map(|r| {
            let imp = raw(r.signal).map(|v| format!("{:.1}x", v / r.std_dps)).unwrap_or_default();
            let flag = if r.allan_below_filter { " *" } else { "" };
            vec![
                r.signal.name().into(),
                r.method.to_string(),
                if r.causal { "yes".into() } else { "no (offline)".into() },
                format!("{:.4}", r.std_dps),
                paper_cell(r.signal, &r.method, source.paper),
                imp,
                format!("{:+.4}", r.bias_dps),
                format!("{}{flag}", term(r.arw_deg_sqrt_h)),
                term(r.bias_instability_deg_h),
                bw(r, nyq),
                format!("{:.3}", r.delay_s),
            ]
        })
        .collect();
    let dy = rows
        .iter()
        .map(|r| {
            let p = match paper::dynamic_error_std(&r.method) {
                Some(v) if source.paper_moving => format!("{v:.4}"),
                _ => String::new(),
            };
            vec![
                r.signal.name().into(),
                r.method.to_string(),
                format!("{:.4}", r.rmse_dps),
                format!("{:.4}", r.error_std_dps),
                p,
                format!("{:.3}", r.lag_s),
                bw(r, nyq),
            ]
        })
        .collect();
    (st, dy)
}

const STATIC_HEAD: [&str; 11] = [
    "signal",
    "method",
    "causal",
    "std, deg/s",
    "paper's std",
    "vs raw",
    "bias, deg/s",
    "ARW, deg/sqrt(h) [68% CI]",
    "bias instability, deg/h",
    "-3 dB bandwidth, Hz",
    "delay, s",
];
const DYNAMIC_HEAD: [&str; 7] =
    ["signal", "method", "RMSE, deg/s", "error std, deg/s", "paper's error std", "lag, s", "-3 dB bandwidth, Hz"];

fn md_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|{}\n", head.join(" | "), " --- |".repeat(head.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

fn notes(source: &Source) -> Vec<String> {
    let mut v = vec![
        "Every noise figure is bought with bandwidth: a filter's std and ARW fall as its bandwidth does. The paper \
         reports none; here each row carries its measured -3 dB bandwidth and delay, so methods can be compared at \
         equal bandwidth (the moving average is given the Kalman filters' bandwidth on purpose)."
            .to_string(),
        "ARW marked * was fitted at averaging times shorter than the filter's time constant 1/(2 pi bandwidth): \
         there the Allan deviation describes the filter, not the sensor (MODEL.md section 5)."
            .to_string(),
        "The wavelet rows are offline (non-causal): they see the whole record, future included.".to_string(),
        "Sage-Husa on a single gyro has no redundancy to tell noise from motion: its R estimate takes the tracking \
         error for noise, R grows and the filter slows (see its bandwidth, and its error on the moving test). On the \
         array the default R update uses only the differences between gyros, which motion does not reach."
            .to_string(),
    ];
    if source.paper {
        v.push(
            "Against the paper: our `paper` preset is tuned to the paper's Allan terms (ARW 0.70 deg/sqrt(h), bias \
             instability 222.79 deg/h for one gyro), and its raw std follows from them at 150 Hz; the paper's raw \
             std (0.4784 deg/s) is not consistent with its own ARW and white noise at that rate (MODEL.md section 6), \
             so the raw rows differ. The paper's filtered figures (Sage-Husa 0.0066 deg/s on the array) come with no \
             bandwidth; ours are at the stated bandwidth, and the paper's improvement far beyond sqrt(N) is mostly \
             bandwidth given away (MODEL.md section 2). The paper prints one dynamic figure pair for single and array \
             (a typo); it is shown beside both."
                .to_string(),
        );
    }
    if !source.simulated {
        v.push(
            "The moving test adds the sine to this recording's own noise (each gyro's mean removed): the truth is \
             known, the noise is real."
                .to_string(),
        );
    }
    v
}

/// The paper's Table 1 layout: rows single and array, a column per method, std in deg/s
/// (the paper's beside ours on the paper preset).
fn table1(source: &Source, rows: &[Row]) -> (Vec<String>, Vec<Vec<String>>) {
    let methods = ["raw", "kalman", "moving-average", "wavelet", "sage-husa"];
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

fn markdown(source: &Source, setup: &Setup, rows: &[Row], len: usize) -> String {
    let (st, dy) = cells(source, rows);
    let mut s = format!("# gyroarray compare: {}\n\n{}\n\n", source.title, header(source, setup, len));
    let (h1, t1) = table1(source, rows);
    let _ = write!(s, "## {}\n\n", table1_title(source));
    s += &md_table(&h1.iter().map(String::as_str).collect::<Vec<_>>(), &t1);
    s += "\n## Static\n\n";
    s += &md_table(&STATIC_HEAD, &st);
    s += "\n## Moving\n\n";
    s += &md_table(&DYNAMIC_HEAD, &dy);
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
            let _ = write!(s, "<td>{}</td>", esc(c));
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
    truth: &[f64],
    len: usize,
) -> Result<String, Failure> {
    let (st, dy) = cells(source, rows);
    let rate = source.rate_hz;
    let burn = (setup.burn_in_s * rate) as usize;
    let mut figures = Vec::new();
    let allan_names: Vec<String> = traces.allan.iter().map(|(_, m, _, _)| m.to_string()).collect();
    for signal in [Signal::Single, Signal::Array] {
        let series: Vec<Series<'_>> = traces
            .allan
            .iter()
            .zip(&allan_names)
            .filter(|((s, _, _, _), _)| *s == signal)
            .map(|((_, _, c, f), name)| Series { name, curve: c, fit: f.as_ref() })
            .collect();
        let svg = allan_svg(&series, &format!("Allan deviation, {} signal, static", signal.name()), "OADEV, deg/s")
            .map_err(|e| Failure::internal(anyhow!("plot: {e}")))?;
        figures.push(svg);
    }
    // Time series: the first 20 s of the moving test after the burn-in.
    let span = burn..(burn + (20.0 * rate) as usize).min(truth.len());
    let t = |k: usize| k as f64 / rate;
    let dynamic_names: Vec<String> = traces.dynamic_out.iter().map(|(_, m, _)| m.to_string()).collect();
    let mut lines = Vec::new();
    for ((s, _, y), name) in traces.dynamic_out.iter().zip(&dynamic_names) {
        if *s == Signal::Array && matches!(name.as_str(), "raw" | "kalman" | "wavelet" | "sage-husa") {
            lines.push(Line { name, points: span.clone().map(|k| (t(k), y[k] - truth[k])).collect(), joined: true });
        }
    }
    figures.push(
        xy_svg(
            &lines,
            "Moving test, array: output minus truth (lag shows as a sine)",
            "time, s",
            "error, deg/s",
            false,
        )
        .map_err(|e| Failure::internal(anyhow!("plot: {e}")))?,
    );
    // The trade-off: static std against bandwidth.
    let nyq = PROBE_TOP * rate;
    let names: Vec<String> = setup.methods.iter().map(|m| format!("{m} (single, array)")).collect();
    let trade: Vec<Line<'_>> = setup
        .methods
        .iter()
        .zip(&names)
        .map(|(m, name)| Line {
            name,
            points: rows
                .iter()
                .filter(|r| r.method == *m)
                .map(|r| (r.bandwidth_hz.unwrap_or(nyq), r.std_dps))
                .collect(),
            joined: true,
        })
        .collect();
    figures.push(
        xy_svg(
            &trade,
            "Noise against bandwidth: each method's single-gyro and array points, joined",
            &format!("measured -3 dB bandwidth, Hz (above the probe: plotted at {PROBE_TOP} fs)"),
            "static std, deg/s",
            true,
        )
        .map_err(|e| Failure::internal(anyhow!("plot: {e}")))?,
    );
    let mut labels = String::new();
    for r in rows {
        let _ = write!(
            labels,
            "<li>{} {}: {:.4} deg/s at {}</li>",
            r.signal.name(),
            r.method,
            r.std_dps,
            r.bandwidth_hz.map_or(format!("&gt; {nyq:.0} Hz"), |b| format!("{b:.3} Hz"))
        );
    }
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>gyroarray compare</title><style>\
         body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
         table{border-collapse:collapse;margin:1em 0;font-size:0.9em}th,td{border:1px solid #bbb;padding:4px 8px;text-align:right}\
         th{background:#eef}td:nth-child(-n+2){text-align:left}figure{margin:1.5em 0}svg{max-width:100%;height:auto}\
         </style></head><body>",
    );
    let _ = write!(s, "<h1>gyroarray compare: {}</h1><p>{}</p>", esc(&source.title), esc(&header(source, setup, len)));
    let (h1, t1) = table1(source, rows);
    let _ = write!(s, "<h2>{}</h2>", table1_title(source));
    s += &html_table(&h1.iter().map(String::as_str).collect::<Vec<_>>(), &t1);
    s += "<h2>Static</h2>";
    s += &html_table(&STATIC_HEAD, &st);
    s += "<h2>Moving</h2>";
    s += &html_table(&DYNAMIC_HEAD, &dy);
    s += "<h2>Figures</h2>";
    for f in &figures {
        let _ = write!(s, "<figure>{f}</figure>");
    }
    let _ = write!(s, "<details><summary>Trade-off points</summary><ul>{labels}</ul></details>");
    s += "<h2>Notes</h2><ul>";
    for n in notes(source) {
        let _ = write!(s, "<li>{}</li>", esc(&n));
    }
    s += "</ul></body></html>\n";
    Ok(s)
}
