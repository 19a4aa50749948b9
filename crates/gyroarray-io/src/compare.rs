//! The paper's experiment on a recording or a simulation, as `gyroarray compare` and the
//! Python `compare` run it: the static data, the moving tests (the paper's sine, a broadband
//! hand-held motion, or a recording with its true rate), every method on the single gyro and
//! the array ([`gyroarray::experiment::compare`]), and the report's schema
//! (`gyroarray.compare/2`, [`Compared::to_json`]).
//!
//! ```
//! use gyroarray_io::compare::{Broadband, CompareJob, Static};
//! let mut job = CompareJob::new(Static::simulation("paper", 1)?);
//! job.broadband = Broadband::None;
//! job.setup.methods = vec!["raw".parse()?, "kalman".parse()?];
//! let done = job.run(|_, _| ())?;
//! let json = done.to_json();
//! // raw and kalman, each on the single gyro and on the array; the sine test.
//! assert_eq!((json.schema, json.static_rows.len(), json.moving.len()), ("gyroarray.compare/2", 4, 2));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{Columns, IoError, Model, ReadOptions, Recording, Source as Input};
use gyroarray::ConfigError;
use gyroarray::experiment::{CompareError, Data, MovingData, Row, Setup, Signal, Traces};
use gyroarray::filter::Calibration;
use gyroarray::sim::{ArraySim, Profile, ProfileSpec, SimConfig, presets};
use serde::Serialize;
use std::path::Path;

/// The built-in broadband motion (see `data/README.md`): the KTH MIMU4444 array's random
/// motion, its z gyros averaged, smoothed at 8 Hz, scaled to a std of 40 deg/s.
pub const KTH_MOTION: &str = include_str!("../data/kth_random_motion.csv");

/// The report's schema.
pub const COMPARE_SCHEMA: &str = "gyroarray.compare/2";

/// The data at rest the experiment runs on.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum Static {
    /// A recording at rest (the moving tests are its noise plus a motion through its sensor's
    /// low-pass).
    Recording(Box<Recording>),
    /// A simulation (the moving tests are the same array simulated in motion).
    Simulation {
        /// Its name for the report (a preset's, or a config file's).
        name: String,
        /// The configuration.
        config: Box<SimConfig>,
        /// The seed of the static run (the moving runs take the next seeds).
        seed: u64,
    },
}

impl Static {
    /// The simulation of a preset (`paper`, `mpu6050`) or of a config file (`*.toml`).
    pub fn simulation(name: &str, seed: u64) -> Result<Self, CompareJobError> {
        let config = if name.ends_with(".toml") {
            crate::load_sim_config(Path::new(name)).map_err(CompareJobError::Io)?
        } else {
            presets::preset(name).map_err(CompareJobError::Preset)?
        };
        Ok(Static::Simulation { name: name.to_string(), config: Box::new(config), seed })
    }
}

/// The broadband moving test.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Broadband {
    /// The built-in hand-held motion ([`KTH_MOTION`]).
    Kth,
    /// No broadband test.
    None,
    /// A true-rate table, (time s, rate deg/s), described as `description`.
    Table {
        /// The points.
        points: Vec<[f64; 2]>,
        /// What it is, for the report.
        description: String,
    },
}

impl Broadband {
    /// `kth`, `none`, or the path of a CSV of `time_s,rate_dps`.
    pub fn parse(text: &str) -> Result<Self, IoError> {
        Ok(match text {
            "kth" => Broadband::Kth,
            "none" => Broadband::None,
            path => Broadband::Table {
                points: crate::read_profile_csv(Path::new(path))?,
                description: format!("broadband: the true rate of {path}"),
            },
        })
    }

    /// The points and the description (None: no test).
    fn table(&self) -> Result<Option<Table>, IoError> {
        Ok(match self {
            Broadband::None => None,
            Broadband::Kth => Some((
                crate::parse_profile_csv(KTH_MOTION, Path::new("<built-in kth_random_motion.csv>"))?,
                "broadband: a hand-held motion (the KTH MIMU4444 array's random motion, 8 Hz, std 40 deg/s)".into(),
            )),
            Broadband::Table { points, description } => Some((points.clone(), description.clone())),
        })
    }
}

/// The sine test's `AMPLITUDE_DPS:FREQUENCY_HZ` (a finite amplitude, a frequency > 0), None
/// when the text is not that.
pub fn parse_sine(text: &str) -> Option<(f64, f64)> {
    let (a, f) = text.split_once(':')?;
    let (a, f): (f64, f64) = (a.trim().parse().ok()?, f.trim().parse().ok()?);
    (a.is_finite() && f.is_finite() && f > 0.0).then_some((a, f))
}

