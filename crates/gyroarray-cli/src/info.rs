//! `gyroarray info`: what a recording holds, read in one streaming pass.

use crate::output::Output;
use crate::{Failure, Global};
use clap::Args as ClapArgs;
use gyroarray::metrics::RunningStats as Column;
use gyroarray_io::{TimeSteps, for_each_csv_row, for_each_raw};
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;

#[derive(ClapArgs)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
Reads the file once, streaming (memory does not grow with it), and reports its columns, the
sample rate and the jitter of the time stamps, gaps, and per column the range, mean, std and
signs of saturation (samples stuck at the extreme value in runs).

Examples:
  gyroarray info log.csv
  gyroarray info imu0/data.csv --format json
  gyroarray info gyro.bin --input-format f64 --channels 3 --rate 100"
)]
pub struct Args {
    /// Input file (`-` for stdin): CSV, or raw f64 with --input-format f64.
    file: PathBuf,
    #[command(flatten)]
    input: crate::input::CsvArgs,
    #[command(flatten)]
    raw: crate::input::RawArgs,
    /// Output format.
    #[arg(long, default_value = "text", value_parser = ["text", "json"])]
    format: String,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
    /// The columns' figures over this stretch only (the rate and time steps stay the whole
    /// file's).
    #[command(flatten)]
    stretch: crate::input::StretchArgs,
}

#[derive(Serialize)]
struct JsonColumn {
    name: String,
    /// What the column holds, from its name: gyro, accelerometer, magnetometer,
    /// temperature, time, truth, other, unknown (read as a rate when no column says gyro).
    role: &'static str,
    /// x, y or z, when the name gives it (or `--map` maps the column to it).
    axis: Option<&'static str>,
    /// The `--map` entry's axis that column reads (`-x`: negated; its values are shown
    /// turned), when it is mapped.
    #[serde(skip_serializing_if = "Option::is_none")]
    mapped: Option<String>,
    /// Whether `--columns all` reads it (in denoise, compare, allan, ...).
    read_as_rate: bool,
    /// The unit of the figures: deg/s for a rate (after --units and --scale), else as in
    /// the file.
    unit: &'static str,
    /// Over the samples present (null when every sample is missing).
    min: f64,
    max: f64,
    mean: f64,
    std: f64,
    /// Missing samples (empty, NaN or infinite cells read with --missing skip).
    missing: u64,
    /// Samples at the max (or min) when it is held for 3 samples or more in a row.
    saturated_high: u64,
    saturated_low: u64,
}

#[derive(Serialize)]
struct JsonSteps {
    mean_s: f64,
    min_s: f64,
    max_s: f64,
    jitter_std_s: f64,
    gaps: usize,
    first_gap_line: Option<u64>,
    gap_time_s: f64,
}

#[derive(Serialize)]
struct JsonInfo {
    schema: &'static str,
    file: String,
    units: &'static str,
    samples: u64,
    rate_hz: f64,
    duration_s: f64,
    time_steps: Option<JsonSteps>,
    columns: Vec<JsonColumn>,
}

/// A run this long at an extreme counts as saturation.
const SATURATION_RUN: u64 = 3;

fn column_json(name: &str, kind: gyroarray_io::ColumnKind, rate: bool, c: &Column) -> JsonColumn {
    JsonColumn {
        name: name.to_string(),
        role: kind.role.as_str(),
        axis: kind.axis.map(|a| a.as_str()),
        mapped: None,
        read_as_rate: rate,
        unit: if kind.role.may_be_rate() { "deg/s" } else { "as in the file" },
        min: c.min(),
        max: c.max(),
        mean: c.mean(),
        std: c.std(),
        missing: c.missing(),
        saturated_high: c.held_at_max(SATURATION_RUN),
        saturated_low: c.held_at_min(SATURATION_RUN),
    }
}

