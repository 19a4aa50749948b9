//! `gyroarray denoise`: fuse and filter an array recording into one rate.

use crate::output::{Output, progress};
use crate::{Failure, Global};
use anyhow::anyhow;
use clap::Args as ClapArgs;
use gyroarray::filter::{Adapt, ArrayKalman, Average, Denoiser, KalmanModel, RUpdate, SageHusa};
use gyroarray::fusion::Weights;
use gyroarray_io::{Recording, load_kalman_model, write_f64};
use std::io::Write;
use std::path::PathBuf;

#[derive(ClapArgs)]
#[command(after_help = "\
Without --model the filters tune themselves from the data: R and the bias random walk from
the recording's own Allan covariance, the rate's random walk from --q-omega or a 2 Hz
bandwidth. The output is `time_s,rate` in deg/s, full precision.

Examples:
  gyroarray simulate --preset paper -o paper.csv
  gyroarray denoise paper.csv --method sage-husa -o fused.csv
  gyroarray denoise paper.csv --method kalman --model model.json -o fused.csv
  gyroarray denoise paper.csv --method average --columns gyro_1,gyro_2")]
pub struct Args {
    /// Input CSV with a header (`-` for stdin); the gyro columns form the array.
    file: PathBuf,
    /// Filter: average (optimal weights), kalman (the array Kalman filter), sage-husa.
    #[arg(long, default_value = "sage-husa", value_parser = ["average", "kalman", "sage-husa"])]
    method: String,
    #[command(flatten)]
    input: crate::input::CsvArgs,
    /// Explicit discrete matrices: {"dt":DT,"q":[[..]],"r":[[..]],"x0":[..],"p0":[[..]]},
    /// state order [b_1..b_N, w], deg/s. For sage-husa, the starting matrices.
    #[arg(long, value_name = "FILE.json")]
    model: Option<PathBuf>,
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
    /// Output file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
}

fn read(args: &Args) -> Result<Recording, Failure> {
    let (name, reader, _) = crate::input::open(&args.file)?;
    crate::input::read_csv_recording(name, reader, &args.input)
}

fn model(args: &Args, rec: &Recording) -> Result<KalmanModel, Failure> {
    let src = rec.source.display().to_string();
    let m = match &args.model {
        Some(p) => load_kalman_model(p)?,
        None => {
            let refs: Vec<&[f64]> = rec.channels.iter().map(Vec::as_slice).collect();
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

fn filter(args: &Args, m: KalmanModel) -> Result<Box<dyn Denoiser>, Failure> {
    Ok(match args.method.as_str() {
        "average" => {
            let w = Weights::optimal(m.r(), m.gyros()).map_err(|e| Failure::input(anyhow!("R: {e}")))?;
            Box::new(Average::new(w))
        }
        "kalman" => Box::new(ArrayKalman::new(&m)),
        _ => {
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
                .map_err(|e| Failure::input(anyhow!("--{}: {}", e.field().replace('_', "-"), e.why())))?;
            Box::new(sh)
        }
    })
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let rec = read(&args)?;
    let m = model(&args, &rec)?;
    let mut f = filter(&args, m)?;
    let n = rec.channels.len();
    let len = rec.channels[0].len();
    let mut out = Output::open(args.output.as_deref())?;
    let bar = progress(len as u64, "samples", global.quiet);
    let mut buf = Vec::with_capacity(1 << 20);
    buf.extend_from_slice(b"time_s,rate\n");
    let mut z = vec![0.0; n];
    let dt = 1.0 / rec.rate_hz;
    for k in 0..len {
        for (zi, c) in z.iter_mut().zip(&rec.channels) {
            *zi = c[k];
        }
        let y = f.step(&z).map_err(|e| Failure::input(anyhow!("{}: sample {}: {e}", rec.source.display(), k + 1)))?;
        write_f64(&mut buf, k as f64 * dt);
        buf.push(b',');
        write_f64(&mut buf, y);
        buf.push(b'\n');
        if buf.len() > (1 << 20) - 64 {
            out.write_all(&buf).map_err(|e| Failure::write(&out.name(), e))?;
            buf.clear();
            bar.set_position(k as u64);
        }
    }
    out.write_all(&buf).map_err(|e| Failure::write(&out.name(), e))?;
    bar.finish_and_clear();
    out.finish()
}