/// A moving recording: its gyro columns and its true rate (a `truth` column).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct MovingRecording {
    /// The gyro columns (as the static data's).
    pub gyros: Recording,
    /// The true rate, deg/s.
    pub truth: Vec<f64>,
    /// The test's name (the file's stem).
    pub name: String,
    /// What it is, for the report.
    pub description: String,
}

impl MovingRecording {
    /// Reads a CSV recording with a `truth` column: read once (it may be stdin), its columns
    /// picked twice from memory.
    pub fn read(source: Input, opts: &ReadOptions) -> Result<Self, IoError> {
        use std::io::Read;
        let Input { name, mut reader, .. } = source;
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|e| IoError::io(&name, e))?;
        let mut o = opts.csv();
        let size = Some(bytes.len() as u64);
        let gyros = crate::usable(crate::read_csv_sized(&bytes[..], &name, &o, size)?, name.clone())?;
        o.columns = Columns::Named(vec!["truth".into()]);
        let truth = crate::read_csv(&bytes[..], &name, &o)?.channels.into_iter().next().unwrap_or_default();
        let (test, description) = if name.as_os_str() == "<stdin>" {
            ("stdin".to_string(), "the recording on stdin".to_string())
        } else {
            let stem = name.file_stem().map_or("moving".into(), |s| s.to_string_lossy().into_owned());
            (stem, format!("the recording {}", name.display()))
        };
        Ok(Self { gyros, truth, name: test, description })
    }
}

/// What was compared, for the report.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Source {
    /// The report's title: the file, or the simulation and its seed.
    pub title: String,
    /// The gyros' names.
    pub names: Vec<String>,
    /// The sample rate, Hz.
    pub rate_hz: f64,
    /// The paper's preset (its figures are printed beside ours).
    pub paper: bool,
    /// A simulation (else a recording).
    pub simulated: bool,
    /// The moving tests: name, description, whether it is the paper's sine.
    pub tests: Vec<(String, String, bool)>,
    /// Each gyro's sensor low-pass, Hz (0: none; one value: all gyros'), the probes' path.
    pub sensor_hz: Vec<f64>,
}

/// One moving test's data.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Test {
    /// The gyros' rates, one vector per gyro, deg/s.
    pub channels: Vec<Vec<f64>>,
    /// The true rate, deg/s.
    pub truth: Vec<f64>,
}

/// Why the experiment could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareJobError {
    /// A file could not be read.
    #[error(transparent)]
    Io(IoError),
    /// No such preset.
    #[error("{}", .0.why())]
    Preset(ConfigError),
    /// The simulation's configuration is not valid.
    #[error("{0}")]
    Simulation(ConfigError),
    /// The static recording has gaps (fill them: read it with [`crate::GapMode::Interpolate`]).
    #[error("{file}: compare needs one stretch without gaps")]
    Gaps {
        /// The recording.
        file: String,
    },
    /// The recording gives no noise model.
    #[error("{file}: cannot calibrate from it: {source}")]
    Calibrate {
        /// The recording.
        file: String,
        /// Why.
        source: ConfigError,
    },
    /// The model is for another array.
    #[error("the model is for {gyros} gyros at {rate_hz} Hz, {file} has {data_gyros} at {data_hz} Hz")]
    ModelArray {
        /// Gyros of the model.
        gyros: usize,
        /// Its rate, Hz.
        rate_hz: f64,
        /// The data.
        file: String,
        /// The data's gyros.
        data_gyros: usize,
        /// The data's rate, Hz.
        data_hz: f64,
    },
    /// Explicit matrices: compare tunes every method from a calibration.
    #[error("compare tunes every method from a calibration, not explicit matrices")]
    ModelMatrices,
    /// The moving recording has another number of gyros.
    #[error("{file}: {got} gyro columns, the static data has {want}")]
    MovingGyros {
        /// The moving recording.
        file: String,
        /// Its gyros.
        got: usize,
        /// The static data's.
        want: usize,
    },
    /// The moving recording has another rate.
    #[error("{file}: {got} Hz, the static data is at {want} Hz")]
    MovingRate {
        /// The moving recording.
        file: String,
        /// Its rate, Hz.
        got: f64,
        /// The static data's, Hz.
        want: f64,
    },
    /// No such column for the single gyro.
    #[error("no column `{column}` for the single gyro; one of {} or 1..={}", .names.join(", "), .names.len())]
    Single {
        /// The column asked for.
        column: String,
        /// The gyros' names.
        names: Vec<String>,
    },
    /// The experiment itself failed on the data titled `title`.
    #[error("{title}: {source}")]
    Experiment {
        /// The report's title.
        title: String,
        /// Why.
        source: CompareError,
    },
}

