//! `gyroarray stream`: filter CSV lines as they arrive (stdin, a file, a serial port), one
//! output line per input line, flushed.

use crate::denoise::{self, flag, job_error};
use crate::output::Output;
use crate::{Failure, Global};
use anyhow::anyhow;
use gyroarray::filter::{Denoiser, Tuning};
use gyroarray::fusion::Weights;
use gyroarray_io::pipeline::{build_causal, tuning_from_model};
use gyroarray_io::{CsvStream, IoError, Model, load_model, write_f64};
use std::io::{Read, Write};
use std::path::Path;

#[derive(clap::Args)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
Reads CSV lines (a header, then rows) and writes `time_s,rate` (or, with --each, time_s and
the input's columns) for every row as soon as it is read, flushed, in deg/s; time_s is the
row's own stamp, s since the first. Every filter is causal: average, kalman and sage-husa
(which need --model: they cannot tune themselves on data not yet read; optimal average
weights come from its R), moving-average (delay (M-1)/2) and wavelet with --causal-window W
(delay --causal-delay). On the same data and model the output is the output of `gyroarray
denoise`, byte for byte. A malformed line is reported on stderr with its line number and
skipped (no output line); the run then ends with exit code 2 and the count. Built with
`--features serial`, --serial /dev/ttyUSB0 --baud 115200 reads a serial port.

Examples:
  tail -f log.csv | gyroarray stream --axis z --method moving-average --window 15
  gyroarray simulate --preset paper -o static.csv
  gyroarray calibrate static.csv -o model.json
  gyroarray simulate --preset paper --seed 2 --profile sine:20:0.1 | gyroarray stream --method kalman --model model.json"
)]
pub struct StreamArgs {
    #[command(flatten)]
    filter: denoise::Args,
    /// Read from this serial port instead of FILE (needs the `serial` feature).
    #[arg(long, value_name = "PORT")]
    serial: Option<String>,
    /// Serial port speed, baud.
    #[arg(long, default_value_t = 115_200, value_name = "B")]
    baud: u32,
}

/// The input: a serial port, stdin or a file.
fn source(args: &StreamArgs) -> Result<(String, Box<dyn Read>), Failure> {
    if let Some(port) = &args.serial {
        return serial(port, args.baud).map(|r| (port.clone(), r));
    }
    let path = match args.filter.files.as_slice() {
        [one] => one,
        _ => return Err(Failure::input(anyhow!("stream reads one input"))),
    };
    if path == Path::new("-") {
        return Ok(("<stdin>".into(), Box::new(std::io::stdin().lock())));
    }
    let f = std::fs::File::open(path).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
    Ok((path.display().to_string(), Box::new(f)))
}

#[cfg(feature = "serial")]
fn serial(port: &str, baud: u32) -> Result<Box<dyn Read>, Failure> {
    /// A serial port read as a stream: timeouts are waits, not ends.
    struct Port(Box<dyn serialport::SerialPort>);
    impl Read for Port {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            loop {
                match self.0.read(buf) {
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                    other => return other,
                }
            }
        }
    }
    let p = serialport::new(port, baud)
        .timeout(std::time::Duration::from_secs(1))
        .open()
        .map_err(|e| Failure::input(anyhow!("--serial {port}: {e}")))?;
    Ok(Box::new(Port(p)))
}

#[cfg(not(feature = "serial"))]
fn serial(port: &str, _baud: u32) -> Result<Box<dyn Read>, Failure> {
    Err(Failure::input(anyhow!(
        "--serial {port}: this gyroarray was built without serial ports (cargo build --features serial)"
    )))
}

