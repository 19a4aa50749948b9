//! The fault screen on a simulated board in motion: one gyro of the array goes wrong (stuck,
//! dead, spikes, a bias jump, saturated, dropped out, much noisier) at a random moment; the
//! default filters' RMSE against the true rate stays within 1.5x of their RMSE on the same run
//! without the fault, and the screen names the gyro and the kind. On the run without a fault
//! it names nothing.

mod boards;

use boards::{mean_of, motion};
use gyroarray::filter::{Calibration, FaultEvent, FaultKind, FilterSpec, Tuning};
use gyroarray::rng::Stream;
use gyroarray::sim::{ArraySim, ProfileSpec, presets};

fn board(gyros: u64, rate_hz: f64, sensor_hz: Option<f64>) -> gyroarray::sim::SimConfig {
    let mut c = presets::paper();
    c.gyros = Some(gyros);
    c.rate_hz = Some(rate_hz);
    c.sensor.bandwidth_hz = sensor_hz;
    if gyros != 4 {
        // The preset's correlations are for four gyros (a negative one is not a correlation of
        // more): independent gyros.
        c.correlation = Default::default();
    }
    c
}

fn run(
    cfg: &gyroarray::sim::SimConfig,
    profile: Option<ProfileSpec>,
    samples: u64,
    seed: u64,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut c = cfg.clone();
    c.samples = Some(samples);
    c.profile = profile.or(Some(ProfileSpec::Static { rate_dps: 0.0 }));
    let d = ArraySim::new(&c).expect("valid board").generate(seed);
    (d.columns(), d.truth)
}

#[derive(Debug, Clone, Copy)]
enum Inject {
    Stuck,
    Dead,
    Spikes,
    BiasJump,
    Saturated,
    Dropout,
    Noisier,
}

/// Injects the fault from sample `from`; where it shows first (the first spike; a gyro whose
/// range is 90% of the motion's peak saturates from the first sample beyond it).
fn inject(col: &mut [f64], kind: Inject, from: usize, seed: u64) -> usize {
    let mut s = Stream::new(seed, 9, 0);
    let held = col[from - 1];
    let mut first = None;
    if let Inject::Saturated = kind {
        let range = 0.9 * col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let first = col.iter().position(|v| v.abs() > range).expect("the motion exceeds the range");
        col.iter_mut().for_each(|v| *v = v.clamp(-range, range));
        return first;
    }
    for (k, v) in col.iter_mut().enumerate().skip(from) {
        match kind {
            Inject::Stuck => *v = held,
            Inject::Dead => *v = 0.0,
            Inject::Spikes => {
                if s.uniform() < 0.01 {
                    *v += if s.uniform() < 0.5 { 200.0 } else { -200.0 };
                    first = first.or(Some(k));
                }
            }
            Inject::BiasJump => *v += 5.0,
            Inject::Saturated => {}
            Inject::Dropout => {
                if k < from + 3000 {
                    *v = f64::NAN
                }
            }
            Inject::Noisier => *v += 0.8 * s.normal(),
        }
    }
    first.unwrap_or(from)
}

fn rmse(y: &[f64], truth: &[f64], from: usize) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for (a, b) in y[from..].iter().zip(&truth[from..]) {
        s += (a - b) * (a - b);
        n += 1;
    }
    (s / n as f64).sqrt()
}

fn std_dev(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
}

fn filter(method: &str, tuning: &Tuning, cols: &[Vec<f64>]) -> (Vec<f64>, Vec<FaultEvent>) {
    let spec: FilterSpec = method.parse().expect("a method");
    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let gyroarray::filter::Filter::Causal(mut f) = spec.build(tuning).expect("builds") else { panic!("causal") };
    let y = f.process_columns(&view).expect("runs");
    (y, f.faults().to_vec())
}