/// The experiment: the static data, the moving tests, the model, the methods.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct CompareJob {
    /// The data at rest.
    pub statics: Static,
    /// The sine test: amplitude deg/s, frequency Hz.
    pub sine: (f64, f64),
    /// The broadband test.
    pub broadband: Broadband,
    /// A moving recording in place of the sine and broadband tests.
    pub moving: Option<MovingRecording>,
    /// Also run the last moving test with one gyro stuck from 1.5 s after the burn-in (arrays
    /// of 4 or more; on by default).
    pub one_bad_gyro: bool,
    /// The noise model (a calibration); None: calibrated from the static data (a
    /// simulation's filters are tuned from its own static run).
    pub model: Option<Model>,
    /// The methods, the bandwidth (the single gyro from `single`).
    pub setup: Setup,
    /// The single gyro by column name or 1-based index (None: the first).
    pub single: Option<String>,
}

/// What the experiment gives: what was compared, the data, the rows of every method, the
/// traces of the report's figures.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Compared {
    /// What was compared.
    pub source: Source,
    /// The static data, one vector per gyro.
    pub statics: Vec<Vec<f64>>,
    /// The moving tests' data.
    pub tests: Vec<Test>,
    /// The setup as run (with the calibration used).
    pub setup: Setup,
    /// One row per method and signal.
    pub rows: Vec<Row>,
    /// The outputs the report draws.
    pub traces: Traces,
}

impl CompareJob {
    /// The default experiment on `statics`: the paper's sine 20 sin(2 pi 0.1 t) deg/s, the
    /// built-in broadband motion, every method.
    pub fn new(statics: Static) -> Self {
        Self {
            statics,
            sine: (20.0, 0.1),
            broadband: Broadband::Kth,
            one_bad_gyro: true,
            moving: None,
            model: None,
            setup: Setup::default(),
            single: None,
        }
    }

    /// Runs it, `progress(done, total)` after each filter run.
    pub fn run(self, progress: impl FnMut(usize, usize) + Send) -> Result<Compared, CompareJobError> {
        let (amp, freq) = self.sine;
        let bb = self.broadband.table().map_err(CompareJobError::Io)?;
        let (mut source, statics, mut tests, cal) = match &self.statics {
            Static::Recording(rec) => from_recording(rec, self.model.clone(), (amp, freq), bb)?,
            Static::Simulation { name, config, seed } => {
                from_simulation(name, config, *seed, self.model.clone(), (amp, freq), bb)?
            }
        };
        if let Some(m) = self.moving {
            let file = m.gyros.source.display().to_string();
            if m.gyros.channels.len() != statics.len() {
                return Err(CompareJobError::MovingGyros { file, got: m.gyros.channels.len(), want: statics.len() });
            }
            if (m.gyros.rate_hz - source.rate_hz).abs() > 1e-6 * source.rate_hz {
                return Err(CompareJobError::MovingRate { file, got: m.gyros.rate_hz, want: source.rate_hz });
            }
            tests = vec![Test { channels: m.gyros.channels, truth: m.truth }];
            source.tests = vec![(m.name, m.description, false)];
        }
        let mut setup = self.setup;
        if let Some(col) = &self.single {
            setup.single = column_index(&source.names, col)
                .ok_or_else(|| CompareJobError::Single { column: col.clone(), names: source.names.clone() })?;
        }
        // One bad gyro: the last moving test again, a gyro other than the single one stuck at
        // its value from 1.5 s after the burn-in on (an array of 4 or more: one of them may
        // fail; the report's 3 s window after the burn-in shows it happen).
        let n = statics.len();
        if self.one_bad_gyro
            && n >= 4
            && let Some(last) = tests.last()
        {
            let bad = (setup.single + 1) % n;
            let mut t = last.clone();
            let from = (((setup.burn_in_s + 1.5) * source.rate_hz) as usize).min(t.truth.len() / 2);
            if let Some(&held) = t.channels[bad].get(from.saturating_sub(1)) {
                t.channels[bad][from..].iter_mut().for_each(|v| *v = held);
                let (name, _, _) = source.tests.last().cloned().unwrap_or_default();
                source.tests.push((
                    "one bad gyro".into(),
                    format!(
                        "the {name} test with {} stuck from {:.1} s on",
                        source.names[bad],
                        from as f64 / source.rate_hz
                    ),
                    false,
                ));
                tests.push(t);
            }
        }
        setup.calibration = cal;
        let s: Vec<&[f64]> = statics.iter().map(Vec::as_slice).collect();
        let test_cols: Vec<Vec<&[f64]>> =
            tests.iter().map(|t| t.channels.iter().map(Vec::as_slice).collect()).collect();
        let moving_data: Vec<MovingData<'_>> = tests
            .iter()
            .zip(&test_cols)
            .zip(&source.tests)
            .map(|((t, c), (name, _, _))| MovingData::new(name, c, &t.truth))
            .collect();
        let data = Data::new(source.rate_hz, &s, moving_data).with_sensor(source.sensor_hz.clone());
        let (rows, traces) = gyroarray::experiment::compare(&setup, &data, progress)
            .map_err(|source_| CompareJobError::Experiment { title: source.title.clone(), source: source_ })?;
        Ok(Compared { source, statics, tests, setup, rows, traces })
    }
}

