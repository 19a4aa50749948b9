//! The default filters across the arrays people build (issue 25, item 8): rates {50, 100,
//! 200, 1000, 2000} Hz x N {1, 2, 4, 16, 64} gyros x sensor low-pass {0.1, 0.25, 0.4 fs,
//! none}. Each board is calibrated on its own static run (30 s, and at least [`CAL_SAMPLES`])
//! and `kalman` filters another static run and a broadband motion (twelve sines, 0.05-4 Hz,
//! 40 deg/s rms), 30 s each; no fault may be reported on either. docs/filters.md, "Every array
//! (the grid)", gives the figures, and [`TODAY`] holds them: each board is held to them + 20%
//! (in motion never above the raw mean's error by more than 5%). The acceptance (at
//! rest 0.6x the raw mean's, 0.75x for one gyro; in motion 0.8x, 0.9x for one gyro) is met by
//! the boards the docs say, not by all: where a board misses it, the test runs the ladder's own
//! fixed filters on the same samples (at rest its rest rung alone, which nothing the ladder
//! does at rest can beat; in motion the best of its constant-jerk rungs alone, or the raw
//! mean) and holds the ladder to within 20% of them. At 50-200 Hz behind a sensor at 0.1-0.25
//! fs the paper preset's flicker dominates below the rest bandwidth (0.5 Hz), and the rest rung
//! alone gives 0.55-1.02x; without a low-pass no fixed rung follows a 4 Hz motion sampled
//! 12-50 times per period better than the samples do (1.00x).

use gyroarray::filter::{Calibration, DEFAULT_REST_BANDWIDTH_HZ, FilterSpec, Tuning, rung_bandwidths};
mod boards;

use boards::{error, mean_of, motion, run};
use gyroarray::sim::{SimConfig, presets};

