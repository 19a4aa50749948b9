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