type Loaded = (Source, Vec<Vec<f64>>, Vec<Test>, Option<Calibration>);

/// A true-rate table's points (time s, rate deg/s) and its description.
type Table = (Vec<[f64; 2]>, String);

/// The calibration of `model`, for `names.len()` gyros at `rate`.
fn calibration(
    model: Option<Model>,
    names: &[String],
    rate: f64,
    src: &str,
) -> Result<Option<Calibration>, CompareJobError> {
    match model {
        None => Ok(None),
        Some(Model::Calibration(cal, _)) if cal.gyros == names.len() && (cal.rate_hz / rate - 1.0).abs() <= 0.01 => {
            Ok(Some(cal))
        }
        Some(Model::Calibration(cal, _)) => Err(CompareJobError::ModelArray {
            gyros: cal.gyros,
            rate_hz: cal.rate_hz,
            file: src.to_string(),
            data_gyros: names.len(),
            data_hz: rate,
        }),
        Some(Model::Matrices(_)) => Err(CompareJobError::ModelMatrices),
    }
}

/// The experiment's data from a recording at rest: each motion through the sensor's
/// low-pass (its bandwidth from the calibration), added to each gyro's own noise (its mean
/// removed).
fn from_recording(
    rec: &Recording,
    model: Option<Model>,
    (amp, freq): (f64, f64),
    bb: Option<Table>,
) -> Result<Loaded, CompareJobError> {
    let src = rec.source.display().to_string();
    if !rec.gaps.is_empty() {
        return Err(CompareJobError::Gaps { file: src });
    }
    let cal = match calibration(model, &rec.names, rec.rate_hz, &src)? {
        Some(c) => c,
        None => Calibration::from_data(&rec.columns(), rec.rate_hz, None)
            .map_err(|source| CompareJobError::Calibrate { file: src.clone(), source })?,
    };
    let (len, rate) = (rec.len(), rec.rate_hz);
    let synth = |truth: Vec<f64>| -> Test {
        let seen = gyroarray::experiment::through_sensor(&truth, cal.sensor_bandwidth_hz.unwrap_or(0.0), rate);
        let channels = rec
            .channels
            .iter()
            .map(|c| {
                let m = gyroarray::metrics::mean(c);
                c.iter().zip(&seen).map(|(v, t)| v - m + t).collect()
            })
            .collect();
        Test { channels, truth }
    };
    let mut tests = Vec::new();
    let mut info = Vec::new();
    let w: Vec<f64> = (0..len).map(|k| amp * (2.0 * std::f64::consts::PI * freq * k as f64 / rate).sin()).collect();
    tests.push(synth(w));
    info.push(("sine".to_string(), format!("the sine {amp} sin(2 pi {freq} t) deg/s"), false));
    if let Some((points, what)) = bb {
        let (end, profile) = table_profile(&points);
        let k_end = ((end * rate) as usize).min(len);
        let mut t = synth((0..k_end).map(|k| profile.rate(k as f64 / rate)).collect());
        t.channels.iter_mut().for_each(|c| c.truncate(k_end));
        tests.push(t);
        info.push(("broadband".to_string(), what, false));
    }
    let source = Source {
        title: src,
        names: rec.names.clone(),
        rate_hz: rec.rate_hz,
        paper: false,
        simulated: false,
        tests: info,
        sensor_hz: cal.sensor_bandwidth_hz.into_iter().collect(),
    };
    Ok((source, rec.channels.clone(), tests, Some(cal)))
}

