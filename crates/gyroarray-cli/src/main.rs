//! `gyroarray`: simulate, fuse, filter and measure MEMS gyro arrays.
//!
//! Exit codes: 0 success; 1 a failure of ours or of the system (e.g. a write failed);
//! 2 bad input: usage, a config or data file that is wrong (the message names the file, the
//! line or key, and what was expected).

mod allan;
mod calibrate;
mod compare;
mod denoise;
mod info;
mod input;
mod output;
mod params;
mod plot;
mod simulate;
mod stream;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Simulate, fuse, filter and measure MEMS gyro arrays.
#[derive(Parser)]
#[command(name = "gyroarray", version, about, long_about = None)]
struct Cli {
    /// No progress bar, no diagnostics except errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a gyro array and write `time_s,gyro_1,...,gyro_N,truth` CSV (deg/s).
    Simulate(simulate::Args),
    /// Allan deviation with confidence intervals, and the fitted noise terms.
    Allan(allan::Args),
    /// The array's noise model from a recording at rest (an array's also in motion), as a model file for --model.
    Calibrate(calibrate::Args),
    /// Fuse and filter an array into one rate: average, Kalman, Sage-Husa, moving average, wavelet.
    Denoise(denoise::Args),
    /// Filter CSV lines as they arrive (stdin, a file, a serial port), one line out per line in.
    Stream(stream::StreamArgs),
    /// What a recording holds: columns, sample rate and jitter, gaps, ranges, saturation.
    Info(info::Args),
    /// The paper's experiment: every method, single gyro and array, static and moving, with
    /// each filter's bandwidth and delay; markdown, JSON or an HTML report.
    Compare(compare::Args),
}

/// An error with the exit code it deserves.
pub struct Failure {
    code: u8,
    error: anyhow::Error,
    /// Nothing to report: the reader of our stdout went away (`gyroarray ... | head`).
    silent: bool,
}

impl Failure {
    /// Bad input (exit 2).
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self { code: 2, error: error.into(), silent: false }
    }

    /// A failure of ours or of the system (exit 1).
    pub fn internal(error: impl Into<anyhow::Error>) -> Self {
        Self { code: 1, error: error.into(), silent: false }
    }

    /// Writing `name` failed (exit 1), except for a closed pipe, which ends the run quietly.
    pub fn write(name: &std::path::Path, error: std::io::Error) -> Self {
        if error.kind() == std::io::ErrorKind::BrokenPipe {
            return Self { code: 0, error: error.into(), silent: true };
        }
        Self::internal(anyhow::anyhow!("{}: {error}", name.display()))
    }
}

impl From<gyroarray_io::IoError> for Failure {
    /// The reader's message, and what to do about it in this tool's flags.
    fn from(e: gyroarray_io::IoError) -> Self {
        if !e.is_input_error() {
            return Self::internal(e);
        }
        match e.hint() {
            Some(h) => Self::input(anyhow::anyhow!("{e}{}", hint(h))),
            None => Self::input(e),
        }
    }
}

/// A reader's hint, in this tool's flags (appended to its message).
fn hint(h: gyroarray_io::Hint) -> &'static str {
    use gyroarray_io::Hint;
    match h {
        Hint::MissingValue => " (--missing skip reads it as a missing sample)",
        Hint::MissingSample => " (--missing skip makes it a missing sample)",
        Hint::NoHeader => ": give --rate (and --columns by 1-based index)",
        Hint::NoTimeColumn => "; name it with --time-column or give --rate",
        Hint::NoRate => ": give --rate",
        Hint::Gaps => "; --gaps split analyses the stretches apart, --gaps interpolate fills them",
        Hint::Implausible => " (--max-rate raises the limit)",
        Hint::Binary => "; raw samples need --input-format f64|f32|i16 --channels N --rate HZ",
        Hint::Channels => ": give --channels N",
        _ => "",
    }
}

/// Options every subcommand sees.
pub struct Global {
    pub quiet: bool,
}

/// On SIGINT or SIGTERM: the temporary files of outputs being written are removed (a
/// day-long run stopped by Ctrl-C or a scheduler leaves no half-written file behind) and the
/// process ends with 128 + the signal (130, 143), as shells report it.
#[cfg(unix)]
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(mut signals) => {
            std::thread::spawn(move || {
                if let Some(sig) = signals.forever().next() {
                    gyroarray_io::remove_pending();
                    std::process::exit(128 + sig);
                }
            });
        }
        Err(e) => {
            eprintln!("gyroarray: warning: no signal handler ({e}): an interrupted run may leave a temporary file")
        }
    }
}

#[cfg(not(unix))]
fn clean_up_on_signals() {}

fn main() -> ExitCode {
    clean_up_on_signals();
    let cli = Cli::parse();
    let global = Global { quiet: cli.quiet };
    output::QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(args, &global),
        Command::Allan(args) => allan::run(args, &global),
        Command::Calibrate(args) => calibrate::run(args, &global),
        Command::Denoise(args) => denoise::run(args, &global),
        Command::Compare(args) => compare::run(args, &global),
        Command::Info(args) => info::run(args, &global),
        Command::Stream(args) => stream::run(args, &global),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.silent {
                eprintln!("gyroarray: error: {}", message(&f.error));
            }
            ExitCode::from(f.code)
        }
    }
}

/// An error and its causes, each said once: a cause whose text the message already holds
/// (an error that prints its source, as most of the io crate's do) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut chain = e.chain();
    let mut text = chain.next().map(|c| c.to_string()).unwrap_or_default();
    for cause in chain {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}

#[cfg(test)]
mod tests {
    /// clap's own checks of the whole command line (names, groups, defaults).
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