/// The streaming filters for the columns `names` of input `name`: one over the array, or
/// one per column (--each).
fn filters(a: &denoise::Args, name: &str, names: &[String]) -> Result<Vec<Box<dyn Denoiser>>, Failure> {
    let n = names.len();
    let model = a.model.as_deref().map(load_model).transpose()?;
    if let Some(m) = &model
        && m.gyros() != n
    {
        return Err(Failure::input(anyhow!("--model is for {} gyros, the input has {n} columns", m.gyros())));
    }
    // Optimal weights need the model's R (one gyro needs none).
    let weights = |n: usize| -> Result<(), Failure> {
        match (&model, a.params.get("weights").unwrap_or_default(), n) {
            (Some(Model::Matrices(m)), "optimal", k) if k > 1 => {
                Weights::optimal(m.r(), k).map(|_| ()).map_err(|e| Failure::input(anyhow!("R: {e}")))
            }
            (Some(_), _, _) => Ok(()),
            (None, "optimal", k) if k > 1 => {
                Err(flag("weights", "optimal weights come from a noise model: give --model, or --weights equal"))
            }
            _ => Ok(()),
        }
    };
    if a.params.flag("smooth") {
        return Err(flag("smooth", "the RTS smoother looks ahead: stream is causal"));
    }
    match a.method.as_str() {
        "average" => weights(n)?,
        "kalman" | "sage-husa" | "kalman-paper" | "sage-husa-paper" if model.is_none() => {
            return Err(flag(
                "model",
                "stream's Kalman filters need a model (they cannot tune on data not yet read): `gyroarray calibrate` a recording at rest",
            ));
        }
        "kalman" | "sage-husa" | "kalman-paper" | "sage-husa-paper" => {}
        _ => {
            if a.params.flag("centered") {
                return Err(flag("centered", "a centred moving average looks ahead: stream is causal"));
            }
            if a.method == "wavelet" && a.params.count("causal_window").is_none() {
                return Err(flag("causal-window", "stream needs the sliding-window wavelet: give --causal-window W"));
            }
            if !a.params.flag("each") {
                weights(n)?;
            }
        }
    }
    let spec = denoise::spec(a)?;
    let tuned = |t: Tuning| -> Result<Tuning, Failure> {
        let t = match a.input.rate {
            Some(r) => t.with_rate(r).map_err(|e| flag("rate", e.why()))?,
            None => t,
        }
        .with_screen(!a.no_screen);
        match a.params.number("bandwidth") {
            Some(b) => t.with_bandwidth(b).map_err(|e| flag("bandwidth", e.why())),
            None => Ok(t),
        }
    };
    let fail = |e| job_error(e, &spec, name, names, a.model.as_deref());
    denoise::need_window(a)?;
    if a.params.flag("each") {
        let one = tuned(Tuning::new(1).map_err(|e| flag("each", e))?)?;
        return (0..n).map(|_| build_causal(&spec, &one, None, &mut |_| ()).map_err(fail)).collect();
    }
    let tuning = tuned(match model {
        Some(m) => tuning_from_model(m, n, a.input.rate).map_err(fail)?,
        None => Tuning::new(n).map_err(|e| flag("columns", e))?,
    })?;
    Ok(vec![build_causal(&spec, &tuning, None, &mut |_| ()).map_err(fail)?])
}

