//! `gyroarray calibrate`: the array's noise model from a recording at rest (or, for an array,
//! in motion: from the differences between the gyros), as a model file
//! (`gyroarray.model/1`) that `denoise`, `stream` and `compare` take with `--model`.

use crate::output::Output;
use crate::{Failure, Global};
use anyhow::anyhow;
use gyroarray::filter::{Calibration, DEFAULT_REST_BANDWIDTH_HZ};
use gyroarray::units::{S_PER_H, SQRT_S_PER_H};
use gyroarray_io::pipeline::CalibrateError;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
The recording should be at rest (the board still: the true rate is zero, or constant). From its
Allan covariance come R and the bias random walk, each gyro's IEEE 952 terms with their
intervals and the correlations between the gyros; from the fused signal's own Allan curve its
noise terms; from the spectrum of the noise the sensor's bandwidth (a first-order low-pass
equivalent), unless --sensor-bandwidth gives it. The model file also says the tuning it
implies: the adaptive filters' ladder and the paper filter's rate random walk.

A recording of an array (2 gyros or more) that moves, a drone's or a vehicle's log with no
still part, is calibrated from the differences between the gyros, in which the motion cancels:
each gyro's scale factor relative to the array (the filters divide its readings by it), then
each gyro's noise. Noise common to every gyro cancels too and is not in that model; differences
that grow with the motion are warned of. One gyro in motion is refused.