/// What the screen must call each injected fault.
fn named(kind: Inject, k: &FaultKind) -> bool {
    match kind {
        Inject::Stuck => matches!(k, FaultKind::Stuck { .. }),
        Inject::Dead => matches!(k, FaultKind::Dead),
        Inject::Spikes => matches!(k, FaultKind::Spikes { .. }),
        Inject::BiasJump => matches!(k, FaultKind::BiasJump { .. }),
        Inject::Saturated => matches!(k, FaultKind::Saturated { .. }),
        Inject::Dropout => matches!(k, FaultKind::Dropout),
        Inject::Noisier => matches!(k, FaultKind::Noisier { .. }),
    }
}

#[test]
fn one_bad_gyro_of_four_is_set_aside_and_named() {
    let rate = 150.0;
    let cfg = board(4, rate, Some(40.0));
    let (still, _) = run(&cfg, None, 30_000, 11);
    let view: Vec<&[f64]> = still.iter().map(Vec::as_slice).collect();
    let tuning =
        Tuning::from_calibration(Calibration::from_data(&view, rate, None).expect("calibrates")).expect("tunes");
    let samples = 12_000;
    for seed in [21u64, 22] {
        let (cols, truth) = run(&cfg, Some(motion(rate, samples as usize, seed)), samples, seed);
        let skip = 300;
        for method in ["kalman", "sage-husa"] {
            let (y, faults) = filter(method, &tuning, &cols);
            assert!(faults.is_empty(), "{method}, seed {seed}: false alarms on a good array: {faults:?}");
            let clean = rmse(&y, &truth, skip);
            eprintln!("{method} seed {seed}: clean RMSE {clean:.4} deg/s");
            for kind in [
                Inject::Stuck,
                Inject::Dead,
                Inject::Spikes,
                Inject::BiasJump,
                Inject::Saturated,
                Inject::Dropout,
                Inject::Noisier,
            ] {
                let mut bad = cols.clone();
                let mut s = Stream::new(seed, 3, 0);
                let from = inject(&mut bad[1], kind, 1000 + (s.uniform() * 8000.0) as usize, seed);
                let (y, faults) = filter(method, &tuning, &bad);
                let ratio = rmse(&y, &truth, skip) / clean;
                eprintln!("{method} seed {seed} {kind:?} from {from}: {ratio:.3}x, {faults:?}");
                assert!(ratio <= 1.5, "{method}, seed {seed}, {kind:?} from {from}: {ratio:.3}x the clean RMSE");
                let first = faults.first().unwrap_or_else(|| panic!("{method} {kind:?}: nothing found"));
                assert_eq!(first.gyro, 1, "{method} {kind:?}: {faults:?}");
                assert!(named(kind, &first.kind), "{method} {kind:?}: called {:?}", first.kind);
                assert!(faults.iter().all(|f| f.gyro == 1), "{method} {kind:?}: {faults:?}");
                assert!(
                    first.from >= from as u64 - 1 && first.from < (from as u64) + rate as u64,
                    "{method} {kind:?}: found at {} for {from}",
                    first.from
                );
            }
        }
    }
}