pub fn run(args: StreamArgs, global: &Global) -> Result<(), Failure> {
    let a = &args.filter;
    denoise::check_each(a)?;
    if a.plot.is_some() {
        return Err(flag(
            "plot",
            "stream writes each line as it comes; plot a recording with gyroarray denoise --plot",
        ));
    }
    if a.raw.input_format != "auto" && a.raw.input_format != "csv" {
        return Err(flag("input-format", "stream reads CSV lines"));
    }
    if a.stretch.given() {
        return Err(flag("start", "--start/--end pick a stretch of a recording: filter it with gyroarray denoise"));
    }
    let (name, reader) = source(&args)?;
    let path = Path::new(&name).to_path_buf();
    // A read error ends the run, named by the input (its message once).
    let read_failed = |e: IoError| Failure::input(anyhow!("{e}"));
    // The columns read as the model's map says when --map is absent (as denoise reads them).
    let map = crate::input::map_with_model(&a.input, a.model.as_deref())?;
    let mut options = a.input.options();
    options.map.clone_from(&map);
    let mut rows = CsvStream::new(reader, &path, &options).map_err(|e| match e {
        IoError::Io { .. } => read_failed(e),
        e => Failure::from(e),
    })?;
    let names = rows.columns().to_vec();
    if !a.params.flag("each") {
        crate::input::one_axis(&names, &map, &name, "stream")?;
    }
    let mut fs = filters(a, &name, &names)?;
    let mut out = Output::open(a.output.as_deref())?;
    let mut buf = Vec::with_capacity(256);
    buf.extend_from_slice(b"time_s");
    if a.params.flag("each") {
        for n in &names {
            buf.push(b',');
            buf.extend_from_slice(n.as_bytes());
        }
    } else {
        buf.extend_from_slice(b",rate");
    }
    buf.push(b'\n');
    out.write_all(&buf).and_then(|_| out.flush()).map_err(|e| Failure::write(&out.name(), e))?;
    if !global.quiet {
        let d = fs[0].group_delay();
        eprintln!("gyroarray stream: {} over {} column(s), delay {d} samples", a.method, names.len());
    }
    let rate = a.input.rate;
    let (mut done, mut malformed) = (0u64, 0u64);
    let mut ys = vec![0.0; fs.len()];
    while let Some(row) = rows.next_row().map_err(read_failed)? {
        let (t, row) = match row {
            Ok(v) => v,
            Err(e) => {
                malformed += 1;
                eprintln!("gyroarray: skipped {e}");
                continue;
            }
        };
        let stepped: Result<(), String> = if a.params.flag("each") {
            fs.iter_mut().zip(row).zip(&mut ys).try_for_each(|((f, v), y)| {
                *y = f.step(std::slice::from_ref(v)).map_err(|e| e.to_string())?;
                Ok(())
            })
        } else {
            fs[0].step(row).map(|y| ys[0] = y).map_err(|e| e.to_string())
        };
        if let Err(e) = stepped {
            malformed += 1;
            eprintln!("gyroarray: skipped {name}:{}: {e}", rows.line());
            continue;
        }
        // The input's own stamps (as it wrote them), else k / rate.
        let origin = rows.origin();
        buf.clear();
        match (t, origin) {
            (Some(t), Some(o)) => o.write(t, &mut buf),
            (t, _) => write_f64(&mut buf, t.unwrap_or_else(|| rate.map_or(f64::NAN, |r| done as f64 / r))),
        }
        for y in &ys {
            buf.push(b',');
            write_f64(&mut buf, *y);
        }
        buf.push(b'\n');
        out.write_all(&buf).and_then(|_| out.flush()).map_err(|e| Failure::write(&out.name(), e))?;
        done += 1;
    }
    out.finish()?;
    for note in rows.notes() {
        crate::output::note(&format!("{name}: {note}"));
    }
    // One filter over the array, or one per column (--each: its faults are of that column).
    let time = |k: u64| rate.map_or(k as f64, |r| k as f64 / r);
    let mut faults = Vec::new();
    for (i, f) in fs.iter().enumerate() {
        for n in f.notices() {
            eprintln!("gyroarray: warning: {name}: from sample {}: {}", n.sample + 1, n.text);
        }
        for e in f.faults() {
            let e = if fs.len() > 1 { e.of_gyro(i) } else { *e };
            eprintln!("gyroarray: warning: {name}: {}", gyroarray_io::pipeline::fault_words(&e, &names, &time));
            faults.push(e);
        }
    }
    if let Some(path) = &a.faults {
        denoise::write_faults(path, &gyroarray_io::pipeline::faults_json_of(&faults, &names, &name, &time))?;
    }
    if malformed > 0 {
        return Err(Failure::input(anyhow!("{name}: {malformed} malformed line(s) skipped, {done} filtered")));
    }
    Ok(())
}