/// Every board's figures today: (rate, gyros, sensor as a share of fs, std at rest over the
/// raw mean's, RMS error in motion over the raw mean's). Each board is held to them + 20%, and
/// never above the raw mean in motion by more than 5%.
const TODAY: [(f64, u64, Option<f64>, f64, f64); 100] = [
    (50.0, 1, Some(0.1), 0.662, 0.145),
    (50.0, 1, Some(0.25), 0.683, 0.100),
    (50.0, 1, Some(0.4), 0.577, 1.000),
    (50.0, 1, None, 0.575, 1.000),
    (50.0, 2, Some(0.1), 0.682, 0.210),
    (50.0, 2, Some(0.25), 0.622, 0.187),
    (50.0, 2, Some(0.4), 0.622, 0.131),
    (50.0, 2, None, 0.649, 1.000),
    (50.0, 4, Some(0.1), 1.067, 1.000),
    (50.0, 4, Some(0.25), 0.735, 0.192),
    (50.0, 4, Some(0.4), 0.590, 0.532),
    (50.0, 4, None, 0.640, 1.003),
    (50.0, 16, Some(0.1), 0.700, 0.021),
    (50.0, 16, Some(0.25), 0.718, 1.000),
    (50.0, 16, Some(0.4), 0.549, 1.000),
    (50.0, 16, None, 0.548, 1.000),
    (50.0, 64, Some(0.1), 0.644, 0.124),
    (50.0, 64, Some(0.25), 0.630, 0.182),
    (50.0, 64, Some(0.4), 0.580, 1.000),
    (50.0, 64, None, 0.565, 1.020),
    (100.0, 1, Some(0.1), 0.575, 0.231),
    (100.0, 1, Some(0.25), 0.594, 0.581),
    (100.0, 1, Some(0.4), 0.477, 0.921),
    (100.0, 1, None, 0.373, 1.002),
    (100.0, 2, Some(0.1), 0.588, 0.191),
    (100.0, 2, Some(0.25), 0.448, 0.128),
    (100.0, 2, Some(0.4), 0.588, 0.727),
    (100.0, 2, None, 0.449, 1.000),
    (100.0, 4, Some(0.1), 0.758, 0.112),
    (100.0, 4, Some(0.25), 0.414, 0.155),
    (100.0, 4, Some(0.4), 0.402, 0.315),
    (100.0, 4, None, 0.462, 0.999),
    (100.0, 16, Some(0.1), 0.517, 0.081),
    (100.0, 16, Some(0.25), 0.443, 0.149),
    (100.0, 16, Some(0.4), 0.485, 1.000),
    (100.0, 16, None, 0.382, 1.011),
    (100.0, 64, Some(0.1), 0.638, 0.080),
    (100.0, 64, Some(0.25), 0.407, 0.109),
    (100.0, 64, Some(0.4), 0.508, 1.000),
    (100.0, 64, None, 0.389, 1.005),
    (200.0, 1, Some(0.1), 0.540, 0.143),
    (200.0, 1, Some(0.25), 0.445, 0.283),
    (200.0, 1, Some(0.4), 0.393, 0.757),
    (200.0, 1, None, 0.390, 0.882),
    (200.0, 2, Some(0.1), 0.488, 0.120),
    (200.0, 2, Some(0.25), 0.375, 0.406),
    (200.0, 2, Some(0.4), 0.317, 0.794),
    (200.0, 2, None, 0.358, 0.958),
    (200.0, 4, Some(0.1), 0.443, 0.129),
    (200.0, 4, Some(0.25), 0.401, 0.316),
    (200.0, 4, Some(0.4), 0.349, 1.000),
    (200.0, 4, None, 0.332, 0.880),
    (200.0, 16, Some(0.1), 0.641, 0.067),
    (200.0, 16, Some(0.25), 0.594, 0.152),
    (200.0, 16, Some(0.4), 0.353, 0.515),
    (200.0, 16, None, 0.445, 1.010),
    (200.0, 64, Some(0.1), 0.581, 0.096),
    (200.0, 64, Some(0.25), 0.452, 0.163),
    (200.0, 64, Some(0.4), 0.409, 0.935),
    (200.0, 64, None, 0.380, 1.004),
    (1000.0, 1, Some(0.1), 0.356, 0.613),
    (1000.0, 1, Some(0.25), 0.145, 0.704),
    (1000.0, 1, Some(0.4), 0.231, 0.644),
    (1000.0, 1, None, 0.203, 0.605),
    (1000.0, 2, Some(0.1), 0.255, 0.341),
    (1000.0, 2, Some(0.25), 0.177, 0.705),
    (1000.0, 2, Some(0.4), 0.164, 0.564),
    (1000.0, 2, None, 0.171, 0.424),
    (1000.0, 4, Some(0.1), 0.268, 0.411),
    (1000.0, 4, Some(0.25), 0.209, 0.690),
    (1000.0, 4, Some(0.4), 0.210, 0.662),
    (1000.0, 4, None, 0.193, 0.600),
    (1000.0, 16, Some(0.1), 0.306, 0.144),
    (1000.0, 16, Some(0.25), 0.183, 0.602),
    (1000.0, 16, Some(0.4), 0.213, 0.692),
    (1000.0, 16, None, 0.144, 0.619),
    (1000.0, 64, Some(0.1), 0.208, 0.105),
    (1000.0, 64, Some(0.25), 0.137, 0.339),
    (1000.0, 64, Some(0.4), 0.136, 0.689),
    (1000.0, 64, None, 0.137, 0.658),
    (2000.0, 1, Some(0.1), 0.275, 0.655),
    (2000.0, 1, Some(0.25), 0.138, 0.530),
    (2000.0, 1, Some(0.4), 0.143, 0.476),
    (2000.0, 1, None, 0.137, 0.441),
    (2000.0, 2, Some(0.1), 0.328, 0.556),
    (2000.0, 2, Some(0.25), 0.169, 0.502),
    (2000.0, 2, Some(0.4), 0.154, 0.485),
    (2000.0, 2, None, 0.140, 0.439),
    (2000.0, 4, Some(0.1), 0.218, 0.512),
    (2000.0, 4, Some(0.25), 0.190, 0.539),
    (2000.0, 4, Some(0.4), 0.109, 0.494),
    (2000.0, 4, None, 0.145, 0.446),
    (2000.0, 16, Some(0.1), 0.230, 0.204),
    (2000.0, 16, Some(0.25), 0.113, 0.528),
    (2000.0, 16, Some(0.4), 0.159, 0.491),
    (2000.0, 16, None, 0.115, 0.455),
    (2000.0, 64, Some(0.1), 0.156, 0.154),
    (2000.0, 64, Some(0.25), 0.087, 0.474),
    (2000.0, 64, Some(0.4), 0.120, 0.604),
    (2000.0, 64, None, 0.124, 0.472),
];

/// The fewest samples a calibration record has here: a sensor's corner at 0.1-0.4 fs is
/// resolved to 25% (what `calibrate` asks) on the paper preset's flicker-heavy noise from about
/// 15,000 samples (300 s at 50 Hz); on 1,500 it is not at 50 Hz.
const CAL_SAMPLES: u64 = 15_000;

fn board(gyros: u64, rate_hz: f64, sensor_hz: Option<f64>) -> SimConfig {
    let mut c = presets::paper();
    c.gyros = Some(gyros);
    c.rate_hz = Some(rate_hz);
    c.sensor.bandwidth_hz = sensor_hz;
    c.correlation = Default::default();
    c
}