Examples:
  gyroarray simulate --preset paper -o static.csv
  gyroarray calibrate static.csv -o model.json
  gyroarray calibrate static.csv --start 10 --end 400 --sensor-bandwidth 40 -o model.json
  gyroarray calibrate static.csv -o model.json --plot spectrum.svg
  gyroarray simulate --preset paper --seed 2 --profile sine:20:0.1 -o moving.csv
  gyroarray denoise moving.csv --method kalman --model model.json -o fused.csv
  gyroarray calibrate moving.csv -o model-from-motion.json"
)]
pub struct Args {
    /// Recordings at rest, or of an array in motion (`-` for stdin): CSV, MCAP, bag, ULog or raw, as `denoise` reads
    /// them; several files are aligned by time stamp on the first.
    #[arg(required = true, num_args = 1..)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    input: crate::input::CsvArgs,
    #[command(flatten)]
    raw: crate::input::RawArgs,
    #[command(flatten)]
    pub(crate) stretch: crate::input::StretchArgs,
    /// The sensor's bandwidth, Hz (default: estimated from the noise's spectrum).
    #[arg(long, value_name = "HZ")]
    sensor_bandwidth: Option<f64>,
    /// The adaptive filters' bandwidth at rest the model's tuning section reports, Hz.
    #[arg(long, default_value_t = DEFAULT_REST_BANDWIDTH_HZ, value_name = "HZ")]
    bandwidth: f64,
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Also draw the noise spectrum and the sensor low-pass fitted to it, as SVG.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let rec = crate::input::read_inputs(&args.files, &args.input, &args.raw, true)?;
    let src = rec.source.display().to_string();
    crate::input::one_axis(&rec.names, args.input.map(), &src, "calibrate")?;
    let (from, to) = args.stretch.of(&rec)?;
    let done = gyroarray_io::pipeline::calibrate(&rec, (from, to), args.sensor_bandwidth, args.bandwidth).map_err(
        |e| match e {
            CalibrateError::Bandwidth(e) => crate::denoise::flag("bandwidth", e.why()),
            CalibrateError::Paper(e) => Failure::input(e),
            e => Failure::input(anyhow!("{src}: {e}")),
        },
    )?;
    let cal = &done.calibration;
    let note = format!(
        "gyroarray calibrate {src}: samples {}..{} ({:.3} s to {:.3} s)",
        done.from,
        done.to,
        done.from as f64 / rec.rate_hz,
        done.to as f64 / rec.rate_hz
    );
    let text = done.to_json_mapped(&rec.names, &note, args.input.map())?;
    if !global.quiet {
        summary(cal, &rec.names, &note);
    }
    let plot = args.plot.as_ref().map(|p| spectrum_svg(cal, &rec.names, &src).map(|svg| (p, svg))).transpose()?;
    let mut out = Output::open(args.output.as_deref())?;
    out.write_all(text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
    out.finish()?;
    if let Some((path, svg)) = plot {
        let mut out = Output::open(Some(path))?;
        out.write_all(svg.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
        out.finish()?;
    }
    Ok(())
}

/// --plot: each gyro's noise spectrum (bands of 1/24 decade, up to four gyros) and the model
/// fitted to it, on log axes; the title says the corner or why none was taken.
fn spectrum_svg(cal: &Calibration, names: &[String], src: &str) -> Result<String, Failure> {
    use crate::plot::{Line, xy_svg};
    let Some(fit) = cal.spectrum.as_deref().filter(|f| !f.spectra.is_empty()) else {
        return Err(crate::denoise::flag(
            "plot",
            if cal.sensor_bandwidth_given {
                "the sensor bandwidth was given (--sensor-bandwidth), so no spectrum was fitted".to_string()
            } else {
                format!(
                    "no spectrum: {}",
                    cal.sensor_not_seen.map_or("the record is too short".into(), |w| w.to_string())
                )
            },
        ));
    };
    let shown = fit.spectra.len().min(4);
    let model_name = if cal.sensor_bandwidth_hz.is_some() { "fitted model" } else { "best fit, not taken" };
    let labels: Vec<(String, String)> = (0..shown)
        .map(|i| {
            let n = names.get(i).cloned().unwrap_or_else(|| format!("gyro {}", i + 1));
            (format!("{n}: spectrum"), format!("{n}: {model_name}"))
        })
        .collect();
    let mut lines = Vec::new();
    for (i, (measured, model)) in labels.iter().enumerate() {
        let sp = &fit.spectra[i];
        let pts: Vec<(f64, f64)> = sp.freqs_hz.iter().copied().zip(sp.psd.iter().copied()).collect();
        let fitted: Vec<(f64, f64)> = sp.freqs_hz.iter().map(|&f| (f, fit.model(i, f))).collect();
        lines.push(Line { name: measured, points: pts, joined: false, faint: true });
        lines.push(Line { name: model, points: fitted, joined: true, faint: false });
    }
    let verdict = match (cal.sensor_bandwidth_hz, cal.sensor_interval_hz) {
        (Some(f), Some((lo, hi))) => format!("low-pass {f:.2} Hz ({lo:.2} to {hi:.2})"),
        (Some(f), None) => format!("low-pass {f:.2} Hz"),
        (None, _) => "no low-pass seen".to_string(),
    };
    let what = match cal.method {
        gyroarray::filter::Method::Differences => "each gyro's noise spectrum from the differences",
        _ => "noise spectrum",
    };
    let title = format!("{src}: {what}, {verdict}");
    xy_svg(&lines, &title, "frequency, Hz", "PSD, (deg/s)^2/Hz", true)
        .map_err(|e| Failure::input(anyhow!("--plot: {e}")))
}

/// What the calibration found, on stderr.
fn summary(cal: &Calibration, names: &[String], note: &str) {
    eprintln!("{note}: {} gyros at {} Hz", cal.gyros, cal.rate_hz);
    let t = |f: Option<&gyroarray::allan::Term>, k: f64| match f {
        Some(t) if t.upper_bound_only => format!("<= {:.4}", t.value * k),
        Some(t) => format!("{:.4}", t.value * k),
        None => "-".into(),
    };
    eprintln!("  {:<24} {:>14} {:>16} {:>20}", "gyro", "ARW deg/sqrt(h)", "bias inst. deg/h", "RRW deg/h/sqrt(h)");
    for (name, f) in names.iter().zip(&cal.fits) {
        eprintln!(
            "  {:<24} {:>14} {:>16} {:>20}",
            name,
            t(f.as_ref().map(|f| &f.arw), SQRT_S_PER_H),
            t(f.as_ref().map(|f| &f.bias_instability), S_PER_H),
            t(f.as_ref().map(|f| &f.rrw), S_PER_H * SQRT_S_PER_H)
        );
    }
    // The fused terms keep only resolved values (an upper bound of the fit is 0 there).
    let v = |x: f64| if x > 0.0 { format!("{x:.4}") } else { "not resolved".into() };
    eprintln!(
        "  {:<24} {:>14} {:>16} {:>20}",
        "fused (optimal weights)",
        v(cal.fused.arw * SQRT_S_PER_H),
        v(cal.fused.bias_instability * S_PER_H),
        v(cal.fused.rrw * S_PER_H * SQRT_S_PER_H)
    );
    if let Some(d) = cal.differences.as_deref() {
        if !d.moves.is_empty() {
            eprintln!("  {}", d.moves);
        }
        eprintln!(
            "  the noise model comes from the differences between the gyros (the array's mean moved {:.2} deg/s rms), \
             in which the motion cancels; noise common to every gyro (the board's own vibration) cancels too and is \
             not in it",
            d.motion_std_dps
        );
        for (i, (s, e)) in cal.scale.iter().zip(&d.scale_sigma).enumerate() {
            let name = names.get(i).cloned().unwrap_or_else(|| format!("gyro {}", i + 1));
            eprintln!(
                "  {name}: scale {s:.6} of the array's (one sigma {e:.1e}); the filters divide its readings by it"
            );
        }
        if d.leak > gyroarray::filter::LEAK_RATIO {
            crate::output::warn(&format!(
                "the differences between the gyros grow with the motion ({:.2}x as large where it is largest as where \
                 it is smallest; noise gives 1): they hold more than the gyros' noise (axes not quite aligned, \
                 unequal delays or low-passes, vibration where each gyro sits), and the model's noise is an upper \
                 bound; calibrate at rest where the board can be held still",
                d.leak
            ));
        }
    }
    for &(i, step) in &cal.under_resolution {
        let name = names.get(i).cloned().unwrap_or_else(|| format!("gyro {}", i + 1));
        eprintln!(
            "  {name}: its noise at rest lies under the recording's resolution (values {step:.6} deg/s apart): \
             R is that step's quantization noise, step^2/12 = ({:.6} deg/s)^2, what a moving rate gets",
            step / 12f64.sqrt()
        );
    }
    match (cal.sensor_bandwidth_hz, cal.sensor_interval_hz) {
        (Some(f), Some((lo, hi))) => eprintln!(
            "  sensor bandwidth {f:.2} Hz (estimated from the noise spectrum; one sigma {lo:.2} to {hi:.2} Hz)"
        ),
        (Some(f), None) => eprintln!(
            "  sensor bandwidth {f:.2} Hz ({})",
            if cal.sensor_bandwidth_given { "given" } else { "estimated from the noise spectrum" }
        ),
        (None, _) => {
            let why = cal.sensor_not_seen.map_or(String::new(), |w| format!(": {w}"));
            eprintln!("  no sensor low-pass seen{why}");
            eprintln!(
                "  the filters model none; if the sensor has one, give it: --sensor-bandwidth HZ (an MPU-6050's \
                 DLPF_CFG register sets 5, 10, 20, 42, 98 or 188 Hz)"
            );
        }
    }
}