/// A table's end, s, and its profile.
fn table_profile(points: &[[f64; 2]]) -> (f64, Profile) {
    let end = points.last().map_or(0.0, |p| p[0]);
    (end, Profile::Table { times: points.iter().map(|p| p[0]).collect(), rates: points.iter().map(|p| p[1]).collect() })
}

/// The experiment's data from a simulation: its static run, and the same array in motion.
fn from_simulation(
    name: &str,
    cfg: &SimConfig,
    seed: u64,
    model: Option<Model>,
    (amp, freq): (f64, f64),
    bb: Option<Table>,
) -> Result<Loaded, CompareJobError> {
    let sim = ArraySim::new(cfg).map_err(CompareJobError::Simulation)?;
    let st = sim.generate(seed);
    let names: Vec<String> = (1..=st.gyros).map(|i| format!("gyro_{i}")).collect();
    let run = |profile: ProfileSpec, samples: Option<u64>, seed: u64| -> Result<Test, CompareJobError> {
        let mut moving = cfg.clone();
        moving.profile = Some(profile);
        if let Some(s) = samples {
            (moving.samples, moving.duration_s) = (Some(s), None);
        }
        let d = ArraySim::new(&moving).map_err(CompareJobError::Simulation)?.generate(seed);
        Ok(Test { channels: d.columns(), truth: d.truth })
    };
    let mut tests = vec![run(
        ProfileSpec::Sine { amplitude_dps: amp, frequency_hz: freq, phase_deg: 0.0, offset_dps: 0.0 },
        None,
        seed + 1,
    )?];
    let paper_sine = name == "paper" && (amp, freq) == (20.0, 0.1);
    let mut info = vec![(
        "sine".to_string(),
        if paper_sine {
            "the paper's sine 20 sin(0.628 t) deg/s".to_string()
        } else {
            format!("the sine {amp} sin(2 pi {freq} t) deg/s")
        },
        paper_sine,
    )];
    if let Some((points, what)) = bb {
        let end = points.last().map_or(0.0, |p| p[0]);
        let samples = (end * sim.rate_hz()).floor() as u64;
        tests.push(run(ProfileSpec::Table { points }, Some(samples), seed + 2)?);
        info.push(("broadband".to_string(), what, false));
    }
    let source = Source {
        title: format!("simulation `{name}` (seed {seed})"),
        names: names.clone(),
        rate_hz: st.rate_hz,
        paper: name == "paper",
        simulated: true,
        tests: info,
        sensor_hz: sim.gyros().iter().map(|g| g.bandwidth_hz).collect(),
    };
    let cal = calibration(model, &names, st.rate_hz, &source.title)?;
    Ok((source, st.columns(), tests, cal))
}

/// The single gyro by column name or 1-based index, None when `names` has no such column.
pub fn column_index(names: &[String], col: &str) -> Option<usize> {
    names.iter().position(|n| n == col).or_else(|| match col.parse::<usize>() {
        Ok(i) if (1..=names.len()).contains(&i) => Some(i - 1),
        _ => None,
    })
}

/// A row at rest of the report (`gyroarray.compare/2`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct StaticJson {
    /// single or array.
    pub signal: &'static str,
    /// The method as `--methods` writes it.
    pub method: String,
    /// Whether each output uses only the samples up to it.
    pub causal: bool,
    /// 1-sigma std at rest, deg/s.
    pub std_dps: f64,
    /// Over the raw signal's.
    pub std_ratio_to_raw: Option<f64>,
    /// Mean at rest, deg/s.
    pub bias_dps: f64,
    /// Angle random walk, deg/sqrt(h).
    pub arw_deg_sqrt_h: Option<f64>,
    /// Its interval.
    pub arw_ci_deg_sqrt_h: Option<[f64; 2]>,
    /// Only an upper bound was resolved.
    pub arw_upper_bound_only: Option<bool>,
    /// Bias instability, deg/h.
    pub bias_instability_deg_h: Option<f64>,
    /// Its interval.
    pub bias_instability_ci_deg_h: Option<[f64; 2]>,
    /// The Allan curve is below the filter's time constant (its terms are the filter's).
    pub allan_below_filter: bool,
    /// At rest (the small probe); null: above the probe's top tone.
    pub bandwidth_hz: Option<f64>,
    /// Group delay at rest, s.
    pub delay_s: f64,
    /// In motion (the large probe).
    pub bandwidth_motion_hz: Option<f64>,
    /// Group delay in motion, s.
    pub delay_motion_s: f64,
}