/// Other arrays: rates from 50 Hz to 1 kHz, 3 to 64 gyros, with and without a sensor
/// low-pass. No false alarm at rest or in motion; a stuck gyro and a bias jump are set aside,
/// and the output stays within 1.5x of the run without the fault.
#[test]
fn other_arrays_rest_and_motion() {
    for (rate, n, sensor, seed) in [
        (50.0, 4u64, Some(20.0), 31u64),
        (1000.0, 3, None, 32),
        (200.0, 8, Some(50.0), 33),
        (1000.0, 16, Some(100.0), 34),
        (200.0, 32, Some(50.0), 35),
        (500.0, 64, None, 36),
    ] {
        let cfg = board(n, rate, sensor);
        let samples = (60.0 * rate) as u64;
        let (still, _) = run(&cfg, None, (30.0 * rate) as u64, seed);
        let view: Vec<&[f64]> = still.iter().map(Vec::as_slice).collect();
        let tuning =
            Tuning::from_calibration(Calibration::from_data(&view, rate, None).expect("calibrates")).expect("tunes");
        let (ys, faults) = filter("kalman", &tuning, &still);
        assert!(faults.is_empty(), "{rate} Hz, {n} gyros at rest: {faults:?}");
        let skip = (2.0 * rate) as usize;
        let rest_ratio = std_dev(&ys[skip..]) / std_dev(&mean_of(&still)[skip..]);
        let (cols, truth) = run(&cfg, Some(motion(rate, samples as usize, seed)), samples, seed);
        let (y, faults) = filter("kalman", &tuning, &cols);
        assert!(faults.is_empty(), "{rate} Hz, {n} gyros in motion: {faults:?}");
        let clean = rmse(&y, &truth, skip);
        let moving_ratio = clean / rmse(&mean_of(&cols), &truth, skip);
        eprintln!(
            "{rate} Hz, {n} gyros: at rest {rest_ratio:.3}x the mean's std, in motion {moving_ratio:.3}x its RMSE"
        );
        for kind in [Inject::Stuck, Inject::BiasJump, Inject::Spikes] {
            let mut bad = cols.clone();
            let from = inject(&mut bad[n as usize - 1], kind, samples as usize / 3, seed);
            let (y, faults) = filter("kalman", &tuning, &bad);
            let ratio = rmse(&y, &truth, skip) / clean;
            eprintln!("{rate} Hz, {n} gyros, {kind:?}: {ratio:.3}x, {:?}", faults.first());
            let first = faults.first().unwrap_or_else(|| panic!("{rate} Hz, {n} gyros, {kind:?}: nothing found"));
            assert_eq!(first.gyro, n as usize - 1, "{rate} Hz, {n} gyros, {kind:?}: {faults:?}");
            assert!(named(kind, &first.kind), "{rate} Hz, {n} gyros, {kind:?}: called {:?}", first.kind);
            assert!(first.from + 1 >= from as u64 && first.from < from as u64 + rate as u64, "{first:?} for {from}");
            assert!(ratio <= 1.5, "{rate} Hz, {n} gyros, {kind:?}: {ratio:.3}x");
        }
    }
}

/// Two gyros: a disagreement is reported, neither is set aside; one gyro: a stuck value is
/// reported, nothing is set aside (there is nothing to replace it with).
#[test]
fn two_gyros_report_one_gyro_self_tests() {
    let rate = 100.0;
    let cfg = board(2, rate, Some(20.0));
    let (cols, _) = run(&cfg, Some(motion(rate, 6000, 41)), 6000, 41);
    let tuning = Tuning::new(2).and_then(|t| t.with_rate(rate)).expect("tunes");
    let (_, faults) = filter("average:weights=equal", &tuning, &cols);
    assert!(faults.is_empty(), "{faults:?}");
    let mut bad = cols.clone();
    inject(&mut bad[1], Inject::BiasJump, 3000, 41);
    let (_, faults) = filter("average:weights=equal", &tuning, &bad);
    let f = faults.first().expect("the disagreement is reported");
    assert!(matches!(f.kind, FaultKind::Disagree { with: 1, .. }) && !f.set_aside, "{faults:?}");
    assert!(f.from >= 3000 && f.from < 3100, "{f:?}");
    let one = Tuning::new(1).and_then(|t| t.with_rate(rate)).expect("tunes");
    let mut single = vec![cols[0].clone()];
    inject(&mut single[0], Inject::Dead, 3000, 41);
    let (y, faults) = filter("average:weights=equal", &one, &single);
    let f = faults.first().expect("the dead gyro is reported");
    assert!(matches!(f.kind, FaultKind::Dead) && !f.set_aside, "{faults:?}");
    assert_eq!(y[5000], 0.0, "one gyro's output is its own reading");
}