pub fn run(args: Args, _global: &Global) -> Result<(), Failure> {
    let stretch = args.stretch.window()?;
    let (kind, input) = args.raw.kind(crate::input::open(&args.file)?)?;
    let name = input.name.clone();
    let (names, cols, rate, samples, steps): (Vec<String>, Vec<Column>, f64, u64, Option<TimeSteps>) =
        if kind.is_message_log() {
            // Message logs are assembled whole (aligned across topics), then summarised.
            let mut rec = crate::input::read_recording(input, &args.input, &args.raw)?;
            if args.stretch.given() {
                let (from, to) = args.stretch.of(&rec)?;
                rec.crop(from, to);
            }
            let cols: Vec<Column> = rec
                .channels
                .iter()
                .map(|c| {
                    let mut col = Column::default();
                    c.iter().for_each(|&v| col.push(v));
                    col
                })
                .collect();
            let n = rec.channels.first().map_or(0, Vec::len) as u64;
            (rec.names, cols, rec.rate_hz, n, rec.steps)
        } else if let Some(format) = kind.raw() {
            let reader = input.reader;
            let rate = args.raw.rate(&args.input)?;
            let n = args.raw.channels;
            let mut cols = vec![Column::default(); n];
            let scale = args.input.scale();
            let (mut seen, mut kept) = (vec![0u64; n], 0u64);
            for_each_raw(reader, &name, n, format, |c, v| {
                if stretch.keeps(seen[c] as f64 / rate) {
                    cols[c].push(v * scale);
                    kept += u64::from(c == 0);
                }
                seen[c] += 1;
            })?;
            ((1..=n).map(|i| format!("ch{i}")).collect(), cols, rate, kept, None)
        } else {
            let mut cols: Vec<Column> = Vec::new();
            // Every column, each with its role, unless --columns or --axis pick.
            let mut opts = args.input.options();
            if opts.columns == gyroarray_io::Columns::All {
                opts.columns = gyroarray_io::Columns::Every;
            }
            let (mut k, mut kept) = (0u64, 0u64);
            let info = for_each_csv_row(
                input.reader,
                &name,
                &opts,
                |_, _| (),
                |t, row| {
                    if cols.is_empty() {
                        cols = vec![Column::default(); row.len()];
                    }
                    // Without a time column the row's time is its index over --rate.
                    let at = if t.is_finite() { t } else { args.input.rate.map_or(f64::NAN, |r| k as f64 / r) };
                    k += 1;
                    if !stretch.keeps(at) {
                        return;
                    }
                    kept += 1;
                    for (c, &v) in cols.iter_mut().zip(row) {
                        c.push(v);
                    }
                },
            )?;
            for note in &info.notes {
                crate::output::note(&format!("{}: {note}", name.display()));
            }
            (info.names, cols, info.rate_hz, kept, info.steps)
        };
    if args.stretch.given() && samples == 0 {
        return Err(Failure::input(anyhow::anyhow!(stretch.empty(&name.display().to_string()))));
    }
    let info = JsonInfo {
        schema: "gyroarray.info/1",
        file: name.display().to_string(),
        units: "deg/s",
        samples,
        rate_hz: rate,
        // The span of the stamps (gaps included); without stamps, the samples at the rate.
        duration_s: steps.as_ref().map_or(samples.saturating_sub(1) as f64 / rate, TimeSteps::span_s),
        time_steps: steps.map(|s| JsonSteps {
            mean_s: s.mean_s,
            min_s: s.min_s,
            max_s: s.max_s,
            jitter_std_s: s.std_s,
            gaps: s.gaps,
            first_gap_line: s.first_gap_line,
            gap_time_s: s.gap_time_s,
        }),
        columns: {
            // The channels of a message log or a raw file are gyro axes.
            let kind = |n: &str| {
                if kind.is_text() {
                    gyroarray_io::classify(n)
                } else {
                    gyroarray_io::ColumnKind::new(gyroarray_io::Role::Gyro, gyroarray_io::classify(n).axis)
                }
            };
            let mut kinds: Vec<gyroarray_io::ColumnKind> = names.iter().map(|n| kind(n)).collect();
            let map = args.input.map();
            gyroarray_io::map_kinds(&names, &mut kinds, map);
            let read = gyroarray_io::rate_columns(&kinds, |_| true);
            names
                .iter()
                .zip(&cols)
                .enumerate()
                .map(|(i, (n, c))| {
                    let mut col = column_json(n, kinds[i], read.contains(&i), c);
                    col.mapped = map
                        .iter()
                        .find(|m| m.column == *n)
                        .map(|m| format!("{}{}", if m.negated { "-" } else { "" }, m.axis));
                    col
                })
                .collect()
        },
    };
    let text = if args.format == "json" {
        serde_json::to_string_pretty(&info).map_err(Failure::internal)? + "\n"
    } else {
        text(&info)
    };
    let mut out = Output::open(args.output.as_deref())?;
    out.write_all(text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
    out.finish()
}

fn text(i: &JsonInfo) -> String {
    let mut s = format!(
        "{}\n  {} samples of {} columns at {:.6} Hz, {:.3} s ({:.3} h)\n",
        i.file,
        i.samples,
        i.columns.len(),
        i.rate_hz,
        i.duration_s,
        i.duration_s / gyroarray::units::S_PER_H
    );
    match &i.time_steps {
        Some(t) => {
            let _ = writeln!(
                s,
                "  time steps: mean {:.6} s, min {:.6} s, max {:.6} s, jitter (std) {:.3e} s",
                t.mean_s, t.min_s, t.max_s, t.jitter_std_s
            );
            match t.first_gap_line {
                Some(l) => {
                    let _ = writeln!(
                        s,
                        "  gaps: {} steps over 1.5x the mean ({:.3} s missing), the first before line {l}",
                        t.gaps, t.gap_time_s
                    );
                }
                None => s.push_str("  gaps: none\n"),
            }
        }
        None => s.push_str("  no time column (rate given)\n"),
    }
    let _ = writeln!(
        s,
        "  {:<24} {:<14} {:>4} {:>12} {:>12} {:>12} {:>12}  saturation",
        "column", "role", "axis", "min", "max", "mean", "std"
    );
    for c in &i.columns {
        let mut sat = String::new();
        if c.saturated_high > 0 {
            let _ = write!(sat, "{} samples held at max", c.saturated_high);
        }
        if c.saturated_low > 0 {
            let _ = write!(sat, "{}{} samples held at min", if sat.is_empty() { "" } else { "; " }, c.saturated_low);
        }
        if sat.is_empty() {
            sat.push_str("none seen");
        }
        if c.missing > 0 {
            let _ = write!(sat, "; {} missing", c.missing);
        }
        let role = if c.read_as_rate { format!("{}*", c.role) } else { c.role.to_string() };
        let _ = writeln!(
            s,
            "  {:<24} {:<14} {:>4} {:>12.6} {:>12.6} {:>12.6} {:>12.6}  {sat}",
            c.name,
            role,
            c.mapped.as_deref().unwrap_or(c.axis.unwrap_or("-")),
            c.min,
            c.max,
            c.mean,
            c.std
        );
    }
    s.push_str("  * read as a rate by --columns all; rates in deg/s, other columns as in the file\n");
    if i.columns.iter().any(|c| c.mapped.is_some()) {
        s.push_str("  the axes of mapped columns are --map's (-x: the board's x negated; their figures turned)\n");
    }
    s
}