#[test]
fn every_array() {
    let mut seed = 100;
    let mut table = Vec::new();
    let mut failed: Vec<String> = Vec::new();
    for rate in [50.0, 100.0, 200.0, 1000.0, 2000.0] {
        for n in [1u64, 2, 4, 16, 64] {
            for sensor in [Some(0.1), Some(0.25), Some(0.4), None] {
                seed += 1;
                let cfg = board(n, rate, sensor.map(|f| f * rate));
                let secs = if n >= 16 && rate >= 1000.0 { 12.0 } else { 30.0 };
                let samples = (secs * rate) as u64;
                // The calibration: 30 s, and at least CAL_SAMPLES.
                let (still, _) = run(&cfg, None, samples.max(CAL_SAMPLES), seed);
                let view: Vec<&[f64]> = still.iter().map(Vec::as_slice).collect();
                let label = format!("{rate} Hz, {n} gyros, sensor {sensor:?}");
                let cal = match Calibration::from_data(&view, rate, None) {
                    Ok(c) => c,
                    Err(e) => {
                        failed.push(format!("{label}: calibrate: {e}"));
                        continue;
                    }
                };
                let tuning = Tuning::from_calibration(cal).expect("tunes");
                let spec: FilterSpec = "kalman".parse().expect("a method");
                let skip = (2.0 * rate) as usize;
                let (rest, truth_rest) = run(&cfg, None, samples, seed + 1000);
                let (moving, truth) = run(&cfg, Some(motion(rate, samples as usize, seed)), samples, seed + 2000);
                let mut ratios = [0.0; 2];
                for (i, (cols, truth)) in [(&rest, &truth_rest), (&moving, &truth)].into_iter().enumerate() {
                    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
                    let gyroarray::filter::Filter::Causal(mut f) = spec.build(&tuning).expect("builds") else {
                        panic!("causal")
                    };
                    let y = f.process_columns(&view).expect("runs");
                    if !f.faults().is_empty() {
                        failed.push(format!("{label}, {}: faults {:?}", ["rest", "motion"][i], f.faults().first()));
                    }
                    ratios[i] = error(&y, truth, skip) / error(&mean_of(cols), truth, skip);
                }
                let Some(&(.., rest_today, motion_today)) =
                    TODAY.iter().find(|(r, g, f, ..)| (*r, *g, *f) == (rate, n, sensor))
                else {
                    panic!("{label}: not in TODAY")
                };
                // Where a board misses the acceptance, the figures of the ladder's own
                // fixed filters: at rest its rest rung alone (nothing the ladder does at rest
                // can beat it), in motion the best of its constant-jerk rungs alone (or the
                // raw mean).
                let (limit_rest, limit_motion) = if n == 1 { (0.75, 0.9) } else { (0.6, 0.8) };
                let fixed = |spec: &str, bw: f64, cols: &[Vec<f64>], truth: &[f64]| {
                    let spec: FilterSpec = spec.parse().expect("a method");
                    let t = tuning.clone().with_bandwidth(bw).expect("a bandwidth");
                    let gyroarray::filter::Filter::Causal(mut f) = spec.build(&t).expect("builds") else {
                        panic!("causal")
                    };
                    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
                    error(&f.process_columns(&view).expect("runs"), truth, skip) / error(&mean_of(cols), truth, skip)
                };
                let floor_rest = (ratios[0] > limit_rest)
                    .then(|| fixed("kalman:motion=rw", DEFAULT_REST_BANDWIDTH_HZ, &rest, &truth_rest));
                let floor_motion = (ratios[1] > limit_motion).then(|| {
                    rung_bandwidths(DEFAULT_REST_BANDWIDTH_HZ, 1.0 / rate)
                        .into_iter()
                        .map(|b| fixed("kalman:motion=cj", b, &moving, &truth))
                        .fold(1.0, f64::min)
                });
                let floors = |f: Option<f64>| f.map_or(String::new(), |v| format!(" (fixed {v:.3}x)"));
                table.push(format!(
                    "{label}: rest {:.3}x{}, motion {:.3}x{}",
                    ratios[0],
                    floors(floor_rest),
                    ratios[1],
                    floors(floor_motion)
                ));
                // Held to today's figures + 20%; and where the acceptance is missed, to within
                // 20% of the ladder's own best fixed filter.
                let off_floor = |v: f64, floor: Option<f64>| floor.is_some_and(|f| v > 1.2 * f);
                if ratios[0] > 1.2 * rest_today
                    || ratios[1] > (1.2 * motion_today).min(1.05)
                    || off_floor(ratios[0], floor_rest)
                    || off_floor(ratios[1], floor_motion)
                {
                    failed.push(table.last().cloned().unwrap_or_default());
                }
            }
        }
    }
    eprintln!("{}", table.join("\n"));
    assert!(failed.is_empty(), "out of bounds:\n{}", failed.join("\n"));
}