/// A row of a moving test.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct MovingJson {
    /// single or array.
    pub signal: &'static str,
    /// The method.
    pub method: String,
    /// RMSE against the true rate, deg/s.
    pub rmse_dps: f64,
    /// Over the raw signal's.
    pub rmse_ratio_to_raw: Option<f64>,
    /// The error's std, deg/s.
    pub error_std_dps: f64,
    /// The lag that fits the output best to the truth, s.
    pub lag_s: f64,
}

/// A moving test.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct TestJson {
    /// Its name.
    pub test: String,
    /// What it is.
    pub description: String,
    /// Its rows.
    pub rows: Vec<MovingJson>,
}

/// The report (`gyroarray.compare/2`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct CompareJson {
    /// [`COMPARE_SCHEMA`].
    pub schema: &'static str,
    /// The sample rate, Hz.
    pub rate_hz: f64,
    /// The rows at rest.
    #[serde(rename = "static")]
    pub static_rows: Vec<StaticJson>,
    /// The moving tests.
    pub moving: Vec<TestJson>,
}

/// The raw row of `signal`.
pub fn raw_of(rows: &[Row], signal: Signal) -> Option<&Row> {
    rows.iter().find(|x| x.signal == signal && x.method.to_string() == "raw")
}

/// `r`'s std over its signal's raw one.
pub fn std_ratio(rows: &[Row], r: &Row) -> Option<f64> {
    raw_of(rows, r.signal).map(|raw| r.std_dps / raw.std_dps)
}

/// `r`'s RMSE on test `t` over its signal's raw one.
pub fn rmse_ratio(rows: &[Row], r: &Row, t: usize) -> Option<f64> {
    raw_of(rows, r.signal).map(|raw| r.moving[t].rmse_dps / raw.moving[t].rmse_dps)
}

impl Compared {
    /// The report's JSON.
    pub fn to_json(&self) -> CompareJson {
        let rows = &self.rows;
        CompareJson {
            schema: COMPARE_SCHEMA,
            rate_hz: self.source.rate_hz,
            static_rows: rows
                .iter()
                .map(|r| StaticJson {
                    signal: r.signal.name(),
                    method: r.method.to_string(),
                    causal: r.causal,
                    std_dps: r.std_dps,
                    std_ratio_to_raw: std_ratio(rows, r),
                    bias_dps: r.bias_dps,
                    arw_deg_sqrt_h: r.arw_deg_sqrt_h.map(|t| t.value),
                    arw_ci_deg_sqrt_h: r.arw_deg_sqrt_h.map(|t| [t.ci_low, t.ci_high]),
                    arw_upper_bound_only: r.arw_deg_sqrt_h.map(|t| t.upper_bound_only),
                    bias_instability_deg_h: r.bias_instability_deg_h.map(|t| t.value),
                    bias_instability_ci_deg_h: r.bias_instability_deg_h.map(|t| [t.ci_low, t.ci_high]),
                    allan_below_filter: r.allan_below_filter,
                    bandwidth_hz: r.bandwidth_hz,
                    delay_s: r.delay_s,
                    bandwidth_motion_hz: r.bandwidth_motion_hz,
                    delay_motion_s: r.delay_motion_s,
                })
                .collect(),
            moving: self
                .source
                .tests
                .iter()
                .enumerate()
                .map(|(t, (name, what, _))| TestJson {
                    test: name.clone(),
                    description: what.clone(),
                    rows: rows
                        .iter()
                        .map(|r| MovingJson {
                            signal: r.signal.name(),
                            method: r.method.to_string(),
                            rmse_dps: r.moving[t].rmse_dps,
                            rmse_ratio_to_raw: rmse_ratio(rows, r, t),
                            error_std_dps: r.moving[t].error_std_dps,
                            lag_s: r.moving[t].lag_s,
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    /// The report's JSON as text (pretty, a newline at the end).
    pub fn to_json_text(&self) -> Result<String, serde_json::Error> {
        let mut t = serde_json::to_string_pretty(&self.to_json())?;
        t.push('\n');
        Ok(t)
    }
}
