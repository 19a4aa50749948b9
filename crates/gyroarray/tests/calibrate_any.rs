//! `Calibration::from_data` on any static recording in the range the filters take: rates from
//! 25 Hz to 8 kHz, sensor low-pass from 0.05 fs to none, 1 to 64 gyros, and gyros whose noise
//! sits under the recording's resolution (issue 25, item 3).

use gyroarray::filter::Calibration;
use gyroarray::sim::{ArraySim, SimConfig, presets};

/// ARW of the mpu6050 preset, deg/sqrt(s).
const ARW: f64 = 0.3 / 60.0;

fn board(gyros: u64, rate_hz: f64, sensor_hz: Option<f64>, samples: u64) -> SimConfig {
    let mut c = presets::mpu6050();
    c.gyros = Some(gyros);
    c.rate_hz = Some(rate_hz);
    c.duration_s = None;
    c.samples = Some(samples);
    c.sensor.bandwidth_hz = sensor_hz;
    c
}

fn calibrate(cfg: &SimConfig, seed: u64) -> Result<Calibration, gyroarray::ConfigError> {
    let d = ArraySim::new(cfg).expect("valid board").generate(seed);
    let cols = d.columns();
    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    Calibration::from_data(&view, d.rate_hz, None)
}

/// Every rate and sensor in the range calibrates, and R is the injected white noise per
/// sample (N^2 / dt): measured 0.83-1.01x of it (docs/filters.md), bounded at 0.8-1.2x;
/// except at 25 Hz with a 1.25 Hz sensor, where the mpu6050 preset's flicker (20 deg/h)
/// dominates the spectrum under the roll-off, so the low-pass is not identified and the
/// shaped short taus lower the fitted white noise: 0.59-0.61x measured, bounded at 0.5x.
#[test]
fn any_rate_and_sensor() {
    let mut seed = 10;
    for rate in [25.0, 100.0, 1000.0, 8000.0] {
        for sensor in [Some(0.05), Some(0.25), Some(0.4), None] {
            seed += 1;
            let cfg = board(4, rate, sensor.map(|f| f * rate), 100_000);
            let cal = calibrate(&cfg, seed).unwrap_or_else(|e| panic!("{rate} Hz, sensor {sensor:?}: {e}"));
            let truth = ARW * ARW * rate;
            for i in 0..4 {
                let ratio = cal.r[i * 4 + i] / truth;
                let lo = if rate < 50.0 && sensor == Some(0.05) { 0.5 } else { 0.8 };
                assert!((lo..1.2).contains(&ratio), "{rate} Hz, sensor {sensor:?}, gyro {i}: R {ratio:.3}x");
            }
        }
    }
}

/// A lattice coarser than the noise (0.5 deg/s, the noise 0.05 deg/s a sample after the
/// sensor): R is at least the quantization noise, step^2 / 12, and the gyros are named; a gyro
/// that reads one value throughout is refused, naming its column.
#[test]
fn noise_under_the_resolution() {
    let mut cfg = board(8, 1000.0, Some(40.0), 60_000);
    cfg.sensor.sensitivity_lsb_per_dps = Some(2.0);
    cfg.sensor.turn_on_bias_std_dps = Some(0.3);
    let mut found = false;
    for seed in 1..6 {
        match calibrate(&cfg, seed) {
            Ok(cal) => {
                assert!(!cal.under_resolution.is_empty(), "seed {seed}");
                for &(g, step) in &cal.under_resolution {
                    assert!((step - 0.5).abs() < 1e-9, "{step}");
                    assert!(cal.r[g * 8 + g] >= 0.25 / 12.0 * (1.0 - 1e-6), "gyro {g}: {}", cal.r[g * 8 + g]);
                }
                found = true;
            }
            Err(e) => assert!(e.why().contains("in every sample"), "seed {seed}: {e}"),
        }
    }
    assert!(found, "no seed calibrated");
    let mut flat = cfg.clone();
    flat.sensor.sensitivity_lsb_per_dps = Some(0.01);
    let e = calibrate(&flat, 1).expect_err("a constant gyro");
    assert!(e.field().starts_with("column ") && e.why().contains("in every sample"), "{e}");
}

/// 64 gyros calibrate (a large board), R per gyro as injected.
#[test]
fn sixty_four_gyros() {
    let cal = calibrate(&board(64, 200.0, Some(42.0), 40_000), 5).expect("calibrates");
    assert_eq!(cal.gyros, 64);
    let truth = ARW * ARW * 200.0;
    for i in 0..64 {
        let ratio = cal.r[i * 64 + i] / truth;
        assert!((0.8..1.2).contains(&ratio), "gyro {i}: R {ratio:.3}x");
    }
}

/// Flicker that dominates up to the sensor's corner (the paper preset's noise, 0.7 deg/sqrt(h)
/// and 222.79 deg/h, behind a low-pass at 0.1 fs, 100 and 200 Hz): R is at least 0.7x the
/// injected white noise per sample (the Allan fit alone gave 0.15-0.6x on most gyros here; the
/// spectrum's joint fit is taken where it is more than 1.5x the Allan fit's) and at most 3x
/// (where the Allan fit errs high, 2.5x on one gyro, it is kept: an R too high only delays
/// the filter's opening in motion), and no gyro gets a quantization term its shortest tau
/// contradicts (3 Q^2 / dt^2, its Allan variance at one sample, is at most the samples'
/// variance; a fit started above the sensor's taus once put 68 (deg/s)^2 there).
#[test]
fn flicker_up_to_the_corner() {
    let mut seed = 300;
    for (rate, gyros) in [(100.0, 4u64), (200.0, 16)] {
        for _ in 0..3 {
            seed += 1;
            let mut cfg = presets::paper();
            cfg.gyros = Some(gyros);
            cfg.rate_hz = Some(rate);
            cfg.samples = Some(15_000);
            cfg.sensor.bandwidth_hz = Some(0.1 * rate);
            cfg.correlation = Default::default();
            let d = ArraySim::new(&cfg).expect("valid board").generate(seed);
            let cols = d.columns();
            let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let cal = Calibration::from_data(&view, rate, None).expect("calibrates");
            assert!(cal.sensor_bandwidth_hz.is_some(), "{rate} Hz: the corner is taken");
            let truth = (0.7f64 / 60.0).powi(2) * rate;
            let n = gyros as usize;
            for (i, col) in cols.iter().enumerate() {
                let ratio = cal.r[i * n + i] / truth;
                assert!((0.7..3.0).contains(&ratio), "{rate} Hz, seed {seed}, gyro {i}: R {ratio:.3}x");
                let mean = col.iter().sum::<f64>() / col.len() as f64;
                let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64;
                let q = cal.gyro(i).expect("a gyro").fused.quantization;
                assert!(3.0 * q * q * rate * rate <= var, "{rate} Hz, seed {seed}, gyro {i}: Q {q:.3e} deg");
            }
        }
    }
}
