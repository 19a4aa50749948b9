//! `gyroarray simulate`: write a simulated gyro array as CSV.

use crate::output::{Output, progress};
use crate::{Failure, Global};
use anyhow::anyhow;
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig, SimRun};
use gyroarray_io::{ProfileSpecError, SimCsvWriter, config_to_toml, load_sim_config, parse_profile_spec};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
#[command(
    allow_negative_numbers = true,
    after_help = "\
With neither --preset nor --config the `paper` preset is used (the source paper's 4-gyro
MPU-6050 array, 150 Hz, 72,000 samples). Flags override the config file, which overrides its
preset. Units: deg/s for rates; see examples/sim/*.toml for every config key.

Examples:
  gyroarray simulate --output paper.csv
  gyroarray simulate --preset mpu6050 --duration 3600 --rate 100 --output mpu.csv
  gyroarray simulate --config examples/sim/paper-array.toml --profile sine:20:0.1 --seed 7 -o sine.csv"
)]
pub struct Args {
    /// Start from a built-in preset: paper, mpu6050.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// A TOML simulation config (see examples/sim/).
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Number of gyros on the axis.
    #[arg(long, value_name = "N")]
    gyros: Option<u64>,
    /// Output rate, Hz.
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Duration, s.
    #[arg(long, value_name = "S", conflicts_with = "samples")]
    duration: Option<f64>,
    /// Duration in samples.
    #[arg(long, value_name = "N")]
    samples: Option<u64>,
    /// True motion: static, static:RATE_DPS, sine:AMPLITUDE_DPS:FREQ_HZ[:PHASE_DEG], csv:FILE
    /// (columns time_s,rate_dps).
    #[arg(long, value_name = "SPEC")]
    profile: Option<String>,
    /// Random seed: the same seed gives the same bytes.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Output CSV file (`-` or absent: stdout).
    #[arg(long, short, value_name = "FILE.csv")]
    output: Option<PathBuf>,
    /// Write rates with D digits after the point (e.g. 6, as loggers do) instead of the
    /// shortest form that reads back to the same double.
    #[arg(long, value_name = "D", value_parser = clap::value_parser!(u8).range(0..=17))]
    decimals: Option<u8>,
    /// Print the resolved configuration as TOML and exit.
    #[arg(long)]
    print_config: bool,
}

fn parse_profile(spec: &str) -> Result<ProfileSpec, Failure> {
    parse_profile_spec(spec).map_err(|e| match e {
        ProfileSpecError::Syntax(_) => Failure::input(anyhow!("--profile: {e}")),
        ProfileSpecError::File(e) => e.into(),
    })
}

/// The flag that sets a config key, if the user gave it.
fn flag_for(field: &str, args: &Args) -> Option<&'static str> {
    match field {
        "preset" if args.preset.is_some() => Some("--preset"),
        "gyros" | "gyro" if args.gyros.is_some() => Some("--gyros"),
        "rate_hz" if args.rate.is_some() => Some("--rate"),
        "duration_s" if args.duration.is_some() => Some("--duration"),
        "samples" if args.samples.is_some() => Some("--samples"),
        f if f.starts_with("profile") && args.profile.is_some() => Some("--profile"),
        _ => None,
    }
}

/// The configuration the flags and files describe.
fn resolve(args: &Args) -> Result<(SimConfig, ArraySim), Failure> {
    let mut cfg = match &args.config {
        Some(p) => load_sim_config(p)?,
        None => SimConfig::default(),
    };
    if args.config.is_none() && args.preset.is_none() {
        cfg.preset = Some("paper".into());
    }
    let mut flags = SimConfig::default();
    flags.preset = args.preset.clone();
    flags.rate_hz = args.rate;
    flags.duration_s = args.duration;
    flags.samples = args.samples;
    flags.gyros = args.gyros;
    flags.seed = args.seed;
    flags.profile = args.profile.as_deref().map(parse_profile).transpose()?;
    let cfg = cfg.merge(&flags);
    let sim = ArraySim::new(&cfg).map_err(|e| {
        let msg = match (flag_for(e.field(), args), &args.config) {
            (Some(flag), _) => format!("{flag}: {}", e.why()),
            (None, Some(path)) => format!("{}: {e}", path.display()),
            (None, None) => format!("simulation settings: {e}"),
        };
        Failure::input(anyhow!(msg))
    })?;
    Ok((cfg, sim))
}

pub fn run(args: Args, global: &Global) -> Result<(), Failure> {
    let (cfg, sim) = resolve(&args)?;
    if args.print_config {
        let mut out = Output::open(args.output.as_deref())?;
        let text = config_to_toml(&gyroarray::sim::presets::expanded(&cfg).map_err(Failure::input)?)
            .map_err(Failure::internal)?;
        std::io::Write::write_all(&mut out, text.as_bytes()).map_err(|e| Failure::write(&out.name(), e))?;
        return out.finish();
    }
    let mut out = Output::open(args.output.as_deref())?;
    let bar = progress(sim.samples(), "samples", global.quiet);
    let start = Instant::now();
    let mut run: SimRun<'_> = sim.run();
    let bytes = SimCsvWriter::default()
        .decimals(args.decimals.map(usize::from))
        .write(&mut run, &mut out, |done| bar.set_position(done))
        .map_err(|e| Failure::write(&out.name(), e))?;
    bar.finish_and_clear();
    let name = out.name();
    out.finish()?;
    if !global.quiet {
        let secs = start.elapsed().as_secs_f64();
        eprintln!(
            "gyroarray: simulated {} gyro(s) x {} samples at {} Hz ({} s), seed {}: {:.1} MB to {} in {:.2} s ({:.0} MB/s)",
            sim.gyro_count(),
            sim.samples(),
            sim.rate_hz(),
            sim.samples() as f64 / sim.rate_hz(),
            sim.seed(),
            bytes as f64 / 1e6,
            name.display(),
            secs,
            bytes as f64 / 1e6 / secs.max(1e-9)
        );
    }
    Ok(())
}
